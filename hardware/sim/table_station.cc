#include "gyrocal/sim/table_station.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

#include "gyrocal/hardware/modbus_registers.h"

namespace gyrocal::sim {

namespace rm = hardware::regmap;

namespace {
int Be16(const std::uint8_t* p) { return (p[0] << 8) | p[1]; }
}  // namespace

Status TableStationOptions::Validate() const {
  GYROCAL_RETURN_IF_ERROR(table.Validate());
  if (!(speed > 0) || !(physics_step_s > 0) || physics_step_s > 0.01) {
    return InvalidArgumentError(
        fmt::format("station: speed must be > 0 and the physics step in (0, 10 ms]; got {} and {}",
                    speed, physics_step_s));
  }
  if (port < 0 || port > 65535) return InvalidArgumentError(fmt::format("bad port {}", port));
  if (clock == nullptr) return InvalidArgumentError("station: no clock");
  return Status();
}

TableStation::TableStation(TableStationOptions options)
    : options_(std::move(options)), controller_(options_.table) {}

double TableStation::WallNow() const {
  return 1e-6 * static_cast<double>(options_.clock->SteadyNowUs());
}

Result<std::unique_ptr<TableStation>> TableStation::Start(TableStationOptions options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<TableStation> st(new TableStation(std::move(options)));
  // Our own listening socket (libmodbus's modbus_tcp_listen cannot bind port 0 and report it).
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return UnavailableError(fmt::format("socket: {}", std::strerror(errno)));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(st->options_.port));
  if (::inet_pton(AF_INET, st->options_.host.c_str(), &addr.sin_addr) != 1) {
    ::close(fd);
    return InvalidArgumentError(fmt::format("station: bad IPv4 address '{}'", st->options_.host));
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 16) != 0) {
    const int e = errno;
    ::close(fd);
    return UnavailableError(fmt::format("station: cannot listen on {}:{}: {}", st->options_.host,
                                        st->options_.port, std::strerror(e)));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  st->port_ = ntohs(addr.sin_port);
  st->listen_fd_ = fd;
  TableStation* self = st.get();
  st->physics_ = std::jthread([self](std::stop_token s) { self->PhysicsLoop(s); });
  st->server_ = std::jthread([self](std::stop_token s) { self->ServerLoop(s); });
  return st;
}

TableStation::~TableStation() {
  server_.request_stop();
  physics_.request_stop();
  if (server_.joinable()) server_.join();
  if (physics_.joinable()) physics_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

void TableStation::WithController(const std::function<void(TableController&)>& fn) {
  std::lock_guard lock(mu_);
  fn(controller_);
}

double TableStation::sim_time_s() {
  std::lock_guard lock(mu_);
  return controller_.time_s();
}

void TableStation::PhysicsLoop(std::stop_token stop) {
  const double step = options_.physics_step_s;
  // Catch-up cap per wake-up: a stalled or overloaded process does not replay minutes.
  constexpr int kMaxStepsPerWake = 20000;
  double last_wall = WallNow();
  double owed_s = 0;  // simulated time still to run
  while (!stop.stop_requested()) {
    options_.clock->WaitFor(nullptr, std::chrono::microseconds(500), stop);
    if (stop.stop_requested()) break;
    const double now = WallNow();
    const double elapsed = now - last_wall;
    last_wall = now;
    {
      std::lock_guard lock(mu_);
      controller_.CheckWatchdog(now);
      if (stalled_) continue;
      owed_s += elapsed * options_.speed;
      int n = 0;
      while (owed_s >= step && n < kMaxStepsPerWake) {
        controller_.Advance(step);
        if (options_.on_step) options_.on_step(controller_);
        owed_s -= step;
        ++n;
      }
      if (n == kMaxStepsPerWake) {  // fell behind: simulated time slips, never jumps
        owed_s = 0;
        ++slips_;
      }
    }
    if (options_.after_steps) options_.after_steps();
  }
}

namespace {

struct ModbusCtx {
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  ~ModbusCtx() {
    if (map) modbus_mapping_free(map);
    if (ctx) modbus_free(ctx);
  }
};

}  // namespace

int TableStation::HandleRequest(const std::uint8_t* pdu, int pdu_len, modbus_mapping_t* map) {
  const int function = pdu[0];
  const int addr = pdu_len >= 3 ? Be16(pdu + 1) : -1;
  const bool write =
      function == MODBUS_FC_WRITE_SINGLE_REGISTER || function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS;
  std::vector<std::uint16_t> values;
  int count = 0;
  if (function == MODBUS_FC_WRITE_SINGLE_REGISTER && pdu_len >= 5) {
    values.push_back(static_cast<std::uint16_t>(Be16(pdu + 3)));
    count = 1;
  } else if (function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS && pdu_len >= 6) {
    count = Be16(pdu + 3);
    for (int i = 0; i < count && 6 + 2 * i + 1 < pdu_len; ++i) {
      values.push_back(static_cast<std::uint16_t>(Be16(pdu + 6 + 2 * i)));
    }
  } else if (pdu_len >= 5) {
    count = Be16(pdu + 3);
  }
  const bool admin = addr >= kAdminBase && addr + count <= kAdminBase + kAdminCount;
  // Exception mode answers everything but the admin block (so it can be switched off).
  const int exc = exception_code_.load();
  if (exc != 0 && !admin) return exc;
  if (function != MODBUS_FC_READ_HOLDING_REGISTERS && function != MODBUS_FC_READ_INPUT_REGISTERS &&
      !write) {
    return MODBUS_EXCEPTION_ILLEGAL_FUNCTION;
  }
  std::lock_guard lock(mu_);
  // The lease and the watchdog at this request's time, so that a lapse the physics thread
  // has not seen yet is applied before the request (and the status it reads is current).
  controller_.CheckWatchdog(WallNow());
  if (admin && function != MODBUS_FC_READ_INPUT_REGISTERS) {
    if (write) {
      for (std::size_t i = 0; i < values.size(); ++i) {
        admin_[static_cast<std::size_t>(addr - kAdminBase) + i] = values[i];
      }
      if (options_.admin_write) {
        const Status s = options_.admin_write(addr, values, controller_);
        if (!s.ok()) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      }
    }
    std::copy(admin_.begin(), admin_.end(), map->tab_registers + kAdminBase);
    return 0;
  }
  if (function == MODBUS_FC_READ_HOLDING_REGISTERS && addr + count > rm::kHoldingCount) {
    return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
  }
  if (write) {
    const Status s = controller_.WriteHoldingRegisters(addr, values, WallNow());
    if (!s.ok()) {
      return addr + static_cast<int>(values.size()) > rm::kHoldingCount
                 ? MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS
                 : MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
    }
  }
  // Refresh the mapping from the controller; modbus_reply range-checks input-register reads
  // against it (exception 02 beyond 287). Both ranges are the whole map: cannot fail.
  static_cast<void>(controller_.ReadInputRegisters(
      0, std::span(map->tab_input_registers, rm::kInStatusBase + rm::kStatusCount)));
  static_cast<void>(
      controller_.ReadHoldingRegisters(0, std::span(map->tab_registers, rm::kHoldingCount)));
  return 0;
}

void TableStation::ServerLoop(std::stop_token stop) {
  ModbusCtx m;
  m.ctx = modbus_new_tcp(options_.host.c_str(), port_);
  // The mapping only formats replies; HandleRequest range-checks every request first.
  m.map = modbus_mapping_new_start_address(0, 0, 0, 0, 0, kAdminBase + kAdminCount, 0,
                                           rm::kInStatusBase + rm::kStatusCount);
  if (!m.ctx || !m.map) return;
  const int header = modbus_get_header_length(m.ctx);
  std::vector<int> clients;
  std::vector<std::uint8_t> query(MODBUS_TCP_MAX_ADU_LENGTH);
  auto close_client = [&](int fd) {
    ::close(fd);
    clients.erase(std::remove(clients.begin(), clients.end(), fd), clients.end());
    clients_ = static_cast<int>(clients.size());
    if (clients.empty()) {
      std::lock_guard lock(mu_);
      controller_.OnAllClientsDisconnected();
    }
  };
  while (!stop.stop_requested()) {
    if (drop_connections_.exchange(false)) {
      while (!clients.empty()) close_client(clients.back());
    }
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(listen_fd_, &rd);
    int max_fd = listen_fd_;
    for (int fd : clients) {
      FD_SET(fd, &rd);
      max_fd = std::max(max_fd, fd);
    }
    timeval tv{0, 20000};  // wake up to notice stop and drop requests
    const int ready = ::select(max_fd + 1, &rd, nullptr, nullptr, &tv);
    if (ready <= 0) continue;
    if (FD_ISSET(listen_fd_, &rd)) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        clients.push_back(fd);
        clients_ = static_cast<int>(clients.size());
      }
    }
    for (int fd : std::vector<int>(clients)) {
      if (!FD_ISSET(fd, &rd)) continue;
      modbus_set_socket(m.ctx, fd);
      const int rc = modbus_receive(m.ctx, query.data());
      if (rc <= 0) {  // closed, or a malformed frame: drop the client
        if (rc < 0) close_client(fd);
        continue;
      }
      const int exc = HandleRequest(query.data() + header, rc - header, m.map);
      if (exc != 0) {
        modbus_reply_exception(m.ctx, query.data(), static_cast<unsigned>(exc));
      } else {
        modbus_reply(m.ctx, query.data(), rc, m.map);
      }
    }
  }
  while (!clients.empty()) close_client(clients.back());
}

}  // namespace gyrocal::sim
