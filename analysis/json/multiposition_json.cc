// JSON of the multi-position result (docs/analysis-json.md, `analyze multiposition`).
// The keys (accelerometer.bias_mps2, ..., residuals) are the contract of that page.
#include "gyrocal/analysis/earth.h"
#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/analysis/result_json.h"
#include "json_util.h"

namespace gyrocal::analysis {

namespace {

using json_util::Num;
using nlohmann::json;

json V(const Vec3& v) { return json::array({Num(v[0]), Num(v[1]), Num(v[2])}); }
json M(const Mat3& m) { return json::array({V(m[0]), V(m[1]), V(m[2])}); }

// One channel's noise model (stop_noise.h) in the sensor's unit u: null source when none.
json Noise(const char* sensor, int axis, const StopNoiseModel& m, const char* u) {
  const std::string unit = u;
  return {{"sensor", sensor},
          {"axis", axis},
          {"source", m.given() ? json(m.source) : json()},
          {"white", Num(m.white)},
          {"white_unit", unit + "*sqrt(s)"},
          {"bias_instability", Num(m.bias_instability)},
          {"bias_instability_unit", unit},
          {"bias_instability_kind", m.correlation_time_s > 0 ? "gauss-markov" : "flicker"},
          {"correlation_time_s", Num(m.correlation_time_s)},
          {"rate_random_walk", Num(m.rate_random_walk)},
          {"rate_random_walk_unit", unit + "/sqrt(s)"}};
}

}  // namespace

json MultipositionResultToJson(const MultipositionResult& r) {
  const MultipositionOptions& o = r.effective_options;
  json j;
  j["kind"] = "multiposition";
  j["json_version"] = kResultJsonVersion;

  const AccelerometerEstimate& a = r.accelerometer;
  j["accelerometer"] = {{"bias_mps2", V(a.bias_mps2)},
                        {"bias_mps2_uncertainty", V(a.bias_mps2_uncertainty)},
                        {"scale_misalignment", M(a.scale_misalignment)},
                        {"scale_misalignment_uncertainty", M(a.scale_misalignment_uncertainty)},
                        {"k2_per_mps2", V(a.k2_per_mps2)},
                        {"k2_per_mps2_uncertainty", V(a.k2_per_mps2_uncertainty)}};
  const GyroEstimate& g = r.gyro;
  json gy = {{"bias_dph", V(g.bias_dph)},
             {"bias_dph_uncertainty", V(g.bias_dph_uncertainty)},
             {"g_sensitivity_dph_per_g", M(g.g_sensitivity_dph_per_g)},
             {"g_sensitivity_dph_per_g_uncertainty", M(g.g_sensitivity_dph_per_g_uncertainty)},
             {"scale_misalignment_estimated", g.scale_misalignment_estimated}};
  if (g.scale_misalignment_estimated) {
    gy["scale_misalignment"] = M(g.scale_misalignment);
    gy["scale_misalignment_uncertainty"] = M(g.scale_misalignment_uncertainty);
    gy["scale_misalignment_fixed"] = nullptr;
  } else {
    gy["scale_misalignment"] = nullptr;
    gy["scale_misalignment_uncertainty"] = nullptr;
    gy["scale_misalignment_fixed"] = M(g.scale_misalignment_fixed);
  }
  j["gyro"] = gy;

  const Compensation& c = r.compensation;
  j["compensation"] = {
      {"accelerometer",
       {{"formula",
         "f = C (f_meas - bias_mps2 - k2_per_mps2 * f^2), solved by fixed-point iteration "
         "from f = C (f_meas - bias_mps2)"},
        {"inverse_scale_misalignment", M(c.accel_inverse_scale_misalignment)},
        {"inverse_scale_misalignment_uncertainty",
         M(c.accel_inverse_scale_misalignment_uncertainty)},
        {"bias_mps2", V(a.bias_mps2)},
        {"k2_per_mps2", V(a.k2_per_mps2)}}},
      {"gyro",
       {{"formula", "omega = C (omega_meas - bias_dph - g_sensitivity_dph_per_g * f / 9.80665)"},
        {"inverse_scale_misalignment", M(c.gyro_inverse_scale_misalignment)},
        {"inverse_scale_misalignment_uncertainty",
         M(c.gyro_inverse_scale_misalignment_uncertainty)},
        {"bias_dph", V(g.bias_dph)},
        {"g_sensitivity_dph_per_g", M(g.g_sensitivity_dph_per_g)}}}};

  json un = json::array();
  for (const UnidentifiableCombination& u : r.unidentifiable) {
    json dir = json::array();
    for (double d : u.direction) dir.push_back(Num(d));
    un.push_back({{"sensor", u.sensor},
                  {"axis", u.axis},
                  {"parameters", u.parameters},
                  {"direction", dir},
                  {"relative_singular_value", Num(u.relative_singular_value)},
                  {"handling", u.handling}});
  }
  j["unidentifiable"] = un;

  json res = json::array();
  for (const PositionResidual& p : r.residuals) {
    res.push_back({{"position", p.position},
                   {"description", PositionDescription(p.position)},
                   {"f_reference_mps2", V(p.f_reference_mps2)},
                   {"omega_reference_dph", V(p.omega_reference_dph)},
                   {"f_residual_mps2", V(p.f_residual_mps2)},
                   {"omega_residual_dph", V(p.omega_residual_dph)},
                   {"f_normalized_residual", V(p.f_normalized_residual)},
                   {"omega_normalized_residual", V(p.omega_normalized_residual)},
                   {"start_s", Num(p.start_s)},
                   {"duration_s", Num(p.duration_s)}});
  }
  j["residuals"] = res;

  json fits = json::array();
  for (const AxisFit& f : r.fits) {
    fits.push_back({{"sensor", f.sensor},
                    {"axis", f.axis},
                    {"positions", f.positions},
                    {"parameters", f.parameters},
                    {"dof", f.dof},
                    {"sigma_source", SigmaSourceName(f.sigma_source)},
                    {"covariance_source", CovarianceSourceName(f.covariance_source)},
                    {"chi2", Num(f.chi2)},
                    {"residual_rms", Num(f.residual_rms)},
                    {"residual_sigma", Num(f.residual_sigma)},
                    {"parameter_names", f.parameter_names},
                    {"covariance", json_util::NumVector(f.covariance)}});
  }
  j["fits"] = fits;

  j["reference"] = {{"gravity_mps2", Num(r.gravity_mps2)},
                    {"gravity_source", r.gravity_source},
                    {"gravity_uncertainty_mps2", Num(r.gravity_uncertainty_mps2)},
                    {"earth_rate_enu_dph", V(r.earth_rate_enu_dph)},
                    {"earth_rate_dph", kEarthRateDph},
                    {"standard_gravity_mps2", kStandardGravityMps2}};
  j["options"] = {
      {"scheme", PositionCount(o.scheme)},
      {"latitude_deg", Num(o.latitude_deg)},
      {"height_m", Num(o.height_m)},
      {"heading_deg", Num(o.heading_deg)},
      {"gravity_mps2", Num(r.gravity_mps2)},
      {"gravity_source", r.gravity_source},
      {"gravity_given_mps2", Num(o.gravity_mps2)},
      {"gravity_uncertainty_mps2", Num(o.gravity_uncertainty_mps2)},
      {"normal_gravity_uncertainty_mps2", Num(o.normal_gravity_uncertainty_mps2)},
      {"table_angle_uncertainty_rad", Num(o.table_angle_uncertainty_rad)},
      {"accel_sigma_mps2", V(o.accel_sigma_mps2)},
      {"gyro_sigma_dph", V(o.gyro_sigma_dph)},
      {"gyro_scale_misalignment", o.gyro_scale_misalignment == GyroScaleMisalignmentMode::kFixed
                                      ? "fixed"
                                      : "estimate-if-identifiable"},
      {"gyro_scale_misalignment_fixed", M(o.gyro_scale_misalignment_fixed)},
      {"rank_threshold", Num(o.rank_threshold)},
      {"orientation_tolerance_g", Num(o.orientation_tolerance_g)},
      {"latitude_uncertainty_deg", Num(o.latitude_uncertainty_deg)},
      {"heading_uncertainty_deg", Num(o.heading_uncertainty_deg)}};
  json noise = json::array();
  for (int i = 0; i < 3; ++i) noise.push_back(Noise("accelerometer", i, o.accel_noise[i], "m/s^2"));
  for (int i = 0; i < 3; ++i) noise.push_back(Noise("gyro", i, o.gyro_noise[i], "deg/h"));
  j["noise_model"] = noise;
  json budgets = json::array();
  for (std::size_t i = 0; i < r.budgets.size(); ++i) {
    json b = UncertaintyBudgetToJson(r.budgets[i]);
    if (i < r.budget_parameters.size()) b["parameter"] = r.budget_parameters[i];
    budgets.push_back(std::move(b));
  }
  j["uncertainty"] = budgets;
  j["solver"] = {{"converged", r.solver.converged},
                 {"iterations", r.solver.iterations},
                 {"termination", r.solver.termination},
                 {"initial_cost", Num(r.solver.initial_cost)},
                 {"final_cost", Num(r.solver.final_cost)}};
  j["warnings"] = r.warnings;
  return j;
}

}  // namespace gyrocal::analysis
