// Frequency-response model fit over a set of (f, |H|, phase lag) points:
// docs/methods.md §7.3.
//
// Candidate models (s = j2πf, ω_n = 2πf_n):
//   "delay"           H = S0·e^{−sτ}
//   "lowpass2_delay"  H = S0·ω_n²/(s² + 2ζω_n s + ω_n²)·e^{−sτ}
// Measured H_i = S_i·e^{−jΔφ_i} (Δφ the phase lag, output lagging > 0). Each model is fitted
// by Ceres on the log residual ln(H_i/H_model(f_i)): its real part is the relative
// magnitude error, its imaginary part the phase error in rad (wrapped to (−π, π]). Weights:
// 1/u_rel(S_i) and 1/u(Δφ_i) when the points carry uncertainties (covariance (JᵀWJ)⁻¹
// unscaled), else 1 and 1 (1 rad ≡ 1 relative) with the covariance scaled by
// s² = χ²/(2n − p). Starts: τ_g0 from the phase slope over the lowest third of the band;
// "lowpass2_delay" from Levy's linear LS on 1/(H·e^{sτ}) over a scan of τ ∈ [0, τ_g0].
//
// Selection (automatic): "lowpass2_delay" is chosen only when it converged to a
// physical solution (f_n > 0, ζ > 0) and the nested-model test rejects "delay" at
// `selection_alpha`: with stated uncertainties Δχ² = χ²_delay − χ²_lp2 against χ²(2),
// p = e^{−Δχ²/2}; without, F = (Δχ²/2)/(χ²_lp2/ν_lp2) against F(2, ν_lp2),
// p = (1 + 2F/ν)^{−ν/2}. Otherwise "delay".
//
// Derived: dc_sensitivity = S0; delay_s = low-frequency group delay τ + 2ζ/ω_n (τ for
// "delay"); f_3dB = f_n·√(1 − 2ζ² + √((1 − 2ζ²)² + 1)) reported only inside the tested
// range [f_min, f_max] (never extrapolated: above it, null with the lower bound f_max);
// f_−90° where the model's total phase lag reaches 90°, only inside the range. Their
// uncertainties: linear propagation of the parameter covariance (numerical gradients).
//
// Pure; thread-safe.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

struct ResponsePoint {
  double frequency_hz = 0;   // > 0
  double sensitivity = 0;    // |H|, > 0, any unit (the DC sensitivity comes out in it)
  double phase_lag_deg = 0;  // > 0: output lags; any branch (unwrapped internally)
  // Standard uncertainties; 0 = not given. Either every point gives both, or none does.
  double sensitivity_uncertainty = 0;    // sensitivity unit
  double phase_lag_uncertainty_deg = 0;  // deg
};

enum class ResponseModelKind { kDelay, kLowPass2Delay };

// "delay", "lowpass2_delay".
const char* ResponseModelName(ResponseModelKind kind);
// Inverse of ResponseModelName; INVALID_ARGUMENT otherwise.
Result<ResponseModelKind> ParseResponseModel(const std::string& name);

struct ResponseModelOptions {
  // Fit only this model; empty: fit both and choose (see the rule above).
  std::optional<ResponseModelKind> model;
  // Significance at which "delay" must be rejected before "lowpass2_delay" is chosen.
  double selection_alpha = 1e-3;
  // Common to all points (the reference standard, fully correlated): relative standard
  // uncertainty of the sensitivity scale (enters dc_sensitivity) and standard
  // uncertainty of a common time offset, s (enters delay_s). Type B; default 0.
  double reference_sensitivity_rel_uncertainty = 0;
  double reference_delay_uncertainty_s = 0;
  int max_iterations = 200;  // Ceres iterations per start

  Status Validate() const;
};

struct ModelParameter {
  std::string name;  // "dc_sensitivity", "pure_delay_s", "natural_frequency_hz", "damping_ratio"
  std::string unit;  // "sensitivity unit", "s", "Hz", "1"
  double value = 0;
  double uncertainty = 0;  // standard uncertainty; NaN when the fit cannot give one
};

// One candidate model's fit.
struct ResponseModelFit {
  ResponseModelKind kind = ResponseModelKind::kDelay;
  bool converged = false;
  std::string message;  // Ceres' termination message or why the model was rejected
  std::vector<ModelParameter> parameters;
  std::vector<std::vector<double>> correlation;  // of `parameters`, same order
  double chi2 = 0;                               // Σ weighted squared residuals
  int dof = 0;                                   // 2n − p
  double reduced_chi2 = 0;
  double aic = 0;  // χ² + 2p with stated uncertainties, else m·ln(χ²/m) + 2p, m = 2n
  double magnitude_residual_rms = 0;  // of ln(S_i/|H|), relative
  double phase_residual_rms_deg = 0;
};

struct ResponseResidual {
  double frequency_hz = 0;
  double magnitude_rel = 0;  // ln(S_i/|H_model|) ≈ relative magnitude error (measured − model)
  double phase_deg = 0;      // Δφ_i − Δφ_model, wrapped (measured − model)
  double model_sensitivity = 0;
  double model_phase_lag_deg = 0;
};

struct ResponseModelResult {
  ResponseModelOptions effective_options;
  ResponseModelKind model = ResponseModelKind::kDelay;
  std::string selection;      // one sentence: why this model
  bool weighted = false;      // points carried uncertainties
  double dc_sensitivity = 0;  // S0, sensitivity unit
  double dc_sensitivity_uncertainty = 0;
  double delay_s = 0;  // low-frequency group delay, s
  double delay_uncertainty_s = 0;
  std::optional<double> bandwidth_3db_hz;          // only inside the tested range
  double bandwidth_3db_uncertainty_hz = 0;         // NaN when bandwidth_3db_hz is empty
  std::optional<double> bandwidth_lower_bound_hz;  // f_max when the band stays within 3 dB
  std::optional<double> phase_90deg_frequency_hz;  // only inside the tested range
  double phase_90deg_frequency_uncertainty_hz = 0;
  double min_frequency_hz = 0;
  double max_frequency_hz = 0;
  std::vector<ModelParameter> parameters;   // the chosen model's own
  std::vector<ResponseResidual> residuals;  // ascending frequency
  std::vector<ResponseModelFit> candidates;
  UncertaintyBudget dc_sensitivity_budget;
  UncertaintyBudget delay_budget;
  UncertaintyBudget bandwidth_budget;  // empty (no components) when bandwidth_3db_hz is
  std::vector<std::string> warnings;
};

// Errors (INVALID_ARGUMENT): invalid options; fewer than 2 points (3 when
// "lowpass2_delay" is forced); a non-finite value, frequency ≤ 0 or sensitivity ≤ 0 (the
// 0-based point named); uncertainties given for some points only, or negative; fewer
// than 2 distinct frequencies; no model that converged.
Result<ResponseModelResult> FitResponseModel(std::span<const ResponsePoint> points,
                                             const ResponseModelOptions& options = {});

}  // namespace gyrocal::analysis
