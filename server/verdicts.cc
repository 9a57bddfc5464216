// Result and plan verdicts (verdicts.h).
#include "gyrocal/server/verdicts.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace gyrocal::server {

Verdict ResultVerdict(const storage::NewResult& r) {
  if (r.verdicts.empty()) return Verdict::kNotEvaluated;
  return r.pass ? Verdict::kPass : Verdict::kFail;
}

PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs) {
  std::vector<std::string> failed_limits, not_run, pending;
  int passed = 0;
  PlanVerdict v;
  for (const PlanJob& j : jobs) {
    if (j.state == storage::JobState::kCompleted) {
      ++v.jobs_completed;
      if (j.verdict == Verdict::kFail) failed_limits.push_back(j.label);
      if (j.verdict == Verdict::kPass) ++passed;
    } else if (storage::IsTerminal(j.state)) {
      not_run.push_back(j.label +
                        (j.state == storage::JobState::kFailed ? " failed" : " was cancelled") +
                        (j.message.empty() ? "" : ": " + j.message));
    } else {
      pending.push_back(j.label);
    }
  }
  const std::size_t n = jobs.size();
  v.done = pending.empty();
  v.jobs_failed = static_cast<int>(not_run.size());
  if (!failed_limits.empty()) {
    v.verdict = Verdict::kFail;
    v.message = fmt::format("out of spec: {}", fmt::join(failed_limits, ", "));
  } else if (!pending.empty()) {
    v.verdict = Verdict::kUnspecified;
    v.message = fmt::format("{} of {} jobs still to finish: {}", pending.size(), n,
                            fmt::join(pending, ", "));
  } else if (!not_run.empty()) {
    v.verdict = Verdict::kNotEvaluated;
    v.message = fmt::format("not fully tested (resubmit the job): {}", fmt::join(not_run, "; "));
  } else if (passed == 0) {
    v.verdict = Verdict::kNotEvaluated;
    v.message = "no job had a spec limit to check";
  } else {
    v.verdict = Verdict::kPass;
    v.message = static_cast<std::size_t>(passed) == n
                    ? fmt::format("all {} jobs passed", n)
                    : fmt::format("{} jobs passed, {} had no spec limit to check", passed,
                                  n - static_cast<std::size_t>(passed));
  }
  return v;
}

}  // namespace gyrocal::server
