// SqliteStore: jobs — submit, claim, leases and fencing, the state machine, steps.
#include <nlohmann/json.hpp>

#include "gyrocal/common/utc_time.h"
#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

using nlohmann::json;

namespace {

constexpr const char* kJobColumns =
    "SELECT id, request_id, job_type, dut_id, parameters_json, priority, plan_id, state, "
    "station_id, attempts, lease_owner, lease_expires_at_us, epoch, submitted_by, "
    "submitted_at_us, updated_at_us, cancel_requested_at_us, message FROM jobs ";

Job ReadJob(const Stmt& q) {
  Job j;
  j.id = q.Int(0);
  j.request_id = q.Text(1);
  j.job_type = q.Text(2);
  j.dut_id = q.Int(3);
  j.parameters_json = q.Text(4);
  j.priority = static_cast<int>(q.Int(5));
  j.plan_id = q.Text(6);
  j.state = ParseJobState(q.Text(7)).value_or(JobState::kFailed);
  j.station_id = q.Text(8);
  j.attempts = static_cast<int>(q.Int(9));
  j.lease_owner = q.Text(10);
  j.lease_expires_at_us = q.IsNull(11) ? 0 : q.Int(11);
  j.epoch = q.Int(12);
  j.submitted_by = q.Text(13);
  j.submitted_at_us = q.Int(14);
  j.updated_at_us = q.Int(15);
  j.cancel_requested_at_us = q.OptInt(16);
  j.message = q.Text(17);
  return j;
}

bool Leased(JobState s) { return s == JobState::kRunning || s == JobState::kAnalyzing; }

bool Allowed(JobState from, JobState to) {
  using S = JobState;
  switch (from) {
    case S::kQueued:
      return to == S::kCancelled;
    case S::kRunning:
      return to == S::kAnalyzing || to == S::kFailed || to == S::kCancelled ||
             to == S::kInterrupted;
    case S::kAnalyzing:
      return to == S::kCompleted || to == S::kFailed || to == S::kCancelled ||
             to == S::kInterrupted;
    case S::kInterrupted:
      return to == S::kQueued || to == S::kFailed || to == S::kCancelled;
    default:
      return false;  // terminal
  }
}

std::string Id(std::int64_t id) { return std::to_string(id); }

}  // namespace

Result<Job> SqliteStore::LoadJob(std::int64_t id) {
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare(std::string(kJobColumns) + "WHERE id = ?"));
  q->Bind(1, id);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return NotFoundError("job " + Id(id) + " not found");
  return ReadJob(*q);
}

Result<std::vector<Job>> SqliteStore::LoadJobs(Stmt& q) {
  std::vector<Job> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q.Step());
    if (!row) break;
    out.push_back(ReadJob(q));
  }
  return out;
}

Status SqliteStore::CheckFence(const Job& job, const JobFence& fence, TimeUs now_us) {
  if (!Leased(job.state)) {
    return AbortedError("job " + Id(job.id) + " is " + std::string(JobStateName(job.state)) +
                        ", not leased: the write of epoch " + std::to_string(fence.epoch) +
                        " is stale");
  }
  if (fence.epoch != job.epoch || fence.owner != job.lease_owner) {
    return AbortedError("job " + Id(job.id) + ": stale fence (owner '" + fence.owner + "', epoch " +
                        std::to_string(fence.epoch) + "); current owner '" + job.lease_owner +
                        "', epoch " + std::to_string(job.epoch));
  }
  if (job.lease_expires_at_us <= now_us) {
    return AbortedError("job " + Id(job.id) + ": lease expired at " +
                        FormatUtcUs(job.lease_expires_at_us));
  }
  return Status::Ok();
}

namespace {

Status CheckNewJob(const NewJob& nj) {
  if (nj.request_id.empty()) return InvalidArgumentError("request_id: must not be empty");
  if (nj.job_type.empty()) return InvalidArgumentError("job_type: must not be empty");
  const json p = json::parse(nj.parameters_json, nullptr, false);
  if (p.is_discarded() || !p.is_object()) {
    return InvalidArgumentError("parameters_json: must be a JSON object");
  }
  return Status::Ok();
}

}  // namespace

Result<SubmitOutcome> SqliteStore::SubmitJob(const NewJob& nj, const Context& ctx) {
  GYROCAL_RETURN_IF_ERROR(CheckNewJob(nj));
  return Write([&]() -> Result<SubmitOutcome> { return InsertJob(nj, ctx); });
}

Result<std::vector<SubmitOutcome>> SqliteStore::SubmitJobs(const std::vector<NewJob>& jobs,
                                                           const Context& ctx) {
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    GYROCAL_RETURN_IF_ERROR(CheckNewJob(jobs[i]).WithContext("jobs[" + std::to_string(i) + "]"));
  }
  // One body, one savepoint: an error in any job rolls back every job of the call.
  return Write([&]() -> Result<std::vector<SubmitOutcome>> {
    std::vector<SubmitOutcome> out;
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      Result<SubmitOutcome> o = InsertJob(jobs[i], ctx);
      if (!o.ok()) return o.status().WithContext("jobs[" + std::to_string(i) + "]");
      out.push_back(*std::move(o));
    }
    return out;
  });
}

Result<SubmitOutcome> SqliteStore::InsertJob(const NewJob& nj, const Context& ctx) {
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q,
                             db_->Prepare(std::string(kJobColumns) + "WHERE request_id = ?"));
    q->Bind(1, nj.request_id);
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (row) {
      Job j = ReadJob(*q);
      // Parameters compare as JSON values, not as text: 100 and 100.0 are the same parameter
      // (a server version may print numbers differently from the one that stored the job).
      if (j.job_type != nj.job_type || j.dut_id != nj.dut_id ||
          json::parse(j.parameters_json, nullptr, false) !=
              json::parse(nj.parameters_json, nullptr, false) ||
          j.priority != nj.priority || j.plan_id != nj.plan_id) {
        return AlreadyExistsError("request_id '" + nj.request_id +
                                  "' was used for a different job (" + Id(j.id) + ")");
      }
      return SubmitOutcome{std::move(j), false};
    }
  }
  {
    GYROCAL_ASSIGN_OR_RETURN(auto d, db_->Prepare("SELECT 1 FROM duts WHERE id = ?"));
    d->Bind(1, nj.dut_id);
    GYROCAL_ASSIGN_OR_RETURN(const bool row, d->Step());
    if (!row) return NotFoundError("DUT " + Id(nj.dut_id) + " not found");
  }
  GYROCAL_ASSIGN_OR_RETURN(
      auto ins, db_->Prepare("INSERT INTO jobs(request_id, job_type, dut_id, parameters_json, "
                             "priority, plan_id, state, submitted_by, submitted_at_us, "
                             "updated_at_us) VALUES (?,?,?,?,?,?,'queued',?,?,?)"));
  GYROCAL_RETURN_IF_ERROR(ins->Bind(1, nj.request_id)
                              .Bind(2, nj.job_type)
                              .Bind(3, nj.dut_id)
                              .Bind(4, nj.parameters_json)
                              .Bind(5, nj.priority)
                              .BindTextOrNull(6, nj.plan_id)
                              .Bind(7, ctx.actor)
                              .Bind(8, ctx.now_us)
                              .Bind(9, ctx.now_us)
                              .Run());
  const std::int64_t id = db_->LastInsertId();
  GYROCAL_RETURN_IF_ERROR(Audit("submit_job", "job", Id(id),
                                json{{"request_id", nj.request_id},
                                     {"job_type", nj.job_type},
                                     {"dut_id", nj.dut_id},
                                     {"priority", nj.priority},
                                     {"plan_id", nj.plan_id},
                                     {"parameters", json::parse(nj.parameters_json)}}
                                    .dump(-1, ' ', false, json::error_handler_t::replace),
                                ctx));
  GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(id));
  return SubmitOutcome{std::move(j), true};
}

Result<Job> SqliteStore::GetJob(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  return LoadJob(id);
}

Result<std::vector<Job>> SqliteStore::ListJobs(const JobFilter& f) {
  if (f.limit < 1 || f.limit > 1000) return InvalidArgumentError("limit: must be in 1..1000");
  std::lock_guard<std::mutex> lock(mu_);
  // One statement for every filter combination: a NULL parameter disables its clause.
  GYROCAL_ASSIGN_OR_RETURN(
      auto q, db_->Prepare(std::string(kJobColumns) +
                           "WHERE id > ?1 AND (?2 IS NULL OR state = ?2) AND (?3 IS NULL OR "
                           "station_id = ?3) AND (?4 IS NULL OR plan_id = ?4) ORDER BY id "
                           "LIMIT ?5"));
  q->Bind(1, f.after_id);
  if (f.state) {
    q->Bind(2, JobStateName(*f.state));
  } else {
    q->BindNull(2);
  }
  q->BindTextOrNull(3, f.station_id).BindTextOrNull(4, f.plan_id).Bind(5, f.limit);
  return LoadJobs(*q);
}

Result<std::optional<ClaimedJob>> SqliteStore::ClaimNextJob(
    const std::string& owner, std::int64_t lease_duration_us, const Context& ctx,
    const std::vector<std::string>& stations) {
  if (owner.empty()) return InvalidArgumentError("owner: must not be empty");
  if (lease_duration_us <= 0) return InvalidArgumentError("lease_duration_us: must be > 0");
  std::string served = "[]";  // JSON array of the station ids to consider; []: all
  if (!stations.empty()) {
    try {
      served = json(stations).dump();
    } catch (const json::exception&) {
      return InvalidArgumentError("stations: ids must be UTF-8");
    }
  }
  return Write([&]() -> Result<std::optional<ClaimedJob>> {
    std::int64_t job_id = 0;
    std::string station_id;
    {
      GYROCAL_ASSIGN_OR_RETURN(
          auto q,
          db_->Prepare(
              "SELECT j.id, t.station_id FROM jobs j "
              "JOIN station_job_types t ON t.job_type = j.job_type "
              "WHERE j.state = 'queued' "
              "AND (json_array_length(?2) = 0 OR t.station_id IN (SELECT value FROM "
              "json_each(?2))) "
              "AND (j.station_id IS NULL OR j.station_id = t.station_id) "
              "AND NOT EXISTS (SELECT 1 FROM jobs b WHERE b.station_id = t.station_id "
              "  AND b.state IN ('running', 'analyzing', 'interrupted')) "
              "AND NOT EXISTS (SELECT 1 FROM jobs d WHERE d.dut_id = j.dut_id AND d.id != j.id "
              "  AND d.state IN ('running', 'analyzing', 'interrupted')) "
              "AND EXISTS (SELECT 1 FROM reference_standards c WHERE c.station_id = "
              "  t.station_id AND c.calibrated_on_us <= ?1 AND c.due_on_us > ?1) "
              "ORDER BY (j.station_id IS NOT NULL) DESC, j.priority DESC, j.submitted_at_us, "
              "j.id, t.station_id LIMIT 1"));
      q->Bind(1, ctx.now_us).Bind(2, served);
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) return std::optional<ClaimedJob>();
      job_id = q->Int(0);
      station_id = q->Text(1);
    }
    GYROCAL_ASSIGN_OR_RETURN(
        auto up, db_->Prepare("UPDATE jobs SET state = 'running', station_id = ?, attempts = "
                              "attempts + 1, lease_owner = ?, lease_expires_at_us = ?, epoch = "
                              "epoch + 1, updated_at_us = ?, message = '' WHERE id = ? AND "
                              "state = 'queued'"));
    GYROCAL_RETURN_IF_ERROR(up->Bind(1, station_id)
                                .Bind(2, owner)
                                .Bind(3, ctx.now_us + lease_duration_us)
                                .Bind(4, ctx.now_us)
                                .Bind(5, job_id)
                                .Run());
    ClaimedJob c;
    GYROCAL_ASSIGN_OR_RETURN(c.job, LoadJob(job_id));
    GYROCAL_ASSIGN_OR_RETURN(c.station, LoadStation(station_id));
    std::string why;
    GYROCAL_ASSIGN_OR_RETURN(auto ref, LoadCurrentReference(station_id, ctx.now_us, &why));
    if (!ref) return InternalError("claimed station lost its certificate: " + why);
    c.reference = *ref;
    GYROCAL_RETURN_IF_ERROR(Audit("claim_job", "job", Id(job_id),
                                  json{{"from", "queued"},
                                       {"to", "running"},
                                       {"station_id", station_id},
                                       {"owner", owner},
                                       {"epoch", c.job.epoch},
                                       {"lease_expires_at_us", c.job.lease_expires_at_us},
                                       {"certificate", ref->certificate_number}}
                                      .dump(-1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return std::optional<ClaimedJob>(std::move(c));
  });
}

Result<Job> SqliteStore::RenewLease(std::int64_t job_id, const JobFence& fence,
                                    std::int64_t lease_duration_us, const Context& ctx) {
  if (lease_duration_us <= 0) return InvalidArgumentError("lease_duration_us: must be > 0");
  return Write([&]() -> Result<Job> {
    GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(job_id));
    GYROCAL_RETURN_IF_ERROR(CheckFence(j, fence, ctx.now_us));
    GYROCAL_ASSIGN_OR_RETURN(auto up, db_->Prepare("UPDATE jobs SET lease_expires_at_us = ?, "
                                                   "updated_at_us = ? WHERE id = ?"));
    GYROCAL_RETURN_IF_ERROR(
        up->Bind(1, ctx.now_us + lease_duration_us).Bind(2, ctx.now_us).Bind(3, job_id).Run());
    GYROCAL_RETURN_IF_ERROR(Audit("renew_lease", "job", Id(job_id),
                                  json{{"epoch", fence.epoch},
                                       {"owner", fence.owner},
                                       {"lease_expires_at_us", ctx.now_us + lease_duration_us}}
                                      .dump(-1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return LoadJob(job_id);
  });
}

Result<std::vector<Job>> SqliteStore::ExpiredLeases(TimeUs now_us) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(
      auto q, db_->Prepare(std::string(kJobColumns) + "WHERE state IN ('running', 'analyzing') AND "
                                                      "lease_expires_at_us <= ? ORDER BY "
                                                      "lease_expires_at_us, id"));
  q->Bind(1, now_us);
  return LoadJobs(*q);
}

Result<Job> SqliteStore::SetJobState(const Job& job, JobState to, const std::string& message,
                                     const Context& ctx, std::string_view action) {
  // Leaving the leased states drops the lease; the epoch stays so a stale writer still
  // fails its fence check.
  const bool keep_lease = Leased(to);
  GYROCAL_ASSIGN_OR_RETURN(
      auto up, db_->Prepare("UPDATE jobs SET state = ?, message = ?, updated_at_us = ?, "
                            "lease_owner = CASE WHEN ? THEN lease_owner ELSE NULL END, "
                            "lease_expires_at_us = CASE WHEN ? THEN lease_expires_at_us ELSE "
                            "NULL END WHERE id = ?"));
  GYROCAL_RETURN_IF_ERROR(up->Bind(1, JobStateName(to))
                              .Bind(2, message)
                              .Bind(3, ctx.now_us)
                              .Bind(4, keep_lease ? 1 : 0)
                              .Bind(5, keep_lease ? 1 : 0)
                              .Bind(6, job.id)
                              .Run());
  GYROCAL_RETURN_IF_ERROR(Audit(action, "job", Id(job.id),
                                json{{"from", JobStateName(job.state)},
                                     {"to", JobStateName(to)},
                                     {"epoch", job.epoch},
                                     {"message", message}}
                                    .dump(-1, ' ', false, json::error_handler_t::replace),
                                ctx));
  return LoadJob(job.id);
}

Result<Job> SqliteStore::TransitionBody(std::int64_t job_id, const std::optional<JobFence>& fence,
                                        JobState to, const std::string& message,
                                        const Context& ctx) {
  GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(job_id));
  if (fence) GYROCAL_RETURN_IF_ERROR(CheckFence(j, *fence, ctx.now_us));
  if (!Allowed(j.state, to)) {
    return FailedPreconditionError("job " + Id(job_id) + ": cannot go from " +
                                   std::string(JobStateName(j.state)) + " to " +
                                   std::string(JobStateName(to)));
  }
  if (Leased(j.state) && !fence) {
    return AbortedError("job " + Id(job_id) + " is leased: a write needs the current fence");
  }
  return SetJobState(j, to, message, ctx, "transition_job");
}

Result<Job> SqliteStore::TransitionJob(std::int64_t job_id, const std::optional<JobFence>& fence,
                                       JobState to, const std::string& message,
                                       const Context& ctx) {
  return Write([&]() -> Result<Job> { return TransitionBody(job_id, fence, to, message, ctx); });
}

Result<Job> SqliteStore::InterruptExpiredBody(std::int64_t job_id, std::int64_t epoch,
                                              const Context& ctx) {
  GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(job_id));
  if (j.epoch != epoch) {
    return AbortedError("job " + Id(job_id) + ": epoch is " + std::to_string(j.epoch) + ", not " +
                        std::to_string(epoch));
  }
  if (!Leased(j.state)) {
    return FailedPreconditionError("job " + Id(job_id) + " is " +
                                   std::string(JobStateName(j.state)) + ", not leased");
  }
  if (j.lease_expires_at_us > ctx.now_us) {
    return FailedPreconditionError("job " + Id(job_id) + ": lease valid until " +
                                   FormatUtcUs(j.lease_expires_at_us));
  }
  return SetJobState(
      j, JobState::kInterrupted,
      "lease of '" + j.lease_owner + "' expired at " + FormatUtcUs(j.lease_expires_at_us), ctx,
      "interrupt_expired");
}

Result<Job> SqliteStore::InterruptExpired(std::int64_t job_id, std::int64_t epoch,
                                          const Context& ctx) {
  return Write([&]() -> Result<Job> { return InterruptExpiredBody(job_id, epoch, ctx); });
}

Result<Job> SqliteStore::RequeueExpired(std::int64_t job_id, std::int64_t epoch,
                                        const std::string& queued_message, const Context& ctx) {
  return Write([&]() -> Result<Job> {
    GYROCAL_RETURN_IF_ERROR(InterruptExpiredBody(job_id, epoch, ctx).status());
    return TransitionBody(job_id, std::nullopt, JobState::kQueued, queued_message, ctx);
  });
}

Result<Job> SqliteStore::HandBackJob(std::int64_t job_id, const JobFence& fence,
                                     const std::string& why, const std::string& queued_message,
                                     const Context& ctx) {
  return Write([&]() -> Result<Job> {
    GYROCAL_RETURN_IF_ERROR(
        TransitionBody(job_id, fence, JobState::kInterrupted, why, ctx).status());
    return TransitionBody(job_id, std::nullopt, JobState::kQueued, queued_message, ctx);
  });
}

Result<Job> SqliteStore::RequestCancel(std::int64_t job_id, const Context& ctx) {
  return Write([&]() -> Result<Job> {
    GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(job_id));
    if (IsTerminal(j.state)) {
      return FailedPreconditionError("job " + Id(job_id) + " is already " +
                                     std::string(JobStateName(j.state)));
    }
    if (!Leased(j.state))
      return SetJobState(j, JobState::kCancelled, ctx.reason, ctx, "cancel_job");
    GYROCAL_ASSIGN_OR_RETURN(auto up, db_->Prepare("UPDATE jobs SET cancel_requested_at_us = "
                                                   "coalesce(cancel_requested_at_us, ?) WHERE "
                                                   "id = ?"));
    GYROCAL_RETURN_IF_ERROR(up->Bind(1, ctx.now_us).Bind(2, job_id).Run());
    GYROCAL_RETURN_IF_ERROR(Audit(
        "request_cancel", "job", Id(job_id),
        json{{"state", JobStateName(j.state)}}.dump(-1, ' ', false, json::error_handler_t::replace),
        ctx));
    return LoadJob(job_id);
  });
}

}  // namespace gyrocal::storage::internal
