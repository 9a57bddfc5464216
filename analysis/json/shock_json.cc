// kind "shock" (docs/analysis-json.md, `analyze shock`).
#include <numbers>

#include "gyrocal/analysis/quadrature.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/analysis/shock.h"
#include "json_util.h"

namespace gyrocal::analysis {

namespace {

using json_util::Num;
using nlohmann::json;

json Window(const TimeWindow& w) { return json::array({Num(w.start_s), Num(w.end_s)}); }

json OptionsToJson(const ShockOptions& o) {
  return {{"dut", ShockQuantityName(o.dut_quantity)},
          {"cutoff_factor", Num(o.cutoff_factor)},
          {"differentiator", DifferentiatorName(o.differentiator)},
          {"min_width_s", Num(o.min_width_s)},
          {"detection_threshold_sigma", Num(o.detection_threshold_sigma)},
          {"detection_threshold_fraction", Num(o.detection_threshold_fraction)},
          {"plateau_margin_factor", Num(o.plateau_margin_factor)},
          {"plateau_window_factor", Num(o.plateau_window_factor)},
          {"max_delay_s", Num(o.max_delay_s)},
          {"same_width_tolerance", Num(o.same_width_tolerance)},
          {"max_dt_relative_deviation", Num(o.max_dt_relative_deviation)},
          {"reference_scale_relative_uncertainty", Num(o.reference_scale_relative_uncertainty)},
          {"timebase_relative_uncertainty", Num(o.timebase_relative_uncertainty)},
          {"timing_standard_uncertainty_s", Num(o.timing_standard_uncertainty_s)},
          {"reference_resolution_deg", Num(o.reference_resolution_deg)},
          {"output_resolution", Num(o.output_resolution)}};
}

}  // namespace

json QuadratureFitToJson(const QuadratureFit& f) {
  return {{"offset_x", Num(f.params.offset_x)},
          {"offset_y", Num(f.params.offset_y)},
          {"amplitude", Num(f.params.amplitude)},
          {"amplitude_ratio", Num(f.params.amplitude_ratio)},
          {"quadrature_error_deg", Num(f.params.quadrature_error_rad * 180 / std::numbers::pi)},
          {"radius_residual_rms", Num(f.radius_residual_rms)},
          {"arc_periods", Num(f.arc_periods)},
          {"n_samples", f.n_samples}};
}

json ShockResultToJson(const ShockResult& r) {
  json j;
  j["kind"] = "shock";
  j["json_version"] = kResultJsonVersion;
  const ShockQuantity q = r.effective_options.dut_quantity;
  j["dut"] = ShockQuantityName(q);
  j["reference_unit"] = ShockQuantityUnit(q);
  j["n_samples"] = r.n_samples;
  j["sample_rate_hz"] = Num(r.sample_rate_hz);
  j["detection"] = {{"cutoff_hz", Num(r.detection_cutoff_hz)},
                    {"noise_floor_dps2", Num(r.noise_floor_dps2)},
                    {"threshold_dps2", Num(r.detection_threshold_dps2)}};
  json pulses = json::array();
  for (const ShockPulse& p : r.pulses) {
    pulses.push_back({{"start_s", Num(p.start_s)},
                      {"start_s_uncertainty", Num(p.start_s_uncertainty)},
                      {"width_s", Num(p.width_s)},
                      {"width_s_uncertainty", Num(p.width_s_uncertainty)},
                      {"cutoff_hz", Num(p.cutoff_hz)},
                      {"peak_acceleration_dps2", Num(p.peak_acceleration_dps2)},
                      {"plateau_rate_change_dps", Num(p.plateau_rate_change_dps)},
                      {"peak_reference", Num(p.peak_reference)},
                      {"peak_reference_uncertainty", Num(p.peak_reference_uncertainty)},
                      {"peak_output", Num(p.peak_output)},
                      {"peak_output_uncertainty", Num(p.peak_output_uncertainty)},
                      {"sensitivity", Num(p.sensitivity)},
                      {"sensitivity_uncertainty", Num(p.sensitivity_uncertainty)},
                      {"delay_s", Num(p.delay_s)},
                      {"delay_s_uncertainty", Num(p.delay_s_uncertainty)},
                      {"delay_fit_residual_rms", Num(p.delay_fit_residual_rms)},
                      {"reference_peak_bias_relative", Num(p.reference_peak_bias_relative)},
                      {"plateau_before_s", Window(p.plateau_before)},
                      {"plateau_after_s", Window(p.plateau_after)},
                      {"delay_fit_window_s", Window(p.delay_fit)},
                      {"uncertainty",
                       {{"sensitivity", UncertaintyBudgetToJson(p.sensitivity_budget)},
                        {"delay_s", UncertaintyBudgetToJson(p.delay_budget)}}}});
  }
  j["pulses"] = pulses;
  json widths = json::array();
  for (const ShockWidthGroup& g : r.widths) {
    widths.push_back({{"width_s", Num(g.width_s)},
                      {"n_pulses", g.n_pulses},
                      {"sensitivity_mean", Num(g.sensitivity_mean)},
                      {"sensitivity_std", Num(g.sensitivity_std)},
                      {"delay_mean_s", Num(g.delay_mean_s)},
                      {"delay_std_s", Num(g.delay_std_s)},
                      {"pulses", g.pulse_indices}});
  }
  j["widths"] = widths;
  if (r.quadrature) {
    j["quadrature"] = QuadratureFitToJson(*r.quadrature);
    j["quadrature"]["grating_pitch_deg"] = Num(r.grating_pitch_deg);
  } else {
    j["quadrature"] = nullptr;
  }
  j["options"] = OptionsToJson(r.effective_options);
  j["warnings"] = r.warnings;
  return j;
}

}  // namespace gyrocal::analysis
