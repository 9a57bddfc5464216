#include "gyrocal/analysis/rate_scale_factor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The IEEE 952-style log-spaced magnitudes of docs/validation.md §3, deg/s.
// Integers, so Σr, Σr², Σr³, Σr⁴ below are exact in double.
const std::vector<double> kMagnitudesDps = {1, 2, 5, 10, 20, 50, 100, 200, 500, 1000};

std::vector<double> Symmetric(const std::vector<double>& magnitudes_dps) {
  std::vector<double> rates;
  for (double r : magnitudes_dps) {  // alternating signs, as a lab would run them
    rates.push_back(r);
    rates.push_back(-r);
  }
  return rates;
}

std::vector<RateStep> Generate(const std::vector<double>& rates_dps,
                               const std::function<double(double)>& output_of_rate) {
  std::vector<RateStep> steps;
  for (double r : rates_dps) steps.push_back({.rate_dps = r, .output = output_of_rate(r)});
  return steps;
}

double PowerSum(const std::vector<double>& x, int power) {
  double s = 0;
  for (double v : x) s += std::pow(v, power);
  return s;
}

// Rounding bounds for noiseless (or near-linear) data, from the analysis' arithmetic:
//  output: any output-level quantity (B, a residual) comes from N-term sums of terms
//    <= max|U|, whose rounding error is <= (N-1)·eps·Σ|terms| (Higham, Accuracy and
//    Stability, §4.2), so <= N·eps·max|U|; x8 for the few operations per term and for the
//    rounding of the generated U themselves.
//  k: K = Σ dΩ·dU / Σ dΩ² maps output errors of that size to <= output/σ_Ω
//    (Cauchy–Schwarz), σ_Ω = sqrt(Σ(Ω − Ω̄)²/N).
struct RoundingBounds {
  double output = 0;  // output unit
  double k = 0;       // output unit per deg/s
  double mean_rate_dps = 0;
};

RoundingBounds Bounds(const std::vector<RateStep>& steps) {
  const double n = static_cast<double>(steps.size());
  double max_u = 0, mean = 0;
  for (const RateStep& s : steps) {
    max_u = std::max(max_u, std::abs(s.output));
    mean += s.rate_dps / n;
  }
  double sxx = 0;
  for (const RateStep& s : steps) sxx += (s.rate_dps - mean) * (s.rate_dps - mean);
  RoundingBounds b;
  b.output = 8 * n * kEps * max_u;
  b.k = b.output / std::sqrt(sxx / n);
  b.mean_rate_dps = mean;
  return b;
}

RateScaleFactorResult Analyze(const std::vector<RateStep>& steps,
                              const RateScaleFactorOptions& options = {}) {
  auto r = AnalyzeRateScaleFactor(steps, options);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : RateScaleFactorResult{};
}

Status AnalyzeStatus(const std::vector<RateStep>& steps,
                     const RateScaleFactorOptions& options = {}) {
  return AnalyzeRateScaleFactor(steps, options).status();
}

// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations (Golub & Van Loan §8.5),
// written out here so the test does not share the implementation's Eigen calls.
std::vector<double> SymmetricEigenvalues(std::vector<std::vector<double>> a) {
  const size_t n = a.size();
  for (int sweep = 0; sweep < 60; ++sweep) {
    for (size_t p = 0; p < n; ++p) {
      for (size_t q = p + 1; q < n; ++q) {
        if (a[p][q] == 0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const double t = (theta >= 0 ? 1 : -1) / (std::abs(theta) + std::hypot(theta, 1.0));
        const double c = 1 / std::hypot(t, 1.0), s = t * c;
        for (size_t k = 0; k < n; ++k) {
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (size_t k = 0; k < n; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
      }
    }
  }
  std::vector<double> eig;
  for (size_t i = 0; i < n; ++i) eig.push_back(a[i][i]);
  return eig;
}

// Rounding bound on K₊, K₋ and b of the joint fit U = K₊Ω₊ + K₋Ω₋ + b for data that fit
// it exactly: Householder QR of the unit-column design gives ‖δβ‖ <= 8·N·p·eps·κ·‖β‖
// (p = 3; as in PolynomialRecoversNoiselessModel), κ the design's condition number (here
// from the eigenvalues of its normalised Gram matrix), and K± = β±/‖Ω±‖, b = β_b/√N. The
// asymmetry a = 2(K₊ − K₋)/(K₊ + K₋) then moves by at most 4·δK·(|K₊| + |K₋|)/(K₊ + K₋)².
struct JointTol {
  double k = 0;     // on K₊ and K₋, output unit per deg/s
  double b = 0;     // on b, output unit
  double asym = 0;  // on the asymmetry, ppm
};

// For data that do not fit exactly, Householder QR's bound gains κ²·‖residual‖ (Higham,
// Accuracy and Stability, §20.1): pass the residual's norm.
JointTol JointBound(const std::vector<RateStep>& steps, double k_pos, double k_neg, double b,
                    double residual_norm = 0) {
  const size_t n = steps.size();
  std::vector<std::vector<double>> cols(3, std::vector<double>(n));
  for (size_t i = 0; i < n; ++i) {
    const double w = steps[i].rate_dps;
    cols[0][i] = w > 0 ? w : 0;
    cols[1][i] = w < 0 ? w : 0;
    cols[2][i] = 1;
  }
  double norm[3];
  for (int j = 0; j < 3; ++j) norm[j] = std::sqrt(PowerSum(cols[j], 2));
  std::vector<std::vector<double>> gram(3, std::vector<double>(3));
  for (int a = 0; a < 3; ++a) {
    for (int c = 0; c < 3; ++c) {
      double g = 0;
      for (size_t i = 0; i < n; ++i) g += cols[a][i] * cols[c][i];
      gram[a][c] = g / (norm[a] * norm[c]);
    }
  }
  const std::vector<double> eig = SymmetricEigenvalues(gram);
  const double kappa = std::sqrt(*std::max_element(eig.begin(), eig.end()) /
                                 *std::min_element(eig.begin(), eig.end()));
  const double beta = std::hypot(k_pos * norm[0], k_neg * norm[1], b * norm[2]);
  const double d_beta =
      8.0 * static_cast<double>(n) * 3 * kEps * (kappa * beta + kappa * kappa * residual_norm);
  JointTol t;
  t.k = d_beta / std::min(norm[0], norm[1]);
  t.b = d_beta / norm[2];
  const double sum = k_pos + k_neg;
  t.asym = 1e6 * 4 * t.k * (std::abs(k_pos) + std::abs(k_neg)) / (sum * sum);
  return t;
}

// ---- 1. Exact recovery on noiseless linear steps -------------------------------------

TEST(RateScaleFactorTest, RecoversNoiselessLine) {
  constexpr double kTrueK = 10.123;  // mV per deg/s: about 1e4 mV at 1000 deg/s
  constexpr double kTrueB = 5.5;     // mV
  // Symmetric, and with extra positive steps so that Ω̄ != 0 and B != Ū (K± must use B).
  std::vector<double> lopsided = Symmetric(kMagnitudesDps);
  lopsided.insert(lopsided.end(), {3, 30, 300, 700});
  for (const std::vector<double>& rates : {Symmetric(kMagnitudesDps), lopsided}) {
    SCOPED_TRACE(rates.size());
    const auto steps = Generate(rates, [](double w) { return kTrueK * w + kTrueB; });
    const RoundingBounds tol = Bounds(steps);
    const RateScaleFactorResult r = Analyze(steps);

    EXPECT_NEAR(r.scale_factor, kTrueK, tol.k);
    EXPECT_NEAR(r.bias, kTrueB, tol.output + tol.k * std::abs(tol.mean_rate_dps));
    EXPECT_LT(tol.k / kTrueK, 1e-12);  // the bounds above are the "~1e-12 relative" asked for
    EXPECT_EQ(r.dof, static_cast<int>(rates.size()) - 2);
    EXPECT_EQ(r.full_scale_rate_dps, 1000);
    // Residuals are rounding only: U, B and K·Ω each carry their bound.
    const double resid_tol = 2 * tol.output + 1000 * tol.k;
    for (const RateStepReport& s : r.steps) EXPECT_NEAR(s.residual, 0, resid_tol);
    EXPECT_NEAR(r.nonlinearity_ppm, 0, 1e6 * resid_tol / (kTrueK * 1000));
    // The joint fit: K₊ = K₋ = K, b = B, within its rounding bound.
    const JointTol jt = JointBound(steps, kTrueK, kTrueK, kTrueB);
    ASSERT_TRUE(r.asymmetry_ppm.has_value());
    EXPECT_NEAR(*r.scale_factor_positive, kTrueK, jt.k);
    EXPECT_NEAR(*r.scale_factor_negative, kTrueK, jt.k);
    EXPECT_NEAR(*r.asymmetry_bias, kTrueB, jt.b);
    EXPECT_NEAR(*r.asymmetry_ppm, 0, jt.asym);
    EXPECT_EQ(r.asymmetry_dof, static_cast<int>(rates.size()) - 3);
    ASSERT_EQ(r.steps.size(), steps.size());
    EXPECT_EQ(r.steps[0].rate_dps, 1);
    EXPECT_DOUBLE_EQ(*r.steps[0].sensitivity, kTrueK + kTrueB);
    EXPECT_TRUE(r.warnings.empty());
  }
}

TEST(RateScaleFactorTest, CentredFitStaysAccurateForOffsetRates) {
  // Rates 999..1001 deg/s: the raw normal equations have condition ≈ (Ω_max/σ_Ω)² ≈ 2.5e6
  // and would lose about that many ulps; the centred fit only inherits the data
  // rounding that Bounds() accounts for.
  constexpr double kTrueK = 10.0, kTrueB = 5.5;
  std::vector<double> rates;
  for (int i = 0; i <= 10; ++i) rates.push_back(999.0 + 0.2 * i);
  const auto steps = Generate(rates, [](double w) { return kTrueK * w + kTrueB; });
  const RoundingBounds tol = Bounds(steps);
  const RateScaleFactorResult r = Analyze(steps);
  EXPECT_NEAR(r.scale_factor, kTrueK, tol.k);
  EXPECT_NEAR(r.bias, kTrueB, tol.output + tol.k * std::abs(tol.mean_rate_dps));
  EXPECT_FALSE(r.asymmetry_ppm.has_value());
}

// ---- 2. Nonlinear and asymmetric gyros with closed-form answers -------------------------
//
// Symmetric set Ω ∈ ±{r_1..r_n}, N = 2n steps, Ω̄ = 0. Write m1 = Σr/n, m2 = Σr²/n.
// Least squares with Ω̄ = 0: K̂ = ΣΩU/ΣΩ², B̂ = Ū.

TEST(RateScaleFactorTest, AsymmetricGyroMatchesClosedForm) {
  // U = B0 + K(1 + a/2)Ω for Ω > 0, B0 + K(1 − a/2)Ω for Ω < 0, i.e. U = B0 + KΩ + c|Ω|
  // with c = K·a/2 (for Ω < 0, −(a/2)KΩ = c|Ω|).
  // The single line:
  //  K̂ = K + c·ΣΩ|Ω|/ΣΩ² = K                (ΣΩ|Ω| = 0 on a symmetric set)
  //  B̂ = B0 + c·m1
  //  residual_i = c(|Ω_i| − m1); nonlinearity = 1e6·(a/2)·max_j|r_j − m1| / r_max
  // The joint fit U = K₊Ω₊ + K₋Ω₋ + b is the data's own model: K₊ = K + c, K₋ = K − c,
  //  b = B0, asymmetry = 2c/K = a exactly (through the single line's B̂ it would read
  //  a·(1 − (Σr)²/(n·Σr²)), 0.73·a here).
  //  S'(±r) = (U − b)/(±r) = K ± c, so per-rate asymmetry = 100·2c/K = 100·a percent.
  constexpr double kK = 10.0, kB0 = 3.0, kA = 1e-3;
  const auto steps = Generate(Symmetric(kMagnitudesDps), [&](double w) {
    return kB0 + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w;
  });
  const double n = static_cast<double>(kMagnitudesDps.size());
  const double s1 = PowerSum(kMagnitudesDps, 1), s2 = PowerSum(kMagnitudesDps, 2);
  const double m1 = s1 / n, c = kK * kA / 2;
  double max_dev = 0;
  for (double r : kMagnitudesDps) max_dev = std::max(max_dev, std::abs(r - m1));

  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  options.poly_square = false;
  options.poly_cube = false;
  const RateScaleFactorResult r = Analyze(steps, options);
  const RoundingBounds tol = Bounds(steps);
  const double resid_tol = 2 * tol.output + 1000 * tol.k;

  EXPECT_NEAR(r.scale_factor, kK, tol.k);
  EXPECT_NEAR(r.bias, kB0 + c * m1, tol.output);
  for (const RateStepReport& s : r.steps) {
    EXPECT_NEAR(s.residual, c * (std::abs(s.rate_dps) - m1), resid_tol) << s.rate_dps;
  }
  EXPECT_NEAR(r.nonlinearity_ppm, 1e6 * (kA / 2) * max_dev / 1000, 1e6 * resid_tol / (kK * 1000));
  const JointTol jt = JointBound(steps, kK + c, kK - c, kB0);
  EXPECT_NEAR(*r.scale_factor_positive, kK + c, jt.k);
  EXPECT_NEAR(*r.scale_factor_negative, kK - c, jt.k);
  EXPECT_NEAR(*r.asymmetry_bias, kB0, jt.b);
  EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * kA, jt.asym);
  EXPECT_LT(jt.asym, 1e-6);  // "to 1 ppm", with many orders to spare

  // S' = (U − b)/Ω: b carries jt.b, so S' carries jt.b/r + 2 eps·max S'; a difference of
  // two over their mean K doubles that.
  ASSERT_EQ(r.per_rate_asymmetry_pct.size(), kMagnitudesDps.size());
  for (size_t j = 0; j < kMagnitudesDps.size(); ++j) {
    const double rate = kMagnitudesDps[j];
    const double pct_tol = 100 * 2 * (jt.b / rate + 8 * kEps * (kK + kB0 / rate)) / kK;
    EXPECT_EQ(r.per_rate_asymmetry_pct[j].rate_dps, rate);
    EXPECT_NEAR(r.per_rate_asymmetry_pct[j].value, 100 * kA, pct_tol) << rate;
  }

  // Joint model U = B + K₁Ω + K_a|Ω|: exact here (the data are that model), so
  // K_a = c and 2K_a/K₁ = a. Bound: for the unit-column design, Householder QR of a
  // zero-residual problem gives ‖δβ‖ <= 8·N·p·eps·κ·‖β‖ (see PolynomialRecovers...
  // below), here with κ < 10 (asserted) and ‖β‖ ≈ K·‖Ω‖; K_a = β_abs/‖|Ω|‖ and ‖|Ω|‖ = ‖Ω‖.
  ASSERT_TRUE(r.polynomial.has_value());
  ASSERT_TRUE(r.polynomial->asymmetry_ppm.has_value());
  EXPECT_LT(r.polynomial->condition_number, 10);
  const double beta_norm =
      std::hypot(kB0 * std::sqrt(20.0), kK * std::sqrt(2 * s2), c * std::sqrt(2 * s2));
  const double k_abs_tol = 8 * 20 * 3 * kEps * 10 * beta_norm / std::sqrt(2 * s2);
  EXPECT_NEAR(*r.polynomial->asymmetry_ppm, 1e6 * kA, 1e6 * 2 * k_abs_tol / kK);
}

TEST(RateScaleFactorTest, QuadraticTermMatchesClosedForm) {
  // U = B0 + KΩ + cΩ² on the symmetric set:
  //  K̂ = K + cΣΩ³/ΣΩ² = K; B̂ = B0 + c·m2 (exactly c·mean(Ω²) above B0)
  //  residual_i = c(Ω_i² − m2); nonlinearity = 1e6·|c|·max_j|r_j² − m2| / (|K|·r_max)
  // The joint fit, written as U = K̄Ω + c'|Ω| + b (K̄ = (K₊ + K₋)/2, c' = (K₊ − K₋)/2): on a
  //  symmetric set Ω is orthogonal to |Ω| and 1, so K̄ = K, and (c', b) regress the even
  //  part cr² + B0 on (r, 1) over the magnitudes: c' = c·cov(r, r²)/var(r),
  //  b = B0 + c·m2 − c'·m1. Asymmetry 2c'/K: even-order nonlinearity still leaks into it
  //  (docs/methods.md §5). S'(±r) = K ± (cr² + B0 − b)/r: per-rate asymmetry
  //  100·|2(cr² + B0 − b)|/(K·r).
  constexpr double kK = 10.0, kB0 = 3.0;
  constexpr double kC = kK * 20e-6 / 1000;  // 20 ppm of full-scale output at 1000 deg/s
  const auto steps =
      Generate(Symmetric(kMagnitudesDps), [&](double w) { return kB0 + kK * w + kC * w * w; });
  const double n = static_cast<double>(kMagnitudesDps.size());
  const double s1 = PowerSum(kMagnitudesDps, 1), s2 = PowerSum(kMagnitudesDps, 2),
               s3 = PowerSum(kMagnitudesDps, 3);
  const double m1 = s1 / n, m2 = s2 / n;
  const double c_abs = kC * (s3 / n - m1 * m2) / (m2 - m1 * m1);
  const double b = kB0 + kC * m2 - c_abs * m1;
  double max_dev = 0;
  for (double r : kMagnitudesDps) max_dev = std::max(max_dev, std::abs(r * r - m2));

  const RateScaleFactorResult r = Analyze(steps);
  const RoundingBounds tol = Bounds(steps);
  const double resid_tol = 2 * tol.output + 1000 * tol.k;
  EXPECT_NEAR(r.scale_factor, kK, tol.k);
  EXPECT_NEAR(r.bias, kB0 + kC * m2, tol.output);
  for (const RateStepReport& s : r.steps) {
    EXPECT_NEAR(s.residual, kC * (s.rate_dps * s.rate_dps - m2), resid_tol);
  }
  EXPECT_NEAR(r.nonlinearity_ppm, 1e6 * kC * max_dev / (kK * 1000), 1e6 * resid_tol / (kK * 1000));
  // The data do not fit the joint model exactly: its residual cr² + B0 − c'r − b enters
  // the rounding bound.
  double resid2 = 0;
  for (double w : kMagnitudesDps) {
    const double e = kC * w * w + kB0 - c_abs * w - b;
    resid2 += 2 * e * e;  // both signs
  }
  const JointTol jt = JointBound(steps, kK + c_abs, kK - c_abs, b, std::sqrt(resid2));
  EXPECT_NEAR(*r.scale_factor_positive, kK + c_abs, jt.k);
  EXPECT_NEAR(*r.scale_factor_negative, kK - c_abs, jt.k);
  EXPECT_NEAR(*r.asymmetry_bias, b, jt.b);
  EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * 2 * c_abs / kK, jt.asym);
  for (const PerRateAsymmetry& p : r.per_rate_asymmetry_pct) {
    const double w = p.rate_dps;
    const double pct_tol = 100 * 2 * (jt.b / w + 8 * kEps * (kK + kC * w + kB0 / w)) / kK;
    EXPECT_NEAR(p.value, 100 * std::abs(2 * (kC * w * w + kB0 - b)) / (kK * w), pct_tol) << w;
  }
}

TEST(RateScaleFactorTest, CubicTermMatchesClosedForm) {
  // U = B0 + KΩ + dΩ³ on the symmetric set:
  //  K̂ = K + dΣΩ⁴/ΣΩ² = K + dμ, μ = Σr⁴/Σr²; B̂ = B0 (odd terms average to 0)
  //  residual_i = dΩ_i(Ω_i² − μ); nonlinearity = 1e6·|d|·max_j r_j|r_j² − μ| / (|K̂|·r_max)
  //  Joint fit: the even part is B0 alone, so b = B0 and K₊ = K₋ = (KΣr² + dΣr⁴)/Σr² = K̂:
  //  asymmetry 0; S'(±r) = K + dr² on both sides: per-rate asymmetry 0.
  constexpr double kK = 10.0, kB0 = 3.0;
  constexpr double kD = kK * 30e-6 / (1000.0 * 1000.0);  // 30 ppm FS at 1000 deg/s
  const auto steps =
      Generate(Symmetric(kMagnitudesDps), [&](double w) { return kB0 + kK * w + kD * w * w * w; });
  const double mu = PowerSum(kMagnitudesDps, 4) / PowerSum(kMagnitudesDps, 2);
  const double k_hat = kK + kD * mu;
  double max_dev = 0;
  for (double r : kMagnitudesDps) max_dev = std::max(max_dev, r * std::abs(r * r - mu));

  const RateScaleFactorResult r = Analyze(steps);
  const RoundingBounds tol = Bounds(steps);
  const double resid_tol = 2 * tol.output + 1000 * tol.k;
  EXPECT_NEAR(r.scale_factor, k_hat, tol.k);
  EXPECT_NEAR(r.bias, kB0, tol.output);
  for (const RateStepReport& s : r.steps) {
    const double w = s.rate_dps;
    EXPECT_NEAR(s.residual, kD * w * (w * w - mu), resid_tol);
  }
  EXPECT_NEAR(r.nonlinearity_ppm, 1e6 * kD * max_dev / (k_hat * 1000),
              1e6 * resid_tol / (kK * 1000));
  const JointTol jt = JointBound(steps, k_hat, k_hat, kB0);
  EXPECT_NEAR(*r.asymmetry_bias, kB0, jt.b);
  EXPECT_NEAR(*r.asymmetry_ppm, 0, jt.asym);
  for (const PerRateAsymmetry& p : r.per_rate_asymmetry_pct) {
    const double w = p.rate_dps;
    const double pct_tol = 100 * 2 * (jt.b / w + 8 * kEps * (kK + kD * w * w + kB0 / w)) / kK;
    EXPECT_NEAR(p.value, 0, pct_tol) << w;
  }
}

// ---- 3. Polynomial model ---------------------------------------------------------------

struct PolyTruth {
  double bias = 2.5, k1 = 10.0;
  double k_abs = 10.0 * 25e-6;               // 50 ppm asymmetry (2K_a/K₁)
  double k2 = 10.0 * 20e-6 / 1000;           // 20 ppm FS
  double k3 = 10.0 * 30e-6 / (1000 * 1000);  // 30 ppm FS
  double operator()(double w) const {
    return bias + k1 * w + k_abs * std::abs(w) + k2 * w * w + k3 * w * w * w;
  }
  std::vector<double> Values() const { return {bias, k1, k_abs, k2, k3}; }
};

std::vector<double> PolyColumn(int j, const std::vector<double>& rates) {
  std::vector<double> col;
  for (double w : rates) {
    const double v[] = {1.0, w, std::abs(w), w * w, w * w * w};
    col.push_back(v[j]);
  }
  return col;
}

TEST(RateScaleFactorTest, PolynomialRecoversNoiselessModel) {
  std::vector<double> rates = Symmetric(kMagnitudesDps);
  rates.push_back(0);
  const PolyTruth truth;
  const auto steps = Generate(rates, truth);
  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  const RateScaleFactorResult r = Analyze(steps, options);
  ASSERT_TRUE(r.polynomial.has_value());
  const PolynomialFit& fit = *r.polynomial;
  ASSERT_EQ(fit.terms.size(), 5u);
  EXPECT_EQ(fit.dof, 21 - 5);

  // Independent κ of the unit-column design: sqrt(λmax/λmin) of its Gram matrix.
  std::vector<std::vector<double>> cols, gram(5, std::vector<double>(5));
  std::vector<double> norms;
  for (int j = 0; j < 5; ++j) {
    cols.push_back(PolyColumn(j, rates));
    norms.push_back(std::sqrt(PowerSum(cols[j], 2)));
  }
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      for (size_t k = 0; k < rates.size(); ++k) {
        gram[i][j] += cols[i][k] * cols[j][k] / (norms[i] * norms[j]);
      }
    }
  }
  const std::vector<double> eig = SymmetricEigenvalues(gram);
  const double kappa = std::sqrt(*std::max_element(eig.begin(), eig.end()) /
                                 *std::min_element(eig.begin(), eig.end()));
  // λmin of the Gram matrix (formed with N-term sums) is accurate to ≈ N·eps·κ² relative,
  // so κ to half that; the implementation's SVD of R to ≈ eps·κ. x64 for constants.
  EXPECT_NEAR(fit.condition_number, kappa, kappa * 64 * 21 * kEps * kappa * kappa);

  // Zero-residual least squares by Householder QR: backward stable (Higham, Accuracy and
  // Stability, ch. 20), so with the LS perturbation bound ‖δβ‖ <= c·N·p·eps·κ·‖β‖
  // (‖U‖ = ‖Aβ‖ <= ‖A‖‖β‖), β the coefficients of the unit columns; c = 8 covers the
  // constants and the rounding of the generated U. Each coefficient is β_j/‖column j‖.
  const std::vector<double> values = truth.Values();
  double beta_norm = 0;
  for (int j = 0; j < 5; ++j) beta_norm = std::hypot(beta_norm, values[j] * norms[j]);
  const double beta_tol = 8 * 21 * 5 * kEps * kappa * beta_norm;
  const char* names[] = {"bias", "k1", "k_abs", "k2", "k3"};
  for (int j = 0; j < 5; ++j) {
    EXPECT_EQ(fit.terms[j].name, names[j]);
    EXPECT_NEAR(fit.terms[j].value, values[j], beta_tol / norms[j]) << names[j];
    EXPECT_LT(beta_tol / norms[j], 1e-4 * std::abs(values[j])) << names[j];  // bound is useful
  }
  ASSERT_TRUE(fit.asymmetry_ppm.has_value());
  EXPECT_NEAR(*fit.asymmetry_ppm, 50.0, 50.0 * 3e-4);  // from the k1, k_abs bounds above
}

// z = (estimate − truth)/uncertainty of a least-squares coefficient with Gaussian noise
// and s² from ν residual degrees of freedom is Student-t with ν dof: mean 0, standard
// deviation sqrt(ν/(ν−2)). Over M runs, the sample mean has standard error sd/√M; the
// bound 4·sd/√M (4 standard errors) fails by chance with probability 6e-5. The sample
// standard deviation has relative standard error sqrt((2 + 6/(ν−4))/(4M)) (t kurtosis),
// 0.056 for M = 200, ν = 16; ±25% is more than 4 of those.
struct Coverage {
  int dof = 0;
  std::vector<double> z;
  void Check(const char* what) const {
    const double m = static_cast<double>(z.size());
    const double sd_t = std::sqrt(dof / (dof - 2.0));
    double mean = 0, ss = 0;
    for (double v : z) mean += v / m;
    for (double v : z) ss += (v - mean) * (v - mean);
    const double sd = std::sqrt(ss / (m - 1));
    EXPECT_LT(std::abs(mean), 4 * sd_t / std::sqrt(m)) << what;
    EXPECT_NEAR(sd, sd_t, 0.25 * sd_t) << what;
  }
};

constexpr int kSeeds = 200;

TEST(RateScaleFactorTest, PolynomialUncertaintiesCoverTheirErrors) {
  constexpr double kSigma = 0.05;  // mV of output noise per step
  std::vector<double> rates = Symmetric(kMagnitudesDps);
  rates.push_back(0);
  const PolyTruth truth;
  const std::vector<double> values = truth.Values();
  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  std::vector<Coverage> coverage(5, Coverage{.dof = 21 - 5, .z = {}});
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, kSigma);
    const auto steps = Generate(rates, [&](double w) { return truth(w) + noise(rng); });
    const RateScaleFactorResult r = Analyze(steps, options);
    ASSERT_TRUE(r.polynomial.has_value());
    for (int j = 0; j < 5; ++j) {
      const PolynomialTerm& t = r.polynomial->terms[j];
      coverage[j].z.push_back((t.value - values[j]) / t.uncertainty);
    }
  }
  const char* names[] = {"bias", "k1", "k_abs", "k2", "k3"};
  for (int j = 0; j < 5; ++j) coverage[j].Check(names[j]);
}

// ---- 4. Noisy linear case ----------------------------------------------------------------

TEST(RateScaleFactorTest, NoisyLineWithinReportedUncertainty) {
  constexpr double kK = 10.0, kB = 5.5, kSigma = 0.2;  // mV per deg/s, mV, mV
  // Symmetric (u_B = s/√N), and one-sided 0..1000 where B is an extrapolation and
  // u_B = s·sqrt(1/N + Ω̄²/Sxx) is twice s/√N.
  std::vector<double> one_sided;
  for (int i = 0; i <= 20; ++i) one_sided.push_back(50.0 * i);
  for (const std::vector<double>& rates : {Symmetric(kMagnitudesDps), one_sided}) {
    SCOPED_TRACE(rates.size());
    const double n = static_cast<double>(rates.size());
    const int dof = static_cast<int>(rates.size()) - 2;
    double mean = 0, sxx = 0;
    for (double w : rates) mean += w / n;
    for (double w : rates) sxx += (w - mean) * (w - mean);
    Coverage cov_k{.dof = dof, .z = {}}, cov_b{.dof = dof, .z = {}};
    for (int seed = 1; seed <= kSeeds; ++seed) {
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> noise(0, kSigma);
      const auto steps = Generate(rates, [&](double w) { return kK * w + kB + noise(rng); });
      const RateScaleFactorResult r = Analyze(steps);
      if (seed == 1) {
        // One run: |z| < 4 for t with ~18 dof fails by chance with probability 1e-3.
        constexpr double kSigmas = 4;
        EXPECT_NEAR(r.scale_factor, kK, kSigmas * r.scale_factor_uncertainty);
        EXPECT_NEAR(r.bias, kB, kSigmas * r.bias_uncertainty);
        // s = sqrt(SSR/(N−2)) estimates σ: s/σ = sqrt(χ²_ν/ν) is in [0.5, 1.5] with
        // probability > 0.99.
        const double s = r.residual_rms * std::sqrt(n / dof);
        EXPECT_NEAR(s, kSigma, 0.5 * kSigma);
        // The textbook formulas, by hand from the same residual_rms: only the dozen
        // roundings of the two formulas differ, each <= eps/2.
        constexpr double kFormulaRelTol = 16 * kEps;
        const double u_k = s / std::sqrt(sxx), u_b = s * std::sqrt(1 / n + mean * mean / sxx);
        EXPECT_NEAR(r.scale_factor_uncertainty, u_k, kFormulaRelTol * u_k);
        EXPECT_NEAR(r.bias_uncertainty, u_b, kFormulaRelTol * u_b);
      }
      cov_k.z.push_back((r.scale_factor - kK) / r.scale_factor_uncertainty);
      cov_b.z.push_back((r.bias - kB) / r.bias_uncertainty);
    }
    cov_k.Check("K");
    cov_b.Check("B");
  }
}

TEST(RateScaleFactorTest, PolynomialWithNoExtraTermsIsTheLine) {
  // B + K₁Ω alone is the straight-line fit: same values and uncertainties up to rounding.
  // Values: both solvers are within the Bounds() of the exact solution. Uncertainties
  // scale with the residuals, each a difference of outputs ≈ 1e4 mV carrying ≈ 8 eps·max|U|
  // against a size ≈ σ: relative 8 eps·max|U|/σ (≈ 1e-10 here), doubled for two solvers.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.2);
  const auto steps =
      Generate(Symmetric(kMagnitudesDps), [&](double w) { return 10 * w + 5.5 + noise(rng); });
  const RoundingBounds tol = Bounds(steps);
  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  options.poly_abs = options.poly_square = options.poly_cube = false;
  const RateScaleFactorResult r = Analyze(steps, options);
  ASSERT_TRUE(r.polynomial.has_value());
  const double rel_tol = 16 * kEps * 1e4 / r.residual_rms;
  const PolynomialFit& fit = *r.polynomial;
  ASSERT_EQ(fit.terms.size(), 2u);
  EXPECT_EQ(fit.terms[0].name, "bias");
  EXPECT_EQ(fit.terms[1].name, "k1");
  EXPECT_EQ(fit.dof, r.dof);
  EXPECT_NEAR(fit.terms[0].value, r.bias, 2 * tol.output);
  EXPECT_NEAR(fit.terms[1].value, r.scale_factor, 2 * tol.k);
  EXPECT_NEAR(fit.terms[0].uncertainty, r.bias_uncertainty, rel_tol * r.bias_uncertainty);
  EXPECT_NEAR(fit.terms[1].uncertainty, r.scale_factor_uncertainty,
              rel_tol * r.scale_factor_uncertainty);
  EXPECT_NEAR(fit.residual_rms, r.residual_rms, rel_tol * r.residual_rms);
  EXPECT_FALSE(fit.asymmetry_ppm.has_value());
}

// ---- 5. Repeats -------------------------------------------------------------------------

TEST(RateScaleFactorTest, RepeatabilityAndPerRateAsymmetryAverageRepeats) {
  // +10 deg/s: U = 99, 100, 104: mean 101, deviations −2, −1, 3, Σd² = 14, var 7,
  //   std √7; S = 9.9, 10, 10.4: mean 10.1, std √7/10, ppm = 1e6·(√7/10)/10.1.
  // −10 deg/s: U = −98, −102: mean −100, var ((2)² + (−2)²)/1 = 8, std 2√2;
  //   S = 9.8, 10.2: mean 10, std 0.2√2, ppm = 1e6·0.2√2/10.
  // The group means (10, 101), (50, 505), (100, 1010) and (−10, −100), (−50, −500) are the
  // joint model with K₊ = 10.1, K₋ = 10, b = 0 exactly, and deviations that sum to zero
  // within a group do not move a fit whose columns are constant within groups: so b = 0
  // and S' = U/Ω. Per-rate at 10 and at 50: S̄'(+) = 10.1, S̄'(−) = 10 → 100·0.1/10.05 %;
  // 100 deg/s has no negative partner. Asymmetry 1e6·2·0.1/20.1 ppm.
  const std::vector<RateStep> steps = {
      {10, 99}, {-10, -98}, {10, 100}, {50, 505}, {-50, -500}, {10, 104}, {-10, -102}, {100, 1010},
  };
  const RateScaleFactorResult r = Analyze(steps);
  // Two-pass statistics of values ≈ 1e2 spread by a few: each deviation carries an error
  // <= 2 eps·|mean|, so the relative error of a std is <= 8 eps·|mean|/std.
  auto rel_tol = [](double mean, double std) { return 8 * kEps * std::abs(mean) / std; };
  ASSERT_EQ(r.repeatability.size(), 2u);
  const RateRepeatability& neg = r.repeatability[0];
  const RateRepeatability& pos = r.repeatability[1];
  EXPECT_EQ(neg.rate_dps, -10);
  EXPECT_EQ(neg.repeats, 2);
  EXPECT_NEAR(neg.output_mean, -100, 4 * kEps * 100);
  EXPECT_NEAR(neg.output_std, 2 * std::sqrt(2.0), 2 * std::sqrt(2.0) * rel_tol(100, 2.8));
  const double neg_ppm = 1e6 * 0.2 * std::sqrt(2.0) / 10;
  EXPECT_NEAR(*neg.sensitivity_std_ppm, neg_ppm, neg_ppm * rel_tol(10, 0.28));
  EXPECT_EQ(pos.rate_dps, 10);
  EXPECT_EQ(pos.repeats, 3);
  EXPECT_NEAR(pos.output_mean, 101, 4 * kEps * 101);
  EXPECT_NEAR(pos.output_std, std::sqrt(7.0), std::sqrt(7.0) * rel_tol(101, 2.6));
  const double pos_ppm = 1e6 * std::sqrt(7.0) / 10 / 10.1;
  EXPECT_NEAR(*pos.sensitivity_std_ppm, pos_ppm, pos_ppm * rel_tol(10.1, 0.26));

  // S' = (U − b)/Ω with b within its rounding bound (at the group means), averaged and
  // differenced: <= 2·(δb/|Ω| + 8 eps·max S') relative to the mean S'.
  const JointTol jt = JointBound(steps, 10.1, 10, 0);
  EXPECT_NEAR(*r.asymmetry_bias, 0, jt.b + 16 * kEps * 104);  // + the groups' own roundings
  EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * 2 * 0.1 / 20.1, jt.asym + 1e6 * 16 * kEps);
  const double pct_tol = 100 * 2 * ((jt.b + 16 * kEps * 104) / 10 + 8 * kEps * 10.4) / 10;
  ASSERT_EQ(r.per_rate_asymmetry_pct.size(), 2u);
  EXPECT_EQ(r.per_rate_asymmetry_pct[0].rate_dps, 10);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[0].value, 100 * 0.1 / 10.05, pct_tol);
  EXPECT_EQ(r.per_rate_asymmetry_pct[1].rate_dps, 50);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[1].value, 100 * 0.1 / 10.05, pct_tol);
}

TEST(RateScaleFactorTest, ToleranceGroupsNearbyRatesAndPairsDirections) {
  // With a 0.01 deg/s tolerance: 10 and 10.004 are one rate (mean 10.002); 10.015 is
  // another (more than 0.01 above the group's first rate). −10.0115 and −9.999 are two
  // rates (0.0125 apart), both within 0.01 of 10.002 in magnitude; 10.002 pairs with the
  // nearer, −9.999 (pair |Ω| = (10.002 + 9.999)/2 = 10.0005), which leaves −10.0115 for
  // 10.015 (pair |Ω| = 10.01325).
  RateScaleFactorOptions options;
  options.same_rate_tolerance_dps = 0.01;
  const std::vector<RateStep> steps = {{10.0, 100},          {10.004, 100.04}, {-9.999, -99.99},
                                       {-10.0115, -100.115}, {10.015, 100.15}, {20, 200},
                                       {-20, -200}};
  const RateScaleFactorResult r = Analyze(steps, options);
  constexpr double kRateTol = 4 * kEps * 10;  // a mean of two rates ≈ 10: a few roundings
  ASSERT_EQ(r.repeatability.size(), 1u);
  EXPECT_EQ(r.repeatability[0].repeats, 2);
  EXPECT_NEAR(r.repeatability[0].rate_dps, 10.002, kRateTol);
  ASSERT_EQ(r.per_rate_asymmetry_pct.size(), 3u);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[0].rate_dps, 10.0005, kRateTol);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[1].rate_dps, 10.01325, kRateTol);
  EXPECT_EQ(r.per_rate_asymmetry_pct[2].rate_dps, 20);
  EXPECT_EQ(r.effective_options.same_rate_tolerance_dps, 0.01);

  // A negative rate pairs with one positive rate only: −10.008 is within 0.01 of both
  // 10 and 10.015 but pairs with the first (ascending), and 10.015 stays unpaired.
  const RateScaleFactorResult one =
      Analyze({{10.0, 100}, {10.015, 100.15}, {-10.008, -100.08}, {20, 200}, {-20, -200}}, options);
  ASSERT_EQ(one.per_rate_asymmetry_pct.size(), 2u);
  EXPECT_NEAR(one.per_rate_asymmetry_pct[0].rate_dps, 10.004, kRateTol);
}

// ---- 6. Edge and error cases ---------------------------------------------------------------

TEST(RateScaleFactorTest, TwoStepsGiveNaNUncertaintiesAndAWarning) {
  const RateScaleFactorResult r = Analyze({{-100, -995}, {100, 1005}});
  EXPECT_EQ(r.dof, 0);
  // A two-point fit is a handful of roundings of values ≈ 1e3 (K exact: 2000/200).
  EXPECT_NEAR(r.scale_factor, 10, 4 * kEps * 10);
  EXPECT_NEAR(r.bias, 5, 4 * kEps * 1005);
  EXPECT_TRUE(std::isnan(r.scale_factor_uncertainty));
  EXPECT_TRUE(std::isnan(r.bias_uncertainty));
  EXPECT_THAT(r.warnings, testing::Contains(HasSubstr("no residual degrees of freedom")));
}

TEST(RateScaleFactorTest, OnlyPositiveRatesHaveNoAsymmetry) {
  const RateScaleFactorResult r = Analyze({{10, 100}, {20, 200}, {50, 500}});
  EXPECT_FALSE(r.asymmetry_ppm.has_value());
  EXPECT_FALSE(r.scale_factor_positive.has_value());
  EXPECT_FALSE(r.scale_factor_negative.has_value());
  EXPECT_TRUE(r.per_rate_asymmetry_pct.empty());
  EXPECT_THAT(r.warnings, testing::Contains(HasSubstr("no negative-rate steps")));
}

// One ±r pair: K₊ − K₋ and b have one equation between them (the mean of U(+r) and U(−r)),
// so the asymmetry is not identifiable, whatever the data; a zero-rate step makes it so.
TEST(RateScaleFactorTest, OneRatePairLeavesTheAsymmetryNotIdentifiable) {
  constexpr double kK = 10, kB = 5, kA = 1e-3;  // U = B + K(1 ± a/2)Ω: K± = 10 ± 0.005
  auto u = [&](double w) { return kB + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w; };
  const RateScaleFactorResult pair = Analyze(Generate({100, -100, 100, -100}, u));
  EXPECT_FALSE(pair.asymmetry_ppm.has_value());
  EXPECT_FALSE(pair.scale_factor_positive.has_value());
  EXPECT_TRUE(pair.per_rate_asymmetry_pct.empty());
  EXPECT_THAT(pair.warnings, testing::Contains(HasSubstr("not identifiable")));

  const auto steps = Generate({100, -100, 0, 100, -100}, u);
  const RateScaleFactorResult with_zero = Analyze(steps);
  ASSERT_TRUE(with_zero.asymmetry_ppm.has_value());
  const JointTol jt = JointBound(steps, kK + kK * kA / 2, kK - kK * kA / 2, kB);
  EXPECT_NEAR(*with_zero.asymmetry_ppm, 1e6 * kA, jt.asym);
  EXPECT_NEAR(*with_zero.asymmetry_bias, kB, jt.b);
  EXPECT_EQ(with_zero.asymmetry_dof, 2);

  // Three steps identify the asymmetry with no residual dof: its uncertainty is not defined
  // (NaN, null in the JSON), not 0, and its budget evaluates nothing.
  const RateScaleFactorResult exact = Analyze(Generate({100, -100, 0}, u));
  ASSERT_TRUE(exact.asymmetry_ppm.has_value());
  EXPECT_EQ(exact.asymmetry_dof, 0);
  ASSERT_TRUE(exact.asymmetry_uncertainty_ppm.has_value());
  EXPECT_TRUE(std::isnan(*exact.asymmetry_uncertainty_ppm));
  ASSERT_TRUE(exact.asymmetry_budget.has_value());
  EXPECT_TRUE(exact.asymmetry_budget->components().empty());
}

// An exact synthetic 1000 ppm asymmetry is recovered on every rate set that identifies it,
// including those on which slopes through the single line's intercept read 694, 377 and
// 401 ppm (a·(1 − (Σr)²/(n·Σr²)) for the magnitudes {1, 10, 100, 1000}, {100, 200, 500,
// 1000} and {10, 100}).
TEST(RateScaleFactorTest, RecoversAnExactAsymmetryOnAnyIdentifyingRateSet) {
  constexpr double kK = 6.6, kB = -2.5, kA = 1e-3;
  auto u = [&](double w) { return kB + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w; };
  const std::vector<std::vector<double>> sets = {
      {1, 10, 100, 1000}, {100, 200, 500, 1000}, {10, 100}, kMagnitudesDps};
  for (const std::vector<double>& mags : sets) {
    SCOPED_TRACE(mags.size());
    const double n = static_cast<double>(mags.size());
    const double s1 = PowerSum(mags, 1), s2 = PowerSum(mags, 2);
    const double through_intercept = 1e6 * kA * (1 - s1 * s1 / (n * s2));
    const auto steps = Generate(Symmetric(mags), u);
    const RateScaleFactorResult r = Analyze(steps);
    ASSERT_TRUE(r.asymmetry_ppm.has_value());
    const JointTol jt = JointBound(steps, kK * (1 + kA / 2), kK * (1 - kA / 2), kB);
    EXPECT_LT(jt.asym, 1.0);  // the "to 1 ppm" asked for, as a bound
    EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * kA, jt.asym);
    EXPECT_GT(1e6 * kA - through_intercept, 100);  // what the old definition lost
  }
}

// The asymmetry's uncertainty (the joint fit's covariance through the asymmetry's
// gradient) covers its error: with n − 3 = 17 dof, z = (a − a_true)/u follows Student's t
// to first order in the noise (σ/U is 1e-4 here, so the second-order term is negligible).
TEST(RateScaleFactorTest, AsymmetryUncertaintyCoversItsError) {
  constexpr double kK = 10, kB = 1, kA = 2e-4, kSigma = 0.05;
  const std::vector<double> rates = Symmetric(kMagnitudesDps);
  Coverage cov{.dof = static_cast<int>(rates.size()) - 3, .z = {}};
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, kSigma);
    const auto steps = Generate(rates, [&](double w) {
      return kB + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w + noise(rng);
    });
    const RateScaleFactorResult r = Analyze(steps);
    ASSERT_TRUE(r.asymmetry_ppm && r.asymmetry_uncertainty_ppm);
    cov.z.push_back((*r.asymmetry_ppm - 1e6 * kA) / *r.asymmetry_uncertainty_ppm);
  }
  cov.Check("asymmetry");
}

// Steps that state the noise of their means (RateStep::standard_error): K, B and the
// asymmetry of a DUT with a cubic sag and asymmetry, whose residuals are mostly the sag,
// take their uncertainty from the propagated noise — u(K)² = Σ c_i²σ², c_i = (Ω_i − Ω̄)/Sxx
// — not from the residuals; and it covers their errors against the noiseless fit
// (z-scores of unit SD: the σ are known exactly, so the normal distribution, dof = ∞,
// which Coverage approximates with a large dof).
TEST(RateScaleFactorTest, StatedStepNoiseIsPropagatedAndTheNonlinearityIsNotNoise) {
  constexpr double kK = 10, kB = 1, kA = 2e-4, kSigma = 0.002;
  constexpr double kD = kK * -500e-6 / (1000.0 * 1000.0);  // −500 ppm FS sag at 1000 deg/s
  const std::vector<double> rates = Symmetric(kMagnitudesDps);
  const auto truth_of = [&](double w) {
    return kB + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w + kD * w * w * w;
  };
  std::vector<RateStep> exact = Generate(rates, truth_of);
  const RateScaleFactorResult t = Analyze(exact);
  double mean_rate = 0, sxx = 0;
  for (double w : rates) mean_rate += w / static_cast<double>(rates.size());
  for (double w : rates) sxx += (w - mean_rate) * (w - mean_rate);
  Coverage k_cov{.dof = 100000, .z = {}}, b_cov{.dof = 100000, .z = {}},
      a_cov{.dof = 100000, .z = {}};
  for (int seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, kSigma);
    std::vector<RateStep> steps =
        Generate(rates, [&](double w) { return truth_of(w) + noise(rng); });
    for (RateStep& s : steps) {
      s.standard_error = kSigma;
      s.standard_error_dof = 50;
    }
    const RateScaleFactorResult r = Analyze(steps);
    if (seed == 1) {
      EXPECT_NEAR(r.scale_factor_uncertainty, kSigma / std::sqrt(sxx),
                  1e-12 * kSigma / std::sqrt(sxx));
      EXPECT_EQ(r.scale_factor_budget.components().at(0).name,
                "steps' noise (within-step scatter, propagated through the fit)");
      // The sag's residuals are far above the noise: said, and not taken for noise.
      EXPECT_GT(r.residual_rms, 20 * kSigma);
      EXPECT_TRUE(std::ranges::any_of(r.warnings, [](const std::string& w) {
        return w.find("not a straight line") != std::string::npos;
      }));
    }
    k_cov.z.push_back((r.scale_factor - t.scale_factor) / r.scale_factor_uncertainty);
    b_cov.z.push_back((r.bias - t.bias) / r.bias_uncertainty);
    ASSERT_TRUE(r.asymmetry_ppm && r.asymmetry_uncertainty_ppm);
    a_cov.z.push_back((*r.asymmetry_ppm - *t.asymmetry_ppm) / *r.asymmetry_uncertainty_ppm);
  }
  k_cov.Check("scale factor");
  b_cov.Check("bias");
  a_cov.Check("asymmetry");
}

// The scale factor's budget: the fit's covariance (type A, n − 2 dof) and the rate
// reference's relative uncertainty (type B, sensitivity K), combined in quadrature; so its
// relative standard uncertainty is never below the certificate's.
TEST(RateScaleFactorTest, TheScaleFactorBudgetCarriesTheRateReference) {
  constexpr double kK = 6.6, kB = 2, kSigma = 0.01, kRef = 5e-6;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, kSigma);
  const auto steps =
      Generate(Symmetric(kMagnitudesDps), [&](double w) { return kK * w + kB + noise(rng); });
  RateScaleFactorOptions o;
  o.reference_rate_rel_uncertainty = kRef;
  o.reference_name = "certificate RT-1";
  const RateScaleFactorResult r = Analyze(steps, o);
  const UncertaintyBudget& b = r.scale_factor_budget;
  ASSERT_EQ(b.components().size(), 2u);
  EXPECT_EQ(b.components()[0].name, "fit covariance");
  EXPECT_EQ(b.components()[0].kind, UncertaintyKind::kTypeA);
  EXPECT_EQ(b.components()[0].dof, r.dof);
  EXPECT_EQ(b.components()[1].name, "reference standard (rate, certificate RT-1)");
  EXPECT_EQ(b.components()[1].kind, UncertaintyKind::kTypeB);
  // Quadrature of two terms: a few roundings.
  const double u = std::hypot(r.scale_factor_uncertainty, kRef * r.scale_factor);
  EXPECT_NEAR(b.combined_standard_uncertainty(), u, 8 * kEps * u);
  EXPECT_GE(b.combined_standard_uncertainty() / r.scale_factor, kRef);
  // The symmetric set has Ω̄ = 0: a common rate error leaves B alone.
  EXPECT_EQ(r.bias_budget.components().size(), 1u);
  // Without a stated reference: the fit alone.
  const RateScaleFactorResult fit_only = Analyze(steps);
  ASSERT_EQ(fit_only.scale_factor_budget.components().size(), 1u);
  EXPECT_EQ(fit_only.scale_factor_budget.combined_standard_uncertainty(),
            fit_only.scale_factor_uncertainty);
  RateScaleFactorOptions bad;
  bad.reference_rate_rel_uncertainty = -1;
  EXPECT_EQ(AnalyzeStatus(steps, bad).code(), StatusCode::kInvalidArgument);
}

TEST(RateScaleFactorTest, ZeroRateStepHasNoSensitivityButEntersTheFit) {
  // Rates ±10, ±20 on U = 10Ω + 5, plus two steps at Ω = 0 with U = 5 + δ ± 1. With
  // Ω̄ = 0 the zero steps do not move K (their dΩ = 0) and move B by (2δ)/6 = δ/3.
  constexpr double kDelta = 3;
  const std::vector<RateStep> steps = {{-20, -195}, {-10, -95}, {0, 5 + kDelta + 1},
                                       {10, 105},   {20, 205},  {0, 5 + kDelta - 1}};
  const RateScaleFactorResult r = Analyze(steps);
  const RoundingBounds tol = Bounds(steps);
  EXPECT_NEAR(r.scale_factor, 10, tol.k);
  EXPECT_NEAR(r.bias, 5 + kDelta / 3, tol.output);
  EXPECT_FALSE(r.steps[2].sensitivity.has_value());
  EXPECT_FALSE(r.steps[5].sensitivity.has_value());
  EXPECT_NEAR(r.steps[2].residual, kDelta + 1 - kDelta / 3, tol.output);
  ASSERT_EQ(r.repeatability.size(), 1u);
  EXPECT_EQ(r.repeatability[0].rate_dps, 0);
  constexpr double kStdTol = 8 * kEps * 8;  // two-pass std of values ≈ 8: <= 8 eps·|mean|
  EXPECT_NEAR(r.repeatability[0].output_std, std::sqrt(2.0), kStdTol);
  EXPECT_FALSE(r.repeatability[0].sensitivity_std_ppm.has_value());
}

TEST(RateScaleFactorTest, PolynomialWithoutResidualDofWarns) {
  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  const PolyTruth truth;
  const auto steps = Generate({-20, -10, 10, 20, 30}, truth);
  const RateScaleFactorResult r = Analyze(steps, options);
  ASSERT_TRUE(r.polynomial.has_value());
  EXPECT_EQ(r.polynomial->dof, 0);
  for (const PolynomialTerm& t : r.polynomial->terms) EXPECT_TRUE(std::isnan(t.uncertainty));
  EXPECT_THAT(r.warnings, testing::Contains(HasSubstr("no residual degrees of freedom")));
}

void ExpectInvalid(const Status& s, const std::string& part) {
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr(part));
}

TEST(RateScaleFactorTest, RejectsBadInput) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  ExpectInvalid(AnalyzeStatus({}), "no rate steps");
  const Status nan_rate = AnalyzeStatus({{10, 100}, {20, 200}, {kNaN, 0}});
  ExpectInvalid(nan_rate, "step 2 (0-based): rate_dps is not finite");
  const Status inf_output = AnalyzeStatus({{10, 100}, {20, kInf}});
  ExpectInvalid(inf_output, "step 1 (0-based): output is not finite (inf)");
  ExpectInvalid(AnalyzeStatus({{10, 100}, {10, 101}, {10 + 1e-12, 99}}),
                "need at least two distinct rates, got 1 (10 deg/s)");
  ExpectInvalid(AnalyzeStatus({{-10, 7}, {10, 7}, {20, 7}}), "scale factor K is exactly 0");
}

TEST(RateScaleFactorTest, RejectsUnidentifiablePolynomials) {
  RateScaleFactorOptions options;
  options.fit_polynomial = true;
  const PolyTruth truth;
  ExpectInvalid(AnalyzeStatus(Generate({-10, 10, 20}, truth), options),
                "has 5 terms but the steps have only 3 distinct rates; it needs at least 5");
  // Even terms bias, k_abs, k2 take one value per |Ω|: ±10, ±20 give only two.
  options.poly_cube = false;
  ExpectInvalid(AnalyzeStatus(Generate({-20, -10, 10, 20}, truth), options),
                "need at least 3 distinct |rate| values, got 2");
  // k_abs equals k1 without negative rates.
  ExpectInvalid(AnalyzeStatus(Generate({0, 10, 20, 50, 100}, truth), options),
                "add negative rates or set poly_abs = false");
  // k1, k3 need two nonzero magnitudes.
  options.poly_abs = false;
  options.poly_square = false;
  options.poly_cube = true;
  ExpectInvalid(AnalyzeStatus(Generate({-10, 0, 10}, truth), options),
                "odd terms k1, k3 need at least 2 distinct nonzero |rate| values, got 1");
  // Nearly collinear: k_abs differs from k1 only at a −1e-10 deg/s step.
  options.poly_abs = true;
  options.poly_cube = false;
  options.same_rate_tolerance_dps = 0;
  ExpectInvalid(AnalyzeStatus(Generate({-1e-10, 10, 20, 30}, truth), options),
                "cannot be separated by these rates (design rank 2 of 3)");
}

TEST(RateScaleFactorTest, OptionsValidateRejectsBadTolerance) {
  RateScaleFactorOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.same_rate_tolerance_dps = -1e-9;
  ExpectInvalid(options.Validate(), "same_rate_tolerance_dps must be finite and >= 0");
  options.same_rate_tolerance_dps = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(options.Validate(), "same_rate_tolerance_dps must be finite and >= 0, got nan");
  ExpectInvalid(AnalyzeStatus({{-10, -100}, {10, 100}}, options),
                "RateScaleFactorOptions: same_rate_tolerance_dps");
}

}  // namespace
}  // namespace gyrocal::analysis
