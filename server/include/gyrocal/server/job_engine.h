// JobEngine: claims jobs from the Store and runs them on their stations (the life of a job,
// the threads and the invariants: docs/architecture.md §3–§5).
//
// A claimed job: MakeProcedure(type, params, station) → for each step, either reuse its
// checkpoint (a `done` step row whose blob decodes, read in place by MapBlob; a resumed job)
// or RunStep with retries, then PutBlob + PutJobStep (the checkpoint) before the next step; a
// step that streams (Allan's record: ProcedureContext::StreamStep) writes its rows to its
// blob as they arrive (BeginBlob), and its checkpoint finishes that blob and maps it for the
// analysis instead → the table is stopped and
// confirmed at rest → analyzing → Analyze → CompleteJob (in one transaction: the result with
// the analysis JSON, metrics, software version, the station's certificate at claim time, the
// steps' blob hashes in step order, one verdict per spec limit of the DUT's model whose
// metric the job reports; and the transition to completed). A metric outside its limit is a
// FAIL verdict of a completed job, not an error.
//
// Safe at every end: whenever a job leaves running or analyzing — completed, failed,
// cancelled, handed back, or its lease lost — the engine commands stop and waits until the
// table reports rest (mode idle, or its fault or emergency-stop mode) before it writes the
// job's final state; when the table cannot be reached or does not come to rest within
// `rest_timeout_s` of station time, the job's message says so.
//
// Leases: the claim takes a lease of `lease_duration`; it is renewed after every step and,
// while the job runs, every `heartbeat_period` (by a per-job monitor thread that also polls
// the job for a cancel request every `poll_period`). Every time and every wait of the engine
// is the Clock's: with a ManualClock the monitor, idle workers and the lease sweeper poll only
// as the test moves the clock, and a retry's backoff costs no real time (clock.h). A renewal
// or a fenced write that fails ABORTED means another owner has the job: the engine stops the
// table and writes nothing more to the store.
//
// Failures of a step: the table is stopped; UNAVAILABLE, DEADLINE_EXCEEDED, DATA_LOSS and
// ABORTED are retried (a fresh table connection after UNAVAILABLE) after a capped
// exponential backoff with full jitter, up to max_attempts_per_step; any other code
// (INVALID_ARGUMENT, FAILED_PRECONDITION, ...) fails the job at once, except a
// FAILED_PRECONDITION while the table is in fault heartbeat_lost (its command refused),
// which is retried too. Before every attempt a latched heartbeat_lost is cleared (the table
// stopped itself because heartbeats did not reach it; the connection answers now); every
// other fault is left for an operator. The job's message names the step (number and
// description), the error, and every earlier attempt's error. The failed step's row is
// written with state `failed` and that message.
//
// Checkpoints: a checkpoint write that fails (a busy database, a full or failing disk) is
// retried after the same backoff, up to `checkpoint_attempts` times; when it keeps failing
// the job is handed back (interrupted, then queued, with a message naming the error) and the
// steps already checkpointed are kept: a storage fault never fails the job. A streamed
// step's samples live only in its blob's file: a file error while it records or at its
// checkpoint loses them, so the job is left interrupted at once (no retry of the table's
// step nor of the checkpoint), and the step is measured again when the job resumes.
//
// Cancel: a Store::RequestCancel on a running job is seen between windows (before each
// step) and by the monitor within `poll_period`, which requests stop on the token the
// procedure's context hands to AcquireWindow; the table is stopped and the job ends
// cancelled. Stop() of the engine while a job runs stops the table and hands the job
// back (HandBackJob: interrupted, then queued, in one transaction), so it resumes at its next
// unfinished step.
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
  // On the Clock: how often the station poller reads each table's status (and connects a
  // table it has no connection to). 0: no poller (tests that drive RunOnce themselves).
  std::chrono::milliseconds status_period{500};
  RetryPolicy retry;
  // Station seconds a stopped table may take to report rest before the engine gives up
  // waiting (and says so in the job's message).
  double rest_timeout_s = 60;
  int checkpoint_attempts = 5;      // tries of a checkpoint write before the job is handed back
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
  // The owner id make_table's connections claim the table under (0: none). With it, a
  // status read that names another owner marks the station held elsewhere.
  std::uint64_t owner_id = 0;
  // Non-empty: another client held the table when the station was read (who, e.g. "turntable
  // at HOST:PORT is owned by 0x… (lease S s left)"). The engine claims no job for the
  // station until it has connected to the table itself (the station poller tries every
  // status_period); a connection refused FAILED_PRECONDITION (another owner) does the same.
  std::string held_by;
};

// A station's table as the engine last saw it (its station poller reads every table's
// status every `status_period`; the jobs' own reads are not needed for it).
struct StationState {
  std::string station_id;
  bool reachable = false;  // the engine holds a connection to the table that answers
  std::optional<hardware::TableStatus> status;  // the last status read (when reachable)
  std::int64_t read_at_us = 0;                  // Clock time of that read
  std::string problem;  // why the table cannot be used now (connection error, owner), or ""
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

  // Startup recovery: every job whose lease has expired, and every job left interrupted on
  // a station this engine serves, has its station's table stopped and is queued again (it
  // resumes at its next unfinished step; an expired lease is interrupted and queued in one
  // transaction, RequeueExpired). Returns the ids handled; store errors are returned
  // (ABORTED for a job someone else moved on is skipped, not an error).
  Result<std::vector<std::int64_t>> Recover();

  // Claims one job and runs it to its end (completed, failed, cancelled, or given up after
  // losing its lease). Returns the job id, or nullopt when nothing could be claimed. Store
  // errors of the claim itself are returned; everything after the claim ends in the job's
  // state.
  Result<std::optional<std::int64_t>> RunOnce();

  // A station that was unavailable at construction has been reached: `context` (with its
  // capabilities) replaces its entry's, and the engine claims jobs for it from now on (with
  // `held_by`, another client's lease: once the engine has connected to the table itself,
  // see StationEntry::held_by). NOT_FOUND for a station the engine was not built with. Any
  // thread.
  Status SetStationAvailable(const std::string& station_id, StationContext context,
                             const std::string& held_by = "");
  // The stations the engine claims jobs for now: available, and not held by another client.
  std::vector<std::string> AvailableStations() const;
  // Why a configured station takes no job now: not reachable yet, or its table held by
  // another client (naming the owner); "" when it can take jobs (or is not served).
  std::string StationProblem(const std::string& station_id) const;

  // One worker thread per station, each claiming and running jobs until Stop(), a lease
  // sweeper that runs Recover() every lease_duration / 2 (a job whose owner died inside its
  // lease, e.g. kill -9 and a quick restart, resumes once the lease expires), and the station
  // poller (status_period): it connects every available station's table and holds that
  // connection, so the table is heartbeated (and, with an owner id, owned) from the start.
  void Start();
  void Stop();

  // Every station's table as last seen, by station id order; a station the poller has not
  // read yet is not reachable and has no status.
  std::vector<StationState> StationStates() const;
  std::optional<StationState> GetStationState(const std::string& station_id) const;

  std::vector<JobProgress> Progress() const;
  std::optional<JobProgress> Progress(std::int64_t job_id) const;

 private:
  struct Slot;  // a station's entry, hardware and lock
  class Run;    // one claimed job
  Result<std::optional<std::int64_t>> RunOnce(std::stop_token stop);
  // Recover(); `left_interrupted` false (the lease sweeper): expired leases only, so that a
  // job suspended by a failing checkpoint is not retried in a loop before a restart.
  Result<std::vector<std::int64_t>> RecoverJobs(bool left_interrupted);
  // Stops the station's table and waits for rest (under its slot lock): "table stopped", or
  // why not.
  std::string StopStation(const std::string& station_id);
  storage::Context Ctx(std::string reason);
  void SetProgress(const JobProgress& p);
  void PollStations();                              // one round of the station poller
  std::vector<std::string> ServedStations() const;  // available, held elsewhere or not
  // BackoffDelay of the retry policy for `attempt`, drawn from the engine's generator.
  std::chrono::microseconds Backoff(int attempt);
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
