// The turntable register map (docs/modbus-register-map.md is the contract; this header is
// its one implementation, shared by ModbusTurntable and the simulated controller).
//
// Addresses are 0-based protocol addresses (the "4xxxx/3xxxx" numbering of some tools is
// address + 40001 / 30001). Word order: every multi-register value is big-endian — most
// significant register first, and the high byte first inside each register ("ABCD" for
// float32). We encode floats ourselves: libmodbus 3.1.6's modbus_set_float_* swap the bytes
// inside each register (Debian 12's libmodbus, checked in modbus_registers_test.cc).
//
// Pure functions on register arrays; thread-compatible.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/turntable.h"

namespace gyrocal::hardware::regmap {

inline constexpr std::uint16_t kMagic = 0x4743;       // "GC"
inline constexpr std::uint16_t kMapVersion = 2;       // what this code serves and speaks
inline constexpr std::uint16_t kMinMapVersion = 1;    // the oldest map a client still drives
inline constexpr std::uint16_t kLeaseMapVersion = 2;  // the first map with the owner lease
inline constexpr int kMaxAxes = 3;

// ---- input registers (function code 04, read-only) ----
inline constexpr int kInMagic = 0;
inline constexpr int kInMapVersion = 1;
inline constexpr int kInAxisCount = 2;
inline constexpr int kInModeSupport = 3;
inline constexpr int kInOutputs = 4;    // bit 0: raw quadrature on the acquisition stream
inline constexpr int kInVendor = 8;     // string, 16 registers (32 characters)
inline constexpr int kInModel = 24;     // string, 16 registers
inline constexpr int kInSerial = 40;    // string, 16 registers
inline constexpr int kInFirmware = 56;  // string, 8 registers (16 characters)
inline constexpr int kIdentityCount = 64;

inline constexpr int kInLimitsBase = 100;  // + 32·axis
inline constexpr int kLimitsStride = 32;
inline constexpr int kLimMaxRate = 0;                          // f32 deg/s
inline constexpr int kLimMaxAccel = 2;                         // f32 deg/s²
inline constexpr int kLimContinuous = 4;                       // u16 0/1
inline constexpr int kLimMinAngle = 6;                         // f32 deg
inline constexpr int kLimMaxAngle = 8;                         // f32 deg
inline constexpr int kLimSineMinHz = 10;                       // f32 Hz
inline constexpr int kLimSineMaxHz = 12;                       // f32 Hz
inline constexpr int kLimSineMaxAmpl = 14;                     // f32 deg
inline constexpr int kLimShockMaxPeak = 16;                    // f32 deg/s²
inline constexpr int kLimShockMinWidth = 18;                   // f32 s
inline constexpr int kLimShockMaxWidth = 20;                   // f32 s
inline constexpr int kLimitsCount = kLimitsStride * kMaxAxes;  // 96: one read for all axes

inline constexpr int kInStatusBase = 200;
inline constexpr int kStMode = 0;             // u16 TableMode
inline constexpr int kStFault = 1;            // u16 FaultCode
inline constexpr int kStSettledBits = 2;      // u16, bit k = axis k settled
inline constexpr int kStCommandResult = 3;    // u16 CommandResult of the last command block
inline constexpr int kStHeartbeat = 4;        // u32 controller heartbeat counter
inline constexpr int kStCommandSeqAck = 6;    // u16 sequence of the last executed command
inline constexpr int kStClientHeartbeat = 7;  // u16 last client heartbeat value seen
inline constexpr int kStTime = 8;             // f64 station time, s
inline constexpr int kStFaultText = 12;       // string, 16 registers
inline constexpr int kStCommandTime = 28;     // f64 station time the last command was accepted
inline constexpr int kStOwnerId = 32;         // u64 holder of the live lease, 0: none (v2)
inline constexpr int kStLeaseLeft = 36;       // f32 s until the lease lapses, 0: none (v2)
inline constexpr int kStAxisBase = 40;        // + 16·axis, relative to kInStatusBase
inline constexpr int kStAxisStride = 16;
inline constexpr int kAxAngle = 0;     // f64 deg, [0, 360) on a continuous axis
inline constexpr int kAxRate = 4;      // f64 deg/s
inline constexpr int kAxTarget = 8;    // f64 commanded angle (deg) or rate (deg/s)
inline constexpr int kAxSettled = 12;  // u16 0/1
inline constexpr int kStatusCount = kStAxisBase + kStAxisStride * kMaxAxes;  // 88

// ---- holding registers (function codes 03 read, 06/16 write) ----
inline constexpr int kHoldHeartbeat = 0;     // u16, written by the client every period
inline constexpr int kHoldCommandBase = 10;  // the command block, written in one FC16 request
inline constexpr int kCmdCode = 0;           // u16 CommandCode
inline constexpr int kCmdAxis = 1;           // u16
inline constexpr int kCmdP1 = 2;             // f64
inline constexpr int kCmdP2 = 6;             // f64
inline constexpr int kCmdP3 = 10;            // f64
inline constexpr int kCmdSeq = 14;           // u16: a new value executes the block
inline constexpr int kCommandCount = 15;
// Version 2: the owner id follows the command block, so that one FC16 request of 19
// registers (10–28) carries a block and the owner it is sent under; the lease block is the
// owner id plus 29–32, one FC16 request of 8 registers (25–32).
inline constexpr int kHoldOwnerId = 25;  // u64: the owner id of the request that writes it
inline constexpr int kOwnedCommandCount = kCommandCount + 4;  // 10–28
inline constexpr int kHoldLeaseBase = kHoldOwnerId;           // the lease block
inline constexpr int kLeaseOwnerId = 0;                       // u64
inline constexpr int kLeaseHeartbeat = 4;                     // u16: changed at every request
inline constexpr int kLeaseCommand = 5;                       // u16 LeaseCommand
inline constexpr int kLeaseSeconds = 6;                       // f32 s
inline constexpr int kLeaseCount = 8;
inline constexpr int kHoldingCount = kHoldLeaseBase + kLeaseCount;  // 33
// The lease times a controller accepts, s (docs/modbus-register-map.md §9).
inline constexpr double kMinLeaseS = 0.1;
inline constexpr double kMaxLeaseS = 3600;

// Numbers on the wire: never renumber.
enum class CommandCode : std::uint16_t {
  kNone = 0,
  kMoveTo = 1,    // p1 angle_deg, p2 max_rate_dps (0: limit), p3 accel_dps2 (0: limit)
  kHoldRate = 2,  // p1 rate_dps, p2 accel_dps2 (0: limit)
  kSine = 3,      // p1 frequency_hz, p2 amplitude_deg
  kShock = 4,     // p1 peak_accel_dps2, p2 width_s
  kStop = 5,
  kEmergencyStop = 6,
  kResetFault = 7,
};

// Why the controller refused the last command block (input register kStCommandResult).
enum class CommandResult : std::uint16_t {
  kOk = 0,
  kUnknownCommand = 1,
  kBadAxis = 2,
  kOutOfLimits = 3,    // a value beyond the table's limits (also answered with exception 03)
  kNotAllowedNow = 4,  // e.g. a motion command while in fault or emergency stop
  kUnsupportedMode = 5,
  kInvalidValue = 6,  // non-finite or negative magnitude
  kNotOwner = 7,      // another owner holds the lease, or the sender's lease is not live (v2)
};
std::string_view CommandResultName(CommandResult r);

// The lease block's command (holding register kHoldLeaseBase + kLeaseCommand). Numbers on
// the wire: never renumber.
enum class LeaseCommand : std::uint16_t {
  kNone = 0,
  kClaim = 1,    // take a free lease (a new epoch) or renew the sender's own
  kRelease = 2,  // give the sender's lease up
  kRenew = 3,    // the owner's heartbeat: renew the sender's live lease, refused otherwise
};

// ---- value codecs (big-endian registers) ----
void PutU32(std::uint32_t v, std::span<std::uint16_t, 2> r);
std::uint32_t GetU32(std::span<const std::uint16_t, 2> r);
void PutU64(std::uint64_t v, std::span<std::uint16_t, 4> r);
std::uint64_t GetU64(std::span<const std::uint16_t, 4> r);
void PutF32(float v, std::span<std::uint16_t, 2> r);
float GetF32(std::span<const std::uint16_t, 2> r);
void PutF64(double v, std::span<std::uint16_t, 4> r);
double GetF64(std::span<const std::uint16_t, 4> r);
// ASCII, two characters per register (first in the high byte), NUL-padded; longer text is
// truncated to 2·r.size() characters.
void PutString(std::string_view s, std::span<std::uint16_t> r);
std::string GetString(std::span<const std::uint16_t> r);

// ---- block codecs ----
// identity: kIdentityCount registers from kInMagic; limits: kLimitsCount from kInLimitsBase.
void EncodeCapabilities(const Capabilities& caps, std::span<std::uint16_t, kIdentityCount> identity,
                        std::span<std::uint16_t, kLimitsCount> limits);
// INVALID_ARGUMENT / FAILED_PRECONDITION when the magic, version (kMinMapVersion to
// kMapVersion: every version adds to the one before) or axis count is wrong.
Result<Capabilities> DecodeCapabilities(std::span<const std::uint16_t, kIdentityCount> identity,
                                        std::span<const std::uint16_t, kLimitsCount> limits);

struct StatusExtra {  // status fields that TableStatus does not carry
  CommandResult command_result = CommandResult::kOk;
  std::uint16_t client_heartbeat = 0;
  double target[kMaxAxes] = {0, 0, 0};
};
void EncodeStatus(const TableStatus& st, const StatusExtra& extra,
                  std::span<std::uint16_t, kStatusCount> r);
// `axes` = the table's axis count (from the capabilities).
TableStatus DecodeStatus(std::span<const std::uint16_t, kStatusCount> r, int axes,
                         StatusExtra* extra = nullptr);

struct CommandBlock {
  CommandCode code = CommandCode::kNone;
  std::uint16_t axis = 0;
  double p1 = 0, p2 = 0, p3 = 0;
  std::uint16_t seq = 0;
};
void EncodeCommand(const CommandBlock& c, std::span<std::uint16_t, kCommandCount> r);
CommandBlock DecodeCommand(std::span<const std::uint16_t, kCommandCount> r);
// The block followed by the owner id it is sent under (holding registers 10–28).
void EncodeOwnedCommand(const CommandBlock& c, std::uint64_t owner_id,
                        std::span<std::uint16_t, kOwnedCommandCount> r);

struct LeaseBlock {
  std::uint64_t owner_id = 0;
  std::uint16_t heartbeat = 0;
  LeaseCommand command = LeaseCommand::kNone;
  double lease_s = 0;  // sent as f32
};
void EncodeLease(const LeaseBlock& b, std::span<std::uint16_t, kLeaseCount> r);
LeaseBlock DecodeLease(std::span<const std::uint16_t, kLeaseCount> r);

}  // namespace gyrocal::hardware::regmap
