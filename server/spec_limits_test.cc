#include "gyrocal/server/spec_limits.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gyrocal/server/job_types.h"

namespace gyrocal::server {
namespace {

using ::testing::HasSubstr;

storage::SpecLimit Limit(std::string metric, std::string unit) {
  return {std::move(metric), std::move(unit), std::nullopt, 1.0};
}

TEST(SpecLimitsTest, EveryMetricKeyHasItsUnits) {
  for (const JobTypeInfo& t : JobTypes()) {
    EXPECT_EQ(t.metric_units.size(), t.metric_keys.size()) << t.name;
  }
}

TEST(SpecLimitsTest, EquivalentSpellingsOfAUnitAreOne) {
  EXPECT_EQ(NormalizeUnit("deg/rt-hr"), "deg/sqrt(h)");
  EXPECT_EQ(NormalizeUnit("deg / sqrt(h)"), "deg/sqrt(h)");
  EXPECT_EQ(NormalizeUnit("\u00b0/\u221ah"), "deg/sqrt(h)");
  EXPECT_EQ(NormalizeUnit("deg/hr"), "deg/h");
  EXPECT_EQ(NormalizeUnit("dph"), "deg/h");
  EXPECT_EQ(NormalizeUnit("degrees/hour"), "deg/h");
  EXPECT_EQ(NormalizeUnit("deg/h/rt-hr"), "deg/h/sqrt(h)");
  EXPECT_EQ(NormalizeUnit("deg/hr2"), "deg/h^2");
  EXPECT_EQ(NormalizeUnit("m/s2"), "m/s^2");
  EXPECT_EQ(NormalizeUnit("m/s\u00b2"), "m/s^2");
  EXPECT_EQ(NormalizeUnit("sec"), "s");
  EXPECT_EQ(NormalizeUnit("hz"), "Hz");
  EXPECT_EQ(NormalizeUnit("PPM"), "ppm");
  // Case and the letters of other units are kept.
  EXPECT_EQ(NormalizeUnit("mV/(deg/s)"), "mV/(deg/s)");
  EXPECT_NE(NormalizeUnit("MV"), NormalizeUnit("mV"));
  EXPECT_EQ(NormalizeUnit("counts"), "counts");  // "s" inside a word is no second
  EXPECT_EQ(NormalizeUnit("shr"), "shr");
}

TEST(SpecLimitsTest, ALimitTakesTheSpellingTheResultsCarry) {
  auto l = CheckSpecLimit(Limit("allan.arw_deg_per_sqrt_h", "deg/rt-hr"), {"deg/s"}, "lim");
  ASSERT_TRUE(l.ok()) << l.status();
  EXPECT_EQ(l->unit, "deg/sqrt(h)");
  EXPECT_EQ(l->upper, 1.0);
  // {U}: the unit of the model's channel.
  auto sf = CheckSpecLimit(Limit("rate.scale_factor", "mV / (deg/s)"), {"mV"}, "lim");
  ASSERT_TRUE(sf.ok()) << sf.status();
  EXPECT_EQ(sf->unit, "mV/(deg/s)");
  auto b = CheckSpecLimit(Limit("rate.bias", "mV"), {"deg/s", "mV"}, "lim");
  ASSERT_TRUE(b.ok()) << b.status();
  // Pattern keys.
  for (const char* key : {"shock.sensitivity_w20ms", "shock.delay_s_w2.5ms",
                          "gyro.scale_misalignment_xy", "accel.bias_z_mps2"}) {
    const auto units = MetricUnits(key, {"deg/s"});
    EXPECT_FALSE(units.empty()) << key;
  }
  auto sh = CheckSpecLimit(Limit("shock.sensitivity_w20ms", "deg/s/(deg/s)"), {"deg/s"}, "lim");
  EXPECT_TRUE(sh.ok()) << sh.status();
}

TEST(SpecLimitsTest, AnUnknownKeyIsRefusedListingTheKeys) {
  auto l = CheckSpecLimit(Limit("rate.scalefactor", "mV/(deg/s)"), {"mV"}, "model.spec_limits[3]");
  ASSERT_EQ(l.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(l.status().message(), HasSubstr("model.spec_limits[3].metric: 'rate.scalefactor'"));
  EXPECT_THAT(l.status().message(), HasSubstr("rate.scale_factor"));
  EXPECT_THAT(l.status().message(), HasSubstr("allan.bias_instability_dph"));
}

TEST(SpecLimitsTest, AUnitOfAnotherQuantityOrNoUnitIsRefusedListingTheUnits) {
  // ppm for a scale factor measured in deg/s per deg/s: another quantity.
  auto ppm = CheckSpecLimit(Limit("rate.scale_factor", "ppm"), {"deg/s"}, "model.spec_limits[0]");
  ASSERT_EQ(ppm.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(ppm.status().message(), HasSubstr("model.spec_limits[0].unit"));
  EXPECT_THAT(ppm.status().message(), HasSubstr("deg/s/(deg/s)"));
  EXPECT_THAT(ppm.status().message(), HasSubstr("'ppm'"));
  auto none = CheckSpecLimit(Limit("response.delay_s", ""), {"mV"}, "lim");
  ASSERT_EQ(none.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(none.status().message(), HasSubstr("no unit"));
  EXPECT_THAT(none.status().message(), HasSubstr("reported in s"));
  // The frequency response's sensitivity in each quantity the DUT may measure.
  EXPECT_THAT(MetricUnits("response.dc_sensitivity", {"V"}),
              ::testing::ElementsAre("V/deg", "V/(deg/s)", "V/(deg/s^2)"));
}

// The decision rule is checked with the rest of the limit: a guard band's multiple 0 is 1,
// a multiple must be a finite number > 0, and simple acceptance takes none.
TEST(SpecLimitsTest, TheDecisionRuleIsCheckedWithTheLimit) {
  storage::SpecLimit g = Limit("rate.bias", "mV");
  g.rule = storage::DecisionRule::kGuardBand;
  auto one = CheckSpecLimit(g, {"mV"}, "lim");
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_EQ(one->guard_band_multiple, 1);
  g.guard_band_multiple = 2.5;
  EXPECT_EQ(CheckSpecLimit(g, {"mV"}, "lim")->guard_band_multiple, 2.5);
  for (const double bad : {-1.0, std::nan(""), double(INFINITY)}) {
    g.guard_band_multiple = bad;
    auto r = CheckSpecLimit(g, {"mV"}, "model.spec_limits[1]");
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(r.status().message(), HasSubstr("model.spec_limits[1].guard_band_multiple"));
  }
  storage::SpecLimit simple = Limit("rate.bias", "mV");
  simple.guard_band_multiple = 2;
  auto r = CheckSpecLimit(simple, {"mV"}, "lim");
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("needs decision_rule guard_band"));
}

}  // namespace
}  // namespace gyrocal::server
