#include "gyrocal/analysis/shock.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include "shock_detect.h"
#include "shock_internal.h"

namespace gyrocal::analysis {
namespace {

using namespace shock_internal;  // NOLINT: this file's own helpers

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = std::numbers::pi;
constexpr std::size_t kMinSamples = 64;
// f_c = k/T must stay below f_s/8, i.e. T ≥ 8k samples: the central second difference
// then biases the half-sine peak by at most (πΔt/T)²/12 = (π/(8k))²/12 (1.3e-4 at k = 10;
// budgeted through the ideal-pulse bias), and the bilinear filter's warping stays small.
constexpr double kMaxCutoffFraction = 0.125;
constexpr std::size_t kMinPlateauSamples = 16;
// Delay grid step T/40 ≤ 1/(4 f_c) at k = 10: the LS cost varies on the scale of the
// filtered pulse, so one grid cell brackets its minimum.
constexpr double kDelayGridPerWidth = 1.0 / 40;
constexpr int kWidthPasses = 2;  // detect → fit at k/T_coarse → refit at k/T

struct Span {
  std::size_t lo = 0, hi = 0;  // [lo, hi) in record indices
  std::size_t size() const { return hi - lo; }
};

// One pulse's working state, in domain-local indices (domain = the record between the
// midpoints of the quiet gaps to the neighbouring pulses).
struct Work {
  std::span<const double> angle, output;  // domain views of the raw record
  double t0 = 0, dt = 0, fs = 0;
  Result<std::vector<double>> Filtered(std::span<const double> x, double fc) const {
    return ZeroPhaseLowPass(x, fs, fc);
  }
  std::size_t Index(double t) const {
    const double u = std::round((t - t0) / dt);
    return u <= 0 ? 0 : std::min(static_cast<std::size_t>(u), angle.size());
  }
  double Time(double i) const { return t0 + i * dt; }
};

int DerivativeOrder(ShockQuantity q) {
  return q == ShockQuantity::kAngle ? 0 : q == ShockQuantity::kRate ? 1 : 2;
}

Status CheckTime(std::span<const double> t, double tol, double* dt) {
  const std::size_t n = t.size();
  *dt = (t[n - 1] - t[0]) / static_cast<double>(n - 1);
  if (!(*dt > 0)) return InvalidArgumentError("t is not increasing");
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double step = t[i + 1] - t[i];
    if (!(step > 0)) {
      return InvalidArgumentError(
          fmt::format("t is not strictly increasing at row {} (t = {:.9g} s, next {:.9g} s)", i,
                      t[i], t[i + 1]));
    }
    if (std::abs(step - *dt) > tol * *dt) {
      return InvalidArgumentError(fmt::format(
          "t is not uniformly sampled: the step after row {} is {:.6g} s, the mean step "
          "{:.6g} s",
          i, step, *dt));
    }
  }
  return Status();
}

// Width and centre: half-sine fit of the filtered reference acceleration, refitted once
// at the cut-off of its own width.
struct WidthFit {
  HalfSineFit fit;
  double cutoff_hz = 0;
  std::vector<double> acc_f;  // reference acceleration filtered at cutoff_hz, deg/s²
};

Result<WidthFit> FitWidth(const Work& w, const Candidate& c, const ShockOptions& o) {
  double width = c.width_s, centre = c.centre_s;
  WidthFit out;
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> acc,
                           Differentiate(w.angle, w.dt, 2, o.differentiator));
  for (int pass = 0; pass < kWidthPasses; ++pass) {
    const double fc = o.cutoff_factor / width;
    if (fc > kMaxCutoffFraction * w.fs) {
      return InvalidArgumentError(fmt::format(
          "the pulse at t = {:.6g} s is too short for the sample rate: T = {:.3g} s needs "
          "f_c = {:g}/T = {:.4g} Hz, above f_s/8 = {:.4g} Hz",
          centre, width, o.cutoff_factor, fc, kMaxCutoffFraction * w.fs));
    }
    GYROCAL_ASSIGN_OR_RETURN(out.acc_f, w.Filtered(acc, fc));
    out.cutoff_hz = fc;
    const std::optional<HalfSineFit> f =
        FitHalfSine(out.acc_f, w.t0, w.dt, w.Index(centre - 0.75 * width),
                    w.Index(centre + 0.75 * width), c.sign);
    if (!f || !(f->width_s > 0)) {
      return InvalidArgumentError(
          fmt::format("the pulse at t = {:.6g} s: the half-sine fit failed", centre));
    }
    out.fit = *f;
    width = f->width_s;
    centre = f->centre_s;
  }
  return out;
}

struct PeakEstimate {
  double value = 0;
  double u = 0;       // type A standard uncertainty
  double u_unit = 0;  // per unit per-sample noise (for resolution components)
  double dof = kNaN;
};

// Half-sine peak of a filtered series around `centre` after removing the line through
// the means of the two plateau windows.
std::optional<PeakEstimate> HalfSinePeak(const Work& w, std::vector<double> x, Span pre, Span post,
                                         double centre, double width, int sign, double inflation,
                                         double dof_scale) {
  const double tpre = w.Time(0.5 * static_cast<double>(pre.lo + pre.hi - 1));
  const double tpost = w.Time(0.5 * static_cast<double>(post.lo + post.hi - 1));
  const LineFit a = FitLine(x, w.t0, w.dt, pre.lo, pre.size(), tpre);
  const LineFit b = FitLine(x, w.t0, w.dt, post.lo, post.size(), tpost);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = (w.Time(static_cast<double>(i)) - tpre) / (tpost - tpre);
    x[i] -= a.value + f * (b.value - a.value);
  }
  const std::optional<HalfSineFit> fit = FitHalfSine(x, w.t0, w.dt, w.Index(centre - 0.75 * width),
                                                     w.Index(centre + 0.75 * width), sign);
  if (!fit) return std::nullopt;
  PeakEstimate p;
  p.value = fit->amplitude;
  p.u_unit = inflation * fit->u_amplitude_unit;
  const double u_base = 0.5 * std::hypot(a.residual_sd * inflation * a.u_value_unit,
                                         b.residual_sd * inflation * b.u_value_unit);
  p.u = std::hypot(fit->residual_sd * p.u_unit, u_base);
  p.dof = std::max(1.0, static_cast<double>(fit->n_used) * dof_scale - 3);
  return p;
}

// Step quantities (rate, angle) from straight lines over the plateau windows.
PeakEstimate StepPeak(const Work& w, std::span<const double> x, Span pre, Span post, bool slope,
                      double t_before, double t_after) {
  const LineFit a = FitLine(x, w.t0, w.dt, pre.lo, pre.size(), t_before);
  const LineFit b = FitLine(x, w.t0, w.dt, post.lo, post.size(), t_after);
  PeakEstimate p;
  if (slope) {
    p.value = b.slope - a.slope;
    p.u_unit = std::hypot(a.u_slope_unit, b.u_slope_unit);
    p.u = std::hypot(a.residual_sd * a.u_slope_unit, b.residual_sd * b.u_slope_unit);
  } else {
    p.value = b.value - a.value;
    p.u_unit = std::hypot(a.u_value_unit, b.u_value_unit);
    p.u = std::hypot(a.residual_sd * a.u_value_unit, b.residual_sd * b.u_value_unit);
  }
  p.dof = static_cast<double>(a.n + b.n) - 4;
  return p;
}

Result<ShockPulse> AnalyzePulse(const Work& w, const Candidate& c, const ShockOptions& o) {
  GYROCAL_ASSIGN_OR_RETURN(WidthFit wf, FitWidth(w, c, o));
  const ShockQuantity q = o.dut_quantity;
  const double fc = wf.cutoff_hz, width = wf.fit.width_s, centre = wf.fit.centre_s;
  const double inflation = std::sqrt(w.fs / (2 * ZeroPhaseLowPassNoiseBandwidthHz(fc)));
  const double dof_scale = 1 / (inflation * inflation);
  ShockPulse p;
  p.width_s = width;
  p.start_s = centre - 0.5 * width;
  p.cutoff_hz = fc;
  p.peak_acceleration_dps2 = wf.fit.amplitude;
  const double u_res = wf.fit.residual_sd * inflation;
  p.width_s_uncertainty = u_res * wf.fit.u_width_unit;
  p.start_s_uncertainty = u_res * std::hypot(wf.fit.u_centre_unit, 0.5 * wf.fit.u_width_unit);
  const double ts = p.start_s, te = p.start_s + width;
  const std::string where = fmt::format("the pulse at t = {:.6g} s", ts);

  // Plateau windows.
  const double margin = o.plateau_margin_factor * width, len = o.plateau_window_factor * width;
  const Span pre{w.Index(ts - margin - len), w.Index(ts - margin)};
  const Span post{w.Index(te + margin), w.Index(te + margin + len)};
  if (pre.hi <= pre.lo || pre.size() < kMinPlateauSamples || post.hi <= post.lo ||
      post.size() < kMinPlateauSamples) {
    return InvalidArgumentError(where + ": no quiet plateau of " +
                                std::to_string(kMinPlateauSamples) +
                                " samples before and after it (too near a neighbour or an end)");
  }
  p.plateau_before = {w.Time(static_cast<double>(pre.lo)), w.Time(static_cast<double>(pre.hi - 1))};
  p.plateau_after = {w.Time(static_cast<double>(post.lo)),
                     w.Time(static_cast<double>(post.hi - 1))};
  const double tb = w.Time(0.5 * static_cast<double>(pre.lo + pre.hi - 1));
  const double ta = w.Time(0.5 * static_cast<double>(post.lo + post.hi - 1));
  p.plateau_rate_change_dps = StepPeak(w, w.angle, pre, post, true, tb, ta).value;

  // The reference in the DUT's quantity and the output, through the same filter.
  std::vector<double> x;
  if (q == ShockQuantity::kAcceleration) {
    x = wf.acc_f;
  } else if (q == ShockQuantity::kRate) {
    GYROCAL_ASSIGN_OR_RETURN(std::vector<double> r,
                             Differentiate(w.angle, w.dt, 1, o.differentiator));
    GYROCAL_ASSIGN_OR_RETURN(x, w.Filtered(r, fc));
  } else {
    GYROCAL_ASSIGN_OR_RETURN(x, w.Filtered(w.angle, fc));
  }
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> y, w.Filtered(w.output, fc));

  // Delay: LS time shift.
  const double dmax = o.max_delay_s > 0 ? o.max_delay_s : width;
  const auto reach = static_cast<std::size_t>(std::ceil(dmax / w.dt)) + 2;
  const std::size_t n = w.angle.size();
  std::size_t fit_lo = std::max(w.Index(ts - width), reach);
  std::size_t fit_hi = std::min(w.Index(te + width), n > reach ? n - reach : 0);
  if (fit_lo > w.Index(ts) || fit_hi < w.Index(te + 0.5 * width) || fit_hi <= fit_lo + 8) {
    return InvalidArgumentError(fmt::format(
        "{}: not enough quiet record around it for the delay search (±{:.3g} s)", where, dmax));
  }
  const double grid = kDelayGridPerWidth * width;
  DelayFit df = FitDelay(x, y, w.dt, fit_lo, fit_hi, -dmax, dmax, grid);
  // Refit on the window re-centred on the delayed pulse: with the window symmetric about
  // the output's pulse, the central-difference gain error (πΔt/T)²/6 of the reference
  // cannot leak from S into d through the window's asymmetry (it would, by ~that × d).
  const auto shift = static_cast<std::ptrdiff_t>(std::llround(df.delay_s / w.dt));
  const auto lo2 = static_cast<std::ptrdiff_t>(fit_lo) + shift;
  const auto hi2 = static_cast<std::ptrdiff_t>(fit_hi) + shift;
  if (shift != 0 && lo2 >= static_cast<std::ptrdiff_t>(reach) &&
      hi2 + static_cast<std::ptrdiff_t>(reach) <= static_cast<std::ptrdiff_t>(n)) {
    fit_lo = static_cast<std::size_t>(lo2);
    fit_hi = static_cast<std::size_t>(hi2);
    df = FitDelay(x, y, w.dt, fit_lo, fit_hi, std::max(-dmax, df.delay_s - 2 * grid),
                  std::min(dmax, df.delay_s + 2 * grid), grid);
  }
  p.delay_s = df.delay_s;
  p.delay_fit_residual_rms =
      df.residual_sd * std::sqrt(static_cast<double>(df.n - 3) / static_cast<double>(df.n));
  p.delay_fit = {w.Time(static_cast<double>(fit_lo)), w.Time(static_cast<double>(fit_hi - 1))};
  const double u_delay_a = df.residual_sd * inflation * df.u_delay_unit;

  // Peaks.
  PeakEstimate ref, out;
  if (q == ShockQuantity::kRate) {
    ref = StepPeak(w, w.angle, pre, post, true, tb, ta);
    out = StepPeak(w, w.output, pre, post, false, tb, ta);
  } else if (q == ShockQuantity::kAngle) {
    ref = StepPeak(w, w.angle, pre, post, false, ts, te);
    out = StepPeak(w, w.output, pre, post, false, ts + p.delay_s, te + p.delay_s);
  } else {
    const std::optional<PeakEstimate> r =
        HalfSinePeak(w, x, pre, post, centre, width, c.sign, inflation, dof_scale);
    const int out_sign = df.gain < 0 ? -c.sign : c.sign;
    const std::optional<PeakEstimate> u =
        HalfSinePeak(w, y, pre, post, centre + p.delay_s, width, out_sign, inflation, dof_scale);
    if (!r || !u) return InvalidArgumentError(where + ": the local half-sine fit of a peak failed");
    ref = *r;
    out = *u;
    // Bias of the whole reference chain on the ideal half-sine of this pulse.
    std::vector<double> ideal(n);
    for (std::size_t i = 0; i < n; ++i) {
      ideal[i] = HalfSineAngle(ref.value, width, w.Time(static_cast<double>(i)) - ts);
    }
    GYROCAL_ASSIGN_OR_RETURN(std::vector<double> ia,
                             Differentiate(ideal, w.dt, 2, o.differentiator));
    GYROCAL_ASSIGN_OR_RETURN(ia, w.Filtered(ia, fc));
    const std::optional<PeakEstimate> ip =
        HalfSinePeak(w, std::move(ia), pre, post, centre, width, c.sign, inflation, dof_scale);
    if (ip) p.reference_peak_bias_relative = ip->value / ref.value - 1;
  }
  if (!(ref.value != 0) || !std::isfinite(ref.value)) {
    return InvalidArgumentError(where + ": the reference peak is zero");
  }
  p.peak_reference = ref.value;
  p.peak_reference_uncertainty = ref.u;
  p.peak_output = out.value;
  p.peak_output_uncertainty = out.u;
  p.sensitivity = out.value / ref.value;

  // Budgets (docs/methods.md §8).
  const std::string ref_unit = ShockQuantityUnit(q);
  const double s = p.sensitivity;
  UncertaintyBudget sb("sensitivity", "output/(" + ref_unit + ")", s);
  sb.Add("output peak estimation", UncertaintyKind::kTypeA, out.u, "output", 1 / ref.value,
         out.dof);
  sb.Add("reference peak estimation", UncertaintyKind::kTypeA, ref.u, ref_unit, -s / ref.value,
         ref.dof);
  // The type-B components are listed even when their input is 0 (not given), so a reader
  // sees that they were considered (methods.md §10).
  sb.AddRelative("reference standard: angle scale (grating pitch)", UncertaintyKind::kTypeB,
                 o.reference_scale_relative_uncertainty);
  // The time base enters through the derivative order: not at all for an angle.
  const int order = DerivativeOrder(q);
  sb.AddRelative("reference time base", UncertaintyKind::kTypeB,
                 order * o.timebase_relative_uncertainty);
  {
    // Quantisation as white angle noise q/√12 through the reference peak estimator; for
    // acceleration via σ_α = (2π)²σ_θ·sqrt(2 f_c⁵/(5 f_s)) per filtered sample.
    double gain = ref.u_unit;
    if (q == ShockQuantity::kAcceleration) {
      gain *= 4 * kPi * kPi * std::sqrt(2 * std::pow(fc, 5) / (5 * w.fs));
    }
    sb.Add("reference angle resolution", UncertaintyKind::kTypeB,
           o.reference_resolution_deg / std::sqrt(12.0), "deg", s / ref.value * gain);
  }
  sb.Add("output resolution", UncertaintyKind::kTypeB, o.output_resolution / std::sqrt(12.0),
         "output", out.u_unit / ref.value);
  if (q == ShockQuantity::kAcceleration) {
    sb.AddRelative("differentiation and filter bias (ideal half-sine)", UncertaintyKind::kTypeB,
                   std::abs(p.reference_peak_bias_relative));
  }
  p.sensitivity_uncertainty = sb.combined_standard_uncertainty();
  p.sensitivity_budget = std::move(sb);

  UncertaintyBudget db("delay", "s", p.delay_s);
  db.Add("LS time-shift fit", UncertaintyKind::kTypeA, u_delay_a, "s", 1,
         std::max(1.0, static_cast<double>(df.n) * dof_scale - 3));
  db.Add("reference/DUT synchronisation", UncertaintyKind::kTypeB, o.timing_standard_uncertainty_s,
         "s");
  db.AddRelative("reference time base", UncertaintyKind::kTypeB, o.timebase_relative_uncertainty);
  p.delay_s_uncertainty = db.combined_standard_uncertainty();
  p.delay_budget = std::move(db);
  return p;
}

}  // namespace

Result<ShockResult> AnalyzeShock(std::span<const double> t_s, std::span<const double> angle_deg,
                                 std::span<const double> output, const ShockOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  const std::size_t n = t_s.size();
  if (angle_deg.size() != n || output.size() != n) {
    return InvalidArgumentError(fmt::format("shock: t has {} samples, angle {}, output {}", n,
                                            angle_deg.size(), output.size()));
  }
  if (n < kMinSamples) {
    return InvalidArgumentError(
        fmt::format("shock: {} samples; at least {} needed", n, kMinSamples));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(angle_deg[i]) || !std::isfinite(output[i])) {
      return InvalidArgumentError(fmt::format("shock: row {} holds a non-finite value", i));
    }
  }
  double dt = 0;
  GYROCAL_RETURN_IF_ERROR(CheckTime(t_s, options.max_dt_relative_deviation, &dt));
  ShockResult res;
  res.effective_options = options;
  res.n_samples = n;
  res.sample_rate_hz = 1 / dt;
  GYROCAL_ASSIGN_OR_RETURN(Detection det, DetectPulses(angle_deg, t_s[0], dt, options.min_width_s,
                                                       options.detection_threshold_sigma,
                                                       options.detection_threshold_fraction));
  res.detection_cutoff_hz = det.cutoff_hz;
  res.noise_floor_dps2 = det.noise_floor_dps2;
  res.detection_threshold_dps2 = det.threshold_dps2;
  res.warnings = det.rejected;
  if (det.candidates.empty()) {
    if (!det.rejected.empty()) return InvalidArgumentError("no pulse analysed: " + det.rejected[0]);
    return InvalidArgumentError(fmt::format(
        "no pulse found: the reference acceleration (low-passed at {:.4g} Hz) never exceeds the "
        "detection threshold {:.4g} deg/s^2 (noise floor {:.3g} deg/s^2)",
        det.cutoff_hz, det.threshold_dps2, det.noise_floor_dps2));
  }
  std::string first_reason;
  const auto& cs = det.candidates;
  for (std::size_t k = 0; k < cs.size(); ++k) {
    // The pulse's domain reaches halfway into the quiet gaps to its neighbours.
    const double gap_lo_t = k == 0 ? t_s[0]
                                   : 0.5 * (cs[k - 1].centre_s + 0.5 * cs[k - 1].width_s +
                                            cs[k].centre_s - 0.5 * cs[k].width_s);
    const double gap_hi_t = k + 1 == cs.size()
                                ? t_s[n - 1]
                                : 0.5 * (cs[k].centre_s + 0.5 * cs[k].width_s + cs[k + 1].centre_s -
                                         0.5 * cs[k + 1].width_s);
    // ... and no further than the plateau windows and the delay search need (with 50 %
    // room for the coarse width): filtering the whole gap would dominate the run time.
    const double reach_t =
        1.5 * cs[k].width_s *
            (0.5 + options.plateau_margin_factor + options.plateau_window_factor + 1) +
        (options.max_delay_s > 0 ? options.max_delay_s : 1.5 * cs[k].width_s);
    const double lo_t = std::max(gap_lo_t, cs[k].centre_s - reach_t);
    const double hi_t = std::min(gap_hi_t, cs[k].centre_s + reach_t);
    const auto lo = static_cast<std::size_t>(std::max(0.0, std::ceil((lo_t - t_s[0]) / dt)));
    const auto hi = std::min(n, static_cast<std::size_t>(std::floor((hi_t - t_s[0]) / dt)) + 1);
    Work w;
    w.angle = angle_deg.subspan(lo, hi - lo);
    w.output = output.subspan(lo, hi - lo);
    w.t0 = t_s[0] + static_cast<double>(lo) * dt;
    w.dt = dt;
    w.fs = 1 / dt;
    Result<ShockPulse> p = AnalyzePulse(w, cs[k], options);
    if (p.ok()) {
      res.pulses.push_back(std::move(*p));
    } else {
      if (first_reason.empty()) first_reason = p.status().message();
      res.warnings.push_back("skipped: " + p.status().message());
    }
  }
  if (res.pulses.empty()) return InvalidArgumentError("no pulse analysed: " + first_reason);
  res.widths = shock_internal::GroupByWidth(res.pulses, options.same_width_tolerance);
  return res;
}

Result<ShockResult> AnalyzeShockQuadrature(std::span<const double> t_s, std::span<const double> ux,
                                           std::span<const double> uy,
                                           std::span<const double> output, double pitch_deg,
                                           const ShockOptions& options,
                                           const QuadratureFitOptions& quadrature_options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_ASSIGN_OR_RETURN(QuadratureDecodeResult dec,
                           DecodeQuadrature(ux, uy, pitch_deg, quadrature_options));
  GYROCAL_ASSIGN_OR_RETURN(ShockResult res, AnalyzeShock(t_s, dec.angle_deg, output, options));
  res.quadrature = dec.fit;
  res.grating_pitch_deg = pitch_deg;
  return res;
}

}  // namespace gyrocal::analysis
