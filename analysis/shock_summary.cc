// ShockResult bookkeeping: quantity names, option validation, width groups.
#include <algorithm>
#include <cmath>
#include <limits>

#include "gyrocal/analysis/shock.h"
#include "shock_detect.h"

namespace gyrocal::analysis {

namespace shock_internal {

std::vector<ShockWidthGroup> GroupByWidth(const std::vector<ShockPulse>& pulses, double tol) {
  std::vector<std::size_t> order(pulses.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return pulses[a].width_s < pulses[b].width_s;
  });
  std::vector<ShockWidthGroup> groups;
  double first = 0;
  for (std::size_t i : order) {
    if (groups.empty() || pulses[i].width_s - first > tol * first) {
      groups.emplace_back();
      first = pulses[i].width_s;
    }
    groups.back().pulse_indices.push_back(i);
  }
  for (ShockWidthGroup& g : groups) {
    const double m = static_cast<double>(g.pulse_indices.size());
    g.n_pulses = g.pulse_indices.size();
    double sw = 0, ss = 0, sd = 0;
    for (std::size_t i : g.pulse_indices) {
      sw += pulses[i].width_s;
      ss += pulses[i].sensitivity;
      sd += pulses[i].delay_s;
    }
    g.width_s = sw / m;
    g.sensitivity_mean = ss / m;
    g.delay_mean_s = sd / m;
    double vs = 0, vd = 0;
    for (std::size_t i : g.pulse_indices) {
      vs += (pulses[i].sensitivity - g.sensitivity_mean) *
            (pulses[i].sensitivity - g.sensitivity_mean);
      vd += (pulses[i].delay_s - g.delay_mean_s) * (pulses[i].delay_s - g.delay_mean_s);
    }
    g.sensitivity_std =
        g.n_pulses > 1 ? std::sqrt(vs / (m - 1)) : std::numeric_limits<double>::quiet_NaN();
    g.delay_std_s =
        g.n_pulses > 1 ? std::sqrt(vd / (m - 1)) : std::numeric_limits<double>::quiet_NaN();
  }
  return groups;
}

}  // namespace shock_internal

const char* ShockQuantityName(ShockQuantity q) {
  switch (q) {
    case ShockQuantity::kAngle:
      return "angle";
    case ShockQuantity::kRate:
      return "rate";
    case ShockQuantity::kAcceleration:
      return "acceleration";
  }
  return "?";
}

const char* ShockQuantityUnit(ShockQuantity q) {
  switch (q) {
    case ShockQuantity::kAngle:
      return "deg";
    case ShockQuantity::kRate:
      return "deg/s";
    case ShockQuantity::kAcceleration:
      return "deg/s^2";
  }
  return "?";
}

Status ShockOptions::Validate() const {
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  auto non_negative = [](double v) { return v >= 0 && std::isfinite(v); };
  if (!(cutoff_factor >= 2 && std::isfinite(cutoff_factor))) {
    return InvalidArgumentError("shock: cutoff_factor must be finite and >= 2");
  }
  if (!positive(min_width_s) || !positive(detection_threshold_sigma) ||
      !(detection_threshold_fraction >= 0 && detection_threshold_fraction < 1) ||
      !positive(plateau_margin_factor) || !positive(plateau_window_factor) ||
      !non_negative(max_delay_s) || !non_negative(same_width_tolerance) ||
      !positive(max_dt_relative_deviation)) {
    return InvalidArgumentError(
        "shock: min_width_s, detection_threshold_sigma, plateau factors and "
        "max_dt_relative_deviation must be > 0; detection_threshold_fraction in [0, 1); "
        "max_delay_s and same_width_tolerance >= 0");
  }
  if (!non_negative(reference_scale_relative_uncertainty) ||
      !non_negative(timebase_relative_uncertainty) ||
      !non_negative(timing_standard_uncertainty_s) || !non_negative(reference_resolution_deg) ||
      !non_negative(output_resolution)) {
    return InvalidArgumentError("shock: uncertainty inputs must be finite and >= 0");
  }
  return Status();
}

}  // namespace gyrocal::analysis
