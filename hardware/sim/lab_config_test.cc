#include "gyrocal/sim/lab_config.h"

#include <gtest/gtest.h>

namespace gyrocal::sim {
namespace {

constexpr const char* kLab = R"(
[lab]
name = "test lab"

[site]
latitude_deg = 52.3
height_m = 80
heading_deg = 10

[[station]]
id = "rt1"
kind = "rate_table"
port = 15020
[station.table]
max_rate_dps = 800
[station.dut]
model = "gyro"
preset = "fog-analog"
delay_s = 0.0005
bandwidth_hz = 200

[[station]]
id = "pt1"
kind = "position_table"
sample_rate_hz = 200

[[station]]
id = "sh1"
kind = "shock_table"
[station.encoder]
pitch_deg = 0.05
)";

TEST(LabConfigTest, ParsesStationsWithKindDefaultsAndOverrides) {
  Result<LabConfig> lab = ParseLabConfig(kLab, "lab.toml");
  ASSERT_TRUE(lab.ok()) << lab.status();
  EXPECT_EQ(lab->name, "test lab");
  ASSERT_EQ(lab->stations.size(), 3u);
  const StationSpec& rt = lab->stations[0];
  EXPECT_EQ(rt.config.id, "rt1");
  EXPECT_EQ(rt.config.table.port, 15020);
  EXPECT_EQ(rt.config.table.table.capabilities.axes[0].max_rate_dps, 800);
  EXPECT_EQ(rt.config.table.table.capabilities.axes[0].max_accel_dps2, 500);  // kind default
  EXPECT_EQ(rt.config.site.heading_deg, 10);
  EXPECT_EQ(rt.dut.dynamics.bandwidth_hz, 200);
  const StationSpec& pt = lab->stations[1];
  EXPECT_EQ(pt.config.axes.size(), 3u);
  EXPECT_EQ(pt.dut.model, "imu");
  EXPECT_EQ(pt.config.sample_rate_hz, 200);
  const StationSpec& sh = lab->stations[2];
  EXPECT_TRUE(sh.config.encoder.quadrature);
  EXPECT_EQ(sh.config.encoder.pitch_deg, 0.05);
  EXPECT_TRUE(sh.config.table.table.capabilities.has_quadrature_output);
  // Every station's DUT can be built at the station's rate.
  for (std::size_t i = 0; i < lab->stations.size(); ++i) {
    Result<std::unique_ptr<SimDut>> d =
        MakeDut(lab->stations[i], lab->stations[i].config.sample_rate_hz, 1, i);
    ASSERT_TRUE(d.ok()) << d.status();
    EXPECT_EQ((*d)->sample_rate_hz(), lab->stations[i].config.sample_rate_hz);
  }
}

// Identity register 4's quadrature bit follows [station.encoder] quadrature, which also
// decides whether encoder.ux/uy are published: a client reading the bit finds the channels.
TEST(LabConfigTest, TheQuadratureBitFollowsTheEncoderSetting) {
  Result<LabConfig> lab = ParseLabConfig(
      "[[station]]\nid = \"s\"\nkind = \"shock_table\"\n[station.encoder]\n"
      "quadrature = false\n"
      "[[station]]\nid = \"r\"\nkind = \"rate_table\"\n[station.encoder]\n"
      "quadrature = true\n",
      "q.toml");
  ASSERT_TRUE(lab.ok()) << lab.status();
  ASSERT_EQ(lab->stations.size(), 2u);
  EXPECT_FALSE(lab->stations[0].config.encoder.quadrature);
  EXPECT_FALSE(lab->stations[0].config.table.table.capabilities.has_quadrature_output);
  EXPECT_TRUE(lab->stations[1].config.encoder.quadrature);
  EXPECT_TRUE(lab->stations[1].config.table.table.capabilities.has_quadrature_output);
}

TEST(LabConfigTest, KindDefaultsAreWhatAFileWithoutOverridesGets) {
  Result<SimStationConfig> d = StationKindDefaults("shock_table");
  ASSERT_TRUE(d.ok()) << d.status();
  Result<LabConfig> lab =
      ParseLabConfig("[[station]]\nid = \"s\"\nkind = \"shock_table\"\n", "x.toml");
  ASSERT_TRUE(lab.ok()) << lab.status();
  const SimStationConfig& f = lab->stations[0].config;
  EXPECT_EQ(d->sample_rate_hz, f.sample_rate_hz);
  EXPECT_EQ(d->table.physics_step_s, f.table.physics_step_s);
  EXPECT_EQ(d->encoder.pitch_deg, f.encoder.pitch_deg);
  EXPECT_EQ(d->table.table.capabilities.axes[0].shock_max_peak_dps2,
            f.table.table.capabilities.axes[0].shock_max_peak_dps2);
  EXPECT_EQ(StationKindDefaults("merry_go_round").status().code(), StatusCode::kInvalidArgument);
}

TEST(LabConfigTest, ErrorsNameTheFileLineAndKey) {
  Status s =
      ParseLabConfig("[[station]]\nid = \"a\"\nkind = \"rate_table\"\nspeeed = 3\n", "x.toml")
          .status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("x.toml:4:10: unknown key station[1].speeed"), std::string::npos) << s;
  s = ParseLabConfig("[[station]]\nid = \"a\"\nkind = \"merry_go_round\"\n", "x.toml").status();
  EXPECT_NE(s.message().find("unknown station kind"), std::string::npos) << s;
  s = ParseLabConfig("[site]\nlatitude_deg = \"north\"\n", "x.toml").status();
  EXPECT_NE(s.message().find("site.latitude_deg must be a number"), std::string::npos) << s;
  s = ParseLabConfig("[lab\n", "x.toml").status();
  EXPECT_NE(s.message().find("x.toml:1:"), std::string::npos) << s;
  s = ParseLabConfig("[lab]\nname = \"x\"\n", "x.toml").status();
  EXPECT_NE(s.message().find("no [[station]]"), std::string::npos) << s;
  s = ParseLabConfig(
          "[[station]]\nid = \"a\"\nkind = \"rate_table\"\n[[station]]\nid = \"a\"\nkind = "
          "\"rate_table\"\n",
          "x.toml")
          .status();
  EXPECT_NE(s.message().find("used twice"), std::string::npos) << s;
  EXPECT_EQ(LoadLabConfig("/nonexistent/lab.toml").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace gyrocal::sim
