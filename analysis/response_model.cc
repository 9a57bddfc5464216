#include "gyrocal/analysis/response_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "response_model_internal.h"

namespace gyrocal::analysis {
namespace {

using response_internal::CandidateFit;
using response_internal::Data;
using response_internal::kTwoPi;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRadToDeg = 57.295779513082320876798154814105;

Result<Data> Prepare(std::span<const ResponsePoint> pts) {
  if (pts.size() < 2) {
    return InvalidArgumentError(fmt::format(
        "{} frequency point(s) given: a response model needs at least 2 (3 for lowpass2_delay)",
        pts.size()));
  }
  std::size_t with_u = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const ResponsePoint& p = pts[i];
    for (double v : {p.frequency_hz, p.sensitivity, p.phase_lag_deg, p.sensitivity_uncertainty,
                     p.phase_lag_uncertainty_deg}) {
      if (!std::isfinite(v)) {
        return InvalidArgumentError(fmt::format("point {} (0-based) has a non-finite value", i));
      }
    }
    if (!(p.frequency_hz > 0)) {
      return InvalidArgumentError(
          fmt::format("point {} (0-based): frequency_hz must be > 0, got {}", i, p.frequency_hz));
    }
    if (!(p.sensitivity > 0)) {
      return InvalidArgumentError(fmt::format(
          "point {} (0-based): sensitivity must be > 0 (a magnitude), got {}", i, p.sensitivity));
    }
    if (p.sensitivity_uncertainty < 0 || p.phase_lag_uncertainty_deg < 0) {
      return InvalidArgumentError(fmt::format("point {} (0-based): negative uncertainty", i));
    }
    with_u += p.sensitivity_uncertainty > 0 && p.phase_lag_uncertainty_deg > 0;
  }
  if (with_u != 0 && with_u != pts.size()) {
    return InvalidArgumentError(fmt::format(
        "{} of {} points give both uncertainties (sensitivity and phase lag): give them for "
        "every point or for none",
        with_u, pts.size()));
  }
  std::vector<std::size_t> order(pts.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return pts[a].frequency_hz < pts[b].frequency_hz;
  });
  if (pts[order.front()].frequency_hz == pts[order.back()].frequency_hz) {
    return InvalidArgumentError("all points are at one frequency: need at least 2 distinct");
  }
  Data d;
  d.weighted = with_u == pts.size();
  double prev_lag = 0;
  for (std::size_t idx = 0; idx < order.size(); ++idx) {
    const ResponsePoint& p = pts[order[idx]];
    const double lag = p.phase_lag_deg / kRadToDeg;
    // Unwrap: consecutive points differ by less than half a turn.
    const double lag_u = idx == 0 ? lag : prev_lag + response_internal::WrapRad(lag - prev_lag);
    prev_lag = lag_u;
    d.f_hz.push_back(p.frequency_hz);
    d.ln_s.push_back(std::log(p.sensitivity));
    d.lag_rad.push_back(lag_u);
    d.w_mag.push_back(d.weighted ? p.sensitivity / p.sensitivity_uncertainty : 1.0);
    d.w_phase.push_back(d.weighted ? kRadToDeg / p.phase_lag_uncertainty_deg : 1.0);
  }
  return d;
}

struct Derived {
  double dc = 0, delay = 0, f3db = kInf, f90 = kNaN;
};

// Frequency in [lo, hi] where the model's total lag is 90°, or NaN.
double Phase90(ResponseModelKind kind, const std::vector<double>& x, double lo, double hi) {
  auto g = [&](double f) {
    double m = 0, lag = 0;
    response_internal::ModelLog(kind, x.data(), f, &m, &lag);
    return lag - kTwoPi / 4;
  };
  double glo = g(lo), ghi = g(hi);
  if (!(glo <= 0 && ghi >= 0)) return kNaN;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) < 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Derived DerivedOf(ResponseModelKind kind, const std::vector<double>& x, double f_min,
                  double f_max) {
  Derived r;
  r.dc = std::exp(x[0]);
  if (kind == ResponseModelKind::kDelay) {
    r.delay = x[1];
  } else {
    const double fn = x[1], z = x[2];
    r.delay = x[3] + z / (kTwoPi / 2 * fn);  // τ + 2ζ/ω_n
    const double q = 1 - 2 * z * z;
    r.f3db = fn * std::sqrt(q + std::sqrt(q * q + 1));
  }
  r.f90 = Phase90(kind, x, f_min, f_max);
  return r;
}

// u(y) = √(gᵀΣg) with g the central-difference gradient of y(x).
template <typename Fn>
double Propagate(const std::vector<double>& x, const Eigen::MatrixXd& cov, Fn&& y) {
  const int np = static_cast<int>(x.size());
  Eigen::VectorXd g(np);
  for (int j = 0; j < np; ++j) {
    const double h = 1e-6 * (x[j] != 0 ? std::abs(x[j]) : 1e-3);
    std::vector<double> xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    g(j) = (y(xp) - y(xm)) / (2 * h);
  }
  return std::sqrt(g.dot(cov * g));
}

ResponseModelFit Summarise(const Data& d, const CandidateFit& c) {
  ResponseModelFit f;
  f.kind = c.kind;
  f.converged = c.converged;
  f.message = c.message;
  const int np = static_cast<int>(c.x.size());
  const auto m = static_cast<double>(2 * d.size());
  f.chi2 = c.chi2;
  f.dof = static_cast<int>(2 * d.size()) - np;
  f.reduced_chi2 = f.dof > 0 ? c.chi2 / f.dof : kNaN;
  f.aic = d.weighted ? c.chi2 + 2 * np : m * std::log(c.chi2 / m) + 2 * np;
  // Without stated uncertainties the covariance is scaled by s² = χ²/ν.
  const double scale = d.weighted ? 1.0 : (f.dof > 0 ? f.reduced_chi2 : kNaN);
  const Eigen::MatrixXd cov = scale * c.cov;
  static const char* const kDelayNames[] = {"dc_sensitivity", "pure_delay_s"};
  static const char* const kLpNames[] = {"dc_sensitivity", "natural_frequency_hz", "damping_ratio",
                                         "pure_delay_s"};
  static const char* const kDelayUnits[] = {"sensitivity unit", "s"};
  static const char* const kLpUnits[] = {"sensitivity unit", "Hz", "1", "s"};
  const bool delay = c.kind == ResponseModelKind::kDelay;
  for (int j = 0; j < np; ++j) {
    double value = c.x[j], u = std::sqrt(cov(j, j));
    if (j == 0) {  // fitted as ln S0
      value = std::exp(c.x[0]);
      u *= value;
    }
    f.parameters.push_back(
        {delay ? kDelayNames[j] : kLpNames[j], delay ? kDelayUnits[j] : kLpUnits[j], value, u});
  }
  f.correlation.assign(np, std::vector<double>(np, kNaN));
  for (int a = 0; a < np; ++a) {
    for (int b = 0; b < np; ++b) f.correlation[a][b] = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
  }
  double sm = 0, sp = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    double ln_mag = 0, lag = 0;
    response_internal::ModelLog(c.kind, c.x.data(), d.f_hz[i], &ln_mag, &lag);
    sm += (d.ln_s[i] - ln_mag) * (d.ln_s[i] - ln_mag);
    const double e = response_internal::WrapRad(d.lag_rad[i] - lag);
    sp += e * e;
  }
  f.magnitude_residual_rms = std::sqrt(sm / static_cast<double>(d.size()));
  f.phase_residual_rms_deg = std::sqrt(sp / static_cast<double>(d.size())) * kRadToDeg;
  return f;
}

}  // namespace

const char* ResponseModelName(ResponseModelKind kind) {
  return kind == ResponseModelKind::kDelay ? "delay" : "lowpass2_delay";
}

Result<ResponseModelKind> ParseResponseModel(const std::string& name) {
  if (name == "delay") return ResponseModelKind::kDelay;
  if (name == "lowpass2_delay" || name == "lowpass2") return ResponseModelKind::kLowPass2Delay;
  return InvalidArgumentError(
      fmt::format("unknown response model '{}' (expected delay or lowpass2_delay)", name));
}

Status ResponseModelOptions::Validate() const {
  if (!(selection_alpha > 0 && selection_alpha < 1)) {
    return InvalidArgumentError(
        fmt::format("selection_alpha must be in (0, 1), got {}", selection_alpha));
  }
  if (!(reference_sensitivity_rel_uncertainty >= 0) ||
      !std::isfinite(reference_sensitivity_rel_uncertainty) ||
      !(reference_delay_uncertainty_s >= 0) || !std::isfinite(reference_delay_uncertainty_s)) {
    return InvalidArgumentError("reference uncertainties must be finite and >= 0");
  }
  if (max_iterations < 1) return InvalidArgumentError("max_iterations must be >= 1");
  return Status::Ok();
}

Result<ResponseModelResult> FitResponseModel(std::span<const ResponsePoint> points,
                                             const ResponseModelOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate().WithContext("ResponseModelOptions"));
  GYROCAL_ASSIGN_OR_RETURN(Data d, Prepare(points));
  ResponseModelResult res;
  res.effective_options = options;
  res.weighted = d.weighted;
  res.min_frequency_hz = d.f_hz.front();
  res.max_frequency_hz = d.f_hz.back();
  const bool lp_possible = d.size() >= 3;
  if (options.model == ResponseModelKind::kLowPass2Delay && !lp_possible) {
    return InvalidArgumentError(fmt::format(
        "lowpass2_delay has 4 parameters and needs at least 3 frequency points, got {}", d.size()));
  }
  const double tau_g0 = response_internal::PhaseSlopeDelay(d);
  const bool fit_delay = !options.model || *options.model == ResponseModelKind::kDelay;
  const bool fit_lp =
      lp_possible && (!options.model || *options.model == ResponseModelKind::kLowPass2Delay);
  CandidateFit delay, lp;
  if (fit_delay) {
    delay = response_internal::FitCandidate(
        d, ResponseModelKind::kDelay, {response_internal::DelayStart(d)}, options.max_iterations);
    res.candidates.push_back(Summarise(d, delay));
  }
  if (fit_lp) {
    lp = response_internal::FitCandidate(d, ResponseModelKind::kLowPass2Delay,
                                         response_internal::LowPassStarts(d, tau_g0),
                                         options.max_iterations);
    res.candidates.push_back(Summarise(d, lp));
  }
  if (!lp_possible && !options.model) {
    res.warnings.push_back("only 2 frequency points: lowpass2_delay (4 parameters) not tried");
  }

  // Selection.
  const CandidateFit* chosen = nullptr;
  if (options.model) {
    chosen = fit_delay ? &delay : &lp;
    res.selection = fmt::format("{}: chosen by the options", ResponseModelName(chosen->kind));
  } else {
    chosen = &delay;
    const bool lp_ok = fit_lp && lp.converged && !lp.at_bound && std::isfinite(lp.cov(0, 0));
    if (!fit_lp) {
      res.selection = "delay: too few points for lowpass2_delay";
    } else if (!lp_ok) {
      res.selection =
          fmt::format("delay: lowpass2_delay is not identified by these points ({})",
                      lp.at_bound ? "f_n or zeta ran to its bound"
                                  : (lp.converged ? "singular covariance" : "did not converge"));
    } else {
      const double dchi2 = std::max(0.0, delay.chi2 - lp.chi2);
      const double nu = static_cast<double>(2 * d.size()) - 4;
      double p = 0;
      if (d.weighted) {
        p = std::exp(-dchi2 / 2);
      } else {
        const double f = lp.chi2 > 0 ? (dchi2 / 2) / (lp.chi2 / nu) : kInf;
        p = std::pow(1 + 2 * f / nu, -nu / 2);
      }
      if (p < options.selection_alpha) {
        chosen = &lp;
        res.selection =
            fmt::format("lowpass2_delay: the nested test rejects delay (p = {:.3g} < alpha = {:g})",
                        p, options.selection_alpha);
      } else {
        res.selection = fmt::format(
            "delay: lowpass2_delay does not fit significantly better (p = {:.3g} >= alpha = {:g})",
            p, options.selection_alpha);
      }
    }
  }
  if (!chosen->converged) {
    res.warnings.push_back(fmt::format("the {} fit did not converge: {}",
                                       ResponseModelName(chosen->kind), chosen->message));
  }
  res.model = chosen->kind;
  const ResponseModelFit summary = Summarise(d, *chosen);
  res.parameters = summary.parameters;
  const double scale = d.weighted ? 1.0 : summary.reduced_chi2;
  const Eigen::MatrixXd cov = scale * chosen->cov;
  const double f_min = res.min_frequency_hz, f_max = res.max_frequency_hz;
  const std::vector<double>& x = chosen->x;
  const Derived dv = DerivedOf(chosen->kind, x, f_min, f_max);
  auto derived = [&](auto member) {
    return [&, member](const std::vector<double>& xx) {
      return DerivedOf(chosen->kind, xx, f_min, f_max).*member;
    };
  };
  res.dc_sensitivity = dv.dc;
  res.delay_s = dv.delay;
  const double u_dc = Propagate(x, cov, derived(&Derived::dc));
  const double u_delay = Propagate(x, cov, derived(&Derived::delay));
  const double fit_dof = d.weighted ? kInf : summary.dof;
  // With stated uncertainties, a chi2/dof clearly above 1 (the warning below) means the model
  // or the stated uncertainties do not describe the data: the covariance alone would claim
  // a precision the residuals contradict. A "model misfit" term u_fit·sqrt(chi2/dof − 1)
  // brings the combined fit uncertainty to u_fit·sqrt(chi2/dof) (the Birge ratio), as the
  // Allan noise fit does (docs/methods.md).
  const bool misfit =
      d.weighted && summary.dof > 0 && summary.reduced_chi2 > 1 + 3 * std::sqrt(2.0 / summary.dof);
  const double misfit_factor = misfit ? std::sqrt(summary.reduced_chi2 - 1) : 0;
  const std::string misfit_name =
      fmt::format("model misfit (chi2/dof = {:.3g})", misfit ? summary.reduced_chi2 : 0.0);
  res.dc_sensitivity_budget = UncertaintyBudget("dc_sensitivity", "sensitivity unit", dv.dc);
  res.dc_sensitivity_budget.Add("fit covariance", UncertaintyKind::kTypeA, u_dc, "sensitivity unit",
                                1, fit_dof);
  if (misfit) {
    res.dc_sensitivity_budget.Add(misfit_name, UncertaintyKind::kTypeA, u_dc * misfit_factor,
                                  "sensitivity unit", 1, summary.dof);
  }
  res.dc_sensitivity_budget.AddRelative("reference standard (sensitivity scale)",
                                        UncertaintyKind::kTypeB,
                                        options.reference_sensitivity_rel_uncertainty);
  res.delay_budget = UncertaintyBudget("delay", "s", dv.delay);
  res.delay_budget.Add("fit covariance", UncertaintyKind::kTypeA, u_delay, "s", 1, fit_dof);
  if (misfit) {
    res.delay_budget.Add(misfit_name, UncertaintyKind::kTypeA, u_delay * misfit_factor, "s", 1,
                         summary.dof);
  }
  res.delay_budget.Add("reference standard (timing)", UncertaintyKind::kTypeB,
                       options.reference_delay_uncertainty_s, "s", 1);
  res.dc_sensitivity_uncertainty = res.dc_sensitivity_budget.combined_standard_uncertainty();
  res.delay_uncertainty_s = res.delay_budget.combined_standard_uncertainty();

  res.bandwidth_3db_uncertainty_hz = kNaN;
  if (dv.f3db >= f_min && dv.f3db <= f_max) {
    res.bandwidth_3db_hz = dv.f3db;
    const double u = Propagate(x, cov, derived(&Derived::f3db));
    res.bandwidth_budget = UncertaintyBudget("bandwidth_3db", "Hz", dv.f3db);
    res.bandwidth_budget.Add("fit covariance", UncertaintyKind::kTypeA, u, "Hz", 1, fit_dof);
    if (misfit) {
      res.bandwidth_budget.Add(misfit_name, UncertaintyKind::kTypeA, u * misfit_factor, "Hz", 1,
                               summary.dof);
    }
    res.bandwidth_3db_uncertainty_hz = res.bandwidth_budget.combined_standard_uncertainty();
  } else if (dv.f3db > f_max) {
    res.bandwidth_lower_bound_hz = f_max;
  } else {
    res.warnings.push_back(fmt::format(
        "the fitted -3 dB point ({:.4g} Hz) lies below the lowest tested frequency {} Hz: not "
        "reported (never extrapolated)",
        dv.f3db, f_min));
  }
  res.phase_90deg_frequency_uncertainty_hz = kNaN;
  if (std::isfinite(dv.f90)) {
    res.phase_90deg_frequency_hz = dv.f90;
    res.phase_90deg_frequency_uncertainty_hz = Propagate(x, cov, derived(&Derived::f90));
  }

  for (std::size_t i = 0; i < d.size(); ++i) {
    double ln_mag = 0, lag = 0;
    response_internal::ModelLog(chosen->kind, x.data(), d.f_hz[i], &ln_mag, &lag);
    res.residuals.push_back(
        {.frequency_hz = d.f_hz[i],
         .magnitude_rel = d.ln_s[i] - ln_mag,
         .phase_deg = response_internal::WrapRad(d.lag_rad[i] - lag) * kRadToDeg,
         .model_sensitivity = std::exp(ln_mag),
         .model_phase_lag_deg = lag * kRadToDeg});
  }
  if (d.weighted && summary.dof > 0 &&
      summary.reduced_chi2 > 1 + 3 * std::sqrt(2.0 / summary.dof)) {
    res.warnings.push_back(fmt::format(
        "the {} model does not fit within the stated uncertainties (chi2/dof = {:.3g}, expected "
        "1 +- {:.2g}): its numbers may be biased; their uncertainties include a model-misfit "
        "term (x sqrt(chi2/dof))",
        ResponseModelName(res.model), summary.reduced_chi2, std::sqrt(2.0 / summary.dof)));
  }
  if (res.model == ResponseModelKind::kLowPass2Delay && x[1] > f_max) {
    res.warnings.push_back(fmt::format(
        "the tested band ends below f_n = {:.4g} Hz: f_n, zeta and the pure delay are strongly "
        "correlated there; delay_s (the low-frequency group delay) is the robust number",
        x[1]));
  }
  return res;
}

}  // namespace gyrocal::analysis
