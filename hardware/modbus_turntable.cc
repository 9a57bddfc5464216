#include "gyrocal/hardware/modbus_turntable.h"

#include <fmt/format.h>
#include <modbus.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <mutex>
#include <random>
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
  // Each heartbeat renews the lease; the controller takes 0.1 s to 1 h (register map §9).
  const auto min_lease =
      std::max<std::chrono::milliseconds>(2 * heartbeat_period, std::chrono::milliseconds(100));
  if (owner_id != 0 && (owner_lease < min_lease || owner_lease > std::chrono::hours(1))) {
    return InvalidArgumentError(
        "modbus: owner_lease must be from max(2 x heartbeat_period, 100 ms) to 1 h");
  }
  if (read_only && owner_id != 0) {
    return InvalidArgumentError("modbus: a read-only connection claims no owner lease");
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
    if (opt_.read_only) {
      Drop();
      return;
    }
    if (ctx_) static_cast<void>(SendLocked(rm::CommandBlock{rm::CommandCode::kStop}, "stop"));
    // After the stop: the next owner finds the table at rest, and need not wait out the lease.
    if (ctx_ && owned_) static_cast<void>(WriteLeaseLocked(rm::LeaseCommand::kRelease, "release"));
    Drop();
  }

  Status Start() {
    {
      std::lock_guard lock(mu_);
      GYROCAL_RETURN_IF_ERROR(OpenLocked());
    }
    if (opt_.read_only) return Status();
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
    return ReadStatusLocked();
  }

  Status Send(rm::CommandBlock block, std::string_view what) {
    if (opt_.read_only) {
      return FailedPreconditionError(
          fmt::format("turntable at {}: a read-only connection sends no commands ({} not sent)",
                      endpoint_, what));
    }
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
    // An exception response is named by its code, as the table and Modbus tools name it.
    const bool exception = e > MODBUS_ENOBASE && e < EMBBADCRC;
    const std::string msg =
        exception ? fmt::format("{} {}: Modbus exception {:02d} ({})", endpoint_, what,
                                e - MODBUS_ENOBASE, modbus_strerror(e))
                  : fmt::format("{} {}: {} (errno {})", endpoint_, what, modbus_strerror(e), e);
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

  Result<TableStatus> ReadStatusLocked(rm::StatusExtra* extra = nullptr) {
    std::array<std::uint16_t, rm::kStatusCount> r{};
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(rm::kInStatusBase, r, "read status"));
    return rm::DecodeStatus(r, static_cast<int>(caps_.axes.size()), extra);
  }

  // "owned by 0x… (lease S s left)", from a status just read.
  std::string OwnerText(const TableStatus& st) const {
    if (st.owner_id == 0) {
      return fmt::format("{} holds no live lease (it lapsed or was released; nobody holds it now)",
                         FormatOwnerId(opt_.owner_id));
    }
    return hardware::OwnerText(st.owner_id, st.lease_left_s);
  }

  // A heartbeat or lease block the controller refused (exception 03) while another owner
  // holds the table: says who. `refused` otherwise (or when the status cannot be read).
  Status OwnedError(Status refused) {
    Result<TableStatus> st = ReadStatusLocked();
    if (!st.ok() || st->owner_id == 0 || st->owner_id == opt_.owner_id) return refused;
    return FailedPreconditionError(fmt::format("turntable at {} is {}", endpoint_, OwnerText(*st)));
  }

  Status OpenLocked() {
    Status s = OpenStepsLocked();
    if (!s.ok()) Drop();  // half-open: the next call starts again
    return s;
  }

  Status OpenStepsLocked() {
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
    if (opt_.owner_id != 0 && caps_.map_version < rm::kLeaseMapVersion) {
      return FailedPreconditionError(fmt::format(
          "turntable at {} serves register map version {}, which has no owner lease; connect "
          "without an owner id to drive it unclaimed",
          endpoint_, caps_.map_version));
    }
    // Continue the controller's sequence so our first block is never mistaken for a repeat.
    std::array<std::uint16_t, rm::kStatusCount> st{};
    GYROCAL_RETURN_IF_ERROR(ReadInputLocked(rm::kInStatusBase, st, "read status"));
    seq_ = st[rm::kStCommandSeqAck];
    // A fresh heartbeat before anything else: the controller may have seen none since the
    // previous client vanished, and a motion command sent on a stale heartbeat trips its 1 s
    // watchdog at once (register map §8). Start from the value it last saw so this one changes.
    // An owner's heartbeat is its claim (§9), which also restarts the sequence of a new epoch.
    beat_ = st[rm::kStClientHeartbeat];
    if (opt_.read_only) {
      ++connections_;
      return Status();
    }
    GYROCAL_RETURN_IF_ERROR(opt_.owner_id != 0 ? ClaimLocked() : WriteHeartbeatLocked());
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
    if (opt_.read_only) return Status();
    // The controller stopped the table when the link dropped; make that explicit.
    return SendLocked(rm::CommandBlock{rm::CommandCode::kStop}, "stop after reconnect");
  }

  Status SendLocked(rm::CommandBlock block, std::string_view what) {
    if (++seq_ == 0) seq_ = 1;
    block.seq = seq_;
    // An owner sends the block and its owner id in one request (register map §9).
    std::array<std::uint16_t, rm::kOwnedCommandCount> r{};
    rm::EncodeOwnedCommand(block, opt_.owner_id, r);
    const int n = opt_.owner_id != 0 ? rm::kOwnedCommandCount : rm::kCommandCount;
    if (modbus_write_registers(ctx_, rm::kHoldCommandBase, n, r.data()) == n) return Status();
    const int e = errno;
    Status s = ErrnoStatus(what);
    if (e != EMBXILVAL || !ctx_) return s;
    // Refused: fetch the controller's reason.
    rm::StatusExtra extra;
    Result<TableStatus> read = ReadStatusLocked(&extra);
    if (!read.ok()) return s;
    const TableStatus& ts = *read;
    // Ours no more: the lease lapsed (and maybe another owner took it). Without an owner id:
    // somebody holds it.
    if (opt_.owner_id != 0 ? ts.owner_id != opt_.owner_id
                           : extra.command_result == rm::CommandResult::kNotOwner) {
      owned_ = false;  // the heartbeat claims it again once it is free
      return FailedPreconditionError(
          fmt::format("table at {} refused {}: not_owner: {}", endpoint_, what, OwnerText(ts)));
    }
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
      const int e = errno;
      Status s = ErrnoStatus("heartbeat");
      // Refused: a live lease of another owner (register map §9).
      return e == EMBXILVAL && ctx_ ? OwnedError(s) : s;
    }
    return Status();
  }

  // One lease block under our owner id, with a changed heartbeat (a renewal counts only
  // then). A refusal (exception 03) reads who holds the table.
  Status WriteLeaseLocked(rm::LeaseCommand command, std::string_view what) {
    std::array<std::uint16_t, rm::kLeaseCount> r{};
    const double lease_s = 1e-3 * static_cast<double>(opt_.owner_lease.count());
    rm::EncodeLease({opt_.owner_id, ++lease_beat_, command, lease_s}, r);
    if (modbus_write_registers(ctx_, rm::kHoldLeaseBase, rm::kLeaseCount, r.data()) ==
        rm::kLeaseCount) {
      return Status();
    }
    const int e = errno;
    Status s = ErrnoStatus(what);
    if (e == EMBXILVAL) owned_ = false;
    return e == EMBXILVAL && ctx_ ? OwnedError(s) : s;
  }

  // Takes the lease (or renews ours). From here on only we move the controller's sequence
  // (0 when the claim started a new epoch), so we continue from what it reports.
  Status ClaimLocked() {
    GYROCAL_RETURN_IF_ERROR(WriteLeaseLocked(rm::LeaseCommand::kClaim, "claim"));
    owned_ = true;
    GYROCAL_ASSIGN_OR_RETURN(const TableStatus st, ReadStatusLocked());
    seq_ = static_cast<std::uint16_t>(st.command_seq_ack);
    return Status();
  }

  // The owner's heartbeat: renew while we hold the lease; once it is lost, claim it again
  // each period (it succeeds when the lease is free).
  void OwnerHeartbeatLocked() {
    if (owned_) {
      const Status renewed = WriteLeaseLocked(rm::LeaseCommand::kRenew, "renew lease");
      if (renewed.ok() || owned_ || !ctx_) return;  // only a refusal clears owned_
    }
    static_cast<void>(ClaimLocked());
  }

  // OpenLocked wrote a heartbeat already: each period on the clock writes the next one. An
  // owner also reconnects a dropped link here, so that its lease is renewed while it lives.
  void HeartbeatLoop(std::stop_token stop) {
    while (!stop.stop_requested()) {
      clock_.WaitFor(nullptr, opt_.heartbeat_period, stop);
      if (stop.stop_requested()) return;
      std::lock_guard lock(mu_);
      if (opt_.owner_id == 0) {
        if (ctx_) static_cast<void>(WriteHeartbeatLocked());
        continue;
      }
      if (!ctx_) {
        static_cast<void>(EnsureConnectedLocked());  // claims, then stops (as any reconnect)
        continue;
      }
      OwnerHeartbeatLocked();
    }
  }

  const ModbusTurntableOptions opt_;
  Clock& clock_;
  const std::string endpoint_;
  std::mutex mu_;  // guards everything below (libmodbus contexts are not thread-safe)
  modbus_t* ctx_ = nullptr;
  Capabilities caps_;
  std::uint16_t seq_ = 0;
  std::uint16_t beat_ = 0;        // last heartbeat value written (holding register 0)
  std::uint16_t lease_beat_ = 0;  // last lease-block heartbeat written
  bool owned_ = false;            // our claim was accepted and no refusal since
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

std::uint64_t RandomOwnerId() {
  std::random_device rd;
  const std::uint64_t id = (std::uint64_t{rd()} << 32) ^ rd();
  return id != 0 ? id : 1;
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
