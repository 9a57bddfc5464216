#include "gyrocal/hardware/modbus_registers.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>

namespace gyrocal::hardware::regmap {

std::string_view CommandResultName(CommandResult r) {
  switch (r) {
    case CommandResult::kOk:
      return "ok";
    case CommandResult::kUnknownCommand:
      return "unknown_command";
    case CommandResult::kBadAxis:
      return "bad_axis";
    case CommandResult::kOutOfLimits:
      return "out_of_limits";
    case CommandResult::kNotAllowedNow:
      return "not_allowed_now";
    case CommandResult::kUnsupportedMode:
      return "unsupported_mode";
    case CommandResult::kInvalidValue:
      return "invalid_value";
    case CommandResult::kNotOwner:
      return "not_owner";
  }
  return "unknown";
}

void PutU32(std::uint32_t v, std::span<std::uint16_t, 2> r) {
  r[0] = static_cast<std::uint16_t>(v >> 16);
  r[1] = static_cast<std::uint16_t>(v & 0xFFFFu);
}

std::uint32_t GetU32(std::span<const std::uint16_t, 2> r) {
  return (std::uint32_t{r[0]} << 16) | r[1];
}

void PutU64(std::uint64_t v, std::span<std::uint16_t, 4> r) {
  for (int i = 0; i < 4; ++i) r[i] = static_cast<std::uint16_t>(v >> (48 - 16 * i));
}

std::uint64_t GetU64(std::span<const std::uint16_t, 4> r) {
  std::uint64_t u = 0;
  for (int i = 0; i < 4; ++i) u = (u << 16) | r[i];
  return u;
}

void PutF32(float v, std::span<std::uint16_t, 2> r) { PutU32(std::bit_cast<std::uint32_t>(v), r); }

float GetF32(std::span<const std::uint16_t, 2> r) { return std::bit_cast<float>(GetU32(r)); }

void PutF64(double v, std::span<std::uint16_t, 4> r) { PutU64(std::bit_cast<std::uint64_t>(v), r); }

double GetF64(std::span<const std::uint16_t, 4> r) { return std::bit_cast<double>(GetU64(r)); }

void PutString(std::string_view s, std::span<std::uint16_t> r) {
  for (std::size_t i = 0; i < r.size(); ++i) {
    const auto hi = 2 * i < s.size() ? static_cast<unsigned char>(s[2 * i]) : 0u;
    const auto lo = 2 * i + 1 < s.size() ? static_cast<unsigned char>(s[2 * i + 1]) : 0u;
    r[i] = static_cast<std::uint16_t>((hi << 8) | lo);
  }
}

std::string GetString(std::span<const std::uint16_t> r) {
  std::string s;
  for (std::uint16_t v : r) {
    const char hi = static_cast<char>(v >> 8), lo = static_cast<char>(v & 0xFF);
    if (hi == 0) break;
    s.push_back(hi);
    if (lo == 0) break;
    s.push_back(lo);
  }
  return s;
}

namespace {

template <int N>
std::span<std::uint16_t, N> At(std::span<std::uint16_t> r, int offset) {
  return r.subspan(static_cast<std::size_t>(offset)).first<N>();
}
template <int N>
std::span<const std::uint16_t, N> CAt(std::span<const std::uint16_t> r, int offset) {
  return r.subspan(static_cast<std::size_t>(offset)).first<N>();
}

}  // namespace

void EncodeCapabilities(const Capabilities& caps, std::span<std::uint16_t, kIdentityCount> id,
                        std::span<std::uint16_t, kLimitsCount> lim) {
  std::fill(id.begin(), id.end(), 0);
  std::fill(lim.begin(), lim.end(), 0);
  id[kInMagic] = kMagic;
  id[kInMapVersion] = kMapVersion;
  id[kInAxisCount] = static_cast<std::uint16_t>(caps.axes.size());
  id[kInModeSupport] = caps.mode_support;
  id[kInOutputs] = caps.has_quadrature_output ? 1 : 0;
  PutString(caps.vendor, id.subspan(kInVendor, 16));
  PutString(caps.model, id.subspan(kInModel, 16));
  PutString(caps.serial, id.subspan(kInSerial, 16));
  PutString(caps.firmware, id.subspan(kInFirmware, 8));
  for (std::size_t k = 0; k < caps.axes.size() && k < kMaxAxes; ++k) {
    const AxisLimits& a = caps.axes[k];
    const std::span<std::uint16_t> b = lim.subspan(k * kLimitsStride, kLimitsStride);
    PutF32(static_cast<float>(a.max_rate_dps), At<2>(b, kLimMaxRate));
    PutF32(static_cast<float>(a.max_accel_dps2), At<2>(b, kLimMaxAccel));
    b[kLimContinuous] = a.continuous ? 1 : 0;
    PutF32(static_cast<float>(a.min_angle_deg), At<2>(b, kLimMinAngle));
    PutF32(static_cast<float>(a.max_angle_deg), At<2>(b, kLimMaxAngle));
    PutF32(static_cast<float>(a.sine_min_hz), At<2>(b, kLimSineMinHz));
    PutF32(static_cast<float>(a.sine_max_hz), At<2>(b, kLimSineMaxHz));
    PutF32(static_cast<float>(a.sine_max_amplitude_deg), At<2>(b, kLimSineMaxAmpl));
    PutF32(static_cast<float>(a.shock_max_peak_dps2), At<2>(b, kLimShockMaxPeak));
    PutF32(static_cast<float>(a.shock_min_width_s), At<2>(b, kLimShockMinWidth));
    PutF32(static_cast<float>(a.shock_max_width_s), At<2>(b, kLimShockMaxWidth));
  }
}

Result<Capabilities> DecodeCapabilities(std::span<const std::uint16_t, kIdentityCount> id,
                                        std::span<const std::uint16_t, kLimitsCount> lim) {
  if (id[kInMagic] != kMagic) {
    return FailedPreconditionError(fmt::format(
        "not a gyrocal turntable register map: input register 0 is 0x{:04X}, expected 0x{:04X}",
        id[kInMagic], kMagic));
  }
  if (id[kInMapVersion] < kMinMapVersion || id[kInMapVersion] > kMapVersion) {
    return FailedPreconditionError(
        fmt::format("register map version {} is not supported (need {} to {})", id[kInMapVersion],
                    kMinMapVersion, kMapVersion));
  }
  const int axes = id[kInAxisCount];
  if (axes < 1 || axes > kMaxAxes) {
    return FailedPreconditionError(
        fmt::format("table reports {} axes; the register map allows 1 to {}", axes, kMaxAxes));
  }
  Capabilities caps;
  caps.map_version = id[kInMapVersion];
  caps.mode_support = id[kInModeSupport];
  caps.has_quadrature_output = (id[kInOutputs] & 1u) != 0;
  caps.vendor = GetString(id.subspan(kInVendor, 16));
  caps.model = GetString(id.subspan(kInModel, 16));
  caps.serial = GetString(id.subspan(kInSerial, 16));
  caps.firmware = GetString(id.subspan(kInFirmware, 8));
  caps.axes.resize(static_cast<std::size_t>(axes));
  for (int k = 0; k < axes; ++k) {
    AxisLimits& a = caps.axes[static_cast<std::size_t>(k)];
    const std::span<const std::uint16_t> b =
        lim.subspan(static_cast<std::size_t>(k) * kLimitsStride, kLimitsStride);
    a.max_rate_dps = GetF32(CAt<2>(b, kLimMaxRate));
    a.max_accel_dps2 = GetF32(CAt<2>(b, kLimMaxAccel));
    a.continuous = b[kLimContinuous] != 0;
    a.min_angle_deg = GetF32(CAt<2>(b, kLimMinAngle));
    a.max_angle_deg = GetF32(CAt<2>(b, kLimMaxAngle));
    a.sine_min_hz = GetF32(CAt<2>(b, kLimSineMinHz));
    a.sine_max_hz = GetF32(CAt<2>(b, kLimSineMaxHz));
    a.sine_max_amplitude_deg = GetF32(CAt<2>(b, kLimSineMaxAmpl));
    a.shock_max_peak_dps2 = GetF32(CAt<2>(b, kLimShockMaxPeak));
    a.shock_min_width_s = GetF32(CAt<2>(b, kLimShockMinWidth));
    a.shock_max_width_s = GetF32(CAt<2>(b, kLimShockMaxWidth));
  }
  return caps;
}

void EncodeStatus(const TableStatus& st, const StatusExtra& extra,
                  std::span<std::uint16_t, kStatusCount> r) {
  std::fill(r.begin(), r.end(), 0);
  r[kStMode] = static_cast<std::uint16_t>(st.mode);
  r[kStFault] = static_cast<std::uint16_t>(st.fault);
  std::uint16_t settled = 0;
  for (std::size_t k = 0; k < st.axes.size() && k < kMaxAxes; ++k) {
    if (st.axes[k].settled) settled |= static_cast<std::uint16_t>(1u << k);
  }
  r[kStSettledBits] = settled;
  r[kStCommandResult] = static_cast<std::uint16_t>(extra.command_result);
  PutU32(st.heartbeat_counter, At<2>(r, kStHeartbeat));
  r[kStCommandSeqAck] = static_cast<std::uint16_t>(st.command_seq_ack);
  r[kStClientHeartbeat] = extra.client_heartbeat;
  PutF64(st.time_s, At<4>(r, kStTime));
  PutString(st.fault_text, r.subspan(kStFaultText, 16));
  PutF64(st.command_time_s, At<4>(r, kStCommandTime));
  PutU64(st.owner_id, At<4>(r, kStOwnerId));
  PutF32(static_cast<float>(st.lease_left_s), At<2>(r, kStLeaseLeft));
  for (std::size_t k = 0; k < st.axes.size() && k < kMaxAxes; ++k) {
    const std::span<std::uint16_t> b = r.subspan(kStAxisBase + k * kStAxisStride, kStAxisStride);
    PutF64(st.axes[k].angle_deg, At<4>(b, kAxAngle));
    PutF64(st.axes[k].rate_dps, At<4>(b, kAxRate));
    PutF64(extra.target[k], At<4>(b, kAxTarget));
    b[kAxSettled] = st.axes[k].settled ? 1 : 0;
  }
}

TableStatus DecodeStatus(std::span<const std::uint16_t, kStatusCount> r, int axes,
                         StatusExtra* extra) {
  TableStatus st;
  st.mode = static_cast<TableMode>(r[kStMode]);
  st.fault = static_cast<FaultCode>(r[kStFault]);
  st.heartbeat_counter = GetU32(CAt<2>(r, kStHeartbeat));
  st.command_seq_ack = r[kStCommandSeqAck];
  st.time_s = GetF64(CAt<4>(r, kStTime));
  st.fault_text = GetString(r.subspan(kStFaultText, 16));
  st.command_time_s = GetF64(CAt<4>(r, kStCommandTime));
  st.owner_id = GetU64(CAt<4>(r, kStOwnerId));
  st.lease_left_s = GetF32(CAt<2>(r, kStLeaseLeft));
  const int n = std::clamp(axes, 0, kMaxAxes);
  st.axes.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const std::span<const std::uint16_t> b =
        r.subspan(kStAxisBase + static_cast<std::size_t>(k) * kStAxisStride, kStAxisStride);
    AxisStatus& a = st.axes[static_cast<std::size_t>(k)];
    a.angle_deg = GetF64(CAt<4>(b, kAxAngle));
    a.rate_dps = GetF64(CAt<4>(b, kAxRate));
    a.settled = b[kAxSettled] != 0;
    if (extra) extra->target[k] = GetF64(CAt<4>(b, kAxTarget));
  }
  if (extra) {
    extra->command_result = static_cast<CommandResult>(r[kStCommandResult]);
    extra->client_heartbeat = r[kStClientHeartbeat];
  }
  return st;
}

void EncodeCommand(const CommandBlock& c, std::span<std::uint16_t, kCommandCount> r) {
  std::fill(r.begin(), r.end(), 0);
  r[kCmdCode] = static_cast<std::uint16_t>(c.code);
  r[kCmdAxis] = c.axis;
  PutF64(c.p1, At<4>(r, kCmdP1));
  PutF64(c.p2, At<4>(r, kCmdP2));
  PutF64(c.p3, At<4>(r, kCmdP3));
  r[kCmdSeq] = c.seq;
}

CommandBlock DecodeCommand(std::span<const std::uint16_t, kCommandCount> r) {
  CommandBlock c;
  c.code = static_cast<CommandCode>(r[kCmdCode]);
  c.axis = r[kCmdAxis];
  c.p1 = GetF64(CAt<4>(r, kCmdP1));
  c.p2 = GetF64(CAt<4>(r, kCmdP2));
  c.p3 = GetF64(CAt<4>(r, kCmdP3));
  c.seq = r[kCmdSeq];
  return c;
}

void EncodeOwnedCommand(const CommandBlock& c, std::uint64_t owner_id,
                        std::span<std::uint16_t, kOwnedCommandCount> r) {
  EncodeCommand(c, r.first<kCommandCount>());
  PutU64(owner_id, At<4>(r, kHoldOwnerId - kHoldCommandBase));
}

void EncodeLease(const LeaseBlock& b, std::span<std::uint16_t, kLeaseCount> r) {
  std::fill(r.begin(), r.end(), 0);
  PutU64(b.owner_id, At<4>(r, kLeaseOwnerId));
  r[kLeaseHeartbeat] = b.heartbeat;
  r[kLeaseCommand] = static_cast<std::uint16_t>(b.command);
  PutF32(static_cast<float>(b.lease_s), At<2>(r, kLeaseSeconds));
}

LeaseBlock DecodeLease(std::span<const std::uint16_t, kLeaseCount> r) {
  LeaseBlock b;
  b.owner_id = GetU64(CAt<4>(r, kLeaseOwnerId));
  b.heartbeat = r[kLeaseHeartbeat];
  b.command = static_cast<LeaseCommand>(r[kLeaseCommand]);
  b.lease_s = GetF32(CAt<2>(r, kLeaseSeconds));
  return b;
}

}  // namespace gyrocal::hardware::regmap
