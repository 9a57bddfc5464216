// Internals of JobEngine shared by job_engine.cc and job_run.cc.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "gyrocal/server/job_engine.h"

namespace gyrocal::server {

// A warning naming the steps between which the station's stream session changed (its
// acquisition restarted mid-job), or "" when every step came from one session.
std::string StreamRestartWarning(const std::vector<StepData>& steps);

// Commands stop and waits until the table reports rest, on the table's own (station) clock:
// at most `timeout_s` of station time, polling its status; `clock` bounds the wait too (ten
// times as long, in case the station's time stands still). "" when the table came to rest,
// else why not, for the job's message.
std::string StopAndWaitForRest(hardware::Turntable& table, Clock& clock, double timeout_s);

// A table that stopped itself with heartbeat_lost (register map §8) because this server's
// heartbeat did not reach it — the link dropped, the server was down, or the table answered
// its heartbeats with Modbus exceptions — is cleared once the connection answers again: that
// cause is gone while the connection heartbeats. Reads the status; in fault heartbeat_lost,
// sends reset_fault until the table accepts it (it refuses while its axes still brake), for
// at most `timeout_s` of station time (`clock` bounds it too, as in StopAndWaitForRest).
// Every other fault is left for an operator. The status read's error when it fails;
// FAILED_PRECONDITION naming the fault when the reset is still refused at the end.
Status ClearHeartbeatLost(hardware::Turntable& table, Clock& clock, double timeout_s,
                          const std::string& station_id);

struct JobEngine::Slot {
  StationEntry entry;
  Clock* clock = nullptr;     // the engine's
  double rest_timeout_s = 0;  // JobEngineOptions::rest_timeout_s
  std::mutex mu;              // held while a job (or recovery) uses the station
  // The table connection. Replaced only by the thread holding `mu`, under `table_mu`; the
  // station poller reads the status through a copy taken under `table_mu`.
  std::shared_ptr<hardware::Turntable> table;
  std::unique_ptr<hardware::Acquisition> acquisition;
  mutable std::mutex table_mu;
  StationState state;  // guarded by table_mu: as the poller and the jobs last saw it
  // Another client holds the table (state.problem says who): no job is claimed for the
  // station until this engine has connected to it and holds its lease again.
  std::atomic<bool> held_elsewhere{false};

  // Connects the table when there is none (holding `mu`).
  Status EnsureTable();
  // Creates whichever of table / acquisition is missing (holding `mu`).
  Status EnsureHardware();
  // Stops the table and waits for rest (StopAndWaitForRest, holding `mu`), connecting first
  // when there is no connection, then records its status: "" at rest, else why not (the
  // table could not be reached, the stop failed, rest did not come).
  std::string StopToRest();
  // Drops the table connection (holding `mu`): the next EnsureTable connects afresh.
  void DropTable();
  std::shared_ptr<hardware::Turntable> TableCopy() const;
  // Records a status read (or its failure) as the station's state at `now_us`. With an
  // entry.owner_id, a status naming another owner sets held_elsewhere (and the problem).
  void NoteStatus(const Result<hardware::TableStatus>& status, std::int64_t now_us);
  // Marks the table held by another client (`why` names it) or, with "", free again; logs
  // each change.
  void NoteHeldElsewhere(const std::string& why);
};

// A streaming step's rows on their way to its blob (ProcedureContext::StreamStep): the
// header when the window starts, then the samples as they arrive, through a
// storage::BlobWriter (job_run.cc). Destroyed before its blob is finished, it leaves no blob.
class StepStream final : public StepSink {
 public:
  explicit StepStream(storage::Store& store) : store_(store) {}
  Status Begin(const StepData& header) override;
  Status Rows(std::span<const double> values) override;
  // The blob, durable with its row, once every row the header announced was written. A row
  // that could not be stored may be finished again; see lost().
  Result<storage::BlobInfo> Finish(const storage::Context& ctx);
  // The recording's bytes are gone (a file error of the store, its first error in
  // failure()): the step must be measured again.
  bool lost() const { return !failure_.ok() || (blob_ && blob_->spent()); }
  const Status& failure() const { return failure_; }

 private:
  Status Note(Status s);  // `s`, its error kept as failure() when it is the first

  storage::Store& store_;
  std::unique_ptr<storage::BlobWriter> blob_;
  std::size_t channels_ = 0;
  std::size_t rows_announced_ = 0, rows_written_ = 0;
  std::string buffer_;
  Status failure_;
};

// One claimed job on its station, from claim to its end (job_run.cc).
class JobEngine::Run final : public ProcedureContext {
 public:
  Run(JobEngine& engine, storage::ClaimedJob claimed, Slot& slot, std::stop_token engine_stop);
  void Execute();

  // ProcedureContext
  hardware::Turntable& table() override { return *slot_.table; }
  hardware::Acquisition& acquisition() override { return *slot_.acquisition; }
  std::stop_token stop_token() const override { return stop_.get_token(); }
  void Activity(std::string text) override;
  void StepProgress(double done_s) override;
  StepSink* StreamStep() override;

 private:
  enum class Next { kContinue, kEnded };  // kEnded: the job's end is written (or abandoned)
  Next RunSteps();
  Result<StepData> RunStepWithRetry(int index, Next& next);
  Next Checkpoint(const StepData& d);
  Next Finish();
  Next OnStop();  // the job's stop was requested: lost lease, cancel or engine stop
  // The table stopped and confirmed at rest (StopAndWaitForRest): "" when it is, else why
  // not. Nothing for a job abandoned by the test hook (as if the process died).
  std::string EndAtRest();
  // A checkpoint that cannot be written: the table stopped, the job left interrupted with
  // `why` (its checkpointed steps kept) until the next startup's recovery queues it again.
  Next Suspend(const std::string& why);
  Next Fail(const std::string& message, int failed_step = -1);
  // The table is held by another client (`refused` is what it answered): the job is handed
  // back, queued with a message naming the owner, its checkpointed steps kept.
  Next HandBackToOwner(const Status& refused);
  bool Renew();  // false: the lease is lost (stop requested, nothing more is written)
  bool Abort(const Status& s);  // true when `s` is ABORTED: marks the lease lost
  void StopTable();
  // `s` (a failed attempt) is FAILED_PRECONDITION and the table is in fault heartbeat_lost.
  bool RefusedForHeartbeatLost(const Status& s);
  bool CancelRequested();
  void Monitor(std::stop_token st);
  std::string StepName(int index) const;
  void Publish();
  storage::Context Ctx(std::string reason) { return engine_.Ctx(std::move(reason)); }

  JobEngine& engine_;
  storage::ClaimedJob claimed_;
  storage::JobFence fence_;
  Slot& slot_;
  std::stop_token engine_stop_;
  std::stop_source stop_;
  std::atomic<bool> lost_{false}, cancel_{false};
  bool abandoned_ = false;  // the after_checkpoint hook simulated the process dying
  std::atomic<std::int64_t> last_renew_us_{0};
  std::unique_ptr<Procedure> proc_;
  // The steps' data for the analysis: measured in memory, or viewed in their mapped blobs.
  std::vector<StepData> data_;
  std::vector<std::string> hashes_;
  std::unique_ptr<StepStream> stream_;  // the current step's, when it streams
  std::string retries_;  // the current step's failed attempts, noted in its checkpoint row
  std::mutex progress_mu_;
  JobProgress progress_;
};

}  // namespace gyrocal::server
