// Covariance of overlapping Allan variance estimates across τ under the IEEE 952 model
// (docs/methods.md §4, "Covariance of the Allan points").
//
// Each estimate is σ̂²_j = S_j / (2 τ_j² N_j), S_j = Σ_k d_{j,k}², d_{j,k} = X_{k+2m} −
// 2X_{k+m} + X_k, N_j = M − 2m_j. For Gaussian d with means μ_j (the rate ramp's line),
// Cov(d_{1,k}², d_{2,l}²) = 2c(l − k)² + 4μ₁μ₂c(l − k), c(Δ) = Cov(d_{1,k}, d_{2,k+Δ}), so
// Cov(S₁, S₂) = Σ_Δ n(Δ)·(2c(Δ)² + 4μ₁μ₂c(Δ)) with n(Δ) the number of pairs at lag Δ.
// c(Δ) = Σ_ij w_i w_j G(Δ + j·m₂ − i·m₁) with w = (1, −2, 1) and G the generalised
// autocovariance of the phase (exact for weights that annihilate lines), one per term:
//   angle random walk  −N²|t|/2          (Brownian phase)
//   bias instability   B²·t² ln|t|/(2π)  (flicker FM; AVAR (2 ln 2/π)·B² at every τ)
//   rate random walk   K²|t|³/12         (integrated Brownian rate)
//   quantization       Q² at lag 0 only  (white phase, per sample)
// each constant fixed by its Allan variance law in methods.md §4. For white FM, RRW and
// quantization c vanishes once the two filters no longer overlap; the flicker tail decays
// as Δ⁻² and is summed to 8 filter lengths (its square, Δ⁻⁴, leaves < 1e-4 beyond).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>

#include "gyrocal/analysis/noise_fit.h"
#include "gyrocal/common/check.h"

namespace gyrocal::analysis {
namespace {

constexpr double kW[3] = {1.0, -2.0, 1.0};
// Lags summed one by one up to this span; beyond it the sum over integer lags becomes an
// integral (Euler–Maclaurin: the difference is O(1/m²) relative, < 1e-6 there).
constexpr double kExactSpan = 4096;
// The flicker tail is followed this many filter lengths beyond the filters' overlap.
constexpr double kFlickerTailLengths = 8;

// 8-point Gauss–Legendre on [−1, 1].
constexpr std::array<double, 8> kGlX = {
    -0.9602898564975363, -0.7966664774136267, -0.5255324099163290, -0.1834346424956498,
    0.1834346424956498,  0.5255324099163290,  0.7966664774136267,  0.9602898564975363};
constexpr std::array<double, 8> kGlW = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                        0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                        0.2223810344533745, 0.1012285362903763};

struct Model {
  double q2, n2, b2, k2, ramp;  // a_Q, a_N, a_B, a_K (native units²) and R = √a_R
  double tau0;
};

// Continuous part of the phase's generalised autocovariance at a lag of t samples.
double G(const Model& md, double t_samples) {
  const double t = std::abs(t_samples) * md.tau0;
  double g = -0.5 * md.n2 * t + md.k2 * t * t * t / 12.0;
  if (t > 0 && md.b2 > 0) g += md.b2 * t * t * std::log(t) / (2 * std::numbers::pi);
  return g;
}

// c(Δ) without the quantization part.
double CrossCov(const Model& md, double m1, double m2, double lag) {
  double s = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) s += kW[i] * kW[j] * G(md, lag + j * m2 - i * m1);
  }
  return s;
}

// The quantization part of c(Δ) at an integer lag: Q² Σ w_i w_j [Δ = i·m₁ − j·m₂].
double QuantCov(const Model& md, std::int64_t m1, std::int64_t m2, std::int64_t lag) {
  if (md.q2 == 0) return 0;
  double s = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (i * m1 - j * m2 == lag) s += kW[i] * kW[j];
    }
  }
  return md.q2 * s;
}

// Pairs (k, k + Δ) with 0 <= k < n1 and 0 <= k + Δ < n2.
double Pairs(double n1, double n2, double lag) {
  return std::max(0.0, std::min(n1, n2 - lag) - std::max(0.0, -lag));
}

// Cov(S₁, S₂) for averaging factors m1, m2 of a record of n_points phase points.
double SumCovariance(const Model& md, std::int64_t m1, std::int64_t m2, std::int64_t n_points) {
  const double n1 = static_cast<double>(n_points - 2 * m1);
  const double n2 = static_cast<double>(n_points - 2 * m2);
  const double fm1 = static_cast<double>(m1);
  const double fm2 = static_cast<double>(m2);
  const double mu12 = md.ramp * md.ramp * std::pow(fm1 * md.tau0, 2) * std::pow(fm2 * md.tau0, 2);
  const double tail = md.b2 > 0 ? kFlickerTailLengths * std::max(fm1, fm2) : 0.0;
  const double lo = std::max(-2 * fm2 - tail, -(n1 - 1));
  const double hi = std::min(2 * fm1 + tail, n2 - 1);
  auto term = [&](double c, double pairs) { return pairs * (2 * c * c + 4 * mu12 * c); };
  double sum = 0;
  if (hi - lo <= kExactSpan) {
    for (auto lag = static_cast<std::int64_t>(std::ceil(lo)); lag <= static_cast<std::int64_t>(hi);
         ++lag) {
      const double fl = static_cast<double>(lag);
      sum += term(CrossCov(md, fm1, fm2, fl) + QuantCov(md, m1, m2, lag), Pairs(n1, n2, fl));
    }
    return sum;
  }
  // Integral over the lag, piecewise between the kinks of c (Δ = i·m₁ − j·m₂) and of the
  // pair count (0, n₂ − n₁), each piece graded geometrically towards both ends, where
  // the flicker kernel has its logarithmic singularities and its tail its steep part.
  std::vector<double> cuts = {lo, hi, 0.0, n2 - n1};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) cuts.push_back(i * fm1 - j * fm2);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  static constexpr double kGrades[] = {0.0,       1.0 / 64,  1.0 / 16, 1.0 / 8, 1.0 / 4,
                                       3.0 / 8,   1.0 / 2,   5.0 / 8,  3.0 / 4, 7.0 / 8,
                                       15.0 / 16, 63.0 / 64, 1.0};
  for (std::size_t p = 0; p + 1 < cuts.size(); ++p) {
    const double a = std::max(cuts[p], lo);
    const double b = std::min(cuts[p + 1], hi);
    if (!(b > a)) continue;
    for (std::size_t g = 0; g + 1 < std::size(kGrades); ++g) {
      const double x0 = a + (b - a) * kGrades[g];
      const double x1 = a + (b - a) * kGrades[g + 1];
      const double half = (x1 - x0) / 2;
      for (std::size_t q = 0; q < kGlX.size(); ++q) {
        const double lag = x0 + half * (1 + kGlX[q]);
        sum += half * kGlW[q] * term(CrossCov(md, fm1, fm2, lag), Pairs(n1, n2, lag));
      }
    }
  }
  // The quantization part sits at (at most) nine integer lags: add what it changes there.
  if (md.q2 > 0) {
    std::vector<std::int64_t> lags;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) lags.push_back(i * m1 - j * m2);
    }
    std::sort(lags.begin(), lags.end());
    lags.erase(std::unique(lags.begin(), lags.end()), lags.end());
    for (std::int64_t lag : lags) {
      const double fl = static_cast<double>(lag);
      if (fl < lo || fl > hi) continue;
      const double cq = QuantCov(md, m1, m2, lag);
      const double cc = CrossCov(md, fm1, fm2, fl);
      sum += Pairs(n1, n2, fl) * (2 * (2 * cc * cq + cq * cq) + 4 * mu12 * cq);
    }
  }
  return sum;
}

}  // namespace

std::vector<double> OverlappingAvarCovariance(std::span<const std::int64_t> m,
                                              std::int64_t n_phase_points, double tau0_s,
                                              const std::array<double, kNumNoiseTerms>& a) {
  const std::size_t n = m.size();
  for (std::int64_t mi : m) {
    GYROCAL_CHECK(mi >= 1 && 2 * mi <= n_phase_points - 1,
                  "OverlappingAvarCovariance: averaging factor out of range");
  }
  GYROCAL_CHECK(tau0_s > 0, "OverlappingAvarCovariance: tau0_s must be > 0");
  const Model md{a[0], a[1], a[2], a[3], std::sqrt(std::max(a[4], 0.0)), tau0_s};
  std::vector<double> cov(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i; j < n; ++j) {
      const double ti = static_cast<double>(m[i]) * tau0_s;
      const double tj = static_cast<double>(m[j]) * tau0_s;
      const double norm = 4 * ti * ti * tj * tj * static_cast<double>(n_phase_points - 2 * m[i]) *
                          static_cast<double>(n_phase_points - 2 * m[j]);
      cov[i * n + j] = cov[j * n + i] = SumCovariance(md, m[i], m[j], n_phase_points) / norm;
    }
  }
  return cov;
}

}  // namespace gyrocal::analysis
