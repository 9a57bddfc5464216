// Private to gyrocal::storage: the SqliteStore class; the methods are spread over
// sqlite_store.cc (open, models, DUTs), sqlite_stations.cc, sqlite_jobs.cc, sqlite_steps.cc,
// sqlite_results.cc (blobs, results, trends), sqlite_blob_stream.cc (streamed and mapped
// blobs) and sqlite_verify.cc (audit reads, Verify).
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/storage/store.h"
#include "sqlite_db.h"

namespace gyrocal::storage::internal {

class SqliteStore final : public Store {
 public:
  SqliteStore(std::string data_dir, std::unique_ptr<Db> db)
      : data_dir_(std::move(data_dir)), db_(std::move(db)) {}
  Status Migrate();
  void set_blob_fault(std::function<int(std::string_view, const std::string&)> f) {
    blob_fault_ = std::move(f);
  }
  // SqliteStoreOptions::remove_stale_temporaries (sqlite_blob_stream.cc).
  Status RemoveStaleTemporaries();

  Result<DutModel> CreateDutModel(const DutModel& model, const Context& ctx) override;
  Result<DutModel> GetDutModel(std::int64_t id) override;
  Result<DutModel> ReviseSpecLimits(std::int64_t model_id, const std::vector<SpecLimit>& limits,
                                    std::int64_t base_revision, const Context& ctx) override;
  Result<SpecLimitRevision> GetSpecLimitRevision(std::int64_t model_id,
                                                 std::int64_t revision) override;
  Result<std::vector<DutModel>> ListDutModels() override;
  Result<Dut> CreateDut(std::int64_t model_id, const std::string& serial,
                        const Context& ctx) override;
  Result<Dut> GetDut(std::int64_t id) override;
  Result<Dut> FindDut(std::int64_t model_id, const std::string& serial) override;
  Result<std::vector<Dut>> ListDuts(const DutFilter& filter) override;
  Result<Station> CreateStation(const Station& station, const Context& ctx) override;
  Result<Station> GetStation(const std::string& id) override;
  Result<Station> UpdateStation(const Station& station, const Context& ctx) override;
  Result<std::vector<Station>> ListStations() override;
  Result<ReferenceStandard> AddReferenceStandard(const ReferenceStandard& ref,
                                                 const Context& ctx) override;
  Result<std::vector<ReferenceStandard>> ListReferenceStandards(
      const std::string& station_id) override;
  Result<ReferenceStandard> CurrentReference(const std::string& station_id, TimeUs now_us) override;
  Result<std::vector<StationReadiness>> Readiness(TimeUs now_us) override;

  Result<SubmitOutcome> SubmitJob(const NewJob& job, const Context& ctx) override;
  Result<std::vector<SubmitOutcome>> SubmitJobs(const std::vector<NewJob>& jobs,
                                                const Context& ctx) override;
  Result<Job> GetJob(std::int64_t id) override;
  Result<std::vector<Job>> ListJobs(const JobFilter& filter) override;
  Result<std::optional<ClaimedJob>> ClaimNextJob(
      const std::string& owner, std::int64_t lease_duration_us, const Context& ctx,
      const std::vector<std::string>& stations = {}) override;
  Result<Job> RenewLease(std::int64_t job_id, const JobFence& fence, std::int64_t lease_duration_us,
                         const Context& ctx) override;
  Result<std::vector<Job>> ExpiredLeases(TimeUs now_us) override;
  Result<Job> TransitionJob(std::int64_t job_id, const std::optional<JobFence>& fence, JobState to,
                            const std::string& message, const Context& ctx) override;
  Result<Job> InterruptExpired(std::int64_t job_id, std::int64_t epoch,
                               const Context& ctx) override;
  Result<Job> RequeueExpired(std::int64_t job_id, std::int64_t epoch,
                             const std::string& queued_message, const Context& ctx) override;
  Result<Job> HandBackJob(std::int64_t job_id, const JobFence& fence, const std::string& why,
                          const std::string& queued_message, const Context& ctx) override;
  Result<Job> RequestCancel(std::int64_t job_id, const Context& ctx) override;
  Status PutJobStep(const JobStep& step, const JobFence& fence, const Context& ctx) override;
  Result<std::vector<JobStep>> ListJobSteps(std::int64_t job_id) override;

  Result<BlobInfo> PutBlob(std::string_view bytes, const Context& ctx) override;
  Result<std::unique_ptr<BlobWriter>> BeginBlob() override;
  Result<std::string> GetBlob(const std::string& hash) override;
  Result<MappedBlob> MapBlob(const std::string& hash) override;
  Result<BlobInfo> GetBlobInfo(const std::string& hash) override;
  Result<StoredResult> AddResult(const NewResult& result, const std::optional<JobFence>& fence,
                                 const Context& ctx) override;
  Result<StoredResult> CompleteJob(const NewResult& result, const JobFence& fence,
                                   const std::string& message, const Context& ctx) override;
  Result<StoredResult> GetResult(std::int64_t id) override;
  Result<std::vector<StoredResult>> ListResultsForJob(std::int64_t job_id) override;
  Result<std::vector<StoredResult>> ListResults(const ResultFilter& filter) override;
  Result<std::vector<MetricPoint>> QueryTrend(std::int64_t model_id, const std::string& metric,
                                              TimeUs from_us, TimeUs to_us, int limit) override;

  Result<std::vector<AuditEntry>> ListAudit(std::int64_t after_id, int limit) override;
  Result<VerifyReport> Verify() override;

 private:
  friend class SqliteBlobWriter;  // Finish: its file and row under Write

  // Runs `body` in a write transaction under the mutex and returns once that transaction
  // has committed (durable: synchronous=FULL) or has been rolled back; a body that returns
  // an error leaves no trace. `body` returns Status or Result<T>.
  //
  // Group commit: calls that arrive while another transaction commits wait in a queue; the
  // next committer runs each queued body in its own SAVEPOINT inside one BEGIN IMMEDIATE ...
  // COMMIT, in arrival order, so one fsync makes all of them durable. Every body still sees
  // the writes of the bodies before it (audit chain, dense ids). A body runs on whichever
  // thread commits its batch: it must not depend on the calling thread.
  template <typename F>
  auto Write(F&& body) -> decltype(body()) {
    using R = decltype(body());
    std::optional<R> out;
    PendingWrite w;
    w.run = [&]() -> Status {
      out.emplace(body());
      return StatusOf(*out);
    };
    RunWrite(&w);
    if (!out || (out->ok() && !w.status.ok())) return R(w.status);  // the commit failed
    return std::move(*out);
  }

  struct PendingWrite {
    std::function<Status()> run;
    Status status;      // the body's, or the commit's when that failed
    bool done = false;  // guarded by queue_mu_
  };
  static Status StatusOf(const Status& s) { return s; }
  template <typename T>
  static Status StatusOf(const Result<T>& r) {
    return r.status();
  }
  // Queues `w` and returns when its batch is done (see Write).
  void RunWrite(PendingWrite* w);
  // One transaction for `batch`, under mu_.
  void CommitBatch(const std::vector<PendingWrite*>& batch);

  // Appends an audit entry (inside the caller's write transaction).
  Status Audit(std::string_view action, std::string_view entity_type, std::string_view entity_id,
               std::string details_json, const Context& ctx);

  // Row loaders; the caller holds mu_.
  Result<DutModel> LoadModel(std::int64_t id);  // with its current spec limits
  Result<std::vector<SpecLimit>> LoadSpecLimits(std::int64_t model_id, std::int64_t revision);
  // Inside a Write: revision `revision` of the model's limits (checked), by ctx's actor and
  // reason.
  Status InsertSpecLimitRevision(std::int64_t model_id, std::int64_t revision,
                                 const std::vector<SpecLimit>& limits, const Context& ctx);
  Result<Station> LoadStation(const std::string& id);
  Result<Job> LoadJob(std::int64_t id);
  Result<std::vector<Job>> LoadJobs(Stmt& s);
  Result<StoredResult> LoadResult(std::int64_t id);
  // Inside a Write: the row of blob `hash`, if there is one.
  Result<std::optional<BlobInfo>> FindBlob(const std::string& hash);
  // Inside a Write, once the file is durable under its hash: the blob's row and its audit
  // entry.
  Result<BlobInfo> InsertBlob(const std::string& hash, std::int64_t size_bytes, const Context& ctx);
  // SubmitJob's body, inside a Write (checked input).
  Result<SubmitOutcome> InsertJob(const NewJob& job, const Context& ctx);
  // AddResult's body, inside a Write; `verdicts_text` is the checked verdicts JSON.
  Result<StoredResult> InsertResult(const NewResult& r, const std::string& verdicts_text,
                                    const std::optional<JobFence>& fence, const Context& ctx);
  // InterruptExpired's body, inside a Write.
  Result<Job> InterruptExpiredBody(std::int64_t job_id, std::int64_t epoch, const Context& ctx);
  // TransitionJob's body, inside a Write.
  Result<Job> TransitionBody(std::int64_t job_id, const std::optional<JobFence>& fence, JobState to,
                             const std::string& message, const Context& ctx);
  Result<std::optional<ReferenceStandard>> LoadCurrentReference(const std::string& station_id,
                                                                TimeUs now_us, std::string* why);
  // ABORTED unless `job` is running/analyzing under `fence` with an unexpired lease.
  static Status CheckFence(const Job& job, const JobFence& fence, TimeUs now_us);
  Result<Job> SetJobState(const Job& job, JobState to, const std::string& message,
                          const Context& ctx, std::string_view action);

  std::string blob_root() const { return data_dir_ + "/blobs"; }

  std::string data_dir_;
  std::function<int(std::string_view, const std::string&)> blob_fault_;  // SqliteStoreOptions
  std::mutex mu_;
  std::unique_ptr<Db> db_;
  // Group commit (Write): queued writes and whether a batch is being committed.
  std::mutex queue_mu_;
  std::condition_variable queue_cv_;
  std::vector<PendingWrite*> queue_;
  bool committing_ = false;
};

}  // namespace gyrocal::storage::internal
