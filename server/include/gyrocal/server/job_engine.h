// JobEngine: claims jobs from the Store and runs them on their stations (the life of a job,
// the threads and the invariants: docs/architecture.md §3–§5).
//
// A claimed job: MakeProcedure(type, params, station) → for each step, either reuse its
// checkpoint (a `done` step row whose blob decodes; a resumed job) or RunStep with retries,
// then PutBlob + PutJobStep (the checkpoint) before the next step → analyzing → Analyze →
// AddResult (analysis JSON, metrics, software version, the station's certificate at claim
// time, the steps' blob hashes in step order, one verdict per spec limit of the DUT's model
// whose metric the job reports) → completed. A metric outside its limit is a FAIL verdict
// of a completed job, not an error.
//
// Leases: the claim takes a lease of `lease_duration`; it is renewed after every step and,
// while the job runs, every `heartbeat_period` (by a per-job monitor thread that also polls
// the job for a cancel request every `poll_period`). Every time and every wait of the engine
// is the Clock's: with a ManualClock the monitor, idle workers and the lease sweeper poll only
// as the test moves the clock, and a retry's backoff costs no real time (clock.h). A renewal
// or a fenced write that fails ABORTED means another owner has the job: the engine stops the
// job at once and writes nothing more, neither to the store nor to the table.
//
// Failures of a step: the table is stopped; UNAVAILABLE, DEADLINE_EXCEEDED, DATA_LOSS and
// ABORTED are retried (a fresh table connection after UNAVAILABLE) after a capped
// exponential backoff with full jitter, up to max_attempts_per_step; any other code
// (INVALID_ARGUMENT, FAILED_PRECONDITION, ...) fails the job at once. The job's message
// names the step (number and description), the error, and the attempts made. The failed
// step's row is written with state `failed` and that message.
//
// Cancel: a Store::RequestCancel on a running job is seen between windows (before each
// step) and by the monitor within `poll_period`, which requests stop on the token the
// procedure's context hands to AcquireWindow; the table is stopped and the job ends
// cancelled. Stop() of the engine while a job runs stops the table and hands the job
// back: interrupted, then queued, so it resumes at its next unfinished step.
//
// Progress: kept in memory and read through Progress() (not written to the store: a
// transition per activity would flood the audit log). The ETA is the sum of the plan's
// estimated station seconds for the current step and the ones after it.
//
// Thread-safety: RunOnce, Recover and Progress may be called from any thread; Start/Stop
// from one controlling thread. The engine assumes it serves every station of the store
// (one server per store); a job claimed for a station it does not know is marked
// interrupted with a message saying so.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/acquisition.h"
#include "gyrocal/hardware/turntable.h"
#include "gyrocal/server/clock.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

struct RetryPolicy {
  int max_attempts_per_step = 3;  // including the first
  std::chrono::microseconds initial_backoff{std::chrono::seconds(1)};
  std::chrono::microseconds max_backoff{std::chrono::seconds(60)};
  double multiplier = 2;
  std::uint64_t seed = 0;  // jitter RNG seed; 0: from std::random_device
};

// The delay before retry `attempt` (1 = the first retry): uniform in
// [0, min(max_backoff, initial_backoff · multiplier^(attempt-1))] (full jitter).
std::chrono::microseconds BackoffDelay(const RetryPolicy& policy, int attempt,
                                       std::mt19937_64& rng);

using ProcedureFactory = std::function<Result<std::unique_ptr<Procedure>>(
    std::string_view type, const nlohmann::json& params, const StationContext& station)>;

struct JobEngineOptions {
  std::string owner = "server";  // lease owner id; the audit actor is "engine:<owner>"
  std::chrono::microseconds lease_duration{std::chrono::seconds(60)};
  std::chrono::microseconds heartbeat_period{std::chrono::seconds(10)};
  std::chrono::milliseconds poll_period{200};  // on the Clock: cancel checks, idle workers
  RetryPolicy retry;
  std::string software_version;     // empty: the build's version
  ProcedureFactory make_procedure;  // empty: MakeProcedure
  // Test hook, called after step `index` of a job was checkpointed and its lease renewed;
  // returning false makes the engine abandon the job at once as if the process died (no
  // store write, no table command; the lease is left to expire).
  std::function<bool(std::int64_t job_id, int index)> after_checkpoint;
};

struct StationEntry {
  StationContext context;  // `certificate` is replaced by the certificate at claim time
  // Called when the engine first needs the station's hardware and again after a step
  // failed UNAVAILABLE (a fresh connection). Errors count as a failure of the step.
  std::function<Result<std::unique_ptr<hardware::Turntable>>()> make_table;
  std::function<Result<std::unique_ptr<hardware::Acquisition>>()> make_acquisition;
  // False: the station's table could not be reached yet (its capabilities are unknown); the
  // engine claims no job for it until SetStationAvailable.
  bool available = true;
};

struct JobProgress {
  std::int64_t job_id = 0;
  std::string station_id;
  storage::JobState state = storage::JobState::kRunning;
  int step = 0;          // 1-based step being run (steps when analysing)
  int steps = 0;         // number of steps of the plan
  std::string activity;  // what the table is doing (the procedure's Activity text)
  double eta_s = 0;      // estimated station seconds left
  int attempt = 1;       // attempt of the current step
};

class JobEngine {
 public:
  // `store` and `clock` must outlive the engine. Stations are keyed by their store id.
  JobEngine(storage::Store& store, Clock& clock, std::map<std::string, StationEntry> stations,
            JobEngineOptions options = {});
  ~JobEngine();  // Stop()
  JobEngine(const JobEngine&) = delete;
  JobEngine& operator=(const JobEngine&) = delete;

  // Startup recovery: every job whose lease has expired is interrupted, its station's table
  // stopped, and the job queued again (it resumes at its next unfinished step). Returns
  // the ids handled; store errors are returned (ABORTED for a job someone else moved on is
  // skipped, not an error).
  Result<std::vector<std::int64_t>> Recover();

  // Claims one job and runs it to its end (completed, failed, cancelled, or given up after
  // losing its lease). Returns the job id, or nullopt when nothing could be claimed. Store
  // errors of the claim itself are returned; everything after the claim ends in the job's
  // state.
  Result<std::optional<std::int64_t>> RunOnce();

  // A station that was unavailable at construction has been reached: `context` (with its
  // capabilities) replaces its entry's, and the engine claims jobs for it from now on.
  // NOT_FOUND for a station the engine was not built with. Any thread.
  Status SetStationAvailable(const std::string& station_id, StationContext context);
  // The stations the engine claims jobs for now.
  std::vector<std::string> AvailableStations() const;

  // One worker thread per station, each claiming and running jobs until Stop(), and a lease
  // sweeper that runs Recover() every lease_duration / 2 (a job whose owner died inside its
  // lease, e.g. kill -9 and a quick restart, resumes once the lease expires).
  void Start();
  void Stop();

  std::vector<JobProgress> Progress() const;
  std::optional<JobProgress> Progress(std::int64_t job_id) const;

 private:
  struct Slot;  // a station's entry, hardware and lock
  class Run;    // one claimed job
  Result<std::optional<std::int64_t>> RunOnce(std::stop_token stop);
  storage::Context Ctx(std::string reason);
  void SetProgress(const JobProgress& p);
  void ClearProgress(std::int64_t job_id);

  storage::Store& store_;
  Clock& clock_;
  JobEngineOptions options_;
  std::map<std::string, std::unique_ptr<Slot>> slots_;
  mutable std::mutex served_mu_;
  std::vector<std::string> served_;  // available slots: the only stations claimed for
  std::mutex rng_mu_;
  std::mt19937_64 rng_;
  mutable std::mutex progress_mu_;
  std::map<std::int64_t, JobProgress> progress_;
  std::vector<std::jthread> workers_;
};

}  // namespace gyrocal::server
