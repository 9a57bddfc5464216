// `gyrocal analyze multiposition` from outside the binary: the JSON contract (the keys and
// shapes of docs/analysis-json.md), recovery of a known IMU from exact position means written as
// CSV and .npy, the table, and the bad-input contract (exit 2, one line).
//
// The fixture restates docs/methods.md §9.1 (body axes in ENU per position) independently of the
// analysis library, so a change of the table there breaks this test.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using nlohmann::json;
using ::testing::AllOf;
using ::testing::HasSubstr;

using V3 = std::array<double, 3>;
constexpr double kLat = 45.0, kG = 9.80588922;  // WGS-84 normal gravity at 45°, 100 m
constexpr double kGn = 9.80665;
constexpr double kOmegaDph = 7.292115e-5 * 180 / M_PI * 3600;

// docs/methods.md §9.1 at heading 0: E, N, U, S, W, D as ENU vectors.
V3 Dir(char c) {
  switch (c) {
    case 'E':
      return {1, 0, 0};
    case 'N':
      return {0, 1, 0};
    case 'U':
      return {0, 0, 1};
    case 'S':
      return {0, -1, 0};
    case 'W':
      return {-1, 0, 0};
    default:
      return {0, 0, -1};
  }
}
constexpr const char* kTable[16] = {"ENU", "EUS", "ESD", "EDN", "NED", "UEN", "SEU", "DES",
                                    "WSU", "WUN", "WND", "WDS", "SWD", "UWS", "NWU", "DWN"};

// A truth: b_a, S_a, K2, b_g, S_g, G (deg/h per g).
struct Truth {
  V3 ba = {0.02, -0.015, 0.03};
  std::array<V3, 3> sa = {{{1.002, 3e-4, -2e-4}, {1e-4, 0.998, 5e-4}, {-3e-4, 2e-4, 1.001}}};
  V3 k2 = {1e-5, -2e-5, 1.5e-5};
  V3 bg = {5.0, -3.0, 2.0};
  std::array<V3, 3> sg = {{{1.0, 0, 0}, {0, 1.0, 0}, {0, 0, 1.0}}};
  std::array<V3, 3> gs = {{{0.5, -0.2, 0.1}, {0.3, 0.4, -0.1}, {0.0, 0.2, -0.6}}};
};

// Rows position, ax..az, gx..gz of exact means.
std::vector<std::array<double, 7>> Rows(int n, const Truth& t) {
  const V3 w_enu = {0, kOmegaDph * std::cos(kLat * M_PI / 180),
                    kOmegaDph * std::sin(kLat * M_PI / 180)};
  std::vector<std::array<double, 7>> rows;
  for (int p = 1; p <= n; ++p) {
    V3 f{}, w{};
    for (int b = 0; b < 3; ++b) {
      const V3 d = Dir(kTable[p - 1][b]);
      f[b] = kG * d[2];
      w[b] = d[0] * w_enu[0] + d[1] * w_enu[1] + d[2] * w_enu[2];
    }
    std::array<double, 7> row{static_cast<double>(p)};
    for (int i = 0; i < 3; ++i) {
      row[1 + i] = t.ba[i] + t.k2[i] * f[i] * f[i];
      row[4 + i] = t.bg[i];
      for (int j = 0; j < 3; ++j) {
        row[1 + i] += t.sa[i][j] * f[j];
        row[4 + i] += t.sg[i][j] * w[j] + t.gs[i][j] * f[j] / kGn;
      }
    }
    rows.push_back(row);
  }
  return rows;
}

std::string Csv(const std::vector<std::array<double, 7>>& rows) {
  std::string s = "position,ax_mps2,ay_mps2,az_mps2,gx_dph,gy_dph,gz_dph\n";
  for (const auto& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "%g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", r[0], r[1], r[2],
                  r[3], r[4], r[5], r[6]);
    s += line;
  }
  return s;
}

class MultipositionCliTest : public CliTest {
 protected:
  ProcessResult Run(const std::string& path, const char* scheme,
                    std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {
        "analyze", "multiposition",  "--input", path,         "--scheme",
        scheme,    "--latitude-deg", "45",      "--height-m", "100"};
    args.insert(args.end(), extra.begin(), extra.end());
    return RunGyrocal(args);
  }
};

// Exact CSV data (17 significant digits) recover the truth to rounding: ~1e3·eps·|y|
// (see analysis/multiposition_test.cc), i.e. < 1e-11 in m/s² and < 1e-9 in deg/h terms.
constexpr double kExact = 1e-9;

void ExpectShape(const json& v, std::size_t rows, std::size_t cols, const char* key) {
  SCOPED_TRACE(key);
  ASSERT_TRUE(v.is_array());
  ASSERT_EQ(v.size(), rows);
  if (cols > 0) {
    for (const json& r : v) {
      ASSERT_TRUE(r.is_array());
      ASSERT_EQ(r.size(), cols);
    }
  }
}

TEST_F(MultipositionCliTest, SixteenPositionJsonHasTheContractKeysAndRecoversTheTruth) {
  const Truth t;
  const std::string path = Text("p16.csv", Csv(Rows(16, t)));
  json j = JsonOutput(Run(path, "16", {"--json"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["kind"], "multiposition");
  EXPECT_EQ(j["json_version"], 1);
  const json& a = j["accelerometer"];
  for (const char* k :
       {"bias_mps2", "bias_mps2_uncertainty", "k2_per_mps2", "k2_per_mps2_uncertainty"})
    ExpectShape(a[k], 3, 0, k);
  for (const char* k : {"scale_misalignment", "scale_misalignment_uncertainty"})
    ExpectShape(a[k], 3, 3, k);
  const json& g = j["gyro"];
  ExpectShape(g["bias_dph"], 3, 0, "bias_dph");
  ExpectShape(g["bias_dph_uncertainty"], 3, 0, "bias_dph_uncertainty");
  for (const char* k : {"g_sensitivity_dph_per_g", "g_sensitivity_dph_per_g_uncertainty",
                        "scale_misalignment", "scale_misalignment_uncertainty"})
    ExpectShape(g[k], 3, 3, k);
  EXPECT_EQ(g["scale_misalignment_estimated"], true);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a["bias_mps2"][i].get<double>(), t.ba[i], kExact);
    EXPECT_NEAR(a["k2_per_mps2"][i].get<double>(), t.k2[i], kExact);
    EXPECT_NEAR(g["bias_dph"][i].get<double>(), t.bg[i], kExact);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(a["scale_misalignment"][i][k].get<double>(), t.sa[i][k], kExact);
      EXPECT_NEAR(g["scale_misalignment"][i][k].get<double>(), t.sg[i][k], kExact);
      EXPECT_NEAR(g["g_sensitivity_dph_per_g"][i][k].get<double>(), t.gs[i][k], kExact);
    }
  }
  ASSERT_TRUE(j["compensation"]["accelerometer"]["inverse_scale_misalignment"].is_array());
  ExpectShape(j["compensation"]["gyro"]["inverse_scale_misalignment"], 3, 3, "gyro inverse");
  EXPECT_TRUE(j["unidentifiable"].is_array());
  EXPECT_TRUE(j["unidentifiable"].empty());
  ASSERT_EQ(j["residuals"].size(), 16u);
  EXPECT_EQ(j["residuals"][2]["position"], 3);
  ExpectShape(j["residuals"][2]["f_residual_mps2"], 3, 0, "f_residual_mps2");
  EXPECT_EQ(j["options"]["scheme"], 16);
  EXPECT_EQ(j["options"]["latitude_deg"], 45.0);
  EXPECT_EQ(j["reference"]["gravity_source"], "WGS-84 normal gravity");
  EXPECT_NEAR(j["reference"]["gravity_mps2"].get<double>(), kG, 0.5e-8);  // check value, 8 dp
  // A budget per parameter: 15 accelerometer, 21 gyro (M_g estimated), each naming it.
  ASSERT_EQ(j["uncertainty"].size(), 36u);
  EXPECT_EQ(j["uncertainty"][0]["parameter"], "accelerometer.bias_mps2[0]");
  EXPECT_EQ(j["uncertainty"][0]["components"].size(), 5u);
  ASSERT_EQ(j["noise_model"].size(), 6u);
  EXPECT_TRUE(j["noise_model"][0]["source"].is_null());  // the CLI takes no noise model
  EXPECT_EQ(j["fits"][3]["covariance_source"], "residual scatter");
  EXPECT_EQ(j["solver"]["converged"], true);
  EXPECT_EQ(j["input"]["path"], path);
  EXPECT_EQ(j["software"]["name"], "gyrocal");
}

TEST_F(MultipositionCliTest, EightPositionNpyListsWhatItCannotSeparate) {
  const Truth t;  // S_g = I, so G is exact even though M_g is assumed zero
  const auto rows = Rows(8, t);
  std::vector<double> flat;
  for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  std::string data(reinterpret_cast<const char*>(flat.data()), flat.size() * sizeof(double));
  const std::string path = File("p8.npy");
  WriteBytes(path, NpyBytes("<f8", "(8, 7)", data));
  json j = JsonOutput(Run(path, "8", {"--json", "--gravity-mps2", "9.80588922"}));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["gyro"]["scale_misalignment_estimated"], false);
  EXPECT_TRUE(j["gyro"]["scale_misalignment"].is_null());
  ExpectShape(j["gyro"]["scale_misalignment_fixed"], 3, 3, "fixed");
  ASSERT_EQ(j["unidentifiable"].size(), 6u);  // 2 combinations per gyro axis
  for (const json& u : j["unidentifiable"]) {
    EXPECT_EQ(u["sensor"], "gyro");
    EXPECT_EQ(u["parameters"].size(), u["direction"].size());
  }
  EXPECT_EQ(j["reference"]["gravity_source"], "measured");
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(j["gyro"]["bias_dph"][i].get<double>(), t.bg[i], kExact);
    EXPECT_NEAR(j["gyro"]["g_sensitivity_dph_per_g"][i][i].get<double>(), t.gs[i][i], kExact);
  }
  bool warned = false;
  for (const json& w : j["warnings"])
    warned |= w.get<std::string>().find("cannot separate") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST_F(MultipositionCliTest, TableIsReadable) {
  const std::string path = Text("p16.csv", Csv(Rows(16, Truth())));
  ProcessResult r = Run(path, "16", {"--heading-deg", "0"});
  ASSERT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, AllOf(HasSubstr("16-position"), HasSubstr("Sensor model (truth -> output)"),
                           HasSubstr("Compensation (output -> truth)"), HasSubstr("x E, y S, z D"),
                           HasSubstr("WGS-84 normal gravity")));
}

TEST_F(MultipositionCliTest, BadInputsGiveOneClearLine) {
  const auto rows = Rows(16, Truth());
  // Wrong number of positions for the scheme.
  EXPECT_THAT(Run(Text("p8.csv", Csv(Rows(8, Truth()))), "16"),
              IsBadInput(AllOf(HasSubstr("16 positions"), HasSubstr("has 8"))));
  // Duplicate, missing and out-of-range position numbers.
  auto dup = rows;
  dup[5][0] = 2;
  EXPECT_THAT(Run(Text("dup.csv", Csv(dup)), "16"),
              IsBadInput(HasSubstr("position 2 appears twice")));
  auto out = rows;
  out[15][0] = 17;
  EXPECT_THAT(Run(Text("out.csv", Csv(out)), "16"),
              IsBadInput(HasSubstr("position 17 is outside 1..16")));
  auto frac = rows;
  frac[0][0] = 1.5;
  EXPECT_THAT(Run(Text("frac.csv", Csv(frac)), "16"), IsBadInput(HasSubstr("not a whole number")));
  // Missing columns are named.
  EXPECT_THAT(Run(Text("cols.csv", "position,ax_mps2,ay_mps2\n1,0,0\n"), "16"),
              IsBadInput(AllOf(HasSubstr("az_mps2"), HasSubstr("gz_dph"))));
  // Non-finite values (a .npy can hold NaN; CSV rejects "nan" itself).
  std::vector<double> flat;
  for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  flat[7 * 4 + 5] = std::nan("");
  WriteBytes(File("nan.npy"), NpyBytes("<f8", "(16, 7)",
                                       std::string(reinterpret_cast<const char*>(flat.data()),
                                                   flat.size() * sizeof(double))));
  EXPECT_THAT(Run(File("nan.npy"), "16"),
              IsBadInput(HasSubstr("position 5: gyro output y is not finite")));
  // Wrong-sign g: position 7 with its accelerometer z inverted.
  auto flip = rows;
  flip[6][3] = -flip[6][3];
  EXPECT_THAT(Run(Text("flip.csv", Csv(flip)), "16"),
              IsBadInput(AllOf(HasSubstr("position 7"), HasSubstr("wrong sign of g"))));
  // Non-positive gravity.
  EXPECT_THAT(Run(Text("ok.csv", Csv(rows)), "16", {"--gravity-mps2", "-9.8"}),
              IsBadInput(HasSubstr("must be positive")));
}

}  // namespace
}  // namespace gyrocal::clitest
