#include "gyrocal/sim/table_controller.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace gyrocal::sim {

using hardware::FaultCode;
using hardware::TableMode;
using hardware::regmap::CommandBlock;
using hardware::regmap::CommandCode;
using hardware::regmap::CommandResult;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRadPerDeg = kPi / 180;
constexpr double kRestRateDps = 1e-8;

bool IsMotion(TableMode m) {
  return m == TableMode::kPosition || m == TableMode::kRate || m == TableMode::kSine ||
         m == TableMode::kShock || m == TableMode::kStopping;
}

}  // namespace

Status TableControllerConfig::Validate() const {
  if (capabilities.axes.empty() || capabilities.axes.size() > hardware::regmap::kMaxAxes) {
    return InvalidArgumentError(fmt::format("a table needs 1 to {} axes, got {}",
                                            hardware::regmap::kMaxAxes, capabilities.axes.size()));
  }
  for (const hardware::AxisLimits& a : capabilities.axes) {
    if (!(a.max_rate_dps > 0) || !(a.max_accel_dps2 > 0)) {
      return InvalidArgumentError("every axis needs max_rate_dps > 0 and max_accel_dps2 > 0");
    }
  }
  if (!(servo_bandwidth_hz > 0) || !(servo_damping > 0) || !(settle_time_s >= 0) ||
      !(heartbeat_timeout_s > 0) || !(sine_ramp_cycles >= 0) || !(shock_plateau_s >= 0)) {
    return InvalidArgumentError("table controller: servo, settle and timeout values must be > 0");
  }
  return Status();
}

TableController::TableController(TableControllerConfig config) : config_(std::move(config)) {
  GYROCAL_CHECK(config_.Validate().ok(), config_.Validate().message().c_str());
  axes_.resize(config_.capabilities.axes.size());
  for (Axis& a : axes_) a.plan = {Segment{}};  // hold at rest
  for (Axis& a : axes_) a.plan.front().duration_s = kInf;
}

double TableController::RestAngle(int k) const {
  const Axis& a = axes_[static_cast<std::size_t>(k)];
  const double amax = config_.capabilities.axes[static_cast<std::size_t>(k)].max_accel_dps2;
  const double v = a.state.ref_rate_dps;
  return a.state.ref_angle_deg + v * std::abs(v) / (2 * amax);
}

void TableController::Plan(int k, std::vector<Segment> plan) {
  Axis& a = axes_[static_cast<std::size_t>(k)];
  const double amax = config_.capabilities.axes[static_cast<std::size_t>(k)].max_accel_dps2;
  std::vector<Segment> full;
  const double v = a.state.ref_rate_dps;
  if (v != 0 && (plan.empty() || plan.front().kind != Segment::kConstAccel)) {
    Segment brake;
    brake.accel_dps2 = v > 0 ? -amax : amax;
    brake.duration_s = std::abs(v) / amax;
    full.push_back(brake);
  }
  full.insert(full.end(), plan.begin(), plan.end());
  a.plan = std::move(full);
  a.seg_t_s = 0;
  a.seg_angle0 = a.state.ref_angle_deg;
  a.seg_rate0 = a.state.ref_rate_dps;
  a.settled = false;
  a.settled_for_s = 0;
}

void TableController::StopAll(TableMode then_mode) {
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    Axis& a = axes_[k];
    const double amax = config_.capabilities.axes[k].max_accel_dps2;
    const double v = a.state.ref_rate_dps;
    Segment hold;
    hold.duration_s = kInf;
    std::vector<Segment> plan;
    if (v != 0) {
      Segment brake;
      brake.accel_dps2 = v > 0 ? -amax : amax;
      brake.duration_s = std::abs(v) / amax;
      plan.push_back(brake);
    }
    plan.push_back(hold);
    Plan(static_cast<int>(k), plan);
    a.has_target_rate = a.has_target_angle = false;
  }
  stopping_ = true;
  mode_ = then_mode;
}

void TableController::AdvanceReference(Axis& a, double dt_s) {
  double left = dt_s;
  while (true) {
    const Segment& s = a.plan.front();
    const double t_end = std::min(a.seg_t_s + left, s.duration_s);
    const double t = t_end;
    double th = 0, v = 0, acc = 0;
    switch (s.kind) {
      case Segment::kConstAccel:
        acc = s.accel_dps2;
        v = a.seg_rate0 + acc * t;
        th = a.seg_angle0 + a.seg_rate0 * t + 0.5 * acc * t * t;
        break;
      case Segment::kHalfSine: {
        const double w = kPi / s.width_s, c = s.peak_dps2 / w;  // peak·T/π
        acc = s.peak_dps2 * std::sin(w * t);
        v = a.seg_rate0 + c * (1 - std::cos(w * t));
        th = a.seg_angle0 + a.seg_rate0 * t + c * (t - std::sin(w * t) / w);
        break;
      }
      case Segment::kSine: {
        // θ = c + A·r(t)·sin ωt, r a raised-cosine ramp 0 → 1 over ramp_s.
        double r = 1, r1 = 0, r2 = 0;
        if (t < s.ramp_s) {
          const double q = kPi / s.ramp_s;
          r = 0.5 * (1 - std::cos(q * t));
          r1 = 0.5 * q * std::sin(q * t);
          r2 = 0.5 * q * q * std::cos(q * t);
        }
        const double sn = std::sin(s.omega_rps * t), cs = std::cos(s.omega_rps * t);
        const double w = s.omega_rps, A = s.amplitude_deg;
        th = s.center_deg + A * r * sn;
        v = A * (r1 * sn + r * w * cs);
        acc = A * (r2 * sn + 2 * r1 * w * cs - r * w * w * sn);
        break;
      }
    }
    a.state.ref_angle_deg = th;
    a.state.ref_rate_dps = v;
    a.state.ref_accel_dps2 = acc;
    left -= t_end - a.seg_t_s;
    a.seg_t_s = t_end;
    if (t_end < s.duration_s || a.plan.size() == 1) break;
    // Next segment starts from this one's exact end state.
    a.plan.erase(a.plan.begin());
    a.seg_t_s = 0;
    // A brake ends at rest up to rounding (~1e-13 relative); make rest exact so that "at
    // rest" tests can compare with 0. No command asks for a rate this small.
    if (std::abs(v) < kRestRateDps) v = a.state.ref_rate_dps = 0;
    a.seg_angle0 = th;
    a.seg_rate0 = v;
    if (left <= 0) break;
  }
}

void TableController::UpdateSettled(Axis& a, double dt_s) {
  const Segment& s = a.plan.front();
  const bool steady =
      (s.kind == Segment::kConstAccel && s.accel_dps2 == 0 && std::isinf(s.duration_s)) ||
      (s.kind == Segment::kSine && a.seg_t_s >= s.ramp_s);
  const double e = a.state.angle_deg - a.state.ref_angle_deg;
  const double ed = a.state.rate_dps - a.state.ref_rate_dps;
  const double rate_band =
      config_.rate_band_dps + config_.rate_band_relative * std::abs(a.state.ref_rate_dps);
  const bool angle_ok = s.kind == Segment::kSine || a.state.ref_rate_dps != 0 ||
                        std::abs(e) <= config_.position_band_deg;
  if (steady && angle_ok && std::abs(ed) <= rate_band) {
    a.settled_for_s += dt_s;
  } else {
    a.settled_for_s = 0;
  }
  a.settled = a.settled_for_s >= config_.settle_time_s;
}

void TableController::Advance(double dt_s) {
  GYROCAL_CHECK(dt_s > 0, "Advance needs dt_s > 0");
  time_s_ += dt_s;
  ++heartbeat_counter_;
  const double ws = 2 * kPi * config_.servo_bandwidth_hz, z = config_.servo_damping;
  bool all_rest = true;
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    Axis& a = axes_[k];
    AxisState& st = a.state;
    double e = st.angle_deg - st.ref_angle_deg, ed = st.rate_dps - st.ref_rate_dps;
    AdvanceReference(a, dt_s);
    const double d =
        config_.cogging_accel_dps2 * std::sin(config_.cogging_per_rev * st.angle_deg * kRadPerDeg);
    const double edd = -ws * ws * e - 2 * z * ws * ed + d;
    ed += edd * dt_s;  // semi-implicit Euler: stable for ω_s·dt < 2
    e += ed * dt_s;
    st.angle_deg = st.ref_angle_deg + e;
    st.rate_dps = st.ref_rate_dps + ed;
    st.accel_dps2 = st.ref_accel_dps2 + edd;
    UpdateSettled(a, dt_s);
    const Segment& s = a.plan.front();
    if (!(a.plan.size() == 1 && s.kind == Segment::kConstAccel && s.accel_dps2 == 0 &&
          st.ref_rate_dps == 0)) {
      all_rest = false;
    }
    const hardware::AxisLimits& lim = config_.capabilities.axes[k];
    if (!lim.continuous && fault_ == FaultCode::kNone &&
        (st.angle_deg < lim.min_angle_deg || st.angle_deg > lim.max_angle_deg)) {
      InjectFault(FaultCode::kPositionLimit,
                  fmt::format("axis {} at {:.4f} deg, limits [{}, {}]", k, st.angle_deg,
                              lim.min_angle_deg, lim.max_angle_deg));
    }
  }
  if (all_rest && (stopping_ || mode_ == TableMode::kShock)) {
    stopping_ = false;
    if (mode_ == TableMode::kStopping || mode_ == TableMode::kShock) mode_ = TableMode::kIdle;
  }
}

// A lapsed lease stops the table as the watchdog does: the owner is gone.
void TableController::Tick(double wall_time_s) {
  wall_now_s_ = std::max(wall_now_s_, wall_time_s);
  if (LeaseLive() && wall_now_s_ >= lease_expiry_wall_s_) {
    owner_id_ = 0;
    if (IsMotion(mode_)) InjectFault(FaultCode::kHeartbeatLost, "owner lease lapsed");
  }
}

void TableController::CheckWatchdog(double wall_time_s) {
  Tick(wall_time_s);
  if (!watchdog_armed_ || !IsMotion(mode_)) return;
  if (wall_time_s - last_heartbeat_wall_s_ > config_.heartbeat_timeout_s) {
    InjectFault(FaultCode::kHeartbeatLost,
                fmt::format("no heartbeat for {:.2f} s", wall_time_s - last_heartbeat_wall_s_));
  }
}

void TableController::OnAllClientsDisconnected() { StopIfMoving(); }

void TableController::StopIfMoving() {
  if (IsMotion(mode_) && mode_ != TableMode::kStopping) StopAll(TableMode::kStopping);
}

void TableController::InjectFault(FaultCode code, std::string text) {
  fault_ = code;
  fault_text_ = std::move(text);
  StopAll(code == FaultCode::kEmergencyStopInput ? TableMode::kEmergencyStop : TableMode::kFault);
}

hardware::TableStatus TableController::GetStatus() const {
  hardware::TableStatus st;
  st.mode = mode_;
  st.fault = fault_;
  st.fault_text = fault_text_;
  st.heartbeat_counter = heartbeat_counter_;
  st.command_seq_ack = command_seq_ack_;
  st.time_s = time_s_;
  st.command_time_s = command_time_s_;
  st.owner_id = owner_id_;
  st.lease_left_s = lease_left_s();
  for (std::size_t k = 0; k < axes_.size(); ++k) {
    const Axis& a = axes_[k];
    double angle = a.state.angle_deg;
    if (config_.capabilities.axes[k].continuous) {
      angle = std::fmod(angle, 360.0);
      if (angle < 0) angle += 360.0;
      if (angle >= 360.0) angle = 0;
    }
    st.axes.push_back({angle, a.state.rate_dps, a.settled});
  }
  return st;
}

}  // namespace gyrocal::sim
