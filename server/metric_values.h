// MetricValues from the analysis library's results: each metric's standard uncertainty with
// its effective degrees of freedom and the coverage factor they give (docs/methods.md §10,
// "What a stored metric carries"). Private to the procedures.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/server/procedure.h"

namespace gyrocal::server {

// `value` with standard uncertainty `u` (NaN: not evaluated) resting on `dof` degrees of
// freedom (infinity: infinite or unknown), expanded with the 95 % factor k(dof).
inline MetricValue MetricWithDof(std::string metric, double value, std::string unit, double u,
                                 double dof = std::numeric_limits<double>::infinity()) {
  return {std::move(metric), value, std::move(unit), u, dof, analysis::CoverageFactor(dof)};
}

// The budget's value, combined standard uncertainty, ν_eff and k. A budget without
// components evaluated nothing, so its uncertainty is not evaluated (NaN), not 0.
inline MetricValue MetricFromBudget(std::string metric, std::string unit,
                                    const analysis::UncertaintyBudget& b) {
  const double u = b.components().empty() ? std::nan("") : b.combined_standard_uncertainty();
  return {std::move(metric), b.value(), std::move(unit), u, b.effective_dof(), b.coverage_factor()};
}

}  // namespace gyrocal::server
