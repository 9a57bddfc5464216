// Verdicts: of one result against its model's spec limits, and of a DUT over the jobs of a
// plan (docs/api.md "Jobs" and "Plans"). Shared by every API adapter.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/storage/store.h"

namespace gyrocal::server {

// The values of the API's Verdict enum (gyrocal.v1.Verdict), numbered alike.
enum class Verdict { kUnspecified = 0, kPass = 1, kFail = 2, kNotEvaluated = 3 };

// A result's overall verdict: NOT_EVALUATED when no spec limit applied to any of its
// metrics (nothing was checked), else PASS or FAIL.
Verdict ResultVerdict(const storage::NewResult& result);

// One job of a plan, as the plan verdict reads it.
struct PlanJob {
  std::string label;  // for messages, e.g. "job 7 (rate_scale_factor)"
  storage::JobState state = storage::JobState::kQueued;
  Verdict verdict = Verdict::kUnspecified;  // its result's, when completed
  std::string message;                      // why it failed or was cancelled
};

struct PlanVerdict {
  Verdict verdict = Verdict::kUnspecified;
  bool done = false;  // every job is in a final state
  int jobs_completed = 0;
  int jobs_failed = 0;  // failed or cancelled
  std::string message;  // why the verdict is what it is, for an operator
};

// The DUT's overall verdict over a plan's jobs: FAIL as soon as one job completed FAIL;
// otherwise undecided (UNSPECIFIED) until every job is final; then NOT_EVALUATED when a job
// failed or was cancelled (the DUT was not fully tested) or no job had a limit to check,
// else PASS.
PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs);

}  // namespace gyrocal::server
