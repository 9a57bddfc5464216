#include "gyrocal/analysis/uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <utility>

namespace gyrocal::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
// The standard normal distribution's 0.975 quantile.
constexpr double kNormal975 = 1.959963984540054;

// ∫_0^k of Student's t density with ν dof, by composite Simpson's rule on 4000 intervals
// (error ~ (k/4000)⁴·max|f⁗| < 1e-13 for the k and ν below): an evaluation of the t
// distribution that shares nothing with Boost.Math's quantile.
double TProbabilityFromZero(double k, double nu) {
  const double c = std::exp(std::lgamma((nu + 1) / 2) - std::lgamma(nu / 2)) / std::sqrt(nu * kPi);
  const auto f = [&](double t) { return c * std::pow(1 + t * t / nu, -(nu + 1) / 2); };
  constexpr int kIntervals = 4000;
  const double h = k / kIntervals;
  double s = f(0) + f(k);
  for (int i = 1; i < kIntervals; ++i) s += (i % 2 ? 4 : 2) * f(i * h);
  return s * h / 3;
}

TEST(CoverageFactorTest, MatchesGumTableG2At95Percent) {
  // GUM (JCGM 100:2008) Table G.2, column p = 95 %, printed to two decimals: each value is
  // within half a unit of its last digit.
  constexpr double kPrinted = 0.005;
  const std::pair<double, double> table[] = {{1, 12.71}, {2, 4.30},  {3, 3.18},
                                             {4, 2.78},  {5, 2.57},  {10, 2.23},
                                             {20, 2.09}, {50, 2.01}, {kInf, 1.96}};
  for (const auto& [nu, t] : table) EXPECT_NEAR(CoverageFactor(nu), t, kPrinted) << "nu " << nu;
}

TEST(CoverageFactorTest, ExactWhereTheQuantileHasAClosedForm) {
  // Rounding: a quantile found by iteration to about 1e-15 relative; 1e-12 leaves room.
  constexpr double kRel = 1e-12;
  // ν = 1 (Cauchy): t = tan(π(p − 1/2)).
  EXPECT_NEAR(CoverageFactor(1), std::tan(kPi * 0.475), kRel * 12.7);
  // ν = 2: F(t) = 1/2 + t/(2√(2 + t²)), so t = a·√(2/(1 − a²)) with a = 2p − 1 = 0.95.
  EXPECT_NEAR(CoverageFactor(2), 0.95 * std::sqrt(2 / (1 - 0.95 * 0.95)), kRel * 4.3);
  // ν = 4: t = 2√(q − 1), q = cos(arccos(√α)/3)/√α, α = 4p(1 − p).
  const double alpha = 4 * 0.975 * 0.025;
  const double q = std::cos(std::acos(std::sqrt(alpha)) / 3) / std::sqrt(alpha);
  EXPECT_NEAR(CoverageFactor(4), 2 * std::sqrt(q - 1), kRel * 2.8);
  EXPECT_NEAR(CoverageFactor(kInf), kNormal975, kRel * 2);
}

TEST(CoverageFactorTest, NonIntegerDofIsTheExactQuantile) {
  // Welch–Satterthwaite gives ν such as 3.5: the factor must cover 95 % of t(ν) exactly, not
  // be read from the nearest row of the table. Simpson's rule above bounds the check at 1e-10.
  constexpr double kIntegration = 1e-10;
  double previous = kInf;
  for (double nu : {0.7, 1.5, 2.5, 3.5, 4.2, 7.77, 11.08, 150.5}) {
    const double k = CoverageFactor(nu);
    EXPECT_NEAR(TProbabilityFromZero(k, nu), 0.475, kIntegration) << "nu " << nu;
    EXPECT_LT(k, previous) << "k falls as nu grows, nu " << nu;
    previous = k;
  }
  EXPECT_GT(CoverageFactor(3.5), CoverageFactor(4));
  EXPECT_LT(CoverageFactor(3.5), CoverageFactor(3));
  // Very many dof approach the normal quantile (Cornish–Fisher expansion): t_0.975(ν) − z =
  // (z³ + z)/(4ν) + (5z⁵ + 16z³ + 3z)/(96ν²) + …, the second term 2.8/ν²; plus the rounding
  // of a difference of two numbers near 2 (a few 1e-16).
  for (double nu : {1e3, 1e6, 1e9}) {
    EXPECT_NEAR(CoverageFactor(nu) - kNormal975, (std::pow(kNormal975, 3) + kNormal975) / (4 * nu),
                3.0 / (nu * nu) + 1e-15)
        << "nu " << nu;
  }
}

TEST(CoverageFactorTest, UndefinedWithoutPositiveDof) {
  EXPECT_TRUE(std::isnan(CoverageFactor(0)));
  EXPECT_TRUE(std::isnan(CoverageFactor(-1)));
  EXPECT_TRUE(std::isnan(CoverageFactor(std::nan(""))));
}

TEST(UncertaintyBudgetTest, DefaultCoverageFactorFollowsTheEffectiveDof) {
  // One type A component with 3 dof (an 8-position accelerometer fit, σ from its residuals):
  // k = t_0.975(3) = 3.18, where k = 2 would cover only about 86 %.
  UncertaintyBudget fit("bias", "m/s^2", 0.01);
  fit.Add("fit covariance", UncertaintyKind::kTypeA, 2e-5, "m/s^2", 1, 3);
  EXPECT_EQ(fit.effective_dof(), 3);
  EXPECT_EQ(fit.coverage_factor(), CoverageFactor(3));
  EXPECT_NEAR(fit.coverage_factor(), 3.18, 0.005);
  EXPECT_DOUBLE_EQ(fit.expanded_uncertainty(), CoverageFactor(3) * 2e-5);
  // An equal type B component (infinite dof) raises ν_eff to 3·(2u²)²/u⁴ = 12 and lowers k.
  fit.Add("reference", UncertaintyKind::kTypeB, 2e-5, "m/s^2");
  EXPECT_DOUBLE_EQ(fit.effective_dof(), 12);
  EXPECT_EQ(fit.coverage_factor(), CoverageFactor(fit.effective_dof()));
  // Type B only: ν_eff = ∞ and k = 1.96.
  UncertaintyBudget b("scale_factor", "1", 1);
  b.AddRelative("reference standard", UncertaintyKind::kTypeB, 1e-5);
  EXPECT_EQ(b.coverage_factor(), CoverageFactor(kInf));
  // A method may still state its own k; it replaces k(ν_eff).
  fit.set_coverage_factor(2);
  EXPECT_EQ(fit.coverage_factor(), 2);
  EXPECT_DOUBLE_EQ(fit.expanded_uncertainty(), 2 * fit.combined_standard_uncertainty());
}

TEST(UncertaintyBudgetTest, EmptyBudgetIsZero) {
  UncertaintyBudget b("sensitivity", "1", 1.0);
  EXPECT_EQ(b.combined_standard_uncertainty(), 0);
  EXPECT_EQ(b.expanded_uncertainty(), 0);
  EXPECT_TRUE(std::isinf(b.effective_dof()));
}

TEST(UncertaintyBudgetTest, RootSumOfSquaresWithSensitivities) {
  // 3-4-5: c·u = 2·1.5 = 3 and |−0.5|·8 = 4 combine to exactly 5.
  UncertaintyBudget b("delay", "s", 1e-3);
  b.Add("timing", UncertaintyKind::kTypeB, 1.5, "us", 2.0)
      .Add("fit", UncertaintyKind::kTypeA, 8, "us", -0.5);
  EXPECT_DOUBLE_EQ(b.components()[1].contribution(), 4);
  EXPECT_DOUBLE_EQ(b.combined_standard_uncertainty(), 5);
  // No dof given: ν_eff = ∞, so k is the normal 95 % quantile.
  EXPECT_DOUBLE_EQ(b.expanded_uncertainty(), 5 * kNormal975);
  b.set_coverage_factor(3);
  EXPECT_DOUBLE_EQ(b.expanded_uncertainty(), 15);
}

TEST(UncertaintyBudgetTest, RelativeComponentScalesWithValue) {
  UncertaintyBudget b("sensitivity", "mV/(deg/s)", -20);
  b.AddRelative("reference standard (certificate X-1)", UncertaintyKind::kTypeB, 5e-4);
  EXPECT_DOUBLE_EQ(b.combined_standard_uncertainty(), 0.01);
  EXPECT_EQ(b.components()[0].unit, "1");
}

TEST(UncertaintyBudgetTest, SurvivesContributionsFarApartInMagnitude) {
  // Without scaling, 1e-200² underflows to 0 and 1e200² overflows.
  UncertaintyBudget tiny("x", "1", 0), huge("y", "1", 0);
  tiny.Add("a", UncertaintyKind::kTypeA, 3e-200, "1")
      .Add("b", UncertaintyKind::kTypeA, 4e-200, "1");
  huge.Add("a", UncertaintyKind::kTypeA, 3e200, "1").Add("b", UncertaintyKind::kTypeA, 4e200, "1");
  EXPECT_NEAR(tiny.combined_standard_uncertainty() / 5e-200, 1, 1e-15);
  EXPECT_NEAR(huge.combined_standard_uncertainty() / 5e200, 1, 1e-15);
}

TEST(UncertaintyBudgetTest, WelchSatterthwaite) {
  // Two equal type A components with 4 and 9 dof: ν = (2u²)² / (u⁴/4 + u⁴/9) = 4·36/13.
  UncertaintyBudget b("x", "1", 0);
  b.Add("a", UncertaintyKind::kTypeA, 1, "1", 1, 4).Add("b", UncertaintyKind::kTypeA, 1, "1", 1, 9);
  EXPECT_DOUBLE_EQ(b.effective_dof(), 4.0 * 36.0 / 13.0);
  // A type B component with infinite dof adds to u_c but not to the denominator.
  b.Add("c", UncertaintyKind::kTypeB, std::sqrt(2.0), "1", 1, kInf);
  EXPECT_DOUBLE_EQ(b.effective_dof(), 16.0 * 36.0 / 13.0);
}

TEST(UncertaintyBudgetTest, ValidateRejectsBadComponents) {
  UncertaintyBudget ok("x", "1", 1);
  ok.Add("a", UncertaintyKind::kTypeA, 1, "1");
  EXPECT_TRUE(ok.Validate().ok());
  UncertaintyBudget neg = ok;
  neg.Add("neg", UncertaintyKind::kTypeB, -1, "1");
  EXPECT_EQ(neg.Validate().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(neg.Validate().message().find("neg"), std::string::npos);
  UncertaintyBudget nan = ok;
  nan.Add("nan", UncertaintyKind::kTypeB, std::nan(""), "1");
  EXPECT_FALSE(nan.Validate().ok());
  EXPECT_TRUE(std::isnan(nan.combined_standard_uncertainty()));
  UncertaintyBudget dof = ok;
  dof.Add("dof", UncertaintyKind::kTypeA, 1, "1", 1, 0);
  EXPECT_FALSE(dof.Validate().ok());
  UncertaintyBudget k = ok;
  k.set_coverage_factor(0);
  EXPECT_FALSE(k.Validate().ok());
}

}  // namespace
}  // namespace gyrocal::analysis

namespace gyrocal::analysis {
namespace {

TEST(RoundToUncertaintyTest, TwoSignificantDigitsOfUAndTheValueToTheSamePlace) {
  const auto r = RoundToUncertainty(6.6012345, 0.000234);
  EXPECT_EQ(r.value, "6.60123");
  EXPECT_EQ(r.uncertainty, "0.00023");
  EXPECT_EQ(RoundToUncertainty(1.0004567, 1.3e-6).value, "1.0004567");
  EXPECT_EQ(RoundToUncertainty(-161.37, 12.4).value, "-161");
  EXPECT_EQ(RoundToUncertainty(-161.37, 12.4).uncertainty, "12");
  // U of 10 or more: the value rounded to U's second digit.
  EXPECT_EQ(RoundToUncertainty(12345.6, 230).value, "12350");
  EXPECT_EQ(RoundToUncertainty(12345.6, 230).uncertainty, "230");
  // A carry in U's rounding moves the decimal place: 0.0996 is 0.10.
  EXPECT_EQ(RoundToUncertainty(2.34567, 0.0996).uncertainty, "0.10");
  EXPECT_EQ(RoundToUncertainty(2.34567, 0.0996).value, "2.35");
  // Small numbers: scientific, one exponent each.
  EXPECT_EQ(RoundToUncertainty(6.6012e-12, 2.3e-15).value, "6.6012e-12");
  EXPECT_EQ(RoundToUncertainty(6.6012e-12, 2.3e-15).uncertainty, "2.3e-15");
  // No uncertainty stated: 6 significant digits, no U.
  EXPECT_EQ(RoundToUncertainty(6.6012345, 0).value, "6.60123");
  EXPECT_EQ(RoundToUncertainty(6.6012345, 0).uncertainty, "");
  EXPECT_EQ(RoundToUncertainty(6.6012345, std::nan("")).uncertainty, "");
}

}  // namespace
}  // namespace gyrocal::analysis

namespace gyrocal::analysis {
namespace {

UncertaintyBudget Repeat(double value, double u_a, double u_b) {
  UncertaintyBudget b("delay", "s", value);
  b.Add("fit", UncertaintyKind::kTypeA, u_a, "s", 1, 20);
  b.Add("synchronisation", UncertaintyKind::kTypeB, u_b, "s");
  return b;
}

// Four repeats that agree better than their type A parts say: the type A part averages down
// to sqrt(4·u_a²)/4 = u_a/2 (its dof 4·20 by Welch–Satterthwaite), the type B part stays u_b;
// with a scatter larger than that, the observed s/√n (n − 1 dof) replaces it.
TEST(MeanOfRepeatsTest, TypeAAveragesDownTypeBStaysAndALargerScatterWins) {
  const std::vector<UncertaintyBudget> close = {Repeat(1.0, 0.2, 0.1), Repeat(1.01, 0.2, 0.1),
                                                Repeat(0.99, 0.2, 0.1), Repeat(1.0, 0.2, 0.1)};
  const UncertaintyBudget m = MeanOfRepeats("delay", "s", close);
  EXPECT_DOUBLE_EQ(m.value(), 1.0);
  ASSERT_EQ(m.components().size(), 2u);
  EXPECT_EQ(m.components()[0].kind, UncertaintyKind::kTypeA);
  EXPECT_DOUBLE_EQ(m.components()[0].contribution(), 0.1);
  EXPECT_DOUBLE_EQ(m.components()[0].dof, 80);
  EXPECT_EQ(m.components()[1].name, "synchronisation");
  EXPECT_DOUBLE_EQ(m.components()[1].contribution(), 0.1);
  EXPECT_NEAR(m.combined_standard_uncertainty(), std::sqrt(0.02), 1e-15);

  const std::vector<UncertaintyBudget> spread = {Repeat(0.0, 0.2, 0.1), Repeat(2.0, 0.2, 0.1)};
  const UncertaintyBudget s = MeanOfRepeats("delay", "s", spread);
  // s = sqrt(2), s/√2 = 1 > 0.2·√2/2.
  EXPECT_DOUBLE_EQ(s.components()[0].contribution(), 1.0);
  EXPECT_DOUBLE_EQ(s.components()[0].dof, 1);
  EXPECT_NE(s.components()[0].name.find("scatter"), std::string::npos);
  // Different quantities averaged by definition: their spread is not taken for scatter.
  const UncertaintyBudget d = MeanOfRepeats("delay", "s", spread, /*observed_scatter=*/false);
  EXPECT_NEAR(d.components()[0].contribution(), 0.2 * std::sqrt(2.0) / 2, 1e-15);
  EXPECT_EQ(d.components()[0].name.find("scatter"), std::string::npos);
  EXPECT_TRUE(MeanOfRepeats("x", "s", {}).components().empty());
}

}  // namespace
}  // namespace gyrocal::analysis
