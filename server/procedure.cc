#include "gyrocal/server/procedure.h"

#include <fmt/format.h>

#include <limits>

#include "gyrocal/analysis/uncertainty.h"

namespace gyrocal::server {

bool IsRetryableStepError(StatusCode c) {
  return c == StatusCode::kUnavailable || c == StatusCode::kDeadlineExceeded ||
         c == StatusCode::kDataLoss || c == StatusCode::kAborted;
}

double CoverageFactorOf(const MetricValue& m) {
  if (m.coverage_factor > 0) return m.coverage_factor;
  return analysis::CoverageFactor(m.dof > 0 ? m.dof : std::numeric_limits<double>::infinity());
}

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
    // A table in fault or emergency stop accepts a stop and changes nothing (register map
    // §5.1), so a step that stops the table (a static record) would record a table that
    // only an operator can bring back: the step fails now, naming the fault, and is not
    // retried. (A motion command is refused there by the table itself.)
    if (st.mode == hardware::TableMode::kFault || st.mode == hardware::TableMode::kEmergencyStop) {
      return FailedPreconditionError(fmt::format(
          "the table is in {} (fault {}: {}); an operator must reset it",
          hardware::TableModeName(st.mode), hardware::FaultCodeName(st.fault), st.fault_text));
    }
    commanded = st.mode;
    return st.command_started_s();
  };
  // The motion must last through the window: a table stopped under it (link lost, the
  // watchdog, a fault) would otherwise leave rows of a table braking or at rest in the
  // window, which the settled flag alone does not show for a shock (never settled) nor for
  // a stop before the window starts. A stop holds the table idle.
  request.held_mode = [&]() -> std::optional<hardware::TableMode> {
    switch (commanded) {
      case hardware::TableMode::kPosition:
      case hardware::TableMode::kRate:
      case hardware::TableMode::kSine:
      case hardware::TableMode::kShock:
        return commanded;
      case hardware::TableMode::kIdle:
      case hardware::TableMode::kStopping:
        return hardware::TableMode::kIdle;
      default:
        return std::nullopt;
    }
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
