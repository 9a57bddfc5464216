// CSV/npy parity: the same samples stored as CSV (selected by name and by index) and as
// .npy (float64 1-D, float64 2-D strided, float32) give the same Allan result, bit for bit.
//
// Why bit-identical is guaranteed, not just close:
//  * io::WriteCsv writes each double with std::to_chars in the shortest form that reads
//    back to the same double, and the CSV reader parses with std::from_chars, which is
//    correctly rounded: the parsed column equals the written doubles exactly.
//  * float32 -> float64 is exact, so the float32 .npy column converted to double equals
//    the CSV written from those same float-rounded doubles.
//  * From there the analysis sees the same doubles in the same order whatever the file:
//    its arithmetic is written once for all sample views, and its work split (chains of
//    compensated sums, Allan kernel tasks) depends only on N, never on the format, the
//    stride or the thread count (analysis/phase.cc, analysis/allan_kernel.cc).
//  * --json prints doubles in nlohmann's shortest round-trip form, so equal doubles give
//    equal text and the parsed values compare exactly.
// So any difference at all is a bug, and the comparisons below use exact equality.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "gyrocal/server/step_codec.h"
#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using ::testing::HasSubstr;

// 2^17 samples: enough for 32 compensated-sum chains in 4 executor groups (phase.cc), so
// the parallel paths run, while the CSV stays a few MB.
constexpr std::size_t kSamples = std::size_t{1} << 17;
constexpr double kRateHz = 100;

// White noise plus a random walk on a large bias, like a gyro at rest; seeded.
std::vector<double> Samples() {
  std::mt19937_64 rng(20240611);
  std::normal_distribution<double> white(0.0, 0.01), walk(0.0, 1e-5);
  std::vector<double> y(kSamples);
  double bias = 12.5;
  for (double& v : y) {
    bias += walk(rng);
    v = bias + white(rng);
  }
  return y;
}

class ParityTest : public CliTest {
 protected:
  nlohmann::json Analyze(const std::string& path, std::vector<std::string> extra = {},
                         std::vector<std::string> global = {}) {
    std::vector<std::string> args = global;
    for (const char* a : {"analyze", "allan", "--input"}) args.emplace_back(a);
    args.push_back(path);
    args.insert(args.end(), {"--rate", "100", "--json"});
    args.insert(args.end(), extra.begin(), extra.end());
    nlohmann::json j = JsonOutput(RunGyrocal(args));
    return j;
  }
};

// Same numbers everywhere except `input` (which names the file and column).
void ExpectSameResult(nlohmann::json ref, nlohmann::json other) {
  ASSERT_TRUE(ref.is_object() && other.is_object());
  ASSERT_EQ(Numbers(ref["tau_s"]).size(), Numbers(other["tau_s"]).size());
  EXPECT_EQ(Numbers(ref["tau_s"]), Numbers(other["tau_s"]));
  EXPECT_EQ(Numbers(ref["adev"]), Numbers(other["adev"]));
  EXPECT_EQ(ref["n_samples"], other["n_samples"]);
  ref.erase("input");
  other.erase("input");
  EXPECT_EQ(ref, other) << "difference (JSON patch): " << nlohmann::json::diff(ref, other).dump();
}

TEST_F(ParityTest, Float64CsvAndNpyGiveIdenticalResults) {
  const std::vector<double> y = Samples();
  std::vector<double> t(kSamples), other(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) {
    t[i] = static_cast<double>(i) / kRateHz;
    other[i] = -3.0 * y[i] + 1.0;
  }
  const std::string one_csv = File("one.csv"), two_csv = File("two.csv");
  const std::string npy1 = File("y.npy"), npy2 = File("y3.npy");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(one_csv, {"rate_dps"}, {y})));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(two_csv, {"t", "rate_dps"}, {t, y})));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy1, y)));
  std::vector<double> m(kSamples * 3);
  for (std::size_t i = 0; i < kSamples; ++i) {
    m[3 * i] = t[i];
    m[3 * i + 1] = y[i];
    m[3 * i + 2] = other[i];
  }
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy2, m, kSamples, 3)));

  nlohmann::json ref = Analyze(one_csv);
  ASSERT_TRUE(ref.is_object());
  EXPECT_EQ(ref["n_samples"], kSamples);
  // Octave taus up to floor(N/2) = 2^16: m = 1, 2, ..., 2^16.
  EXPECT_EQ(ref["tau_s"].size(), 17u);
  {
    SCOPED_TRACE("two-column CSV by name");
    ExpectSameResult(ref, Analyze(two_csv, {"--column", "rate_dps"}));
  }
  {
    SCOPED_TRACE("two-column CSV by index");
    ExpectSameResult(ref, Analyze(two_csv, {"--column", "1"}));
  }
  {
    SCOPED_TRACE("float64 1-D npy (contiguous)");
    ExpectSameResult(ref, Analyze(npy1));
  }
  {
    SCOPED_TRACE("float64 2-D npy, column 1 (strided)");
    ExpectSameResult(ref, Analyze(npy2, {"--column", "1"}));
  }
  {
    SCOPED_TRACE("one thread instead of one per core");
    ExpectSameResult(ref, Analyze(npy2, {"--column", "1"}, {"--threads", "1"}));
  }
  // The other column really is read as itself (the selection matters).
  nlohmann::json third = Analyze(npy2, {"--column", "2"});
  ASSERT_TRUE(third.is_object());
  EXPECT_NE(Numbers(third["adev"]), Numbers(ref["adev"]));
}

TEST_F(ParityTest, Float32NpyMatchesCsvOfTheFloatRoundedValues) {
  const std::vector<double> y = Samples();
  std::vector<float> f(kSamples);
  std::vector<double> f_as_double(kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) {
    f[i] = static_cast<float>(y[i]);
    f_as_double[i] = static_cast<double>(f[i]);  // exact
  }
  std::vector<float> f2(kSamples * 2);
  for (std::size_t i = 0; i < kSamples; ++i) {
    f2[2 * i] = static_cast<float>(i);
    f2[2 * i + 1] = f[i];
  }
  const std::string csv = File("f32.csv"), npy = File("f32.npy"), npy2 = File("f32x2.npy");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(csv, {"rate_dps"}, {f_as_double})));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy, f)));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy2, f2, kSamples, 2)));

  nlohmann::json ref = Analyze(csv);
  ASSERT_TRUE(ref.is_object());
  {
    SCOPED_TRACE("float32 1-D npy");
    ExpectSameResult(ref, Analyze(npy));
  }
  {
    SCOPED_TRACE("float32 2-D npy, column 1");
    ExpectSameResult(ref, Analyze(npy2, {"--column", "1"}));
  }
  // The float rounding is visible (the test would be vacuous if it were not): the
  // float64 record gives a different curve.
  const std::string csv64 = File("f64.csv");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(csv64, {"rate_dps"}, {y})));
  nlohmann::json exact = Analyze(csv64);
  ASSERT_TRUE(exact.is_object());
  EXPECT_NE(Numbers(exact["adev"]), Numbers(ref["adev"]));
}

// A step blob of the store (server/step_codec.h: header, then rows × channels float64) is read
// in place as the server reads it, with the rate of its own header: a strided column of it
// gives the result of the same samples in a .npy, and the blob needs no --rate.
TEST_F(ParityTest, AStepBlobGivesTheResultOfTheSameSamplesInANpy) {
  const std::vector<double> y = Samples();
  server::StepData step;
  step.index = 0;
  step.meta = {{"duration_s", kSamples / kRateHz}, {"stream_session", "00000000000000ab"}};
  step.window.channels = {{"dut.gx", "deg/s"}, {"dut.gy", "deg/s"}, {"dut.gz", "deg/s"}};
  step.window.t0_s = 12.5;
  step.window.dt_s = 1 / kRateHz;
  ASSERT_EQ(1 / step.window.dt_s, kRateHz);  // the rate the blob's header gives back
  step.window.rows = kSamples;
  step.window.data.resize(3 * kSamples);
  for (std::size_t i = 0; i < kSamples; ++i) {
    step.window.data[3 * i] = 0.5 * y[i];
    step.window.data[3 * i + 1] = -y[i];
    step.window.data[3 * i + 2] = y[i];
  }
  const std::string blob = File("blob"), npy = File("y.npy");
  WriteBytes(blob, server::EncodeStepData(step));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy, y)));
  nlohmann::json ref = Analyze(npy);
  ASSERT_TRUE(ref.is_object());
  auto from_blob = [&](const std::string& column) {
    return JsonOutput(
        RunGyrocal({"analyze", "allan", "--input", blob, "--column", column, "--json"}));
  };
  nlohmann::json by_name = from_blob("dut.gz");
  ASSERT_TRUE(by_name.is_object());
  EXPECT_EQ(by_name["input"]["column"], "dut.gz");
  EXPECT_EQ(by_name["rate_hz"], kRateHz);
  {
    SCOPED_TRACE("step blob, column by name");
    ExpectSameResult(ref, by_name);
  }
  {
    SCOPED_TRACE("step blob, column by index");
    ExpectSameResult(ref, from_blob("2"));
  }
  EXPECT_NE(Numbers(from_blob("dut.gx")["adev"]), Numbers(ref["adev"]));
  EXPECT_THAT(RunGyrocal({"analyze", "allan", "--input", blob}),
              IsBadInput(HasSubstr("holds 3 channels: pick one with --column")));
  EXPECT_THAT(RunGyrocal({"analyze", "allan", "--input", blob, "--column", "dut.ax"}),
              IsBadInput(HasSubstr("no channel 'dut.ax'")));
  WriteBytes(blob, server::EncodeStepData(step).substr(0, 4096));  // truncated
  EXPECT_THAT(RunGyrocal({"analyze", "allan", "--input", blob, "--column", "dut.gz"}),
              IsBadInput(HasSubstr("data bytes, expected")));
}

// The rate analysis reads CSV columns by name (any order) and .npy columns 0 and 1; the
// same steps give the same result either way.
TEST_F(ParityTest, RateStepsFromCsvAndNpyGiveIdenticalResults) {
  const std::vector<double> rates = {1, -1, 10, -10, 100, -100, 100, 400, -400};
  std::vector<double> out, m;
  for (double r : rates) {
    out.push_back(0.013 + 6.6013 * r - 2e-8 * r * r * r + 1e-4 * (r > 0 ? r : -2 * r) / 400);
    m.push_back(r);
    m.push_back(out.back());
  }
  const std::string csv = File("steps.csv"), swapped = File("swapped.csv");
  const std::string npy = File("steps.npy");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(csv, {"rate_dps", "output"}, {rates, out})));
  ASSERT_NO_FATAL_FAILURE(
      ExpectOk(io::WriteCsv(swapped, {"output", "temp_c", "rate_dps"}, {out, out, rates})));
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteNpy(npy, m, rates.size(), 2)));
  auto rate = [](const std::string& path) {
    nlohmann::json j = JsonOutput(RunGyrocal({"analyze", "rate", "--input", path, "--json"}));
    j.erase("input");
    return j;
  };
  nlohmann::json ref = rate(csv);
  ASSERT_TRUE(ref.is_object());
  EXPECT_EQ(ref["steps"].size(), rates.size());
  EXPECT_EQ(ref, rate(swapped));
  EXPECT_EQ(ref, rate(npy));
}

// data_file.h: a column spec that is a name resolves as the name before as an index.
TEST_F(ParityTest, ColumnNameThatLooksLikeAnIndexResolvesAsTheName) {
  const std::vector<double> y = Samples();
  std::vector<double> a(y.begin(), y.begin() + 4096), b(4096);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = 0.5 * a[i];
  const std::string csv = File("swapped.csv");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(csv, {"1", "0"}, {a, b})));
  const std::string only_b = File("b.csv");
  ASSERT_NO_FATAL_FAILURE(ExpectOk(io::WriteCsv(only_b, {"x"}, {b})));
  nlohmann::json by_name = Analyze(csv, {"--column", "0"});  // the column named "0"
  ASSERT_TRUE(by_name.is_object());
  EXPECT_EQ(by_name["input"]["column"], "0");
  ExpectSameResult(Analyze(only_b), by_name);
}

}  // namespace
}  // namespace gyrocal::clitest
