#include "gyrocal/hardware/modbus_registers.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

namespace gyrocal::hardware::regmap {
namespace {

TEST(RegisterCodecTest, Float32IsAbcdOnTheWire) {
  // 123.456f = 0x42F6E979 must go out as {0x42F6, 0xE979} (high word first,
  // high byte first), which is what pymodbus Endian.Big/Endian.Big and
  // modbus_get_float_abcd read.
  std::array<std::uint16_t, 2> r{};
  PutF32(123.456f, r);
  EXPECT_EQ(r[0], 0x42F6);
  EXPECT_EQ(r[1], 0xE979);
  EXPECT_EQ(GetF32(r), 123.456f);
}

TEST(RegisterCodecTest, Float64AndU32AreBigEndian) {
  std::array<std::uint16_t, 4> r{};
  PutF64(1.0, r);  // 0x3FF0000000000000
  EXPECT_EQ(r[0], 0x3FF0);
  EXPECT_EQ(r[1], 0);
  EXPECT_EQ(r[3], 0);
  for (double v : {0.0, -0.0, 359.99999999, -1e-300, std::numeric_limits<double>::max()}) {
    PutF64(v, r);
    EXPECT_EQ(std::signbit(GetF64(r)), std::signbit(v));
    EXPECT_EQ(GetF64(r), v);
  }
  std::array<std::uint16_t, 2> u{};
  PutU32(0x12345678u, u);
  EXPECT_EQ(u[0], 0x1234);
  EXPECT_EQ(u[1], 0x5678);
  EXPECT_EQ(GetU32(u), 0x12345678u);
}

TEST(RegisterCodecTest, StringsPackTwoCharsHighByteFirst) {
  std::array<std::uint16_t, 4> r{};
  PutString("ABC", r);
  EXPECT_EQ(r[0], 0x4142);
  EXPECT_EQ(r[1], 0x4300);
  EXPECT_EQ(r[2], 0);
  EXPECT_EQ(GetString(r), "ABC");
  PutString("exactly8", r);
  EXPECT_EQ(GetString(r), "exactly8");
  PutString("longer than eight", r);
  EXPECT_EQ(GetString(r), "longer t");
}

Capabilities ThreeAxisTable() {
  Capabilities c;
  c.vendor = "gyrocal-sim";
  c.model = "3-axis position/rate";
  c.serial = "SIM-0002";
  c.firmware = "1.0";
  c.mode_support = kSupportsPosition | kSupportsRate;
  c.has_quadrature_output = true;
  for (int k = 0; k < 3; ++k) {
    AxisLimits a;
    a.max_rate_dps = 500 + k;
    a.max_accel_dps2 = 1000.5;
    a.continuous = k != 2;
    a.min_angle_deg = -90;
    a.max_angle_deg = 90;
    c.axes.push_back(a);
  }
  return c;
}

TEST(RegisterCodecTest, CapabilitiesRoundTrip) {
  const Capabilities c = ThreeAxisTable();
  std::array<std::uint16_t, kIdentityCount> id{};
  std::array<std::uint16_t, kLimitsCount> lim{};
  EncodeCapabilities(c, id, lim);
  EXPECT_EQ(id[kInMagic], kMagic);
  Result<Capabilities> d = DecodeCapabilities(id, lim);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->vendor, c.vendor);
  EXPECT_EQ(d->model, c.model);
  EXPECT_EQ(d->serial, c.serial);
  EXPECT_EQ(d->firmware, c.firmware);
  EXPECT_EQ(d->mode_support, c.mode_support);
  EXPECT_TRUE(d->has_quadrature_output);
  ASSERT_EQ(d->axes.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    // Limits travel as float32: values exactly representable come back exactly.
    EXPECT_EQ(d->axes[k].max_rate_dps, c.axes[k].max_rate_dps);
    EXPECT_EQ(d->axes[k].max_accel_dps2, c.axes[k].max_accel_dps2);
    EXPECT_EQ(d->axes[k].continuous, c.axes[k].continuous);
    EXPECT_EQ(d->axes[k].min_angle_deg, -90);
  }
}

TEST(RegisterCodecTest, DecodeRejectsForeignMaps) {
  std::array<std::uint16_t, kIdentityCount> id{};
  std::array<std::uint16_t, kLimitsCount> lim{};
  EncodeCapabilities(ThreeAxisTable(), id, lim);
  std::array<std::uint16_t, kIdentityCount> bad = id;
  bad[kInMagic] = 0;
  EXPECT_EQ(DecodeCapabilities(bad, lim).status().code(), StatusCode::kFailedPrecondition);
  bad = id;
  bad[kInMapVersion] = kMapVersion + 1;
  EXPECT_NE(DecodeCapabilities(bad, lim).status().message().find("version"), std::string::npos);
  bad = id;
  bad[kInAxisCount] = 4;
  EXPECT_FALSE(DecodeCapabilities(bad, lim).ok());
}

TEST(RegisterCodecTest, StatusRoundTrip) {
  TableStatus st;
  st.mode = TableMode::kRate;
  st.fault = FaultCode::kOverSpeed;
  st.fault_text = "axis 1 rate 512 deg/s > 501";
  st.heartbeat_counter = 0xDEADBEEFu;
  st.command_seq_ack = 65535;
  st.time_s = 12345.678901234567;
  st.command_time_s = 12345.5;
  st.axes = {{359.999999999, -100.25, true}, {0.5, 1e-9, false}};
  StatusExtra ex;
  ex.command_result = CommandResult::kOutOfLimits;
  ex.client_heartbeat = 42;
  ex.target[0] = -100;
  std::array<std::uint16_t, kStatusCount> r{};
  EncodeStatus(st, ex, r);
  EXPECT_EQ(r[kStSettledBits], 0b01);
  StatusExtra ex2;
  const TableStatus d = DecodeStatus(r, 2, &ex2);
  EXPECT_EQ(d.mode, st.mode);
  EXPECT_EQ(d.fault, st.fault);
  EXPECT_EQ(d.fault_text, st.fault_text);
  EXPECT_EQ(d.heartbeat_counter, st.heartbeat_counter);
  EXPECT_EQ(d.command_seq_ack, st.command_seq_ack);
  EXPECT_EQ(d.time_s, st.time_s);
  EXPECT_EQ(d.command_time_s, st.command_time_s);
  EXPECT_EQ(d.command_started_s(), 12345.5);
  st.command_time_s = 0;  // a controller that does not report it: the status time stands in
  EXPECT_EQ(st.command_started_s(), st.time_s);
  ASSERT_EQ(d.axes.size(), 2u);
  EXPECT_EQ(d.axes[0].angle_deg, st.axes[0].angle_deg);
  EXPECT_EQ(d.axes[1].rate_dps, st.axes[1].rate_dps);
  EXPECT_TRUE(d.axes[0].settled);
  EXPECT_FALSE(d.axes[1].settled);
  EXPECT_FALSE(d.all_settled());
  EXPECT_EQ(ex2.command_result, CommandResult::kOutOfLimits);
  EXPECT_EQ(ex2.client_heartbeat, 42);
  EXPECT_EQ(ex2.target[0], -100);
}

TEST(RegisterCodecTest, CommandRoundTrip) {
  CommandBlock c{CommandCode::kSine, 1, 12.5, 0.25, -0.0, 7};
  std::array<std::uint16_t, kCommandCount> r{};
  EncodeCommand(c, r);
  EXPECT_EQ(r[kCmdCode], 3);
  EXPECT_EQ(r[kCmdSeq], 7);
  const CommandBlock d = DecodeCommand(r);
  EXPECT_EQ(d.code, c.code);
  EXPECT_EQ(d.axis, 1);
  EXPECT_EQ(d.p1, 12.5);
  EXPECT_EQ(d.p2, 0.25);
  EXPECT_TRUE(std::signbit(d.p3));
  EXPECT_EQ(d.seq, 7);
}

// Version 2 adds to version 1: a client still reads a version-1 table (without a lease).
TEST(RegisterCodecTest, VersionOneTablesStillDecode) {
  std::array<std::uint16_t, kIdentityCount> id{};
  std::array<std::uint16_t, kLimitsCount> lim{};
  EncodeCapabilities(ThreeAxisTable(), id, lim);
  EXPECT_EQ(id[kInMapVersion], 2);
  Result<Capabilities> caps = DecodeCapabilities(id, lim);
  ASSERT_TRUE(caps.ok()) << caps.status();
  EXPECT_EQ(caps->map_version, 2);
  id[kInMapVersion] = 1;
  caps = DecodeCapabilities(id, lim);
  ASSERT_TRUE(caps.ok()) << caps.status();
  EXPECT_EQ(caps->map_version, 1);
  id[kInMapVersion] = 0;
  EXPECT_EQ(DecodeCapabilities(id, lim).status().code(), StatusCode::kFailedPrecondition);
}

// docs/modbus-register-map.md §1 (u64), §4 (232–237), §5.1 (25–32).
TEST(RegisterCodecTest, OwnerLeaseRegistersAreBigEndian) {
  std::array<std::uint16_t, 4> u{};
  PutU64(0x0123456789ABCDEFull, u);
  EXPECT_EQ(u, (std::array<std::uint16_t, 4>{0x0123, 0x4567, 0x89AB, 0xCDEF}));
  EXPECT_EQ(GetU64(u), 0x0123456789ABCDEFull);

  std::array<std::uint16_t, kLeaseCount> lease{};
  EncodeLease({0xFEDCBA9876543210ull, 7, LeaseCommand::kRenew, 3.0}, lease);
  EXPECT_EQ(lease, (std::array<std::uint16_t, kLeaseCount>{0xFEDC, 0xBA98, 0x7654, 0x3210, 7, 3,
                                                           0x4040, 0x0000}));
  const LeaseBlock d = DecodeLease(lease);
  EXPECT_EQ(d.owner_id, 0xFEDCBA9876543210ull);
  EXPECT_EQ(d.heartbeat, 7);
  EXPECT_EQ(d.command, LeaseCommand::kRenew);
  EXPECT_EQ(d.lease_s, 3.0);

  std::array<std::uint16_t, kOwnedCommandCount> owned{};
  EncodeOwnedCommand({CommandCode::kStop, 0, 0, 0, 0, 9}, 0xABCD, owned);
  EXPECT_EQ(owned[kCmdSeq], 9);
  EXPECT_EQ(owned[kHoldOwnerId - kHoldCommandBase + 3], 0xABCD);
  EXPECT_EQ(kHoldCommandBase + kOwnedCommandCount, kHoldLeaseBase + kLeaseHeartbeat);

  TableStatus st;
  st.owner_id = 0xFEDCBA9876543210ull;
  st.lease_left_s = 2.5;
  std::array<std::uint16_t, kStatusCount> r{};
  EncodeStatus(st, {}, r);
  EXPECT_EQ(kInStatusBase + kStOwnerId, 232);
  EXPECT_EQ(r[kStOwnerId], 0xFEDC);
  EXPECT_EQ(kInStatusBase + kStLeaseLeft, 236);
  const TableStatus back = DecodeStatus(r, 1);
  EXPECT_EQ(back.owner_id, st.owner_id);
  EXPECT_EQ(back.lease_left_s, 2.5);
  EXPECT_EQ(FormatOwnerId(0xC0FFEE), "0x0000000000c0ffee");
  EXPECT_EQ(CommandResultName(CommandResult::kNotOwner), "not_owner");
}

TEST(RegisterCodecTest, StatusFitsOneReadRequest) {
  // Modbus limits one read to 125 registers; the status and the limits are one read each.
  static_assert(kStatusCount <= 125);
  static_assert(kLimitsCount <= 125);
  static_assert(kIdentityCount <= 125);
  // The command block is one write-multiple request (limit 123 registers).
  static_assert(kCommandCount <= 123);
  static_assert(kOwnedCommandCount <= 123 && kLeaseCount <= 123);
  EXPECT_EQ(kInStatusBase + kStatusCount, 288);
}

}  // namespace
}  // namespace gyrocal::hardware::regmap
