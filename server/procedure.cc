#include "gyrocal/server/procedure.h"

#include <fmt/format.h>

namespace gyrocal::server {

Result<double> CommandAndAcknowledge(hardware::Turntable& table,
                                     const std::function<Status()>& command) {
  GYROCAL_RETURN_IF_ERROR(command());
  GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus st, table.ReadStatus());
  return st.command_started_s();
}

Result<StepData> RunCommandedStep(ProcedureContext& ctx, int index, const std::string& activity,
                                  hardware::WindowRequest request,
                                  const std::function<Status()>& command, nlohmann::json meta,
                                  bool stream) {
  hardware::TableMode commanded = hardware::TableMode::kIdle;
  request.command = [&]() -> Result<double> {
    GYROCAL_RETURN_IF_ERROR(command());
    GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus st, ctx.table().ReadStatus());
    commanded = st.mode;
    return st.command_started_s();
  };
  request.on_progress = [&](double recorded_s, double window_s) {
    ctx.Activity(fmt::format("{}: {:.0f} of {:.0f} s recorded", activity, recorded_s, window_s));
    ctx.StepProgress(recorded_s);
  };
  StepSink* sink = stream ? ctx.StreamStep() : nullptr;
  if (sink != nullptr) {
    // The blob's header is written before the first row: the step as it will be returned.
    request.sink.begin = [&](const hardware::Window& layout) -> Status {
      StepData header;
      header.index = index;
      header.window = layout;
      header.meta = meta;
      header.meta["stream_session"] = fmt::format("{:016x}", layout.session);
      return sink->Begin(header);
    };
    request.sink.rows = [sink](std::span<const double> values) { return sink->Rows(values); };
  }
  ctx.Activity(activity);
  GYROCAL_ASSIGN_OR_RETURN(hardware::Window w,
                           hardware::AcquireWindow(ctx.acquisition(), request, ctx.stop_token()));
  // A table stopped under the step (link lost, fault, watchdog) comes to rest and reports
  // settled there, which the window cannot tell from the commanded state: a window recorded
  // after such a stop would silently be data of a table at rest. A sustained motion must still
  // be running when the window ends, and no step may end in a fault.
  GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus after, ctx.table().ReadStatus());
  const bool sustained = commanded == hardware::TableMode::kPosition ||
                         commanded == hardware::TableMode::kRate ||
                         commanded == hardware::TableMode::kSine;
  if ((sustained && after.mode != commanded) || after.mode == hardware::TableMode::kFault ||
      after.mode == hardware::TableMode::kEmergencyStop) {
    std::string why =
        fmt::format("the table left {} mode during the step (now {}",
                    hardware::TableModeName(commanded), hardware::TableModeName(after.mode));
    if (after.fault != hardware::FaultCode::kNone) {
      why += fmt::format(", fault {}: {}", hardware::FaultCodeName(after.fault), after.fault_text);
    }
    return Status(StatusCode::kAborted, why + "); the window is not used");
  }
  StepData d;
  d.index = index;
  // The stream's incarnation, so the analysis can tell when the station restarted between
  // steps (job_run.cc).
  meta["stream_session"] = fmt::format("{:016x}", w.session);
  d.window = std::move(w);
  d.meta = std::move(meta);
  d.streamed = sink != nullptr;
  return d;
}

}  // namespace gyrocal::server
