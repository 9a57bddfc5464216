#include "gyrocal/hardware/turntable.h"

#include <fmt/format.h>

#include <cmath>

namespace gyrocal::hardware {

bool IsRestMode(TableMode mode) {
  return mode == TableMode::kIdle || mode == TableMode::kFault || mode == TableMode::kEmergencyStop;
}

std::string_view TableModeName(TableMode mode) {
  switch (mode) {
    case TableMode::kIdle:
      return "idle";
    case TableMode::kPosition:
      return "position";
    case TableMode::kRate:
      return "rate";
    case TableMode::kSine:
      return "sine";
    case TableMode::kShock:
      return "shock";
    case TableMode::kStopping:
      return "stopping";
    case TableMode::kEmergencyStop:
      return "emergency_stop";
    case TableMode::kFault:
      return "fault";
  }
  return "unknown";
}

std::string_view FaultCodeName(FaultCode code) {
  switch (code) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kHeartbeatLost:
      return "heartbeat_lost";
    case FaultCode::kOverSpeed:
      return "over_speed";
    case FaultCode::kPositionLimit:
      return "position_limit";
    case FaultCode::kFollowingError:
      return "following_error";
    case FaultCode::kDriveFault:
      return "drive_fault";
    case FaultCode::kEmergencyStopInput:
      return "emergency_stop";
    case FaultCode::kEncoderError:
      return "encoder_error";
    case FaultCode::kInternal:
      return "internal";
  }
  return "unknown";
}

bool TableStatus::all_settled() const {
  for (const AxisStatus& a : axes) {
    if (!a.settled) return false;
  }
  return !axes.empty();
}

std::string FormatOwnerId(std::uint64_t owner_id) { return fmt::format("0x{:016x}", owner_id); }

std::string OwnerText(std::uint64_t owner_id, double lease_left_s) {
  return fmt::format("owned by {} (lease {:.1f} s left)", FormatOwnerId(owner_id), lease_left_s);
}

namespace {

constexpr double kTwoPi = 6.283185307179586476925;

Result<const AxisLimits*> AxisFor(const Capabilities& caps, int axis, ModeBit mode,
                                  std::string_view what) {
  if (!caps.Supports(mode)) {
    return InvalidArgumentError(
        fmt::format("{}: table {} {} has no {} mode", what, caps.vendor, caps.model, what));
  }
  if (axis < 0 || static_cast<std::size_t>(axis) >= caps.axes.size()) {
    return InvalidArgumentError(
        fmt::format("{}: axis {} does not exist (table has {} axes, numbered from 0)", what, axis,
                    caps.axes.size()));
  }
  return &caps.axes[static_cast<std::size_t>(axis)];
}

Status Finite(std::string_view what, std::string_view name, double v) {
  if (!std::isfinite(v)) return InvalidArgumentError(fmt::format("{}: {} is {}", what, name, v));
  return Status();
}

// |v| <= limit (a limit of 0 on an optional field means "use the axis limit": callers check
// their own zero meaning before calling).
Status Within(std::string_view what, std::string_view name, double v, double limit,
              std::string_view unit) {
  if (std::abs(v) > limit) {
    return OutOfRangeError(fmt::format("{}: {} {} {} is beyond the axis limit {} {}", what, name, v,
                                       unit, limit, unit));
  }
  return Status();
}

}  // namespace

Status CheckCommand(const Capabilities& caps, const MoveToCommand& c) {
  constexpr std::string_view kWhat = "move_to";
  GYROCAL_ASSIGN_OR_RETURN(const AxisLimits* ax, AxisFor(caps, c.axis, kSupportsPosition, kWhat));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "angle_deg", c.angle_deg));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "max_rate_dps", c.max_rate_dps));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "accel_dps2", c.accel_dps2));
  if (c.max_rate_dps < 0 || c.accel_dps2 < 0) {
    return InvalidArgumentError(fmt::format(
        "{}: max_rate_dps and accel_dps2 are magnitudes (>= 0; 0 = axis limit)", kWhat));
  }
  GYROCAL_RETURN_IF_ERROR(Within(kWhat, "max_rate_dps", c.max_rate_dps, ax->max_rate_dps, "deg/s"));
  GYROCAL_RETURN_IF_ERROR(Within(kWhat, "accel_dps2", c.accel_dps2, ax->max_accel_dps2, "deg/s^2"));
  if (!ax->continuous && (c.angle_deg < ax->min_angle_deg || c.angle_deg > ax->max_angle_deg)) {
    return OutOfRangeError(fmt::format("{}: angle {} deg is outside the axis range [{}, {}] deg",
                                       kWhat, c.angle_deg, ax->min_angle_deg, ax->max_angle_deg));
  }
  return Status();
}

Status CheckCommand(const Capabilities& caps, const HoldRateCommand& c) {
  constexpr std::string_view kWhat = "hold_rate";
  GYROCAL_ASSIGN_OR_RETURN(const AxisLimits* ax, AxisFor(caps, c.axis, kSupportsRate, kWhat));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "rate_dps", c.rate_dps));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "accel_dps2", c.accel_dps2));
  if (c.accel_dps2 < 0) {
    return InvalidArgumentError(
        fmt::format("{}: accel_dps2 is a magnitude (>= 0; 0 = axis limit)", kWhat));
  }
  if (!ax->continuous) {
    return OutOfRangeError(fmt::format(
        "{}: axis {} has limited travel [{}, {}] deg; a constant rate needs a continuous axis",
        kWhat, c.axis, ax->min_angle_deg, ax->max_angle_deg));
  }
  GYROCAL_RETURN_IF_ERROR(Within(kWhat, "rate_dps", c.rate_dps, ax->max_rate_dps, "deg/s"));
  return Within(kWhat, "accel_dps2", c.accel_dps2, ax->max_accel_dps2, "deg/s^2");
}

Status CheckCommand(const Capabilities& caps, const SineCommand& c) {
  constexpr std::string_view kWhat = "sine";
  GYROCAL_ASSIGN_OR_RETURN(const AxisLimits* ax, AxisFor(caps, c.axis, kSupportsSine, kWhat));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "frequency_hz", c.frequency_hz));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "amplitude_deg", c.amplitude_deg));
  if (c.frequency_hz < ax->sine_min_hz || c.frequency_hz > ax->sine_max_hz ||
      ax->sine_max_hz <= 0) {
    return OutOfRangeError(fmt::format("{}: {} Hz is outside the axis sine range [{}, {}] Hz",
                                       kWhat, c.frequency_hz, ax->sine_min_hz, ax->sine_max_hz));
  }
  if (!(c.amplitude_deg > 0)) {
    return InvalidArgumentError(fmt::format("{}: amplitude_deg must be > 0", kWhat));
  }
  GYROCAL_RETURN_IF_ERROR(
      Within(kWhat, "amplitude_deg", c.amplitude_deg, ax->sine_max_amplitude_deg, "deg"));
  const double w = kTwoPi * c.frequency_hz;
  GYROCAL_RETURN_IF_ERROR(
      Within(kWhat, "peak rate 2*pi*f*A", w * c.amplitude_deg, ax->max_rate_dps, "deg/s"));
  return Within(kWhat, "peak acceleration (2*pi*f)^2*A", w * w * c.amplitude_deg,
                ax->max_accel_dps2, "deg/s^2");
}

Status CheckCommand(const Capabilities& caps, const ShockCommand& c) {
  constexpr std::string_view kWhat = "shock";
  GYROCAL_ASSIGN_OR_RETURN(const AxisLimits* ax, AxisFor(caps, c.axis, kSupportsShock, kWhat));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "peak_accel_dps2", c.peak_accel_dps2));
  GYROCAL_RETURN_IF_ERROR(Finite(kWhat, "width_s", c.width_s));
  if (c.peak_accel_dps2 == 0) {
    return InvalidArgumentError(fmt::format("{}: peak_accel_dps2 must be non-zero", kWhat));
  }
  GYROCAL_RETURN_IF_ERROR(
      Within(kWhat, "peak_accel_dps2", c.peak_accel_dps2, ax->shock_max_peak_dps2, "deg/s^2"));
  if (c.width_s < ax->shock_min_width_s || c.width_s > ax->shock_max_width_s) {
    return OutOfRangeError(fmt::format("{}: width {} s is outside the axis range [{}, {}] s", kWhat,
                                       c.width_s, ax->shock_min_width_s, ax->shock_max_width_s));
  }
  // The half-sine ends at rate 2·a·T/π: it must be within the rate limit.
  const double end_rate = 2 * std::abs(c.peak_accel_dps2) * c.width_s / (kTwoPi / 2);
  return Within(kWhat, "end rate 2*a*T/pi", end_rate, ax->max_rate_dps, "deg/s");
}

}  // namespace gyrocal::hardware
