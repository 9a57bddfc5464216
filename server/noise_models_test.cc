// A DUT model's noise model: its units against the channels' quantities, and the factors
// to the multi-position fit's units (docs/api.md "Noise model").
#include "gyrocal/server/noise_models.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace gyrocal::server {
namespace {

using ::testing::HasSubstr;

const std::vector<storage::DutChannel> kChannels = {
    {"gx", "deg/s"}, {"gh", "deg/h"}, {"ax", "m/s^2"}, {"out", "mV"}};

TEST(NoiseModelsTest, UnitsAreCheckedAgainstTheChannelsQuantityAndSpeltAsListed) {
  auto ok = CheckNoiseModel({{"gx", 0.05, "deg/rt-hr", 0.5, "dph", 60, 0.3, "deg/hr/sqrt(hr)"},
                             {"ax", 1e-3, "m/s/√h", 2e-4, "m/s2", 0, 1e-5, "m/s^2/sqrt(s)"}},
                            kChannels, "model.noise_model.channels");
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ((*ok)[0].white_unit, "deg/sqrt(h)");
  EXPECT_EQ((*ok)[0].bias_instability_unit, "deg/h");
  EXPECT_EQ((*ok)[0].rate_random_walk_unit, "deg/h/sqrt(h)");
  EXPECT_EQ((*ok)[1].white_unit, "m/s/sqrt(h)");
  EXPECT_EQ((*ok)[1].bias_instability_unit, "m/s^2");
  EXPECT_EQ((*ok)[1].rate_random_walk_unit, "m/s^2/sqrt(s)");
  struct Case {
    storage::ChannelNoise n;
    std::string message;
  };
  for (const Case& c : {
           Case{{"gx", 0, "", 1e-4, "m/s^2", 0, 0, ""},
                "m.c[0].bias_instability.unit: 'm/s^2' is not one of deg/h, deg/s"},
           Case{{"ax", 1, "deg/sqrt(h)", 0, "", 0, 0, ""},
                "m.c[0].white.unit: 'deg/sqrt(h)' is not one of m/s/sqrt(h), m/s^2/sqrt(Hz)"},
           Case{{"ax", 0, "", 0, "", 0, 1, ""}, "m.c[0].rate_random_walk.unit: '' is not one of"},
           Case{{"out", 1, "mV/sqrt(Hz)", 0, "", 0, 0, ""},
                "m.c[0].channel: 'out' is in mV; a noise model needs a rate"},
           Case{{"gz", 1, "deg/sqrt(h)", 0, "", 0, 0, ""},
                "m.c[0].channel: 'gz' is not a channel of the model"},
       }) {
    Status s = CheckNoiseModel({c.n}, kChannels, "m.c").status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.message;
    EXPECT_THAT(s.message(), HasSubstr(c.message));
  }
}

// To deg/h (rate) and m/s² (acceleration), per second: 1 deg/√h = 60 (deg/h)·√s,
// 1 deg/s/√Hz = 3600 (deg/h)·√s, 1 deg/h/√h = (1/60) (deg/h)/√s, 1 m/s/√h = (1/60) m/s²·√s.
TEST(NoiseModelsTest, TermsInTheFitsUnits) {
  auto g = NoiseInFitUnits({"gx", 0.05, "deg/sqrt(h)", 0.5, "deg/h", 63.4, 0.3, "deg/h/sqrt(h)"},
                           "deg/s");
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_DOUBLE_EQ(g->white, 3.0);
  EXPECT_DOUBLE_EQ(g->bias_instability, 0.5);
  EXPECT_DOUBLE_EQ(g->correlation_time_s, 63.4);
  EXPECT_DOUBLE_EQ(g->rate_random_walk, 0.005);
  auto s = NoiseInFitUnits({"gx", 1e-4, "deg/s/sqrt(Hz)", 1e-5, "deg/s", 0, 0, ""}, "deg/h");
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(s->white, 0.36);
  EXPECT_DOUBLE_EQ(s->bias_instability, 0.036);
  auto a =
      NoiseInFitUnits({"ax", 0.06, "m/s/sqrt(h)", 2e-4, "m/s^2", 0, 0.6, "m/s^2/sqrt(h)"}, "m/s^2");
  ASSERT_TRUE(a.ok());
  EXPECT_DOUBLE_EQ(a->white, 1e-3);
  EXPECT_DOUBLE_EQ(a->bias_instability, 2e-4);
  EXPECT_DOUBLE_EQ(a->rate_random_walk, 0.01);
  // A stream whose channel is of another quantity than the model's units.
  EXPECT_THAT(
      NoiseInFitUnits({"gx", 0.05, "deg/sqrt(h)", 0, "", 0, 0, ""}, "m/s^2").status().message(),
      HasSubstr("gx.white.unit: 'deg/sqrt(h)' is not one of"));
  EXPECT_THAT(NoiseInFitUnits({"out", 1, "V", 0, "", 0, 0, ""}, "mV").status().message(),
              HasSubstr("channel out is in mV"));
}

}  // namespace
}  // namespace gyrocal::server
