// Rate-table scale factor: docs/methods.md §5.
//
// Input: one mean output U_i per rate step Ω_i (deg/s), both directions, each averaged
// over whole revolutions; repeated rates allowed.
//   K, B        least squares U = K·Ω + B over all steps, with standard uncertainties
//               from the residual variance (n − 2 degrees of freedom)
//   S_i         U_i / Ω_i (undefined at Ω_i = 0)
//   nonlinearity  max_i |U_i − (K·Ω_i + B)| / |K·Ω_max|, ppm of full-scale output
//   asymmetry   K₊, K₋ and b from one joint least-squares fit U = K₊·Ω₊ + K₋·Ω₋ + b
//               (Ω₊ = Ω for positive steps, else 0; Ω₋ likewise);
//               (K₊ − K₋) / ((K₊ + K₋)/2), ppm, with its standard uncertainty from the
//               fit's covariance (n − 3 dof). Exact for U = KΩ + c|Ω| + B (reads 2c/K).
//               Identifiable only with two or more distinct |Ω| or a zero-rate step.
//   per-rate asymmetry  |S'(+Ω) − S'(−Ω)| / |mean(S'(+Ω), S'(−Ω))|, percent, per |Ω| with
//               both signs, S' = (U − b)/Ω averaged over repeats (b of the joint fit)
//   polynomial  optional U = B + K₁Ω + K_a|Ω| + K₂Ω² + K₃Ω³ (chosen terms), with
//               standard uncertainties
//   repeatability  per rate with repeats: standard deviation of the outputs, and of the
//               sensitivity in ppm of the mean sensitivity
//
// Pure; thread-safe.
#pragma once

#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

struct RateStep {
  double rate_dps = 0;  // applied table rate Ω_i, deg/s
  double output = 0;    // mean DUT output U_i, DUT output unit
  // Standard uncertainty of U_i from the DUT's noise within the step (output unit) and its
  // degrees of freedom; NaN: not known. When every step states one, the fits' covariances
  // propagate these (docs/methods.md §5) instead of taking σ from the residuals, which
  // would count the DUT's nonlinearity as noise.
  double standard_error = std::numeric_limits<double>::quiet_NaN();
  double standard_error_dof = std::numeric_limits<double>::infinity();
};

struct RateScaleFactorOptions {
  // Steps whose rates differ by at most this are the same rate (repeats), deg/s.
  double same_rate_tolerance_dps = 1e-9;
  // Fit the polynomial model too.
  bool fit_polynomial = false;
  // Terms of the polynomial model beyond B + K₁Ω (used when fit_polynomial).
  bool poly_abs = true;     // K_a·|Ω|
  bool poly_square = true;  // K₂·Ω²
  bool poly_cube = true;    // K₃·Ω³
  // The rate reference's relative standard uncertainty (the table's certificate, k = 1):
  // every applied rate is Ω(1 + ε) with u(ε) this, so K carries it relatively (a component
  // of the scale factor's budget); 0: not stated, no component. `reference_name` names it
  // in the budget (e.g. the certificate number).
  double reference_rate_rel_uncertainty = 0;
  std::string reference_name;

  Status Validate() const;
};

struct RateStepReport {
  double rate_dps = 0;
  double output = 0;
  std::optional<double> sensitivity;  // U_i/Ω_i; empty at Ω_i = 0
  double residual = 0;                // U_i − (K·Ω_i + B), output unit
};

struct PerRateAsymmetry {
  double rate_dps = 0;  // |Ω|, deg/s
  double value = 0;     // percent
};

struct RateRepeatability {
  double rate_dps = 0;                        // Ω, deg/s (signed)
  int repeats = 0;                            // number of steps at this rate (>= 2)
  double output_mean = 0;                     // output unit
  double output_std = 0;                      // sample standard deviation, output unit
  std::optional<double> sensitivity_std_ppm;  // std of S_i / |mean S|, ppm; empty at Ω = 0
};

struct PolynomialTerm {
  std::string name;        // "bias", "k1", "k_abs", "k2", "k3"
  double value = 0;        // output unit / (deg/s)^power
  double uncertainty = 0;  // standard uncertainty (NaN with no residual dof)
};

struct PolynomialFit {
  std::vector<PolynomialTerm> terms;
  double residual_rms = 0;              // sqrt(Σ residual² / n), output unit
  int dof = 0;                          // n − number of terms
  std::optional<double> asymmetry_ppm;  // 2·K_a/K₁ when K_a is fitted
  // 2-norm condition number of the design matrix with each column scaled to unit length:
  // how nearly collinear the chosen terms are over these rates (1 = orthogonal). Noise
  // in U reaches the (scaled) coefficients amplified by up to this factor.
  double condition_number = 0;
};

struct RateScaleFactorResult {
  RateScaleFactorOptions effective_options;
  double scale_factor = 0;              // K, output unit per deg/s
  double scale_factor_uncertainty = 0;  // NaN when n == 2 (no residual dof)
  double bias = 0;                      // B, output unit
  double bias_uncertainty = 0;          // NaN when n == 2
  double residual_rms = 0;              // sqrt(Σ residual² / n), output unit
  int dof = 0;                          // n − 2
  double full_scale_rate_dps = 0;       // Ω_max = max |Ω_i|
  double nonlinearity_ppm = 0;
  // From the joint fit U = K₊·Ω₊ + K₋·Ω₋ + b; empty without steps in both directions, or
  // with one |Ω| per direction and no zero-rate step (not identifiable: a warning says so).
  std::optional<double> asymmetry_ppm;
  std::optional<double> asymmetry_uncertainty_ppm;       // standard; NaN when asymmetry_dof = 0
  int asymmetry_dof = 0;                                 // n − 3
  std::optional<double> scale_factor_positive;           // K₊
  std::optional<double> scale_factor_negative;           // K₋
  std::optional<double> asymmetry_bias;                  // b of the joint fit, output unit
  std::vector<RateStepReport> steps;                     // in input order
  std::vector<PerRateAsymmetry> per_rate_asymmetry_pct;  // ascending |Ω|
  std::vector<RateRepeatability> repeatability;          // ascending Ω; rates with repeats
  std::optional<PolynomialFit> polynomial;
  // Budgets (docs/methods.md §10): K — the fit's covariance (type A, n − 2 dof) and the
  // rate reference (type B, relative); B — the fit's covariance; the asymmetry — the joint
  // fit's covariance (a common relative rate error cancels in K₊/K₋). Combined standard
  // uncertainties with the coverage factor for 95 % at their effective degrees of freedom.
  UncertaintyBudget scale_factor_budget;
  UncertaintyBudget bias_budget;
  // The nonlinearity: the noise in the largest residual (a max of |residuals| read off noisy
  // steps is biased up by about its u when the true nonlinearity is not far above it);
  // no component (u not evaluated) with two steps and no stated noise.
  UncertaintyBudget nonlinearity_budget;
  std::optional<UncertaintyBudget> asymmetry_budget;
  std::vector<std::string> warnings;
};

// Errors: INVALID_ARGUMENT for invalid options, no steps, a non-finite value, fewer than
// two distinct rates, a zero scale factor, or a polynomial with more terms than distinct
// rates allow (or whose terms these rates cannot separate, e.g. k_abs with one sign).
Result<RateScaleFactorResult> AnalyzeRateScaleFactor(std::span<const RateStep> steps,
                                                     const RateScaleFactorOptions& options = {});

}  // namespace gyrocal::analysis
