// Verdicts: of one result against its model's spec limits, and of a DUT over the jobs of a
// plan (docs/api.md "Jobs" and "Plans"). Shared by every API adapter.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gyrocal/server/job_types.h"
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

// A result's metrics judged against its model's spec limits.
struct Judgement {
  std::vector<storage::Verdict> verdicts;  // one per limit on a reported metric
  // The limits for metrics `type` reports but these metrics lack (UncheckedLimits).
  std::vector<storage::SpecLimit> unchecked;
  bool pass = false;  // every checked limit passed, and none went unchecked
  // For the job: "PASS", "FAIL: outside the spec limits: K1, K2 (limit in U, measured in
  // V)", or "NOT_EVALUATED", followed by "; spec limits not evaluated (this job did not
  // report the metric): K3" when a limit went unchecked.
  std::string message;
};

// Each limit on a reported metric is checked, bounds inclusive; a limit stated in another
// unit than the measurement (NormalizeUnit) cannot be compared and FAILs, saying so. A limit
// for a metric `type` reports (IsMetricKeyOf) that `metrics` lack is unchecked; one for a
// metric the type never reports does not apply (`type` null: none is unchecked).
Judgement JudgeMetrics(const JobTypeInfo* type, const std::vector<storage::SpecLimit>& limits,
                       const std::vector<storage::Metric>& metrics);

// The analysis JSON's "unchecked_limits" for `limits` (read back by UncheckedLimits).
nlohmann::json UncheckedLimitsJson(const std::vector<storage::SpecLimit>& limits);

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
