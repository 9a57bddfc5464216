// TableStation: one simulated turntable station — a TableController driven by a simulated
// clock (physics thread) and served over Modbus TCP on loopback (docs/modbus-register-map.md).
//
// Clock: simulated time advances at `speed` × the time of `options.clock` in fixed physics
// steps; at speed 1 on the SystemClock it is real time. The heartbeat watchdog and the owner
// lease use that clock's time unscaled (wall time, table_controller.h). The physics thread
// wakes every 0.5 ms of that clock: on a ManualClock the station stands still until the test
// advances it.
// Injected block delays (SimStation) are measured on it too.
//
// Modbus server: one thread, select() over the listening socket and every client; function
// codes 03 (read holding), 04 (read input), 06 and 16 (write holding); anything else is
// answered with exception 01. Addresses outside the map get exception 02, refused command
// blocks exception 03 (so are lease blocks, heartbeats and command blocks refused for their
// owner, register map §9). When the last client disconnects the table stops; an owner lease
// outlives its connection and lapses on its own time. The port accepts connections once
// Start() has returned.
//
// Fault injection (for tests and `gyrocal sim`): drop every connection, stall (the physics
// and the controller's heartbeat counter freeze), answer every request with an exception.
//
// Thread-safety: all public methods are safe from any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>

#include "gyrocal/common/clock.h"
#include "gyrocal/common/status.h"
#include "gyrocal/sim/table_controller.h"

struct _modbus_mapping_t;  // libmodbus's modbus_mapping_t (kept out of this header)

namespace gyrocal::sim {

// The simulator's admin (fault injection) block of holding registers.
inline constexpr int kAdminBase = 900;
inline constexpr int kAdminCount = 10;

struct TableStationOptions {
  TableControllerConfig table;
  std::string host = "127.0.0.1";  // the simulator listens on loopback only
  int port = 0;                    // 0: any free port (see TableStation::port())
  double speed = 1;                // simulated seconds per wall second (> 0)
  double physics_step_s = 1e-3;    // simulated time per physics step
  // Drives the physics, the watchdog and injected delays; must outlive the station.
  Clock* clock = &SystemClock::Instance();
  // Called on the physics thread under the station lock after every step (samplers).
  std::function<void(const TableController&)> on_step;
  // Called on the physics thread without the lock after each batch of steps (publishers).
  std::function<void()> after_steps;
  // Called (under the station lock) for each write to the simulator admin block, holding
  // registers kAdminBase .. kAdminBase + kAdminCount − 1 (docs/modbus-register-map.md §6).
  // An error answers exception 03.
  std::function<Status(int addr, std::span<const std::uint16_t> values, TableController&)>
      admin_write;

  Status Validate() const;
};

class TableStation {
 public:
  // Binds the port and starts the physics and server threads. UNAVAILABLE when the port
  // cannot be bound.
  static Result<std::unique_ptr<TableStation>> Start(TableStationOptions options);
  ~TableStation();  // stops both threads and closes every socket
  TableStation(const TableStation&) = delete;
  TableStation& operator=(const TableStation&) = delete;

  int port() const { return port_; }
  double speed() const { return options_.speed; }

  // Runs `fn` on the controller under the station lock (the physics thread is paused).
  void WithController(const std::function<void(TableController&)>& fn);
  double sim_time_s();

  // Fault injection.
  void DropConnections() { drop_connections_ = true; }
  void SetStalled(bool stalled) { stalled_ = stalled; }
  // 0: normal; else every request is answered with this Modbus exception code.
  void SetExceptionCode(int code) { exception_code_ = code; }
  int connected_clients() const { return clients_.load(); }
  // Times the physics thread could not keep up with `speed` and let simulated time slip.
  std::uint64_t slips() const { return slips_.load(); }

 private:
  explicit TableStation(TableStationOptions options);
  void PhysicsLoop(std::stop_token stop);
  void ServerLoop(std::stop_token stop);
  // Checks and applies one request; returns 0 to reply from `map`, else an exception code.
  int HandleRequest(const std::uint8_t* pdu, int pdu_len, ::_modbus_mapping_t* map);
  double WallNow() const;

  TableStationOptions options_;
  std::mutex mu_;  // guards controller_
  TableController controller_;
  int port_ = 0;
  int listen_fd_ = -1;
  std::atomic<bool> drop_connections_{false};
  std::atomic<bool> stalled_{false};
  std::atomic<int> exception_code_{0};
  std::atomic<int> clients_{0};
  std::atomic<std::uint64_t> slips_{0};
  std::array<std::uint16_t, kAdminCount> admin_{};  // guarded by mu_
  std::jthread physics_;
  std::jthread server_;
};

}  // namespace gyrocal::sim
