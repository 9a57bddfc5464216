#include "gyrocal/server/procedure.h"

#include <fmt/format.h>

#include "procedure_internal.h"

namespace gyrocal::server {

Result<double> CommandAndAcknowledge(hardware::Turntable& table,
                                     const std::function<Status()>& command) {
  GYROCAL_RETURN_IF_ERROR(command());
  GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus st, table.ReadStatus());
  return st.time_s;
}

Result<StepData> RunCommandedStep(ProcedureContext& ctx, int index, const std::string& activity,
                                  hardware::WindowRequest request,
                                  const std::function<Status()>& command, nlohmann::json meta) {
  request.command = [&]() { return CommandAndAcknowledge(ctx.table(), command); };
  ctx.Activity(activity);
  GYROCAL_ASSIGN_OR_RETURN(hardware::Window w,
                           hardware::AcquireWindow(ctx.acquisition(), request, ctx.stop_token()));
  StepData d;
  d.index = index;
  d.window = std::move(w);
  d.meta = std::move(meta);
  return d;
}

Result<std::unique_ptr<Procedure>> MakeProcedure(std::string_view type,
                                                 const nlohmann::json& params,
                                                 const StationContext& station) {
  if (type == "rate_scale_factor") return MakeRateScaleFactor(params, station);
  if (type == "allan_variance") return MakeAllanVariance(params, station);
  if (type == "multiposition") return MakeMultiposition(params, station);
  if (type == "frequency_response") return MakeFrequencyResponse(params, station);
  if (type == "shock_delay") return MakeShockDelay(params, station);
  return InvalidArgumentError(
      fmt::format("unknown job type '{}' (available: multiposition, rate_scale_factor, "
                  "allan_variance, frequency_response, shock_delay)",
                  type));
}

}  // namespace gyrocal::server
