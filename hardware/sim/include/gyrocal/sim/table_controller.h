// TableController: the simulated turntable controller — servo physics plus the register
// map behaviour of docs/modbus-register-map.md (command checks, heartbeat watchdog, faults,
// the owner lease).
// The Modbus TCP station server calls it under its lock; tests drive it directly.
//
// Time. Physics runs on the station's simulated clock (Advance(dt_s)); the heartbeat
// watchdog and the owner lease run on wall-clock time passed in by the caller (a stalled link is a
// real-time event: at --speed 100 a 100 ms heartbeat period is 10 simulated seconds). Nothing here
// reads a clock.
//
// Motion model per axis. A reference trajectory θ_r(t) is built from exact segments
// (constant-acceleration ramps with the axis limits, half-sine pulses, a sine with a
// raised-cosine amplitude ramp); the table follows it with a second-order servo
//   ë = −ω_s² e − 2ζ_s ω_s ė + d(θ),   e = θ − θ_r,
// with acceleration feed-forward, ω_s = 2π·servo_bandwidth_hz, and d(θ) a cogging
// disturbance cogging_accel_dps2·sin(cogging_per_rev·θ) that produces the rate ripple of a
// real table. Integrated with semi-implicit Euler at the caller's step (≤ 1 ms advised).
//
// Thread-safety: none; one owner (the station server serializes access).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/modbus_registers.h"
#include "gyrocal/hardware/turntable.h"

namespace gyrocal::sim {

struct TableControllerConfig {
  hardware::Capabilities capabilities;  // identity and limits served in the register map
  double servo_bandwidth_hz = 30;       // ω_s/2π of the tracking loop
  double servo_damping = 0.8;           // ζ_s
  double cogging_accel_dps2 = 0.2;      // disturbance amplitude (0: ideal table)
  double cogging_per_rev = 24;          // disturbance cycles per revolution
  double position_band_deg = 1e-3;      // settled: |θ − target| within this ...
  double rate_band_dps = 1e-3;          // ... and |θ̇ − target rate| within this (+ relative)
  double rate_band_relative = 1e-5;     // rate band adds this fraction of |target rate|
  double settle_time_s = 0.5;           // ... for at least this long
  double sine_ramp_cycles = 2;          // sine amplitude ramp length, cycles (min 0.5 s)
  double shock_plateau_s = 0.2;         // after a half-sine pulse: hold the end rate, then brake
  double heartbeat_timeout_s = 1.0;     // wall time without a heartbeat change → stop + fault

  Status Validate() const;
};

// Exact reference (commanded) motion and the simulated actual motion of one axis.
struct AxisState {
  double angle_deg = 0;   // actual, unwrapped
  double rate_dps = 0;    // actual
  double accel_dps2 = 0;  // actual
  double ref_angle_deg = 0;
  double ref_rate_dps = 0;
  double ref_accel_dps2 = 0;
};

class TableController {
 public:
  explicit TableController(TableControllerConfig config);

  const hardware::Capabilities& capabilities() const { return config_.capabilities; }
  const TableControllerConfig& config() const { return config_; }

  // ---- registers (docs/modbus-register-map.md) ----
  // Fills `out` with input registers [addr, addr + out.size()). OUT_OF_RANGE for an address
  // outside the map (the server answers exception 02).
  Status ReadInputRegisters(int addr, std::span<std::uint16_t> out) const;
  Status ReadHoldingRegisters(int addr, std::span<std::uint16_t> out) const;
  // Applies a write of holding registers. OUT_OF_RANGE: address outside the map (exception
  // 02); INVALID_ARGUMENT / FAILED_PRECONDITION: a refused command block (exception 03,
  // command_result set), a refused lease block, a heartbeat or a request of the wrong shape
  // while a lease is live (exception 03). A write covering the command block's `seq`
  // register with a new value executes the block; one covering the lease command executes
  // the lease block. The request's owner is the owner id it writes (registers 25–28, all
  // four), else none (docs/modbus-register-map.md §9); a request refused for its owner is
  // not stored. `wall_time_s` timestamps heartbeat changes and times the lease.
  Status WriteHoldingRegisters(int addr, std::span<const std::uint16_t> values, double wall_time_s);

  // ---- commands (what the command block executes; also for direct use in tests) ----
  // `owner`: the owner id the block was sent under (0: none). While a lease is live only its
  // owner's blocks (and anyone's emergency stop) execute; a block under an owner id needs
  // that owner's live lease. Otherwise FAILED_PRECONDITION, command_result not_owner.
  Status Execute(const hardware::regmap::CommandBlock& block, double wall_time_s,
                 std::uint64_t owner = 0);

  // ---- the owner lease (docs/modbus-register-map.md §9) ----
  // Applies a lease block: claim (a free lease starts a new epoch: command_seq_ack and
  // command_time_s restart at 0 and a moving table stops), renew, release (a moving table
  // stops). A claim or renew counts as a heartbeat and extends the lease when it starts an
  // epoch or its heartbeat differs from the last accepted one. FAILED_PRECONDITION: another
  // owner holds the lease, or a renew without the sender's live lease; INVALID_ARGUMENT:
  // owner id 0, a lease time outside [kMinLeaseS, kMaxLeaseS], an unknown lease command.
  Status Lease(const hardware::regmap::LeaseBlock& block, double wall_time_s);
  // The holder of the live lease (0: none) and its time left at the last wall time seen.
  std::uint64_t owner_id() const { return owner_id_; }
  double lease_left_s() const;

  // ---- time ----
  // Advances the simulated clock and the physics by dt_s (> 0).
  void Advance(double dt_s);
  // Lapses an owner lease whose time has passed (a table in motion then stops with fault
  // heartbeat_lost), then stops the table with fault heartbeat_lost when the heartbeat has
  // not changed for more than heartbeat_timeout_s of wall time while the table is not idle.
  void CheckWatchdog(double wall_time_s);
  // The last client went away: stop (not a fault).
  void OnAllClientsDisconnected();
  // Fault injection (simulator admin): stop and enter kFault with this code.
  void InjectFault(hardware::FaultCode code, std::string text);

  double time_s() const { return time_s_; }
  hardware::TableStatus GetStatus() const;
  const AxisState& axis(int k) const { return axes_[static_cast<std::size_t>(k)].state; }
  hardware::TableMode mode() const { return mode_; }

 private:
  // One exact piece of reference motion, from the axis state at its start.
  struct Segment {
    enum Kind { kConstAccel, kHalfSine, kSine } kind = kConstAccel;
    double duration_s = 0;  // infinity: open-ended (constant rate, sine)
    double accel_dps2 = 0;  // kConstAccel
    double peak_dps2 = 0;   // kHalfSine
    double width_s = 0;     // kHalfSine
    double amplitude_deg = 0, omega_rps = 0, ramp_s = 0;  // kSine
    double center_deg = 0;                                // kSine
  };
  struct Axis {
    AxisState state;
    std::vector<Segment> plan;             // front = current
    double seg_t_s = 0;                    // time into the current segment
    double seg_angle0 = 0, seg_rate0 = 0;  // reference state at the segment's start
    double target = 0;                     // commanded angle (position) or rate (rate), for status
    bool has_target_angle = false;
    bool has_target_rate = false;
    double settled_for_s = 0;
    bool settled = false;
  };

  // Replaces an axis's plan; a moving axis first brakes to rest (at the axis acceleration
  // limit) and `plan` starts from there.
  void Plan(int axis, std::vector<Segment> plan);
  // Angle at which the axis comes to rest when braking now at the axis limit.
  double RestAngle(int axis) const;
  void StopAll(hardware::TableMode then_mode);
  // Modes 1–4 enter stopping (no fault); stopping, idle, fault and emergency stop stay.
  void StopIfMoving();
  // Keeps the latest wall time (lease_left_s) and lapses the lease when its time has passed.
  void Tick(double wall_time_s);
  bool LeaseLive() const { return owner_id_ != 0; }
  // Whether a block with this code, sent under `owner`, may run now (see Execute); `why` says
  // why not.
  bool Authorised(std::uint64_t owner, hardware::regmap::CommandCode code, std::string* why) const;
  void AdvanceReference(Axis& a, double dt_s);
  void UpdateSettled(Axis& a, double dt_s);
  hardware::regmap::CommandResult Check(const hardware::regmap::CommandBlock& b,
                                        std::uint64_t owner, std::string* why) const;

  TableControllerConfig config_;
  std::vector<Axis> axes_;
  hardware::TableMode mode_ = hardware::TableMode::kIdle;
  hardware::TableMode after_stop_mode_ = hardware::TableMode::kIdle;
  hardware::FaultCode fault_ = hardware::FaultCode::kNone;
  std::string fault_text_;
  double time_s_ = 0;
  std::uint32_t heartbeat_counter_ = 0;
  std::uint16_t command_seq_ack_ = 0;
  double command_time_s_ = 0;  // time_s_ when command_seq_ack_ was accepted
  hardware::regmap::CommandResult command_result_ = hardware::regmap::CommandResult::kOk;
  bool stopping_ = false;  // braking to rest; then mode_ kStopping → kIdle
  std::array<std::uint16_t, hardware::regmap::kHoldingCount> holding_{};
  double last_heartbeat_wall_s_ = 0;
  bool watchdog_armed_ = false;
  std::uint64_t owner_id_ = 0;  // holder of the live lease; 0: none
  double lease_expiry_wall_s_ = 0;
  double wall_now_s_ = 0;  // the latest wall time passed in
};

}  // namespace gyrocal::sim
