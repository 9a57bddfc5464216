// Test helpers: position means of a simulated IMU (hardware/sim ImuModel) run through a
// scheme, and conversions between the sim's truth and the analysis' parameter layout.
#pragma once

#include <vector>

#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/sim/imu_model.h"

namespace gyrocal::analysis::testing {

struct StopTiming {
  double settle_s = 10;  // discarded after each move (docs/validation.md §6.2)
  double dwell_s = 120;  // averaged per stop
};

// Runs `imu` through positions 1..N of the scheme in order (one continuous record), with
// the references of the site and heading, and returns the stop means.
inline std::vector<PositionMeans> SimulatePositions(sim::ImuModel& imu, MultipositionScheme scheme,
                                                    double latitude_deg, double heading_deg,
                                                    double gravity_mps2, StopTiming t = {}) {
  std::vector<PositionMeans> out;
  for (int p = 1; p <= PositionCount(scheme); ++p) {
    const PositionReference r = ReferenceAt(p, latitude_deg, heading_deg, gravity_mps2);
    const sim::StopMean m = imu.Stop(r.f_body_mps2, r.omega_body_dph, t.settle_s, t.dwell_s);
    PositionMeans pm;
    pm.position = p;
    pm.f_mps2 = m.f_mps2;
    pm.omega_dph = m.omega_dph;
    out.push_back(pm);
  }
  return out;
}

// Noise-free means of the truth `p` (one sample per stop, no settling: no noise terms).
inline std::vector<PositionMeans> ExactPositions(const sim::ImuErrorParams& p,
                                                 MultipositionScheme scheme, double latitude_deg,
                                                 double heading_deg, double gravity_mps2) {
  sim::ImuErrorParams q = p;
  q.accel_noise_density_mps2_per_sqrt_hz = q.accel_bias_instability_mps2 = 0;
  q.gyro_arw_deg_per_sqrt_h = q.gyro_bias_instability_dph = 0;
  sim::ImuModel imu = *sim::ImuModel::Create(q, 1);
  return SimulatePositions(imu, scheme, latitude_deg, heading_deg, gravity_mps2,
                           {.settle_s = 0, .dwell_s = 1.0 / q.sample_rate_hz});
}

}  // namespace gyrocal::analysis::testing
