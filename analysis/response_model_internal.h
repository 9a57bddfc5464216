// Internal pieces of the response-model fit (response_model.h): the prepared data, the
// models' log response, start values and the Ceres fit of one candidate. Not installed.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "gyrocal/analysis/response_model.h"

namespace gyrocal::analysis::response_internal {

inline constexpr double kTwoPi = 6.283185307179586476925286766559;

// Points sorted by frequency, phase unwrapped (rad, lag positive), weights per residual.
struct Data {
  std::vector<double> f_hz, ln_s, lag_rad, w_mag, w_phase;
  bool weighted = false;
  std::size_t size() const { return f_hz.size(); }
};

// Parameter vectors: kDelay x = [ln S0, τ_s]; kLowPass2Delay x = [ln S0, f_n_hz, ζ, τ_s].
inline int NumParameters(ResponseModelKind k) { return k == ResponseModelKind::kDelay ? 2 : 4; }

// ln|H| and the phase lag (rad) at f of the model with NP parameters (2: delay,
// 4: low-pass + delay); compile-time so that autodiff never indexes past x.
template <int NP, typename T>
void ModelLogFixed(const T* x, double f_hz, T* ln_mag, T* lag_rad) {
  using std::atan2;
  using std::log;
  if constexpr (NP == 2) {
    *ln_mag = x[0];
    *lag_rad = kTwoPi * f_hz * x[1];
  } else {
    const T r = f_hz / x[1];
    const T re = 1.0 - r * r, im = 2.0 * x[2] * r;
    *ln_mag = x[0] - 0.5 * log(re * re + im * im);
    *lag_rad = atan2(im, re) + kTwoPi * f_hz * x[3];
  }
}

inline void ModelLog(ResponseModelKind kind, const double* x, double f_hz, double* ln_mag,
                     double* lag_rad) {
  if (kind == ResponseModelKind::kDelay) {
    ModelLogFixed<2>(x, f_hz, ln_mag, lag_rad);
  } else {
    ModelLogFixed<4>(x, f_hz, ln_mag, lag_rad);
  }
}

// Wraps to (−π, π].
inline double WrapRad(double a) {
  double w = std::remainder(a, kTwoPi);
  if (w <= -kTwoPi / 2) w += kTwoPi;
  return w;
}

// χ² of x (weighted squared log residuals, phase wrapped).
double Chi2(const Data& d, ResponseModelKind kind, const std::vector<double>& x);

// Start values: the delay model's linear LS (on the unwrapped phase), and for the
// low-pass the best of a Levy scan over τ plus a "roll-off beyond the band" start.
std::vector<double> DelayStart(const Data& d);
std::vector<std::vector<double>> LowPassStarts(const Data& d, double tau_g0_s);
// Low-frequency group delay from the phase slope over the lowest third of the band;
// also shifts d.lag_rad by a whole turn when the first points sit a turn off.
double PhaseSlopeDelay(Data& d);

struct CandidateFit {
  ResponseModelKind kind = ResponseModelKind::kDelay;
  std::vector<double> x;
  Eigen::MatrixXd cov;  // of x; NaN entries when JᵀWJ is singular
  double chi2 = 0;
  bool converged = false;
  bool at_bound = false;  // a parameter sits on its bound (not identified)
  std::string message;
};

// Ceres (Levenberg–Marquardt) from each start; the lowest χ² wins. Bounds for the
// low-pass: f_n ∈ [f_min/1000, 1000·f_max], ζ ∈ [1e-4, 20].
CandidateFit FitCandidate(const Data& d, ResponseModelKind kind,
                          const std::vector<std::vector<double>>& starts, int max_iterations);

}  // namespace gyrocal::analysis::response_internal
