// Estimators used by shock.cc (not installed, not public): the local half-sine fit,
// straight-line plateau fits, cubic interpolation and the least-squares time-shift fit.
// All work on uniformly sampled series, index i at time t0 + i·dt.
//
// Uncertainties are returned "per unit noise": the standard uncertainty the estimate
// would have if the residuals were white with unit standard deviation. The caller
// multiplies by the residual standard deviation it trusts (and, for filtered series,
// by the correlation inflation sqrt(f_s / (2·B_noise))).
//
// Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <span>

namespace gyrocal::analysis::shock_internal {

struct HalfSineFit {
  double amplitude = 0;  // a (signed like the pulse)
  double centre_s = 0;   // c, record time
  double width_s = 0;    // T
  double u_amplitude_unit = 0, u_centre_unit = 0, u_width_unit = 0;
  double residual_sd = 0;  // sqrt(Σ r² / (n − 3))
  std::size_t n_used = 0;
};

// Fits a·cos(π(t − c)/T) by Gauss–Newton to the contiguous run of samples around the
// extremum of sign·y in [search_lo, search_hi) where sign·y ≥ level·|extremum|
// (level = 0.5). Empty when fewer than 8 samples qualify or the iteration fails.
std::optional<HalfSineFit> FitHalfSine(std::span<const double> y, double t0, double dt,
                                       std::size_t search_lo, std::size_t search_hi, int sign,
                                       double level = 0.5);

struct LineFit {
  double value = 0;  // fitted line at `at`
  double slope = 0;  // per second
  double u_value_unit = 0, u_slope_unit = 0;
  double residual_sd = 0;  // sqrt(Σ r² / (n − 2))
  std::size_t n = 0;
};

// Least-squares straight line through y[first, first + count), evaluated at time `at`.
// count ≥ 3.
LineFit FitLine(std::span<const double> y, double t0, double dt, std::size_t first,
                std::size_t count, double at);

// Catmull–Rom (Keys, a = −1/2) cubic interpolation at fractional index u, and its
// derivative d/du; u must lie in [1, n − 2].
double Interpolate(std::span<const double> x, double u);
double InterpolateDerivative(std::span<const double> x, double u);

struct DelayFit {
  double delay_s = 0;
  double gain = 0;          // S
  double offset = 0;        // b
  double residual_sd = 0;   // sqrt(cost / (n − 3))
  double u_delay_unit = 0;  // sqrt([(JᵀJ)⁻¹]_dd), J = [−S·x'(t − d), x(t − d), 1]
  std::size_t n = 0;
};

// min over min_delay_s ≤ d ≤ max_delay_s of Σ_{i ∈ [fit_lo, fit_hi)} (y_i − S·x(t_i − d)
// − b)²: a grid of step ≤ grid_step_s, then Brent's method on the best grid cell. x and y
// share the grid; x(t_i − d) must be interior to x for every i and d (2 samples margin).
DelayFit FitDelay(std::span<const double> x, std::span<const double> y, double dt,
                  std::size_t fit_lo, std::size_t fit_hi, double min_delay_s, double max_delay_s,
                  double grid_step_s);

// Angle of an ideal half-sine pulse from rest at θ = 0 (deg for α̂ in deg/s²), τ = t − t_s.
double HalfSineAngle(double peak_dps2, double width_s, double tau_s);

}  // namespace gyrocal::analysis::shock_internal
