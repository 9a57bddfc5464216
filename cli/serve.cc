// gyrocal serve: the gRPC server (docs/server.md) until SIGINT/SIGTERM.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "cli/commands.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/io/atomic_file.h"
#include "gyrocal/server/grpc_server.h"
#include "gyrocal/server/serve_config.h"
#include "gyrocal/storage/sqlite_store.h"

namespace gyrocal::cli {
namespace {

// The stations as the API sees them; a prober thread marks a station reachable when its
// table answers after startup.
struct LiveStations {
  std::mutex mu;
  std::vector<server::ApiStation> api;
};

constexpr auto kProbePeriod = std::chrono::seconds(5);

// One server per data directory (the embedded store has a single writer): an exclusive
// flock on DIR/serve.lock, held until the process exits, with the holder's pid inside.
Result<int> LockDataDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string path = dir + "/serve.lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return UnavailableError(fmt::format("cannot open {}: {}", path, std::strerror(errno)));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {0};
    const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
    ::close(fd);
    return FailedPreconditionError(fmt::format(
        "data directory {} is in use by another gyrocal serve (pid {}); stop it first, or "
        "give this one another data_dir",
        dir, n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : "unknown"));
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
    spdlog::warn("serve: cannot write the pid into {}", path);
  }
  return fd;
}

// The owner id this server claims its tables under (docs/modbus-register-map.md §9,
// docs/server.md "One owner per table"): DATA_DIR/owner_id, 16 hex digits, written once
// (random, durably) on the first start. Stable per data directory, so that a server
// restarted after a crash takes its tables back at once instead of waiting out its old
// lease; two servers have two data directories, hence two ids.
Result<std::uint64_t> LoadOwnerId(const std::string& dir) {
  const std::string path = dir + "/owner_id";
  if (std::ifstream in(path); in) {
    std::string text;
    in >> text;
    std::uint64_t id = 0;
    const char* b = text.data();
    const char* e = b + text.size();
    if (text.rfind("0x", 0) == 0) b += 2;
    const auto [p, ec] = std::from_chars(b, e, id, 16);
    if (ec != std::errc() || p != e || id == 0) {
      return DataLossError(fmt::format(
          "{}: not an owner id ('{}'); expected 16 hex digits, e.g. 0x3f2a9c0d11e4b705 (delete "
          "the file to make a new one)",
          path, text));
    }
    return id;
  }
  const std::uint64_t id = hardware::RandomOwnerId();
  GYROCAL_ASSIGN_OR_RETURN(io::AtomicFileWriter w, io::AtomicFileWriter::Create(path));
  GYROCAL_RETURN_IF_ERROR(w.Append(hardware::FormatOwnerId(id) + "\n"));
  GYROCAL_RETURN_IF_ERROR(w.Commit());
  return id;
}

// Until every station answered (or stop): reads the capabilities of the stations that
// could not be reached at startup and hands each one that answers to the engine and the API.
void ProbeStations(std::stop_token stop, const server::ServeConfig& cfg,
                   std::vector<std::string> pending, std::uint64_t owner_id,
                   server::JobEngine& engine, LiveStations& live) {
  while (!pending.empty()) {
    for (auto t = std::chrono::steady_clock::now() + kProbePeriod;
         std::chrono::steady_clock::now() < t;) {
      if (stop.stop_requested()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    for (auto id = pending.begin(); id != pending.end();) {
      const auto s = std::find_if(cfg.stations.begin(), cfg.stations.end(),
                                  [&](const server::ServeStation& x) { return x.id == *id; });
      Result<server::StationTable> table = server::ReadStationTable(*s, owner_id);
      if (!table.ok()) {
        ++id;
        continue;
      }
      const hardware::Capabilities* caps = &table->capabilities;
      const double rate_hz = server::ReadSampleRateOrUnknown(*s);
      server::StationContext ctx;
      {
        std::lock_guard l(live.mu);
        for (server::ApiStation& a : live.api) {
          if (a.context.station_id != *id) continue;
          a.context.capabilities = *caps;
          a.context.sample_rate_hz = rate_hz;
          a.reachable = true;
          ctx = a.context;
        }
      }
      if (Status st = engine.SetStationAvailable(*id, ctx, table->held_by); !st.ok()) {
        spdlog::error("station {}: {}", *id, st.ToString());
      } else {
        std::printf("gyrocal serve: station %s (%s) reachable at %s:%d; it takes jobs now\n",
                    id->c_str(), caps->model.c_str(), s->modbus_host.c_str(), s->modbus_port);
        std::fflush(stdout);
      }
      id = pending.erase(id);
    }
  }
}

Status Run(const ServeArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(server::ServeConfig cfg, server::LoadServeConfig(a.config));
  if (!a.data_dir.empty()) cfg.data_dir = a.data_dir;
  if (cfg.data_dir.empty()) {
    return InvalidArgumentError(a.config + ": server.data_dir is required (or --data-dir)");
  }
  if (cfg.tokens.empty()) spdlog::warn("serve: no [[token]] configured; every call is refused");
  // Block the stop signals before any thread starts (see sim.cc).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  GYROCAL_ASSIGN_OR_RETURN(const int lock_fd, LockDataDir(cfg.data_dir));
  (void)lock_fd;  // held (open) until the process exits
  // The lock makes this process the directory's only writer: a streamed blob's temporary
  // left in it is a dead server's (docs/storage.md, "Blobs").
  storage::SqliteStoreOptions store_options;
  store_options.remove_stale_temporaries = true;
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<storage::Store> store,
                           storage::OpenSqliteStore(cfg.data_dir, std::move(store_options)));
  server::SystemClock clock;
  GYROCAL_RETURN_IF_ERROR(server::ProvisionStations(*store, cfg, clock));
  GYROCAL_ASSIGN_OR_RETURN(const std::uint64_t owner_id, LoadOwnerId(cfg.data_dir));
  spdlog::info("serve: claims its tables as owner {} ({}/owner_id)",
               hardware::FormatOwnerId(owner_id), cfg.data_dir);
  server::ServeStations stations = server::ConnectStations(cfg, owner_id);
  server::JobEngineOptions eo;
  eo.retry = cfg.retry;
  eo.lease_duration = std::chrono::microseconds(static_cast<std::int64_t>(cfg.lease_s * 1e6));
  eo.heartbeat_period = eo.lease_duration / 6;
  auto engine = std::make_unique<server::JobEngine>(*store, clock, std::move(stations.entries), eo);
  GYROCAL_ASSIGN_OR_RETURN(std::vector<std::int64_t> recovered, engine->Recover());
  if (!recovered.empty()) spdlog::info("serve: {} interrupted jobs queued again", recovered.size());

  server::GrpcServerOptions so;
  so.address = cfg.address;
  so.tokens = cfg.tokens;
  so.limits = cfg.limits;
  so.tls_cert_pem = cfg.tls_cert_pem;
  so.tls_key_pem = cfg.tls_key_pem;
  auto live = std::make_shared<LiveStations>();
  live->api = stations.api;
  const std::size_t n_stations = stations.api.size();
  Result<std::unique_ptr<server::GrpcServer>> srv = server::GrpcServer::Start(
      *store, engine.get(), clock,
      [live] {
        std::lock_guard l(live->mu);
        return live->api;
      },
      so);
  if (!srv.ok()) return srv.status();  // the engine never started: no job was claimed
  std::jthread prober(ProbeStations, std::cref(cfg), stations.unreachable, owner_id,
                      std::ref(*engine), std::ref(*live));
  std::printf("gyrocal serve: listening on %s (%s, data %s, %zu stations)\n",
              (*srv)->address().c_str(), cfg.tls_cert_pem.empty() ? "plaintext" : "TLS",
              cfg.data_dir.c_str(), n_stations);
  std::fflush(stdout);
  // Only now does the engine claim jobs: a job queued when the server (re)starts can be read
  // and cancelled through the API before it runs, and a server whose API cannot start never
  // moves a table (docs/server.md "Startup").
  engine->Start();
  while (true) {
    timespec tick{0, 200'000'000};
    const int sig = sigtimedwait(&stop_signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("serve: signal {}, stopping", sig);
      break;
    }
  }
  prober.request_stop();
  prober.join();
  (*srv)->Shutdown();
  engine->Stop();  // tables stopped, running jobs interrupted and queued again
  srv->reset();
  engine.reset();
  std::printf("gyrocal serve: stopped\n");
  return Status();
}

}  // namespace

int RunServe(const GlobalArgs&, const ServeArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
