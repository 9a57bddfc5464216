// Result and plan verdicts (verdicts.h).
#include "gyrocal/server/verdicts.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>

#include "gyrocal/server/spec_limits.h"

namespace gyrocal::server {

Verdict ResultVerdict(const storage::NewResult& r) {
  if (r.verdicts.empty()) return Verdict::kNotEvaluated;
  if (r.pass) return Verdict::kPass;
  // Not a pass: a checked limit failed, or (every checked one passed) a limit went unchecked.
  const bool failed = std::any_of(r.verdicts.begin(), r.verdicts.end(),
                                  [](const storage::Verdict& v) { return !v.pass; });
  return !failed && !UncheckedLimits(r).empty() ? Verdict::kNotEvaluated : Verdict::kFail;
}

Judgement JudgeMetrics(const JobTypeInfo* type, const std::vector<storage::SpecLimit>& limits,
                       const std::vector<storage::Metric>& metrics) {
  Judgement j;
  j.pass = true;
  std::string failed, unchecked;
  for (const storage::SpecLimit& lim : limits) {
    const storage::Metric* m = nullptr;
    for (const storage::Metric& x : metrics) {
      if (x.metric == lim.metric) m = &x;
    }
    if (m == nullptr) {
      if (type != nullptr && IsMetricKeyOf(*type, lim.metric)) {
        j.unchecked.push_back(lim);
        unchecked += (unchecked.empty() ? "" : ", ") + lim.metric;
      }
      continue;  // else this job type does not measure it
    }
    storage::Verdict v{lim.metric, m->value, lim.unit, lim.lower, lim.upper, true};
    v.pass = (!lim.lower || m->value >= *lim.lower) && (!lim.upper || m->value <= *lim.upper);
    const bool unit_mismatch =
        !lim.unit.empty() && NormalizeUnit(lim.unit) != NormalizeUnit(m->unit);
    if (unit_mismatch) v.pass = false;
    if (!v.pass) {
      failed += (failed.empty() ? "" : ", ") + lim.metric;
      if (unit_mismatch) failed += " (limit in " + lim.unit + ", measured in " + m->unit + ")";
    }
    j.pass = j.pass && v.pass;
    j.verdicts.push_back(std::move(v));
  }
  j.message = j.pass ? "PASS" : "FAIL: outside the spec limits: " + failed;
  if (!unchecked.empty()) {
    if (j.pass) j.message = "NOT_EVALUATED";
    j.pass = false;  // a limit went unchecked: not a pass (ResultVerdict)
    j.message += "; spec limits not evaluated (this job did not report the metric): " + unchecked;
  }
  return j;
}

nlohmann::json UncheckedLimitsJson(const std::vector<storage::SpecLimit>& limits) {
  nlohmann::json out = nlohmann::json::array();
  for (const storage::SpecLimit& lim : limits) {
    nlohmann::json l = {{"metric", lim.metric}, {"unit", lim.unit}};
    if (lim.lower) l["lower"] = *lim.lower;
    if (lim.upper) l["upper"] = *lim.upper;
    out.push_back(std::move(l));
  }
  return out;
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
