#include "gyrocal/analysis/noise_fit.h"

#include <gtest/gtest.h>

#include "gyrocal/analysis/edf.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace gyrocal::analysis {
namespace {

using Coefficients = std::array<double, kNumNoiseTerms>;

constexpr int kQ = static_cast<int>(NoiseTerm::kQuantization);
constexpr int kN = static_cast<int>(NoiseTerm::kAngleRandomWalk);
constexpr int kB = static_cast<int>(NoiseTerm::kBiasInstability);
constexpr int kK = static_cast<int>(NoiseTerm::kRateRandomWalk);
constexpr int kR = static_cast<int>(NoiseTerm::kRateRamp);

// Native units with rates in deg/s (noise_fit.h): Q deg, N deg/√s, B deg/s, K deg/s/√s,
// R deg/s². Values in the tactical ranges of docs/simulator.md "Gyro presets".
constexpr double kDeg = 1.0;
constexpr double kQuant = 1.5e-6 * 180 / std::numbers::pi * kDeg;  // 1.5 µrad per LSB
constexpr double kArw = 0.02 / 60;                                 // 0.02 deg/√h
constexpr double kBias = 0.3 / 3600;                               // 0.3 deg/h
constexpr double kRrw = 0.5 / (3600 * 60);                         // 0.5 deg/h/√h
constexpr double kRrwHigh = 1.0 / (3600 * 60);                     // 1 deg/h/√h
constexpr double kRamp = 1.1 / (3600.0 * 3600);                    // 1.1 deg/h²

// Every term present and each the largest somewhere on the grid below.
constexpr Coefficients kAllFive = {kQuant, kArw, kBias, kRrwHigh, kRamp};
constexpr Coefficients kArwOnly = {0, kArw, 0, 0, 0};
constexpr Coefficients kTacticalFog = {0, kArw, kBias, kRrw, 0};
constexpr Coefficients kQuantAndArw = {kQuant, kArw, 0, 0, 0};

// The record behind the simulated curves: 10^7 samples at 100 Hz.
constexpr double kSampleRateHz = 100;
constexpr double kNumSamples = 1e7;

// EDF of the overlapping Allan variance for white FM noise, NIST SP 1065 Table 5, with
// N = samples + 1 phase points and m = τ·f.
double WhiteFmEdf(double tau_s) {
  const double n = kNumSamples + 1;
  const double m = tau_s * kSampleRateHz;
  return (3 * (n - 1) / (2 * m) - 2 * (n - 2) / n) * 4 * m * m / (4 * m * m + 5);
}

// τ = 0.01 s · 2^(k / per_octave), up to 10^4 s.
std::vector<double> Taus(int per_octave = 1) {
  std::vector<double> taus;
  for (int k = 0;; ++k) {
    const double tau = 0.01 * std::exp2(static_cast<double>(k) / per_octave);
    if (tau > 1e4) break;
    taus.push_back(tau);
  }
  return taus;
}

std::vector<AvarPoint> ExactCurve(const Coefficients& c, int per_octave = 1) {
  std::vector<AvarPoint> points;
  for (double tau : Taus(per_octave))
    points.push_back({tau, NoiseModelAvar(c, tau), WhiteFmEdf(tau)});
  return points;
}

// The sampling distribution of an Allan variance estimate: avar · χ²_edf / edf, i.e. a
// gamma variate with shape edf/2 and scale 2/edf. Points are drawn independently, which
// is what the fit assumes.
std::vector<AvarPoint> Perturbed(std::vector<AvarPoint> points, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (AvarPoint& p : points) {
    std::gamma_distribution<double> chi2_over_edf(p.edf / 2, 2 / p.edf);
    p.avar *= chi2_over_edf(rng);
  }
  return points;
}

double Chi2(std::span<const AvarPoint> points, const Coefficients& c) {
  double chi2 = 0;
  for (const AvarPoint& p : points) {
    const double r = std::log(NoiseModelAvar(c, p.tau_s) / p.avar);
    chi2 += p.edf / 2 * r * r;
  }
  return chi2;
}

Coefficients Values(const NoiseFitSummary& s) {
  Coefficients c{};
  for (int j = 0; j < kNumNoiseTerms; ++j) c[j] = s.terms[j].value;
  return c;
}

// ψ(x) by recurrence up to x >= 6 and the asymptotic series (error < 1e-12 there).
double Digamma(double x) {
  double r = 0;
  for (; x < 6; x += 1) r -= 1 / x;
  const double f = 1 / (x * x);
  return r + std::log(x) - 0.5 / x -
         f * (1.0 / 12 - f * (1.0 / 120 - f * (1.0 / 252 - f * (1.0 / 240 - f / 132))));
}

NoiseFitSummary FitOrDie(std::span<const AvarPoint> points, const NoiseFitOptions& options = {}) {
  Result<NoiseFitSummary> r = FitAllanNoise(points, options);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : NoiseFitSummary{};
}

TEST(NoiseFitTest, TermKeysAreTheJsonKeys) {
  EXPECT_EQ(NoiseTermKey(NoiseTerm::kQuantization), "quantization");
  EXPECT_EQ(NoiseTermKey(NoiseTerm::kAngleRandomWalk), "angle_random_walk");
  EXPECT_EQ(NoiseTermKey(NoiseTerm::kBiasInstability), "bias_instability");
  EXPECT_EQ(NoiseTermKey(NoiseTerm::kRateRandomWalk), "rate_random_walk");
  EXPECT_EQ(NoiseTermKey(NoiseTerm::kRateRamp), "rate_ramp");
}

TEST(NoiseFitTest, TermAvarsFollowIeee952ReadOffs) {
  // Each read-off is one product or quotient of exact inputs: a few ulps.
  constexpr double kUlps = 8 * std::numeric_limits<double>::epsilon();
  const double c = 0.37;
  // σ(√3 s) = Q, σ(1 s) = N, σ(3 s) = K, σ(√2 s) = R, flat (2 ln2/π)·B² (IEEE 952 C).
  EXPECT_NEAR(NoiseTermAvar(NoiseTerm::kQuantization, c, std::sqrt(3.0)), c * c, kUlps * c * c);
  EXPECT_NEAR(NoiseTermAvar(NoiseTerm::kAngleRandomWalk, c, 1.0), c * c, kUlps * c * c);
  EXPECT_NEAR(NoiseTermAvar(NoiseTerm::kRateRandomWalk, c, 3.0), c * c, kUlps * c * c);
  EXPECT_NEAR(NoiseTermAvar(NoiseTerm::kRateRamp, c, std::sqrt(2.0)), c * c, kUlps * c * c);
  const double flat = 2 * std::numbers::ln2 / std::numbers::pi * c * c;
  for (double tau : {0.01, 1.0, 1e4}) {
    EXPECT_NEAR(NoiseTermAvar(NoiseTerm::kBiasInstability, c, tau), flat, kUlps * flat);
  }
  const double tau = 7.0;
  double sum = 0;
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    sum += NoiseTermAvar(static_cast<NoiseTerm>(j), kAllFive[j], tau);
  }
  EXPECT_NEAR(NoiseModelAvar(kAllFive, tau), sum, kUlps * sum);
}

// Exact model curves: the global optimum is the truth with chi2 = 0. The solver stops at
// a relative step of 1e-14 and is then Newton-polished to the gradient's roundoff floor
// (~1e-16 relative residuals through a Jacobian with condition number up to ~1e4 on the
// scaled parameters), so 1e-6 leaves orders of magnitude of margin.
constexpr double kExactRelTol = 1e-6;

TEST(NoiseFitTest, RecoversExactModelCurves) {
  const std::vector<std::pair<std::string, Coefficients>> sets = {
      {"all five", kAllFive},
      {"ARW only", kArwOnly},
      {"tactical FOG N+B+K", kTacticalFog},
      {"Q+N", kQuantAndArw}};
  for (const auto& [name, truth] : sets) {
    SCOPED_TRACE(name);
    const std::vector<AvarPoint> curve = ExactCurve(truth);
    const NoiseFitSummary s = FitOrDie(curve);
    EXPECT_TRUE(s.converged) << s.message;
    EXPECT_FALSE(s.message.empty());
    EXPECT_FALSE(s.covariance_scaled);
    EXPECT_LE(s.chi2, kExactRelTol * kExactRelTol);
    int free_params = 0;
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      SCOPED_TRACE(std::string(NoiseTermKey(static_cast<NoiseTerm>(j))));
      const NoiseCoefficient& t = s.terms[j];
      if (!t.at_lower_bound) ++free_params;
      if (truth[j] > 0) {
        EXPECT_NEAR(t.value, truth[j], kExactRelTol * truth[j]);
        EXPECT_TRUE(t.resolved);
        EXPECT_GT(t.uncertainty, 0);
        EXPECT_NEAR(t.variance_scale, t.value * t.value, kExactRelTol * t.variance_scale);
      } else {
        EXPECT_FALSE(t.resolved);
        // A term absent from the truth must stay invisible on the curve.
        for (const AvarPoint& p : curve) {
          EXPECT_LE(NoiseTermAvar(static_cast<NoiseTerm>(j), t.value, p.tau_s),
                    kExactRelTol * p.avar);
        }
      }
    }
    EXPECT_EQ(s.dof, static_cast<int>(curve.size()) - free_params);
    EXPECT_DOUBLE_EQ(s.reduced_chi2, s.chi2 / s.dof);
  }
}

TEST(NoiseFitTest, ResultDoesNotDependOnPointOrder) {
  // Only the order of floating-point sums changes: ~1e-16 relative, amplified by the
  // conditioning of the scaled problem (< 1e4): 1e-9 is generous.
  constexpr double kOrderRelTol = 1e-9;
  const std::vector<AvarPoint> curve = Perturbed(ExactCurve(kAllFive), 11);
  std::vector<AvarPoint> reversed(curve.rbegin(), curve.rend());
  const NoiseFitSummary a = FitOrDie(curve);
  const NoiseFitSummary b = FitOrDie(reversed);
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    EXPECT_NEAR(b.terms[j].value, a.terms[j].value, kOrderRelTol * a.terms[j].value);
    EXPECT_EQ(b.terms[j].resolved, a.terms[j].resolved);
  }
}

// Optimality on noisy curves checks the analytic Jacobian, the bound handling (a term
// that starts at zero in the NNLS guess must still be able to grow) and that chi2 is the
// documented objective. A step of 1% of σ_a changes chi2 by ~1e-4 when the point is a
// minimum; a first-order error would show as a decrease. The chi2 evaluation itself
// carries ~1e-13 relative roundoff.
TEST(NoiseFitTest, SolutionSatisfiesOptimalityConditions) {
  constexpr double kStepInSigma = 0.01;
  constexpr double kChi2RelTol = 1e-9;
  for (const Coefficients& truth : {kAllFive, kArwOnly, kTacticalFog, kQuantAndArw}) {
    // 25 seeds: on curves with terms absent from the truth, the NNLS guess leaves a
    // term at zero that the log fit wants positive in about one seed in ten.
    for (std::uint64_t seed = 1; seed <= 25; ++seed) {
      const std::vector<AvarPoint> curve = Perturbed(ExactCurve(truth), seed);
      const NoiseFitSummary s = FitOrDie(curve);
      ASSERT_TRUE(s.converged) << s.message;
      const double chi2 = Chi2(curve, Values(s));
      EXPECT_NEAR(s.chi2, chi2, kChi2RelTol * chi2);
      for (int j = 0; j < kNumNoiseTerms; ++j) {
        const NoiseCoefficient& t = s.terms[j];
        ASSERT_TRUE(std::isfinite(t.variance_scale_uncertainty));
        const double step = kStepInSigma * t.variance_scale_uncertainty;
        for (double sign : {+1.0, -1.0}) {
          if (t.at_lower_bound && sign < 0) continue;  // infeasible direction
          Coefficients c = Values(s);
          c[j] = std::sqrt(t.variance_scale + sign * step);
          EXPECT_GE(Chi2(curve, c), chi2 * (1 - kChi2RelTol))
              << "term " << j << " seed " << seed << " sign " << sign;
        }
      }
    }
  }
}

// Coverage. Each fit reports σ_c for its own noisy curve; over many seeds the normalized
// errors z = (ĉ − c)/σ_c of resolved terms should have mean ≈ the known bias and std ≈ 1.
// The grids are chosen so every term is resolved by a wide margin (a/σ_a ≥ 6 on the exact
// curve), which makes the selection by the resolved rule negligible.
struct CoverageCase {
  std::string name;
  Coefficients truth;
  int per_octave;
  std::array<bool, kNumNoiseTerms> enabled;
};

TEST(NoiseFitTest, ReportedUncertaintiesCoverTheScatter) {
  constexpr int kSeeds = 1000;
  // Sampling error of a mean of kSeeds unit-variance draws, and of their std
  // (≈ 1/√(2·kSeeds) for a near-normal variate); bounds are 4 of these.
  const double se_mean = 1 / std::sqrt(static_cast<double>(kSeeds));
  const double se_std = 1 / std::sqrt(2.0 * kSeeds);
  // Known approximations, from theory:
  // - E[ln(χ²_ν/ν)] = ψ(ν/2) − ln(ν/2) ≈ −1/ν biases the log fit; its effect is computed
  //   by fitting the exact curve shifted by that expectation (first-order bias).
  // - Delta method: E[√â] ≈ √a (1 − σ_a²/(8a²)), a bias of −σ_a/(4a) in units of σ_c.
  // - Var[ln(χ²_ν/ν)] = ψ'(ν/2) exceeds the 2/ν the weights assume by ≤ 8 % at the
  //   smallest EDF here (≈ 13): std up to 4 % high.
  // - Covariances are inflated by chi2/dof when that exceeds 1, which shrinks the std
  //   to √E[min(1, dof/χ²_dof)] (≈ 0.95 at dof 17, 0.98 at dof 72); computed below.
  constexpr double kLogVarianceExcess = 1.04;
  const std::vector<CoverageCase> cases = {
      {"all five, quarter-octave grid", kAllFive, 4, {true, true, true, true, true}},
      {"tactical FOG, N+B+K enabled", kTacticalFog, 1, {false, true, true, true, false}}};
  for (const CoverageCase& cc : cases) {
    SCOPED_TRACE(cc.name);
    NoiseFitOptions options;
    options.enabled = cc.enabled;
    const std::vector<AvarPoint> exact = ExactCurve(cc.truth, cc.per_octave);
    const NoiseFitSummary at_truth = FitOrDie(exact, options);
    std::vector<AvarPoint> log_biased = exact;
    for (AvarPoint& p : log_biased) p.avar *= std::exp(Digamma(p.edf / 2) - std::log(p.edf / 2));
    const NoiseFitSummary biased = FitOrDie(log_biased, options);

    const int dof = at_truth.dof;
    std::mt19937_64 rng(7);
    std::chi_squared_distribution<double> chi2_dof(dof);
    double shrink = 0;
    constexpr int kShrinkDraws = 200000;  // MC error ~1e-3
    for (int i = 0; i < kShrinkDraws; ++i) shrink += std::min(1.0, dof / chi2_dof(rng));
    const double expected_std = std::sqrt(shrink / kShrinkDraws);

    std::array<double, kNumNoiseTerms> sum{}, sum2{};
    std::array<int, kNumNoiseTerms> count{};
    for (int seed = 0; seed < kSeeds; ++seed) {
      const NoiseFitSummary s = FitOrDie(Perturbed(exact, 1000 + seed), options);
      for (int j = 0; j < kNumNoiseTerms; ++j) {
        if (!s.terms[j].resolved || cc.truth[j] == 0) continue;
        const double z = (s.terms[j].value - cc.truth[j]) / s.terms[j].uncertainty;
        sum[j] += z;
        sum2[j] += z * z;
        ++count[j];
      }
    }
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      if (cc.truth[j] == 0) continue;
      SCOPED_TRACE(std::string(NoiseTermKey(static_cast<NoiseTerm>(j))));
      const NoiseCoefficient& t = at_truth.terms[j];
      const double a_over_sigma = t.variance_scale / t.variance_scale_uncertainty;
      ASSERT_GE(a_over_sigma, 6.0) << "case must resolve every term by a wide margin";
      // P(â < 2σ_a) at a ≥ 6σ_a is < 1e-4: every seed should resolve the term.
      EXPECT_GE(count[j], kSeeds - 2);
      const double mean = sum[j] / count[j];
      const double std = std::sqrt(sum2[j] / count[j] - mean * mean);
      const double log_bias = (biased.terms[j].value - cc.truth[j]) / t.uncertainty;
      const double delta_bias = 1 / (4 * a_over_sigma);
      EXPECT_NEAR(mean, log_bias, 4 * se_mean + delta_bias);
      EXPECT_GE(std, expected_std - 4 * se_std);
      EXPECT_LE(std, expected_std * kLogVarianceExcess + 4 * se_std);
      RecordProperty(cc.name + " " + std::string(NoiseTermKey(static_cast<NoiseTerm>(j))),
                     "mean " + std::to_string(mean) + " (predicted " + std::to_string(log_bias) +
                         ") std " + std::to_string(std) + " (predicted " +
                         std::to_string(expected_std) + ")");
    }
  }
}

// Multiplying every EDF by 4 multiplies chi2 by 4 and divides the unscaled standard
// uncertainties by 2 (the weights are √(edf/2)); the estimates do not move. When chi2/dof
// exceeds 1 in both fits the covariance is inflated by chi2/dof, so the reported
// uncertainties stay the same; when it stays below 1 in both they halve.
TEST(NoiseFitTest, CovarianceIsScaledByReducedChiSquareAboveOne) {
  // Same problem up to a uniform weight: the solutions agree to the roundoff floor.
  constexpr double kRelTol = 1e-9;
  int scaled_cases = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    std::vector<AvarPoint> curve = Perturbed(ExactCurve(kTacticalFog), seed);
    NoiseFitOptions options;
    options.enabled = {false, true, true, true, false};
    const NoiseFitSummary a = FitOrDie(curve, options);
    for (AvarPoint& p : curve) p.edf *= 4;
    const NoiseFitSummary b = FitOrDie(curve, options);
    SCOPED_TRACE("seed " + std::to_string(seed));
    ASSERT_NEAR(b.chi2, 4 * a.chi2, kRelTol * 4 * a.chi2);
    double expected_ratio = 0;
    if (a.reduced_chi2 > 1) {
      EXPECT_TRUE(a.covariance_scaled);
      EXPECT_TRUE(b.covariance_scaled);
      expected_ratio = 1;
      ++scaled_cases;
    } else if (b.reduced_chi2 < 1) {
      EXPECT_FALSE(a.covariance_scaled);
      EXPECT_FALSE(b.covariance_scaled);
      expected_ratio = 0.5;
    } else {
      continue;  // chi2/dof in (1/4, 1]: only the second fit is scaled
    }
    for (int j : {kN, kB, kK}) {
      EXPECT_NEAR(b.terms[j].value, a.terms[j].value, kRelTol * a.terms[j].value);
      EXPECT_NEAR(b.terms[j].uncertainty, expected_ratio * a.terms[j].uncertainty,
                  kRelTol * a.terms[j].uncertainty);
    }
  }
  // Chi2/dof > 1 happens about half the time, < 1/4 practically never with dof 17, so
  // the exact curve (chi2 = 0) covers the unscaled branch.
  EXPECT_GT(scaled_cases, 0);
  std::vector<AvarPoint> exact = ExactCurve(kTacticalFog);
  const NoiseFitSummary a = FitOrDie(exact);
  for (AvarPoint& p : exact) p.edf *= 4;
  const NoiseFitSummary b = FitOrDie(exact);
  EXPECT_FALSE(b.covariance_scaled);
  EXPECT_NEAR(b.terms[kN].uncertainty, 0.5 * a.terms[kN].uncertainty,
              kRelTol * a.terms[kN].uncertainty);
}

TEST(NoiseFitTest, FixedSeedResolvedTermsWithinFourSigma) {
  // 4σ: a false alarm per term of 6e-5 for a normal error.
  constexpr double kSigmas = 4;
  for (const Coefficients& truth : {kAllFive, kTacticalFog, kQuantAndArw}) {
    const NoiseFitSummary s = FitOrDie(Perturbed(ExactCurve(truth), 42));
    EXPECT_TRUE(s.converged) << s.message;
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      const NoiseCoefficient& t = s.terms[j];
      if (!t.resolved) continue;
      EXPECT_NEAR(t.value, truth[j], kSigmas * t.uncertainty) << "term " << j;
    }
    EXPECT_TRUE(s.terms[kN].resolved);
  }
}

TEST(NoiseFitTest, WhiteNoiseCurveLeavesOtherTermsUnresolvedWithUpperLimits) {
  const std::vector<AvarPoint> curve = ExactCurve(kArwOnly);
  const NoiseFitSummary s = FitOrDie(curve);
  ASSERT_TRUE(s.converged) << s.message;
  EXPECT_TRUE(s.terms[kN].resolved);
  EXPECT_EQ(s.terms[kN].dominant_tau_min_s, curve.front().tau_s);
  EXPECT_EQ(s.terms[kN].dominant_tau_max_s, curve.back().tau_s);
  EXPECT_EQ(s.dof, static_cast<int>(curve.size()) - 1);
  // The documented limit √(2σ_a), σ_a² the profile variance of a_j with N free. On the
  // exact curve the model equals the data, so in variance-scale units
  // J_ij = sqrt(edf_i/2)·f_j(τ_i)/avar_i and σ_a² = [(JᵀJ)⁻¹]_jj over {N, j}; reduced chi2
  // is 0, so nothing is scaled. The fit inverts a column-scaled SVD of the same matrix:
  // agreement to roundoff times its condition number (≤ 1e6 here).
  constexpr double kLimitRelTol = 1e-8;
  for (int j : {kQ, kB, kK, kR}) {
    SCOPED_TRACE(std::string(NoiseTermKey(static_cast<NoiseTerm>(j))));
    const NoiseCoefficient& t = s.terms[j];
    EXPECT_FALSE(t.resolved);
    EXPECT_TRUE(t.at_lower_bound);
    EXPECT_EQ(t.value, 0);
    EXPECT_TRUE(std::isnan(t.dominant_tau_min_s));
    EXPECT_TRUE(std::isnan(t.dominant_tau_max_s));
    ASSERT_TRUE(std::isfinite(t.upper_limit));
    EXPECT_GT(t.upper_limit, 0);
    double hjj = 0, hjn = 0, hnn = 0;
    for (const AvarPoint& p : curve) {
      const double w2 = p.edf / 2 / (p.avar * p.avar);
      const double fj = NoiseTermAvar(static_cast<NoiseTerm>(j), 1, p.tau_s);
      const double fn = NoiseTermAvar(NoiseTerm::kAngleRandomWalk, 1, p.tau_s);
      hjj += w2 * fj * fj;
      hjn += w2 * fj * fn;
      hnn += w2 * fn * fn;
    }
    const double sigma_a = std::sqrt(hnn / (hjj * hnn - hjn * hjn));
    EXPECT_NEAR(t.variance_scale_uncertainty, sigma_a, kLimitRelTol * sigma_a);
    EXPECT_NEAR(t.upper_limit, std::sqrt(2 * sigma_a), kLimitRelTol * std::sqrt(2 * sigma_a));
    // Not visible on the curve: at its limit the term stays below the measured Allan
    // variance at every τ. To first order the limit puts the term at a fraction
    // 2/√(Σ_i (edf_i/2)·x_i²) of the curve where it is most prominent (x_i its relative
    // shape there), at most 2/√(edf/2) ≈ 0.78 from the least certain point alone
    // (edf ≈ 13 at 5243 s); for Q the relevant edf is ~1e7.
    for (const AvarPoint& p : curve) {
      EXPECT_LT(NoiseTermAvar(static_cast<NoiseTerm>(j), t.upper_limit, p.tau_s), p.avar)
          << "tau " << p.tau_s;
    }
  }
}

TEST(NoiseFitTest, DisabledTermIsNotResolved) {
  const std::vector<AvarPoint> curve = ExactCurve(kTacticalFog);
  NoiseFitOptions options;
  options.enabled[kQ] = false;
  options.enabled[kR] = false;
  const NoiseFitSummary exact = FitOrDie(curve, options);
  for (int j : {kN, kB, kK})
    EXPECT_NEAR(exact.terms[j].value, kTacticalFog[j], kExactRelTol * kTacticalFog[j]);
  for (int j : {kQ, kR}) {
    const NoiseCoefficient& t = exact.terms[j];
    EXPECT_FALSE(t.resolved);
    EXPECT_EQ(t.value, 0);
    EXPECT_TRUE(std::isnan(t.uncertainty));
    EXPECT_TRUE(std::isnan(t.upper_limit));
    EXPECT_TRUE(std::isnan(t.dominant_tau_min_s));
  }
  EXPECT_EQ(exact.dof, static_cast<int>(curve.size()) - 3);

  options.enabled[kB] = false;  // B is in the data but not in the model
  const NoiseFitSummary without_b = FitOrDie(curve, options);
  EXPECT_FALSE(without_b.terms[kB].resolved);
  EXPECT_EQ(without_b.terms[kB].value, 0);
  EXPECT_TRUE(std::isnan(without_b.terms[kB].dominant_tau_min_s));
  EXPECT_GT(without_b.reduced_chi2, 1);  // the missing plateau shows as misfit
  EXPECT_TRUE(without_b.covariance_scaled);
}

TEST(NoiseFitTest, DominanceRangesFollowTheCrossovers) {
  const std::vector<AvarPoint> curve = ExactCurve(kTacticalFog);
  const NoiseFitSummary s = FitOrDie(curve);
  const double flat = 2 * std::numbers::ln2 / std::numbers::pi;
  // N²/τ = (2 ln2/π)B² and (2 ln2/π)B² = K²τ/3.
  const double tau_nb = kArw * kArw / (flat * kBias * kBias);
  const double tau_bk = 3 * flat * kBias * kBias / (kRrw * kRrw);
  ASSERT_LT(tau_nb, tau_bk);
  double n_max = 0, b_min = 1e300, b_max = 0, k_min = 1e300;
  for (const AvarPoint& p : curve) {
    // The fitted coefficients equal the truth to 1e-6; no grid τ is that close to a
    // crossover, so the expected dominant term is unambiguous.
    ASSERT_GT(std::abs(std::log(p.tau_s / tau_nb)), 1e-3);
    ASSERT_GT(std::abs(std::log(p.tau_s / tau_bk)), 1e-3);
    if (p.tau_s < tau_nb) n_max = p.tau_s;
    if (p.tau_s > tau_nb && p.tau_s < tau_bk) b_min = std::min(b_min, p.tau_s), b_max = p.tau_s;
    if (p.tau_s > tau_bk) k_min = std::min(k_min, p.tau_s);
  }
  EXPECT_EQ(s.terms[kN].dominant_tau_min_s, curve.front().tau_s);
  EXPECT_EQ(s.terms[kN].dominant_tau_max_s, n_max);
  EXPECT_EQ(s.terms[kB].dominant_tau_min_s, b_min);
  EXPECT_EQ(s.terms[kB].dominant_tau_max_s, b_max);
  EXPECT_EQ(s.terms[kK].dominant_tau_min_s, k_min);
  EXPECT_EQ(s.terms[kK].dominant_tau_max_s, curve.back().tau_s);
  EXPECT_TRUE(std::isnan(s.terms[kQ].dominant_tau_min_s));
  EXPECT_TRUE(std::isnan(s.terms[kR].dominant_tau_max_s));
  // Contiguous and disjoint: every measured τ lies in exactly one range.
  for (const AvarPoint& p : curve) {
    int owners = 0;
    for (const NoiseCoefficient& t : s.terms) {
      owners += p.tau_s >= t.dominant_tau_min_s && p.tau_s <= t.dominant_tau_max_s;
    }
    EXPECT_EQ(owners, 1) << "tau " << p.tau_s;
  }
}

TEST(NoiseFitTest, SignificantTermThatIsNeverLargestIsNotResolved) {
  // max(N²/τ, K²τ/3) is smallest at the N–K crossover τ = √3·N/K, where it is N·K/√3; a
  // bias-instability plateau at half that level is the largest term nowhere, yet it is
  // clearly measured (it adds up to 50 % around the crossover).
  const double flat = 2 * std::numbers::ln2 / std::numbers::pi;
  const double b = std::sqrt(0.5 * kArw * kRrw / std::sqrt(3.0) / flat);
  const std::vector<AvarPoint> curve = ExactCurve({0, kArw, b, kRrw, 0});
  const NoiseFitSummary s = FitOrDie(curve);
  const NoiseCoefficient& t = s.terms[kB];
  EXPECT_NEAR(t.value, b, kExactRelTol * b);
  EXPECT_GE(t.variance_scale, 2 * NoiseFitOptions{}.resolve_sigma * t.variance_scale_uncertainty);
  EXPECT_TRUE(std::isnan(t.dominant_tau_min_s));
  EXPECT_FALSE(t.resolved);
  EXPECT_TRUE(s.terms[kN].resolved);
  EXPECT_TRUE(s.terms[kK].resolved);
}

TEST(NoiseFitTest, ResolveSigmaIsTheSignificanceThreshold) {
  const std::vector<AvarPoint> curve = ExactCurve(kAllFive);
  const NoiseFitSummary s = FitOrDie(curve);
  // The rate ramp is the largest term at the two longest τ but measured only a few σ
  // above zero: the threshold decides.
  const NoiseCoefficient& r = s.terms[kR];
  ASSERT_FALSE(std::isnan(r.dominant_tau_min_s));
  const double significance = r.variance_scale / r.variance_scale_uncertainty;
  ASSERT_GT(significance, NoiseFitOptions{}.resolve_sigma);
  NoiseFitOptions options;
  options.resolve_sigma = 0.99 * significance;
  EXPECT_TRUE(FitOrDie(curve, options).terms[kR].resolved);
  options.resolve_sigma = 1.01 * significance;
  const NoiseFitSummary strict = FitOrDie(curve, options);
  EXPECT_FALSE(strict.terms[kR].resolved);
  EXPECT_EQ(strict.terms[kR].value, r.value);  // only the verdict changes
}

TEST(NoiseFitTest, RejectsInvalidPoints) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::vector<AvarPoint>> bad = {
      {},
      {{1, 1, 10}},
      {{1, 1, 10}, {0, 1, 10}},
      {{1, 1, 10}, {-2, 1, 10}},
      {{1, 1, 10}, {nan, 1, 10}},
      {{1, 1, 10}, {inf, 1, 10}},
      {{1, 1, 10}, {2, 0, 10}},
      {{1, 1, 10}, {2, -1, 10}},
      {{1, 1, 10}, {2, inf, 10}},
      {{1, 1, 10}, {2, 1, 0}},
      {{1, 1, 10}, {2, 1, nan}},
      {{1, 1, 10}, {2, 1, 10}, {1, 2, 10}},  // duplicate τ
      {{1e-200, 1, 10}, {2, 1, 10}},         // 3/τ² overflows
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const Result<NoiseFitSummary> r = FitAllanNoise(bad[i]);
    ASSERT_FALSE(r.ok()) << "case " << i;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << "case " << i;
    EXPECT_FALSE(r.status().message().empty());
  }
}

TEST(NoiseFitTest, OptionsValidate) {
  EXPECT_TRUE(NoiseFitOptions{}.Validate().ok());
  const std::vector<AvarPoint> curve = ExactCurve(kArwOnly);
  auto expect_invalid = [&](const NoiseFitOptions& o) {
    EXPECT_EQ(o.Validate().code(), StatusCode::kInvalidArgument);
    const Result<NoiseFitSummary> r = FitAllanNoise(curve, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  };
  NoiseFitOptions o;
  o.resolve_sigma = 0;
  expect_invalid(o);
  o.resolve_sigma = -1;
  expect_invalid(o);
  o.resolve_sigma = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(o);
  o = {};
  o.max_iterations = 0;
  expect_invalid(o);
  o = {};
  o.enabled = {false, false, false, false, false};
  expect_invalid(o);
}

TEST(NoiseFitTest, DegenerateTwoPointCurveStillReturnsAResult) {
  const std::vector<AvarPoint> full = ExactCurve(kAllFive);
  const std::vector<AvarPoint> two = {full[3], full[15]};
  const NoiseFitSummary s = FitOrDie(two);
  // Two points, five terms: at most two free parameters fit them exactly.
  EXPECT_LE(s.dof, 0);
  EXPECT_TRUE(std::isnan(s.reduced_chi2));
  EXPECT_FALSE(s.covariance_scaled);
  EXPECT_FALSE(s.message.empty());
  EXPECT_LE(s.chi2, kExactRelTol);
  for (const NoiseCoefficient& t : s.terms) {
    EXPECT_FALSE(t.resolved) << "five terms from two points cannot be told apart";
    EXPECT_TRUE(std::isfinite(t.value));
    EXPECT_GE(t.value, 0);
  }
  // With one term the same two points leave one degree of freedom.
  NoiseFitOptions only_n;
  only_n.enabled = {false, true, false, false, false};
  const NoiseFitSummary n = FitOrDie(two, only_n);
  EXPECT_EQ(n.dof, 1);
  EXPECT_TRUE(std::isfinite(n.reduced_chi2));
  EXPECT_TRUE(std::isfinite(n.terms[kN].uncertainty));
}

TEST(NoiseFitTest, IterationCapIsReportedAsNotConverged) {
  NoiseFitOptions options;
  options.max_iterations = 1;
  const NoiseFitSummary s = FitOrDie(Perturbed(ExactCurve(kAllFive), 5), options);
  EXPECT_FALSE(s.converged);
  EXPECT_LE(s.iterations, 1);
  EXPECT_FALSE(s.message.empty());
}

// Scaling all Allan variances by c² (a change of rate unit) must scale every
// coefficient, uncertainty and limit by c. The parameter scales are taken from the data,
// so the scaled problem is the same up to 1-ulp roundings of c²·avar; the solution is
// Newton-polished to the roundoff floor, where such a perturbation moves it by ~1e-16
// times the conditioning (observed ≤ 1e-10). 1e-9 relative.
TEST(NoiseFitTest, ScalingTheCurveScalesTheCoefficients) {
  constexpr double kScaleRelTol = 1e-9;
  for (double c : {3600.0, std::numbers::pi / 180, 1e-5}) {
    for (const Coefficients& truth : {kAllFive, kTacticalFog, kArwOnly}) {
      for (std::uint64_t seed : {0u, 1u, 2u}) {
        std::vector<AvarPoint> curve =
            seed == 0 ? ExactCurve(truth) : Perturbed(ExactCurve(truth), seed);
        const NoiseFitSummary a = FitOrDie(curve);
        for (AvarPoint& p : curve) p.avar *= c * c;
        const NoiseFitSummary b = FitOrDie(curve);
        SCOPED_TRACE("c " + std::to_string(c) + " seed " + std::to_string(seed));
        EXPECT_NEAR(b.chi2, a.chi2, kScaleRelTol * std::max(a.chi2, 1.0));
        EXPECT_EQ(b.dof, a.dof);
        for (int j = 0; j < kNumNoiseTerms; ++j) {
          const NoiseCoefficient& ta = a.terms[j];
          const NoiseCoefficient& tb = b.terms[j];
          EXPECT_EQ(tb.resolved, ta.resolved) << j;
          EXPECT_EQ(tb.at_lower_bound, ta.at_lower_bound) << j;
          EXPECT_NEAR(tb.value, c * ta.value, kScaleRelTol * c * ta.value) << j;
          EXPECT_NEAR(tb.uncertainty, c * ta.uncertainty, kScaleRelTol * c * ta.uncertainty) << j;
          EXPECT_NEAR(tb.upper_limit, c * ta.upper_limit, kScaleRelTol * c * ta.upper_limit) << j;
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Covariance of the Allan points (OverlappingAvarCovariance).

// One power-law term alone: the diagonal is 2σ⁴/ν, and ν must be the Greenhall–Riley EDF
// of that noise type (edf.h), computed independently (its own sums and asymptotic
// tables), wherever both describe the same process: from m = 64 on, where the sampled
// processes follow the continuous-time kernels to O(1/m²) < 3e-4. The published algorithm
// steps by up to 4 % where it switches to the asymptotic form (edf.h, white FM) and 0.3 %
// otherwise: 5 % for white FM, 1 % for RRW and flicker FM. For white FM the sampled phase
// is an exact random walk at every m, and ν is also NIST SP 1065 Table 5's closed form
// [3(M−1)/(2m) − 2(M−2)/M]·4m²/(4m² + 5), a large-record form whose own error is of order
// m/M: within 2m/M relative.
TEST(AvarCovarianceTest, DiagonalIsTheEdfOfEachNoiseType) {
  constexpr std::int64_t kPoints = 100001;
  constexpr double kTau0 = 0.01;
  constexpr std::int64_t kContinuousFrom = 64;
  const std::vector<std::int64_t> m = {1, 2, 4, 16, 64, 256, 1024, 4096, 16384, 32768};
  struct Case {
    int term;
    int alpha;
    double rel_tol;
  };
  for (const Case& c : {Case{kN, 0, 0.05}, Case{kB, -1, 0.01}, Case{kK, -2, 0.01}}) {
    Coefficients a{};
    a[c.term] = 1.0;
    const std::vector<double> cov = OverlappingAvarCovariance(m, kPoints, kTau0, a);
    for (std::size_t i = 0; i < m.size(); ++i) {
      const double mm = static_cast<double>(m[i]);
      const double avar = NoiseModelAvar(a, mm * kTau0);
      const double edf = 2 * avar * avar / cov[i * m.size() + i];
      if (c.term == kN) {
        const double n = static_cast<double>(kPoints);
        const double table5 =
            (3 * (n - 1) / (2 * mm) - 2 * (n - 2) / n) * 4 * mm * mm / (4 * mm * mm + 5);
        EXPECT_NEAR(edf, table5, 2 * mm / n * table5) << "m " << m[i];
      }
      if (m[i] < kContinuousFrom) continue;
      const Result<double> gr = GreenhallEdf(c.alpha, 2, m[i], kPoints, true, false);
      ASSERT_TRUE(gr.ok());
      EXPECT_NEAR(edf, *gr, c.rel_tol * *gr) << "term " << c.term << " m " << m[i];
    }
  }
}

// White phase noise: d_k = x_{k+2m} − 2x_{k+m} + x_k, Var = 6Q², so with N = M − 2m terms
// Var(σ̂²) = Σ_Δ n(Δ)·2c(Δ)²/(2τ²N)², c(0) = 6Q², c(±m) = −4Q², c(±2m) = Q² for m >= 1:
// exactly 2·(36N + 2·16(N − m) + 2·(N − 2m))Q⁴/(2τ²N)² (the exact lag sum; rounding only).
TEST(AvarCovarianceTest, WhitePhaseNoiseExactVariance) {
  constexpr std::int64_t kPoints = 1001;
  constexpr double kTau0 = 0.5;
  const std::vector<std::int64_t> m = {1, 3, 10, 100};
  Coefficients a{};
  a[kQ] = 2.0;
  const std::vector<double> cov = OverlappingAvarCovariance(m, kPoints, kTau0, a);
  for (std::size_t i = 0; i < m.size(); ++i) {
    const double mm = static_cast<double>(m[i]);
    const double n = static_cast<double>(kPoints) - 2 * mm;
    const double tau = mm * kTau0;
    const double expected = 2 * (36 * n + 32 * (n - mm) + 2 * (n - 2 * mm)) * a[kQ] * a[kQ] /
                            std::pow(2 * tau * tau * n, 2);
    EXPECT_NEAR(cov[i * m.size() + i], expected, 1e-12 * expected) << m[i];
  }
}

// The lag integral used beyond 4096 lags against the exact lag sum: a record just long
// enough that the same pair is summed exactly (span <= 4096) and, scaled by two in m and
// record length, integrated. With every term present the covariance of σ̂² scales
// between the two as each term's law (the IEEE exponents) only up to the discrete
// corrections O(1/m²) and the record-length factor, so compare instead the correlation
// coefficients, which are scale-free: equal to 1e-3 (the O(1/m²) of m = 64…256 is < 3e-4).
TEST(AvarCovarianceTest, LagIntegralMatchesTheExactSum) {
  for (int term : {kN, kK}) {
    Coefficients a{};
    a[term] = 1.0;
    const std::vector<std::int64_t> small = {256, 512};  // span 2·(256 + 512)·2 < 4096
    const std::vector<std::int64_t> large = {1024, 2048};
    const std::vector<double> cs = OverlappingAvarCovariance(small, 40001, 1.0, a);
    const std::vector<double> cl = OverlappingAvarCovariance(large, 160001, 1.0, a);
    const double rs = cs[1] / std::sqrt(cs[0] * cs[3]);
    const double rl = cl[1] / std::sqrt(cl[0] * cl[3]);
    EXPECT_NEAR(rl, rs, 1e-3) << "term " << term;
    EXPECT_GT(rs, 0.3);
  }
}

}  // namespace
}  // namespace gyrocal::analysis
