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
    // K± = ΣΩ(U − B)/ΣΩ² over one sign: δK± <= (δU + δB)/rms(Ω±) ≈ 2·k, as rms(Ω±) ≈ σ_Ω
    // for these sets; the asymmetry then carries <= (δK₊ + δK₋)/K.
    ASSERT_TRUE(r.asymmetry_ppm.has_value());
    EXPECT_NEAR(*r.scale_factor_positive, kTrueK, 2 * tol.k);
    EXPECT_NEAR(*r.scale_factor_negative, kTrueK, 2 * tol.k);
    EXPECT_NEAR(*r.asymmetry_ppm, 0, 1e6 * 4 * tol.k / kTrueK);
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
  //  K̂ = K + c·ΣΩ|Ω|/ΣΩ² = K                (ΣΩ|Ω| = 0 on a symmetric set)
  //  B̂ = B0 + c·m1
  //  residual_i = c(|Ω_i| − m1); nonlinearity = 1e6·(a/2)·max_j|r_j − m1| / r_max
  //  K₊ = Σr(Kr + cr − c·m1)/Σr² = K + cγ,   K₋ = Σ(−r)(−Kr + cr − c·m1)/Σr² = K − cγ,
  //       with γ = 1 − (Σr)²/(n·Σr²)  (0 <= γ < 1 by Cauchy–Schwarz)
  //  asymmetry = (K₊ − K₋)/((K₊ + K₋)/2) = 2cγ/K = a·γ, NOT a: the common bias B̂ absorbs
  //       c·m1 of the |Ω| term. (With a single magnitude ±r, γ = 0 and the asymmetry is
  //       invisible; the polynomial model's 2K_a/K₁ recovers a exactly, checked below.)
  //  S(±r) = K ± c ± B0/r, so per-rate asymmetry = 100·|2c + 2B0/r| / K
  //       = 100·|a + 2B0/(K·r)| percent (= 100·a only when B0 = 0).
  constexpr double kK = 10.0, kB0 = 3.0, kA = 1e-3;
  const auto steps = Generate(Symmetric(kMagnitudesDps), [&](double w) {
    return kB0 + kK * (w > 0 ? 1 + kA / 2 : 1 - kA / 2) * w;
  });
  const double n = static_cast<double>(kMagnitudesDps.size());
  const double s1 = PowerSum(kMagnitudesDps, 1), s2 = PowerSum(kMagnitudesDps, 2);
  const double m1 = s1 / n, gamma = 1 - s1 * s1 / (n * s2), c = kK * kA / 2;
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
  EXPECT_NEAR(*r.scale_factor_positive, kK + c * gamma, 2 * tol.k);
  EXPECT_NEAR(*r.scale_factor_negative, kK - c * gamma, 2 * tol.k);
  EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * kA * gamma, 1e6 * 4 * tol.k / kK);
  EXPECT_GT(1e6 * kA - *r.asymmetry_ppm, 100.0);  // γ ≈ 0.73 here: visibly below a

  // S = U/Ω carries <= 2 eps relative error; a difference of two is <= 4 eps·max|S|.
  const double max_s = kK + kB0;
  const double pct_tol = 100 * 8 * kEps * max_s / kK;
  ASSERT_EQ(r.per_rate_asymmetry_pct.size(), kMagnitudesDps.size());
  for (size_t j = 0; j < kMagnitudesDps.size(); ++j) {
    const double rate = kMagnitudesDps[j];
    EXPECT_EQ(r.per_rate_asymmetry_pct[j].rate_dps, rate);
    EXPECT_NEAR(r.per_rate_asymmetry_pct[j].value, 100 * std::abs(kA + 2 * kB0 / (kK * rate)),
                pct_tol);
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
  //  K₊ = Σr(Kr + cr² − c·m2)/Σr² = K + cδ, K₋ = Σ(−r)(−Kr + cr² − c·m2)/Σr² = K − cδ,
  //       δ = (Σr³ − m2·Σr)/Σr²; asymmetry = 2cδ/K: even-order nonlinearity leaks into
  //       the IEEE-style asymmetry (docs/methods.md §5).
  //  S(±r) = K ± cr ± B0/r; per-rate asymmetry = 100·|2cr + 2B0/r| / K.
  constexpr double kK = 10.0, kB0 = 3.0;
  constexpr double kC = kK * 20e-6 / 1000;  // 20 ppm of full-scale output at 1000 deg/s
  const auto steps =
      Generate(Symmetric(kMagnitudesDps), [&](double w) { return kB0 + kK * w + kC * w * w; });
  const double n = static_cast<double>(kMagnitudesDps.size());
  const double s1 = PowerSum(kMagnitudesDps, 1), s2 = PowerSum(kMagnitudesDps, 2),
               s3 = PowerSum(kMagnitudesDps, 3);
  const double m2 = s2 / n, delta = (s3 - m2 * s1) / s2;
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
  EXPECT_NEAR(*r.asymmetry_ppm, 1e6 * 2 * kC * delta / kK, 1e6 * 4 * tol.k / kK);
  const double pct_tol = 100 * 8 * kEps * (kK + kB0 + kC * 1000) / kK;
  for (const PerRateAsymmetry& p : r.per_rate_asymmetry_pct) {
    EXPECT_NEAR(p.value, 100 * (2 * kC * p.rate_dps + 2 * kB0 / p.rate_dps) / kK, pct_tol);
  }
}

TEST(RateScaleFactorTest, CubicTermMatchesClosedForm) {
  // U = B0 + KΩ + dΩ³ on the symmetric set:
  //  K̂ = K + dΣΩ⁴/ΣΩ² = K + dμ, μ = Σr⁴/Σr²; B̂ = B0 (odd terms average to 0)
  //  residual_i = dΩ_i(Ω_i² − μ); nonlinearity = 1e6·|d|·max_j r_j|r_j² − μ| / (|K̂|·r_max)
  //  K₊ = K₋ = (KΣr² + dΣr⁴)/Σr² = K̂ (odd terms are symmetric): asymmetry 0
  //  S(±r) = K + dr² ± B0/r; per-rate asymmetry = 100·|2B0/r| / (K + dr²).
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
  EXPECT_NEAR(*r.asymmetry_ppm, 0, 1e6 * 4 * tol.k / kK);
  const double pct_tol = 100 * 8 * kEps * (kK + kB0 + kD * 1e6) / kK;
  for (const PerRateAsymmetry& p : r.per_rate_asymmetry_pct) {
    const double w = p.rate_dps;
    EXPECT_NEAR(p.value, 100 * (2 * kB0 / w) / (kK + kD * w * w), pct_tol);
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
  // Per-rate at 10: S̄(+) = 10.1, S̄(−) = 10 → 100·0.1/10.05 %; at 50: S = 10.1 and 9.9 →
  //   100·0.2/10 = 2 %; 100 deg/s has no negative partner.
  const std::vector<RateStep> steps = {
      {10, 99}, {-10, -98}, {10, 100}, {50, 505}, {-50, -495}, {10, 104}, {-10, -102}, {100, 1000},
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

  // S = U/Ω (2 eps) averaged, differenced: <= 8 eps·max S relative to the mean S.
  const double pct_tol = 100 * 8 * kEps * 10.4 / 10;
  ASSERT_EQ(r.per_rate_asymmetry_pct.size(), 2u);
  EXPECT_EQ(r.per_rate_asymmetry_pct[0].rate_dps, 10);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[0].value, 100 * 0.1 / 10.05, pct_tol);
  EXPECT_EQ(r.per_rate_asymmetry_pct[1].rate_dps, 50);
  EXPECT_NEAR(r.per_rate_asymmetry_pct[1].value, 2.0, pct_tol);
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
