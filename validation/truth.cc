#include "gyrocal/validation/truth.h"

#include <fmt/format.h>

#include <cmath>
#include <complex>

#include "gyrocal/analysis/earth.h"
#include "gyrocal/analysis/rate_scale_factor.h"
#include "gyrocal/analysis/response_model.h"
#include "gyrocal/sim/gyro_model.h"
#include "gyrocal/sim/imu_model.h"
#include "gyrocal/sim/lab_config.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/random.h"

namespace gyrocal::validation {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The site of every validation station: the demo lab's (deploy/lab-sim.toml).
constexpr double kLatitudeDeg = 52.2965;
constexpr double kHeightM = 81.0;

// Seed streams of a run (sim::DeriveSeed(seed, stream)): stable, so a run is reproducible.
constexpr std::uint64_t kDutTruthStream = 0;  // the unit's error parameters (IMU grades)
constexpr std::uint64_t kDutNoiseStream = 1;  // the DUT's noise
constexpr std::uint64_t kStationStream = 2;   // the station: encoder noise, reference errors

Result<sim::SimStationConfig> Station(std::string_view kind, std::string id, std::uint64_t seed,
                                      double sample_rate_hz, double speed,
                                      double certificate_relative) {
  GYROCAL_ASSIGN_OR_RETURN(sim::SimStationConfig c, sim::StationKindDefaults(kind));
  c.id = std::move(id);
  c.site.latitude_deg = kLatitudeDeg;
  c.site.height_m = kHeightM;
  if (sample_rate_hz > 0 && sample_rate_hz != c.sample_rate_hz) {
    c.sample_rate_hz = sample_rate_hz;
    c.table.physics_step_s = 1 / sample_rate_hz;
  }
  c.block_samples = static_cast<std::size_t>(std::max(1.0, std::round(c.sample_rate_hz / 4)));
  c.table.speed = speed;
  c.seed = sim::DeriveSeed(seed, kStationStream);
  c.reference_uncertainties.scale_relative = certificate_relative;
  c.DrawReferenceErrors();
  return c;
}

// rate_scale_factor: the analog FOG preset (its cubic sag and asymmetry exercise every rate
// metric) on a rate table at 200 Hz. Truth: the rate analysis of the DUT's noise-free step
// means at the rates the table really turned, (1 + ε)·Ω_i, plus the axial Earth rate the
// DUT senses on the vertical axis (docs/methods.md §5: it stays in the bias).
Result<ValidationSetup> RateSetup(std::uint64_t seed, std::string id, double speed) {
  constexpr double kRate = 200;
  ValidationSetup s;
  s.certificate_relative = 5e-6;
  s.certificate = "VALIDATION-RT";
  GYROCAL_ASSIGN_OR_RETURN(s.station, Station("rate_table", std::move(id), seed, kRate,
                                              speed > 0 ? speed : 2000, s.certificate_relative));
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams g, sim::GyroPreset("fog-analog"));
  g.sample_rate_hz = kRate;
  GYROCAL_ASSIGN_OR_RETURN(
      s.dut, sim::MakeSingleAxisGyroDut(g, {}, 2, sim::DeriveSeed(seed, kDutNoiseStream)));
  const std::vector<double> rates = {10, 50, 200, 450};
  s.params = {{"rates_dps", rates}, {"min_dwell_s", 10}};
  const double scale = 1 + s.station.reference_errors.scale;
  const double axial_dps = analysis::EarthRateEnuDph(kLatitudeDeg)[2] / 3600;
  s.truth = [g, rates, scale, axial_dps](const server::ProcedureOutput&) {
    std::map<std::string, double> t;
    auto model = sim::GyroModel::Create(g, 1);
    if (!model.ok()) return t;
    std::vector<analysis::RateStep> steps;
    for (double r : rates) {
      for (double omega : {r, -r}) {
        const double real = scale * omega;
        steps.push_back({real, (*model)->MeanOutput(real + axial_dps)});
      }
    }
    auto fit = analysis::AnalyzeRateScaleFactor(steps);
    if (!fit.ok()) return t;
    t["rate.scale_factor"] = fit->scale_factor;
    t["rate.bias"] = fit->bias;
    t["rate.nonlinearity_ppm"] = fit->nonlinearity_ppm;
    if (fit->asymmetry_ppm) t["rate.asymmetry_ppm"] = *fit->asymmetry_ppm;
    return t;
  };
  return s;
}

// allan_variance: the tactical preset (Δθ output, all five noise terms) on a rate table at
// rest, 200 Hz for one hour. Truth: the model's IEEE 952 coefficients (docs/simulator.md
// "DUT models": Q of the Allan model is the pulse weight/√12).
Result<ValidationSetup> AllanSetup(std::uint64_t seed, std::string id, double speed) {
  constexpr double kRate = 200;
  ValidationSetup s;
  s.certificate_relative = 5e-6;
  s.certificate = "VALIDATION-RT";
  GYROCAL_ASSIGN_OR_RETURN(s.station, Station("rate_table", std::move(id), seed, kRate,
                                              speed > 0 ? speed : 5000, s.certificate_relative));
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams g, sim::GyroPreset("tactical"));
  g.sample_rate_hz = kRate;
  GYROCAL_ASSIGN_OR_RETURN(
      s.dut, sim::MakeSingleAxisGyroDut(g, {}, 2, sim::DeriveSeed(seed, kDutNoiseStream)));
  s.params = {{"duration_s", 3600}};
  s.truth = [g](const server::ProcedureOutput&) {
    return std::map<std::string, double>{
        {"allan.quantization_deg", g.angle_quantum_deg / std::sqrt(12.0)},
        {"allan.arw_deg_per_sqrt_h", g.arw_deg_per_sqrt_h},
        {"allan.bias_instability_dph", g.bias_instability_deg_per_h},
        {"allan.rrw_dph_per_sqrt_h", g.rrw_deg_per_h_per_sqrt_h},
        {"allan.rate_ramp_dph2", g.rate_ramp_deg_per_h2}};
  };
  return s;
}

// multiposition: a tactical IMU drawn from the run's seed (a new unit each run), 16
// positions on the three-axis table at 100 Hz. Truth: the unit's error parameters.
Result<ValidationSetup> MultipositionSetup(std::uint64_t seed, std::string id, double speed) {
  constexpr double kRate = 100;
  ValidationSetup s;
  s.certificate_relative = 5e-6;
  s.certificate = "VALIDATION-PT";
  GYROCAL_ASSIGN_OR_RETURN(s.station, Station("position_table", std::move(id), seed, kRate,
                                              speed > 0 ? speed : 2000, s.certificate_relative));
  sim::ImuErrorParams imu =
      sim::DrawImu(sim::ImuGrade::kTactical, sim::DeriveSeed(seed, kDutTruthStream));
  imu.sample_rate_hz = kRate;
  GYROCAL_ASSIGN_OR_RETURN(s.dut, sim::MakeImuDut(imu, {}, sim::DeriveSeed(seed, kDutNoiseStream)));
  s.params = {{"positions", 16}, {"dwell_s", 30}, {"settle_s", 2}};
  // The DUT model's noise model, as a lab would register it from the grade's datasheet
  // values (the demo's deploy/demo/model.json does the same): white noise and the
  // Gauss–Markov bias instability with the unit's correlation time.
  const sim::ImuGradeSpec spec = sim::GradeSpec(sim::ImuGrade::kTactical);
  for (const char* a : {"ax", "ay", "az"}) {
    s.dut_context.noise.push_back(
        {{a, spec.accel_noise_density_mps2_per_sqrt_hz, "m/s^2/sqrt(Hz)",
          spec.accel_bias_instability_mps2, "m/s^2", imu.bias_instability_tau_c_s, 0, ""},
         "DUT model (validation, tactical grade)"});
  }
  for (const char* g : {"gx", "gy", "gz"}) {
    s.dut_context.noise.push_back(
        {{g, spec.gyro_arw_deg_per_sqrt_h, "deg/sqrt(h)", spec.gyro_bias_instability_dph, "deg/h",
          imu.bias_instability_tau_c_s, 0, ""},
         "DUT model (validation, tactical grade)"});
  }
  s.truth = [imu](const server::ProcedureOutput&) {
    std::map<std::string, double> t;
    constexpr const char* kXyz[] = {"x", "y", "z"};
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string x = kXyz[i];
      t["accel.bias_" + x + "_mps2"] = imu.accel_bias_mps2[i];
      t["accel.k2_" + x + "_per_mps2"] = imu.accel_k2_per_mps2[i];
      t["gyro.bias_" + x + "_dph"] = imu.gyro_bias_dph[i];
      for (std::size_t j = 0; j < 3; ++j) {
        const std::string xy = x + kXyz[j];
        t["accel.scale_misalignment_" + xy] = imu.accel_scale_misalignment[i][j];
        t["gyro.g_sensitivity_" + xy + "_dph_per_g"] = imu.gyro_g_sensitivity_dph_per_g[i][j];
        t["gyro.scale_misalignment_" + xy] = imu.gyro_scale_misalignment[i][j];
      }
    }
    return t;
  };
  return s;
}

// A gyro whose only sensitivity error is ε₀ (no asymmetry, nonlinearity or drift terms),
// so that its sensitivity is K(1 + ε₀) at every rate, frequency and pulse: the dynamic
// procedures' truths are then the dynamics' alone.
Result<sim::GyroErrorParams> CleanGyro(double rate_hz) {
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams g, sim::GyroPreset("tactical"));
  g.asymmetry_ppm = g.nonlinearity_square_ppm_fs = g.nonlinearity_cube_ppm_fs = 0;
  g.nonlinearity_abs_square_ppm_fs = 0;
  g.bias_instability_deg_per_h = g.rrw_deg_per_h_per_sqrt_h = g.rate_ramp_deg_per_h2 = 0;
  g.angle_quantum_deg = 0;
  g.sample_rate_hz = rate_hz;
  return g;
}

// frequency_response: the clean gyro with a 1 ms delay and a 120 Hz, ζ = 0.7 low-pass on the
// exciter at 10 kHz, four points 5–100 Hz. Truth: the response model fitted to the exact
// response of the simulated system (sim::DutDynamics::Response, as the simulator states it) at the
// same frequencies — the measurand is the model's delay and DC sensitivity (docs/methods.md §7.3).
Result<ValidationSetup> ResponseSetup(std::uint64_t seed, std::string id, double speed) {
  constexpr double kRate = 10000;
  ValidationSetup s;
  s.certificate_relative = 1e-4;
  s.certificate = "VALIDATION-VE";
  GYROCAL_ASSIGN_OR_RETURN(s.station, Station("vibration_exciter", std::move(id), seed, kRate,
                                              speed > 0 ? speed : 2000, s.certificate_relative));
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams g, CleanGyro(kRate));
  const sim::DutDynamics dyn{.delay_s = 1e-3, .bandwidth_hz = 120, .damping = 0.7};
  GYROCAL_ASSIGN_OR_RETURN(
      s.dut, sim::MakeSingleAxisGyroDut(g, dyn, 2, sim::DeriveSeed(seed, kDutNoiseStream)));
  const std::vector<std::pair<double, double>> fa = {{5, 1}, {20, 0.4}, {50, 0.15}, {100, 0.08}};
  nlohmann::json points = nlohmann::json::array();
  for (const auto& [f, amp] : fa) points.push_back({{"frequency_hz", f}, {"amplitude_deg", amp}});
  s.params = {{"points", points}, {"periods", 10}};
  const double k = g.scale_factor * (1 + 1e-6 * g.scale_factor_error_ppm);
  s.truth = [fa, dyn, k](const server::ProcedureOutput&) {
    std::map<std::string, double> t;
    std::vector<analysis::ResponsePoint> exact;
    for (const auto& [f, amp] : fa) {
      const std::complex<double> h = k * dyn.Response(f, kRate);
      exact.push_back({f, std::abs(h), -std::arg(h) * 180 / kPi, 0, 0});
    }
    analysis::ResponseModelOptions mo;
    mo.model = analysis::ResponseModelKind::kLowPass2Delay;
    Result<analysis::ResponseModelResult> m = analysis::FitResponseModel(exact, mo);
    if (!m.ok()) return t;
    t["response.dc_sensitivity"] = m->dc_sensitivity;
    t["response.delay_s"] = m->delay_s;
    if (m->bandwidth_3db_hz) t["response.bandwidth_3db_hz"] = *m->bandwidth_3db_hz;
    return t;
  };
  return s;
}

// shock_delay: the clean gyro with a pure 0.5 ms delay (no low-pass: the delay is the same
// for every pulse width) on the shock table's quadrature encoder at 20 kHz, two widths, two
// pulses each. Truth: K(1 + ε₀) and the delay, for the overall and each width's metrics.
Result<ValidationSetup> ShockSetup(std::uint64_t seed, std::string id, double speed) {
  constexpr double kRate = 20000;
  ValidationSetup s;
  s.certificate_relative = 1e-3;
  s.certificate = "VALIDATION-ST";
  s.paced = false;
  GYROCAL_ASSIGN_OR_RETURN(s.station, Station("shock_table", std::move(id), seed, kRate,
                                              speed > 0 ? speed : 5, s.certificate_relative));
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams g, CleanGyro(kRate));
  const sim::DutDynamics dyn{.delay_s = 5e-4, .bandwidth_hz = 0, .damping = 0.7};
  GYROCAL_ASSIGN_OR_RETURN(
      s.dut, sim::MakeSingleAxisGyroDut(g, dyn, 2, sim::DeriveSeed(seed, kDutNoiseStream)));
  s.params = {
      {"pulses",
       {{{"width_s", 0.01}, {"peak_dps2", 10000}}, {{"width_s", 0.02}, {"peak_dps2", 5000}}}},
      {"repeats", 2},
      {"grating_pitch_deg", s.station.encoder.pitch_deg}};
  const double k = g.scale_factor * (1 + 1e-6 * g.scale_factor_error_ppm);
  s.truth = [k, dyn](const server::ProcedureOutput&) {
    std::map<std::string, double> t;
    for (const char* w : {"", "_w10ms", "_w20ms"}) {
      t[std::string("shock.sensitivity") + w] = k;
      t[std::string("shock.delay_s") + w] = dyn.delay_s;
    }
    return t;
  };
  return s;
}

using SetupFn = Result<ValidationSetup> (*)(std::uint64_t, std::string, double);

const std::vector<std::pair<std::string, SetupFn>>& Setups() {
  static const std::vector<std::pair<std::string, SetupFn>> kSetups = {
      {"multiposition", MultipositionSetup}, {"rate_scale_factor", RateSetup},
      {"allan_variance", AllanSetup},        {"frequency_response", ResponseSetup},
      {"shock_delay", ShockSetup},
  };
  return kSetups;
}

}  // namespace

std::vector<std::string> ValidationProcedures() {
  std::vector<std::string> names;
  for (const auto& [name, fn] : Setups()) names.push_back(name);
  return names;
}

Result<ValidationSetup> MakeValidationSetup(std::string_view procedure, std::uint64_t seed,
                                            std::string station_id, double speed) {
  for (const auto& [name, fn] : Setups()) {
    if (name == procedure) return fn(seed, std::move(station_id), speed);
  }
  return InvalidArgumentError(fmt::format("unknown procedure '{}'; known: {}", procedure,
                                          fmt::join(ValidationProcedures(), ", ")));
}

}  // namespace gyrocal::validation
