#include "gyrocal/analysis/result_json.h"

#include <cmath>

#include "json_util.h"

namespace gyrocal::analysis {

namespace {

using json_util::Num;
using nlohmann::json;

json NumArray(const std::vector<AllanPoint>& pts, double AllanPoint::*field) {
  json a = json::array();
  for (const AllanPoint& p : pts) a.push_back(Num(p.*field));
  return a;
}

}  // namespace

json AllanResultToJson(const AllanResult& r) {
  json j;
  j["kind"] = "allan";
  j["json_version"] = kResultJsonVersion;
  j["tau_s"] = NumArray(r.points, &AllanPoint::tau_s);
  j["adev"] = NumArray(r.points, &AllanPoint::adev);
  j["adev_lo"] = NumArray(r.points, &AllanPoint::adev_lo);
  j["adev_hi"] = NumArray(r.points, &AllanPoint::adev_hi);
  j["n_samples"] = r.n_samples;
  j["rate_hz"] = r.sample_rate_hz;
  j["unit"] = RateUnitSymbol(r.effective_options.unit);
  j["mean"] = Num(r.mean);
  j["confidence"] = r.effective_options.confidence;
  j["taus"] = r.effective_options.taus.ToString();
  json m = json::array(), n_terms = json::array(), alpha = json::array(), measured = json::array();
  for (const AllanPoint& p : r.points) {
    m.push_back(p.m);
    n_terms.push_back(p.n_terms);
    alpha.push_back(p.noise_alpha);
    measured.push_back(p.noise_alpha_measured);
  }
  j["m"] = m;
  j["n_terms"] = n_terms;
  j["edf"] = NumArray(r.points, &AllanPoint::edf);
  j["noise_alpha"] = alpha;
  j["noise_alpha_measured"] = measured;
  if (r.effective_options.modified) {
    json a = json::array();
    for (const AllanPoint& p : r.points) a.push_back(Num(p.mdev));
    j["mdev"] = a;
  }
  if (r.effective_options.hadamard) {
    json a = json::array();
    for (const AllanPoint& p : r.points) a.push_back(Num(p.hdev));
    j["hdev"] = a;
  }
  if (r.effective_options.fit_noise) {
    json noise = json::object();
    for (const NoiseTermReport& t : r.noise) {
      json o;
      o["value"] = t.resolved ? Num(t.value) : json(nullptr);
      o["uncertainty"] = t.resolved ? Num(t.uncertainty) : json(nullptr);
      o["unit"] = t.unit;
      o["resolved"] = t.resolved;
      o["upper_limit"] = t.resolved ? json(nullptr) : Num(t.upper_limit);
      o["dominant_tau_s"] = std::isfinite(t.dominant_tau_min_s)
                                ? json::array({t.dominant_tau_min_s, t.dominant_tau_max_s})
                                : json(nullptr);
      o["per_sample_sigma"] = Num(t.per_sample_sigma);
      o["meaning"] = t.meaning;
      o["estimate"] = Num(t.estimate);
      o["estimate_uncertainty"] = Num(t.estimate_uncertainty);
      o["dof"] = std::isfinite(t.dof) ? json(t.dof) : json(nullptr);
      noise[std::string(NoiseTermKey(t.term))] = o;
    }
    j["noise"] = noise;
    const NoiseFitSummary& f = r.noise_fit;
    j["noise_fit"] = {{"converged", f.converged},
                      {"iterations", f.iterations},
                      {"chi2", Num(f.chi2)},
                      {"dof", f.dof},
                      {"reduced_chi2", Num(f.reduced_chi2)},
                      {"covariance_scaled", f.covariance_scaled},
                      {"generalized", f.generalized},
                      {"gls_rounds", f.gls_rounds},
                      {"message", f.message}};
  }
  // The options the numbers were computed with (what makes a stored result reproducible).
  const AllanOptions& o = r.effective_options;
  json enabled = json::object();
  for (int i = 0; i < kNumNoiseTerms; ++i) {
    enabled[std::string(NoiseTermKey(static_cast<NoiseTerm>(i)))] = o.noise_fit.enabled[i];
  }
  j["options"] = {{"sample_rate_hz", o.sample_rate_hz},
                  {"taus", o.taus.ToString()},
                  {"units", RateUnitName(o.unit)},
                  {"confidence", o.confidence},
                  {"mdev", o.modified},
                  {"hdev", o.hadamard},
                  {"fit_noise", o.fit_noise},
                  {"noise_terms_enabled", enabled},
                  {"resolve_sigma", o.noise_fit.resolve_sigma},
                  {"max_iterations", o.noise_fit.max_iterations}};
  j["warnings"] = r.warnings;
  return j;
}

json RateScaleFactorResultToJson(const RateScaleFactorResult& r) {
  json j;
  j["kind"] = "rate";
  j["json_version"] = kResultJsonVersion;
  j["scale_factor"] = Num(r.scale_factor);
  j["scale_factor_uncertainty"] = Num(r.scale_factor_uncertainty);
  j["bias"] = Num(r.bias);
  j["bias_uncertainty"] = Num(r.bias_uncertainty);
  j["nonlinearity_ppm"] = Num(r.nonlinearity_ppm);
  j["asymmetry_ppm"] = Num(r.asymmetry_ppm);
  j["asymmetry_uncertainty_ppm"] = Num(r.asymmetry_uncertainty_ppm);
  j["asymmetry_dof"] = r.asymmetry_dof;
  j["asymmetry_bias"] = Num(r.asymmetry_bias);
  j["uncertainty"] = {
      {"scale_factor", UncertaintyBudgetToJson(r.scale_factor_budget)},
      {"bias", UncertaintyBudgetToJson(r.bias_budget)},
      {"nonlinearity_ppm", UncertaintyBudgetToJson(r.nonlinearity_budget)},
      {"asymmetry_ppm",
       r.asymmetry_budget ? UncertaintyBudgetToJson(*r.asymmetry_budget) : nlohmann::json()}};
  j["scale_factor_positive"] = Num(r.scale_factor_positive);
  j["scale_factor_negative"] = Num(r.scale_factor_negative);
  j["residual_rms"] = Num(r.residual_rms);
  j["dof"] = r.dof;
  j["full_scale_rate_dps"] = Num(r.full_scale_rate_dps);
  json steps = json::array();
  for (const RateStepReport& s : r.steps) {
    steps.push_back({{"rate_dps", Num(s.rate_dps)},
                     {"output", Num(s.output)},
                     {"sensitivity", Num(s.sensitivity)},
                     {"residual", Num(s.residual)}});
  }
  j["steps"] = steps;
  json asym = json::array();
  for (const PerRateAsymmetry& a : r.per_rate_asymmetry_pct) {
    asym.push_back({{"rate_dps", Num(a.rate_dps)}, {"value", Num(a.value)}});
  }
  j["per_rate_asymmetry_pct"] = asym;
  json rep = json::array();
  for (const RateRepeatability& x : r.repeatability) {
    rep.push_back({{"rate_dps", Num(x.rate_dps)},
                   {"repeats", x.repeats},
                   {"output_mean", Num(x.output_mean)},
                   {"output_std", Num(x.output_std)},
                   {"sensitivity_std_ppm", Num(x.sensitivity_std_ppm)}});
  }
  j["repeatability"] = rep;
  if (r.polynomial) {
    json terms = json::array();
    for (const PolynomialTerm& t : r.polynomial->terms) {
      terms.push_back(
          {{"name", t.name}, {"value", Num(t.value)}, {"uncertainty", Num(t.uncertainty)}});
    }
    j["polynomial"] = {{"terms", terms},
                       {"residual_rms", Num(r.polynomial->residual_rms)},
                       {"dof", r.polynomial->dof},
                       {"asymmetry_ppm", Num(r.polynomial->asymmetry_ppm)},
                       {"condition_number", Num(r.polynomial->condition_number)}};
  } else {
    j["polynomial"] = nullptr;
  }
  const RateScaleFactorOptions& o = r.effective_options;
  j["options"] = {{"same_rate_tolerance_dps", o.same_rate_tolerance_dps},
                  {"polynomial", o.fit_polynomial},
                  {"poly_abs", o.poly_abs},
                  {"poly_square", o.poly_square},
                  {"poly_cube", o.poly_cube},
                  {"reference_rate_rel_uncertainty", o.reference_rate_rel_uncertainty},
                  {"reference_name", o.reference_name}};
  j["warnings"] = r.warnings;
  return j;
}

}  // namespace gyrocal::analysis
