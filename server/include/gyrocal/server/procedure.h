// Procedures: one class per job type (docs/architecture.md). A procedure validates its parameters
// against the station, plans its steps, runs one step at a time — drive the table, acquire
// the step's window — and finally analyses the steps' raw data with the analysis library.
//
// The job engine owns everything around it: it checkpoints each StepData (a blob plus a
// step row) before running the next step, reuses checkpointed steps after a restart, retries
// a failed step, and stores the output with its verdict. So RunStep must be repeatable (the
// same step run again gives an equivalent window) and Analyze must be pure.
//
// Thread-safety: a procedure is used by one job thread.
#pragma once

#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/acquisition.h"
#include "gyrocal/hardware/turntable.h"
#include "gyrocal/hardware/window.h"
#include "gyrocal/server/job_limits.h"
#include "gyrocal/server/noise_models.h"

namespace gyrocal::server {

// What a procedure knows about the station it runs on (from the server config and the
// station's reference standard).
struct StationContext {
  std::string station_id;
  hardware::Capabilities capabilities;
  double latitude_deg = 0;
  double height_m = 0;
  double heading_deg = 0;
  double gravity_mps2 = 0;  // 0: WGS-84 normal gravity
  // Standard uncertainties of the site latitude and of the table heading, deg ([site] of
  // the server config); NaN: not stated, the method's default applies (docs/methods.md §9.6).
  double latitude_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();
  double heading_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();
  std::string certificate;  // reference standard certificate number
  // Relative standard uncertainty of the reference rate/angle scale (certificate, k = 1).
  double reference_relative_uncertainty = 0;
  // The station's sample rate as its stream publishes it (station Hz), read when the server
  // reached the station (docs/server.md "Startup"); 0: unknown, and what depends on it
  // (Allan's sample_rate_hz, max_record_samples) is checked when the step starts instead.
  double sample_rate_hz = 0;
  // The server's job limits ([limits] in the server config, job_limits.h).
  JobLimits limits;
};

struct StepPlan {
  std::string description;  // for progress: "hold +100 deg/s, 2 revolutions"
  double estimated_s = 0;   // station time the step takes (moves, settling, window)
  double record_s = 0;      // station time its window records (rows: record_s × the rate)
};

// One step's raw data: what the engine checkpoints.
struct StepData {
  int index = 0;
  hardware::Window window;
  nlohmann::json meta;  // what was commanded (e.g. {"rate_dps": -100, "revolutions": 2})
  // True: the window's rows went to the context's StepSink as they arrived (the window holds
  // none); the engine's checkpoint completes the blob they went to.
  bool streamed = false;
};

// Where a streaming step's rows go as they arrive (ProcedureContext::StreamStep): in the job
// engine, the writer of the step's blob.
class StepSink {
 public:
  virtual ~StepSink() = default;
  // Once, before the first row: the step as its blob's header describes it (index, meta, the
  // window's layout and row count; no data).
  virtual Status Begin(const StepData& header) = 0;
  // Whole rows of the window, in order.
  virtual Status Rows(std::span<const double> values) = 0;
};

struct MetricValue {
  std::string metric;  // docs/api.md keys, e.g. "rate.scale_factor"
  double value = 0;
  std::string unit;
  // NaN when the method does not evaluate one: stored and reported as "not evaluated",
  // never as an uncertainty of 0.
  double standard_uncertainty = 0;
  // The effective degrees of freedom of standard_uncertainty (ν_eff of its budget, n − p of
  // the fit it comes from); infinity when every component is type B, or unknown.
  double dof = std::numeric_limits<double>::infinity();
  // k of the expanded uncertainty k·u (docs/methods.md §10): the Student-t 95 % factor of
  // `dof` or the budget's own; 0: not given, the engine takes k(dof).
  double coverage_factor = 0;
};

// The k a metric's expanded uncertainty uses: its coverage_factor when given, else the
// Student-t 95 % factor of its dof (of infinitely many when the dof is not positive).
double CoverageFactorOf(const MetricValue& m);

// What the store says about the job's DUT, for a procedure that asks for it
// (Procedure::uses_dut_noise): the noise of its channels as ResolveDutNoise finds it (empty
// for a procedure that does not ask).
struct DutContext {
  std::vector<ResolvedNoise> noise;  // at most one per channel
};

struct ProcedureOutput {
  nlohmann::json analysis;  // the analysis JSON contract (docs/analysis-json.md)
  std::vector<MetricValue> metrics;
};

// The job engine's side of a running step.
class ProcedureContext {
 public:
  virtual ~ProcedureContext() = default;
  virtual hardware::Turntable& table() = 0;
  virtual hardware::Acquisition& acquisition() = 0;
  virtual std::stop_token stop_token() const = 0;
  // What the table is doing now, for progress reports.
  virtual void Activity(std::string text) = 0;
  // Station seconds of the current step already done (a long record filling up), so the
  // estimated time left can count down within a step.
  virtual void StepProgress(double /*done_s*/) {}
  // A fresh sink for the rows of the step about to be recorded, for a step that streams
  // (RunCommandedStep with `stream`): they go to the step's blob as they arrive, not into
  // memory. Owned by the context and valid until the next call; what a failed attempt
  // wrote is dropped. Null: this context keeps windows in memory.
  virtual StepSink* StreamStep() { return nullptr; }
};

class Procedure {
 public:
  virtual ~Procedure() = default;
  virtual std::string_view type() const = 0;  // "rate_scale_factor", ...
  virtual const std::vector<StepPlan>& steps() const = 0;
  // Drives the table and acquires step `index` (0-based). The engine retries a step that
  // failed UNAVAILABLE, DEADLINE_EXCEEDED, DATA_LOSS or ABORTED (job_engine.h); any other
  // code fails the job.
  virtual Result<StepData> RunStep(int index, ProcedureContext& ctx) = 0;
  // Pure: the steps' data (all of them, in order) → analysis JSON and metrics.
  virtual Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const = 0;
  // True: the analysis uses the DUT's channel noise (DutContext), which the engine then reads
  // from the store and hands to AnalyzeWithDut.
  virtual bool uses_dut_noise() const { return false; }
  // Pure, as Analyze, with what the store says about the DUT; the engine calls this one. The
  // default ignores the DUT.
  virtual Result<ProcedureOutput> AnalyzeWithDut(const std::vector<StepData>& steps,
                                                 const DutContext& /*dut*/) const {
    return Analyze(steps);
  }
};

// The codes of a failed step that the engine runs again (UNAVAILABLE, DEADLINE_EXCEEDED,
// DATA_LOSS, ABORTED: Procedure::RunStep); any other fails the job.
bool IsRetryableStepError(StatusCode code);

// Builds the procedure of a job type (the registry of job_types.h: its entry's `make`) from
// its parameters (the JSON form of the type's params message, docs/api.md), validated
// against the station: INVALID_ARGUMENT naming the field and the rule (or an unknown type,
// listing the types), FAILED_PRECONDITION when the station cannot run it (and why).
// The plan is then checked against the station's limits (CheckPlanLimits).
Result<std::unique_ptr<Procedure>> MakeProcedure(std::string_view type,
                                                 const nlohmann::json& params,
                                                 const StationContext& station);

// OK when a plan of `type` stays within station.limits (job_limits.h): at most
// max_steps_per_job steps, at most max_job_duration_s of station time in all, and, when the
// station's sample rate is known, at most max_record_samples rows per step's window.
// Otherwise INVALID_ARGUMENT naming the limit, the plan's value and the limit's.
Status CheckPlanLimits(std::string_view type, const std::vector<StepPlan>& steps,
                       const StationContext& station);

// A command followed by a status read: returns the station time of the acknowledgement, as
// hardware::WindowRequest::command wants it.
Result<double> CommandAndAcknowledge(hardware::Turntable& table,
                                     const std::function<Status()>& command);

// The common shape of a step: reports `activity`, sends `command` to the table, acquires
// the window `request` describes after the acknowledgement (request.command is set here),
// and wraps it as step `index` with `meta`. ABORTED (retryable) when a row of the window
// after the acknowledgement shows the table out of the mode the command put it in (position,
// rate, sine, shock; idle after a stop: WindowRequest::held_mode), or when, after the window,
// the table no longer runs the acknowledged position/rate/sine motion or is in fault or
// emergency stop: a table stopped under the step brakes and settles at rest, which the
// settled flag alone does not tell apart. FAILED_PRECONDITION (final) when the table is in
// fault or emergency stop right after the command (a stop is accepted there).
// `stream` (a long record): the rows go to ctx.StreamStep()'s sink as they arrive, when the
// context has one (StepData::streamed), instead of into the window.
Result<StepData> RunCommandedStep(ProcedureContext& ctx, int index, const std::string& activity,
                                  hardware::WindowRequest request,
                                  const std::function<Status()>& command, nlohmann::json meta,
                                  bool stream = false);

}  // namespace gyrocal::server
