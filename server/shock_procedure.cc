// shock_delay: half-sine angular shocks on the shock table, each recorded from rest through
// the end-rate plateau, then the peak-ratio sensitivity and the delay of every pulse
// (docs/methods.md §8).
//
// The window of a step (wait_settled = false: the shock clears "settled" on purpose):
//   before the command  pre_s = max(0.05 s, 5·T) — the analysis' before-plateau window ends
//                       T before the pulse and is up to 2T long (ShockOptions defaults);
//   after it            T + 0.15 s — the pulse, then 0.15 s of the end-rate plateau. The
//                       table holds the plateau for 0.2 s (the simulated table's
//                       shock_plateau_s; a real table states its own) and then brakes, so the
//                       record stops 0.05 s of station time before the brake even when the
//                       acknowledgement comes that much after the pulse started.
// On an axis of limited travel that has position mode, each step first moves the table to
// the middle of its travel and waits until it reports settled there, so that every pulse
// (which carries the table on by its end rate through the plateau) has room whatever the
// steps before it did: a pulse cut short and retried, or a job failed half-way, would
// otherwise leave the table off centre and the next pulses would drive it into its travel
// limit (fault position_limit). Repeats alternate the pulse sign.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>

#include "gyrocal/analysis/result_json.h"
#include "gyrocal/analysis/shock.h"
#include "gyrocal/common/check.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"
#include "metric_values.h"
#include "procedure_params.h"

namespace gyrocal::server {

namespace {

constexpr std::string_view kType = "shock_delay";
constexpr double kPlateauRecordS = 0.15;
constexpr int kDefaultRepeats = 3;

std::string PulsesTimesRepeats(std::uint64_t pulses, std::uint64_t repeats) {
  return fmt::format("{} pulses × {} repeats", pulses, repeats);
}

struct PulseSpec {
  double width_s = 0;
  double peak_dps2 = 0;  // signed
};

class ShockDelayProcedure final : public Procedure {
 public:
  ShockDelayProcedure(std::vector<PulseSpec> specs, std::string channel,
                      analysis::ShockQuantity quantity, bool quadrature, double pitch_deg,
                      double reference_rel_u, std::int64_t max_record_samples,
                      std::optional<double> centre_deg)
      : specs_(std::move(specs)),
        channel_(std::move(channel)),
        quantity_(quantity),
        quadrature_(quadrature),
        pitch_deg_(pitch_deg),
        reference_rel_u_(reference_rel_u),
        max_record_samples_(static_cast<std::size_t>(max_record_samples)),
        centre_deg_(centre_deg) {
    for (const PulseSpec& s : specs_) {
      // The move back to the middle and its settling: about a second of station time.
      plan_.push_back({fmt::format("shock {:+g} deg/s^2, {:g} ms", s.peak_dps2, s.width_s * 1e3),
                       PreS(s) + s.width_s + 0.2 + 1 + (centre_deg_ ? 1 : 0),
                       PreS(s) + s.width_s + kPlateauRecordS});
    }
  }
  std::string_view type() const override { return kType; }
  const std::vector<StepPlan>& steps() const override { return plan_; }

  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    const PulseSpec& s = specs_.at(static_cast<std::size_t>(index));
    if (centre_deg_) {
      // To the middle of the travel, settled there (one settled row is enough).
      hardware::WindowRequest at;
      at.samples = 1;
      at.channels = {"table.axis0.angle"};
      at.command = [&] {
        return CommandAndAcknowledge(ctx.table(), [&] {
          return ctx.table().MoveTo({0, *centre_deg_, 0, 0});
        });
      };
      at.held_mode = [] { return hardware::TableMode::kPosition; };
      ctx.Activity(fmt::format("to {:g} deg, the middle of the travel", *centre_deg_));
      GYROCAL_RETURN_IF_ERROR(
          hardware::AcquireWindow(ctx.acquisition(), at, ctx.stop_token()).status());
    }
    hardware::WindowRequest req;
    req.wait_settled = false;
    req.pre_s = PreS(s);
    req.duration_s = s.width_s + kPlateauRecordS;
    req.max_record_samples = max_record_samples_;
    if (quadrature_) {
      req.channels = {"encoder.ux", "encoder.uy", "dut." + channel_};
    } else {
      req.channels = {"table.axis0.angle", "dut." + channel_};
    }
    return RunCommandedStep(ctx, index, plan_[static_cast<std::size_t>(index)].description,
                            std::move(req),
                            [&] {
                              return ctx.table().Shock({0, s.peak_dps2, s.width_s});
                            },
                            {{"width_s", s.width_s}, {"peak_dps2", s.peak_dps2}});
  }

  Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const override {
    analysis::ShockOptions o;
    o.dut_quantity = quantity_;
    o.reference_scale_relative_uncertainty = reference_rel_u_;
    nlohmann::json per_step = nlohmann::json::array();
    // Per commanded width: the sensitivity and delay budgets of every pulse.
    std::map<double, std::pair<std::vector<analysis::UncertaintyBudget>,
                               std::vector<analysis::UncertaintyBudget>>>
        by_width;
    std::string unit_out;
    for (const StepData& d : steps) {
      const hardware::Window& w = d.window;
      // The pulse's width is known from its command: detecting at half of it (the detection
      // low-pass at 3/(T/2) instead of min(3 kHz, f_s/8)) keeps the doubly differentiated
      // reference's noise floor far below the pulse. At the 1 ms default a 20 ms, 5000
      // deg/s² pulse on a 20 kHz quadrature reference had a floor of ~750 deg/s² and an
      // 8σ threshold above its own peak, so noise spikes were taken for the pulse.
      o.min_width_s = 0.5 * d.meta.at("width_s").get<double>();
      GYROCAL_ASSIGN_OR_RETURN(std::size_t out, w.Find("dut." + channel_));
      unit_out = w.channels[out].unit;
      std::vector<double> t(w.rows), y(w.rows);
      for (std::size_t i = 0; i < w.rows; ++i) {
        t[i] = static_cast<double>(i) * w.dt_s;
        y[i] = w.column(out)[i];
      }
      const auto column = [&](std::string_view name) -> Result<std::vector<double>> {
        GYROCAL_ASSIGN_OR_RETURN(std::size_t c, w.Find(name));
        std::vector<double> v(w.rows);
        for (std::size_t i = 0; i < w.rows; ++i) v[i] = w.column(c)[i];
        return v;
      };
      Result<analysis::ShockResult> r = InvalidArgumentError("unreachable");
      if (quadrature_) {
        GYROCAL_ASSIGN_OR_RETURN(std::vector<double> ux, column("encoder.ux"));
        GYROCAL_ASSIGN_OR_RETURN(std::vector<double> uy, column("encoder.uy"));
        r = analysis::AnalyzeShockQuadrature(t, ux, uy, y, pitch_deg_, o);
      } else {
        GYROCAL_ASSIGN_OR_RETURN(std::vector<double> angle, column("table.axis0.angle"));
        r = analysis::AnalyzeShock(t, angle, y, o);
      }
      if (!r.ok()) return r.status().WithContext(fmt::format("shock_delay: step {}", d.index));
      if (r->pulses.size() != 1) {
        return InvalidArgumentError(fmt::format("shock_delay: step {} shows {} pulses, expected 1",
                                                d.index, r->pulses.size()));
      }
      const analysis::ShockPulse& p = r->pulses[0];
      auto& w_budgets = by_width[d.meta.at("width_s").get<double>()];
      w_budgets.first.push_back(p.sensitivity_budget);
      w_budgets.second.push_back(p.delay_budget);
      per_step.push_back(analysis::ShockResultToJson(*r));
    }
    ProcedureOutput out;
    out.analysis = {{"kind", "shock_delay"}, {"json_version", 1}, {"steps", std::move(per_step)}};
    const std::string s_unit = unit_out + "/(" + analysis::ShockQuantityUnit(quantity_) + ")";
    // Each width's metrics are the means of its pulses, the overall ones the means of the
    // widths' (each width counts once: a width-dependent quantity is not pooled over
    // pulses), with budgets of means of repeats (docs/methods.md §8.5, §10) — the widths'
    // spread is the quantity's width dependence, not noise, so the overall mean propagates
    // the widths' budgets only.
    nlohmann::json budgets = nlohmann::json::object();
    std::vector<analysis::UncertaintyBudget> width_s, width_d;
    std::vector<MetricValue> per_width;
    for (const auto& [width, pulses] : by_width) {
      const std::string w = fmt::format("{:g}", width * 1e3);
      const std::string ks = "shock.sensitivity_w" + w + "ms", kd = "shock.delay_s_w" + w + "ms";
      width_s.push_back(analysis::MeanOfRepeats(ks, s_unit, pulses.first));
      width_d.push_back(analysis::MeanOfRepeats(kd, "s", pulses.second));
      per_width.push_back(MetricFromBudget(ks, s_unit, width_s.back()));
      per_width.push_back(MetricFromBudget(kd, "s", width_d.back()));
      budgets[ks] = analysis::UncertaintyBudgetToJson(width_s.back());
      budgets[kd] = analysis::UncertaintyBudgetToJson(width_d.back());
    }
    const analysis::UncertaintyBudget all_s =
        analysis::MeanOfRepeats("shock.sensitivity", s_unit, width_s, /*observed_scatter=*/false);
    const analysis::UncertaintyBudget all_d =
        analysis::MeanOfRepeats("shock.delay_s", "s", width_d, /*observed_scatter=*/false);
    budgets["shock.sensitivity"] = analysis::UncertaintyBudgetToJson(all_s);
    budgets["shock.delay_s"] = analysis::UncertaintyBudgetToJson(all_d);
    out.metrics.push_back(MetricFromBudget("shock.sensitivity", s_unit, all_s));
    out.metrics.push_back(MetricFromBudget("shock.delay_s", "s", all_d));
    out.metrics.insert(out.metrics.end(), per_width.begin(), per_width.end());
    out.analysis["uncertainty"] = std::move(budgets);
    return out;
  }

 private:
  static double PreS(const PulseSpec& s) { return std::max(0.05, 5 * s.width_s); }

  std::vector<PulseSpec> specs_;
  std::string channel_;
  analysis::ShockQuantity quantity_;
  bool quadrature_;
  double pitch_deg_;
  double reference_rel_u_;
  std::size_t max_record_samples_;
  std::optional<double> centre_deg_;  // the middle of a limited axis' travel, or none
  std::vector<StepPlan> plan_;
};

}  // namespace

Result<std::unique_ptr<Procedure>> MakeShockDelay(const nlohmann::json& p,
                                                  const StationContext& st) {
  GYROCAL_RETURN_IF_ERROR(params::OnlyKeys(
      p, kType, {"pulses", "repeats", "channel", "dut_quantity", "grating_pitch_deg"}));
  if (!st.capabilities.Supports(hardware::kSupportsShock) || st.capabilities.axes.empty() ||
      !(st.capabilities.axes[0].shock_max_peak_dps2 > 0)) {
    return FailedPreconditionError(fmt::format(
        "station {} cannot run {}: it needs an axis with shock mode", st.station_id, kType));
  }
  if (!p.contains("pulses") || !p.at("pulses").is_array() || p.at("pulses").empty()) {
    return InvalidArgumentError(
        "shock_delay: pulses must be a non-empty array of {width_s, peak_dps2}");
  }
  GYROCAL_ASSIGN_OR_RETURN(double repeats,
                           params::Number(p, kType, "repeats", kDefaultRepeats, 1, 1000));
  if (repeats != std::floor(repeats)) {
    return InvalidArgumentError("shock_delay: repeats must be a whole number");
  }
  const std::size_t n_pulses = p.at("pulses").size();
  const auto n_repeats = static_cast<std::uint64_t>(repeats);
  GYROCAL_RETURN_IF_ERROR(CheckStepCount(kType, n_pulses * n_repeats,
                                         PulsesTimesRepeats(n_pulses, n_repeats), st.limits));
  std::vector<PulseSpec> specs;
  for (std::size_t i = 0; i < p.at("pulses").size(); ++i) {
    const nlohmann::json& e = p.at("pulses")[i];
    const std::string where = fmt::format("{}: pulses[{}]", kType, i);
    GYROCAL_RETURN_IF_ERROR(params::OnlyKeys(e, where, {"width_s", "peak_dps2"}));
    GYROCAL_ASSIGN_OR_RETURN(double width, params::Number(e, where, "width_s", 0, 0, 10));
    GYROCAL_ASSIGN_OR_RETURN(double peak, params::Number(e, where, "peak_dps2", 0, 0, 1e9));
    if (!(width > 0) || !(peak > 0)) {
      return InvalidArgumentError(
          fmt::format("{}: width_s and peak_dps2 are required and > 0", where));
    }
    const Status ok =
        hardware::CheckCommand(st.capabilities, hardware::ShockCommand{0, peak, width});
    if (!ok.ok()) return InvalidArgumentError(fmt::format("{}: {}", where, ok.message()));
    for (int r = 0; r < static_cast<int>(repeats); ++r) {
      specs.push_back({width, r % 2 == 0 ? peak : -peak});
    }
  }
  GYROCAL_ASSIGN_OR_RETURN(std::string channel, params::String(p, kType, "channel", "out"));
  GYROCAL_ASSIGN_OR_RETURN(std::string q, params::String(p, kType, "dut_quantity", "rate"));
  analysis::ShockQuantity quantity = analysis::ShockQuantity::kRate;
  if (q == "angle") {
    quantity = analysis::ShockQuantity::kAngle;
  } else if (q == "acceleration") {
    quantity = analysis::ShockQuantity::kAcceleration;
  } else if (q != "rate") {
    return InvalidArgumentError(
        fmt::format("shock_delay: dut_quantity must be angle, rate or acceleration, got '{}'", q));
  }
  const bool quadrature = st.capabilities.has_quadrature_output;
  GYROCAL_ASSIGN_OR_RETURN(double pitch,
                           params::Number(p, kType, "grating_pitch_deg", 0, 1e-6, 360));
  if (quadrature && !(pitch > 0)) {
    return InvalidArgumentError(
        fmt::format("shock_delay: grating_pitch_deg is required (station {} has quadrature output)",
                    st.station_id));
  }
  const hardware::AxisLimits& axis = st.capabilities.axes[0];
  std::optional<double> centre;
  if (!axis.continuous && st.capabilities.Supports(hardware::kSupportsPosition)) {
    centre = 0.5 * (axis.min_angle_deg + axis.max_angle_deg);
  }
  return std::unique_ptr<Procedure>(new ShockDelayProcedure(
      std::move(specs), channel, quantity, quadrature, pitch, st.reference_relative_uncertainty,
      st.limits.max_record_samples, centre));
}

PlannedSteps ShockDelaySteps(const google::protobuf::Message& params) {
  const auto* p = google::protobuf::DynamicCastToGenerated<v1::ShockDelayParams>(&params);
  GYROCAL_CHECK(p != nullptr, "shock_delay: not a ShockDelayParams message");
  // A repeats outside [1, 1000] is the procedure's to refuse; it plans at least one.
  const std::uint64_t repeats = p->repeats() == 0 ? kDefaultRepeats : std::max(1, p->repeats());
  const auto pulses = static_cast<std::uint64_t>(p->pulses_size());
  return {pulses * repeats, PulsesTimesRepeats(pulses, repeats)};
}

}  // namespace gyrocal::server
