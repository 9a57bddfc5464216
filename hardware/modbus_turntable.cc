#include "gyrocal/hardware/modbus_turntable.h"

#include <fmt/format.h>
#include <modbus.h>

#include <array>
#include <cerrno>
#include <mutex>
#include <thread>

#include "gyrocal/hardware/modbus_registers.h"

namespace gyrocal::hardware {

namespace rm = regmap;
using std::chrono::microseconds;

Status ModbusTurntableOptions::Validate() const {
  if (host.empty() || port < 1 || port > 65535) {
    return InvalidArgumentError(fmt::format("modbus: bad endpoint '{}:{}'", host, port));
  }
  if (response_timeout.count() <= 0 || heartbeat_period.count() <= 0 ||
      heartbeat_period >= std::chrono::milliseconds(500)) {
    return InvalidArgumentError(
        "modbus: response_timeout must be > 0 and heartbeat_period in (0, 500) ms (the "
        "controller's watchdog trips after 1 s)");
  }
  if (reconnect_backoff_min.count() <= 0 || reconnect_backoff_max < reconnect_backoff_min) {
    return InvalidArgumentError("modbus: need 0 < reconnect_backoff_min <= reconnect_backoff_max");
  }
  if (connect_timeout.count() < 0 || clock == nullptr) {
    return InvalidArgumentError("modbus: need connect_timeout >= 0 and a clock");
  }
  return Status();
}

class ModbusTurntable::Impl {
 public:
  explicit Impl(ModbusTurntableOptions opt)
      : opt_(std::move(opt)),
        clock_(*opt_.clock),
        endpoint_(fmt::format("{}:{}", opt_.host, opt_.port)),
        backoff_(opt_.reconnect_backoff_min) {}

  ~Impl() {
    heartbeat_.request_stop();
    if (heartbeat_.joinable()) heartbeat_.join();
    std::lock_guard lock(mu_);
    if (ctx_) static_cast<void>(SendLocked(rm::CommandBlock{rm::CommandCode::kStop}, "stop"));
    Drop();
  }

  Status Start() {
    {
      std::lock_guard lock(mu_);
      GYROCAL_RETURN_IF_ERROR(OpenLocked());
    }
    heartbeat_ = std::jthread([this](std::stop_token s) { HeartbeatLoop(s); });
    return Status();
  }

  const std::string& endpoint() const { return endpoint_; }
  int connections() {
    std::lock_guard lock(mu_);
    return connections_;
  }
  const Capabilities& caps() const { return caps_; }

  Result<TableStatus> ReadStatus() {
    std::lock_guard lock(mu_);
    GYROCAL_RETURN_IF_ERROR(EnsureConnectedLocked());
    std::array<std::uint16_t, rm::kStatusCount> r{};
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(rm::kInStatusBase, r, "read status"));
    return rm::DecodeStatus(r, static_cast<int>(caps_.axes.size()));
  }

  Status Send(rm::CommandBlock block, std::string_view what) {
    std::lock_guard lock(mu_);
    GYROCAL_RETURN_IF_ERROR(EnsureConnectedLocked());
    return SendLocked(block, what);
  }

 private:
  void Drop() {
    if (ctx_) {
      modbus_close(ctx_);
      modbus_free(ctx_);
      ctx_ = nullptr;
    }
  }

  // Maps the errno of a failed libmodbus call; drops the connection when the byte stream
  // can no longer be trusted.
  Status ErrnoStatus(std::string_view what) {
    const int e = errno;
    const std::string msg =
        fmt::format("{} {}: {} (errno {})", endpoint_, what, modbus_strerror(e), e);
    switch (e) {
      case EMBXILFUN:
      case EMBXILADD:
        return FailedPreconditionError(msg + "; is this a gyrocal register map v1 table?");
      case EMBXILVAL:
        return FailedPreconditionError(msg);
      case EMBXSFAIL:
      case EMBXSBUSY:
      case EMBXACK:
      case EMBXNACK:
      case EMBXMEMPAR:
      case EMBXGPATH:
      case EMBXGTAR:
        return UnavailableError(msg);  // the device answered: the link is fine
      case EMBBADCRC:
      case EMBBADDATA:
      case EMBBADEXC:
      case EMBUNKEXC:
      case EMBMDATA:
      case EMBBADSLAVE:
        Drop();
        return DataLossError(msg + "; connection reset");
      default:
        Drop();
        return UnavailableError(msg + "; connection closed, will reconnect");
    }
  }

  Status ReadInputLocked(int addr, std::span<std::uint16_t> out, std::string_view what) {
    if (modbus_read_input_registers(ctx_, addr, static_cast<int>(out.size()), out.data()) !=
        static_cast<int>(out.size())) {
      return ErrnoStatus(what);
    }
    return Status();
  }

  Status OpenLocked() {
    Drop();
    ctx_ = modbus_new_tcp(opt_.host.c_str(), opt_.port);
    if (!ctx_)
      return InvalidArgumentError(fmt::format("modbus: cannot use endpoint {}", endpoint_));
    modbus_set_slave(ctx_, opt_.unit_id);
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(opt_.response_timeout);
    modbus_set_response_timeout(ctx_, static_cast<std::uint32_t>(us.count() / 1000000),
                                static_cast<std::uint32_t>(us.count() % 1000000));
    if (modbus_connect(ctx_) != 0) {
      const int e = errno;
      Drop();
      return UnavailableError(
          fmt::format("cannot connect to turntable at {}: {}", endpoint_, modbus_strerror(e)));
    }
    std::array<std::uint16_t, rm::kIdentityCount> id{};
    std::array<std::uint16_t, rm::kLimitsCount> lim{};
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(0, id, "read identity"));
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(rm::kInLimitsBase, lim, "read limits"));
    Result<Capabilities> caps = rm::DecodeCapabilities(id, lim);
    if (!caps.ok()) {
      Drop();
      return caps.status().WithContext(endpoint_);
    }
    caps_ = *std::move(caps);
    // Continue the controller's sequence so our first block is never mistaken for a repeat.
    std::array<std::uint16_t, rm::kStatusCount> st{};
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(rm::kInStatusBase, st, "read status"));
    seq_ = st[rm::kStCommandSeqAck];
    // A fresh heartbeat before anything else: the controller may have seen none since the
    // previous client vanished, and a motion command sent on a stale heartbeat trips its 1 s
    // watchdog at once (register map §8). Start from the value it last saw so this one changes.
    beat_ = st[rm::kStClientHeartbeat];
    GYROCAL_RETURN_IF_ERROR(WriteHeartbeatLocked());
    ++connections_;
    backoff_ = opt_.reconnect_backoff_min;
    return Status();
  }

  Status EnsureConnectedLocked() {
    if (ctx_) return Status();
    const std::int64_t now_us = clock_.SteadyNowUs();
    if (now_us < next_attempt_us_) {
      return UnavailableError(
          fmt::format("turntable at {} is disconnected; next reconnect attempt in {} ms", endpoint_,
                      (next_attempt_us_ - now_us) / 1000));
    }
    Status s = OpenLocked();
    if (!s.ok()) {
      next_attempt_us_ = now_us + microseconds(backoff_).count();
      backoff_ = std::min(backoff_ * 2, opt_.reconnect_backoff_max);
      return s;
    }
    // The controller stopped the table when the link dropped; make that explicit.
    return SendLocked(rm::CommandBlock{rm::CommandCode::kStop}, "stop after reconnect");
  }

  Status SendLocked(rm::CommandBlock block, std::string_view what) {
    if (++seq_ == 0) seq_ = 1;
    block.seq = seq_;
    std::array<std::uint16_t, rm::kCommandCount> r{};
    rm::EncodeCommand(block, r);
    if (modbus_write_registers(ctx_, rm::kHoldCommandBase, rm::kCommandCount, r.data()) ==
        rm::kCommandCount) {
      return Status();
    }
    const int e = errno;
    Status s = ErrnoStatus(what);
    if (e != EMBXILVAL || !ctx_) return s;
    // Refused: fetch the controller's reason.
    std::array<std::uint16_t, rm::kStatusCount> st{};
    if (!ReadInputLocked(rm::kInStatusBase, st, "read status").ok()) return s;
    rm::StatusExtra extra;
    const TableStatus ts = rm::DecodeStatus(st, static_cast<int>(caps_.axes.size()), &extra);
    std::string reason =
        fmt::format("table at {} refused {}: {} (mode {}", endpoint_, what,
                    rm::CommandResultName(extra.command_result), TableModeName(ts.mode));
    if (ts.fault != FaultCode::kNone) {
      reason += fmt::format(", fault {}: {}", FaultCodeName(ts.fault), ts.fault_text);
    }
    reason += ")";
    return extra.command_result == rm::CommandResult::kOutOfLimits
               ? OutOfRangeError(reason)
               : FailedPreconditionError(reason);
  }

  Status WriteHeartbeatLocked() {
    if (modbus_write_register(ctx_, rm::kHoldHeartbeat, ++beat_) != 1) {
      return ErrnoStatus("heartbeat");
    }
    return Status();
  }

  // OpenLocked wrote a heartbeat already: each period on the clock writes the next one.
  void HeartbeatLoop(std::stop_token stop) {
    while (!stop.stop_requested()) {
      clock_.WaitFor(nullptr, opt_.heartbeat_period, stop);
      if (stop.stop_requested()) return;
      std::lock_guard lock(mu_);
      if (ctx_) static_cast<void>(WriteHeartbeatLocked());
    }
  }

  const ModbusTurntableOptions opt_;
  Clock& clock_;
  const std::string endpoint_;
  std::mutex mu_;  // guards everything below (libmodbus contexts are not thread-safe)
  modbus_t* ctx_ = nullptr;
  Capabilities caps_;
  std::uint16_t seq_ = 0;
  std::uint16_t beat_ = 0;  // last heartbeat value written
  int connections_ = 0;
  std::int64_t next_attempt_us_ = 0;  // on clock_'s steady time line
  std::chrono::milliseconds backoff_;
  std::jthread heartbeat_;
};

Result<std::unique_ptr<ModbusTurntable>> ModbusTurntable::Connect(ModbusTurntableOptions options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  Clock& clock = *options.clock;
  const std::int64_t start_us = clock.SteadyNowUs();
  const std::int64_t deadline_us = start_us + microseconds(options.connect_timeout).count();
  microseconds backoff = options.reconnect_backoff_min;
  const microseconds backoff_max = options.reconnect_backoff_max;
  auto impl = std::make_unique<Impl>(std::move(options));
  for (int attempt = 1;; ++attempt) {
    const Status s = impl->Start();
    if (s.ok()) break;
    const std::int64_t now_us = clock.SteadyNowUs();
    if (s.code() != StatusCode::kUnavailable || now_us >= deadline_us) {
      if (attempt == 1) return s;
      return Status(s.code(), fmt::format("{} ({} attempts in {:.3g} s)", s.message(), attempt,
                                          1e-6 * static_cast<double>(now_us - start_us)));
    }
    // Waited on the clock (not slept): the wait is for the table to come up, so a test with a
    // ManualClock decides when the next attempt comes.
    clock.WaitFor(nullptr, std::min(backoff, microseconds(deadline_us - now_us)));
    backoff = std::min(backoff * 2, backoff_max);
  }
  return std::unique_ptr<ModbusTurntable>(new ModbusTurntable(std::move(impl)));
}

ModbusTurntable::ModbusTurntable(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ModbusTurntable::~ModbusTurntable() = default;

const std::string& ModbusTurntable::endpoint() const { return impl_->endpoint(); }
int ModbusTurntable::connections() const { return impl_->connections(); }

// The capabilities are read at connect time and do not change while connected.
Result<Capabilities> ModbusTurntable::GetCapabilities() { return impl_->caps(); }
Result<TableStatus> ModbusTurntable::ReadStatus() { return impl_->ReadStatus(); }

Status ModbusTurntable::MoveTo(const MoveToCommand& c) {
  GYROCAL_RETURN_IF_ERROR(CheckCommand(impl_->caps(), c));
  return impl_->Send({rm::CommandCode::kMoveTo, static_cast<std::uint16_t>(c.axis), c.angle_deg,
                      c.max_rate_dps, c.accel_dps2},
                     "move_to");
}

Status ModbusTurntable::HoldRate(const HoldRateCommand& c) {
  GYROCAL_RETURN_IF_ERROR(CheckCommand(impl_->caps(), c));
  return impl_->Send(
      {rm::CommandCode::kHoldRate, static_cast<std::uint16_t>(c.axis), c.rate_dps, c.accel_dps2},
      "hold_rate");
}

Status ModbusTurntable::Sine(const SineCommand& c) {
  GYROCAL_RETURN_IF_ERROR(CheckCommand(impl_->caps(), c));
  return impl_->Send(
      {rm::CommandCode::kSine, static_cast<std::uint16_t>(c.axis), c.frequency_hz, c.amplitude_deg},
      "sine");
}

Status ModbusTurntable::Shock(const ShockCommand& c) {
  GYROCAL_RETURN_IF_ERROR(CheckCommand(impl_->caps(), c));
  return impl_->Send(
      {rm::CommandCode::kShock, static_cast<std::uint16_t>(c.axis), c.peak_accel_dps2, c.width_s},
      "shock");
}

Status ModbusTurntable::Stop() { return impl_->Send({rm::CommandCode::kStop}, "stop"); }
Status ModbusTurntable::EmergencyStop() {
  return impl_->Send({rm::CommandCode::kEmergencyStop}, "emergency_stop");
}
Status ModbusTurntable::ResetFault() {
  return impl_->Send({rm::CommandCode::kResetFault}, "reset_fault");
}

}  // namespace gyrocal::hardware
