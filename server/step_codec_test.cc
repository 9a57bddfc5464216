// Step data blobs round-trip exactly (docs/storage.md, "Step data blobs").
#include "gyrocal/server/step_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace gyrocal::server {
namespace {

TEST(StepCodecTest, RoundTripsExactly) {
  StepData d;
  d.index = 3;
  d.meta = {{"rate_dps", -100.5}, {"revolutions", 2}};
  d.window.channels = {{"table.axis0.rate", "deg/s"}, {"dut.out", "mV"}};
  d.window.t0_s = 0.1 + 0.2;
  d.window.dt_s = 1.0 / 3;
  d.window.rows = 3;
  d.window.data = {1e-300, -0.0, 3.14159, std::nan(""), 1e300, -7};
  const std::string bytes = EncodeStepData(d);
  ASSERT_EQ(bytes.substr(0, 8), kStepBlobMagic);
  auto back = DecodeStepData(bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->index, 3);
  EXPECT_EQ(back->meta, d.meta);
  EXPECT_EQ(back->window.channels, d.window.channels);
  EXPECT_EQ(back->window.t0_s, d.window.t0_s);
  EXPECT_EQ(back->window.dt_s, d.window.dt_s);
  EXPECT_EQ(back->window.rows, 3u);
  EXPECT_EQ(0, std::memcmp(back->window.data.data(), d.window.data.data(), 6 * sizeof(double)));
  EXPECT_EQ(EncodeStepData(*back), bytes);
  EXPECT_EQ(DecodeStepData(bytes.substr(0, bytes.size() - 1)).status().code(),
            StatusCode::kDataLoss);
  EXPECT_EQ(DecodeStepData("nonsense").status().code(), StatusCode::kDataLoss);
  // A window that does not know its stream numbers has none in the header.
  EXPECT_FALSE(back->window.first_sample.has_value());
  EXPECT_EQ(bytes.find("first_sample"), std::string::npos);
}

// The stream's numbers of the first and last row travel in the header, so a reader of the
// stored step can check that its rows are contiguous (last - first + 1 == rows).
TEST(StepCodecTest, KeepsTheStreamNumbersOfTheFirstAndLastRow) {
  StepData d;
  d.index = 0;
  d.meta = {{"duration_s", 1}};
  d.window.channels = {{"dut.gz", "deg/s"}};
  d.window.t0_s = 12.5;
  d.window.dt_s = 0.004;
  d.window.rows = 4;
  d.window.data = {1, 2, 3, 4};
  d.window.first_sample = 9'007'199'254'740'993ull;  // above 2^53: kept exactly
  d.window.last_sample = 9'007'199'254'740'996ull;
  const std::string bytes = EncodeStepData(d);
  EXPECT_NE(bytes.find("\"first_sample\":9007199254740993"), std::string::npos);
  auto back = DecodeStepData(bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->window.first_sample, d.window.first_sample);
  EXPECT_EQ(back->window.last_sample, d.window.last_sample);
  EXPECT_EQ(EncodeStepData(*back), bytes);
}

}  // namespace
}  // namespace gyrocal::server
