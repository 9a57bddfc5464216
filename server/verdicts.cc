// Result and plan verdicts (verdicts.h).
#include "gyrocal/server/verdicts.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>

namespace gyrocal::server {

Verdict ResultVerdict(const storage::NewResult& r) {
  if (r.verdicts.empty()) return Verdict::kNotEvaluated;
  if (r.pass) return Verdict::kPass;
  // Not a pass: a checked limit failed, or (every checked one passed) a limit went unchecked.
  const bool failed = std::any_of(r.verdicts.begin(), r.verdicts.end(),
                                  [](const storage::Verdict& v) { return !v.pass; });
  return !failed && !UncheckedLimits(r).empty() ? Verdict::kNotEvaluated : Verdict::kFail;
}

std::vector<storage::SpecLimit> UncheckedLimits(const storage::NewResult& r) {
  std::vector<storage::SpecLimit> out;
  const nlohmann::json j = nlohmann::json::parse(r.summary_json, nullptr, false);
  if (!j.is_object() || !j.contains("unchecked_limits") || !j["unchecked_limits"].is_array()) {
    return out;
  }
  for (const nlohmann::json& l : j["unchecked_limits"]) {
    if (!l.is_object() || !l.contains("metric") || !l["metric"].is_string()) continue;
    storage::SpecLimit s;
    s.metric = l["metric"].get<std::string>();
    if (l.contains("unit") && l["unit"].is_string()) s.unit = l["unit"].get<std::string>();
    if (l.contains("lower") && l["lower"].is_number()) s.lower = l["lower"].get<double>();
    if (l.contains("upper") && l["upper"].is_number()) s.upper = l["upper"].get<double>();
    out.push_back(std::move(s));
  }
  return out;
}

PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs) {
  std::vector<std::string> failed_limits, not_run, pending, unchecked;
  int passed = 0;
  PlanVerdict v;
  for (const PlanJob& j : jobs) {
    if (j.state == storage::JobState::kCompleted) {
      ++v.jobs_completed;
      if (j.verdict == Verdict::kFail) failed_limits.push_back(j.label);
      if (j.verdict == Verdict::kPass) ++passed;
      if (!j.unchecked.empty()) {
        unchecked.push_back(fmt::format("{}: {}", j.label, fmt::join(j.unchecked, ", ")));
      }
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
  } else if (!unchecked.empty()) {
    v.verdict = Verdict::kNotEvaluated;
    v.message = fmt::format("spec limits not evaluated (the jobs did not report these metrics): {}",
                            fmt::join(unchecked, "; "));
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
