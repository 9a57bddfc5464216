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

struct JobEngine::Slot {
  StationEntry entry;
  std::mutex mu;  // held while a job (or recovery) uses the station
  std::unique_ptr<hardware::Turntable> table;
  std::unique_ptr<hardware::Acquisition> acquisition;
  // Creates whichever of table / acquisition is missing.
  Status EnsureHardware();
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

 private:
  enum class Next { kContinue, kEnded };  // kEnded: the job's end is written (or abandoned)
  Next RunSteps();
  Result<StepData> RunStepWithRetry(int index, Next& next);
  Next Checkpoint(const StepData& d);
  Next Finish();
  Next OnStop();  // the job's stop was requested: lost lease, cancel or engine stop
  Next Fail(const std::string& message, int failed_step = -1);
  bool Renew();  // false: the lease is lost (stop requested, nothing more is written)
  bool Abort(const Status& s);  // true when `s` is ABORTED: marks the lease lost
  void StopTable();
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
  std::atomic<std::int64_t> last_renew_us_{0};
  std::unique_ptr<Procedure> proc_;
  std::vector<StepData> data_;
  std::vector<std::string> hashes_;
  std::string retries_;  // the current step's failed attempts, noted in its checkpoint row
  std::mutex progress_mu_;
  JobProgress progress_;
};

}  // namespace gyrocal::server
