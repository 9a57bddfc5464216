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

// --- quadrature and shock (shock_json.cc) ---

// --- multi-position (multiposition_json.cc) ---

}  // namespace gyrocal::analysis
