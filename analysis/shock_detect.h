// Pulse detection and width grouping for AnalyzeShock (not installed, not public).
//
// The reference rate (central differences of the angle) is low-passed at
// f_det = min(3/min_width_s, f_s/8) and differentiated again; the noise floor σ is the
// MAD of that acceleration (×1.4826, a second pass without samples beyond 5σ);
// samples beyond max(threshold_sigma·σ, threshold_fraction·max|α|) form runs of one
// sign; each run's extremum and half-level crossings give a candidate (centre and a
// coarse base width = half-level span / (2/3)). Candidates whose base reaches into the
// first or last 2/f_det of the record are rejected as edge artefacts.
//
// Pure; thread-safe.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "gyrocal/analysis/shock.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis::shock_internal {

struct Candidate {
  int sign = 1;         // +1 accelerating, −1 braking
  double centre_s = 0;  // record time
  double width_s = 0;   // coarse base width
};

struct Detection {
  double cutoff_hz = 0;
  double noise_floor_dps2 = 0;
  double threshold_dps2 = 0;
  std::vector<Candidate> candidates;  // time order
  std::vector<std::string> rejected;  // why runs above the threshold were not taken
};

// Groups pulses whose widths lie within `tolerance` (relative) of the group's narrowest.
std::vector<ShockWidthGroup> GroupByWidth(const std::vector<ShockPulse>& pulses, double tolerance);

Result<Detection> DetectPulses(std::span<const double> angle_deg, double t0, double dt,
                               double min_width_s, double threshold_sigma,
                               double threshold_fraction);

}  // namespace gyrocal::analysis::shock_internal
