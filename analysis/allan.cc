// AnalyzeAllan: phase → OADEV at the chosen taus → noise identification → EDF and
// confidence intervals → IEEE 952 noise fit → customary units. docs/methods.md §Allan.
#include "gyrocal/analysis/allan.h"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "gyrocal/analysis/edf.h"

namespace gyrocal::analysis {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Noise identification uses at most this many decimated phase points (a window in the
// middle of the record): the lag-1 ACF is then known to ~1/sqrt(8192) = 0.011, far finer
// than the 0.25 decision steps, and the cost stays independent of N.
constexpr std::size_t kNoiseIdMaxPoints = 8192;
// Identification needs this many decimated points: the lag-1 ACF of n points scatters by
// about 1/sqrt(n), 0.1 at 100, against decision steps of 0.25 (Riley recommends >= 30 as a
// bare minimum; 33 points misidentified white FM as white PM in ~2 % of records).
constexpr std::size_t kNoiseIdMinPoints = 100;
// The noise type assumed when the record is too short to identify any (white rate noise,
// the usual dominant gyro term at short tau).
constexpr int kDefaultAlpha = 0;

struct CustomaryUnit {
  const char* unit;
  double factor_per_deg_native;  // multiply (native coefficient in deg-based unit) by this
  const char* meaning;
};

// Native coefficients are in (rate unit)·s^p; after conversion of the rate unit to deg/s
// these factors give the customary unit.
CustomaryUnit Customary(NoiseTerm term) {
  switch (term) {
    case NoiseTerm::kQuantization:
      return {"deg", 1.0,
              "quantization noise coefficient Q (IEEE 952): sigma(tau) = sqrt(3)*Q/tau; the "
              "angle quantum is sqrt(12)*Q"};
    case NoiseTerm::kAngleRandomWalk:
      return {"deg/sqrt(h)", 60.0,
              "angle random walk N: continuous-time density of white rate noise (two-sided "
              "PSD N^2), sigma(tau) = N/sqrt(tau); not a per-sample sigma (see "
              "per_sample_sigma)"};
    case NoiseTerm::kBiasInstability:
      return {"deg/h", kSecondsPerHour,
              "bias instability B: flat (flicker) part of the Allan deviation divided by "
              "sqrt(2 ln2/pi) = 0.664; a coefficient, not a density"};
    case NoiseTerm::kRateRandomWalk:
      return {"deg/h/sqrt(h)", kSecondsPerHour * 60.0,
              "rate random walk K: continuous-time density of the rate's random walk, "
              "sigma(tau) = K*sqrt(tau/3); per_sample_sigma is the bias step per sample"};
    case NoiseTerm::kRateRamp:
      return {"deg/h^2", kSecondsPerHour * kSecondsPerHour,
              "rate ramp R: sigma(tau) = R*tau/sqrt(2)"};
  }
  return {"", 1.0, ""};
}

// x[(first + i)·m], i < out.size(): contiguous stretches for small m, points otherwise.
void DecimatedPhase(const PhaseRecord& phase, std::size_t first, std::size_t m,
                    std::span<double> out) {
  if (m >= PhaseRecord::kAnchorStride) {
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = phase.PhaseAt((first + i) * m);
    return;
  }
  constexpr std::size_t kPiece = 8192;
  double buf[kPiece];
  const std::size_t per = kPiece / m;  // decimated points per piece
  for (std::size_t i = 0; i < out.size(); i += per) {
    const std::size_t cnt = std::min(per, out.size() - i);
    const std::size_t k0 = (first + i) * m;
    phase.PhaseRange(k0, std::span<double>(buf, (cnt - 1) * m + 1));
    for (std::size_t j = 0; j < cnt; ++j) out[i + j] = buf[j * m];
  }
}

// Noise type per tau: lag-1 ACF on the decimated phase where there are enough points;
// otherwise the nearest identified smaller tau. The type never rises with tau: a sum of
// the gyro power-law terms gets redder with tau (quantization → ARW → bias instability
// → RRW), so a rise is a misidentification from a short decimated series — and a
// spurious white-PM call at long tau would give those points an EDF 10^4 times too
// large and wreck the noise fit.
std::vector<std::pair<int, bool>> IdentifyNoise(const PhaseRecord& phase,
                                                std::span<const std::int64_t> m) {
  std::vector<std::pair<int, bool>> out(m.size(), {kDefaultAlpha, false});
  std::vector<double> dec;
  std::optional<int> measured;  // the last identified type; later ones may not exceed it
  for (std::size_t t = 0; t < m.size(); ++t) {
    const auto step = static_cast<std::size_t>(m[t]);
    const std::size_t available = phase.n_samples() / step + 1;
    if (available >= kNoiseIdMinPoints) {
      const std::size_t count = std::min(available, kNoiseIdMaxPoints);
      dec.resize(count);
      DecimatedPhase(phase, (available - count) / 2, step, dec);
      Result<NoiseId> id = IdentifyNoiseLag1Acf(dec, 2);
      if (id.ok()) {
        measured = std::min(id->alpha, measured.value_or(2));
        out[t] = {*measured, true};
        continue;
      }
    }
    out[t] = {measured.value_or(kDefaultAlpha), false};
  }
  return out;
}

// `fit_ran` false: the fit was skipped; upper limits are then unknown (NaN).
void ReportNoise(const NoiseFitSummary& fit, bool fit_ran, const AllanOptions& options,
                 AllanResult* r) {
  const double u = DegPerSecPerUnit(options.unit);
  // Estimates only when every enabled term is determined (otherwise they depend on which
  // terms the solver held at zero; noise_fit.h).
  bool determined = fit_ran;
  for (int i = 0; i < kNumNoiseTerms; ++i) {
    if (options.noise_fit.enabled[i] && !std::isfinite(fit.terms[i].uncertainty)) {
      determined = false;
    }
  }
  for (int i = 0; i < kNumNoiseTerms; ++i) {
    const auto term = static_cast<NoiseTerm>(i);
    const NoiseCoefficient& c = fit.terms[i];
    const CustomaryUnit cu = Customary(term);
    const double f = u * cu.factor_per_deg_native;
    NoiseTermReport rep;
    rep.term = term;
    rep.resolved = c.resolved;
    rep.unit = cu.unit;
    rep.meaning = cu.meaning;
    rep.value = c.resolved ? c.value * f : kNaN;
    rep.uncertainty = c.resolved ? c.uncertainty * f : kNaN;
    rep.upper_limit = c.resolved || !fit_ran ? kNaN : c.upper_limit * f;
    const bool estimated = determined && options.noise_fit.enabled[i];
    rep.estimate = estimated ? c.value * f : kNaN;
    rep.estimate_uncertainty = estimated ? c.uncertainty * f : kNaN;
    rep.dof = fit.covariance_scaled ? static_cast<double>(fit.dof)
                                    : std::numeric_limits<double>::infinity();
    // Without a fit no term dominates anywhere (the summary's defaults are not ranges).
    rep.dominant_tau_min_s = fit_ran ? c.dominant_tau_min_s : kNaN;
    rep.dominant_tau_max_s = fit_ran ? c.dominant_tau_max_s : kNaN;
    rep.per_sample_sigma = kNaN;
    if (c.resolved && term == NoiseTerm::kAngleRandomWalk) {
      rep.per_sample_sigma = c.value * std::sqrt(options.sample_rate_hz);
    } else if (c.resolved && term == NoiseTerm::kRateRandomWalk) {
      rep.per_sample_sigma = c.value / std::sqrt(options.sample_rate_hz);
    }
    if (!c.resolved && options.noise_fit.enabled[i]) {
      r->warnings.push_back(fmt::format("{} not resolved by this record", NoiseTermKey(term)));
    }
    r->noise.push_back(std::move(rep));
  }
}

}  // namespace

Status AllanOptions::Validate() const {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0) {
    return InvalidArgumentError("sample rate must be a finite number > 0 Hz");
  }
  if (!(confidence > 0 && confidence < 1)) {
    return InvalidArgumentError("confidence must be in (0, 1)");
  }
  if (fit_noise) GYROCAL_RETURN_IF_ERROR(noise_fit.Validate());
  return Status();
}

Result<AllanResult> AnalyzeAllan(SampleView rates, const AllanOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_ASSIGN_OR_RETURN(PhaseRecord phase, PhaseRecord::FromRates(rates, options.executor));
  return AnalyzeAllan(phase, options);
}

Result<AllanResult> AnalyzeAllan(const PhaseRecord& phase, const AllanOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  const auto n = static_cast<std::int64_t>(phase.n_samples());
  GYROCAL_ASSIGN_OR_RETURN(AveragingFactors af,
                           SelectAveragingFactors(options.taus, n, options.sample_rate_hz));
  AllanResult r;
  r.effective_options = options;
  r.effective_options.executor = nullptr;
  r.n_samples = n;
  r.sample_rate_hz = options.sample_rate_hz;
  r.mean = phase.mean();
  r.warnings = af.notes;

  const auto n_points = static_cast<std::int64_t>(phase.n_points());
  GYROCAL_ASSIGN_OR_RETURN(const std::vector<double> sums,
                           OverlappingAllanSums(phase, af.m, options.executor));
  const auto noise = IdentifyNoise(phase, af.m);

  // Extras, only at the taus where they are defined.
  auto subset = [&](std::int64_t order_limit) {
    std::vector<std::int64_t> ms;
    for (std::int64_t m : af.m) {
      if (3 * m <= order_limit) ms.push_back(m);
    }
    return ms;
  };
  std::vector<std::int64_t> m_mod, m_had;
  std::vector<double> s_mod, s_had;
  if (options.modified) {
    m_mod = subset(n_points);
    GYROCAL_ASSIGN_OR_RETURN(s_mod, ModifiedAllanSums(phase, m_mod, options.executor));
  }
  if (options.hadamard) {
    m_had = subset(n_points - 1);
    GYROCAL_ASSIGN_OR_RETURN(s_had, OverlappingHadamardSums(phase, m_had, options.executor));
  }

  for (std::size_t t = 0; t < af.m.size(); ++t) {
    const std::int64_t m = af.m[t];
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) / options.sample_rate_hz;
    p.n_terms = n_points - 2 * m;
    const double md = static_cast<double>(m);
    const double avar = sums[t] / (2.0 * md * md * static_cast<double>(p.n_terms));
    p.adev = std::sqrt(avar);
    p.noise_alpha = noise[t].first;
    p.noise_alpha_measured = noise[t].second;
    GYROCAL_ASSIGN_OR_RETURN(p.edf, GreenhallEdf(p.noise_alpha, 2, m, n_points, true, false));
    GYROCAL_ASSIGN_OR_RETURN(DeviationInterval ci,
                             ChiSquareInterval(p.adev, p.edf, options.confidence));
    p.adev_lo = ci.lo;
    p.adev_hi = ci.hi;
    if (auto it = std::lower_bound(m_mod.begin(), m_mod.end(), m); it != m_mod.end() && *it == m) {
      const double cnt = static_cast<double>(n_points - 3 * m + 1);
      p.mdev = std::sqrt(s_mod[it - m_mod.begin()] / (2.0 * md * md * md * md * cnt));
    }
    if (auto it = std::lower_bound(m_had.begin(), m_had.end(), m); it != m_had.end() && *it == m) {
      const double cnt = static_cast<double>(n_points - 3 * m);
      p.hdev = std::sqrt(s_had[it - m_had.begin()] / (6.0 * md * md * cnt));
    }
    r.points.push_back(p);
  }

  if (options.fit_noise) {
    std::vector<AvarPoint> curve;
    for (const AllanPoint& p : r.points) {
      if (p.adev > 0) curve.push_back({p.tau_s, p.adev * p.adev, p.edf});
    }
    bool fit_ran = false;
    if (curve.size() >= 2) {
      // The record itself: the fit weighs the points with their covariance across τ.
      NoiseFitOptions fit_options = options.noise_fit;
      fit_options.tau0_s = 1.0 / options.sample_rate_hz;
      fit_options.n_phase_points = n_points;
      Result<NoiseFitSummary> fit = FitAllanNoise(curve, fit_options);
      if (fit.ok()) {
        fit_ran = true;
        r.noise_fit = *fit;
        if (!fit->converged) {
          r.warnings.push_back("noise fit did not converge: " + fit->message);
        }
      } else {
        r.noise_fit.message = fit.status().message();
        r.warnings.push_back("noise fit skipped: " + fit.status().message());
      }
    } else {
      r.noise_fit.message = "fewer than two non-zero Allan points";
      r.warnings.push_back(
          "noise fit skipped: fewer than two non-zero Allan points "
          "(constant record?)");
    }
    if (!fit_ran) {  // no fit statistics: null in the JSON, not 0
      r.noise_fit.chi2 = kNaN;
      r.noise_fit.reduced_chi2 = kNaN;
    }
    ReportNoise(r.noise_fit, fit_ran, options, &r);
  }
  return r;
}

}  // namespace gyrocal::analysis
