// Step data blobs (step_codec.h).
#include "gyrocal/server/step_codec.h"

#include <bit>
#include <cstdint>
#include <cstring>

namespace gyrocal::server {
namespace {

constexpr std::size_t kFixedHeader = 16;  // magic, version, header length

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

// A blob's header and where its samples are.
struct Parsed {
  StepData step;  // without data
  std::string_view body;
};

Result<Parsed> Parse(std::string_view bytes) {
  if (bytes.size() < kFixedHeader || bytes.substr(0, 8) != kStepBlobMagic) {
    return DataLossError("step blob: bad magic or shorter than its 16-byte header");
  }
  const std::uint32_t version = GetU32(bytes, 8);
  if (version > kStepBlobVersion) {
    return FailedPreconditionError("step blob: format version " + std::to_string(version) +
                                   " is newer than this binary reads (" +
                                   std::to_string(kStepBlobVersion) + ")");
  }
  const std::uint32_t n = GetU32(bytes, 12);
  if (bytes.size() - kFixedHeader < n) return DataLossError("step blob: header truncated");
  Parsed p;
  StepData& d = p.step;
  try {
    const nlohmann::json h = nlohmann::json::parse(bytes.substr(kFixedHeader, n));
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
  p.body = bytes.substr(kFixedHeader + n);
  if (p.body.size() != values * 8) {
    return DataLossError("step blob: " + std::to_string(p.body.size()) + " data bytes, expected " +
                         std::to_string(values * 8) + " (" + std::to_string(d.window.rows) +
                         " rows x " + std::to_string(d.window.channels.size()) + " channels)");
  }
  return p;
}

}  // namespace

std::string EncodeStepHeader(const StepData& step) {
  const hardware::Window& w = step.window;
  nlohmann::json channels = nlohmann::json::array();
  for (const hardware::ChannelInfo& c : w.channels) {
    channels.push_back({{"name", c.name}, {"unit", c.unit}});
  }
  nlohmann::json header = {{"index", step.index}, {"meta", step.meta}, {"channels", channels},
                           {"t0_s", w.t0_s},      {"dt_s", w.dt_s},    {"rows", w.rows}};
  // The stream's numbers of the first and last row (Window::first_sample), so that a reader
  // of the blob can tell that its rows are contiguous. Absent when not known (a blob written
  // before they were recorded and decoded again encodes to the same header).
  if (w.first_sample && w.last_sample) {
    header["first_sample"] = *w.first_sample;
    header["last_sample"] = *w.last_sample;
  }
  std::string text = header.dump();
  // Spaces after the JSON, up to the alignment of the samples.
  const std::size_t end = kFixedHeader + text.size();
  text.append((kStepBlobAlignment - end % kStepBlobAlignment) % kStepBlobAlignment, ' ');
  std::string out;
  out.reserve(kFixedHeader + text.size());
  out.append(kStepBlobMagic);
  PutU32(out, kStepBlobVersion);
  PutU32(out, static_cast<std::uint32_t>(text.size()));
  out.append(text);
  return out;
}

void AppendStepSamples(std::span<const double> values, std::string& out) {
  if constexpr (std::endian::native == std::endian::little) {
    out.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
  } else {
    for (double d : values) PutF64(out, d);
  }
}

std::string EncodeStepData(const StepData& step) {
  std::string out = EncodeStepHeader(step);
  out.reserve(out.size() + 8 * step.window.data.size());
  AppendStepSamples(step.window.data, out);
  return out;
}

Result<StepData> DecodeStepData(std::string_view bytes) {
  GYROCAL_ASSIGN_OR_RETURN(Parsed p, Parse(bytes));
  StepData& d = p.step;
  const std::size_t values = p.body.size() / 8;
  d.window.data.resize(values);
  for (std::size_t i = 0; i < values; ++i) d.window.data[i] = GetF64(p.body.data() + 8 * i);
  return std::move(d);
}

Result<StepData> ViewStepData(std::span<const std::byte> bytes, std::shared_ptr<const void> owner) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  GYROCAL_ASSIGN_OR_RETURN(Parsed p, Parse(text));
  const bool in_place = std::endian::native == std::endian::little &&
                        reinterpret_cast<std::uintptr_t>(p.body.data()) % alignof(double) == 0;
  if (!in_place) return DecodeStepData(text);
  StepData& d = p.step;
  d.window.view = reinterpret_cast<const double*>(p.body.data());
  d.window.keep = std::move(owner);
  return std::move(d);
}

}  // namespace gyrocal::server
