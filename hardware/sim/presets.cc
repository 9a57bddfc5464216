#include "gyrocal/sim/presets.h"

#include <string>

namespace gyrocal::sim {
namespace {

// Source tags (docs/simulator.md "Gyro presets", which lists every value): [M] the typical
// range of the grade (datasheets, textbooks), [S] a value published for a named device or
// tool, [req] the value the preset was required to have, [choice] ours where the ranges
// are silent (sample rates, saturation margins, the split of a nonlinearity figure into
// terms).

GyroErrorParams FogAnalog() {
  GyroErrorParams p;
  p.output_unit = "mV";
  p.scale_factor = 6.6;            // mV/(deg/s) [req]
  p.sample_rate_hz = 1000;         // DAQ rate of the analog channel [choice]
  p.full_scale_dps = 500;          // ±500 deg/s range [req]
  p.saturation_dps = 550;          // analog stage clips 10 % beyond range [choice]
  p.scale_factor_error_ppm = 200;  // tactical 100–500 ppm [M], geometric middle ≈ 220
  p.asymmetry_ppm = 50;            // tactical 20–100 ppm [M], middle ≈ 45
  // Sensitivity sag: U/Ω falls by 500 ppm at ±FS; after a least-squares line over ±FS this
  // leaves an IEEE max-residual nonlinearity of ≈ 200 ppm FS, the top of tactical 50–200
  // ppm FS [M] [choice].
  p.nonlinearity_cube_ppm_fs = -500;
  p.bias_dps = 1.2 / 3600;              // tactical turn-on 0.5–3 deg/h [M], middle 1.2 deg/h
  p.arw_deg_per_sqrt_h = 0.02;          // [req]; within tactical 0.012–0.07 [M]
  p.bias_instability_deg_per_h = 0.05;  // [req]; low end of tactical 0.05–0.5 [M]
  p.rrw_deg_per_h_per_sqrt_h = 0.1;     // low end of tactical 0.1–1 [M], matching its low B
  p.bias_instability_tau_min_s = 0.1;
  p.bias_instability_tau_max_s = 1e4;
  // No quantization: the analog output is continuous; the DAQ's ADC belongs to the
  // acquisition model.
  return p;
}

GyroErrorParams Tactical() {
  GyroErrorParams p;
  p.output_unit = "deg/s";
  p.scale_factor = 1.0;    // digital output in deg/s
  p.sample_rate_hz = 400;  // LN-200 class data rate [choice]
  p.full_scale_dps = 700;  // range ±490…1000 deg/s [M], geometric middle
  p.saturation_dps = 700;
  p.scale_factor_error_ppm = 200;  // 100–500 ppm [M]; [req] 200
  p.asymmetry_ppm = 50;            // 20–100 ppm [M]; [req] 50
  // 50–200 ppm FS [M]; [req] 100 ppm FS, split into an even (Ω²) and an odd (Ω³) part
  // [choice].
  p.nonlinearity_square_ppm_fs = 20;
  p.nonlinearity_cube_ppm_fs = 80;
  p.bias_dps = 1.2 / 3600;             // turn-on 0.5–3 deg/h [M], geometric middle
  p.arw_deg_per_sqrt_h = 0.05;         // 0.012–0.07 [M]; [req] 0.05
  p.bias_instability_deg_per_h = 0.3;  // 0.05–0.5 [M]; [req] 0.3
  p.rrw_deg_per_h_per_sqrt_h = 0.3;    // 0.1–1 [M]; [req] 0.3
  p.angle_quantum_deg = 1.5e-6 * 180.0 / 3.14159265358979323846;  // 1.5 µrad: 1–2 µrad/LSB [M]
  return p;
}

GyroErrorParams ConsumerMems() {
  GyroErrorParams p;
  p.output_unit = "deg/s";
  p.scale_factor = 1.0;
  p.sample_rate_hz = 200;  // [choice]
  p.full_scale_dps = 250;  // ±250 deg/s setting, low end of ±250…2000 [M]; [req]
  p.saturation_dps = 250;
  p.scale_factor_error_ppm = 10000;  // 1 %: 1–3 % untrimmed [M] (BMI270 ≈ 2 % [S]); [req]
  p.asymmetry_ppm = 1000;            // ~0.1 % [M]
  // 0.1–0.2 %FS [M]; [req] 0.1 %FS = 1000 ppm FS, split even/odd [choice].
  p.nonlinearity_square_ppm_fs = 200;
  p.nonlinearity_cube_ppm_fs = 800;
  p.bias_dps = 0.3;                  // 0.1–1 deg/s after trim [M], geometric middle
  p.arw_deg_per_sqrt_h = 0.3;        // 0.2–0.8 [M]; 0.30 [S: AirSim MPU-6000]; [req]
  p.bias_instability_deg_per_h = 5;  // 3–10 [M]; 4.6 [S: AirSim]; [req] 5
  p.rrw_deg_per_h_per_sqrt_h = 20;   // 10–50 [M, S: kalibr ADIS16448]; [req] 20
  p.output_lsb = 250.0 / 32768.0;    // 16-bit at ±250 deg/s = 1/131.072 deg/s [M]
  return p;
}

GyroErrorParams Navigation() {
  GyroErrorParams p;
  p.output_unit = "deg/s";
  p.scale_factor = 1.0;
  p.sample_rate_hz = 200;  // [choice]
  p.full_scale_dps = 630;  // ±400…1000 deg/s [M], geometric middle
  p.saturation_dps = 630;
  p.scale_factor_error_ppm = 3;        // 1–5 ppm [M]; [req] 3
  p.asymmetry_ppm = 1;                 // ≤ 1–2 ppm [M]
  p.nonlinearity_square_ppm_fs = 0.5;  // 1–5 ppm [M], ≈ 2 ppm FS split even/odd [choice]
  p.nonlinearity_cube_ppm_fs = 1.5;
  p.bias_dps = 0.003 / 3600;             // turn-on 0.002–0.005 deg/h [M]
  p.arw_deg_per_sqrt_h = 0.0015;         // 0.001–0.002 [S: gnss-ins-sim, PSINS]; [req]
  p.bias_instability_deg_per_h = 0.005;  // 0.002–0.01 [M]; [req] 0.005
  p.rrw_deg_per_h_per_sqrt_h = 0.0005;   // ≤ 0.001 [M]; [req] 0.0005
  p.angle_quantum_deg = 1.5 / 3600.0;    // 1.5″ per pulse: ~1–2″ (dithered RLG) [M]
  return p;
}

struct Preset {
  const char* name;
  GyroErrorParams (*make)();
};

constexpr Preset kPresets[] = {
    {"fog-analog", &FogAnalog},
    {"tactical", &Tactical},
    {"consumer-mems", &ConsumerMems},
    {"navigation", &Navigation},
};

}  // namespace

std::vector<std::string> GyroPresetNames() {
  std::vector<std::string> names;
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  return names;
}

Result<GyroErrorParams> GyroPreset(std::string_view name) {
  for (const Preset& p : kPresets) {
    if (name == p.name) return p.make();
  }
  std::string valid;
  for (const Preset& p : kPresets) {
    if (!valid.empty()) valid += ", ";
    valid += p.name;
  }
  return NotFoundError("unknown gyro preset '" + std::string(name) + "'; valid presets: " + valid);
}

}  // namespace gyrocal::sim
