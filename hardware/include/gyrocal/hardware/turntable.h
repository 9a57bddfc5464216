// Turntable: what the server needs from a rate table, a multi-axis position table, an
// angular vibration exciter or an angular shock table (docs/modbus-register-map.md).
//
// Angles in degrees, rates in deg/s, angular accelerations in deg/s², frequencies in Hz,
// durations in seconds, all about the table's own axes (axis 0 = the innermost axis that
// carries the DUT; a single-axis table has only axis 0). Positive = right-handed about the
// axis direction documented for the table.
//
// Every command is checked against the table's Capabilities before anything is sent: a
// command outside the limits returns INVALID_ARGUMENT (or OUT_OF_RANGE for a value beyond a
// limit) and the table is not touched. A command the table refuses returns
// FAILED_PRECONDITION with the table's reason. A lost connection returns UNAVAILABLE.
//
// Safety contract (docs/modbus-register-map.md §Safety): an implementation keeps the
// controller's heartbeat alive while it is connected and commands Stop() when it is
// destroyed; the controller stops the table by itself when the heartbeat stalls for more
// than 1 s.
//
// Thread-safety: implementations are safe to call from several threads (commands are
// serialized); status reads may run concurrently with commands.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::hardware {

// What the table is doing. Stored and sent as these numbers (register map): never
// renumber.
enum class TableMode : std::uint16_t {
  kIdle = 0,           // servo on, holding still (after Stop or power-up)
  kPosition = 1,       // moving to / holding an angle
  kRate = 2,           // ramping to / holding a rate
  kSine = 3,           // sinusoidal angle about an axis
  kShock = 4,          // firing a half-sine acceleration pulse (then holds the end rate or brakes)
  kStopping = 5,       // decelerating to rest after Stop
  kEmergencyStop = 6,  // brake applied, drive disabled; needs ResetFault
  kFault = 7,          // stopped by a fault (fault_code says which); needs ResetFault
};
std::string_view TableModeName(TableMode mode);
// The modes in which no motion is commanded: idle, fault and emergency stop (a faulted
// table brakes to rest and holds there). The state a job leaves its table in.
bool IsRestMode(TableMode mode);

// Why the controller stopped the table. Register-map numbers: never renumber.
enum class FaultCode : std::uint16_t {
  kNone = 0,
  kHeartbeatLost = 1,       // no heartbeat change for more than 1 s while not idle
  kOverSpeed = 2,           // measured rate beyond the limit
  kPositionLimit = 3,       // angle beyond a limit of a non-continuous axis
  kFollowingError = 4,      // servo could not track the command
  kDriveFault = 5,          // amplifier / drive reported a fault
  kEmergencyStopInput = 6,  // emergency stop commanded or the hardware input is open
  kEncoderError = 7,        // reference encoder signal lost or implausible
  kInternal = 8,            // controller error (fault_text has details)
};
std::string_view FaultCodeName(FaultCode code);

// Modes a table supports, as bits (register map `mode_support`).
enum ModeBit : std::uint16_t {
  kSupportsPosition = 1u << 0,
  kSupportsRate = 1u << 1,
  kSupportsSine = 1u << 2,
  kSupportsShock = 1u << 3,
};

struct AxisLimits {
  double max_rate_dps = 0;    // |rate| limit in every mode
  double max_accel_dps2 = 0;  // |angular acceleration| limit of position/rate moves
  bool continuous = true;     // unlimited rotation (slip rings); else [min, max] angle
  double min_angle_deg = 0;   // used when !continuous
  double max_angle_deg = 0;   // used when !continuous
  double sine_min_hz = 0;     // sine mode frequency range (0, 0: no sine on this axis)
  double sine_max_hz = 0;
  double sine_max_amplitude_deg = 0;  // angle amplitude limit; rate/accel limits apply too
  double shock_max_peak_dps2 = 0;     // half-sine peak acceleration (0: no shock)
  double shock_min_width_s = 0;       // half-sine base duration range
  double shock_max_width_s = 0;
};

struct Capabilities {
  std::string vendor;
  std::string model;
  std::string serial;
  std::string firmware;
  std::uint16_t mode_support = 0;      // ModeBit set
  bool has_quadrature_output = false;  // raw encoder quadrature on the acquisition stream
  std::vector<AxisLimits> axes;        // size = number of axes (1..3)
  // The register map version the table serves (docs/modbus-register-map.md §2); 2 and up
  // have the owner lease. 0: not read from a table (a Capabilities built in code).
  std::uint16_t map_version = 0;

  bool Supports(ModeBit bit) const { return (mode_support & bit) != 0; }
};

struct AxisStatus {
  double angle_deg = 0;  // measured, wrapped to [0, 360) on a continuous axis
  double rate_dps = 0;   // measured
  bool settled = false;  // at the commanded angle / rate within the table's band
};

struct TableStatus {
  TableMode mode = TableMode::kIdle;
  FaultCode fault = FaultCode::kNone;
  std::string fault_text;               // empty without a fault
  std::uint32_t heartbeat_counter = 0;  // controller's own counter, +1 per control cycle
  std::uint32_t command_seq_ack = 0;    // sequence number of the last command executed
  double time_s = 0;                    // station clock at this status (simulated time in the sim)
  // Station clock when the command `command_seq_ack` was accepted (its motion starts
  // there); 0 before the first command or from a controller that does not report it.
  double command_time_s = 0;
  // When the last command took effect: command_time_s when reported, else time_s (the
  // status read after a command may come when its motion has already started).
  double command_started_s() const { return command_time_s > 0 ? command_time_s : time_s; }
  std::vector<AxisStatus> axes;
  // The owner lease (docs/modbus-register-map.md §9): the id of the client holding the
  // table's live lease, 0 when nobody holds it (and always 0 from a version-1 table), and
  // the time left until it lapses unless renewed, s (0 without a lease).
  std::uint64_t owner_id = 0;
  double lease_left_s = 0;

  bool all_settled() const;
};

// An owner id as messages print it: "0x" and 16 hex digits.
std::string FormatOwnerId(std::uint64_t owner_id);
// "owned by 0x… (lease S s left)": who holds a table's owner lease, from its status, for
// messages (the register map §9).
std::string OwnerText(std::uint64_t owner_id, double lease_left_s);

// Commands. Each names its axis; values are checked against Capabilities::axes[axis].
struct MoveToCommand {
  int axis = 0;
  double angle_deg = 0;     // target; on a continuous axis any value (taken modulo 360)
  double max_rate_dps = 0;  // 0: the axis limit
  double accel_dps2 = 0;    // 0: the axis limit
};
struct HoldRateCommand {
  int axis = 0;
  double rate_dps = 0;    // signed
  double accel_dps2 = 0;  // ramp; 0: the axis limit
};
struct SineCommand {
  int axis = 0;
  double frequency_hz = 0;
  double amplitude_deg = 0;  // angle amplitude; peak rate 2πf·A and acceleration (2πf)²·A
                             // must be within the axis limits too
};
struct ShockCommand {
  int axis = 0;
  double peak_accel_dps2 = 0;  // signed peak of the half-sine acceleration
  double width_s = 0;          // base duration T of the half-sine
};

class Turntable {
 public:
  virtual ~Turntable() = default;

  // Identity and limits (read once at connect; cached by implementations).
  virtual Result<Capabilities> GetCapabilities() = 0;
  virtual Result<TableStatus> ReadStatus() = 0;

  virtual Status MoveTo(const MoveToCommand& cmd) = 0;
  virtual Status HoldRate(const HoldRateCommand& cmd) = 0;
  virtual Status Sine(const SineCommand& cmd) = 0;
  virtual Status Shock(const ShockCommand& cmd) = 0;
  // Decelerate every axis to rest within the acceleration limits.
  virtual Status Stop() = 0;
  // Brake now and disable the drive; the table stays in kEmergencyStop until ResetFault.
  virtual Status EmergencyStop() = 0;
  // Clear a fault or emergency stop (back to kIdle) once its cause is gone.
  virtual Status ResetFault() = 0;
};

// The checks every implementation applies before sending (pure; shared by the client and
// the simulated controller so both refuse the same commands with the same message).
// INVALID_ARGUMENT: unsupported mode, no such axis, a non-finite value or a negative
// magnitude. OUT_OF_RANGE: a value beyond a limit (docs/modbus-register-map.md §5.2).
Status CheckCommand(const Capabilities& caps, const MoveToCommand& cmd);
Status CheckCommand(const Capabilities& caps, const HoldRateCommand& cmd);
Status CheckCommand(const Capabilities& caps, const SineCommand& cmd);
Status CheckCommand(const Capabilities& caps, const ShockCommand& cmd);

}  // namespace gyrocal::hardware
