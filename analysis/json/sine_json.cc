// JSON of the sine fit, the per-frequency response and the response-model fit
// (docs/analysis-json.md, `analyze sine` and `analyze response`).
#include "gyrocal/analysis/frequency_response.h"
#include "gyrocal/analysis/response_model.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/analysis/sine_fit.h"
#include "json_util.h"

namespace gyrocal::analysis {
namespace {

using json_util::Num;
using nlohmann::json;

json FitOptionsToJson(const SineFitOptions& o) {
  return {{"fit_drift", o.fit_drift},
          {"min_periods_known_frequency", o.min_periods_known_frequency},
          {"min_periods_free_frequency", o.min_periods_free_frequency},
          {"max_iterations", o.max_iterations},
          {"phase_step_tolerance_rad", o.phase_step_tolerance_rad},
          {"guess_relative_range", o.guess_relative_range}};
}

json ParameterToJson(const ModelParameter& p) {
  return {{"value", Num(p.value)}, {"uncertainty", Num(p.uncertainty)}, {"unit", p.unit}};
}

json ModelFitToJson(const ResponseModelFit& f) {
  json params = json::object();
  json names = json::array();  // the order of `correlation` (a JSON object has none)
  for (const ModelParameter& p : f.parameters) {
    params[p.name] = ParameterToJson(p);
    names.push_back(p.name);
  }
  json corr = json::array();
  for (const std::vector<double>& row : f.correlation) corr.push_back(json_util::NumVector(row));
  return {{"model", ResponseModelName(f.kind)},
          {"converged", f.converged},
          {"message", f.message},
          {"parameters", params},
          {"parameter_names", names},
          {"correlation", corr},
          {"chi2", Num(f.chi2)},
          {"dof", f.dof},
          {"reduced_chi2", Num(f.reduced_chi2)},
          {"aic", Num(f.aic)},
          {"magnitude_residual_rms", Num(f.magnitude_residual_rms)},
          {"phase_residual_rms_deg", Num(f.phase_residual_rms_deg)}};
}

}  // namespace

json SineFitToJson(const SineFit& f) {
  return {{"frequency_hz", Num(f.frequency_hz)},
          {"frequency_hz_uncertainty", Num(f.frequency_uncertainty_hz)},
          {"amplitude", Num(f.amplitude)},
          {"amplitude_uncertainty", Num(f.amplitude_uncertainty)},
          {"phase_deg", Num(f.phase_deg)},
          {"phase_deg_uncertainty", Num(f.phase_uncertainty_deg)},
          {"phase_at_centre_deg", Num(f.phase_at_centre_deg)},
          {"phase_at_centre_deg_uncertainty", Num(f.phase_at_centre_uncertainty_deg)},
          {"offset", Num(f.offset)},
          {"offset_uncertainty", Num(f.offset_uncertainty)},
          {"drift_per_s", Num(f.drift_per_s)},
          {"drift_per_s_uncertainty", Num(f.drift_uncertainty_per_s)},
          {"centre_time_s", Num(f.centre_time_s)},
          {"duration_s", Num(f.duration_s)},
          {"periods", Num(f.periods)},
          {"residual_rms", Num(f.residual_rms)},
          {"residual_std", Num(f.residual_std)},
          {"samples", f.samples},
          {"parameters", f.parameters},
          {"dof", f.dof},
          {"iterations", f.iterations},
          {"warnings", f.warnings}};
}

json SineResponseResultToJson(const SineResponseResult& r) {
  json j;
  j["kind"] = "sine";
  j["json_version"] = kResultJsonVersion;
  j["frequency_hz"] = Num(r.frequency_hz);
  j["sensitivity"] = Num(r.sensitivity);
  j["sensitivity_uncertainty"] = Num(r.sensitivity_uncertainty);
  j["phase_lag_deg"] = Num(r.phase_lag_deg);
  j["phase_lag_deg_uncertainty"] = Num(r.phase_lag_uncertainty_deg);
  j["reference_amplitude"] = Num(r.reference_amplitude);
  j["reference_phase_deg"] = Num(r.reference_phase_deg);
  j["output_amplitude"] = Num(r.output_amplitude);
  j["output_phase_deg"] = Num(r.output_phase_deg);
  j["residual_rms"] = Num(r.residual_rms);
  j["reference_residual_rms"] = Num(r.reference_residual_rms);
  j["reference_snr_db"] = Num(r.reference_snr_db);
  j["output_snr_db"] = Num(r.output_snr_db);
  j["conversion_order"] = r.conversion_order;
  j["dut_frequency_hz"] = Num(r.dut_frequency_hz);
  j["dut_frequency_hz_uncertainty"] = Num(r.dut_frequency_uncertainty_hz);
  j["dut_clock_offset_ppm"] = Num(r.dut_clock_offset_ppm);
  j["samples_total"] = r.samples_total;
  j["samples_used"] = r.samples_used;
  j["periods_used"] = Num(r.periods_used);
  j["reference_fit"] = SineFitToJson(r.reference_fit);
  j["output_fit"] = SineFitToJson(r.output_fit);
  j["uncertainty"] = {{"sensitivity", UncertaintyBudgetToJson(r.sensitivity_budget)},
                      {"phase_lag_deg", UncertaintyBudgetToJson(r.phase_lag_budget)}};
  const SineResponseOptions& o = r.effective_options;
  j["options"] = {{"reference", MotionQuantityName(o.reference_quantity)},
                  {"dut", MotionQuantityName(o.dut_quantity)},
                  {"trim_to_whole_periods", o.trim_to_whole_periods},
                  {"dut_free_frequency", o.dut_free_frequency},
                  {"reference_amplitude_rel_uncertainty", o.reference_amplitude_rel_uncertainty},
                  {"reference_phase_uncertainty_deg", o.reference_phase_uncertainty_deg},
                  {"timing_skew_uncertainty_s", o.timing_skew_uncertainty_s},
                  {"reference_resolution", o.reference_resolution},
                  {"output_resolution", o.output_resolution},
                  {"min_snr_db", o.min_snr_db},
                  {"warn_below_periods", o.warn_below_periods},
                  {"fit", FitOptionsToJson(o.fit)}};
  j["warnings"] = r.warnings;
  return j;
}

json ResponseModelResultToJson(const ResponseModelResult& r) {
  json j;
  j["kind"] = "response";
  j["json_version"] = kResultJsonVersion;
  j["model"] = ResponseModelName(r.model);
  j["selection"] = r.selection;
  j["weighted"] = r.weighted;
  j["dc_sensitivity"] = Num(r.dc_sensitivity);
  j["dc_sensitivity_uncertainty"] = Num(r.dc_sensitivity_uncertainty);
  j["delay_s"] = Num(r.delay_s);
  j["delay_s_uncertainty"] = Num(r.delay_uncertainty_s);
  j["bandwidth_3db_hz"] = Num(r.bandwidth_3db_hz);
  j["bandwidth_3db_hz_uncertainty"] =
      r.bandwidth_3db_hz ? Num(r.bandwidth_3db_uncertainty_hz) : json(nullptr);
  j["bandwidth_lower_bound_hz"] = Num(r.bandwidth_lower_bound_hz);
  j["phase_90deg_frequency_hz"] = Num(r.phase_90deg_frequency_hz);
  j["phase_90deg_frequency_hz_uncertainty"] =
      r.phase_90deg_frequency_hz ? Num(r.phase_90deg_frequency_uncertainty_hz) : json(nullptr);
  j["min_frequency_hz"] = Num(r.min_frequency_hz);
  j["max_frequency_hz"] = Num(r.max_frequency_hz);
  json params = json::object();
  for (const ModelParameter& p : r.parameters) params[p.name] = ParameterToJson(p);
  j["parameters"] = params;
  json res = json::array();
  for (const ResponseResidual& x : r.residuals) {
    res.push_back({{"frequency_hz", Num(x.frequency_hz)},
                   {"magnitude_rel", Num(x.magnitude_rel)},
                   {"phase_deg", Num(x.phase_deg)},
                   {"model_sensitivity", Num(x.model_sensitivity)},
                   {"model_phase_lag_deg", Num(x.model_phase_lag_deg)}});
  }
  j["residuals"] = res;
  json cands = json::array();
  for (const ResponseModelFit& f : r.candidates) cands.push_back(ModelFitToJson(f));
  j["candidates"] = cands;
  json unc = {{"dc_sensitivity", UncertaintyBudgetToJson(r.dc_sensitivity_budget)},
              {"delay_s", UncertaintyBudgetToJson(r.delay_budget)}};
  unc["bandwidth_3db_hz"] =
      r.bandwidth_3db_hz ? UncertaintyBudgetToJson(r.bandwidth_budget) : json(nullptr);
  j["uncertainty"] = unc;
  const ResponseModelOptions& o = r.effective_options;
  j["options"] = {
      {"model", o.model ? json(ResponseModelName(*o.model)) : json("auto")},
      {"selection_alpha", o.selection_alpha},
      {"reference_sensitivity_rel_uncertainty", o.reference_sensitivity_rel_uncertainty},
      {"reference_delay_uncertainty_s", o.reference_delay_uncertainty_s},
      {"max_iterations", o.max_iterations}};
  j["warnings"] = r.warnings;
  return j;
}

}  // namespace gyrocal::analysis
