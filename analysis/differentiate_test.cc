// Differentiation and the zero-phase low-pass: exactness, response, edge behaviour,
// half-sine peak bias (docs/methods.md §8.2) and noise amplification.
#include "gyrocal/analysis/differentiate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace gyrocal::analysis {
namespace {

constexpr double kPi = std::numbers::pi;

// Angle of a half-sine pulse from rest at τ = 0, deg.
double Angle(double a, double w, double tau) {
  if (tau <= 0) return 0;
  const double c = a * w / kPi;
  return tau >= w ? c * w + 2 * c * (tau - w) : c * (tau - w / kPi * std::sin(kPi * tau / w));
}

TEST(DifferentiateTest, CentralDifferencesAreExactOnQuadratics) {
  constexpr double kDt = 1e-3;
  std::vector<double> x(50);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = kDt * static_cast<double>(i);
    x[i] = 3 + 2 * t + 5 * t * t;
  }
  // Exact up to rounding: |x| ≈ 3, divided by 2Δt (1e-3) and Δt² (1e-6): 1e-12 and 1e-9.
  Result<std::vector<double>> d1 = Differentiate(x, kDt, 1);
  Result<std::vector<double>> d2 = Differentiate(x, kDt, 2);
  ASSERT_TRUE(d1.ok() && d2.ok());
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR((*d1)[i], 2 + 10 * kDt * static_cast<double>(i), 1e-10) << i;
    EXPECT_NEAR((*d2)[i], 10, 1e-7) << i;
  }
  EXPECT_FALSE(Differentiate(x, kDt, 3).ok());
  EXPECT_FALSE(Differentiate(x, 0.0, 1).ok());
}

TEST(DifferentiateTest, DftRouteHandlesThePostPulseRampAndMatchesCentralDifferences) {
  // 30 ms pulse at 100 kHz, record ending on the post-pulse ramp (the case where a DFT
  // without baseline removal rings through the record).
  constexpr double kDt = 1e-5, kA = 15000, kW = 0.03, kT0 = 0.05;
  std::vector<double> th(20000);
  for (std::size_t i = 0; i < th.size(); ++i) th[i] = Angle(kA, kW, kDt * i - kT0);
  Result<std::vector<double>> dft = Differentiate(th, kDt, 1, Differentiator::kDft);
  Result<std::vector<double>> cd = Differentiate(th, kDt, 1);
  ASSERT_TRUE(dft.ok() && cd.ok());
  const double fs = 1 / kDt, fc = 10 / kW;
  Result<std::vector<double>> a = ZeroPhaseLowPass(*dft, fs, fc);
  Result<std::vector<double>> b = ZeroPhaseLowPass(*cd, fs, fc);
  ASSERT_TRUE(a.ok() && b.ok());
  // Central differences err by Δt²/6·ω''' = Δt²/6·α'' ≤ Δt²/6·α̂(π/T)² (1.4e-6 deg/s
  // here); the DFT of a C² angle is exact to its 1/f⁴ tail. Both run through the same
  // filter, whose impulse response has L1 norm < 1.5 (Butterworth overshoot).
  // The DFT route leaves a Gibbs artefact at the record ends (the baseline matches value
  // and slope there, not curvature), which the low-pass settles within its 10/f_c of
  // padding: compare beyond that (docs/methods.md §8; the shock windows stay inside).
  const double bound = 1.5 * kDt * kDt / 6 * kA * std::pow(kPi / kW, 2);
  const double plateau = 2 * kA * kW / kPi;
  const auto edge = static_cast<std::size_t>(10 * fs / fc);
  for (std::size_t i = edge; i + edge < th.size(); ++i) {
    EXPECT_NEAR((*a)[i], (*b)[i], bound + 1e-9 * plateau) << i;
  }
  // On the plateau both read ω_end (far from the pulse edges, where the filter has settled).
  EXPECT_NEAR((*a)[15000], plateau, 1e-9 * plateau);
  EXPECT_NEAR((*a)[edge], 0, 1e-9 * plateau);
}

TEST(DifferentiateTest, LowPassHasUnitDcGainMinusSixDbAtCutoffAndNoEdgeTransient) {
  constexpr double kFs = 10000, kFc = 200;
  EXPECT_NEAR(ZeroPhaseLowPassGain(0, kFs, kFc), 1, 1e-12);
  EXPECT_NEAR(ZeroPhaseLowPassGain(kFc, kFs, kFc), 0.5, 1e-12);  // prewarped bilinear: exact
  EXPECT_LT(ZeroPhaseLowPassGain(4 * kFc, kFs, kFc), 1.6e-5);    // (1/4)^8 = 1.5e-5
  // A straight line passes unchanged, ends included (odd reflection + steady-state start).
  std::vector<double> line(3000);
  for (std::size_t i = 0; i < line.size(); ++i) line[i] = 2.5 - 0.01 * i;
  Result<std::vector<double>> y = ZeroPhaseLowPass(line, kFs, kFc);
  ASSERT_TRUE(y.ok());
  for (std::size_t i = 0; i < line.size(); ++i) EXPECT_NEAR((*y)[i], line[i], 1e-9) << i;
  // A sine at f_c comes out at half amplitude, in phase (zero phase).
  std::vector<double> s(20000);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = std::sin(2 * kPi * kFc * i / kFs);
  Result<std::vector<double>> z = ZeroPhaseLowPass(s, kFs, kFc);
  ASSERT_TRUE(z.ok());
  for (std::size_t i = 5000; i < 15000; ++i) EXPECT_NEAR((*z)[i], 0.5 * s[i], 1e-6) << i;
  EXPECT_FALSE(ZeroPhaseLowPass(s, kFs, 0.46 * kFs).ok());
}

TEST(DifferentiateTest, HalfSinePeakBiasAtTenOverTIsBelowOnePpm) {
  // docs/methods.md §8.2: zero-phase 4th-order Butterworth at f_c = 10/T, < 1 ppm.
  constexpr double kDt = 1e-5, kW = 5e-3, kA = 1000;
  std::vector<double> acc(4000);
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const double tau = kDt * i - 0.01;
    acc[i] = tau > 0 && tau < kW ? kA * std::sin(kPi * tau / kW) : 0;
  }
  Result<std::vector<double>> f = ZeroPhaseLowPass(acc, 1 / kDt, 10 / kW);
  ASSERT_TRUE(f.ok());
  const std::size_t mid = 1000 + 250;  // τ = T/2
  EXPECT_NEAR((*f)[mid] / kA - 1, 0, 1e-6);
}

TEST(DifferentiateTest, RateNoiseFollowsTheDifferentiatedWhiteNoiseFormula) {
  // White angle noise σ_θ → central differences → this filter: σ_ω² = (2π)² σ_θ²·(2/f_s)
  // ∫ f²|H|⁴ df, and for |H|² = 1/(1 + (f/f_c)⁸): ∫₀^∞ x²/(1 + x⁸)² dx =
  // (5/8)(π/8)/sin(3π/8) = 0.2657 (the ideal low-pass's 1/3 in the formula of
  // docs/validation.md §5.2).
  constexpr std::size_t kN = 400000;
  constexpr double kFs = 100000, kFc = 2000, kSigma = 1e-6;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd(0.0, kSigma);
  std::vector<double> th(kN);
  for (double& v : th) v = nd(rng);
  Result<std::vector<double>> d = Differentiate(th, 1 / kFs, 1);
  ASSERT_TRUE(d.ok());
  Result<std::vector<double>> f = ZeroPhaseLowPass(*d, kFs, kFc);
  ASSERT_TRUE(f.ok());
  double ss = 0;
  for (std::size_t i = 1000; i < kN - 1000; ++i) ss += (*f)[i] * (*f)[i];
  const double sd = std::sqrt(ss / (kN - 2000));
  const double integral = 5.0 / 8 * (kPi / 8) / std::sin(3 * kPi / 8);
  const double expected = 2 * kPi * kSigma * std::sqrt(2 * integral * std::pow(kFc, 3) / kFs);
  // Effective independent samples ≈ N·2B/f_s ≈ 14000: the sd estimate has relative sd
  // 1/sqrt(2·14000) = 0.6 %; the central difference's sin(ωΔt)/Δt response is within
  // (2π f_c/f_s)²/6 = 0.26 % of ω at f_c. 3 % is > 4 sd.
  EXPECT_NEAR(sd / expected, 1, 0.03);
}

}  // namespace
}  // namespace gyrocal::analysis
