// JSON form of the analysis results: the contract in docs/analysis-json.md. The CLI
// prints it (`gyrocal analyze ... --json`) and the server stores it with each result, so
// keys are add-only: never rename or remove one.
//
// Numbers that are undefined (NaN) are written as null.
#pragma once

#include <nlohmann/json.hpp>

#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/rate_scale_factor.h"
#include "gyrocal/analysis/uncertainty.h"

namespace gyrocal::analysis {

// Version of the JSON layout; bumped (add-only) when keys are added.
inline constexpr int kResultJsonVersion = 1;

nlohmann::json AllanResultToJson(const AllanResult& r);
nlohmann::json RateScaleFactorResultToJson(const RateScaleFactorResult& r);

// {"quantity", "unit", "value", "components": [{"name", "type" ("A"|"B"),
// "standard_uncertainty", "unit", "sensitivity", "contribution", "dof"}],
// "combined_standard_uncertainty", "coverage_factor", "expanded_uncertainty",
// "effective_dof"} (infinite dof → null). docs/analysis-json.md.
nlohmann::json UncertaintyBudgetToJson(const UncertaintyBudget& b);

// --- sine fit and frequency response (sine_json.cc) ---

struct SineFit;              // gyrocal/analysis/sine_fit.h
struct SineResponseResult;   // gyrocal/analysis/frequency_response.h
struct ResponseModelResult;  // gyrocal/analysis/response_model.h
// One channel's fit: frequency_hz, amplitude, phase_deg (at t = 0), … with uncertainties.
nlohmann::json SineFitToJson(const SineFit& f);
// kind "sine": frequency_hz, sensitivity, phase_lag_deg, reference_amplitude,
// output_amplitude, residual_rms, their uncertainties and budgets, both fits, options,
// warnings. docs/analysis-json.md.
nlohmann::json SineResponseResultToJson(const SineResponseResult& r);
// kind "response": dc_sensitivity, delay_s, bandwidth_3db_hz (or null),
// bandwidth_lower_bound_hz, model, parameters, residuals, candidates, uncertainty,
// options, warnings. docs/analysis-json.md.
nlohmann::json ResponseModelResultToJson(const ResponseModelResult& r);

// --- quadrature and shock (shock_json.cc) ---

struct ShockResult;    // gyrocal/analysis/shock.h
struct QuadratureFit;  // gyrocal/analysis/quadrature.h
// kind "shock": pulses (width_s, peak_reference, peak_output, sensitivity, delay_s, each
// with its _uncertainty; start_s, cutoff_hz, windows, uncertainty budgets), widths (per
// width group), units, detection, options, quadrature (null unless decoded), warnings.
// docs/analysis-json.md.
nlohmann::json ShockResultToJson(const ShockResult& r);
// offset_x, offset_y, amplitude (signal unit), amplitude_ratio, quadrature_error_deg,
// radius_residual_rms (relative), arc_periods, n_samples.
nlohmann::json QuadratureFitToJson(const QuadratureFit& f);

// --- multi-position (multiposition_json.cc) ---

struct MultipositionResult;  // gyrocal/analysis/multiposition.h
// kind "multiposition": accelerometer, gyro (each estimate with a same-shaped
// <name>_uncertainty), compensation, unidentifiable, residuals, fits, reference, options,
// uncertainty, solver, warnings. docs/analysis-json.md.
nlohmann::json MultipositionResultToJson(const MultipositionResult& r);

}  // namespace gyrocal::analysis
