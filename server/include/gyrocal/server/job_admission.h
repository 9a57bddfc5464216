// Job admission: the checks a job passes before it is queued, shared by every API adapter
// (SubmitJob and SubmitPlan of the gRPC API; docs/api.md "Server behaviour").
//
//   1. ParamsFromSpec (job_types.h): the type and its parameters from the request, once
//      their counts and sizes are within the server's job limits (CheckParamsLimits).
//   2. CheckRunnable: some station the store lists for the type is reachable, accepts the
//      parameters (its procedure validates them against the station's capabilities, its
//      sample rate and the job limits: MakeProcedure) and is certified; the parameters the
//      station supplies are added (the shock table's grating_pitch_deg).
//   3. CheckDutChannels: the channels the job analyses are channels of the DUT's model.
//
// Thread-safety: the functions read the store (thread-safe) and their arguments only.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/server/job_types.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

// A station as job admission sees it (capabilities read from its table).
struct ApiStation {
  StationContext context;
  bool reachable = false;        // capabilities known
  double grating_pitch_deg = 0;  // > 0: set as shock_delay's grating_pitch_deg
};

// The parameters a station supplies to a job of `type`, replacing any the request gave:
// JobTypeInfo::grating_pitch_param is set to the station's configured grating pitch, or
// removed when the station has none (docs/server.md). Returns the parameters the station's
// procedure is built with.
nlohmann::json WithStationParams(const JobTypeInfo& type, const ApiStation& station,
                                 nlohmann::json params);

// OK when a station listed for `type` in the store is reachable (in `live`), certified at
// `now_us`, and its procedure accepts `*params`; `*params` then holds the parameters with
// that station's (WithStationParams). Otherwise INVALID_ARGUMENT prefixed "job" when a
// station's procedure refused the parameters, else FAILED_PRECONDITION "no station runs T
// jobs" or "no station can run this T job: <why, per station>".
Status CheckRunnable(storage::Store& store, std::int64_t now_us,
                     const std::vector<ApiStation>& live, const JobTypeInfo& type,
                     nlohmann::json* params);

// OK when every DUT channel the job analyses (DutChannels) is a channel of the DUT's model,
// or the model names no channels (a model stored with a count only). NOT_FOUND for an
// unknown DUT; INVALID_ARGUMENT "job.<type>.<param>: 'X' is not a channel of model M (its
// channels: ...)".
Status CheckDutChannels(storage::Store& store, std::int64_t dut_id, const JobTypeInfo& type,
                        const nlohmann::json& params);

}  // namespace gyrocal::server
