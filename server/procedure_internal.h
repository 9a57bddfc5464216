// Factories of the individual procedures (procedure.cc dispatches to them).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>

#include "gyrocal/server/procedure.h"

namespace gyrocal::server {

Result<std::unique_ptr<Procedure>> MakeRateScaleFactor(const nlohmann::json& params,
                                                       const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeAllanVariance(const nlohmann::json& params,
                                                     const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeMultiposition(const nlohmann::json& params,
                                                     const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeFrequencyResponse(const nlohmann::json& params,
                                                         const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeShockDelay(const nlohmann::json& params,
                                                  const StationContext& station);

}  // namespace gyrocal::server
