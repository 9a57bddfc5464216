// Step data blobs (step_codec.h).
#include "gyrocal/server/step_codec.h"

#include <bit>
#include <cstdint>
#include <cstring>

namespace gyrocal::server {
namespace {

void PutU32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

std::uint32_t GetU32(std::string_view in, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  }
  return v;
}

void PutF64(std::string& out, double d) {
  const auto v = std::bit_cast<std::uint64_t>(d);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

double GetF64(const char* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) {
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  }
  return std::bit_cast<double>(v);
}

}  // namespace

std::string EncodeStepData(const StepData& step) {
  const hardware::Window& w = step.window;
  nlohmann::json channels = nlohmann::json::array();
  for (const hardware::ChannelInfo& c : w.channels) {
    channels.push_back({{"name", c.name}, {"unit", c.unit}});
  }
  nlohmann::json header = {{"index", step.index}, {"meta", step.meta}, {"channels", channels},
                           {"t0_s", w.t0_s},      {"dt_s", w.dt_s},    {"rows", w.rows}};
  // The stream's numbers of the first and last row (Window::first_sample), so that a reader
  // of the blob can tell that its rows are contiguous. Absent when not known (a blob written
  // before they were recorded and decoded again encodes to the same bytes).
  if (w.first_sample && w.last_sample) {
    header["first_sample"] = *w.first_sample;
    header["last_sample"] = *w.last_sample;
  }
  const std::string text = header.dump();
  std::string out;
  out.reserve(16 + text.size() + 8 * w.data.size());
  out.append(kStepBlobMagic);
  PutU32(out, kStepBlobVersion);
  PutU32(out, static_cast<std::uint32_t>(text.size()));
  out.append(text);
  for (double d : w.data) PutF64(out, d);
  return out;
}

Result<StepData> DecodeStepData(std::string_view bytes) {
  if (bytes.size() < 16 || bytes.substr(0, 8) != kStepBlobMagic) {
    return DataLossError("step blob: bad magic or shorter than its 16-byte header");
  }
  const std::uint32_t version = GetU32(bytes, 8);
  if (version > kStepBlobVersion) {
    return FailedPreconditionError("step blob: format version " + std::to_string(version) +
                                   " is newer than this binary reads (" +
                                   std::to_string(kStepBlobVersion) + ")");
  }
  const std::uint32_t n = GetU32(bytes, 12);
  if (bytes.size() - 16 < n) return DataLossError("step blob: header truncated");
  StepData d;
  try {
    const nlohmann::json h = nlohmann::json::parse(bytes.substr(16, n));
    d.index = h.at("index").get<int>();
    d.meta = h.at("meta");
    for (const auto& c : h.at("channels")) {
      d.window.channels.push_back(
          {c.at("name").get<std::string>(), c.at("unit").get<std::string>()});
    }
    d.window.t0_s = h.at("t0_s").get<double>();
    d.window.dt_s = h.at("dt_s").get<double>();
    d.window.rows = h.at("rows").get<std::size_t>();
    if (h.contains("first_sample") && h.contains("last_sample")) {
      d.window.first_sample = h.at("first_sample").get<std::uint64_t>();
      d.window.last_sample = h.at("last_sample").get<std::uint64_t>();
    }
  } catch (const nlohmann::json::exception& e) {
    return DataLossError(std::string("step blob: bad header: ") + e.what());
  }
  const std::size_t values = d.window.rows * d.window.channels.size();
  const std::string_view body = bytes.substr(16 + n);
  if (body.size() != values * 8) {
    return DataLossError("step blob: " + std::to_string(body.size()) + " data bytes, expected " +
                         std::to_string(values * 8) + " (" + std::to_string(d.window.rows) +
                         " rows x " + std::to_string(d.window.channels.size()) + " channels)");
  }
  d.window.data.resize(values);
  for (std::size_t i = 0; i < values; ++i) d.window.data[i] = GetF64(body.data() + 8 * i);
  return d;
}

}  // namespace gyrocal::server
