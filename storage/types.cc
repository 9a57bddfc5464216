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
}  // namespace

std::string_view JobStateName(JobState s) {
  for (const auto& [v, n] : kJobStates) {
    if (v == s) return n;
  }
  return "unknown";
}

std::optional<JobState> ParseJobState(std::string_view name) {
  for (const auto& [v, n] : kJobStates) {
    if (n == name) return v;
  }
  return std::nullopt;
}

bool IsTerminal(JobState s) {
  return s == JobState::kCompleted || s == JobState::kFailed || s == JobState::kCancelled;
}

std::string_view StepStateName(StepState s) {
  for (const auto& [v, n] : kStepStates) {
    if (v == s) return n;
  }
  return "unknown";
}

std::optional<StepState> ParseStepState(std::string_view name) {
  for (const auto& [v, n] : kStepStates) {
    if (n == name) return v;
  }
  return std::nullopt;
}

}  // namespace gyrocal::storage
