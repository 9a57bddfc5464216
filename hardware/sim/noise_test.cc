#include "gyrocal/sim/noise.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "testing_allan.h"

namespace gyrocal::sim {
namespace {

// Every statistical tolerance is this many standard errors of the statistic (given with
// each check), so a correct model fails a check with probability < 1e-6.
constexpr double kSigmas = 5.0;

// Relative standard error of an Allan deviation estimate with `edf` degrees of freedom:
// the variance estimate is σ²·χ²_edf/edf, relative sd sqrt(2/edf), halved for the root.
double AdevRelativeSe(double edf) { return std::sqrt(1.0 / (2.0 * edf)); }

// SP 1065 EDF for an unknown mix of white, flicker and random-walk FM: the smallest of
// the three, so that the tolerance is conservative whatever the local noise type.
double ConservativeEdf(double n_phase, double m) {
  return std::min({testing::EdfWhiteFm(n_phase, m), testing::EdfFlickerFm(n_phase, m),
                   testing::EdfRandomWalkFm(n_phase, m)});
}

TEST(WhiteNoiseTest, VarianceAndMean) {
  constexpr double kSigma = 2.5;
  constexpr std::int64_t kN = 1 << 20;
  WhiteNoise noise(kSigma, 1);
  std::vector<double> x(kN);
  noise.Fill(x);
  double s1 = 0, s2 = 0;
  for (double v : x) {
    s1 += v;
    s2 += v * v;
  }
  const double mean = s1 / kN;
  const double var = s2 / kN - mean * mean;
  // SE of the mean σ/sqrt(n); of the sample variance σ²·sqrt(2/(n − 1)).
  EXPECT_NEAR(mean, 0.0, kSigmas * kSigma / std::sqrt(kN));
  EXPECT_NEAR(var, kSigma * kSigma, kSigmas * kSigma * kSigma * std::sqrt(2.0 / (kN - 1)));
  // Allan variance of white noise at τ = m·τ0 is σ²/m (white FM).
  for (std::int64_t m : {1, 10, 100}) {
    const double expected = kSigma * kSigma / m;
    const double edf = testing::EdfWhiteFm(kN + 1.0, static_cast<double>(m));
    EXPECT_NEAR(std::sqrt(testing::OverlappingAvar(x, m)) / std::sqrt(expected), 1.0,
                kSigmas * AdevRelativeSe(edf))
        << "m = " << m;
  }
}

TEST(RandomWalkTest, StartsAtInitialValueWithGaussianSteps) {
  constexpr double kStep = 0.3;
  constexpr std::int64_t kN = 1 << 20;
  RandomWalk walk(kStep, 2, 7.0);
  RandomWalk twin(kStep, 2, 7.0);
  std::vector<double> b(kN);
  walk.Fill(b);
  EXPECT_EQ(b[0], 7.0);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(twin.Next(), b[i]);  // Fill == Next
  double s1 = 0, s2 = 0;
  for (std::int64_t k = 1; k < kN; ++k) {
    const double d = b[k] - b[k - 1];
    s1 += d;
    s2 += d * d;
  }
  const double n = kN - 1.0;
  const double mean = s1 / n;
  // Increments are i.i.d. N(0, step²): SE of the mean and of the variance as for white.
  EXPECT_NEAR(mean, 0.0, kSigmas * kStep / std::sqrt(n));
  EXPECT_NEAR(s2 / n - mean * mean, kStep * kStep,
              kSigmas * kStep * kStep * std::sqrt(2.0 / (n - 1)));
  // Exact Allan variance of the discrete walk: step²·(2m² + 1)/(6m) (noise.h).
  for (std::int64_t m : {1, 10, 100}) {
    const double md = static_cast<double>(m);
    const double expected = kStep * kStep * (2 * md * md + 1) / (6 * md);
    EXPECT_NEAR(std::sqrt(testing::OverlappingAvar(b, m) / expected), 1.0,
                kSigmas * AdevRelativeSe(testing::EdfRandomWalkFm(kN + 1.0, md)))
        << "m = " << m;
  }
}

TEST(GaussMarkovTest, StartsStationary) {
  // x_0 across independent seeds must already have variance σ².
  constexpr double kSigma = 1.5;
  constexpr int kSeeds = 20000;
  double s1 = 0, s2 = 0;
  for (int seed = 0; seed < kSeeds; ++seed) {
    GaussMarkov gm(kSigma, 100.0, 0.01, DeriveSeed(seed, 9));
    const double x = gm.Next();
    s1 += x;
    s2 += x * x;
  }
  const double mean = s1 / kSeeds;
  EXPECT_NEAR(mean, 0.0, kSigmas * kSigma / std::sqrt(kSeeds));
  EXPECT_NEAR(s2 / kSeeds - mean * mean, kSigma * kSigma,
              kSigmas * kSigma * kSigma * std::sqrt(2.0 / (kSeeds - 1)));
}

TEST(GaussMarkovTest, VarianceAutocorrelationAndAllanVariance) {
  constexpr double kSigma = 2.0;
  constexpr double kDt = 0.01;
  constexpr double kTauC = 0.1;  // 10 samples
  constexpr std::int64_t kN = 1 << 21;
  GaussMarkov gm(kSigma, kTauC, kDt, 5);
  const double phi = std::exp(-kDt / kTauC);
  EXPECT_DOUBLE_EQ(gm.phi(), phi);
  std::vector<double> x(kN);
  gm.Fill(x);
  double s2 = 0, s11 = 0;
  for (std::int64_t k = 0; k < kN; ++k) {
    s2 += x[k] * x[k];
    if (k > 0) s11 += x[k] * x[k - 1];
  }
  const double var = s2 / kN;
  // AR(1): var(s²) ≈ (2σ⁴/n)(1 + φ²)/(1 − φ²); lag-1 autocorrelation SE sqrt((1 − φ²)/n)
  // (Bartlett's formula).
  EXPECT_NEAR(var / (kSigma * kSigma), 1.0,
              kSigmas * std::sqrt(2.0 / kN * (1 + phi * phi) / (1 - phi * phi)));
  EXPECT_NEAR(s11 / s2, phi, kSigmas * std::sqrt((1 - phi * phi) / kN));
  for (std::int64_t m : {1, 3, 10, 30, 100, 300}) {
    const double expected = SampledGaussMarkovAllanVariance(kSigma, kTauC, kDt, m);
    const double edf = ConservativeEdf(kN + 1.0, static_cast<double>(m));
    EXPECT_NEAR(std::sqrt(testing::OverlappingAvar(x, m) / expected), 1.0,
                kSigmas * AdevRelativeSe(edf))
        << "m = " << m;
  }
}

TEST(GaussMarkovAllanVarianceTest, PeakAndLimits) {
  // Peak of σ(τ)/σ at τ/Tc = 1.89262 with value 0.617364 (maximum of the closed form,
  // computed independently; docs/simulator.md "Noise processes" quotes it),
  // located on a grid of step 1e-4, where the peak is flat to 1e-8.
  double best_x = 0, best = 0;
  for (double x = 1.5; x < 2.5; x += 1e-4) {
    const double v = GaussMarkovAllanVariance(1.0, 1.0, x);
    if (v > best) best = v, best_x = x;
  }
  EXPECT_NEAR(best_x, 1.89262, 2e-4);
  EXPECT_NEAR(std::sqrt(best), 0.617364, 1e-6);
  // Limits 2σ²τ/(3Tc) and 2σ²Tc/τ; next-order terms are relative x·3/4 and 1.5/x.
  EXPECT_NEAR(GaussMarkovAllanVariance(2.0, 10.0, 1e-5) / (4 * 2 * 1e-6 / 3), 1.0, 1e-6);
  EXPECT_NEAR(GaussMarkovAllanVariance(2.0, 10.0, 1e7) / (4 * 2 * 1e-6), 1.0, 2e-6);
  // The series (x < 0.1) and the closed form meet without a step: both are accurate to
  // ~1e-14 there, the function's slope over 2e-12 relative in x is ≈ 2e-12.
  const double below = GaussMarkovAllanVariance(1.0, 1.0, 0.1 * (1 - 1e-12));
  const double above = GaussMarkovAllanVariance(1.0, 1.0, 0.1 * (1 + 1e-12));
  EXPECT_NEAR(above / below, 1.0, 1e-11);
}

TEST(GaussMarkovAllanVarianceTest, SampledFormula) {
  constexpr double kSigma = 3.0, kTauC = 2.0, kDt = 0.5;
  const double phi = std::exp(-kDt / kTauC);
  // m = 1: σ²(1) = (R_0 − R_1) = σ²(1 − φ).
  EXPECT_NEAR(SampledGaussMarkovAllanVariance(kSigma, kTauC, kDt, 1), kSigma * kSigma * (1 - phi),
              1e-14);
  // With Tc ≫ dt the sampled sequence approaches the continuous process: relative
  // difference O((dt/τ)²) ≈ 1e-6 at dt/Tc = 1e-3, τ = Tc.
  EXPECT_NEAR(SampledGaussMarkovAllanVariance(1.0, 1.0, 1e-3, 1000) /
                  GaussMarkovAllanVariance(1.0, 1.0, 1.0),
              1.0, 1e-5);
}

TEST(AngleQuantizerTest, AngleErrorStaysWithinHalfQuantum) {
  constexpr double kQ = 1e-3;
  constexpr std::int64_t kN = 1 << 20;
  AngleQuantizer quantizer(kQ);
  WhiteNoise noise(0.05 * kQ, 11);
  long double true_angle = 0, output_angle = 0;
  double max_error = 0;
  for (std::int64_t k = 0; k < kN; ++k) {
    const double d = 0.3137 * kQ + noise.Next();
    const double q = quantizer.Quantize(d);
    const double units = q / kQ;
    ASSERT_NEAR(units, std::round(units), 1e-9);  // whole quanta only
    true_angle += d;
    output_angle += q;
    max_error = std::max(max_error, static_cast<double>(std::abs(output_angle - true_angle)));
  }
  // Σq − ΣΔθ = −r_k with |r_k| <= Q/2; slack for the rounding of 1e6 double additions.
  EXPECT_LE(max_error, 0.5 * kQ * (1 + 1e-6));
  EXPECT_LE(std::abs(quantizer.residual()), 0.5 * kQ * (1 + 1e-12));
  EXPECT_DOUBLE_EQ(quantizer.IeeeQuantizationCoefficient(), kQ / std::sqrt(12.0));
}

TEST(AngleQuantizerTest, AllanDeviationHasTheIeeeQuantizationTerm) {
  // y_k = c + w_k per sample (τ0 = 1), σ_w = Q: enough noise per sample that the residuals
  // are independent and uniform (their correlation is ≈ exp(−2π²σ_w²/Q²) ≈ 3e-9). The
  // quantized record's AVAR exceeds the unquantized one by 3·Q_ieee²/τ² = Q²/(4m²).
  constexpr double kQ = 1.0;
  constexpr double kSigmaW = 1.0;
  constexpr std::int64_t kN = 1 << 22;
  WhiteNoise noise(kSigmaW, 13);
  AngleQuantizer quantizer(kQ, 0.0);
  std::vector<double> raw(kN), quantized(kN);
  for (std::int64_t k = 0; k < kN; ++k) {
    raw[k] = 0.3137 * kQ + noise.Next();
    quantized[k] = quantizer.Quantize(raw[k]);
  }
  const double q_ieee = quantizer.IeeeQuantizationCoefficient();
  for (std::int64_t m : {1, 2, 4}) {
    const double md = static_cast<double>(m);
    const double excess = testing::OverlappingAvar(quantized, m) - testing::OverlappingAvar(raw, m);
    // The excess is the mean over M ≈ n terms of Z = (2·D_u·D_e + D_e²)/(2m²), D_u and
    // D_e the second differences of the noise phase (var 2mσ_w²) and of the angle error
    // (var Q²/2, E[D_e⁴] = 0.6·Q⁴ for uniform errors). Var Z = (4mσ_w²Q² + 0.6Q⁴)/(4m⁴);
    // terms more than 2m apart are independent, so Var(mean) <= (4m + 1)·Var Z / M.
    const double var_z =
        (4 * md * kSigmaW * kSigmaW * kQ * kQ + 0.6 * kQ * kQ * kQ * kQ) / (4 * md * md * md * md);
    const double se = std::sqrt((4 * md + 1) * var_z / (kN - 2 * md));
    EXPECT_NEAR(excess, 3 * q_ieee * q_ieee / (md * md), kSigmas * se) << "m = " << m;
  }
}

}  // namespace
}  // namespace gyrocal::sim
