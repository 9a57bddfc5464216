// Store: the durable state of the calibration service (docs/storage.md).
//
// One interface, several back ends (SQLite now, PostgreSQL later) that pass the same test
// suite (storage/store_test_suite.h); nothing here depends on an SQL dialect.
//
// Contracts common to every call:
// - Every mutating call runs in one transaction together with its hash-chained audit
//   entry (who = ctx.actor, why = ctx.reason, when = ctx.now_us): either both are
//   committed or neither.
// - The store never reads a clock; time comes from Context or explicit arguments.
// - Errors: INVALID_ARGUMENT for malformed input (names the field); NOT_FOUND for an
//   unknown id; ALREADY_EXISTS for a duplicate unique key; FAILED_PRECONDITION for an
//   operation the current state forbids (invalid job transition, immutable record);
//   ABORTED when a job write carries a stale fence (epoch or owner no longer current, or
//   the lease has expired); UNAVAILABLE / INTERNAL / DATA_LOSS for storage failures.
// - Results, blobs, metrics and audit entries are immutable; a correction is a new
//   result whose `supersedes` names the old one.
//
// Thread-safety: every method may be called from any thread concurrently.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/storage/types.h"

namespace gyrocal::storage {

// One blob written as its bytes arrive (Store::BeginBlob), for content too large to hold in
// memory: the bytes are hashed as they are appended and go to a temporary file that is not a
// blob (no reader sees it, and a restart of the writing process removes it). Finish makes the
// file durable under its hash and records it exactly as PutBlob of the same bytes would (same
// hash, row and audit entry; the existing record when the content is stored already). A
// writer destroyed without a successful Finish removes its temporary and leaves no row.
//
// Lifetime: a writer must not outlive the store that began it.
// Thread-safety: one thread at a time per writer; distinct writers are independent.
class BlobWriter {
 public:
  virtual ~BlobWriter() = default;
  // Appends `bytes` (buffered: small pieces are fine). An error of the file (a full or
  // failing disk: RESOURCE_EXHAUSTED, UNAVAILABLE) loses what was written: the writer is
  // spent and every later call returns that error.
  virtual Status Append(std::string_view bytes) = 0;
  // Bytes appended so far.
  virtual std::int64_t size() const = 0;
  // The blob of everything appended, durable before the call returns. When the file is
  // under its name but its row could not be written (a busy database), Finish may be called
  // again; an error of the file itself spends the writer. After success it returns the same
  // record again, and Append is FAILED_PRECONDITION.
  virtual Result<BlobInfo> Finish(const Context& ctx) = 0;
  // True once an error lost the bytes: nothing can be appended or finished any more.
  virtual bool spent() const = 0;
};

struct SubmitOutcome {
  Job job;
  bool created = false;  // false: the request id was seen before; `job` is the original
};

struct ClaimedJob {
  Job job;  // state running, lease set, epoch incremented
  Station station;
  ReferenceStandard reference;  // the station's current certificate at claim time
  JobFence fence() const { return {job.lease_owner, job.epoch}; }
};

struct JobFilter {
  std::optional<JobState> state;
  std::string station_id;     // empty: any
  std::string plan_id;        // empty: any
  std::int64_t after_id = 0;  // page token: ids greater than this
  int limit = 100;            // 1..1000
};

struct DutFilter {
  std::int64_t model_id = 0;  // 0: any
  std::int64_t after_id = 0;  // page token: ids greater than this
  int limit = 100;            // 1..1000
};

struct ResultFilter {
  std::int64_t dut_id = 0;    // 0: any
  std::int64_t model_id = 0;  // 0: any
  std::string job_type;       // empty: any (a correction without a job has no type)
  std::int64_t after_id = 0;  // page token: ids greater than this
  int limit = 100;            // 1..1000
};

class Store {
 public:
  virtual ~Store() = default;

  // --- DUT models and DUTs ---
  // INVALID_ARGUMENT: empty name/kind, channels < 1, or a bad spec limit (an empty metric
  // or one given twice, a bound not finite, lower > upper, a guard band whose multiple is
  // not finite and > 0, a multiple under simple acceptance); ALREADY_EXISTS: name taken. The limits
  // become the model's revision 1 (actor and reason from ctx).
  virtual Result<DutModel> CreateDutModel(const DutModel& model, const Context& ctx) = 0;
  // The model with its current spec limits and their revision number.
  virtual Result<DutModel> GetDutModel(std::int64_t id) = 0;
  // Replaces the model's spec limits by a new revision (the current one + 1), checked as
  // CreateDutModel checks them, audited `revise_spec_limits` with ctx.actor and ctx.reason.
  // Results already stored keep the revision they were judged against. INVALID_ARGUMENT: a
  // refused limit, or an empty ctx.reason (a revision says why); NOT_FOUND: unknown model;
  // FAILED_PRECONDITION: `base_revision` is not 0 and not the current revision (someone
  // revised the limits meanwhile). Returns the model with its new limits.
  virtual Result<DutModel> ReviseSpecLimits(std::int64_t model_id,
                                            const std::vector<SpecLimit>& limits,
                                            std::int64_t base_revision, const Context& ctx) = 0;
  // One revision of a model's limits; `revision` 0 is the current one. NOT_FOUND for an
  // unknown model or revision.
  virtual Result<SpecLimitRevision> GetSpecLimitRevision(std::int64_t model_id,
                                                         std::int64_t revision) = 0;
  virtual Result<std::vector<DutModel>> ListDutModels() = 0;
  // NOT_FOUND: unknown model; ALREADY_EXISTS: (model, serial) taken.
  virtual Result<Dut> CreateDut(std::int64_t model_id, const std::string& serial,
                                const Context& ctx) = 0;
  virtual Result<Dut> GetDut(std::int64_t id) = 0;
  virtual Result<Dut> FindDut(std::int64_t model_id, const std::string& serial) = 0;
  // Ascending id. INVALID_ARGUMENT: limit outside 1..1000.
  virtual Result<std::vector<Dut>> ListDuts(const DutFilter& filter) = 0;

  // --- Stations and reference standards ---
  // ALREADY_EXISTS: id taken. INVALID_ARGUMENT: empty id/kind, capabilities not a JSON
  // object.
  virtual Result<Station> CreateStation(const Station& station, const Context& ctx) = 0;
  virtual Result<Station> GetStation(const std::string& id) = 0;
  // Replaces kind, endpoint, job types and capabilities of an existing station (its
  // certificates stay); the audit entry records before and after. NOT_FOUND: unknown id;
  // FAILED_PRECONDITION: a job is running or analyzing on it; INVALID_ARGUMENT as Create.
  virtual Result<Station> UpdateStation(const Station& station, const Context& ctx) = 0;
  virtual Result<std::vector<Station>> ListStations() = 0;
  // NOT_FOUND: unknown station; ALREADY_EXISTS: certificate number taken;
  // INVALID_ARGUMENT: due_on_us <= calibrated_on_us.
  virtual Result<ReferenceStandard> AddReferenceStandard(const ReferenceStandard& ref,
                                                         const Context& ctx) = 0;
  // Newest first.
  virtual Result<std::vector<ReferenceStandard>> ListReferenceStandards(
      const std::string& station_id) = 0;
  // The station's current certificate at `now_us`. FAILED_PRECONDITION saying why when
  // none is valid (none registered, expired on ..., not yet valid).
  virtual Result<ReferenceStandard> CurrentReference(const std::string& station_id,
                                                     TimeUs now_us) = 0;
  // Every station with whether it can take a job now, and why not.
  virtual Result<std::vector<StationReadiness>> Readiness(TimeUs now_us) = 0;

  // --- Jobs ---
  // Idempotent by request id: a repeat with the same content returns the original job
  // (created = false); the same request id with different content is ALREADY_EXISTS.
  // NOT_FOUND: unknown DUT. INVALID_ARGUMENT: empty request id/type, parameters not a
  // JSON object.
  virtual Result<SubmitOutcome> SubmitJob(const NewJob& job, const Context& ctx) = 0;
  // Several SubmitJob in one transaction: all are stored (or found again by request id)
  // or none is; an error names jobs[i].
  virtual Result<std::vector<SubmitOutcome>> SubmitJobs(const std::vector<NewJob>& jobs,
                                                        const Context& ctx) = 0;
  virtual Result<Job> GetJob(std::int64_t id) = 0;
  virtual Result<std::vector<Job>> ListJobs(const JobFilter& filter) = 0;

  // In one transaction: picks the queued job that ranks first (jobs resuming on their
  // station first, then priority descending, then submission time, then id) for which a
  // station exists that lists the job type, is free (no running, analyzing or
  // interrupted job) and is certified at ctx.now_us, and whose DUT is free (a DUT is one
  // physical unit: no other job of it running, analyzing or interrupted); a job that
  // already has a station
  // (resumption) only goes back to that station. Sets it running on that station, with
  // lease_owner = owner, lease expiry now + lease_duration_us, attempts + 1, epoch + 1.
  // `stations` non-empty: only those stations are considered (the ones the caller serves),
  // so a job is never claimed for a station whose hardware the caller cannot drive.
  // nullopt when nothing can be claimed (see Readiness for why).
  virtual Result<std::optional<ClaimedJob>> ClaimNextJob(
      const std::string& owner, std::int64_t lease_duration_us, const Context& ctx,
      const std::vector<std::string>& stations = {}) = 0;
  // Extends the lease to now + lease_duration_us. ABORTED: stale fence or lease expired.
  virtual Result<Job> RenewLease(std::int64_t job_id, const JobFence& fence,
                                 std::int64_t lease_duration_us, const Context& ctx) = 0;
  // Running or analyzing jobs whose lease expired at or before now_us, oldest expiry first.
  virtual Result<std::vector<Job>> ExpiredLeases(TimeUs now_us) = 0;

  // Moves a job along the state machine:
  //   queued -> cancelled;  running -> analyzing | failed | cancelled | interrupted;
  //   analyzing -> completed | failed | cancelled | interrupted;
  //   interrupted -> queued (resume) | failed | cancelled.
  // (queued -> running only through ClaimNextJob.) A leased job (running/analyzing)
  // needs the current fence, else ABORTED; any other transition is FAILED_PRECONDITION.
  // `message` is kept on the job (e.g. the operator-actionable failure reason).
  virtual Result<Job> TransitionJob(std::int64_t job_id, const std::optional<JobFence>& fence,
                                    JobState to, const std::string& message,
                                    const Context& ctx) = 0;
  // The lease sweeper: running/analyzing -> interrupted when the lease has expired at
  // ctx.now_us and the epoch is still `epoch`. FAILED_PRECONDITION when the lease is
  // still valid; ABORTED when the epoch moved on.
  virtual Result<Job> InterruptExpired(std::int64_t job_id, std::int64_t epoch,
                                       const Context& ctx) = 0;
  // InterruptExpired and then interrupted -> queued with `queued_message`, in one
  // transaction (two audit entries): a crash between the two can no longer leave the job
  // interrupted. Errors as InterruptExpired.
  virtual Result<Job> RequeueExpired(std::int64_t job_id, std::int64_t epoch,
                                     const std::string& queued_message, const Context& ctx) = 0;
  // Hands a leased job back: running/analyzing -> interrupted (`why`) -> queued
  // (`queued_message`) in one transaction (two audit entries), so it resumes at its next
  // unfinished step. ABORTED: stale fence or lease expired.
  virtual Result<Job> HandBackJob(std::int64_t job_id, const JobFence& fence,
                                  const std::string& why, const std::string& queued_message,
                                  const Context& ctx) = 0;
  // queued/interrupted -> cancelled now; running/analyzing: records the request
  // (cancel_requested_at_us) for the worker to act on. FAILED_PRECONDITION when terminal.
  virtual Result<Job> RequestCancel(std::int64_t job_id, const Context& ctx) = 0;

  // Inserts or replaces step (job_id, index). Needs the job leased with `fence` (else
  // ABORTED); NOT_FOUND for an unknown blob hash.
  virtual Status PutJobStep(const JobStep& step, const JobFence& fence, const Context& ctx) = 0;
  virtual Result<std::vector<JobStep>> ListJobSteps(std::int64_t job_id) = 0;

  // --- Blobs ---
  // Stores `bytes` content-addressed (durable before the call returns); idempotent.
  virtual Result<BlobInfo> PutBlob(std::string_view bytes, const Context& ctx) = 0;
  // A writer of one blob whose bytes arrive in pieces (BlobWriter). Errors as PutBlob's
  // when its temporary cannot be created.
  virtual Result<std::unique_ptr<BlobWriter>> BeginBlob() = 0;
  // DATA_LOSS when the file is missing or its content no longer matches the hash.
  virtual Result<std::string> GetBlob(const std::string& hash) = 0;
  // The blob read in place (MappedBlob), its content checked against its hash first without
  // keeping it resident: NOT_FOUND for an unknown hash, DATA_LOSS as for GetBlob.
  virtual Result<MappedBlob> MapBlob(const std::string& hash) = 0;
  virtual Result<BlobInfo> GetBlobInfo(const std::string& hash) = 0;

  // --- Results and metrics ---
  // job_id != 0 and no `supersedes`: the job must be leased with `fence` (ABORTED if
  // stale). With `supersedes`: the old result must exist (NOT_FOUND); no fence needed.
  // NOT_FOUND for unknown DUT or blob hashes, or a `limits_revision` the DUT's model does not
  // have. INVALID_ARGUMENT: a verdict whose decision disagrees with its `pass`.
  // A job has at most one result that supersedes none (the schema refuses a second:
  // ALREADY_EXISTS); a correction is a new result that names the one it supersedes.
  virtual Result<StoredResult> AddResult(const NewResult& result,
                                         const std::optional<JobFence>& fence,
                                         const Context& ctx) = 0;
  // The end of a job that measured: AddResult(result, fence) (result.job_id is the job, no
  // `supersedes`) and the job's analyzing -> completed transition with `message`, in one
  // transaction, so a crash stores both or neither. Errors as AddResult and TransitionJob.
  virtual Result<StoredResult> CompleteJob(const NewResult& result, const JobFence& fence,
                                           const std::string& message, const Context& ctx) = 0;
  virtual Result<StoredResult> GetResult(std::int64_t id) = 0;
  virtual Result<std::vector<StoredResult>> ListResultsForJob(std::int64_t job_id) = 0;
  // Ascending id. INVALID_ARGUMENT: limit outside 1..1000.
  virtual Result<std::vector<StoredResult>> ListResults(const ResultFilter& filter) = 0;
  // One metric of one model over [from_us, to_us), oldest first, at most `limit` points.
  virtual Result<std::vector<MetricPoint>> QueryTrend(std::int64_t model_id,
                                                      const std::string& metric, TimeUs from_us,
                                                      TimeUs to_us, int limit) = 0;

  // --- Audit and verification ---
  virtual Result<std::vector<AuditEntry>> ListAudit(std::int64_t after_id, int limit) = 0;
  // Checks the storage's own integrity, the audit chain, every blob and every result.
  // A failed check is a problem in the report, not an error; errors mean the checks
  // could not run.
  virtual Result<VerifyReport> Verify() = 0;
};

}  // namespace gyrocal::storage
