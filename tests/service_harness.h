// ServiceHarness: `gyrocal sim` (one simulated rate table) and `gyrocal serve` as real child
// processes over a temp data directory, with C++ gRPC stubs, raw Modbus access to the table
// (status registers, the simulator's admin fault registers) and read access to the store, for
// the service-level crash and fault tests (service_crash_test.cc, service_fault_test.cc).
//
// Everything is on 127.0.0.1: the sim binds an ephemeral Modbus port (read from its station
// line), the server binds 127.0.0.1:0 (read from its "listening on" line), and the station id
// (so the DDS topic) carries the pid and a counter, so parallel tests never meet. DDS is pinned
// to loopback by the CYCLONEDDS_URI that ctest (or deploy/env.sh) sets.
//
// Thread-safety: one test thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/turntable.h"
#include "gyrocal/storage/store.h"
#include "gyrocal/v1/catalog.grpc.pb.h"
#include "gyrocal/v1/jobs.grpc.pb.h"
#include "gyrocal/v1/results.grpc.pb.h"
#include "tests/background_process.h"

namespace gyrocal::testing {

// Simulator admin holding registers (docs/modbus-register-map.md §6).
inline constexpr int kAdminDropConnections = 900;
inline constexpr int kAdminRaiseFault = 903;
inline constexpr int kAdminDropBlocks = 904;  // u32, two registers in one request

struct ServerSettings {
  int max_attempts = 3;
  double initial_backoff_s = 0.2;
  double max_backoff_s = 0.5;
  double lease_s = 3;
};

class ServiceHarness {
 public:
  ServiceHarness();   // creates the temp dir and the station id; check error()
  ~ServiceHarness();  // kills what still runs, removes the temp dir

  // Starts `gyrocal sim` (a rate_table with a fog-analog gyro at 200 Hz, 50-sample blocks)
  // on Modbus port `port` (0: any free port). A running simulator is replaced.
  Status StartSim(double speed, int port = 0);
  // Writes the server config and starts `gyrocal serve`; connects the stubs (waiting up to
  // 10 s for the channel to connect).
  Status StartServer(const ServerSettings& s);
  BackgroundProcess* server() { return server_.get(); }
  BackgroundProcess* sim() { return sim_.get(); }
  // Sends `sig` to the server and waits for its exit (SIGKILL: no wait for output).
  Result<ExitInfo> StopServer(int sig, std::chrono::milliseconds timeout);

  const std::string& dir() const { return dir_; }
  std::string data_dir() const { return dir_ + "/data"; }
  const std::string& station_id() const { return station_; }
  int modbus_port() const { return modbus_port_; }

  // gRPC (tokens: operator, qa, admin).
  std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token) const;
  static inline const std::string kOp = "svc-operator-token", kQa = "svc-qa-token",
                                  kAdmin = "svc-admin-token";
  v1::CatalogService::Stub& catalog() { return *catalog_; }
  v1::JobService::Stub& jobs() { return *jobs_; }
  v1::ResultService::Stub& results() { return *results_; }
  // A model (generous limit on rate.scale_factor) and one DUT of it; returns the DUT id.
  Result<std::string> MakeDut(const std::string& model_id, const std::string& serial);
  // Submits rate_scale_factor at ±each rate with `min_revolutions`; returns the job.
  Result<v1::Job> SubmitRateJob(const std::string& dut_id, const std::string& request_id,
                                const std::vector<double>& rates_dps, int min_revolutions);
  Result<v1::Job> GetJob(const std::string& job_id);
  // Polls GetJob every 50 ms until the job is in a final state or `timeout` passes.
  Result<v1::Job> WaitFinal(const std::string& job_id, std::chrono::milliseconds timeout);

  // Modbus on a fresh connection each call (closed before returning, so the test is never
  // the table's "last client"); a refused connection is retried for up to 10 s.
  Result<hardware::TableStatus> ReadTableStatus();
  Status WriteAdmin(int address, const std::vector<std::uint16_t>& values);

  // Opens the store of data_dir() (only while no server runs on it).
  Result<std::unique_ptr<storage::Store>> OpenStore();

  std::string error() const { return error_; }

 private:
  std::string dir_, station_, error_, address_;
  int modbus_port_ = 0;
  std::unique_ptr<BackgroundProcess> sim_, server_;
  std::unique_ptr<v1::CatalogService::Stub> catalog_;
  std::unique_ptr<v1::JobService::Stub> jobs_;
  std::unique_ptr<v1::ResultService::Stub> results_;
};

// True for COMPLETED, FAILED and CANCELLED.
bool IsFinal(v1::JobState s);

// The states a job went through, from its audit entries ("to" of each transition).
std::vector<std::string> JobStateHistory(storage::Store& store, std::int64_t job_id);

}  // namespace gyrocal::testing
