// Job limits: the bounds every job stays within, whatever its parameters (the server
// config's [limits], docs/server.md "Config"; the checks: docs/architecture.md §3, "Submit").
//
// They are checked at three points, each refusing with INVALID_ARGUMENT naming the limit:
//   1. at submit, on the request's params message before it is converted or expanded
//      (CheckParamsLimits, job_types.h): counts and sizes only, so that a 4 MiB request is
//      refused as fast as a small one;
//   2. when a procedure is built, by admission and by the engine (which builds procedures
//      from stored parameters too): a procedure counts its steps before it expands them
//      (CheckStepCount), and MakeProcedure refuses a plan beyond the limits
//      (CheckPlanLimits, procedure.h);
//   3. while a step records: a window never holds more rows than max_record_samples
//      (hardware::WindowRequest::max_record_samples), for a station whose sample rate was
//      unknown at submit.
//
// Thread-safety: a value type and a pure function.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"

namespace gyrocal::server {

struct JobLimits {
  // Steps of one job's plan (pulses × repeats, ± each rate, positions, points).
  std::int64_t max_steps_per_job = 2000;
  // Station seconds one job's plan takes: the sum of its steps' estimated durations.
  double max_job_duration_s = 48 * 3600.0;
  // Rows (sample instants of the station's stream) one step records; a step keeps each row's
  // values of the channels it analyses (1 to 6).
  std::int64_t max_record_samples = 200'000'000;
};

// The steps a job's params message plans, from its counts alone (nothing is expanded): what
// admission compares with max_steps_per_job before converting the message
// (JobTypeInfo::count_steps, job_types.h).
struct PlannedSteps {
  std::uint64_t steps = 0;
  std::string how;  // how they add up, e.g. "200000 pulses × 3 repeats"
};

// A job's string parameters (channel names, tau lists) hold at most this many characters:
// the parameters are stored with the job and returned by every GetJob and ListJobs.
inline constexpr std::size_t kMaxParamStringChars = 1024;

// OK when `steps` is within limits.max_steps_per_job; else INVALID_ARGUMENT
// "<type>: <how> make N steps, more than max_steps_per_job M" (`how`: e.g. "200000 pulses ×
// 3 repeats").
Status CheckStepCount(std::string_view type, std::uint64_t steps, std::string_view how,
                      const JobLimits& limits);

}  // namespace gyrocal::server
