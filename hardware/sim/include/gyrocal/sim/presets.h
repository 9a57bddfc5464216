// Named gyro presets: nominal devices of each grade for the simulated lab and the
// `gyrocal synth` demo. Values are the middle of the grade's typical ranges (geometric
// middle where a range spans more than a factor 2) unless required otherwise; every value
// and its source: docs/simulator.md "Gyro presets".
//
//   "fog-analog"     single-axis FOG with analog output: mV, 6.6 mV/(deg/s), ±500 deg/s,
//                    sensitivity sagging slightly at high rate
//   "tactical"       tactical FOG IMU axis (LN-200/KVH-1750 class), Δθ pulse output
//   "consumer-mems"  consumer MEMS (MPU-6000/BMI088 class), 16-bit rate output ±250 deg/s
//   "navigation"     navigation RLG axis (HG9900 class), Δθ pulse output
//
// Pure; thread-safe.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/sim/gyro_model.h"

namespace gyrocal::sim {

// The preset names, in the order above.
std::vector<std::string> GyroPresetNames();

// The parameters of preset `name`. NOT_FOUND, listing the valid names, for any other name.
Result<GyroErrorParams> GyroPreset(std::string_view name);

}  // namespace gyrocal::sim
