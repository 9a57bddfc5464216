// gyrocal analyze sine / analyze response from outside the binary: the docs/analysis-json.md keys
// with the values the fixtures were made with, the table, .npy by position, the DUT on
// its own clock, and the bad-input contract (exit 2, one line).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;
// Noiseless fixtures written with shortest round-trip doubles: the analysis recovers them
// to rounding (~1e-13); 1e-9 relative / 1e-7° bounds leave margin and catch any error of
// convention or key.
constexpr double kRel = 1e-9;
constexpr double kDeg = 1e-7;

class SineCliTest : public CliTest {
 protected:
  // Reference angle 0.5·cos(ωt + 0.3) (deg); DUT rate S·ω·0.5·cos(ωt' + 0.3 + 90° − lag),
  // t' = t·(1 + clock_error).
  std::vector<std::vector<double>> Chain(double f, double fs, std::size_t n, double s,
                                         double lag_deg, double clock_error = 0) {
    std::vector<std::vector<double>> c(3);
    const double w = 2 * kPi * f;
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / fs;
      c[0].push_back(t);
      c[1].push_back(0.5 * std::cos(w * t + 0.3));
      c[2].push_back(s * w * 0.5 *
                     std::cos(w * t * (1 + clock_error) + 0.3 + kPi / 2 - lag_deg * kPi / 180));
    }
    return c;
  }
  std::string Csv(const std::string& name, const std::vector<std::string>& cols,
                  const std::vector<std::vector<double>>& c) {
    const std::string path = File(name);
    std::vector<std::span<const double>> spans(c.begin(), c.end());
    ExpectOk(io::WriteCsv(path, cols, spans));
    return path;
  }
};

TEST_F(SineCliTest, SineJsonHasTheIssueKeys) {
  const std::string path =
      Csv("s.csv", {"t", "reference", "output"}, Chain(10, 1000, 4000, 1.1, 5));
  json j =
      JsonOutput(RunGyrocal({"analyze", "sine", "--input", path, "--frequency", "10", "--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["kind"], "sine");
  EXPECT_EQ(j["json_version"], 1);
  EXPECT_EQ(j["frequency_hz"].get<double>(), 10);
  EXPECT_NEAR(j["sensitivity"].get<double>() / 1.1 - 1, 0, kRel);
  EXPECT_NEAR(j["phase_lag_deg"].get<double>(), 5, kDeg);
  EXPECT_NEAR(j["reference_amplitude"].get<double>() / (0.5 * 2 * kPi * 10) - 1, 0, kRel);
  EXPECT_NEAR(j["output_amplitude"].get<double>() / (1.1 * 0.5 * 2 * kPi * 10) - 1, 0, kRel);
  EXPECT_TRUE(j["residual_rms"].is_number());
  EXPECT_TRUE(j["sensitivity_uncertainty"].is_number());
  EXPECT_TRUE(j["phase_lag_deg_uncertainty"].is_number());
  EXPECT_EQ(j["uncertainty"]["sensitivity"]["quantity"], "sensitivity");
  // k is the 95 % Student-t factor of ν_eff; both fits have N − p ≈ 4000 dof, so it lies
  // between the normal 1.959964 and 1.959964 + 2.4/3995 (methods.md §10), and U = k·u_c.
  const json& lag = j["uncertainty"]["phase_lag_deg"];
  EXPECT_GE(lag["coverage_factor"].get<double>(), 1.959963984540054);
  EXPECT_LE(lag["coverage_factor"].get<double>(), 1.959963984540054 + 2.4 / 3995);
  EXPECT_NEAR(
      lag["expanded_uncertainty"].get<double>(),
      lag["coverage_factor"].get<double>() * lag["combined_standard_uncertainty"].get<double>(),
      1e-15 * lag["expanded_uncertainty"].get<double>());
  EXPECT_EQ(j["options"]["reference"], "angle");
  EXPECT_EQ(j["options"]["dut"], "rate");
  EXPECT_TRUE(j["dut_clock_offset_ppm"].is_null());
  EXPECT_EQ(j["input"]["path"], path);
  EXPECT_EQ(j["software"]["name"], "gyrocal");
  EXPECT_TRUE(j["warnings"].is_array());
}

TEST_F(SineCliTest, SineTableAndNpyByPosition) {
  const auto c = Chain(20, 2000, 3000, 0.7, -3);
  std::vector<double> rows;
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    for (int k = 0; k < 3; ++k) rows.push_back(c[k][i]);
  }
  const std::string npy = File("s.npy");
  ExpectOk(io::WriteNpy(npy, rows, c[0].size(), 3));
  ProcessResult r = RunGyrocal({"analyze", "sine", "--input", npy, "--frequency", "20"});
  ASSERT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, HasSubstr("sensitivity         0.7"));
  EXPECT_THAT(r.out, HasSubstr("phase lag           -3.000000"));
}

TEST_F(SineCliTest, FreeFrequencyHandlesADutClock50PpmOff) {
  const std::string path =
      Csv("c.csv", {"t", "reference", "output"}, Chain(100, 10000, 20000, 0.9, 12.5, 50e-6));
  json j = JsonOutput(RunGyrocal(
      {"analyze", "sine", "--input", path, "--frequency", "100", "--free-frequency", "--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_NEAR(j["phase_lag_deg"].get<double>(), 12.5, kDeg);
  EXPECT_NEAR(j["sensitivity"].get<double>() / 0.9 - 1, 0, kRel);
  EXPECT_NEAR(j["dut_clock_offset_ppm"].get<double>(), 50, 1e-6);
}

TEST_F(SineCliTest, SineBadInputGetsOneClearLine) {
  const auto c = Chain(10, 1000, 1000, 1, 0);
  const std::string wrong = Csv("w.csv", {"t", "ref", "output"}, c);
  EXPECT_THAT(RunGyrocal({"analyze", "sine", "--input", wrong, "--frequency", "10"}),
              IsBadInput(HasSubstr("needs columns named t, reference and output")));
  const std::string ok = Csv("ok.csv", {"t", "reference", "output"}, c);
  EXPECT_THAT(RunGyrocal({"analyze", "sine", "--input", ok, "--frequency", "0.5"}),
              IsBadInput(HasSubstr("periods")));
  EXPECT_THAT(RunGyrocal({"analyze", "sine", "--input", ok, "--frequency", "700"}),
              IsBadInput(HasSubstr("Nyquist")));
  auto back = c;
  back[0][100] = back[0][99];
  const std::string mono = Csv("m.csv", {"t", "reference", "output"}, back);
  EXPECT_THAT(RunGyrocal({"analyze", "sine", "--input", mono, "--frequency", "10"}),
              IsBadInput(HasSubstr("not strictly increasing at row 100")));
  std::vector<double> rows;
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    for (int k = 0; k < 3; ++k) rows.push_back(k == 2 && i == 7 ? NAN : c[k][i]);
  }
  const std::string npy = File("nan.npy");
  ExpectOk(io::WriteNpy(npy, rows, c[0].size(), 3));
  EXPECT_THAT(RunGyrocal({"analyze", "sine", "--input", npy, "--frequency", "10"}),
              IsBadInput(HasSubstr("output is not finite at row 7")));
}

class ResponseCliTest : public SineCliTest {
 protected:
  // Points of S0·ω_n²/(s² + 2ζω_n s + ω_n²)·e^{−sτ} (or a pure delay), log-spaced.
  std::string Points(const std::string& name, double f_lo, double f_hi, int n, bool lowpass) {
    std::vector<std::vector<double>> c(3);
    for (int i = 0; i < n; ++i) {
      const double f = f_lo * std::pow(f_hi / f_lo, i / (n - 1.0));
      const std::complex<double> s(0, 2 * kPi * f);
      const double wn = 2 * kPi * 400;
      std::complex<double> h = 2.5 * std::exp(-s * 0.6e-3);
      if (lowpass) h *= wn * wn / (s * s + 2 * 0.55 * wn * s + wn * wn);
      c[0].push_back(f);
      c[1].push_back(std::abs(h));
      c[2].push_back(std::remainder(-std::arg(h) * 180 / kPi, 360.0));
    }
    return Csv(name, {"frequency_hz", "sensitivity", "phase_lag_deg"}, c);
  }
};

TEST_F(ResponseCliTest, ResponseJsonHasTheIssueKeys) {
  const std::string path = Points("lp.csv", 1, 1000, 31, true);
  json j = JsonOutput(RunGyrocal({"analyze", "response", "--input", path, "--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["kind"], "response");
  EXPECT_EQ(j["model"], "lowpass2_delay");
  EXPECT_NEAR(j["dc_sensitivity"].get<double>() / 2.5 - 1, 0, 1e-9);
  EXPECT_NEAR(j["delay_s"].get<double>(), 0.6e-3 + 0.55 / (kPi * 400), 1e-12);
  ASSERT_TRUE(j["bandwidth_3db_hz"].is_number());
  const double q = 1 - 2 * 0.55 * 0.55;
  EXPECT_NEAR(j["bandwidth_3db_hz"].get<double>(), 400 * std::sqrt(q + std::sqrt(q * q + 1)), 1e-6);
  EXPECT_TRUE(j["bandwidth_lower_bound_hz"].is_null());
  EXPECT_NEAR(j["parameters"]["natural_frequency_hz"]["value"].get<double>(), 400, 1e-6);
  EXPECT_NEAR(j["parameters"]["damping_ratio"]["value"].get<double>(), 0.55, 1e-9);
  EXPECT_NEAR(j["parameters"]["pure_delay_s"]["value"].get<double>(), 0.6e-3, 1e-12);
  ASSERT_TRUE(j["residuals"].is_array());
  EXPECT_EQ(j["residuals"].size(), 31u);
  EXPECT_TRUE(j["residuals"][0]["phase_deg"].is_number());
  EXPECT_EQ(j["candidates"].size(), 2u);
  // The correlation matrix follows parameter_names (the parameters object has no order).
  for (const json& c : j["candidates"]) {
    ASSERT_TRUE(c["parameter_names"].is_array());
    ASSERT_EQ(c["correlation"].size(), c["parameter_names"].size());
    EXPECT_EQ(c["parameter_names"].size(), c["parameters"].size());
    for (const json& name : c["parameter_names"]) EXPECT_TRUE(c["parameters"].contains(name));
  }
  EXPECT_EQ(j["candidates"][1]["parameter_names"],
            json({"dc_sensitivity", "natural_frequency_hz", "damping_ratio", "pure_delay_s"}));
  EXPECT_EQ(j["uncertainty"]["delay_s"]["quantity"], "delay");
}

TEST_F(ResponseCliTest, FlatResponseGivesNullBandwidthAndLowerBound) {
  const std::string path = Points("fog.csv", 1, 300, 20, false);
  json j = JsonOutput(RunGyrocal({"analyze", "response", "--input", path, "--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["model"], "delay");
  EXPECT_TRUE(j["bandwidth_3db_hz"].is_null());
  EXPECT_NEAR(j["bandwidth_lower_bound_hz"].get<double>(), 300, 1e-9);
  EXPECT_NEAR(j["delay_s"].get<double>(), 0.6e-3, 1e-12);
  ProcessResult t = RunGyrocal({"analyze", "response", "--input", path});
  ASSERT_TRUE(t.ExitedWith(0)) << ::testing::PrintToString(t);
  EXPECT_THAT(t.out, HasSubstr("beyond the tested range"));
}

TEST_F(ResponseCliTest, ResponseBadInputGetsOneClearLine) {
  const std::string one = Text("one.csv", "frequency_hz,sensitivity,phase_lag_deg\n10,1,0\n");
  EXPECT_THAT(RunGyrocal({"analyze", "response", "--input", one}),
              IsBadInput(HasSubstr("needs at least 2")));
  const std::string neg =
      Text("neg.csv", "frequency_hz,sensitivity,phase_lag_deg\n10,1,0\n20,0,1\n30,1,2\n");
  EXPECT_THAT(RunGyrocal({"analyze", "response", "--input", neg}),
              IsBadInput(HasSubstr("sensitivity must be > 0")));
  const std::string cols = Text("c.csv", "f,sensitivity,phase_lag_deg\n10,1,0\n20,1,1\n");
  EXPECT_THAT(RunGyrocal({"analyze", "response", "--input", cols}),
              IsBadInput(HasSubstr("missing frequency_hz")));
  const std::string two =
      Text("two.csv", "frequency_hz,sensitivity,phase_lag_deg\n10,1,0\n20,1,1\n");
  EXPECT_THAT(RunGyrocal({"analyze", "response", "--input", two, "--model", "lowpass2_delay"}),
              IsBadInput(HasSubstr("at least 3 frequency points")));
}

}  // namespace
}  // namespace gyrocal::clitest
