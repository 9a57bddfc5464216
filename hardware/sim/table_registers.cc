// TableController: command execution and the register map (docs/modbus-register-map.md).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "gyrocal/sim/table_controller.h"

namespace gyrocal::sim {

namespace rm = hardware::regmap;
using hardware::FaultCode;
using hardware::TableMode;
using rm::CommandBlock;
using rm::CommandCode;
using rm::CommandResult;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

CommandResult FromCheck(const gyrocal::Status& s) {
  if (s.ok()) return CommandResult::kOk;
  return s.code() == StatusCode::kOutOfRange ? CommandResult::kOutOfLimits
                                             : CommandResult::kInvalidValue;
}

}  // namespace

bool TableController::Authorised(std::uint64_t owner, CommandCode code, std::string* why) const {
  // Anyone may stop a table in an emergency; its sequence stays the owner's (Execute).
  if (code == CommandCode::kEmergencyStop) return true;
  if (LeaseLive() && owner != owner_id_) {
    *why = fmt::format("owned by {}", hardware::FormatOwnerId(owner_id_));
    return false;
  }
  if (!LeaseLive() && owner != 0) {
    *why = fmt::format("{} holds no live lease", hardware::FormatOwnerId(owner));
    return false;
  }
  return true;
}

double TableController::lease_left_s() const {
  return LeaseLive() ? std::max(0.0, lease_expiry_wall_s_ - wall_now_s_) : 0.0;
}

gyrocal::Status TableController::Lease(const rm::LeaseBlock& b, double wall_time_s) {
  Tick(wall_time_s);
  if (b.owner_id == 0) return InvalidArgumentError("lease: owner id 0 names nobody");
  const bool mine = LeaseLive() && owner_id_ == b.owner_id;
  const std::string owner = hardware::FormatOwnerId(owner_id_);
  bool counts = false;  // a heartbeat of the owner: feeds the watchdog, extends the lease
  switch (b.command) {
    case rm::LeaseCommand::kClaim:
    case rm::LeaseCommand::kRenew:
      if (!(b.lease_s >= rm::kMinLeaseS && b.lease_s <= rm::kMaxLeaseS)) {
        return InvalidArgumentError(fmt::format("lease: {} s is outside [{}, {}] s", b.lease_s,
                                                rm::kMinLeaseS, rm::kMaxLeaseS));
      }
      if (LeaseLive() && !mine) return FailedPreconditionError("lease: owned by " + owner);
      if (!LeaseLive() && b.command == rm::LeaseCommand::kRenew) {
        return FailedPreconditionError("lease: renew without a live lease");
      }
      if (!LeaseLive()) {  // a new epoch: the owner's sequence starts afresh, at rest
        owner_id_ = b.owner_id;
        command_seq_ack_ = 0;
        command_time_s_ = 0;
        StopIfMoving();
        counts = true;
      } else {
        counts = b.heartbeat != holding_[rm::kHoldLeaseBase + rm::kLeaseHeartbeat];
      }
      if (counts) {
        lease_expiry_wall_s_ = wall_now_s_ + b.lease_s;
        last_heartbeat_wall_s_ = wall_time_s;
      }
      break;
    case rm::LeaseCommand::kRelease:
      if (LeaseLive() && !mine) return FailedPreconditionError("lease: owned by " + owner);
      if (mine) {
        owner_id_ = 0;
        StopIfMoving();
      }
      break;
    default:
      return InvalidArgumentError(
          fmt::format("lease: unknown lease command {}", static_cast<int>(b.command)));
  }
  rm::EncodeLease(b, std::span(holding_).subspan<rm::kHoldLeaseBase, rm::kLeaseCount>());
  return gyrocal::Status();
}

CommandResult TableController::Check(const CommandBlock& b, std::uint64_t owner,
                                     std::string* why) const {
  const hardware::Capabilities& caps = config_.capabilities;
  auto refuse = [&](CommandResult r, std::string text) {
    *why = std::move(text);
    return r;
  };
  const bool motion = b.code == CommandCode::kMoveTo || b.code == CommandCode::kHoldRate ||
                      b.code == CommandCode::kSine || b.code == CommandCode::kShock;
  if (b.code == CommandCode::kNone || static_cast<int>(b.code) > 7) {
    return refuse(CommandResult::kUnknownCommand,
                  fmt::format("unknown command {}", static_cast<int>(b.code)));
  }
  if (!Authorised(owner, b.code, why)) return CommandResult::kNotOwner;
  if (!motion) {
    const bool moving = std::any_of(axes_.begin(), axes_.end(),
                                    [](const Axis& a) { return a.state.ref_rate_dps != 0; });
    if (b.code == CommandCode::kResetFault && moving) {
      return refuse(CommandResult::kNotAllowedNow, "reset_fault: the table is still braking");
    }
    return CommandResult::kOk;
  }
  if (mode_ == TableMode::kFault || mode_ == TableMode::kEmergencyStop) {
    return refuse(CommandResult::kNotAllowedNow,
                  fmt::format("table is in {} ({}); send reset_fault first",
                              hardware::TableModeName(mode_), hardware::FaultCodeName(fault_)));
  }
  const hardware::ModeBit bit = b.code == CommandCode::kMoveTo     ? hardware::kSupportsPosition
                                : b.code == CommandCode::kHoldRate ? hardware::kSupportsRate
                                : b.code == CommandCode::kSine     ? hardware::kSupportsSine
                                                                   : hardware::kSupportsShock;
  if (!caps.Supports(bit)) {
    return refuse(CommandResult::kUnsupportedMode, "the table does not support this mode");
  }
  if (b.axis >= caps.axes.size()) {
    return refuse(CommandResult::kBadAxis, fmt::format("no axis {}", b.axis));
  }
  const int axis = b.axis;
  gyrocal::Status s;
  switch (b.code) {
    case CommandCode::kMoveTo:
      s = hardware::CheckCommand(caps, hardware::MoveToCommand{axis, b.p1, b.p2, b.p3});
      break;
    case CommandCode::kHoldRate:
      s = hardware::CheckCommand(caps, hardware::HoldRateCommand{axis, b.p1, b.p2});
      break;
    case CommandCode::kSine:
      s = hardware::CheckCommand(caps, hardware::SineCommand{axis, b.p1, b.p2});
      break;
    default:
      s = hardware::CheckCommand(caps, hardware::ShockCommand{axis, b.p1, b.p2});
      break;
  }
  if (!s.ok()) *why = s.message();
  return FromCheck(s);
}

gyrocal::Status TableController::Execute(const CommandBlock& b, double wall_time_s,
                                         std::uint64_t owner) {
  Tick(wall_time_s);
  std::string why;
  const CommandResult r = Check(b, owner, &why);
  command_result_ = r;
  if (r != CommandResult::kOk) {
    return r == CommandResult::kOutOfLimits ? OutOfRangeError(why)
           : r == CommandResult::kNotAllowedNow || r == CommandResult::kNotOwner
               ? FailedPreconditionError(why)
               : InvalidArgumentError(why);
  }
  // Another client's emergency stop runs outside the owner's epoch: the owner's sequence
  // (and so its next block) is untouched.
  if (!(LeaseLive() && owner != owner_id_)) {
    command_seq_ack_ = b.seq;
    command_time_s_ = time_s_;
  }
  const int k = b.axis;
  const std::size_t ku = b.axis;
  if (b.code == CommandCode::kMoveTo || b.code == CommandCode::kHoldRate ||
      b.code == CommandCode::kSine || b.code == CommandCode::kShock) {
    if (!watchdog_armed_) last_heartbeat_wall_s_ = wall_time_s;  // grace from the first command
    watchdog_armed_ = true;
  }
  switch (b.code) {
    case CommandCode::kMoveTo: {
      const hardware::AxisLimits& lim = config_.capabilities.axes[ku];
      const double vmax = b.p2 > 0 ? b.p2 : lim.max_rate_dps;
      const double acc = b.p3 > 0 ? b.p3 : lim.max_accel_dps2;
      const double from = RestAngle(k);
      double d = b.p1 - from;
      if (lim.continuous) {  // shortest way to the target modulo 360
        d = std::remainder(d, 360.0);
      }
      std::vector<Segment> plan;
      const double ad = std::abs(d), sgn = d < 0 ? -1.0 : 1.0;
      const double t1 = ad >= vmax * vmax / acc ? vmax / acc : std::sqrt(ad / acc);
      const double cruise = ad >= vmax * vmax / acc ? (ad - vmax * vmax / acc) / vmax : 0;
      // The brake (if moving) at the axis limit comes first (Plan); this profile uses `acc`.
      Segment up, flat, down, hold;
      up.accel_dps2 = sgn * acc;
      up.duration_s = t1;
      flat.duration_s = cruise;
      down.accel_dps2 = -sgn * acc;
      down.duration_s = t1;
      hold.duration_s = kInf;
      if (ad > 0) plan = {up, flat, down};
      plan.push_back(hold);
      // Plan() only inserts its brake before a non-ramp start; brake explicitly here.
      Axis& a = axes_[ku];
      if (a.state.ref_rate_dps != 0) {
        Segment brake;
        brake.accel_dps2 = a.state.ref_rate_dps > 0 ? -lim.max_accel_dps2 : lim.max_accel_dps2;
        brake.duration_s = std::abs(a.state.ref_rate_dps) / lim.max_accel_dps2;
        plan.insert(plan.begin(), brake);
      }
      Plan(k, plan);
      a.target = lim.continuous ? std::fmod(std::fmod(b.p1, 360.0) + 360.0, 360.0) : b.p1;
      a.has_target_angle = true;
      a.has_target_rate = false;
      mode_ = TableMode::kPosition;
      stopping_ = false;
      break;
    }
    case CommandCode::kHoldRate: {
      const hardware::AxisLimits& lim = config_.capabilities.axes[ku];
      const double acc = b.p2 > 0 ? b.p2 : lim.max_accel_dps2;
      Axis& a = axes_[ku];
      const double dv = b.p1 - a.state.ref_rate_dps;
      Segment ramp, hold;
      ramp.accel_dps2 = dv < 0 ? -acc : acc;
      ramp.duration_s = std::abs(dv) / acc;
      hold.duration_s = kInf;
      Plan(k, dv != 0 ? std::vector<Segment>{ramp, hold} : std::vector<Segment>{hold});
      a.target = b.p1;
      a.has_target_rate = true;
      a.has_target_angle = false;
      mode_ = TableMode::kRate;
      stopping_ = false;
      break;
    }
    case CommandCode::kSine: {
      Segment sine;
      sine.kind = Segment::kSine;
      sine.duration_s = kInf;
      sine.amplitude_deg = b.p2;
      sine.omega_rps = 2 * kPi * b.p1;
      sine.ramp_s = std::max(config_.sine_ramp_cycles / b.p1, 0.5);
      sine.center_deg = RestAngle(k);
      Plan(k, {sine});
      axes_[ku].has_target_rate = axes_[ku].has_target_angle = false;
      mode_ = TableMode::kSine;
      stopping_ = false;
      break;
    }
    case CommandCode::kShock: {
      const hardware::AxisLimits& lim = config_.capabilities.axes[ku];
      Segment pulse, plateau, brake, hold;
      pulse.kind = Segment::kHalfSine;
      pulse.peak_dps2 = b.p1;
      pulse.width_s = b.p2;
      pulse.duration_s = b.p2;
      const double v_end = 2 * b.p1 * b.p2 / kPi;
      plateau.duration_s = config_.shock_plateau_s;
      brake.accel_dps2 = v_end > 0 ? -lim.max_accel_dps2 : lim.max_accel_dps2;
      brake.duration_s = std::abs(v_end) / lim.max_accel_dps2;
      hold.duration_s = kInf;
      Plan(k, {pulse, plateau, brake, hold});
      axes_[ku].has_target_rate = axes_[ku].has_target_angle = false;
      mode_ = TableMode::kShock;
      stopping_ = false;
      break;
    }
    case CommandCode::kStop:
      // A stop at idle changes nothing: the table stays idle, so a client making a table safe
      // (after a restart, before its heartbeat is seen) does not set it braking under the
      // watchdog.
      if (mode_ != TableMode::kFault && mode_ != TableMode::kEmergencyStop &&
          mode_ != TableMode::kIdle) {
        StopAll(TableMode::kStopping);
      }
      break;
    case CommandCode::kEmergencyStop:
      fault_ = FaultCode::kEmergencyStopInput;
      fault_text_ = "emergency stop commanded";
      StopAll(TableMode::kEmergencyStop);
      break;
    case CommandCode::kResetFault:
      if (mode_ == TableMode::kFault || mode_ == TableMode::kEmergencyStop) {
        fault_ = FaultCode::kNone;
        fault_text_.clear();
        mode_ = TableMode::kIdle;
      }
      break;
    case CommandCode::kNone:
      break;
  }
  return gyrocal::Status();
}

gyrocal::Status TableController::ReadInputRegisters(int addr, std::span<std::uint16_t> out) const {
  const int end = addr + static_cast<int>(out.size());
  if (addr < 0 || end > rm::kInStatusBase + rm::kStatusCount) {
    return OutOfRangeError(fmt::format("input registers {}..{} are outside 0..{}", addr, end - 1,
                                       rm::kInStatusBase + rm::kStatusCount - 1));
  }
  std::array<std::uint16_t, rm::kInStatusBase + rm::kStatusCount> all{};
  rm::EncodeCapabilities(config_.capabilities, std::span(all).subspan<0, rm::kIdentityCount>(),
                         std::span(all).subspan<rm::kInLimitsBase, rm::kLimitsCount>());
  rm::StatusExtra extra;
  extra.command_result = command_result_;
  extra.client_heartbeat = holding_[rm::kHoldHeartbeat];
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    extra.target[k] = axes_[k].has_target_angle || axes_[k].has_target_rate ? axes_[k].target : 0;
  }
  rm::EncodeStatus(GetStatus(), extra,
                   std::span(all).subspan<rm::kInStatusBase, rm::kStatusCount>());
  std::copy_n(all.begin() + addr, out.size(), out.begin());
  return gyrocal::Status();
}

gyrocal::Status TableController::ReadHoldingRegisters(int addr,
                                                      std::span<std::uint16_t> out) const {
  const int end = addr + static_cast<int>(out.size());
  if (addr < 0 || end > rm::kHoldingCount) {
    return OutOfRangeError(fmt::format("holding registers {}..{} are outside 0..{}", addr, end - 1,
                                       rm::kHoldingCount - 1));
  }
  std::copy_n(holding_.begin() + addr, out.size(), out.begin());
  return gyrocal::Status();
}

gyrocal::Status TableController::WriteHoldingRegisters(int addr, std::span<const std::uint16_t> v,
                                                       double wall_time_s) {
  const int end = addr + static_cast<int>(v.size());
  if (addr < 0 || end > rm::kHoldingCount) {
    return OutOfRangeError(fmt::format("holding registers {}..{} are outside 0..{}", addr, end - 1,
                                       rm::kHoldingCount - 1));
  }
  const auto covers = [&](int a) { return addr <= a && end > a; };
  const auto covers_all = [&](int from, int count) { return addr <= from && end >= from + count; };
  constexpr int kLeaseTail = rm::kHoldLeaseBase + rm::kLeaseHeartbeat;  // 29–32
  if (addr < rm::kHoldOwnerId + 4 && end > rm::kHoldOwnerId && !covers_all(rm::kHoldOwnerId, 4)) {
    return InvalidArgumentError("holding registers 25–28 (owner id) are written all four at once");
  }
  if (addr < rm::kHoldingCount && end > kLeaseTail &&
      !covers_all(rm::kHoldLeaseBase, rm::kLeaseCount)) {
    return InvalidArgumentError("holding registers 29–32 are written with 25–32 in one request");
  }
  Tick(wall_time_s);
  std::array<std::uint16_t, rm::kHoldingCount> next = holding_;
  std::copy(v.begin(), v.end(), next.begin() + addr);
  const std::uint64_t owner =
      covers(rm::kHoldOwnerId)
          ? rm::GetU64(std::span<const std::uint16_t>(next).subspan<rm::kHoldOwnerId, 4>())
          : 0;
  if (LeaseLive() && covers(rm::kHoldHeartbeat)) {
    return FailedPreconditionError(
        fmt::format("heartbeat: owned by {}; the owner's heartbeat is its lease renewal",
                    hardware::FormatOwnerId(owner_id_)));
  }
  if (covers(rm::kHoldLeaseBase + rm::kLeaseCommand)) {
    GYROCAL_RETURN_IF_ERROR(Lease(
        rm::DecodeLease(
            std::span<const std::uint16_t>(next).subspan<rm::kHoldLeaseBase, rm::kLeaseCount>()),
        wall_time_s));
  }
  constexpr int kSeqAddr = rm::kHoldCommandBase + rm::kCmdSeq;
  const CommandBlock b = rm::DecodeCommand(
      std::span<const std::uint16_t>(next).subspan<rm::kHoldCommandBase, rm::kCommandCount>());
  std::string why;
  if (covers(kSeqAddr) && !Authorised(owner, b.code, &why)) {
    command_result_ = CommandResult::kNotOwner;
    return FailedPreconditionError(why);
  }
  const std::uint16_t old_heartbeat = holding_[rm::kHoldHeartbeat];
  holding_ = next;
  if (covers(rm::kHoldHeartbeat) && holding_[rm::kHoldHeartbeat] != old_heartbeat) {
    last_heartbeat_wall_s_ = wall_time_s;
  }
  // Another client's emergency stop runs whatever its seq: the seq acknowledged is the owner's.
  const bool foreign_stop = LeaseLive() && owner != owner_id_;
  if (covers(kSeqAddr) && (holding_[kSeqAddr] != command_seq_ack_ || foreign_stop)) {
    return Execute(b, wall_time_s, owner);
  }
  return gyrocal::Status();
}

}  // namespace gyrocal::sim
