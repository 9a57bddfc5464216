// Step data blobs round-trip exactly (docs/storage.md, "Step data blobs").
#include "gyrocal/server/step_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <span>

namespace gyrocal::server {
namespace {

StepData Example() {
  StepData d;
  d.index = 3;
  d.meta = {{"rate_dps", -100.5}, {"revolutions", 2}};
  d.window.channels = {{"table.axis0.rate", "deg/s"}, {"dut.out", "mV"}};
  d.window.t0_s = 0.1 + 0.2;
  d.window.dt_s = 1.0 / 3;
  d.window.rows = 3;
  d.window.data = {1e-300, -0.0, 3.14159, std::nan(""), 1e300, -7};
  return d;
}

// The blob as it was written before the header was padded: the JSON text alone.
std::string Unpadded(const StepData& d) {
  nlohmann::json channels = nlohmann::json::array();
  for (const auto& c : d.window.channels) channels.push_back({{"name", c.name}, {"unit", c.unit}});
  const std::string text =
      nlohmann::json{{"index", d.index},      {"meta", d.meta},        {"channels", channels},
                     {"t0_s", d.window.t0_s}, {"dt_s", d.window.dt_s}, {"rows", d.window.rows}}
          .dump();
  std::string out(kStepBlobMagic);
  for (std::uint32_t v : {kStepBlobVersion, static_cast<std::uint32_t>(text.size())}) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
  out += text;
  out.append(reinterpret_cast<const char*>(d.window.data.data()), 8 * d.window.data.size());
  return out;
}

void ExpectSame(const StepData& a, const StepData& b) {
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.meta, b.meta);
  EXPECT_EQ(a.window.channels, b.window.channels);
  EXPECT_EQ(a.window.t0_s, b.window.t0_s);
  EXPECT_EQ(a.window.dt_s, b.window.dt_s);
  ASSERT_EQ(a.window.rows, b.window.rows);
  const std::size_t n = a.window.rows * a.window.channels.size();
  EXPECT_EQ(0, std::memcmp(a.window.values(), b.window.values(), n * sizeof(double)));
}

std::span<const std::byte> Bytes(const std::string& s) {
  return std::as_bytes(std::span<const char>(s.data(), s.size()));
}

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

TEST(StepCodecTest, TheSamplesStartAlignedAndTheHeaderIsValidJsonWithTrailingSpaces) {
  const StepData d = Example();
  const std::string bytes = EncodeStepData(d);
  const std::size_t samples_at = bytes.size() - 8 * d.window.data.size();
  EXPECT_EQ(samples_at % kStepBlobAlignment, 0u);
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 12, 4);
  EXPECT_EQ(16 + n, samples_at);
  // The JSON text and its padding: what an earlier reader of version 1 parses.
  const std::string header = bytes.substr(16, n);
  EXPECT_EQ(header.back(), ' ');
  EXPECT_EQ(nlohmann::json::parse(header)["rows"], 3);
}

// A blob written a piece at a time (the header once the window's layout is known, then the
// rows as they arrive) is EncodeStepData's blob of the same step, byte for byte.
TEST(StepCodecTest, AHeaderAndItsSamplesInPiecesAreTheEncodedStep) {
  StepData d = Example();
  StepData layout = d;
  layout.window.data.clear();  // only the layout and the row count
  std::string streamed = EncodeStepHeader(layout);
  const std::span<const double> v(d.window.data);
  AppendStepSamples(v.subspan(0, 2), streamed);
  AppendStepSamples(v.subspan(2, 0), streamed);
  AppendStepSamples(v.subspan(2), streamed);
  EXPECT_EQ(streamed, EncodeStepData(d));
}

// Blobs stored before the padding have the JSON text alone: they still decode, to the same
// step, and are viewed as a decoded copy when their samples are not aligned.
TEST(StepCodecTest, ABlobWithoutPaddingStillDecodes) {
  const StepData d = Example();
  const std::string old = Unpadded(d);
  ASSERT_NE(old, EncodeStepData(d));
  auto back = DecodeStepData(old);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSame(*back, d);
  EXPECT_EQ(EncodeStepData(*back), EncodeStepData(d));
  // At an odd address, whatever the header's length: the samples cannot be read in place.
  auto buf = std::make_shared<std::string>(" " + old);
  auto viewed = ViewStepData(Bytes(*buf).subspan(1), buf);
  ASSERT_TRUE(viewed.ok()) << viewed.status();
  EXPECT_EQ(viewed->window.view, nullptr);
  ASSERT_EQ(viewed->window.data.size(), 6u);
  ExpectSame(*viewed, d);
}

TEST(StepCodecTest, AnAlignedBlobIsViewedInPlace) {
  const StepData d = Example();
  // A std::string's buffer is aligned for any fundamental type, and the samples start at a
  // multiple of 64 bytes into it.
  auto bytes = std::make_shared<const std::string>(EncodeStepData(d));
  std::weak_ptr<const std::string> alive = bytes;
  auto v = ViewStepData(Bytes(*bytes), bytes);
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_TRUE(v->window.data.empty());
  EXPECT_EQ(reinterpret_cast<const char*>(v->window.view),
            bytes->data() + bytes->size() - 8 * d.window.data.size());
  ExpectSame(*v, d);
  EXPECT_EQ(v->window.column(1).stride(), 2);
  EXPECT_EQ(v->window.column(1)[2], -7);
  bytes.reset();
  EXPECT_FALSE(alive.expired());  // the view keeps its bytes
  const StepData copy = *v;
  v = Result<StepData>(InvalidArgumentError("gone"));
  EXPECT_FALSE(alive.expired());  // and so does a copy of it
  EXPECT_EQ(copy.window.column(0)[1], 3.14159);
  EXPECT_EQ(ViewStepData(Bytes("nonsense"), nullptr).status().code(), StatusCode::kDataLoss);
}

}  // namespace
}  // namespace gyrocal::server
