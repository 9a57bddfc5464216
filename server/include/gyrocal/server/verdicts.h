// Verdicts: of one result against its model's spec limits, and of a DUT over the jobs of a
// plan (docs/api.md "Jobs" and "Plans"). Shared by every API adapter.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "gyrocal/server/job_types.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

// The values of the API's Verdict enum (gyrocal.v1.Verdict), numbered alike.
enum class Verdict {
  kUnspecified = 0,
  kPass = 1,
  kFail = 2,
  kNotEvaluated = 3,
  kConditionalPass = 4,
  kConditionalFail = 5,
};
Verdict VerdictOf(storage::Decision d);
std::string_view VerdictName(Verdict v);  // "PASS", "CONDITIONAL_FAIL", ...; "UNSPECIFIED"

// The coverage factor k of a stored metric's expanded uncertainty U = k·u, and U: the one
// place that states them, read by the decision rules (JudgeMetrics) and by every adapter
// that reports a Quantity, so a guard band w = r·U uses the U the API reports (docs/api.md
// "Decision rules", "Quantities"). k is the metric's own (storage::Metric::coverage_factor:
// the 95 % factor of its effective dof, docs/methods.md §10; 2 for a row stored before
// migration 6). U is NaN when the metric's uncertainty was not evaluated: there is no U,
// which is not U = 0.
double CoverageFactor(const storage::Metric& m);
double CoverageFactor(const storage::MetricPoint& p);
double ExpandedUncertainty(const storage::Metric& m);
double ExpandedUncertainty(const storage::MetricPoint& p);

// The decision for one value against one limit by the limit's rule (docs/api.md "Decision
// rules"):
// - simple acceptance: PASS when lower <= x <= upper (an absent bound holds), else FAIL; U
//   is not used and w = 0;
// - guard band (ILAC-G8:09/2019 guarded acceptance), w = r·U: PASS when the value is inside
//   every bound by at least w (lower + w <= x <= upper - w), FAIL when it is outside one by
//   at least w (x <= lower - w or x >= upper + w), else CONDITIONAL_PASS inside the limits
//   and CONDITIONAL_FAIL outside them. A value with no known uncertainty (U not > 0 or not
//   finite: not evaluated, NaN, or not stated, 0), or whose w is not finite, cannot be
//   judged: NOT_EVALUATED with the reason, unless the limit has no bound at all (PASS).
struct Decided {
  storage::Decision decision = storage::Decision::kNotEvaluated;
  double guard_band = 0;  // w, in the limit's unit
  std::string reason;     // for NOT_EVALUATED
};
Decided Decide(const storage::SpecLimit& limit, double value, double expanded_uncertainty);

// The verdict over a result's verdicts, from the strongest evidence down: FAIL when one
// FAILed; else CONDITIONAL_FAIL when one did; else NOT_EVALUATED when one was NOT_EVALUATED,
// a limit went unchecked (`unchecked`) or nothing was checked; else CONDITIONAL_PASS when
// one was; else PASS. Only PASS passes (results.pass, the job's PASS).
Verdict OverallVerdict(const std::vector<storage::Verdict>& verdicts, bool unchecked);

// A result's overall verdict: OverallVerdict of its verdicts and its unchecked limits
// (UncheckedLimits). A result stored before decision rules reads as it did: FAIL when a
// checked limit failed, NOT_EVALUATED when a limit went unchecked or none applied, else PASS.
Verdict ResultVerdict(const storage::NewResult& result);

// The metrics of a result's NOT_EVALUATED verdicts: reported, but without the uncertainty
// their guard band needs.
std::vector<std::string> NotJudgedMetrics(const storage::NewResult& result);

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
  Verdict verdict = Verdict::kNotEvaluated;  // OverallVerdict
  bool pass = false;                         // verdict is PASS
  // For the job: the verdict's name, then what made it so, e.g. "PASS", "FAIL: outside the
  // spec limits: K1, K2 (limit in U, measured in V)", "CONDITIONAL_PASS: inside the spec
  // limits by less than the guard band: K (w = 0.002 mV/(deg/s))", each further part after
  // "; ", and "; spec limits not evaluated (this job did not report the metric): K3" when a
  // limit went unchecked.
  std::string message;
};

// Each limit on a reported metric is decided by its rule (Decide, with U from
// ExpandedUncertainty: the metric's own k; a guard band on a metric whose uncertainty was
// not evaluated is NOT_EVALUATED, saying so), bounds inclusive; a limit stated in another
// unit than the measurement (NormalizeUnit) cannot be compared and FAILs, saying so. A
// limit for a metric `type` reports (IsMetricKeyOf) that `metrics` lack is unchecked; one
// for a metric the type never reports does not apply (`type` null: none is unchecked).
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
  std::vector<std::string> not_judged{};    // NotJudgedMetrics of its result
};

struct PlanVerdict {
  Verdict verdict = Verdict::kUnspecified;
  bool done = false;  // every job is in a final state
  int jobs_completed = 0;
  int jobs_failed = 0;  // failed or cancelled
  std::string message;  // why the verdict is what it is, for an operator
};

// The DUT's overall verdict over a plan's jobs, the one place it is formed (the API's
// GetPlan, and the CLI for a server without it): FAIL as soon as one job completed FAIL;
// otherwise undecided (UNSPECIFIED) until every job is final; then CONDITIONAL_FAIL when a
// job completed CONDITIONAL_FAIL; else NOT_EVALUATED when a job failed or was cancelled (the
// DUT was not fully tested), when a job left a limit unchecked or not judged, or when no
// job had a limit to check; else CONDITIONAL_PASS when a job completed CONDITIONAL_PASS;
// else PASS. Jobs without a limit to check do not count against it.
PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs);

}  // namespace gyrocal::server
