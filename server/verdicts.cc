// Result and plan verdicts (verdicts.h).
#include "gyrocal/server/verdicts.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "gyrocal/server/spec_limits.h"

namespace gyrocal::server {

Verdict VerdictOf(storage::Decision d) {
  switch (d) {
    case storage::Decision::kPass:
      return Verdict::kPass;
    case storage::Decision::kFail:
      return Verdict::kFail;
    case storage::Decision::kConditionalPass:
      return Verdict::kConditionalPass;
    case storage::Decision::kConditionalFail:
      return Verdict::kConditionalFail;
    case storage::Decision::kNotEvaluated:
      return Verdict::kNotEvaluated;
  }
  return Verdict::kUnspecified;
}

std::string_view VerdictName(Verdict v) {
  switch (v) {
    case Verdict::kPass:
      return "PASS";
    case Verdict::kFail:
      return "FAIL";
    case Verdict::kNotEvaluated:
      return "NOT_EVALUATED";
    case Verdict::kConditionalPass:
      return "CONDITIONAL_PASS";
    case Verdict::kConditionalFail:
      return "CONDITIONAL_FAIL";
    case Verdict::kUnspecified:
      break;
  }
  return "UNSPECIFIED";
}

namespace {
// storage::Metric and storage::MetricPoint state k, u and "not evaluated" alike.
template <typename StoredMetric>
double ExpandedUncertaintyOf(const StoredMetric& m) {
  return m.uncertainty_evaluated ? m.coverage_factor * m.uncertainty
                                 : std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

double CoverageFactor(const storage::Metric& m) { return m.coverage_factor; }
double CoverageFactor(const storage::MetricPoint& p) { return p.coverage_factor; }
double ExpandedUncertainty(const storage::Metric& m) { return ExpandedUncertaintyOf(m); }
double ExpandedUncertainty(const storage::MetricPoint& p) { return ExpandedUncertaintyOf(p); }

Decided Decide(const storage::SpecLimit& lim, double x, double U) {
  using storage::Decision;
  const auto within = [&](double w) {
    return (!lim.lower || x >= *lim.lower + w) && (!lim.upper || x <= *lim.upper - w);
  };
  if (lim.rule != storage::DecisionRule::kGuardBand) {
    return {within(0) ? Decision::kPass : Decision::kFail, 0, ""};
  }
  if (!lim.lower && !lim.upper) return {Decision::kPass, 0, ""};  // no bound to guard
  if (!(std::isfinite(U) && U > 0)) {
    return {Decision::kNotEvaluated, 0,
            "its uncertainty is not stated, and the guard band w = r·U needs it"};
  }
  const double w = lim.guard_band_multiple * U;
  if (!std::isfinite(w)) {
    return {Decision::kNotEvaluated, 0, "its guard band w = r·U is not a finite number"};
  }
  if (within(w)) return {Decision::kPass, w, ""};
  const bool far_out = (lim.lower && x <= *lim.lower - w) || (lim.upper && x >= *lim.upper + w);
  if (far_out) return {Decision::kFail, w, ""};
  return {within(0) ? Decision::kConditionalPass : Decision::kConditionalFail, w, ""};
}

Verdict OverallVerdict(const std::vector<storage::Verdict>& verdicts, bool unchecked) {
  const auto any = [&](storage::Decision d) {
    return std::any_of(verdicts.begin(), verdicts.end(),
                       [d](const storage::Verdict& v) { return storage::DecisionOf(v) == d; });
  };
  if (any(storage::Decision::kFail)) return Verdict::kFail;
  if (any(storage::Decision::kConditionalFail)) return Verdict::kConditionalFail;
  if (verdicts.empty() || unchecked || any(storage::Decision::kNotEvaluated)) {
    return Verdict::kNotEvaluated;
  }
  if (any(storage::Decision::kConditionalPass)) return Verdict::kConditionalPass;
  return Verdict::kPass;
}

Verdict ResultVerdict(const storage::NewResult& r) {
  if (r.verdicts.empty()) return Verdict::kNotEvaluated;
  if (r.pass) return Verdict::kPass;
  const Verdict v = OverallVerdict(r.verdicts, !UncheckedLimits(r).empty());
  // Not stored as a pass, so not one: every verdict passing yet `pass` false reads FAIL.
  return v == Verdict::kPass ? Verdict::kFail : v;
}

std::vector<std::string> NotJudgedMetrics(const storage::NewResult& r) {
  std::vector<std::string> out;
  for (const storage::Verdict& v : r.verdicts) {
    if (storage::DecisionOf(v) == storage::Decision::kNotEvaluated) out.push_back(v.metric);
  }
  return out;
}

namespace {

// "K (w = 0.002 mV/(deg/s))" for the verdicts decided `d`, comma-separated.
std::string GuardedList(const std::vector<storage::Verdict>& vs, storage::Decision d) {
  std::vector<std::string> out;
  for (const storage::Verdict& v : vs) {
    if (storage::DecisionOf(v) != d) continue;
    out.push_back(fmt::format("{} (w = {:g}{}{})", v.metric, v.guard_band,
                              v.unit.empty() ? "" : " ", v.unit));
  }
  return fmt::format("{}", fmt::join(out, ", "));
}

}  // namespace

Judgement JudgeMetrics(const JobTypeInfo* type, const std::vector<storage::SpecLimit>& limits,
                       const std::vector<storage::Metric>& metrics) {
  Judgement j;
  std::string failed, unchecked, not_judged;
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
    storage::Verdict v{lim.metric, m->value, lim.unit, lim.lower, lim.upper, false};
    v.rule = lim.rule;
    v.guard_band_multiple = lim.guard_band_multiple;
    const bool unit_mismatch =
        !lim.unit.empty() && NormalizeUnit(lim.unit) != NormalizeUnit(m->unit);
    if (unit_mismatch) {
      v.decision = storage::Decision::kFail;
      v.reason = "limit in " + lim.unit + ", measured in " + m->unit;
    } else {
      // Simple acceptance does not use U: its verdicts record none.
      const bool guarded = lim.rule == storage::DecisionRule::kGuardBand;
      const double U = ExpandedUncertainty(*m);
      const Decided d = Decide(lim, m->value, U);
      v.decision = d.decision;
      v.guard_band = d.guard_band;
      v.expanded_uncertainty = guarded && std::isfinite(U) && U > 0 ? U : 0;
      v.reason = d.reason;
      if (d.decision == storage::Decision::kNotEvaluated && !m->uncertainty_evaluated) {
        // Not merely unstated: the method evaluated none (docs/methods.md §10).
        v.reason = "its uncertainty was not evaluated, and the guard band w = r·U needs it";
      }
    }
    v.pass = storage::IsWithinLimits(*v.decision);
    if (v.decision == storage::Decision::kFail) {
      failed += (failed.empty() ? "" : ", ") + lim.metric;
      if (unit_mismatch) failed += " (" + v.reason + ")";
    }
    if (v.decision == storage::Decision::kNotEvaluated) {
      not_judged += (not_judged.empty() ? "" : ", ") + lim.metric;
    }
    j.verdicts.push_back(std::move(v));
  }
  j.verdict = OverallVerdict(j.verdicts, !j.unchecked.empty());
  j.pass = j.verdict == Verdict::kPass;
  // What made the verdict, strongest first; the first part follows the name after ": ",
  // except the unchecked limits' (they follow "; ", as they always did).
  std::vector<std::pair<std::string, bool>> parts;  // text, may follow ": "
  if (!failed.empty()) parts.emplace_back("outside the spec limits: " + failed, true);
  if (std::string cf = GuardedList(j.verdicts, storage::Decision::kConditionalFail); !cf.empty()) {
    parts.emplace_back("outside the spec limits by less than the guard band: " + cf, true);
  }
  if (!not_judged.empty()) {
    parts.emplace_back("a guard band needs the uncertainty, which was not stated: " + not_judged,
                       true);
  }
  if (std::string cp = GuardedList(j.verdicts, storage::Decision::kConditionalPass); !cp.empty()) {
    parts.emplace_back("inside the spec limits by less than the guard band: " + cp, true);
  }
  if (!unchecked.empty()) {
    parts.emplace_back(
        "spec limits not evaluated (this job did not report the metric): " + unchecked, false);
  }
  if (j.verdicts.empty() && j.unchecked.empty()) {
    parts.emplace_back("no spec limit applies to this job's metrics", true);
  }
  j.message = std::string(VerdictName(j.verdict));
  for (std::size_t i = 0; i < parts.size(); ++i) {
    j.message += (i == 0 && parts[i].second ? ": " : "; ") + parts[i].first;
  }
  return j;
}

nlohmann::json UncheckedLimitsJson(const std::vector<storage::SpecLimit>& limits) {
  nlohmann::json out = nlohmann::json::array();
  for (const storage::SpecLimit& lim : limits) {
    nlohmann::json l = {{"metric", lim.metric},
                        {"unit", lim.unit},
                        {"decision_rule", storage::DecisionRuleName(lim.rule)}};
    if (lim.lower) l["lower"] = *lim.lower;
    if (lim.upper) l["upper"] = *lim.upper;
    if (lim.rule == storage::DecisionRule::kGuardBand) {
      l["guard_band_multiple"] = lim.guard_band_multiple;
    }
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
    if (l.contains("decision_rule") && l["decision_rule"].is_string()) {
      s.rule = storage::ParseDecisionRule(l["decision_rule"].get<std::string>())
                   .value_or(storage::DecisionRule::kSimpleAcceptance);
    }
    if (l.contains("guard_band_multiple") && l["guard_band_multiple"].is_number()) {
      s.guard_band_multiple = l["guard_band_multiple"].get<double>();
    }
    out.push_back(std::move(s));
  }
  return out;
}

PlanVerdict SummarizePlan(const std::vector<PlanJob>& jobs) {
  std::vector<std::string> failed_limits, conditional_fail, conditional_pass, not_run, pending,
      unchecked, not_judged;
  int passed = 0;
  PlanVerdict v;
  for (const PlanJob& j : jobs) {
    if (j.state == storage::JobState::kCompleted) {
      ++v.jobs_completed;
      if (j.verdict == Verdict::kFail) failed_limits.push_back(j.label);
      if (j.verdict == Verdict::kConditionalFail) conditional_fail.push_back(j.label);
      if (j.verdict == Verdict::kConditionalPass) conditional_pass.push_back(j.label);
      if (j.verdict == Verdict::kPass) ++passed;
      if (!j.unchecked.empty()) {
        unchecked.push_back(fmt::format("{}: {}", j.label, fmt::join(j.unchecked, ", ")));
      }
      if (!j.not_judged.empty()) {
        not_judged.push_back(fmt::format("{}: {}", j.label, fmt::join(j.not_judged, ", ")));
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
  } else if (!conditional_fail.empty()) {
    v.verdict = Verdict::kConditionalFail;
    v.message = fmt::format(
        "conditionally out of spec (outside a spec limit by less than its guard band): {}",
        fmt::join(conditional_fail, ", "));
  } else if (!not_run.empty()) {
    v.verdict = Verdict::kNotEvaluated;
    v.message = fmt::format("not fully tested (resubmit the job): {}", fmt::join(not_run, "; "));
  } else if (!unchecked.empty() || !not_judged.empty()) {
    v.verdict = Verdict::kNotEvaluated;
    std::vector<std::string> parts;
    if (!unchecked.empty()) {
      parts.push_back(
          fmt::format("spec limits not evaluated (the jobs did not report these metrics): {}",
                      fmt::join(unchecked, "; ")));
    }
    if (!not_judged.empty()) {
      parts.push_back(fmt::format(
          "spec limits not evaluated (a guard band needs the uncertainty, which was not "
          "stated): {}",
          fmt::join(not_judged, "; ")));
    }
    v.message = fmt::format("{}", fmt::join(parts, "; "));
  } else if (passed == 0 && conditional_pass.empty()) {
    v.verdict = Verdict::kNotEvaluated;
    v.message = "no job had a spec limit to check";
  } else if (!conditional_pass.empty()) {
    v.verdict = Verdict::kConditionalPass;
    v.message = fmt::format(
        "conditional pass (inside a spec limit by less than its guard band): {}; {} jobs passed",
        fmt::join(conditional_pass, ", "), passed);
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
