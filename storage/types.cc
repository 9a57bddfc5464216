#include "gyrocal/storage/types.h"

#include <array>
#include <utility>

namespace gyrocal::storage {

namespace {
// The names are stored in the database: add-only, never rename.
constexpr std::array<std::pair<JobState, std::string_view>, 7> kJobStates{{
    {JobState::kQueued, "queued"},
    {JobState::kRunning, "running"},
    {JobState::kAnalyzing, "analyzing"},
    {JobState::kCompleted, "completed"},
    {JobState::kFailed, "failed"},
    {JobState::kCancelled, "cancelled"},
    {JobState::kInterrupted, "interrupted"},
}};
constexpr std::array<std::pair<StepState, std::string_view>, 4> kStepStates{{
    {StepState::kPending, "pending"},
    {StepState::kRunning, "running"},
    {StepState::kDone, "done"},
    {StepState::kFailed, "failed"},
}};
constexpr std::array<std::pair<DecisionRule, std::string_view>, 2> kDecisionRules{{
    {DecisionRule::kSimpleAcceptance, "simple_acceptance"},
    {DecisionRule::kGuardBand, "guard_band"},
}};
constexpr std::array<std::pair<Decision, std::string_view>, 5> kDecisions{{
    {Decision::kPass, "PASS"},
    {Decision::kFail, "FAIL"},
    {Decision::kConditionalPass, "CONDITIONAL_PASS"},
    {Decision::kConditionalFail, "CONDITIONAL_FAIL"},
    {Decision::kNotEvaluated, "NOT_EVALUATED"},
}};

template <class E, std::size_t N>
std::string_view NameOf(const std::array<std::pair<E, std::string_view>, N>& names, E v) {
  for (const auto& [e, n] : names) {
    if (e == v) return n;
  }
  return "unknown";
}

template <class E, std::size_t N>
std::optional<E> Parse(const std::array<std::pair<E, std::string_view>, N>& names,
                       std::string_view name) {
  for (const auto& [e, n] : names) {
    if (n == name) return e;
  }
  return std::nullopt;
}
}  // namespace

std::string_view JobStateName(JobState s) { return NameOf(kJobStates, s); }

std::optional<JobState> ParseJobState(std::string_view name) { return Parse(kJobStates, name); }

bool IsTerminal(JobState s) {
  return s == JobState::kCompleted || s == JobState::kFailed || s == JobState::kCancelled;
}

std::string_view StepStateName(StepState s) { return NameOf(kStepStates, s); }

std::optional<StepState> ParseStepState(std::string_view name) { return Parse(kStepStates, name); }

std::string_view DecisionRuleName(DecisionRule r) { return NameOf(kDecisionRules, r); }

std::optional<DecisionRule> ParseDecisionRule(std::string_view name) {
  return Parse(kDecisionRules, name);
}

std::string_view DecisionName(Decision d) { return NameOf(kDecisions, d); }

std::optional<Decision> ParseDecision(std::string_view name) { return Parse(kDecisions, name); }

bool IsWithinLimits(Decision d) { return d == Decision::kPass || d == Decision::kConditionalPass; }

Decision DecisionOf(const Verdict& v) {
  return v.decision ? *v.decision : (v.pass ? Decision::kPass : Decision::kFail);
}

}  // namespace gyrocal::storage
