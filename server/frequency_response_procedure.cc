// frequency_response: one sine step per (frequency, amplitude) point on the vibration
// exciter, the sine-approximation response of the DUT against the table angle at each,
// then the response model over the points (docs/methods.md §7).
#include <fmt/format.h>

#include <cmath>

#include "gyrocal/analysis/frequency_response.h"
#include "gyrocal/analysis/response_model.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/check.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"
#include "metric_values.h"
#include "procedure_params.h"

namespace gyrocal::server {

namespace {

constexpr std::string_view kType = "frequency_response";

struct SinePoint {
  double frequency_hz = 0;
  double amplitude_deg = 0;
};

// The reference unit of the DUT's quantity, for the sensitivity unit.
const char* QuantityUnit(analysis::MotionQuantity q) {
  switch (q) {
    case analysis::MotionQuantity::kAngle:
      return "deg";
    case analysis::MotionQuantity::kRate:
      return "(deg/s)";
    case analysis::MotionQuantity::kAcceleration:
      return "(deg/s^2)";
  }
  return "?";
}

class FrequencyResponseProcedure final : public Procedure {
 public:
  FrequencyResponseProcedure(std::vector<SinePoint> points, double periods, std::string channel,
                             analysis::MotionQuantity quantity, double reference_rel_u,
                             std::int64_t max_record_samples)
      : points_(std::move(points)),
        periods_(periods),
        channel_(std::move(channel)),
        quantity_(quantity),
        reference_rel_u_(reference_rel_u),
        max_record_samples_(static_cast<std::size_t>(max_record_samples)) {
    for (const SinePoint& p : points_) {
      // Start-up to steady state is a few periods on the exciter (its own settled flag).
      plan_.push_back({fmt::format("sine {:g} Hz, {:g} deg, {:g} periods", p.frequency_hz,
                                   p.amplitude_deg, periods_),
                       (periods_ + 5) / p.frequency_hz + 1, periods_ / p.frequency_hz});
    }
  }
  std::string_view type() const override { return kType; }
  const std::vector<StepPlan>& steps() const override { return plan_; }

  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    const SinePoint& p = points_.at(static_cast<std::size_t>(index));
    hardware::WindowRequest req;
    req.duration_s = periods_ / p.frequency_hz;
    req.channels = {"table.axis0.angle", "dut." + channel_};
    req.max_record_samples = max_record_samples_;
    return RunCommandedStep(ctx, index, plan_[static_cast<std::size_t>(index)].description,
                            std::move(req),
                            [&] {
                              return ctx.table().Sine({0, p.frequency_hz, p.amplitude_deg});
                            },
                            {{"frequency_hz", p.frequency_hz},
                             {"amplitude_deg", p.amplitude_deg},
                             {"periods", periods_}});
  }

  Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const override {
    analysis::SineResponseOptions o;
    o.reference_quantity = analysis::MotionQuantity::kAngle;
    o.dut_quantity = quantity_;
    o.reference_amplitude_rel_uncertainty = reference_rel_u_;
    nlohmann::json per_point = nlohmann::json::array();
    std::vector<analysis::ResponsePoint> points;
    std::string unit_out;
    for (const StepData& d : steps) {
      const hardware::Window& w = d.window;
      GYROCAL_ASSIGN_OR_RETURN(std::size_t ref, w.Find("table.axis0.angle"));
      GYROCAL_ASSIGN_OR_RETURN(std::size_t out, w.Find("dut." + channel_));
      unit_out = w.channels[out].unit;
      // Both channels are rows of one stream (one clock): t = 0 at the window's first row.
      std::vector<double> t(w.rows);
      for (std::size_t i = 0; i < w.rows; ++i) t[i] = static_cast<double>(i) * w.dt_s;
      const double f = d.meta.at("frequency_hz").get<double>();
      Result<analysis::SineResponseResult> r =
          analysis::AnalyzeSineResponse(SampleView(t), w.column(ref), w.column(out), f, o);
      if (!r.ok()) return r.status().WithContext(fmt::format("frequency_response: {:g} Hz", f));
      per_point.push_back(analysis::SineResponseResultToJson(*r));
      points.push_back({f, r->sensitivity, r->phase_lag_deg, r->sensitivity_uncertainty,
                        r->phase_lag_uncertainty_deg});
    }
    analysis::ResponseModelOptions mo;
    mo.reference_sensitivity_rel_uncertainty = reference_rel_u_;
    GYROCAL_ASSIGN_OR_RETURN(analysis::ResponseModelResult m,
                             analysis::FitResponseModel(points, mo));
    ProcedureOutput out;
    out.analysis = {{"kind", "frequency_response"},
                    {"json_version", 1},
                    {"points", std::move(per_point)},
                    {"model", analysis::ResponseModelResultToJson(m)}};
    // The model's budgets: u_c, ν_eff and k (docs/methods.md §7.3, §10).
    out.metrics.push_back(MetricFromBudget("response.dc_sensitivity",
                                           unit_out + "/" + QuantityUnit(quantity_),
                                           m.dc_sensitivity_budget));
    out.metrics.push_back(MetricFromBudget("response.delay_s", "s", m.delay_budget));
    if (m.bandwidth_3db_hz) {
      out.metrics.push_back(
          MetricFromBudget("response.bandwidth_3db_hz", "Hz", m.bandwidth_budget));
    }
    return out;
  }

 private:
  std::vector<SinePoint> points_;
  double periods_;
  std::string channel_;
  analysis::MotionQuantity quantity_;
  double reference_rel_u_;
  std::size_t max_record_samples_;
  std::vector<StepPlan> plan_;
};

}  // namespace

Result<std::unique_ptr<Procedure>> MakeFrequencyResponse(const nlohmann::json& p,
                                                         const StationContext& st) {
  GYROCAL_RETURN_IF_ERROR(
      params::OnlyKeys(p, kType, {"points", "periods", "channel", "dut_quantity"}));
  if (!st.capabilities.Supports(hardware::kSupportsSine) || st.capabilities.axes.empty() ||
      !(st.capabilities.axes[0].sine_max_hz > 0)) {
    return FailedPreconditionError(fmt::format(
        "station {} cannot run {}: it needs an axis with sine mode", st.station_id, kType));
  }
  if (!p.contains("points") || !p.at("points").is_array() || p.at("points").size() < 2) {
    return InvalidArgumentError(
        "frequency_response: points must be an array of at least 2 {frequency_hz, "
        "amplitude_deg} (the model needs 2 frequencies)");
  }
  const std::size_t n_points = p.at("points").size();
  GYROCAL_RETURN_IF_ERROR(
      CheckStepCount(kType, n_points, fmt::format("{} points", n_points), st.limits));
  std::vector<SinePoint> points;
  for (std::size_t i = 0; i < n_points; ++i) {
    const nlohmann::json& e = p.at("points")[i];
    const std::string where = fmt::format("{}: points[{}]", kType, i);
    GYROCAL_RETURN_IF_ERROR(params::OnlyKeys(e, where, {"frequency_hz", "amplitude_deg"}));
    GYROCAL_ASSIGN_OR_RETURN(double f, params::Number(e, where, "frequency_hz", 0, 0, 1e6));
    GYROCAL_ASSIGN_OR_RETURN(double a, params::Number(e, where, "amplitude_deg", 0, 0, 360));
    if (!(f > 0) || !(a > 0)) {
      return InvalidArgumentError(
          fmt::format("{}: frequency_hz and amplitude_deg are required and > 0", where));
    }
    const Status ok = hardware::CheckCommand(st.capabilities, hardware::SineCommand{0, f, a});
    if (!ok.ok()) {
      return InvalidArgumentError(fmt::format("{}: {}", where, ok.message()));
    }
    points.push_back({f, a});
  }
  GYROCAL_ASSIGN_OR_RETURN(double periods, params::Number(p, kType, "periods", 20, 1, 1e6));
  GYROCAL_ASSIGN_OR_RETURN(std::string channel, params::String(p, kType, "channel", "out"));
  GYROCAL_ASSIGN_OR_RETURN(std::string q, params::String(p, kType, "dut_quantity", "rate"));
  Result<analysis::MotionQuantity> quantity = analysis::ParseMotionQuantity(q);
  if (!quantity.ok()) return quantity.status().WithContext("frequency_response: dut_quantity");
  return std::unique_ptr<Procedure>(new FrequencyResponseProcedure(
      std::move(points), periods, channel, *quantity, st.reference_relative_uncertainty,
      st.limits.max_record_samples));
}

PlannedSteps FrequencyResponseSteps(const google::protobuf::Message& params) {
  const auto* p = google::protobuf::DynamicCastToGenerated<v1::FrequencyResponseParams>(&params);
  GYROCAL_CHECK(p != nullptr, "frequency_response: not a FrequencyResponseParams message");
  const auto n = static_cast<std::uint64_t>(p->points_size());
  return {n, fmt::format("{} points", n)};
}

}  // namespace gyrocal::server
