// Joint fit of the IEEE Std 952-1997 Annex C noise model to an Allan variance curve.
//
//   σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)·B² + K²·τ/3 + R²·τ²/2
//
// Q quantization, N angle random walk, B bias instability, K rate random walk, R rate
// ramp. The fit is a weighted least squares in log space: the residual of point i is
// (ln model(τ_i) − ln σ̂²_i) / sqrt(2/edf_i), since ln of a χ²_edf/edf variate has
// variance ≈ 2/edf. Coefficients are constrained to be >= 0 (Ceres bounds on the
// variance-scale parameters a = (Q², N², B², K², R²)); a disabled term is held at 0.
// Uncertainties come from the Gauss–Newton covariance (JᵀJ)⁻¹ at the optimum, scaled by
// the reduced chi-square when that exceeds 1 (model mismatch). A parameter on its bound
// (a_j = 0) is held fixed for the covariance and the degrees of freedom; its uncertainty
// is the curvature of the chi-square profile along a_j (its marginal variance when freed
// alongside the free parameters). Coefficients are c_j = √a_j with σ_c = σ_a / (2c) (delta
// method), which fails near c = 0: such terms are reported as not resolved, with an upper
// limit instead. Adjacent Allan points are correlated (they share data); the fit treats
// them as independent, so uncertainties are indicative, not rigorous — docs/methods.md
// says so. The residual is not corrected for E[ln(χ²_ν/ν)] ≈ −1/ν: each point pulls the
// variance low by about 1/edf, which in units of σ grows with the number of low-EDF
// points carrying a term (about −0.35σ for the rate ramp on a quarter-octave grid in
// noise_fit_test.cc).
//
// Units ("native"): with rates in unit U and τ in seconds, Q is in U·s, N in U·√s, B in
// U, K in U/√s and R in U/s. Conversions to customary units happen in allan.cc.
//
// Pure; thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

enum class NoiseTerm : int {
  kQuantization = 0,
  kAngleRandomWalk = 1,
  kBiasInstability = 2,
  kRateRandomWalk = 3,
  kRateRamp = 4,
};
inline constexpr int kNumNoiseTerms = 5;

// "quantization", "angle_random_walk", "bias_instability", "rate_random_walk", "rate_ramp"
// (the JSON keys).
std::string_view NoiseTermKey(NoiseTerm term);

// One measured point of the Allan variance curve.
struct AvarPoint {
  double tau_s = 0;  // averaging time, s (> 0)
  double avar = 0;   // Allan variance, U² (> 0)
  double edf = 0;    // equivalent degrees of freedom of avar (> 0)
};

struct NoiseFitOptions {
  // Which terms take part in the fit; a disabled term is reported as not resolved.
  std::array<bool, kNumNoiseTerms> enabled = {true, true, true, true, true};
  // A term is resolved when its variance-scale estimate a is at least `resolve_sigma`
  // standard uncertainties σ_a above zero and it is the largest term at one measured τ or
  // more. No term is resolved when the points leave some enabled term undetermined.
  double resolve_sigma = 2.0;
  // Cap on Ceres iterations, summed over the solves of the active-set method.
  int max_iterations = 200;
  // The record the points come from: its sample period τ0 (s) and its number of phase
  // points M (samples + 1). When tau0_s > 0 every point's τ must be a whole multiple
  // m·τ0 with 1 <= m <= (M − 1)/2, and after the independent fit the fit is redone as
  // generalised least squares: the covariance of the log Allan points across τ under the
  // fitted model (OverlappingAvarCovariance, correlations and each point's EDF) and the
  // exact mean ψ(ν/2) − ln(ν/2) of ln(χ²_ν/ν), re-evaluated at each new fit for
  // `gls_rounds` rounds (docs/methods.md §4). With tau0_s = 0 the points are taken as
  // independent with log variance 2/edf.
  double tau0_s = 0;
  std::int64_t n_phase_points = 0;
  int gls_rounds = 6;

  // INVALID_ARGUMENT unless resolve_sigma is finite and > 0, max_iterations >= 1, at
  // least one term is enabled, tau0_s is finite and >= 0, and when tau0_s > 0,
  // n_phase_points >= 3 and gls_rounds >= 1.
  Status Validate() const;
};

struct NoiseCoefficient {
  double value = 0;  // native units (see header comment); 0 at the bound or disabled
  // Standard uncertainty, native units: σ_a / (2·value) (delta method), capped at √σ_a
  // (its value at c = √σ_a / 2, where the delta method has long failed; at value = 0 it
  // is the coefficient whose variance scale is one σ above zero). Meaningful as a
  // standard uncertainty only when resolved. NaN when disabled or not determined by the
  // data (e.g. fewer points than parameters).
  double uncertainty = 0;
  bool resolved = false;
  // √(max(a, 0) + 2·σ_a), native units: a rough one-sided (~97.7 %) bound on the variance
  // scale a mapped through √. Filled for every enabled term, meant for unresolved ones.
  // NaN when disabled or when σ_a is not determined by the data.
  double upper_limit = 0;
  // Measured τ range (s) where this term is the largest of the fitted terms; both NaN
  // when it is the largest nowhere.
  double dominant_tau_min_s = 0;
  double dominant_tau_max_s = 0;
  // The fitted variance-scale parameter a = value² (native units squared) and its
  // standard uncertainty σ_a (NaN as for `uncertainty`). Unlike `value`, a is
  // approximately normal near 0, so these are the numbers to combine or test against.
  double variance_scale = 0;
  double variance_scale_uncertainty = 0;
  // The estimate sits on the bound a = 0 (held fixed for the covariance and dof).
  bool at_lower_bound = false;
};

struct NoiseFitSummary {
  std::array<NoiseCoefficient, kNumNoiseTerms> terms;
  double chi2 = 0;                 // weighted sum of squared log residuals
  int dof = 0;                     // points − free parameters (enabled and not on the bound)
  double reduced_chi2 = 0;         // chi2 / dof (NaN when dof <= 0)
  bool covariance_scaled = false;  // uncertainties inflated by sqrt(reduced_chi2)
  // Ceres converged and no term on the bound would lower chi2 by growing (KKT).
  bool converged = false;
  int iterations = 0;  // Ceres iterations, all solves
  // Generalised least squares ran (NoiseFitOptions::tau0_s > 0) and converged: chi2,
  // dof and every uncertainty are those of the correlated fit; gls_rounds it took.
  bool generalized = false;
  int gls_rounds = 0;
  // When generalized: each point's EDF under the fitted model (same order as the points),
  // the ν of the weights.
  std::vector<double> model_edf;
  std::string message;  // Ceres termination message, or why a step was skipped
};

// Covariance (row-major, m.size() × m.size(), native units⁴) of the overlapping Allan
// variance estimates at averaging factors m (1 <= m_i <= (M − 1)/2) of a record of M =
// n_phase_points phase points sampled every tau0_s, when the rate is Gaussian noise with
// the IEEE 952 terms of variance scales a = (Q², N², B², K², R²) (native units², the
// ramp a deterministic line). Its diagonal is 2σ⁴/ν with ν the EDF of each point under
// that model. Exact sums over lags up to a span of 4096 samples, a Gauss–Legendre integral
// beyond (docs/methods.md §4). CHECK-fails on arguments out of range. Pure; thread-safe.
std::vector<double> OverlappingAvarCovariance(std::span<const std::int64_t> m,
                                              std::int64_t n_phase_points, double tau0_s,
                                              const std::array<double, kNumNoiseTerms>& a);

// Model Allan variance at τ for native coefficients {Q, N, B, K, R}.
double NoiseModelAvar(const std::array<double, kNumNoiseTerms>& coefficients, double tau_s);
// Contribution of one term at τ.
double NoiseTermAvar(NoiseTerm term, double coefficient, double tau_s);

// Errors: INVALID_ARGUMENT for options that fail Validate(), fewer than 2 points, a point
// with non-positive or non-finite τ, avar or edf, or two points with the same τ. Points
// may come in any order. With no more points than free parameters (dof <= 0) a result is
// still returned: reduced_chi2 is NaN and the covariance is not scaled.
Result<NoiseFitSummary> FitAllanNoise(std::span<const AvarPoint> points,
                                      const NoiseFitOptions& options = {});

}  // namespace gyrocal::analysis
