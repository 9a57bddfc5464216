// TableStation: one simulated turntable station — a TableController driven by a simulated
// clock (physics thread) and served over Modbus TCP on loopback (docs/modbus-register-map.md).
//
// Clock: simulated time advances at `speed` × wall time in fixed physics steps; at speed 1
// it is real time. The heartbeat watchdog uses wall time (table_controller.h).
//
// Modbus server: one thread, select() over the listening socket and every client; function
// codes 03 (read holding), 04 (read input), 06 and 16 (write holding); anything else is
// answered with exception 01. Addresses outside the map get exception 02, refused command
// blocks exception 03. When the last client disconnects the table stops.
//
// Fault injection (for tests and `gyrocal sim`): drop every connection, stall (the physics
// and the controller's heartbeat counter freeze), answer every request with an exception.
//
// Thread-safety: all public methods are safe from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "gyrocal/common/status.h"
#include "gyrocal/sim/table_controller.h"

namespace gyrocal::sim {

struct TableStationOptions {
  TableControllerConfig table;
  std::string host = "127.0.0.1";  // the simulator listens on loopback only
  int port = 0;                    // 0: any free port (see TableStation::port())
  double speed = 1;                // simulated seconds per wall second (> 0)
  double physics_step_s = 1e-3;    // simulated time per physics step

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

 private:
  explicit TableStation(TableStationOptions options);
  void PhysicsLoop(std::stop_token stop);
  void ServerLoop(std::stop_token stop);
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
  std::jthread physics_;
  std::jthread server_;
};

}  // namespace gyrocal::sim
