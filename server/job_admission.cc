// Job admission (job_admission.h): the station and DUT-channel checks of a job to queue.
#include "gyrocal/server/job_admission.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <optional>
#include <string>

namespace gyrocal::server {

nlohmann::json WithStationParams(const JobTypeInfo& type, const ApiStation& station,
                                 nlohmann::json params) {
  if (!type.grating_pitch_param.empty() && params.is_object()) {
    const std::string key(type.grating_pitch_param);
    params.erase(key);
    if (station.grating_pitch_deg > 0) params[key] = station.grating_pitch_deg;
  }
  return params;
}

Status CheckRunnable(storage::Store& store, std::int64_t now_us,
                     const std::vector<ApiStation>& live, const JobTypeInfo& type,
                     nlohmann::json* params) {
  GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Station> rows, store.ListStations());
  GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::StationReadiness> ready, store.Readiness(now_us));
  const std::string name(type.name);
  std::vector<std::string> why;
  std::optional<Status> invalid;
  for (const storage::Station& s : rows) {
    if (std::find(s.job_types.begin(), s.job_types.end(), name) == s.job_types.end()) continue;
    auto a = std::find_if(live.begin(), live.end(),
                          [&](const ApiStation& x) { return x.context.station_id == s.id; });
    if (a == live.end() || !a->reachable) {
      why.push_back(fmt::format("station {} is not reachable (no capabilities)", s.id));
      continue;
    }
    nlohmann::json p = WithStationParams(type, *a, *params);
    Result<std::unique_ptr<Procedure>> proc = MakeProcedure(type.name, p, a->context);
    if (!proc.ok()) {
      if (proc.status().code() == StatusCode::kInvalidArgument && !invalid) {
        invalid = proc.status().WithContext("job");
      }
      why.push_back(proc.status().message());
      continue;
    }
    auto r = std::find_if(ready.begin(), ready.end(),
                          [&](const storage::StationReadiness& x) { return x.station_id == s.id; });
    if (r == ready.end() || !r->certified) {
      why.push_back(fmt::format("station {} is not certified: {}", s.id,
                                r == ready.end() ? "unknown" : r->reason));
      continue;
    }
    *params = std::move(p);
    return Status();
  }
  if (invalid) return *invalid;
  if (why.empty()) return FailedPreconditionError(fmt::format("no station runs {} jobs", name));
  return FailedPreconditionError(
      fmt::format("no station can run this {} job: {}", name, fmt::join(why, "; ")));
}

Status CheckDutChannels(storage::Store& store, std::int64_t dut_id, const JobTypeInfo& type,
                        const nlohmann::json& params) {
  GYROCAL_ASSIGN_OR_RETURN(storage::Dut dut, store.GetDut(dut_id));
  GYROCAL_ASSIGN_OR_RETURN(storage::DutModel model, store.GetDutModel(dut.model_id));
  if (model.channel_list.empty()) return Status();
  std::vector<std::string> names;
  for (const storage::DutChannel& c : model.channel_list) names.push_back(c.name);
  const std::string field(type.channel_param);
  for (const std::string& u : DutChannels(type, params)) {
    if (std::find(names.begin(), names.end(), u) != names.end()) continue;
    return InvalidArgumentError(
        fmt::format("job.{}.{}: '{}' is not a channel of model {} (its channels: {}){}", type.name,
                    field, u, model.name, fmt::join(names, ", "),
                    params.contains(field) ? "" : "; name the channel to analyse"));
  }
  return Status();
}

}  // namespace gyrocal::server
