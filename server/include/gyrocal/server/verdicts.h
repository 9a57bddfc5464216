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

// A result's overall verdict: FAIL when a checked limit failed; else NOT_EVALUATED when a
// limit went unchecked (UncheckedLimits) or no spec limit applied to any of its metrics
// (nothing was checked); else PASS.
Verdict ResultVerdict(const storage::NewResult& result);

// The spec limits of the DUT's model that the result's job type reports a metric for but
// that this job did not report (e.g. an Allan bias instability a short record does not
// resolve): the analysis JSON's "unchecked_limits" (docs/analysis-json.md), each a limit
// with its metric, unit and bounds. Empty for results stored without the key.
std::vector<storage::SpecLimit> UncheckedLimits(const storage::NewResult& result);

// One job of a plan, as the plan verdict reads it.
struct PlanJob {
  std::string label;  // for messages, e.g. "job 7 (rate_scale_factor)"
  storage::JobState state = storage::JobState::kQueued;
  Verdict verdict = Verdict::kUnspecified;  // its result's, when completed
  std::string message;                      // why it failed or was cancelled
  std::vector<std::string> unchecked;       // metrics of limits its result did not evaluate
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
// failed or was cancelled (the DUT was not fully tested), when a job left a limit
// unchecked, or when no job had a limit to check; else PASS.
PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs);

}  // namespace gyrocal::server
