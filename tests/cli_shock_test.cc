// gyrocal analyze shock from the outside: the JSON keys of docs/analysis-json.md, an angle CSV, raw
// quadrature signals, a .npy by position, the table, and every bad-input path (exit 2,
// one line).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "gyrocal/analysis/testing/half_sine.h"
#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;
constexpr double kFs = 100000, kWidth = 10e-3, kPeak = 5000, kStart = 0.05;
constexpr double kGain = 0.5, kDelay = 3e-4;

constexpr analysis::testing::HalfSinePulse kPulse{kStart, kWidth, kPeak};

struct Columns {
  std::vector<double> t, angle, output;
};
Columns MakeColumns(std::size_t n = 20000) {
  Columns c;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / kFs;
    c.t.push_back(t);
    c.angle.push_back(Angle(kPulse, t));
    c.output.push_back(0.01 + kGain * Rate(kPulse, t - kDelay));
  }
  return c;
}

class ShockCliTest : public CliTest {
 protected:
  std::string Csv(const Columns& c, const std::string& name = "shock.csv") {
    const std::string path = File(name);
    EXPECT_TRUE(io::WriteCsv(path, {"t", "angle", "output"}, {c.t, c.angle, c.output}).ok());
    return path;
  }
};

// Noise-free record: the library tests bound the errors (1e-9 in S, 3e-11 s in delay,
// 1e-4·T in width); here the CLI must only carry them through.
TEST_F(ShockCliTest, JsonCarriesTheIssueKeysPerPulse) {
  json j = JsonOutput(RunGyrocal({"analyze", "shock", "--input", Csv(MakeColumns()), "--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["kind"], "shock");
  EXPECT_EQ(j["json_version"], 1);
  EXPECT_EQ(j["dut"], "rate");
  EXPECT_EQ(j["reference_unit"], "deg/s");
  EXPECT_TRUE(j["quadrature"].is_null());
  ASSERT_TRUE(j["pulses"].is_array());
  ASSERT_EQ(j["pulses"].size(), 1u);
  const json& p = j["pulses"][0];
  for (const char* key : {"width_s", "peak_reference", "peak_output", "sensitivity", "delay_s",
                          "sensitivity_uncertainty", "delay_s_uncertainty", "start_s"}) {
    SCOPED_TRACE(key);
    ASSERT_TRUE(p.contains(key));
    EXPECT_TRUE(p[key].is_number());
  }
  EXPECT_NEAR(p["width_s"].get<double>(), kWidth, 1e-4 * kWidth);
  EXPECT_NEAR(p["peak_reference"].get<double>(), 2 * kPeak * kWidth / kPi, 1e-6);
  EXPECT_NEAR(p["sensitivity"].get<double>(), kGain, 1e-9);
  EXPECT_NEAR(p["delay_s"].get<double>(), kDelay, 3e-11);
  EXPECT_EQ(p["uncertainty"]["sensitivity"]["quantity"], "sensitivity");
  EXPECT_EQ(p["uncertainty"]["delay_s"]["unit"], "s");
  ASSERT_EQ(j["widths"].size(), 1u);
  EXPECT_EQ(j["widths"][0]["n_pulses"], 1);
  EXPECT_EQ(j["software"]["name"], "gyrocal");
  EXPECT_EQ(j["options"]["cutoff_factor"], 10.0);
  // --min-width-s sets the detection low-pass min(3/W, f_s/8) (methods.md §8.3); the pulse
  // is the same.
  json w = JsonOutput(RunGyrocal(
      {"analyze", "shock", "--input", Csv(MakeColumns()), "--min-width-s", "0.005", "--json"}));
  ASSERT_TRUE(w.is_object());
  EXPECT_EQ(w["options"]["min_width_s"], 0.005);
  EXPECT_NEAR(w["detection"]["cutoff_hz"].get<double>(), 3 / 0.005, 1e-9);
  ASSERT_EQ(w["pulses"].size(), 1u);
  EXPECT_NEAR(w["pulses"][0]["width_s"].get<double>(), kWidth, 1e-4 * kWidth);
}

TEST_F(ShockCliTest, QuadratureSignalsAreDecodedWithThePitch) {
  const Columns c = MakeColumns();
  constexpr double kPitchDeg = 0.01;
  std::vector<double> ux, uy;
  for (double th : c.angle) {
    const double ph = 2 * kPi * th / kPitchDeg;
    ux.push_back(0.9 * std::cos(ph) + 0.03);
    uy.push_back(0.9 / 1.04 * std::sin(ph + 0.04) - 0.02);
  }
  const std::string path = File("quad.csv");
  ASSERT_TRUE(io::WriteCsv(path, {"t", "ux", "uy", "output"}, {c.t, ux, uy, c.output}).ok());
  json j = JsonOutput(RunGyrocal({"analyze", "shock", "--input", path, "--reference", "quadrature",
                                  "--grating-pitch-deg", "0.01", "--json"}));
  ASSERT_TRUE(j["quadrature"].is_object());
  EXPECT_NEAR(j["quadrature"]["amplitude_ratio"].get<double>(), 1.04, 1e-9);
  EXPECT_NEAR(j["quadrature"]["quadrature_error_deg"].get<double>(), 0.04 * 180 / kPi, 1e-7);
  EXPECT_NEAR(j["pulses"][0]["sensitivity"].get<double>(), kGain, 1e-9);
}

TEST_F(ShockCliTest, NpyColumnsByPositionAndAccelerationDut) {
  const Columns c = MakeColumns();
  std::vector<double> data;
  for (std::size_t i = 0; i < c.t.size(); ++i) {
    const double acc = Accel(kPulse, c.t[i] - kDelay);
    data.insert(data.end(), {c.t[i], c.angle[i], 2e-3 * acc});
  }
  const std::string path = File("shock.npy");
  ASSERT_TRUE(io::WriteNpy(path, data, c.t.size(), 3).ok());
  json j = JsonOutput(
      RunGyrocal({"analyze", "shock", "--input", path, "--dut", "acceleration", "--json"}));
  EXPECT_EQ(j["reference_unit"], "deg/s^2");
  // Peak ratio of two identically filtered half-sines: the library test's 2e-5.
  EXPECT_NEAR(j["pulses"][0]["sensitivity"].get<double>(), 2e-3, 2e-3 * 2e-5);
}

TEST_F(ShockCliTest, TableWithoutJson) {
  ProcessResult r = RunGyrocal({"analyze", "shock", "--input", Csv(MakeColumns())});
  ASSERT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, HasSubstr("Angular shock of"));
  EXPECT_THAT(r.out, HasSubstr("sensitivity"));
  EXPECT_THAT(r.out, HasSubstr("per width"));
}

TEST_F(ShockCliTest, BadInputsGiveOneClearLine) {
  const Columns good = MakeColumns();
  const std::string ok = Csv(good);
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", ok, "--reference", "quadrature"}),
              IsBadInput(HasSubstr("needs --grating-pitch-deg")));
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", ok, "--reference", "quadrature",
                          "--grating-pitch-deg", "0.01"}),
              IsBadInput(HasSubstr("needs columns t,ux,uy,output (missing ux, uy)")));
  const std::string wrong = File("wrong.csv");
  ASSERT_TRUE(
      io::WriteCsv(wrong, {"time", "angle", "output"}, {good.t, good.angle, good.output}).ok());
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", wrong}),
              IsBadInput(HasSubstr("missing t")));
  Columns back = good;
  back.t[100] = back.t[99];
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", Csv(back, "back.csv")}),
              IsBadInput(HasSubstr("not strictly increasing at row 99")));
  Columns uneven = good;
  for (std::size_t i = 5000; i < uneven.t.size(); ++i) uneven.t[i] += 0.5e-5;
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", Csv(uneven, "uneven.csv")}),
              IsBadInput(HasSubstr("not uniformly sampled")));
  Columns flat = good;
  std::fill(flat.angle.begin(), flat.angle.end(), 0.0);
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", Csv(flat, "flat.csv")}),
              IsBadInput(HasSubstr("no pulse found")));
  // 10 ms pulse at 2 kHz (T = 20 samples): f_c = 10/T = 1 kHz > f_s/8.
  Columns slow;
  for (std::size_t i = 0; i < 400; ++i) {
    const double t = static_cast<double>(i) / 2000;
    slow.t.push_back(t);
    slow.angle.push_back(Angle(kPulse, t));
    slow.output.push_back(Rate(kPulse, t));
  }
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", Csv(slow, "slow.csv")}),
              IsBadInput(HasSubstr("too short for the sample rate")));
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", ok, "--cutoff-factor", "1"}),
              IsBadInput(HasSubstr("cutoff_factor")));
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", ok, "--grating-pitch-deg", "0.01"}),
              IsBadInput(HasSubstr("only to --reference quadrature")));
  EXPECT_THAT(RunGyrocal({"analyze", "shock", "--input", ok, "--min-width-s", "0"}),
              IsBadInput(HasSubstr("min_width_s")));
}

}  // namespace
}  // namespace gyrocal::clitest
