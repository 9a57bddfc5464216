// Job limits (job_limits.h): the step count before a procedure expands its plan, and the
// plan a procedure built (CheckPlanLimits, procedure.h).
#include "gyrocal/server/job_limits.h"

#include <fmt/format.h>

#include "gyrocal/server/procedure.h"

namespace gyrocal::server {

Status CheckStepCount(std::string_view type, std::uint64_t steps, std::string_view how,
                      const JobLimits& limits) {
  if (steps <= static_cast<std::uint64_t>(limits.max_steps_per_job)) return Status();
  return InvalidArgumentError(fmt::format("{}: {} make {} steps, more than max_steps_per_job {}",
                                          type, how, steps, limits.max_steps_per_job));
}

Status CheckPlanLimits(std::string_view type, const std::vector<StepPlan>& steps,
                       const StationContext& station) {
  const JobLimits& l = station.limits;
  GYROCAL_RETURN_IF_ERROR(CheckStepCount(type, steps.size(), "its parameters", l));
  double total_s = 0;
  for (const StepPlan& s : steps) total_s += s.estimated_s;
  if (total_s > l.max_job_duration_s) {
    return InvalidArgumentError(fmt::format(
        "{}: the plan takes {:.0f} s of station time, more than max_job_duration_s {:g}", type,
        total_s, l.max_job_duration_s));
  }
  if (!(station.sample_rate_hz > 0)) return Status();
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const double rows = steps[i].record_s * station.sample_rate_hz;
    if (rows > static_cast<double>(l.max_record_samples)) {
      return InvalidArgumentError(fmt::format(
          "{}: step {} ({}) records {:.0f} samples ({:g} s at station {}'s {:g} Hz), more than "
          "max_record_samples {}",
          type, i + 1, steps[i].description, rows, steps[i].record_s, station.station_id,
          station.sample_rate_hz, l.max_record_samples));
    }
  }
  return Status();
}

}  // namespace gyrocal::server
