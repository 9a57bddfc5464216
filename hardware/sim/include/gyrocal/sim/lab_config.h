// The simulated lab's configuration file (TOML; docs/simulator.md is the reference and
// deploy/lab-sim.toml the example): a site and a list of stations, each with a table kind,
// a Modbus port, a sample rate and a mounted DUT.
//
// Station kinds and what they default to (every default can be overridden in the file):
//   rate_table         1 continuous vertical axis; position + rate; ±1000 deg/s, 500 deg/s²
//   position_table     3 continuous axes (inner z, middle x, outer z: any orientation);
//                      position + rate; ±300 deg/s, 200 deg/s²
//   vibration_exciter  1 vertical axis, ±20 deg travel; sine 0.5–500 Hz, ≤ 5 deg
//   shock_table        1 vertical axis, ±180 deg travel; half-sine 5–150 ms, ≤ 20000
//                      deg/s²; raw quadrature encoder output
// DUT models: "gyro" (a single-axis gyro from a preset of hardware/sim/presets.h, input axis
// x|y|z) or "imu" (an IMU triad drawn at a grade of imu_model.h), each with optional
// dynamics (delay_s, bandwidth_hz, damping).
//
// Pure parsing into plain structs; thread-compatible.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal::sim {

struct DutSpec {
  std::string model = "gyro";  // "gyro" | "imu"
  std::string preset =
      "fog-analog";        // gyro preset, or imu grade (consumer-mems|tactical|navigation)
  int input_axis = 2;      // gyro only: 0 x, 1 y, 2 z
  std::uint64_t seed = 0;  // 0: derived from the lab seed and the station's index
  DutDynamics dynamics;
};

struct StationSpec {
  std::string kind;  // rate_table | position_table | vibration_exciter | shock_table
  SimStationConfig config;
  DutSpec dut;
};

struct LabConfig {
  std::string name;
  std::vector<StationSpec> stations;
};

// Parses a lab file. INVALID_ARGUMENT with "file:line:column: message" for syntax errors,
// unknown keys, wrong types and bad values; NOT_FOUND when the file is missing.
Result<LabConfig> LoadLabConfig(const std::string& path);
Result<LabConfig> ParseLabConfig(std::string_view toml_text, std::string_view source_name);

// The configuration a station of `kind` gets before the file's overrides (the table above):
// capabilities and limits, kinematic axes, sample rate, physics step, encoder.
// INVALID_ARGUMENT for an unknown kind. Tests build their stations from it.
Result<SimStationConfig> StationKindDefaults(std::string_view kind);

// Builds the DUT of a station; `lab_seed` and `index` give the seed when spec.seed is 0.
Result<std::unique_ptr<SimDut>> MakeDut(const StationSpec& spec, double sample_rate_hz,
                                        std::uint64_t lab_seed, std::size_t index);

}  // namespace gyrocal::sim
