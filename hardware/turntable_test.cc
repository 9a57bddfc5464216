#include "gyrocal/hardware/turntable.h"

#include <gtest/gtest.h>

#include <cmath>

#include "gyrocal/hardware/testing/turntables.h"

namespace gyrocal::hardware {
namespace {

Capabilities RateTable() {
  Capabilities c = testing::RateTable(1000, 500);
  c.vendor = "gyrocal-sim";  // named in the refusal messages
  c.model = "rate table";
  return c;
}

Capabilities Exciter() {
  Capabilities c;
  c.mode_support = kSupportsSine | kSupportsShock;
  c.axes = {testing::ExciterAxis({.max_rate_dps = 600,
                                  .max_accel_dps2 = 2e5,
                                  .travel_deg = 10,
                                  .sine_max_hz = 1000,
                                  .shock_max_width_s = 0.150})};
  return c;
}

TEST(CheckCommandTest, AcceptsCommandsWithinLimits) {
  EXPECT_TRUE(CheckCommand(RateTable(), HoldRateCommand{0, -1000, 0}).ok());
  EXPECT_TRUE(CheckCommand(RateTable(), MoveToCommand{0, 720, 100, 50}).ok());
  EXPECT_TRUE(CheckCommand(Exciter(), SineCommand{0, 10, 1}).ok());
  EXPECT_TRUE(CheckCommand(Exciter(), ShockCommand{0, -15000, 0.03}).ok());
}

TEST(CheckCommandTest, RefusesBeyondLimitsWithTheLimitInTheMessage) {
  const Status s = CheckCommand(RateTable(), HoldRateCommand{0, 1000.5, 0});
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("1000"), std::string::npos) << s;
  EXPECT_EQ(CheckCommand(RateTable(), HoldRateCommand{0, 10, 501}).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(CheckCommand(RateTable(), HoldRateCommand{1, 10, 0}).code(),
            StatusCode::kInvalidArgument);  // no axis 1
  EXPECT_EQ(CheckCommand(RateTable(), HoldRateCommand{0, std::nan(""), 0}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CheckCommand(RateTable(), SineCommand{0, 10, 1}).code(),
            StatusCode::kInvalidArgument);  // no sine mode
}

TEST(CheckCommandTest, SineChecksDerivedRateAndAcceleration) {
  // 5 deg at 100 Hz: peak rate 2π·100·5 = 3142 deg/s > 600.
  const Status s = CheckCommand(Exciter(), SineCommand{0, 100, 5});
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("peak rate"), std::string::npos) << s;
  // 0.01 deg at 1000 Hz: rate 62.8 deg/s, acceleration (2π·1000)²·0.01 = 3.9e5 > 2e5.
  EXPECT_NE(CheckCommand(Exciter(), SineCommand{0, 1000, 0.01}).message().find("acceleration"),
            std::string::npos);
  EXPECT_EQ(CheckCommand(Exciter(), SineCommand{0, 0.1, 1}).code(), StatusCode::kOutOfRange);
}

TEST(CheckCommandTest, ShockChecksWidthAndEndRate) {
  EXPECT_EQ(CheckCommand(Exciter(), ShockCommand{0, 1000, 0.001}).code(), StatusCode::kOutOfRange);
  // 20000 deg/s² for 150 ms ends at 2·20000·0.15/π = 1910 deg/s > 600.
  EXPECT_NE(CheckCommand(Exciter(), ShockCommand{0, 20000, 0.15}).message().find("end rate"),
            std::string::npos);
  EXPECT_EQ(CheckCommand(Exciter(), ShockCommand{0, 0, 0.01}).code(), StatusCode::kInvalidArgument);
}

TEST(CheckCommandTest, PositionLimitsOnLimitedAxes) {
  EXPECT_TRUE(CheckCommand(Exciter(), ShockCommand{0, 100, 0.01}).ok());
  Capabilities c = Exciter();
  c.mode_support |= kSupportsPosition | kSupportsRate;
  EXPECT_EQ(CheckCommand(c, MoveToCommand{0, 10.5, 0, 0}).code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(CheckCommand(c, MoveToCommand{0, -10, 0, 0}).ok());
  EXPECT_NE(CheckCommand(c, HoldRateCommand{0, 1, 0}).message().find("continuous"),
            std::string::npos);
}

TEST(TableStatusTest, NamesAreStable) {
  EXPECT_EQ(TableModeName(TableMode::kEmergencyStop), "emergency_stop");
  EXPECT_EQ(FaultCodeName(FaultCode::kHeartbeatLost), "heartbeat_lost");
  EXPECT_EQ(static_cast<int>(FaultCode::kHeartbeatLost), 1);
  EXPECT_EQ(static_cast<int>(TableMode::kFault), 7);
  TableStatus st;
  EXPECT_FALSE(st.all_settled());  // no axes: nothing is settled
}

}  // namespace
}  // namespace gyrocal::hardware
