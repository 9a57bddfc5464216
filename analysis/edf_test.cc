#include "gyrocal/analysis/edf.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;

// ±1σ two-sided confidence, erf(1/√2).
const double kOneSigma = std::erf(1 / std::sqrt(2.0));

// NBS 1000-point set as phase: 1001 points (docs/validation.md §1.1).
constexpr std::int64_t kPhaseDatPoints = 1001;

// Number of difference terms M = 1 + floor(S·(N − L)/m) of the estimator (for the checks
// that need it; GreenhallEdf computes its own).
std::int64_t Terms(int d, std::int64_t m, std::int64_t n, bool overlapping, bool modified) {
  const std::int64_t l_span = (modified ? m : 1) + m * d;
  if (n < l_span) return 0;
  return overlapping ? n - l_span + 1 : (n - l_span) / m + 1;
}

double Edf(int alpha, int d, std::int64_t m, std::int64_t n, bool overlapping, bool modified) {
  Result<double> r = GreenhallEdf(alpha, d, m, n, overlapping, modified);
  EXPECT_TRUE(r.ok()) << r.status() << " alpha " << alpha << " d " << d << " m " << m << " N " << n;
  return r.ok() ? *r : std::numeric_limits<double>::quiet_NaN();
}

// ---------------------------------------------------------------------------------------
// Greenhall–Riley EDF against published numbers.

TEST(GreenhallEdf, PhaseDatOverlappingAllanMatchesPublishedEdf) {
  // docs/validation.md §1.2 (Greenhall EDF for PHASE.DAT OADEV, alpha = 0), printed with
  // the digits below; each value must round to the printed one.
  struct Printed {
    std::int64_t m;
    double edf;
    double half_last_digit;
  };
  for (const Printed& p : {Printed{1, 782, 0.5}, Printed{8, 166, 0.5}, Printed{32, 43.4, 0.05},
                           Printed{128, 9.6, 0.05}}) {
    EXPECT_NEAR(Edf(0, 2, p.m, kPhaseDatPoints, true, false), p.edf, p.half_last_digit)
        << "m " << p.m;
  }
}

// Stable32 1.60 output for PHASE.DAT (alpha 0, confidence factor 0.683), from
// aewallin/allantools tests/phasedat/phase_dat_{oadev,adev,mdev,ohdev,hdev}_octave.txt:
// AF, Sigma, MinSigma, MaxSigma.
struct Stable32Row {
  std::int64_t m;
  double sigma;
  double lo;
  double hi;
};
struct Stable32Table {
  const char* name;
  int d;
  bool overlapping;
  bool modified;
  std::vector<Stable32Row> rows;
};

std::vector<Stable32Table> PhaseDatStable32Tables() {
  return {
      {"OADEV",
       2,
       true,
       false,
       {{1, 2.9223e-01, 2.8515e-01, 2.9987e-01},
        {2, 2.0102e-01, 1.9520e-01, 2.0738e-01},
        {4, 1.4479e-01, 1.3931e-01, 1.5098e-01},
        {8, 1.0570e-01, 1.0038e-01, 1.1198e-01},
        {16, 6.1915e-02, 5.7696e-02, 6.7217e-02},
        {32, 4.8082e-02, 4.3654e-02, 5.4202e-02},
        {64, 3.6237e-02, 3.1755e-02, 4.3377e-02},
        {128, 2.7674e-02, 2.3045e-02, 3.7027e-02}}},
      {"ADEV",
       2,
       false,
       false,
       {{1, 2.9223e-01, 2.8515e-01, 2.9987e-01},
        {2, 2.0510e-01, 1.9787e-01, 2.1319e-01},
        {4, 1.4943e-01, 1.4201e-01, 1.5815e-01},
        {8, 1.1013e-01, 1.0254e-01, 1.1971e-01},
        {16, 6.2381e-02, 5.6510e-02, 7.0567e-02},
        {32, 5.6233e-02, 4.9153e-02, 6.7635e-02},
        {64, 3.2550e-02, 2.7109e-02, 4.3537e-02},
        {128, 3.3855e-02, 2.6481e-02, 5.5744e-02}}},
      {"MDEV",
       2,
       true,
       true,
       {{1, 2.9223e-01, 2.8515e-01, 2.9987e-01},
        {2, 1.5821e-01, 1.5336e-01, 1.6355e-01},
        {4, 1.0780e-01, 1.0322e-01, 1.1304e-01},
        {8, 7.4192e-02, 6.9840e-02, 7.9481e-02},
        {16, 4.1376e-02, 3.8022e-02, 4.5809e-02},
        {32, 3.4255e-02, 3.0466e-02, 3.9933e-02},
        {64, 2.7871e-02, 2.3687e-02, 3.5511e-02},
        {128, 1.8669e-02, 1.4874e-02, 2.8584e-02}}},
      {"OHDEV",
       3,
       true,
       false,
       {{1, 2.9439e-01, 2.8635e-01, 3.0315e-01},
        {2, 2.0125e-01, 1.9491e-01, 2.0825e-01},
        {4, 1.4368e-01, 1.3777e-01, 1.5043e-01},
        {8, 1.0987e-01, 1.0388e-01, 1.1704e-01},
        {16, 6.0638e-02, 5.6173e-02, 6.6369e-02},
        {32, 4.5095e-02, 4.0664e-02, 5.1382e-02},
        {64, 3.3824e-02, 2.9271e-02, 4.1477e-02},
        {128, 2.9147e-02, 2.3761e-02, 4.1367e-02}}},
      {"HDEV",
       3,
       false,
       false,
       {{1, 2.9439e-01, 2.8635e-01, 3.0315e-01},
        {2, 2.0716e-01, 1.9887e-01, 2.1659e-01},
        {4, 1.4890e-01, 1.4054e-01, 1.5896e-01},
        {8, 1.1649e-01, 1.0744e-01, 1.2829e-01},
        {16, 5.9589e-02, 5.3296e-02, 6.8811e-02},
        {32, 5.4697e-02, 4.6987e-02, 6.8092e-02},
        {64, 3.0569e-02, 2.4870e-02, 4.3652e-02},
        {128, 3.8060e-02, 2.8841e-02, 7.3807e-02}}},
  };
}

TEST(GreenhallEdf, PhaseDatIntervalsMatchStable32) {
  // The printed Sigma, MinSigma and MaxSigma carry 5 significant digits, i.e. up to
  // 5e-5 relative rounding each; the bound recomputed from the printed Sigma inherits
  // Sigma's rounding, so rounding alone allows 1e-4. Greenhall EDF + chi-square matches
  // Stable32 to 2e-4 (docs/validation.md §1.2), which holds for every row with
  // edf < 100 (worst seen 1.6e-4).
  constexpr double kStable32SmallEdfRelTol = 2e-4;
  // For edf >= 100 Stable32's intervals are narrower than the exact chi-square ones by
  // 1.3e-4 to 4e-4 in every statistic (the same at AF 1, where the EDF is not in doubt:
  // 782 for OADEV, docs/validation.md §1.2), as if its large-edf quantiles were approximate. This
  // is Stable32's, not the EDF's; allantools checks these files at 1e-3.
  constexpr double kStable32LargeEdfRelTol = 5e-4;
  constexpr double kLargeEdf = 100;
  for (const Stable32Table& table : PhaseDatStable32Tables()) {
    for (const Stable32Row& row : table.rows) {
      const double edf = Edf(0, table.d, row.m, kPhaseDatPoints, table.overlapping, table.modified);
      Result<DeviationInterval> ci = ChiSquareInterval(row.sigma, edf, kOneSigma);
      ASSERT_TRUE(ci.ok()) << ci.status();
      const double tol = edf < kLargeEdf ? kStable32SmallEdfRelTol : kStable32LargeEdfRelTol;
      EXPECT_NEAR(ci->lo / row.lo, 1, tol) << table.name << " AF " << row.m << " edf " << edf;
      EXPECT_NEAR(ci->hi / row.hi, 1, tol) << table.name << " AF " << row.m << " edf " << edf;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Closed forms.

// Unmodified, non-overlapping (S = 1) Allan variance, white FM. On the integer grid the
// paper's functions are, for F = m: sx(j) = −6|j| for j ≠ 0 and sx(0) = −2/m (eq. 8 with
// sw = |t|³), so sz(0) = 24 − 12/m, sz(1) = −12 + 8/m, sz(2) = −2/m, sz(3) = 0 (eq. 9);
// for F = ∞ (used once 3m > J_max = 100): sx(j) = −|j|, i.e. (×6) sz = 24, −12, 0, 0.
// The F = ∞ result is the classical one for a discrete random-walk phase, whose
// non-overlapping second differences are MA(1) with ρ1 = −1/2: edf = 2M²/(3M − 1).
double WhiteFmNonOverlappingEdf(std::int64_t m, std::int64_t big_m) {
  const double md = static_cast<double>(m);
  const double mt = static_cast<double>(big_m);
  const bool f_infinite = 3 * m > 100;
  const double z[4] = {f_infinite ? 24 : 24 - 12 / md, f_infinite ? -12 : -12 + 8 / md,
                       f_infinite ? 0 : -2 / md, 0};
  const std::int64_t j_terms = std::min<std::int64_t>(big_m, 3);
  double bs = z[0] * z[0] + (1 - static_cast<double>(j_terms) / mt) * z[j_terms] * z[j_terms];
  for (std::int64_t j = 1; j < j_terms; ++j) bs += 2 * (1 - j / mt) * z[j] * z[j];
  return mt * z[0] * z[0] / bs;
}

TEST(GreenhallEdf, NonOverlappingWhiteFmMatchesClosedForm) {
  // Both sides are a handful of double operations on O(1) numbers.
  constexpr double kRelTol = 1e-12;
  for (std::int64_t n : {std::int64_t{1001}, std::int64_t{100001}}) {
    for (std::int64_t m = 1; 2 * m + 1 <= n && m <= 2000; m += (m < 64 ? 1 : 37)) {
      const std::int64_t big_m = Terms(2, m, n, false, false);
      EXPECT_NEAR(Edf(0, 2, m, n, false, false) / WhiteFmNonOverlappingEdf(m, big_m), 1, kRelTol)
          << "m " << m << " N " << n;
      if (3 * m > 100 && big_m >= 2) {
        const double mt = static_cast<double>(big_m);
        EXPECT_NEAR(Edf(0, 2, m, n, false, false) / (2 * mt * mt / (3 * mt - 1)), 1, kRelTol);
      }
    }
  }
  // m = 1 is the same estimator as OADEV at m = 1: the 782 of docs/validation.md §1.2.
  EXPECT_NEAR(WhiteFmNonOverlappingEdf(1, 999), 782.03, 0.005);
}

// Brute-force EDF of an average of squared difference terms for a Gaussian noise whose
// covariance is known exactly: Q = Σ z_a², edf = 2(E Q)²/Var Q = (tr C)²/tr(C²), C the
// covariance of the z_a. White PM: the phase points are independent, unit variance.
// Discrete white FM: the phase is x_n = Σ_{k<n} y_k with independent unit y_k.
enum class DiscreteNoise { kWhitePm, kWhiteFm };

double BruteForceEdf(DiscreteNoise noise, int d, std::int64_t m, std::int64_t n, bool overlapping,
                     bool modified) {
  const std::int64_t big_m = Terms(d, m, n, overlapping, modified);
  const std::int64_t stride = overlapping ? 1 : m;
  const std::int64_t width = modified ? m : 1;  // phase averaging window
  double binom[4] = {1, static_cast<double>(d), 0, 0};
  for (int i = 2; i <= d; ++i) binom[i] = binom[i - 1] * (d - i + 1) / i;
  std::vector<std::vector<double>> w(static_cast<std::size_t>(big_m),
                                     std::vector<double>(static_cast<std::size_t>(n), 0.0));
  for (std::int64_t a = 0; a < big_m; ++a) {
    auto& wa = w[static_cast<std::size_t>(a)];
    for (std::int64_t k = 0; k < width; ++k) {
      for (int i = 0; i <= d; ++i) {
        const double sign = (i % 2 == 0) ? 1.0 : -1.0;
        wa[static_cast<std::size_t>(a * stride + k + i * m)] +=
            sign * binom[i] / static_cast<double>(width);
      }
    }
    if (noise == DiscreteNoise::kWhiteFm) {
      // Σ_n w_n x_n = Σ_k y_k Σ_{n>k} w_n: replace by suffix sums (last entry unused).
      double suffix = 0;
      for (std::int64_t k = n - 1; k >= 0; --k) {
        const double wk = wa[static_cast<std::size_t>(k)];
        wa[static_cast<std::size_t>(k)] = suffix;
        suffix += wk;
      }
    }
  }
  double trace = 0;
  double trace_sq = 0;
  for (std::int64_t a = 0; a < big_m; ++a) {
    for (std::int64_t b = 0; b < big_m; ++b) {
      const auto& wa = w[static_cast<std::size_t>(a)];
      const auto& wb = w[static_cast<std::size_t>(b)];
      double c = 0;
      for (std::size_t k = 0; k < wa.size(); ++k) c += wa[k] * wb[k];
      trace_sq += c * c;
      if (a == b) trace += c;
    }
  }
  return trace * trace / trace_sq;
}

TEST(GreenhallEdf, WhitePmIsExactForEveryRecordLength) {
  // For white PM both the unmodified case (4, including K = ceil(r) <= d) and the
  // modified exact basic sum (case 1, F = 1: sx is the triangle 2(1 − |t|)) describe the
  // discrete estimator exactly; the brute force sums O(M²·N) products of O(1) numbers.
  constexpr double kRelTol = 1e-11;
  for (bool modified : {false, true}) {
    for (bool overlapping : {false, true}) {
      for (int d = 1; d <= 3; ++d) {
        for (std::int64_t n : {std::int64_t{12}, std::int64_t{41}, std::int64_t{60}}) {
          for (std::int64_t m = 1; Terms(d, m, n, overlapping, modified) >= 1; ++m) {
            EXPECT_NEAR(Edf(2, d, m, n, overlapping, modified) /
                            BruteForceEdf(DiscreteNoise::kWhitePm, d, m, n, overlapping, modified),
                        1, kRelTol)
                << "d " << d << " m " << m << " N " << n << " overlapping " << overlapping
                << " modified " << modified;
          }
        }
      }
    }
  }
}

TEST(GreenhallEdf, WhiteFmWithInfiniteFilterIsTheDiscreteRandomWalk) {
  // Case 2 with m(d+1) > J_max and J <= J_max evaluates the basic sum with F = ∞, where
  // sx(t) = sw(t, 2) = −|t| is exactly the covariance structure of a sampled random walk.
  constexpr double kRelTol = 1e-11;
  for (int d = 1; d <= 3; ++d) {
    const std::int64_t m = 100 / (d + 1) + 1;
    // Non-overlapping: J = min(M, d + 1) is always small.
    for (std::int64_t n : {m * (d + 1) + 1, m * 9 + 5, m * 40 + 1}) {
      EXPECT_NEAR(Edf(0, d, m, n, false, false) /
                      BruteForceEdf(DiscreteNoise::kWhiteFm, d, m, n, false, false),
                  1, kRelTol)
          << "non-overlapping d " << d << " N " << n;
    }
    // Overlapping with M <= J_max terms.
    for (std::int64_t extra : {0, 1, 17, 99}) {
      const std::int64_t n = 1 + m * d + extra;
      EXPECT_NEAR(Edf(0, d, m, n, true, false) /
                      BruteForceEdf(DiscreteNoise::kWhiteFm, d, m, n, true, false),
                  1, kRelTol)
          << "overlapping d " << d << " N " << n;
    }
  }
}

TEST(GreenhallEdf, AsymptoticTablesMatchTheDiscreteEstimator) {
  // Beyond J_max the paper uses (1/r)(a0 − a1/r), the continuum limit of the basic sum.
  // Against the exact discrete EDF (white PM modified: Table 1 row alpha = 2; white FM
  // unmodified: Table 2 row alpha = 0, both exact fractions) the only difference is the
  // Riemann sum of a piecewise-polynomial sz² on the grid t = j/m, whose error is
  // O(1/m²); the observed coefficient is 1.5–1.7 (m = 29, 37), bounded here by 3/m².
  for (int d = 2; d <= 3; ++d) {
    const std::int64_t m = 100 / (d + 1) + 4;  // J = (d+1)·m > J_max
    const std::int64_t n = 12 * m;             // r >= d + 1
    const double tol = 3.0 / static_cast<double>(m * m);
    EXPECT_NEAR(
        Edf(2, d, m, n, true, true) / BruteForceEdf(DiscreteNoise::kWhitePm, d, m, n, true, true),
        1, tol)
        << "white PM modified d " << d;
    EXPECT_NEAR(
        Edf(0, d, m, n, true, false) / BruteForceEdf(DiscreteNoise::kWhiteFm, d, m, n, true, false),
        1, tol)
        << "white FM unmodified d " << d;
  }
}

TEST(GreenhallEdf, OverlappingWhiteFmFollowsSp1065SimpleFormula) {
  // SP 1065 Table 5 (docs/validation.md §1.2), OADEV white FM:
  //   edf_s = [3(N−1)/(2m) − 2(N−2)/N]·4m²/(4m² + 5).
  // In the asymptotic branch (m >= 34) the Greenhall–Riley value is r/(2/3 − 1/(3r)),
  // r = (N − 2m)/m, i.e. 3r/2 + 3/4 + O(1/r). The two brackets differ by
  // 1/4 − 3/(2m) − 3/(8r) + O(1/N) (|·| < 1/2) and Table 5 carries the factor
  // 1 − 5/(4m² + 5) the continuum limit lacks, so |edf/edf_s − 1| <= 5/(4m²) + 0.5/edf.
  for (std::int64_t n : {std::int64_t{1001}, std::int64_t{100001}, std::int64_t{10000001}}) {
    for (std::int64_t m = 34; 10 * m <= n; m = m * 5 / 4) {
      const double md = static_cast<double>(m);
      const double nd = static_cast<double>(n);
      const double simple =
          (3 * (nd - 1) / (2 * md) - 2 * (nd - 2) / nd) * 4 * md * md / (4 * md * md + 5);
      const double edf = Edf(0, 2, m, n, true, false);
      EXPECT_NEAR(edf / simple, 1, 5 / (4 * md * md) + 0.5 / edf) << "m " << m << " N " << n;
    }
  }
}

// Eqs. (7)–(10) of the paper evaluated as written, in long double (64-bit mantissa), with
// every summand j = 1..J−1 of the basic sum and no J_max. F = 0 stands for F = ∞. The
// direct second difference in sx loses about log10(F²) digits, so this is an oracle for
// F <= 1e4 (relative error ~1e-11) and a check of the library's cancellation-free sx.
using LongDouble = long double;

LongDouble OracleSw(LongDouble t, int alpha) {
  const LongDouble a = std::fabs(t);
  LongDouble p = 1;
  for (int i = 0; i < 3 - alpha; ++i) p *= a;
  if (alpha == 2) p = -p;
  if (alpha % 2 == 0) return p;
  return a == 0 ? 0 : p * std::log(a);
}

LongDouble OracleSx(LongDouble t, LongDouble f, int alpha) {
  if (f == 0) return OracleSw(t, alpha + 2);
  return f * f * (2 * OracleSw(t, alpha) - OracleSw(t - 1 / f, alpha) - OracleSw(t + 1 / f, alpha));
}

LongDouble OracleSz(LongDouble t, LongDouble f, int alpha, int d) {
  static const int kWeights[4][4] = {{0, 0, 0, 0}, {2, -1, 0, 0}, {6, -4, 1, 0}, {20, -15, 6, -1}};
  LongDouble s = kWeights[d][0] * OracleSx(t, f, alpha);
  for (int k = 1; k <= d; ++k) {
    s += kWeights[d][k] * (OracleSx(t - k, f, alpha) + OracleSx(t + k, f, alpha));
  }
  return s;
}

// M·sz(0)²/BS(J, M, S, F, α, d) with J = min(M, (d+1)·S), all summands.
double OracleEdf(int alpha, int d, std::int64_t m, std::int64_t n, bool overlapping, bool modified,
                 LongDouble f) {
  const LongDouble mt = static_cast<LongDouble>(Terms(d, m, n, overlapping, modified));
  const LongDouble s = overlapping ? static_cast<LongDouble>(m) : 1;
  const std::int64_t j_terms =
      std::min(static_cast<std::int64_t>(mt), (d + 1) * (overlapping ? m : 1));
  const LongDouble z0 = OracleSz(0, f, alpha, d);
  const LongDouble zj = OracleSz(j_terms / s, f, alpha, d);
  LongDouble bs = z0 * z0 + (1 - j_terms / mt) * zj * zj;
  for (std::int64_t j = 1; j < j_terms; ++j) {
    const LongDouble z = OracleSz(j / s, f, alpha, d);
    bs += 2 * (1 - j / mt) * z * z;
  }
  return static_cast<double>(mt * z0 * z0 / bs);
}

TEST(GreenhallEdf, ExactBranchesMatchTheDefinitionsInExtendedPrecision) {
  // Where J <= J_max the library evaluates the same basic sum in double, with sx in a
  // cancellation-free form; the oracle's own error is ~1e-11 at F = 1e4.
  constexpr double kRelTol = 1e-9;
  for (int d = 1; d <= 3; ++d) {
    for (int alpha = std::max(-4, 2 - 2 * d); alpha <= 2; ++alpha) {
      for (bool overlapping : {false, true}) {
        // Modified (F = 1): J <= J_max whenever (d+1)·m <= 100 or M <= 100.
        for (std::int64_t m : {1, 2, 5, 100 / (d + 1)}) {
          const std::int64_t n = 40 * m + 7;
          EXPECT_NEAR(Edf(alpha, d, m, n, overlapping, true) /
                          OracleEdf(alpha, d, m, n, overlapping, true, 1),
                      1, kRelTol)
              << "modified alpha " << alpha << " d " << d << " m " << m;
        }
        if (alpha == 2) continue;  // unmodified white PM: exact closed form, tested above
        // Unmodified: F = m while (d+1)·m <= J_max (always for alpha = 1), else F = ∞.
        const std::vector<std::int64_t> ms =
            overlapping ? std::vector<std::int64_t>{1, 3, 100 / (d + 1)}
                        : std::vector<std::int64_t>{1, 3, 33, 100, 1000, 10000};
        for (std::int64_t m : ms) {
          const std::int64_t n = 30 * m + 2;
          const bool f_is_m = alpha == 1 || (d + 1) * m <= 100;
          EXPECT_NEAR(Edf(alpha, d, m, n, overlapping, false) /
                          OracleEdf(alpha, d, m, n, overlapping, false, f_is_m ? m : 0),
                      1, kRelTol)
              << "unmodified alpha " << alpha << " d " << d << " m " << m << " overlapping "
              << overlapping;
        }
      }
    }
  }
}

TEST(GreenhallEdf, PublishedTablesAreTheContinuumLimitOfTheBasicSum) {
  // With J > J_max and r >= d + 1 the library uses Tables 1–3; the oracle sums all
  // (d+1)·m terms. Tables 1 and 2 print 3 decimals (half a unit: 5e-4 against
  // a0 − a1/r >= 0.6) and the grid t = j/m adds O(1/m²) (3e-5 at m = 200): 1e-3.
  constexpr double kTableRelTol = 1e-3;
  // Table 2's alpha = 1 row is the m → ∞ limit of unnormalized integrals (at m = 1000
  // still 0.1–0.2 % below it) and Table 3's b0 + b1·ln m approximates sz(0, m) to 1e-4:
  // 3e-3.
  constexpr double kFlickerPmRelTol = 3e-3;
  for (int d = 1; d <= 3; ++d) {
    for (int alpha = std::max(-4, 2 - 2 * d); alpha <= 2; ++alpha) {
      constexpr std::int64_t kM = 200;
      const std::int64_t n = 20 * kM + 1;
      EXPECT_NEAR(Edf(alpha, d, kM, n, true, true) / OracleEdf(alpha, d, kM, n, true, true, 1), 1,
                  kTableRelTol)
          << "Table 1, alpha " << alpha << " d " << d;
      if (alpha <= 0) {
        EXPECT_NEAR(Edf(alpha, d, kM, n, true, false) / OracleEdf(alpha, d, kM, n, true, false, 0),
                    1, kTableRelTol)
            << "Table 2, alpha " << alpha << " d " << d;
      }
      if (alpha == 1) {
        constexpr std::int64_t kMFlicker = 1000;
        const std::int64_t nf = 20 * kMFlicker + 1;
        EXPECT_NEAR(Edf(1, d, kMFlicker, nf, true, false) /
                        OracleEdf(1, d, kMFlicker, nf, true, false, kMFlicker),
                    1, kFlickerPmRelTol)
            << "Tables 2 and 3, d " << d;
      }
    }
  }
}

TEST(GreenhallEdf, ReducedSumBelowRIsDPlusOneApproximatesTheFullSum) {
  // With J > J_max and r < d + 1 the paper keeps J_max summands at spacing 1/m' = r/J_max
  // instead of M at spacing 1/m. For F = 1 (modified) and F = ∞ (unmodified, alpha <= 0)
  // that is a coarser Riemann sum of the same function, error O((r/J_max)²) at the kinks
  // of sz: bound 2·((d+1)/J_max)². For flicker PM (unmodified, alpha = 1) the paper also
  // sets F = m' in sz (and normalizes by Table 3 at the true m), which smooths the
  // logarithmic peaks of sz at scale 1/m' rather than 1/m; against the full sum with F = m
  // this overestimates the EDF by 0.5–4 % (measured for r in [1, d+1), d = 1..3). That is
  // the published algorithm; the bound 5e-2 guards the choice (F = m would be 15–50 % low).
  constexpr double kFlickerPmReducedSumRelTol = 5e-2;
  constexpr std::int64_t kM = 2000;
  for (int d = 1; d <= 3; ++d) {
    const double spacing = (d + 1) / 100.0;
    for (double r : {0.5 * (d + 1), d + 0.9}) {
      const auto big_m = static_cast<std::int64_t>(std::llround(r * kM));
      for (int alpha = std::max(-4, 2 - 2 * d); alpha <= 2; ++alpha) {
        const std::int64_t n_mod = big_m + (kM + kM * d) - 1;  // M = N − L + 1
        EXPECT_NEAR(
            Edf(alpha, d, kM, n_mod, true, true) / OracleEdf(alpha, d, kM, n_mod, true, true, 1), 1,
            2 * spacing * spacing)
            << "modified alpha " << alpha << " d " << d << " r " << r;
        if (alpha == 2) continue;  // unmodified white PM: exact closed form
        const std::int64_t n = big_m + (1 + kM * d) - 1;
        const double edf = Edf(alpha, d, kM, n, true, false);
        if (alpha <= 0) {
          EXPECT_NEAR(edf / OracleEdf(alpha, d, kM, n, true, false, 0), 1, 2 * spacing * spacing)
              << "unmodified alpha " << alpha << " d " << d << " r " << r;
        } else {
          const double full = OracleEdf(1, d, kM, n, true, false, kM);
          EXPECT_GT(edf, full) << "d " << d << " r " << r;
          EXPECT_NEAR(edf / full, 1, kFlickerPmReducedSumRelTol) << "d " << d << " r " << r;
        }
      }
    }
  }
}

// Relative step of edf at m compared with the log-log extrapolation from m − 2, m − 1.
double StepAt(int alpha, int d, std::int64_t m, std::int64_t n) {
  const double e1 = std::log(Edf(alpha, d, m - 2, n, true, false));
  const double e2 = std::log(Edf(alpha, d, m - 1, n, true, false));
  const double l1 = std::log(static_cast<double>(m - 2));
  const double l2 = std::log(static_cast<double>(m - 1));
  const double l3 = std::log(static_cast<double>(m));
  const double predicted = e2 + (e2 - e1) * (l3 - l2) / (l2 - l1);
  return std::exp(std::log(Edf(alpha, d, m, n, true, false)) - predicted) - 1;
}

TEST(GreenhallEdf, UnmodifiedBranchesJoinAtJmax) {
  // Case 2, overlapping: at m = floor(J_max/(d+1)) + 1 the exact sum with F = m gives way
  // to the Table 2 asymptote, the continuum limit of F = ∞. The step is the model change
  // F = m → ∞ (plus the asymptote's O(1/m²) discretization, ~1e-3 here). For white FM
  // sx(0) changes by 2/m (see WhiteFmNonOverlappingEdf), so sz(0) = 6·sz∞(0)·(1 − c/m)
  // with c = w0/(3·sz∞(0)): 6/(3·4) = 1/2 for d = 2, 20/(3·12) = 5/9 for d = 3, and the
  // EDF steps up by (1 − c/m)^−2 − 1 (3.0 %, 4.4 %). The neglected terms are O(c²/m²)
  // plus the discretization, 3e-3 at most here.
  constexpr double kWhiteFmStepTol = 4e-3;
  // For alpha <= −1 the F = m and F = ∞ models differ by O(1/m²): about 1.5/m² for
  // alpha = −1 (2.2e-3 at m = 26), far less for the others; with the discretization
  // the bound is 3e-3.
  constexpr double kSmootherNoiseStepTol = 3e-3;
  constexpr std::int64_t kN = 1000001;  // r >> d + 1: M plays no role
  for (int d = 2; d <= 3; ++d) {
    const std::int64_t m_switch = 100 / (d + 1) + 1;
    const double c = d == 2 ? 0.5 : 5.0 / 9.0;
    const double expected = std::pow(1 - c / static_cast<double>(m_switch), -2) - 1;
    EXPECT_NEAR(StepAt(0, d, m_switch, kN), expected, kWhiteFmStepTol) << "d " << d;
    for (int alpha = -1; alpha + 2 * d > 1 && alpha >= -4; --alpha) {
      EXPECT_LE(std::abs(StepAt(alpha, d, m_switch, kN)), kSmootherNoiseStepTol)
          << "alpha " << alpha << " d " << d;
    }
    // Just before the switch the curve is smooth: the extrapolation error alone.
    constexpr double kSmoothTol = 2e-4;
    EXPECT_LE(std::abs(StepAt(0, d, m_switch - 1, kN)), kSmoothTol);
  }
}

TEST(GreenhallEdf, AsymptoteAndReducedSumJoinAtRIsDPlusOne) {
  // When r = M/m drops below d + 1 the asymptote gives way to the basic sum over
  // J_max points at spacing r/J_max <= (d+1)/J_max: the same continuum quantity on a
  // coarser grid, whose Riemann error at the kinks of sz is O(spacing²). Bound:
  // 2·((d+1)/J_max)² (1.8e-3 for d = 2, 3.2e-3 for d = 3).
  constexpr std::int64_t kN = 100001;
  for (int d = 2; d <= 3; ++d) {
    const std::int64_t m_switch = kN / (2 * d + 1) + 1;  // first m with r < d + 1
    const double spacing = (d + 1) / 100.0;
    for (int alpha = 0; alpha + 2 * d > 1 && alpha >= -4; --alpha) {
      EXPECT_LE(std::abs(StepAt(alpha, d, m_switch, kN)), 2 * spacing * spacing)
          << "alpha " << alpha << " d " << d;
    }
  }
}

TEST(GreenhallEdf, PositiveFiniteAndBoundedOverTheDomain) {
  // A quadratic form in M Gaussian terms has 1 <= (tr C)²/tr(C²) <= M; the rounding
  // allowance is for the last few ulps of the sums.
  constexpr double kRoundingRel = 1e-12;
  for (std::int64_t n : {std::int64_t{2}, std::int64_t{4}, std::int64_t{7}, std::int64_t{31},
                         std::int64_t{1001}, std::int64_t{100001}, std::int64_t{1} << 40}) {
    for (bool modified : {false, true}) {
      for (bool overlapping : {false, true}) {
        for (int d = 1; d <= 3; ++d) {
          for (int alpha = -4; alpha <= 2; ++alpha) {
            if (alpha + 2 * d <= 1) continue;
            for (std::int64_t m = 1; Terms(d, m, n, overlapping, modified) >= 1;
                 m = m < 40 ? m + 1 : m * 3 / 2) {
              const double edf = Edf(alpha, d, m, n, overlapping, modified);
              const double big_m = static_cast<double>(Terms(d, m, n, overlapping, modified));
              EXPECT_TRUE(std::isfinite(edf));
              EXPECT_GE(edf, 1 - kRoundingRel)
                  << "alpha " << alpha << " d " << d << " m " << m << " N " << n;
              EXPECT_LE(edf, big_m * (1 + kRoundingRel))
                  << "alpha " << alpha << " d " << d << " m " << m << " N " << n;
            }
          }
        }
      }
    }
  }
}

TEST(GreenhallEdf, SingleTermHasOneDegreeOfFreedom) {
  for (int d = 1; d <= 3; ++d) {
    for (int alpha = std::max(-4, 2 - 2 * d); alpha <= 2; ++alpha) {
      for (bool modified : {false, true}) {
        for (bool overlapping : {false, true}) {
          const std::int64_t m = 7;
          const std::int64_t n = (modified ? m : 1) + m * d;  // N = L: M = 1
          EXPECT_DOUBLE_EQ(Edf(alpha, d, m, n, overlapping, modified), 1.0);
          Result<double> short_record = GreenhallEdf(alpha, d, m, n - 1, overlapping, modified);
          EXPECT_EQ(short_record.status().code(), StatusCode::kInvalidArgument);
          EXPECT_THAT(short_record.status().message(), HasSubstr("too short"));
        }
      }
    }
  }
}

TEST(GreenhallEdf, RejectsArgumentsOutsideTheDomain) {
  auto code = [](int alpha, int d, std::int64_t m, std::int64_t n) {
    return GreenhallEdf(alpha, d, m, n, true, false).status().code();
  };
  constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;
  EXPECT_EQ(code(3, 2, 1, 1001), kInvalid);
  EXPECT_EQ(code(-5, 3, 1, 1001), kInvalid);
  EXPECT_EQ(code(0, 0, 1, 1001), kInvalid);
  EXPECT_EQ(code(0, 4, 1, 1001), kInvalid);
  EXPECT_EQ(code(-1, 1, 1, 1001), kInvalid);  // alpha + 2d = 1
  EXPECT_EQ(code(-2, 1, 1, 1001), kInvalid);
  EXPECT_EQ(code(-3, 2, 1, 1001), kInvalid);
  EXPECT_EQ(code(-4, 2, 1, 1001), kInvalid);
  EXPECT_EQ(code(0, 2, 0, 1001), kInvalid);
  EXPECT_EQ(code(0, 2, -3, 1001), kInvalid);
  EXPECT_EQ(code(0, 2, 1, -1), kInvalid);
  EXPECT_EQ(code(0, 2, 1, 0), kInvalid);
  EXPECT_EQ(code(0, 2, 501, 1001), kInvalid);  // L = 1003 > N
  EXPECT_EQ(code(0, 2, std::numeric_limits<std::int64_t>::max(), 1001), kInvalid);
  EXPECT_EQ(code(0, 2, 1, (std::int64_t{1} << 53) + 1), kInvalid);
  EXPECT_TRUE(GreenhallEdf(0, 2, 500, 1001, true, false).ok());  // L = N
  EXPECT_TRUE(GreenhallEdf(-4, 3, 1, std::int64_t{1} << 53, true, true).ok());
}

// ---------------------------------------------------------------------------------------
// Chi-square interval.

// Regularized lower incomplete gamma P(a, x) by its series e^−x·x^a·Σ x^k/Γ(a+k+1): all
// terms positive, so it is accurate to a few ulps per term for the x used here (< 200).
double GammaP(double a, double x) {
  double term = std::exp(-x + a * std::log(x) - std::lgamma(a + 1));
  double sum = term;
  for (int k = 1; k < 2000 && term > 1e-18 * sum; ++k) {
    term *= x / (a + k);
    sum += term;
  }
  return sum;
}
double ChiSquareCdf(double q, double nu) { return GammaP(nu / 2, q / 2); }

// The quantiles implied by an interval: q = edf·dev²/bound².
double QuantileFromBound(double dev, double edf, double bound) {
  return edf * dev * dev / (bound * bound);
}

TEST(ChiSquareInterval, QuantilesHaveTheRequestedProbabilities) {
  // Boost's quantiles are accurate to a few ulps; recovering q through the bound and
  // evaluating the CDF (slope q·pdf(q) = O(1)) loses a few more; 1e-12 is ~5000 ulps.
  constexpr double kProbabilityTol = 1e-12;
  for (double confidence : {kOneSigma, 0.9, 0.95, 0.99}) {
    const double p = 1 - confidence;
    for (double edf : {0.5, 1.0, 2.0, 7.5, 10.0, 100.0, 333.3}) {
      constexpr double kDev = 0.37;
      Result<DeviationInterval> ci = ChiSquareInterval(kDev, edf, confidence);
      ASSERT_TRUE(ci.ok()) << ci.status();
      const double q_lo = QuantileFromBound(kDev, edf, ci->hi);
      const double q_hi = QuantileFromBound(kDev, edf, ci->lo);
      EXPECT_NEAR(ChiSquareCdf(q_lo, edf), p / 2, kProbabilityTol) << "edf " << edf;
      EXPECT_NEAR(ChiSquareCdf(q_hi, edf), 1 - p / 2, kProbabilityTol) << "edf " << edf;
      if (edf == 1.0) {  // χ²₁ = Z²: P(χ² <= q) = erf(√(q/2))
        EXPECT_NEAR(std::erf(std::sqrt(q_lo / 2)), p / 2, kProbabilityTol);
        EXPECT_NEAR(std::erf(std::sqrt(q_hi / 2)), 1 - p / 2, kProbabilityTol);
      }
      if (edf == 2.0) {  // exponential: q(P) = −2 ln(1 − P)
        constexpr double kRelTol = 1e-13;
        EXPECT_NEAR(q_lo / (-2 * std::log1p(-p / 2)), 1, kRelTol);
        EXPECT_NEAR(q_hi / (-2 * std::log(p / 2)), 1, kRelTol);
      }
      if (edf == 10.0 || edf == 100.0) {  // even: 1 − e^−x Σ_{i<ν/2} x^i/i!, x = q/2
        auto cdf_even = [edf](double q) {
          const double x = q / 2;
          double term = std::exp(-x);
          double sum = 0;
          for (int i = 0; i < static_cast<int>(edf) / 2; ++i) {
            sum += term;
            term *= x / (i + 1);
          }
          return 1 - sum;
        };
        EXPECT_NEAR(cdf_even(q_lo), p / 2, kProbabilityTol);
        EXPECT_NEAR(cdf_even(q_hi), 1 - p / 2, kProbabilityTol);
      }
    }
  }
}

TEST(ChiSquareInterval, LargeEdfFollowsWilsonHilferty) {
  // Wilson–Hilferty: χ²_P(ν) ≈ ν(1 − 2/(9ν) + z_P·√(2/(9ν)))³ with relative error
  // O(ν^−3/2); at |z| = 1 the coefficient is about 0.05, bounded here by 0.2.
  for (double edf : {100.0, 1000.0, 1e4, 1e6}) {
    constexpr double kDev = 2.5;
    Result<DeviationInterval> ci = ChiSquareInterval(kDev, edf, kOneSigma);  // z = ±1
    ASSERT_TRUE(ci.ok()) << ci.status();
    const double tol = 0.2 * std::pow(edf, -1.5);
    for (double z : {-1.0, 1.0}) {
      const double wh = edf * std::pow(1 - 2 / (9 * edf) + z * std::sqrt(2 / (9 * edf)), 3);
      const double q = QuantileFromBound(kDev, edf, z < 0 ? ci->hi : ci->lo);
      EXPECT_NEAR(q / wh, 1, tol) << "edf " << edf << " z " << z;
    }
  }
}

TEST(ChiSquareInterval, ContainsTheDeviationAndNarrowsWithEdf) {
  constexpr double kDev = 1.7e-3;
  double previous_width = std::numeric_limits<double>::infinity();
  for (double edf : {0.3, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0, 1e3, 1e4, 1e6, 1e9}) {
    Result<DeviationInterval> ci = ChiSquareInterval(kDev, edf, 0.95);
    ASSERT_TRUE(ci.ok()) << ci.status();
    EXPECT_LT(ci->lo, kDev);
    EXPECT_GT(ci->hi, kDev);
    const double width = ci->hi - ci->lo;
    EXPECT_LT(width, previous_width) << "edf " << edf;
    previous_width = width;
  }
  // Relative half-width → z/√(2·edf), z = Φ⁻¹(0.975); the corrections are O(1/edf)
  // (1e-9) and hi − lo cancels ~5 of 16 digits, so 1e-8 relative.
  constexpr double kZ975 = 1.959963984540054;
  constexpr double kHalfWidthRelTol = 1e-8;
  Result<DeviationInterval> tight = ChiSquareInterval(kDev, 1e9, 0.95);
  ASSERT_TRUE(tight.ok());
  EXPECT_NEAR((tight->hi - tight->lo) / (2 * kDev) / (kZ975 / std::sqrt(2e9)), 1, kHalfWidthRelTol);
  // A zero deviation has a zero interval.
  Result<DeviationInterval> zero = ChiSquareInterval(0, 10, kOneSigma);
  ASSERT_TRUE(zero.ok());
  EXPECT_EQ(zero->lo, 0);
  EXPECT_EQ(zero->hi, 0);
  // Higher confidence, wider interval.
  EXPECT_GT(ChiSquareInterval(kDev, 20, 0.99)->hi, ChiSquareInterval(kDev, 20, 0.9)->hi);
  EXPECT_LT(ChiSquareInterval(kDev, 20, 0.99)->lo, ChiSquareInterval(kDev, 20, 0.9)->lo);
}

TEST(ChiSquareInterval, RejectsInvalidArgumentsWithoutThrowing) {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;
  EXPECT_EQ(ChiSquareInterval(-1, 10, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(kNan, 10, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(kInf, 10, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 0, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, -2, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, kNan, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, kInf, 0.68).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 10, 0).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 10, 1).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 10, -0.5).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 10, 1.5).status().code(), kInvalid);
  EXPECT_EQ(ChiSquareInterval(1, 10, kNan).status().code(), kInvalid);
  // Extreme but valid inputs: either a finite interval or an error, never an exception.
  for (double edf : {1e-300, 1e-30, 1e-3, 1e300}) {
    for (double confidence : {1e-12, 0.5, 1 - 1e-15}) {
      Result<DeviationInterval> ci(InvalidArgumentError("unset"));
      EXPECT_NO_THROW(ci = ChiSquareInterval(1, edf, confidence)) << "edf " << edf;
      if (ci.ok()) {
        EXPECT_TRUE(std::isfinite(ci->lo) && std::isfinite(ci->hi)) << "edf " << edf;
        EXPECT_LE(ci->lo, ci->hi);
      } else {
        EXPECT_EQ(ci.status().code(), kInvalid);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Noise identification.

std::vector<double> WhiteNoise(std::uint64_t seed, std::size_t n) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<double> v(n);
  for (double& x : v) x = normal(rng);
  return v;
}

// x_0 = 0, x_{k+1} = x_k + y_k: one more point than y.
std::vector<double> Integrate(const std::vector<double>& y) {
  std::vector<double> x(y.size() + 1, 0.0);
  for (std::size_t k = 0; k < y.size(); ++k) x[k + 1] = x[k] + y[k];
  return x;
}

// 1/f noise by Kasdin–Walter fractional integration of white noise: impulse response
// h_0 = 1, h_k = h_{k−1}·(k − 1/2)/k of (1 − B)^(−1/2), applied by direct convolution.
std::vector<double> FlickerNoise(std::uint64_t seed, std::size_t n) {
  const std::vector<double> w = WhiteNoise(seed, n);
  std::vector<double> h(n);
  h[0] = 1;
  for (std::size_t k = 1; k < n; ++k) h[k] = h[k - 1] * (static_cast<double>(k) - 0.5) / k;
  std::vector<double> y(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    double s = 0;
    for (std::size_t k = 0; k <= i; ++k) s += h[k] * w[i - k];
    y[i] = s;
  }
  return y;
}

NoiseId Identify(const std::vector<double>& x, int dmax) {
  Result<NoiseId> id = IdentifyNoiseLag1Acf(x, dmax);
  EXPECT_TRUE(id.ok()) << id.status();
  return id.ok() ? *id : NoiseId{99, 99, 99, 99};
}

// Misidentification. For the white-type series (white PM, and white FM / random-walk FM
// after one or two differences) rho ≈ r1 has sd ≈ 1/√N, so alpha_estimate = −2·rho + ...
// has sd ≈ 2/√N: 0.063 at N = 1000, against a rounding margin of 0.5 (8σ), and the
// random-walk stages have rho ≈ 0.5 against the 0.25 threshold. For flicker FM at
// N = 4097 the estimate's sd is 0.057 (400 seeds offline; the rounding margin is 8.8σ)
// and rho at the first difference is 0.43 ± 0.011 (the threshold is 16σ away). Every
// seed is expected to pass.
constexpr std::size_t kWhiteTypePoints = 1000;
constexpr std::size_t kFlickerPoints = 4096;
constexpr std::uint64_t kSeeds[] = {1, 2, 3, 4, 5};

TEST(IdentifyNoiseLag1Acf, WhitePm) {
  for (std::uint64_t seed : kSeeds) {
    const NoiseId id = Identify(WhiteNoise(seed, kWhiteTypePoints), 2);
    EXPECT_EQ(id.alpha, 2) << "seed " << seed;
    EXPECT_EQ(id.differences, 0);
    EXPECT_NEAR(id.alpha_estimate, 2, 0.5);
  }
}

TEST(IdentifyNoiseLag1Acf, WhiteFm) {
  for (std::uint64_t seed : kSeeds) {
    const NoiseId id = Identify(Integrate(WhiteNoise(seed, kWhiteTypePoints)), 2);
    EXPECT_EQ(id.alpha, 0) << "seed " << seed;
    EXPECT_EQ(id.differences, 1);
  }
}

TEST(IdentifyNoiseLag1Acf, RandomWalkFm) {
  for (std::uint64_t seed : kSeeds) {
    const std::vector<double> x = Integrate(Integrate(WhiteNoise(seed, kWhiteTypePoints)));
    for (int dmax : {2, 3}) {
      const NoiseId id = Identify(x, dmax);
      EXPECT_EQ(id.alpha, -2) << "seed " << seed << " dmax " << dmax;
      EXPECT_EQ(id.differences, 2);
    }
  }
}

TEST(IdentifyNoiseLag1Acf, FlickerFm) {
  for (std::uint64_t seed : kSeeds) {
    const NoiseId id = Identify(Integrate(FlickerNoise(seed, kFlickerPoints)), 2);
    EXPECT_EQ(id.alpha, -1) << "seed " << seed << " estimate " << id.alpha_estimate;
    EXPECT_EQ(id.differences, 2);
  }
}

TEST(IdentifyNoiseLag1Acf, FlickerPm) {
  // Same statistics as flicker FM, one difference earlier.
  for (std::uint64_t seed : kSeeds) {
    const NoiseId id = Identify(FlickerNoise(seed, kFlickerPoints), 2);
    EXPECT_EQ(id.alpha, 1) << "seed " << seed << " estimate " << id.alpha_estimate;
    EXPECT_EQ(id.differences, 1);
  }
}

TEST(IdentifyNoiseLag1Acf, DecimatedWhiteFmIsStillWhiteFm) {
  constexpr std::size_t kM = 64;
  for (std::uint64_t seed : kSeeds) {
    const std::vector<double> x = Integrate(WhiteNoise(seed, kM * kWhiteTypePoints));
    std::vector<double> decimated;
    for (std::size_t i = 0; i < x.size(); i += kM) decimated.push_back(x[i]);
    EXPECT_EQ(Identify(decimated, 2).alpha, 0) << "seed " << seed;
  }
}

TEST(IdentifyNoiseLag1Acf, DifferencesWhileRhoIsAtLeastAQuarter) {
  // AR(1) y_n = φ·y_{n−1} + w_n has r1 = φ, rho = φ/(1+φ). rho = 0.30 (φ = 3/7) must be
  // differenced once, rho = 0.20 (φ = 1/4) not. sd(r1) ≈ √((1−φ²)/N) = 0.006 at
  // N = 20000, i.e. sd(rho) ≈ 0.003: both are 14σ or more from 0.25.
  constexpr std::size_t kPoints = 20000;
  for (double phi : {3.0 / 7.0, 0.25}) {
    std::vector<double> y = WhiteNoise(11, kPoints);
    for (std::size_t i = 1; i < y.size(); ++i) y[i] += phi * y[i - 1];
    const NoiseId id = Identify(y, 2);
    EXPECT_EQ(id.differences, phi > 0.3 ? 1 : 0) << "phi " << phi << " rho " << id.rho;
  }
}

TEST(IdentifyNoiseLag1Acf, ClampsToTheRangeOfDmax) {
  // Random-run FM (alpha = −4): three integrations of white noise.
  const std::vector<double> x = Integrate(Integrate(Integrate(WhiteNoise(7, kWhiteTypePoints))));
  const NoiseId two = Identify(x, 2);
  EXPECT_EQ(two.alpha, -2);
  EXPECT_EQ(two.differences, 2);
  EXPECT_LT(two.alpha_estimate, -2.5);  // rho ≈ 0.5 at d = 2: estimate ≈ −3
  const NoiseId three = Identify(x, 3);
  EXPECT_EQ(three.alpha, -4);
  EXPECT_EQ(three.differences, 3);
  const NoiseId one = Identify(Integrate(Integrate(WhiteNoise(8, kWhiteTypePoints))), 1);
  EXPECT_EQ(one.alpha, 0);
}

TEST(IdentifyNoiseLag1Acf, NoiseFreeSeriesIsWhitePmWithoutDividingByZero) {
  std::vector<double> constant(100, 5.0);
  std::vector<double> quadratic(100);
  std::vector<double> zeros(100, 0.0);
  for (std::size_t i = 0; i < quadratic.size(); ++i) {
    const double t = static_cast<double>(i);
    quadratic[i] = 1e6 + 3 * t - 0.25 * t * t;
  }
  for (const auto* x : {&constant, &quadratic, &zeros}) {
    const NoiseId id = Identify(*x, 2);
    EXPECT_EQ(id.alpha, 2);
    EXPECT_EQ(id.differences, 0);
    EXPECT_EQ(id.rho, 0);
    EXPECT_EQ(id.alpha_estimate, 2);
  }
  // Tiny noise on a large offset is still noise (1e-10 relative, far above rounding).
  std::vector<double> x = Integrate(WhiteNoise(9, kWhiteTypePoints));
  for (double& v : x) v = 1e3 + 1e-7 * v;
  EXPECT_EQ(Identify(x, 2).alpha, 0);
}

TEST(IdentifyNoiseLag1Acf, RejectsBadInput) {
  constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;
  const std::vector<double> ok = WhiteNoise(3, kMinNoiseIdPoints);
  EXPECT_TRUE(IdentifyNoiseLag1Acf(ok, 2).ok());
  const std::vector<double> too_short(ok.begin(), ok.end() - 1);
  EXPECT_EQ(IdentifyNoiseLag1Acf(too_short, 2).status().code(), kInvalid);
  EXPECT_EQ(IdentifyNoiseLag1Acf({}, 2).status().code(), kInvalid);
  EXPECT_EQ(IdentifyNoiseLag1Acf(ok, 0).status().code(), kInvalid);
  EXPECT_EQ(IdentifyNoiseLag1Acf(ok, 4).status().code(), kInvalid);
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    std::vector<double> x = ok;
    x[17] = bad;
    Result<NoiseId> id = IdentifyNoiseLag1Acf(x, 2);
    EXPECT_EQ(id.status().code(), kInvalid);
    EXPECT_THAT(id.status().message(), HasSubstr("17"));
  }
}

TEST(IdentifyNoiseLag1Acf, AlphaIsTheRoundedClampedEstimate) {
  for (std::uint64_t seed : kSeeds) {
    for (const std::vector<double>& x :
         {WhiteNoise(seed, 200), Integrate(WhiteNoise(seed, 200)), FlickerNoise(seed, 200)}) {
      const NoiseId id = Identify(x, 2);
      EXPECT_EQ(id.alpha, std::clamp(static_cast<int>(std::round(id.alpha_estimate)), -2, 2));
      EXPECT_DOUBLE_EQ(id.alpha_estimate, -2 * (id.rho + id.differences) + 2);
    }
  }
}

}  // namespace
}  // namespace gyrocal::analysis
