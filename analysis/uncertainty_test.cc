#include "gyrocal/analysis/uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gyrocal::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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
  EXPECT_DOUBLE_EQ(b.expanded_uncertainty(), 10);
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
  EXPECT_TRUE(MeanOfRepeats("x", "s", {}).components().empty());
}

}  // namespace
}  // namespace gyrocal::analysis
