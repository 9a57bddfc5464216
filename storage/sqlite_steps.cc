// SqliteStore: job steps, the per-step checkpoints a resumed job continues from.
#include <nlohmann/json.hpp>

#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

using nlohmann::json;

Status SqliteStore::PutJobStep(const JobStep& step, const JobFence& fence, const Context& ctx) {
  if (step.index < 0) return InvalidArgumentError("step.index: must be >= 0");
  return Write([&]() -> Status {
    GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(step.job_id));
    GYROCAL_RETURN_IF_ERROR(CheckFence(j, fence, ctx.now_us));
    GYROCAL_ASSIGN_OR_RETURN(
        auto up, db_->Prepare("INSERT INTO job_steps(job_id, step_index, state, raw_blob_hash, "
                              "message, updated_at_us) VALUES (?,?,?,?,?,?) ON CONFLICT(job_id, "
                              "step_index) DO UPDATE SET state = excluded.state, raw_blob_hash "
                              "= excluded.raw_blob_hash, message = excluded.message, "
                              "updated_at_us = excluded.updated_at_us"));
    Status s = up->Bind(1, step.job_id)
                   .Bind(2, step.index)
                   .Bind(3, StepStateName(step.state))
                   .BindTextOrNull(4, step.raw_blob_hash)
                   .Bind(5, step.message)
                   .Bind(6, ctx.now_us)
                   .Run();
    if (s.code() == StatusCode::kNotFound) {
      return NotFoundError("blob " + step.raw_blob_hash + " not found");
    }
    GYROCAL_RETURN_IF_ERROR(s);
    return Audit("put_job_step", "job", std::to_string(step.job_id),
                 json{{"index", step.index},
                      {"state", StepStateName(step.state)},
                      {"raw_blob_hash", step.raw_blob_hash},
                      {"epoch", fence.epoch},
                      {"message", step.message}}
                     .dump(-1, ' ', false, json::error_handler_t::replace),
                 ctx);
  });
}

Result<std::vector<JobStep>> SqliteStore::ListJobSteps(std::int64_t job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT job_id, step_index, state, "
                                                "raw_blob_hash, message, updated_at_us FROM "
                                                "job_steps WHERE job_id = ? ORDER BY step_index"));
  q->Bind(1, job_id);
  std::vector<JobStep> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) break;
    out.push_back({q->Int(0), static_cast<int>(q->Int(1)),
                   ParseStepState(q->Text(2)).value_or(StepState::kFailed), q->Text(3), q->Text(4),
                   q->Int(5)});
  }
  return out;
}

}  // namespace gyrocal::storage::internal
