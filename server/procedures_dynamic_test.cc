// The multiposition, frequency_response and shock_delay procedures run step by step on
// simulated stations (loopback Modbus + DDS), as the job engine will run them, against the
// simulator's truth; plus their parameter validation.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <complex>

#include "gyrocal/analysis/response_model.h"
#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/clock.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/sim/imu_model.h"
#include "gyrocal/sim/lab_config.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/sim_station.h"
#include "server/test_rig.h"

namespace gyrocal::server {
namespace {

constexpr double kPi = 3.14159265358979323846;

using testing::RunAll;
using testing::SimContext;
using Rig = testing::SimRig;

Rig Start(sim::SimStationConfig c, Result<std::unique_ptr<sim::SimDut>> dut) {
  return testing::StartRig(std::move(c), std::move(dut));
}

std::string Id(const char* tag) { return testing::StationId(tag); }

const MetricValue& Get(const ProcedureOutput& o, std::string_view key) {
  for (const MetricValue& m : o.metrics) {
    if (m.metric == key) return m;
  }
  ADD_FAILURE() << "no metric " << key;
  static const MetricValue kNone{};
  return kNone;
}

// A gyro whose only errors are a scale-factor error and white noise, so that the sensitivity
// truth is K(1 + ε₀) at every rate and frequency.
sim::GyroErrorParams CleanGyro(double rate_hz) {
  sim::GyroErrorParams g = *sim::GyroPreset("tactical");
  g.asymmetry_ppm = g.nonlinearity_square_ppm_fs = g.nonlinearity_cube_ppm_fs = 0;
  g.nonlinearity_abs_square_ppm_fs = 0;
  g.bias_instability_deg_per_h = g.rrw_deg_per_h_per_sqrt_h = g.rate_ramp_deg_per_h2 = 0;
  g.sample_rate_hz = rate_hz;
  return g;
}

// 16 positions with a table heading of 30° (the angle solver and the references turn with
// it): every estimate within 7.5σ of the IMU's truth — k = 5 (a seeded draw beyond 5σ is a
// bias) times 1.5 for the Gauss–Markov instability that makes the stop-independent fit
// 1.3–1.5× optimistic (tests/sim_lab_integration_test.cc, analysis/multiposition_mc_test.cc).
// The same steps analysed with the DUT's noise model (as the engine finds it in the DUT's
// model: the IMU's white noise and Gauss–Markov instability, docs/api.md "Noise model")
// need no such factor: their uncertainties hold for the correlated stops, so k = 5; no
// independence warning is left, and every metric's uncertainty is its budget's combined
// one, which lists the noise-model fit and the latitude and heading inputs.
TEST(DynamicProceduresTest, SixteenPositionsRecoverTheImuModel) {
  // lab_config.cc position_table defaults: 3 axes (inner z, middle x, outer z), 300 deg/s,
  // 200 deg/s², 100 Hz, physics 1 ms.
  sim::SimStationConfig c = *sim::StationKindDefaults("position_table");
  c.id = Id("proc_mp");
  c.table.speed = 200;
  c.block_samples = 50;
  c.site.latitude_deg = 48;
  c.site.height_m = 100;
  c.site.heading_deg = 30;
  sim::ImuErrorParams truth = sim::DrawImu(sim::ImuGrade::kTactical, 21);
  truth.sample_rate_hz = 100;
  Rig r = Start(c, sim::MakeImuDut(truth, {}, 5));
  auto p = MakeProcedure("multiposition", {{"positions", 16}, {"dwell_s", 30}, {"settle_s", 2}},
                         r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_EQ((*p)->steps().size(), 16u);
  SimContext ctx(*r.table, *r.acq);
  std::vector<StepData> steps;
  for (int i = 0; i < 16; ++i) {
    Result<StepData> d = (*p)->RunStep(i, ctx);
    ASSERT_TRUE(d.ok()) << d.status();
    steps.push_back(*std::move(d));
  }
  Result<ProcedureOutput> out = (*p)->Analyze(steps);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->analysis.at("kind"), "multiposition");
  EXPECT_TRUE((*p)->uses_dut_noise());
  const sim::ImuGradeSpec spec = sim::GradeSpec(sim::ImuGrade::kTactical);
  DutContext dut;
  for (const char* a : {"ax", "ay", "az"}) {
    dut.noise.push_back(
        {{a, spec.accel_noise_density_mps2_per_sqrt_hz, "m/s^2/sqrt(Hz)",
          spec.accel_bias_instability_mps2, "m/s^2", truth.bias_instability_tau_c_s, 0, ""},
         "DUT model imu-t"});
  }
  for (const char* g : {"gx", "gy", "gz"}) {
    dut.noise.push_back(
        {{g, spec.gyro_arw_deg_per_sqrt_h, "deg/sqrt(h)", spec.gyro_bias_instability_dph, "deg/h",
          truth.bias_instability_tau_c_s, 0, ""},
         "DUT model imu-t"});
  }
  Result<ProcedureOutput> modelled = (*p)->AnalyzeWithDut(steps, dut);
  ASSERT_TRUE(modelled.ok()) << modelled.status();
  constexpr const char* kXyz[] = {"x", "y", "z"};
  const auto check_all = [&](const ProcedureOutput& o, double k, const char* what) {
    double worst = 0;
    const auto check = [&](const std::string& key, double want) {
      const MetricValue& m = Get(o, key);
      ASSERT_GT(m.standard_uncertainty, 0) << key;
      EXPECT_NEAR(m.value, want, k * m.standard_uncertainty) << what << " " << key;
      worst = std::max(worst, std::abs(m.value - want) / m.standard_uncertainty);
    };
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string x = kXyz[i];
      check("accel.bias_" + x + "_mps2", truth.accel_bias_mps2[i]);
      check("accel.k2_" + x + "_per_mps2", truth.accel_k2_per_mps2[i]);
      check("gyro.bias_" + x + "_dph", truth.gyro_bias_dph[i]);
      for (std::size_t j = 0; j < 3; ++j) {
        const std::string xy = x + kXyz[j];
        check("accel.scale_misalignment_" + xy, truth.accel_scale_misalignment[i][j]);
        check("gyro.g_sensitivity_" + xy + "_dph_per_g", truth.gyro_g_sensitivity_dph_per_g[i][j]);
        check("gyro.scale_misalignment_" + xy, truth.gyro_scale_misalignment[i][j]);  // 16-pos.
      }
    }
    std::printf("multiposition (%s): worst |error|/sigma = %.2f\n", what, worst);
    return worst;
  };
  RecordProperty("worst_normalised_error",
                 std::to_string(check_all(*out, 5 * 1.5, "independent stops")));
  check_all(*modelled, 5, "noise model");
  EXPECT_EQ(Get(*out, "gyro.bias_x_dph").unit, "deg/h");
  // σ from the residuals (no noise model): every metric is its budget, whose fit component
  // rests on its axis' residual dof — 16 − 7 = 9 for the gyro parameters, 16 − 5 = 11 for
  // the accelerometer's — and whose other components (gravity, table angle, latitude,
  // heading) are type B with infinite dof, so by Welch–Satterthwaite ν_eff =
  // ν·(u_c/u_fit)⁴ ≥ ν; each k = t_0.975(ν_eff).
  for (const std::string x : kXyz) {
    for (const auto& [key, nu] : {std::pair{"gyro.bias_" + x + "_dph", 9.0},
                                  {"gyro.g_sensitivity_" + x + "x_dph_per_g", 9.0},
                                  {"accel.k2_" + x + "_per_mps2", 11.0},
                                  {"accel.scale_misalignment_" + x + x, 11.0}}) {
      const MetricValue& m = Get(*out, key);
      EXPECT_GE(m.dof, nu * (1 - 1e-12)) << key;
      EXPECT_EQ(m.coverage_factor, analysis::CoverageFactor(m.dof)) << key;
    }
  }

  const nlohmann::json& j = modelled->analysis;
  for (const nlohmann::json& w : j.at("warnings")) {
    EXPECT_EQ(w.get<std::string>().find("independent"), std::string::npos) << w;
  }
  bool plain_warned = false;
  for (const nlohmann::json& w : out->analysis.at("warnings")) {
    plain_warned = plain_warned || w.get<std::string>().find("independent") != std::string::npos;
  }
  EXPECT_TRUE(plain_warned);
  ASSERT_EQ(j.at("noise_model").size(), 6u);
  for (const nlohmann::json& n : j.at("noise_model")) {
    EXPECT_EQ(n.at("source"), "DUT model imu-t");
    EXPECT_EQ(n.at("bias_instability_kind"), "gauss-markov");
  }
  EXPECT_NEAR(j.at("noise_model")[3].at("white").get<double>(), 60 * spec.gyro_arw_deg_per_sqrt_h,
              1e-12);
  for (const nlohmann::json& f : j.at("fits")) EXPECT_EQ(f.at("covariance_source"), "noise model");
  // Every metric has its budget; the metric's uncertainty is the budget's combined one.
  ASSERT_EQ(j.at("uncertainty").size(), 36u);
  for (const nlohmann::json& b : j.at("uncertainty")) {
    std::vector<std::string> names;
    for (const nlohmann::json& c : b.at("components")) names.push_back(c.at("name"));
    ASSERT_EQ(names.size(), 5u) << b.at("parameter");
    EXPECT_EQ(names[0], "fit covariance (noise model, correlated stops)");
    EXPECT_EQ(b.at("components")[0].at("type"), "B");
    EXPECT_EQ(names[3], "site latitude (Earth rate and normal gravity)");
    EXPECT_EQ(names[4], "table heading (one error common to every position)");
  }
  const auto budget_u = [&](const std::string& parameter) {
    for (const nlohmann::json& b : j.at("uncertainty")) {
      if (b.at("parameter") == parameter)
        return b.at("combined_standard_uncertainty").get<double>();
    }
    ADD_FAILURE() << "no budget for " << parameter;
    return 0.0;
  };
  EXPECT_EQ(Get(*modelled, "gyro.bias_y_dph").standard_uncertainty, budget_u("gyro.bias_dph[1]"));
  EXPECT_EQ(Get(*modelled, "accel.scale_misalignment_zx").standard_uncertainty,
            budget_u("accelerometer.scale_misalignment[2][0]"));
  EXPECT_EQ(Get(*modelled, "gyro.g_sensitivity_xz_dph_per_g").standard_uncertainty,
            budget_u("gyro.g_sensitivity_dph_per_g[0][2]"));
  // The heading error moves the Earth-rate-driven gyro scale/misalignment (30° here), so its
  // budget carries it.
  const nlohmann::json* mg = nullptr;
  for (const nlohmann::json& b : j.at("uncertainty")) {
    if (b.at("parameter") == "gyro.scale_misalignment[0][1]") mg = &b;
  }
  ASSERT_NE(mg, nullptr);
  EXPECT_GT(mg->at("components")[4].at("contribution").get<double>(), 0);
}

// Vibration exciter (lab_config.cc vibration_exciter defaults: ±20° travel, 10 kHz, physics
// 2e-5 s), a gyro with 1 ms delay and a 120 Hz, ζ = 0.7 low-pass. Expected metrics: the
// response model fitted to the exact response of the digital DUT the simulator runs
// (DutDynamics::Response, docs/simulator.md "DUT dynamics") at the same frequencies. The
// bilinear warping shortens the phase delay at 5–50 Hz by 0.88 µs (3e-4 relative of
// τ + 2ζ/ω_n = 2.857 ms), about 1.1σ of the measured delay (σ ≈ 0.8 µs), so the analog value
// is only checked to 1 %. Bound 5σ of the reported uncertainty (a seeded draw beyond 5σ is a
// bias; the DUT noise is white, so the sine fits' σ is the right scale).
TEST(DynamicProceduresTest, FrequencyResponseRecoversDelayAndDcSensitivity) {
  constexpr double kRate = 10000;
  sim::SimStationConfig c = *sim::StationKindDefaults("vibration_exciter");
  c.id = Id("proc_fr");
  ASSERT_EQ(c.sample_rate_hz, kRate);
  c.table.speed = 1;
  c.block_samples = 500;
  const sim::GyroErrorParams g = CleanGyro(kRate);
  const sim::DutDynamics dyn{.delay_s = 1e-3, .bandwidth_hz = 120, .damping = 0.7};
  Rig r = Start(c, sim::MakeSingleAxisGyroDut(g, dyn, 2, 23));
  const std::vector<std::pair<double, double>> fa = {{5, 1}, {20, 0.4}, {50, 0.15}, {100, 0.08}};
  nlohmann::json points = nlohmann::json::array();
  for (const auto& [f, amp] : fa) points.push_back({{"frequency_hz", f}, {"amplitude_deg", amp}});
  auto p = MakeProcedure("frequency_response", {{"points", points}, {"periods", 10}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, *r.acq);
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->analysis.at("points").size(), fa.size());
  const double k = g.scale_factor * (1 + 1e-6 * g.scale_factor_error_ppm);
  std::vector<analysis::ResponsePoint> exact;
  for (const auto& [f, amp] : fa) {
    const std::complex<double> h = k * dyn.Response(f, kRate);
    exact.push_back({f, std::abs(h), -std::arg(h) * 180 / kPi, 0, 0});
  }
  analysis::ResponseModelOptions mo;
  mo.model = analysis::ResponseModelKind::kLowPass2Delay;
  Result<analysis::ResponseModelResult> want = analysis::FitResponseModel(exact, mo);
  ASSERT_TRUE(want.ok()) << want.status();
  const double analog_delay = dyn.delay_s + 2 * dyn.damping / (2 * kPi * dyn.bandwidth_hz);
  EXPECT_NEAR(want->delay_s, analog_delay, 0.01 * analog_delay);
  const MetricValue& s0 = Get(*out, "response.dc_sensitivity");
  const MetricValue& tau = Get(*out, "response.delay_s");
  EXPECT_EQ(s0.unit, "deg/s/(deg/s)");
  EXPECT_EQ(out->analysis.at("model").at("model"), "lowpass2_delay");
  EXPECT_NEAR(s0.value, want->dc_sensitivity, 5 * s0.standard_uncertainty);
  EXPECT_NEAR(tau.value, want->delay_s, 5 * tau.standard_uncertainty);
  std::printf("frequency_response: dc %.2f sigma, delay %.2f sigma (u = %.3g s)\n",
              (s0.value - want->dc_sensitivity) / s0.standard_uncertainty,
              (tau.value - want->delay_s) / tau.standard_uncertainty, tau.standard_uncertainty);
}

// Shock table (lab_config.cc shock_table defaults: quadrature encoder, pitch 0.1°, 20 kHz,
// physics 5e-5 s, 0.2 s plateau), a gyro with a pure 0.5 ms delay (no low-pass, so the delay
// truth is exact at every frequency): per width and overall, sensitivity K(1 + ε₀) and
// delay within 5σ of the reported (per-pulse RMS) uncertainty.
TEST(DynamicProceduresTest, ShockDelayRecoversSensitivityAndDelay) {
  constexpr double kRate = 20000;
  sim::SimStationConfig c = *sim::StationKindDefaults("shock_table");
  c.id = Id("proc_shock");
  ASSERT_EQ(c.sample_rate_hz, kRate);
  c.table.speed = 1;
  c.block_samples = 500;
  const sim::GyroErrorParams g = CleanGyro(kRate);
  const sim::DutDynamics dyn{.delay_s = 5e-4, .bandwidth_hz = 0, .damping = 0.7};
  Rig r = Start(c, sim::MakeSingleAxisGyroDut(g, dyn, 2, 29));
  auto p = MakeProcedure(
      "shock_delay",
      {{"pulses",
        {{{"width_s", 0.01}, {"peak_dps2", 10000}}, {{"width_s", 0.02}, {"peak_dps2", 5000}}}},
       {"repeats", 2},
       {"grating_pitch_deg", 0.1}},
      r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_EQ((*p)->steps().size(), 4u);
  SimContext ctx(*r.table, *r.acq);
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  const double k = g.scale_factor * (1 + 1e-6 * g.scale_factor_error_ppm);
  for (const char* w : {"", "_w10ms", "_w20ms"}) {
    const MetricValue& s = Get(*out, std::string("shock.sensitivity") + w);
    const MetricValue& d = Get(*out, std::string("shock.delay_s") + w);
    EXPECT_NEAR(s.value, k, 5 * s.standard_uncertainty) << w;
    EXPECT_NEAR(d.value, dyn.delay_s, 5 * d.standard_uncertainty) << w;
    std::printf("shock%s: sensitivity %.2f sigma, delay %.2f sigma (u = %.3g s)\n", w,
                (s.value - k) / s.standard_uncertainty,
                (d.value - dyn.delay_s) / d.standard_uncertainty, d.standard_uncertainty);
  }
  EXPECT_EQ(Get(*out, "shock.sensitivity").unit, "deg/s/(deg/s)");
}

// The table's link drops just after it acknowledged a shock: the controller stops it at
// once (stopping, then idle, no fault: register map §8), so the pulse is cut short. A shock
// never reports settled and its mode is not held after the pulse, so before the window's
// rows were checked for the shock mode the step returned that window and the job's analysis
// failed on it (or measured a truncated pulse). The step is ABORTED: the engine retries it.
class StoppedAfterTheShock final : public hardware::Turntable {
 public:
  StoppedAfterTheShock(hardware::Turntable& t, sim::SimStation& s) : t_(t), s_(s) {}
  Result<hardware::Capabilities> GetCapabilities() override { return t_.GetCapabilities(); }
  // The acknowledgement's status read, then the link loss the controller sees.
  Result<hardware::TableStatus> ReadStatus() override {
    Result<hardware::TableStatus> st = t_.ReadStatus();
    if (armed_) {
      armed_ = false;
      s_.table().WithController([](sim::TableController& c) { c.OnAllClientsDisconnected(); });
    }
    return st;
  }
  Status MoveTo(const hardware::MoveToCommand& c) override { return t_.MoveTo(c); }
  Status HoldRate(const hardware::HoldRateCommand& c) override { return t_.HoldRate(c); }
  Status Sine(const hardware::SineCommand& c) override { return t_.Sine(c); }
  Status Shock(const hardware::ShockCommand& c) override {
    armed_ = !fired_;  // the first shock only
    fired_ = true;
    return t_.Shock(c);
  }
  Status Stop() override { return t_.Stop(); }
  Status EmergencyStop() override { return t_.EmergencyStop(); }
  Status ResetFault() override { return t_.ResetFault(); }

 private:
  hardware::Turntable& t_;
  sim::SimStation& s_;
  bool armed_ = false, fired_ = false;
};

TEST(DynamicProceduresTest, AShockCutShortByAStopIsAbortedNotRecorded) {
  sim::SimStationConfig c = *sim::StationKindDefaults("shock_table");
  c.id = Id("proc_shock_cut");
  c.table.speed = 1;
  c.block_samples = 500;
  Rig r = Start(c, sim::MakeSingleAxisGyroDut(CleanGyro(c.sample_rate_hz), {}, 2, 31));
  auto p = MakeProcedure(
      "shock_delay",
      {{"pulses", {{{"width_s", 0.02}, {"peak_dps2", 5000}}}}, {"grating_pitch_deg", 0.1}},
      r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  StoppedAfterTheShock table(*r.table, *r.sim);
  SimContext ctx(table, *r.acq);
  Result<StepData> step = (*p)->RunStep(0, ctx);
  ASSERT_EQ(step.status().code(), StatusCode::kAborted) << step.status();
  EXPECT_NE(step.status().message().find("the table left shock mode"), std::string::npos)
      << step.status();
  // Run again (the decorator stops the table only once), the step records its pulse.
  Result<StepData> again = (*p)->RunStep(0, ctx);
  ASSERT_TRUE(again.ok()) << again.status();
}

// A shock carries the table on by its end rate (2aT/π = 64 deg/s for 5000 deg/s², 20 ms)
// through the 0.2 s plateau: about 13° per pulse. A table left 10° from its +180° limit
// (a job failed half-way, a pulse cut short and retried) ran into the limit on the next
// positive pulse (fault position_limit). Every step starts from the middle of the travel.
TEST(DynamicProceduresTest, EveryShockStartsFromTheMiddleOfTheTravel) {
  sim::SimStationConfig c = *sim::StationKindDefaults("shock_table");
  c.id = Id("proc_shock_mid");
  c.table.speed = 1;
  c.block_samples = 500;
  Rig r = Start(c, sim::MakeSingleAxisGyroDut(CleanGyro(c.sample_rate_hz), {}, 2, 37));
  ASSERT_TRUE(r.table->MoveTo({0, 170, 0, 0}).ok());
  ASSERT_TRUE(SystemClock::Instance().WaitFor(
      [&] {
        Result<hardware::TableStatus> st = r.table->ReadStatus();
        return st.ok() && st->all_settled() && std::abs(st->axes.at(0).angle_deg - 170) < 0.01;
      },
      std::chrono::seconds(20)));
  auto p = MakeProcedure("shock_delay",
                         {{"pulses", {{{"width_s", 0.02}, {"peak_dps2", 5000}}}},
                          {"repeats", 2},
                          {"grating_pitch_deg", 0.1}},
                         r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, *r.acq);
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  Result<hardware::TableStatus> st = r.table->ReadStatus();
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->fault, hardware::FaultCode::kNone) << st->fault_text;
  // Two pulses of opposite sign from 0°: the table ends within one pulse's travel of it.
  EXPECT_LT(std::abs(st->axes.at(0).angle_deg), 20);
}

TEST(DynamicProceduresTest, ParametersAndStationsAreValidated) {
  StationContext pos;
  pos.station_id = "p3";
  pos.capabilities.mode_support = hardware::kSupportsPosition;
  hardware::AxisLimits a;
  a.max_rate_dps = 100;
  a.max_accel_dps2 = 100;
  pos.capabilities.axes = {a, a, a};
  pos.latitude_deg = 45;
  auto eight = MakeProcedure("multiposition", {{"positions", 8}, {"dwell_s", 10}}, pos);
  ASSERT_TRUE(eight.ok()) << eight.status();
  EXPECT_EQ((*eight)->steps().size(), 8u);
  EXPECT_EQ(
      MakeProcedure("multiposition", {{"positions", 12}, {"dwell_s", 10}}, pos).status().code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeProcedure("multiposition", {{"positions", 8}}, pos).status().code(),
            StatusCode::kInvalidArgument);  // dwell_s is required
  EXPECT_EQ(
      MakeProcedure("multiposition", {{"dwell_s", 10}, {"channels", {"ax"}}}, pos).status().code(),
      StatusCode::kInvalidArgument);
  StationContext one = pos;
  one.capabilities.axes = {a};
  EXPECT_EQ(MakeProcedure("multiposition", {{"dwell_s", 10}}, one).status().code(),
            StatusCode::kFailedPrecondition);

  StationContext ex;
  ex.station_id = "ex";
  ex.capabilities.mode_support = hardware::kSupportsSine;
  a.max_rate_dps = 600;
  a.max_accel_dps2 = 2e6;
  a.sine_min_hz = 0.5;
  a.sine_max_hz = 500;
  a.sine_max_amplitude_deg = 5;
  ex.capabilities.axes = {a};
  const nlohmann::json ok_points = {{{"frequency_hz", 5}, {"amplitude_deg", 1}},
                                    {{"frequency_hz", 50}, {"amplitude_deg", 0.1}}};
  EXPECT_TRUE(MakeProcedure("frequency_response", {{"points", ok_points}}, ex).ok());
  const auto fr = MakeProcedure("frequency_response",
                                {{"points",
                                  {{{"frequency_hz", 5}, {"amplitude_deg", 1}},
                                   {{"frequency_hz", 5}, {"amplitude_deg", 8}}}}},
                                ex);
  EXPECT_EQ(fr.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(fr.status().message().find("points[1]"), std::string::npos) << fr.status();
  EXPECT_EQ(
      MakeProcedure("frequency_response", {{"points", ok_points}, {"dut_quantity", "jerk"}}, ex)
          .status()
          .code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeProcedure("frequency_response", {{"points", ok_points}}, pos).status().code(),
            StatusCode::kFailedPrecondition);

  StationContext sh;
  sh.station_id = "sh";
  sh.capabilities.mode_support = hardware::kSupportsShock;
  sh.capabilities.has_quadrature_output = true;
  a.shock_max_peak_dps2 = 20000;
  a.shock_min_width_s = 0.005;
  a.shock_max_width_s = 0.15;
  sh.capabilities.axes = {a};
  const nlohmann::json pulse = {{{"width_s", 0.01}, {"peak_dps2", 1000}}};
  EXPECT_TRUE(
      MakeProcedure("shock_delay", {{"pulses", pulse}, {"grating_pitch_deg", 0.1}}, sh).ok());
  const auto no_pitch = MakeProcedure("shock_delay", {{"pulses", pulse}}, sh);
  EXPECT_EQ(no_pitch.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(no_pitch.status().message().find("grating_pitch_deg"), std::string::npos);
  EXPECT_EQ(
      MakeProcedure(
          "shock_delay",
          {{"pulses", {{{"width_s", 0.01}, {"peak_dps2", 50000}}}}, {"grating_pitch_deg", 0.1}}, sh)
          .status()
          .code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeProcedure("shock_delay", {{"pulses", pulse}, {"repeats", 1.5}}, sh).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeProcedure("shock_delay", {{"pulses", pulse}}, ex).status().code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace gyrocal::server
