// ModbusTurntable: the Turntable interface over Modbus TCP (libmodbus), speaking the
// register map of docs/modbus-register-map.md.
//
// Connection. Connect() opens the connection, checks the map's magic and version, reads the
// capabilities once, writes a changed heartbeat and starts the heartbeat thread, which writes
// a changed value to holding register 0 every heartbeat_period after that. A failed request
// (timeout, reset, malformed response) closes the connection; the next call reconnects, with
// exponential backoff between attempts (reconnect_backoff_min doubling up to
// reconnect_backoff_max) — calls made during the backoff fail fast with UNAVAILABLE. After a
// reconnect the first request is a stop: the controller stopped the table when the link
// dropped, and nothing resumes by itself. With connect_timeout > 0, Connect() itself retries
// a first connection that fails UNAVAILABLE (nothing listens yet: a station still starting)
// with the same backoff until connect_timeout has passed.
//
// Errors: UNAVAILABLE for connection failures, timeouts and device-busy/failure exceptions
// (retryable); DATA_LOSS for malformed responses; FAILED_PRECONDITION for a command the table
// refused (the message carries the table's reason) or a foreign register map;
// INVALID_ARGUMENT / OUT_OF_RANGE for commands outside the capabilities, checked before
// anything is sent (turntable.h).
//
// Commands are acknowledged synchronously: the controller executes a command block before it
// answers the write. Each block carries a new sequence number, so a retried block is never
// executed twice.
//
// Owner lease (register map version 2, docs/modbus-register-map.md §9). With an owner_id,
// Connect() claims the table under that id after reading its status (the claim is the first
// heartbeat), the heartbeat thread renews the claim every heartbeat_period instead of
// writing holding register 0 (and reconnects a dropped link itself, so the lease is kept
// while the turntable lives), and every command block carries the owner id. The controller
// then executes no other client's block (but an emergency stop) and counts no other
// heartbeat, and the sequence numbers are this owner's alone: a command, Stop() included,
// is executed or fails, never skipped as a repeat. A claim that another owner's live lease
// refuses fails FAILED_PRECONDITION "turntable at HOST:PORT is owned by 0x… (lease S s
// left)"; a command refused because the lease was lost (it lapsed while this process
// stalled, and another owner took it) fails FAILED_PRECONDITION "… not_owner: owned by 0x…
// (lease S s left)". A lost lease is claimed again at the next heartbeat once it is free
// (a new epoch: the sequence continues from the controller's). On reconnect the table is
// claimed again before the stop. The destructor releases the lease after its stop. Without
// an owner_id (version-1 behaviour) nothing is claimed: the table is driven while nobody
// holds its lease, and its sequence is shared with any other client that does the same.
//
// A read-only connection (ModbusTurntableOptions::read_only) only reads: it claims nothing,
// heartbeats nothing and commands nothing, so it can look at a table another owner holds.
//
// Time: the heartbeat period, the reconnect backoff and the first-connection retry are
// measured and waited on `clock` (a ManualClock paces them in tests); response_timeout is
// libmodbus's own socket timeout, in real time.
//
// Thread-safety: all methods are safe from any thread; requests are serialized on one
// connection. The destructor commands a stop (best effort) and closes the connection.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "gyrocal/common/clock.h"
#include "gyrocal/common/status.h"
#include "gyrocal/hardware/turntable.h"

namespace gyrocal::hardware {

struct ModbusTurntableOptions {
  std::string host = "127.0.0.1";
  int port = 502;
  int unit_id = 1;
  std::chrono::milliseconds response_timeout{500};
  std::chrono::milliseconds heartbeat_period{100};  // must be well under the 1 s watchdog
  std::chrono::milliseconds reconnect_backoff_min{100};
  std::chrono::milliseconds reconnect_backoff_max{5000};
  // How long Connect() retries a first connection that fails UNAVAILABLE; 0: one attempt.
  std::chrono::milliseconds connect_timeout{0};
  // The owner id this client claims the table under (a random 64-bit id per process, e.g.
  // the server's instance id); 0: claim nothing (version-1 behaviour).
  std::uint64_t owner_id = 0;
  // The lease time asked for: without a renewal for this long the controller stops the
  // table and frees the lease. Renewed by every heartbeat; from max(2 × heartbeat_period,
  // 100 ms) to 1 h.
  std::chrono::milliseconds owner_lease{3000};
  // Read only: Connect() reads the identity, limits and status and nothing else; no
  // heartbeat is written and no thread started, motion commands, Stop() included, fail
  // FAILED_PRECONDITION without sending anything, and the destructor sends nothing. For
  // reading a table that another client may own (its capabilities, who holds it) without
  // touching it. Incompatible with owner_id.
  bool read_only = false;
  Clock* clock = &SystemClock::Instance();  // must outlive the turntable

  Status Validate() const;
};

// A random owner id (never 0), for a client with no id of its own (gyrocal record: one per
// run).
std::uint64_t RandomOwnerId();

class ModbusTurntable final : public Turntable {
 public:
  // UNAVAILABLE when the table cannot be reached (after retries the message ends with
  // "(N attempts in S s)"); FAILED_PRECONDITION when it serves no register map version this
  // client speaks (1 and 2; 2 with an owner_id), or when another owner holds its lease (the
  // message names the owner and its lease time left, see above).
  static Result<std::unique_ptr<ModbusTurntable>> Connect(ModbusTurntableOptions options);
  ~ModbusTurntable() override;
  ModbusTurntable(const ModbusTurntable&) = delete;
  ModbusTurntable& operator=(const ModbusTurntable&) = delete;

  Result<Capabilities> GetCapabilities() override;
  Result<TableStatus> ReadStatus() override;
  Status MoveTo(const MoveToCommand& cmd) override;
  Status HoldRate(const HoldRateCommand& cmd) override;
  Status Sine(const SineCommand& cmd) override;
  Status Shock(const ShockCommand& cmd) override;
  Status Stop() override;
  Status EmergencyStop() override;
  Status ResetFault() override;

  // "host:port", for messages.
  const std::string& endpoint() const;
  // Number of successful (re)connections so far (1 after Connect).
  int connections() const;

 private:
  class Impl;
  explicit ModbusTurntable(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gyrocal::hardware
