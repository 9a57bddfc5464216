// The simulated lab against the analysis library, end to end: commands over Modbus TCP,
// samples over DDS (loopback), analysis of what arrived, compared with the simulator's
// truth: the physics and DUT models of docs/simulator.md, seen through the wire contracts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <vector>

#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/analysis/multiposition_scheme.h"
#include "gyrocal/analysis/quadrature.h"
#include "gyrocal/analysis/rate_scale_factor.h"
#include "gyrocal/analysis/shock.h"
#include "gyrocal/common/clock.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/hardware/window.h"
#include "gyrocal/sim/imu_model.h"
#include "gyrocal/sim/kinematics.h"
#include "gyrocal/sim/lab_config.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/sim_station.h"

namespace gyrocal {
namespace {

using namespace std::chrono_literals;
constexpr double kPi = 3.14159265358979323846;
constexpr double kLatitudeDeg = 45;
const double kEarthUpDps = 7.292115e-5 * 180 / kPi * std::sin(kLatitudeDeg * kPi / 180);

std::string Id(const char* s) { return std::string(s) + "_" + std::to_string(::getpid()); }

// Columns of every block received until `until` returns true (on the samples so far).
struct Recording {
  std::vector<hardware::ChannelInfo> channels;
  std::vector<std::vector<double>> columns;
  std::vector<double> t_s;
  std::size_t Column(std::string_view name) const {
    for (std::size_t i = 0; i < channels.size(); ++i) {
      if (channels[i].name == name) return i;
    }
    ADD_FAILURE() << "no channel " << name;
    return 0;
  }
};

template <class Until>
Status Record(hardware::Acquisition& acq, Recording* rec, Until until) {
  while (!until(*rec)) {
    Result<hardware::SampleBlock> b = acq.Next(5s);
    if (!b.ok()) return b.status();
    if (rec->channels.empty()) {
      rec->channels = b->channels;
      rec->columns.resize(b->channels.size());
    }
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      rec->t_s.push_back(b->t0_s + static_cast<double>(i) * b->dt_s);
      for (std::size_t c = 0; c < b->channels.size(); ++c) {
        rec->columns[c].push_back(b->data[i * b->channels.size() + c]);
      }
    }
  }
  return Status();
}

// A single-axis rate table (500 deg/s, 500 deg/s², 200 Hz, 5 ms physics step) at the test
// latitude, carrying a single-axis gyro of `preset` sampled at the station's rate. The
// subscriber exists before the station starts, so it sees the stream from its first block.
// The station runs on `clock`.
struct GyroRateTable {
  sim::SimStationConfig config;
  sim::GyroErrorParams gyro;
  std::unique_ptr<hardware::DdsAcquisition> sub;
  std::unique_ptr<sim::SimStation> station;
};

Result<GyroRateTable> StartGyroRateTable(const char* name, const char* preset, double speed,
                                         std::size_t block_samples, std::uint64_t seed,
                                         Clock& clock = SystemClock::Instance()) {
  GyroRateTable lab;
  sim::SimStationConfig& c = lab.config;
  c.id = Id(name);
  c.table.table.capabilities = hardware::testing::RateTable(500, 500);
  c.sample_rate_hz = 200;
  c.table.physics_step_s = 5e-3;
  c.table.speed = speed;
  c.block_samples = block_samples;
  c.site.latitude_deg = kLatitudeDeg;
  c.table.clock = &clock;
  GYROCAL_ASSIGN_OR_RETURN(lab.gyro, sim::GyroPreset(preset));
  lab.gyro.sample_rate_hz = c.sample_rate_hz;
  GYROCAL_ASSIGN_OR_RETURN(auto dut, sim::MakeSingleAxisGyroDut(lab.gyro, {}, 2, seed));
  GYROCAL_ASSIGN_OR_RETURN(lab.sub, hardware::DdsAcquisition::Create(c.id));
  GYROCAL_ASSIGN_OR_RETURN(lab.station, sim::SimStation::Start(c, std::move(dut)));
  return lab;
}

sim::GyroErrorParams Noiseless(sim::GyroErrorParams p) {
  p.arw_deg_per_sqrt_h = p.bias_instability_deg_per_h = p.rrw_deg_per_h_per_sqrt_h = 0;
  p.rate_ramp_deg_per_h2 = 0;
  p.angle_quantum_deg = p.output_lsb = 0;
  return p;
}

// Shock table: the quadrature signals decode (analysis library) to the table angle, and the
// shock analysis of the streamed record finds the commanded pulse and the DUT's delay.
TEST(SimLabIntegrationTest, ShockTableQuadratureDecodesAndThePulseIsRecovered) {
  // lab_config.cc shock_table defaults: ±180°, 20 kHz, physics 50 µs, quadrature encoder
  // with pitch 0.1°.
  sim::SimStationConfig c = *sim::StationKindDefaults("shock_table");
  c.id = Id("shock");
  c.table.speed = 5;
  c.block_samples = 1000;
  c.site.latitude_deg = kLatitudeDeg;
  Result<sim::GyroErrorParams> p = sim::GyroPreset("tactical");
  ASSERT_TRUE(p.ok());
  sim::GyroErrorParams gp = Noiseless(*p);
  gp.sample_rate_hz = c.sample_rate_hz;
  constexpr double kDutDelayS = 5e-4;
  auto dut = sim::MakeSingleAxisGyroDut(gp, {kDutDelayS, 0, 0.7}, 2, 3);
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto sub = hardware::DdsAcquisition::Create(c.id);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto st = sim::SimStation::Start(c, *std::move(dut));
  ASSERT_TRUE(st.ok()) << st.status();
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(table.ok()) << table.status();

  Recording rec;
  ASSERT_TRUE(Record(**sub, &rec, [](const Recording& r) { return r.t_s.size() >= 2000; }).ok());
  constexpr double kPeakDps2 = 8000, kWidthS = 0.02;
  ASSERT_TRUE((*table)->Shock({0, kPeakDps2, kWidthS}).ok());
  const std::size_t n0 = rec.t_s.size();
  ASSERT_TRUE(Record(**sub, &rec, [&](const Recording& r) {
                return r.t_s.size() >= n0 + 20000 * 3 / 10;  // the pulse and 0.2 s of plateau
              }).ok());
  EXPECT_EQ((*sub)->checker().losses(), 0u);

  const auto& ux = rec.columns[rec.Column("encoder.ux")];
  const auto& uy = rec.columns[rec.Column("encoder.uy")];
  const auto& angle = rec.columns[rec.Column("table.axis0.angle")];
  Result<analysis::QuadratureDecodeResult> dec = analysis::DecodeQuadrature(ux, uy, 0.1);
  ASSERT_TRUE(dec.ok()) << dec.status();
  // Noise floor: σ_φ ≈ (σ/a)·sqrt((1 + r²)/(2cos²α)) = 1e-3·1.04 rad (quadrature_test), as
  // angle pitch·σ_φ/2π = 1.7e-5 deg; 6σ bounds the largest of 10^4 samples.
  const double sigma_deg =
      0.1 * 1e-3 * std::sqrt((1 + 1.08 * 1.08) / (2 * std::pow(std::cos(4 * kPi / 180), 2))) /
      (2 * kPi);
  // The decoded angle is incremental (its zero is arbitrary): compare after removing the
  // mean offset.
  double offset = 0;
  for (std::size_t i = 0; i < angle.size(); ++i) offset += dec->angle_deg[i] - angle[i];
  offset /= static_cast<double>(angle.size());
  double max_err = 0, sum2 = 0;
  for (std::size_t i = 0; i < angle.size(); ++i) {
    const double e = dec->angle_deg[i] - angle[i] - offset;
    max_err = std::max(max_err, std::abs(e));
    sum2 += e * e;
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(angle.size()));
  // 6σ bounds the largest of 10^4 samples; the rms of n = 10^4 samples is within
  // 5/sqrt(2n) = 3.5 % of σ (χ² spread), and the Heydemann fit leaves a floor below that.
  EXPECT_LT(max_err, 6 * sigma_deg);
  EXPECT_NEAR(rms, sigma_deg, 5 / std::sqrt(2.0 * static_cast<double>(angle.size())) * sigma_deg);

  Result<analysis::ShockResult> r =
      analysis::AnalyzeShockQuadrature(rec.t_s, ux, uy, rec.columns[rec.Column("dut.out")], 0.1);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->pulses.size(), 1u);
  const analysis::ShockPulse& pulse = r->pulses[0];
  // Width: the estimator's shape bias is below 1e-4·T (shock_test); the servo follows the
  // commanded half-sine with feed-forward, so the pulse is the commanded one.
  EXPECT_NEAR(pulse.width_s, kWidthS, 1e-4 * kWidthS + 4 * pulse.width_s_uncertainty);
  // Rate DUT: the reference peak is the plateau ω_end = 2aT/π.
  const double omega_end = 2 * kPeakDps2 * kWidthS / kPi;
  EXPECT_NEAR(pulse.peak_reference, omega_end,
              4 * pulse.peak_reference_uncertainty + 1e-6 * omega_end);
  // Sensitivity: the noiseless gyro's mean-output slope between rest and the plateau.
  auto ref = sim::GyroModel::Create(gp, 1);
  ASSERT_TRUE(ref.ok());
  const double s_true =
      ((*ref)->MeanOutput(omega_end + kEarthUpDps) - (*ref)->MeanOutput(kEarthUpDps)) / omega_end;
  EXPECT_NEAR(pulse.sensitivity, s_true, 4 * pulse.sensitivity_uncertainty + 1e-6);
  // Delay: a pure delay, so the LS shift is the delay itself.
  EXPECT_NEAR(pulse.delay_s, kDutDelayS, 4 * pulse.delay_s_uncertainty + 1e-7);
}

// Rate table: a sweep in both directions over whole revolutions recovers the simulated
// gyro's scale factor, nonlinearity and asymmetry.
TEST(SimLabIntegrationTest, RateSweepRecoversScaleFactorNonlinearityAndAsymmetry) {
  Result<GyroRateTable> lab = StartGyroRateTable("rates", "fog-analog", 400, 200, 11);
  ASSERT_TRUE(lab.ok()) << lab.status();
  const sim::GyroErrorParams& gp = lab->gyro;
  hardware::DdsAcquisition* sub = lab->sub.get();
  hardware::ModbusTurntableOptions mo;
  mo.port = lab->station->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(table.ok());
  auto expected = sim::GyroModel::Create(gp, 1);
  ASSERT_TRUE(expected.ok());

  std::vector<analysis::RateStep> measured, ideal;
  constexpr double kDwellS = 36;                          // 1, 2, 5, 10, 20 and 45 revolutions
  const double sigma_n_dps = gp.arw_deg_per_sqrt_h / 60;  // white noise density, deg/√s
  for (double mag : {10.0, 20.0, 50.0, 100.0, 200.0, 450.0}) {
    for (double rate : {mag, -mag}) {
      // The window from the stream itself (AcquireWindow): settled after the command, then
      // kDwellS of samples = mag/10 whole revolutions at every rate. Equal dwells give every
      // step the same noise, so the unweighted fits' residual-based uncertainties hold.
      hardware::WindowRequest req;
      req.duration_s = kDwellS;
      req.channels = {"dut.out"};
      req.command = [&]() -> Result<double> {
        GYROCAL_RETURN_IF_ERROR((*table)->HoldRate({0, rate, 0}));
        GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus ack, (*table)->ReadStatus());
        return ack.command_started_s();
      };
      Result<hardware::Window> w = hardware::AcquireWindow(*sub, req);
      ASSERT_TRUE(w.ok()) << w.status();
      double mean = 0;
      for (std::size_t i = 0; i < w->rows; ++i) mean += w->column(0)[i];
      mean /= static_cast<double>(w->rows);
      measured.push_back({rate, mean});
      ideal.push_back({rate, (*expected)->MeanOutput(rate + kEarthUpDps)});
      // Each step mean within 5σ of the noise-free mean: σ² = K²(N²/T + (0.664·B)²) with
      // a margin for the drift terms (RRW over the whole sweep, < 0.2 σ here).
      const double dwell = kDwellS;
      const double b_dps = gp.bias_instability_deg_per_h / 3600;
      const double sigma = std::abs(gp.scale_factor) * std::sqrt(sigma_n_dps * sigma_n_dps / dwell +
                                                                 std::pow(0.664 * b_dps, 2));
      EXPECT_NEAR(mean, ideal.back().output, 5 * sigma + 1e-9) << rate;
    }
  }
  Result<analysis::RateScaleFactorResult> m = analysis::AnalyzeRateScaleFactor(measured);
  Result<analysis::RateScaleFactorResult> t = analysis::AnalyzeRateScaleFactor(ideal);
  ASSERT_TRUE(m.ok() && t.ok());
  // Each step mean carries σ_U ≈ K·N/sqrt(T) = 6.6·3.3e-4/6 = 3.7e-4 mV (white noise over
  // 36 s). Through the LS slope: σ_K = σ_U/sqrt(Σ(Ω − Ω̄)²) = 3.7e-4/703 = 5.2e-7
  // mV/(deg/s); the nonlinearity (max residual in ppm of K·Ω_max = 2970 mV) moves by at most
  // (|ΔU| + |ΔK|·Ω_max + |ΔB|)/2970 with each Δ ≲ 5σ: 5·(3.7e-4 + 2.4e-4 + 1.1e-4)/2970
  // ppm·1e6 = 1.2 ppm; the asymmetry a = 2(K₊ − K₋)/(K₊ + K₋) of the joint fit
  // U = K₊Ω₊ + K₋Ω₋ + b by σ_a = σ_U·sqrt(gᵀ(AᵀA)⁻¹g) with g = (1, −1, 0)/K, A the joint
  // design over these rates: 0.21 ppm (≤ 0.22). Bounds at 5σ.
  EXPECT_NEAR(m->scale_factor, t->scale_factor, 5 * 5.2e-7);
  EXPECT_NEAR(m->nonlinearity_ppm, t->nonlinearity_ppm, 1.2);
  ASSERT_TRUE(m->asymmetry_ppm && t->asymmetry_ppm);
  EXPECT_NEAR(*m->asymmetry_ppm, *t->asymmetry_ppm, 5 * 0.22);
  // And the polynomial model of the measured steps returns the simulated gyro's own terms
  // (gyro_model.h step 1): k1 = K(1 + ε₀), asymmetry 2·k_abs/k1 = a, k3 = K·c₃·10⁻⁶/FS²,
  // each within 5 of its reported standard uncertainties.
  analysis::RateScaleFactorOptions po;
  po.fit_polynomial = true;
  Result<analysis::RateScaleFactorResult> poly = analysis::AnalyzeRateScaleFactor(measured, po);
  ASSERT_TRUE(poly.ok() && poly->polynomial) << poly.status();
  auto term = [&](const char* name) {
    for (const analysis::PolynomialTerm& x : poly->polynomial->terms) {
      if (x.name == name) return x;
    }
    ADD_FAILURE() << name;
    return analysis::PolynomialTerm{};
  };
  const double k = gp.scale_factor;
  const analysis::PolynomialTerm k1 = term("k1"), ka = term("k_abs"), k3 = term("k3");
  EXPECT_NEAR(k1.value, k * (1 + gp.scale_factor_error_ppm * 1e-6), 5 * k1.uncertainty);
  EXPECT_NEAR(ka.value, k * gp.asymmetry_ppm * 1e-6 / 2, 5 * ka.uncertainty);
  EXPECT_NEAR(k3.value,
              k * gp.nonlinearity_cube_ppm_fs * 1e-6 / (gp.full_scale_dps * gp.full_scale_dps),
              5 * k3.uncertainty);
}

// A static record from the position of rest: the Allan analysis of what arrived recovers the
// simulated gyro's angle random walk and bias instability.
TEST(SimLabIntegrationTest, StaticRecordAllanRecoversArwAndBiasInstability) {
  // The recovery tests' tactical scenario at 200 Hz. At 5000x the station publishes a
  // 1000-sample block per millisecond, faster than a loaded machine may read; its clock
  // therefore moves only while fewer than 64 blocks wait in the reader's 256-block history.
  ManualClock clock(0);
  Result<GyroRateTable> lab = StartGyroRateTable("allan", "tactical", 5000, 1000, 6, clock);
  ASSERT_TRUE(lab.ok()) << lab.status();
  const sim::GyroErrorParams& gp = lab->gyro;
  const sim::SimStationConfig& c = lab->config;
  hardware::DdsAcquisition* sub = lab->sub.get();
  constexpr std::size_t kSamples = std::size_t{1} << 21;  // 2.9 h at 200 Hz
  Recording rec;
  const auto feed = [&](const Recording& r) {
    const std::uint64_t taken = r.t_s.size() / c.block_samples;
    while (r.t_s.size() < kSamples && lab->station->blocks_published() < taken + 64) {
      // Once the physics waits on the clock it has published what the last move produced.
      if (!SystemClock::Instance().WaitFor([&] { return clock.waiters() == 1; }, 30s, {}, 100us))
        break;
      clock.Advance(8ms);  // 40 station s: 8 blocks
    }
    return r.t_s.size() >= kSamples;
  };
  ASSERT_TRUE(Record(*sub, &rec, feed).ok());
  EXPECT_EQ(sub->checker().losses(), 0u);
  std::vector<double> y(rec.columns[rec.Column("dut.out")].begin(),
                        rec.columns[rec.Column("dut.out")].begin() + kSamples);
  analysis::AllanOptions o;
  o.sample_rate_hz = c.sample_rate_hz;
  Result<analysis::AllanResult> r = analysis::AnalyzeAllan(y, o);
  ASSERT_TRUE(r.ok()) << r.status();
  const analysis::NoiseTermReport& n = r->noise[1];
  const analysis::NoiseTermReport& b = r->noise[2];
  ASSERT_TRUE(n.resolved && b.resolved);
  // Pull bounds calibrated on the same scenario in tests/allan_recovery_test.cc (pull =
  // (estimate − target)/σ̂: N |mean| + 3 SD = 5.0, B 4.9), plus its model tolerances
  // (target vs truth: 1e-3 for N, 1 % for B under the Gauss–Markov sum).
  EXPECT_NEAR(n.value, gp.arw_deg_per_sqrt_h, 5.0 * n.uncertainty + 1e-3 * gp.arw_deg_per_sqrt_h);
  EXPECT_NEAR(b.value, gp.bias_instability_deg_per_h,
              4.9 * b.uncertainty + 0.01 * gp.bias_instability_deg_per_h);
}

// Position table: the 16 positions of docs/methods.md §9.1 commanded through Modbus (angles from
// the table's inverse kinematics), static dwells recorded over DDS, the multi-position fit
// of the means recovers the simulated IMU's accelerometer and gyro error terms.
TEST(SimLabIntegrationTest, SixteenPositionsOnThePositionTableRecoverTheImuModel) {
  // lab_config.cc position_table defaults: inner z, middle x, outer z; 100 Hz, physics 1 ms.
  sim::SimStationConfig c = *sim::StationKindDefaults("position_table");
  c.id = Id("mp");
  c.table.speed = 200;
  c.block_samples = 50;
  c.site.latitude_deg = kLatitudeDeg;
  c.site.height_m = 100;
  const sim::ImuErrorParams truth = [] {
    sim::ImuErrorParams p = sim::DrawImu(sim::ImuGrade::kTactical, 21);
    p.sample_rate_hz = 100;
    return p;
  }();
  auto dut = sim::MakeImuDut(truth, {}, 5);
  ASSERT_TRUE(dut.ok()) << dut.status();
  auto sub = hardware::DdsAcquisition::Create(c.id);
  ASSERT_TRUE(sub.ok());
  auto st = sim::SimStation::Start(c, *std::move(dut));
  ASSERT_TRUE(st.ok()) << st.status();
  hardware::ModbusTurntableOptions mo;
  mo.port = (*st)->modbus_port();
  auto table = hardware::ModbusTurntable::Connect(mo);
  ASSERT_TRUE(table.ok());
  Result<sim::TableKinematics> kin = sim::TableKinematics::Create(c.axes, c.mount, c.site);
  ASSERT_TRUE(kin.ok());

  constexpr double kDwellS = 30;
  std::vector<analysis::PositionMeans> means;
  for (int pos = 1; pos <= 16; ++pos) {
    Result<std::vector<double>> angles =
        kin->AnglesFor(analysis::RotationEnuFromBody(pos, c.site.heading_deg));
    ASSERT_TRUE(angles.ok()) << angles.status();
    hardware::WindowRequest req;
    req.duration_s = kDwellS;
    req.channels = {"dut.ax", "dut.ay", "dut.az", "dut.gx", "dut.gy", "dut.gz"};
    req.command = [&]() -> Result<double> {
      for (int k = 0; k < 3; ++k)
        GYROCAL_RETURN_IF_ERROR((*table)->MoveTo({k, (*angles)[k], 0, 0}));
      GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus ack, (*table)->ReadStatus());
      return ack.command_started_s();
    };
    Result<hardware::Window> w = hardware::AcquireWindow(**sub, req);
    ASSERT_TRUE(w.ok()) << w.status();
    analysis::PositionMeans m;
    m.position = pos;
    for (int j = 0; j < 6; ++j) {
      const SampleView col = w->column(static_cast<std::size_t>(j));
      double sum = 0;
      for (std::size_t i = 0; i < w->rows; ++i) sum += col[i];
      const double mean = sum / static_cast<double>(w->rows);
      if (j < 3) {
        m.f_mps2[static_cast<std::size_t>(j)] = mean;
      } else {
        m.omega_dph[static_cast<std::size_t>(j - 3)] = mean * 3600;  // deg/s → deg/h
      }
    }
    means.push_back(m);
  }
  EXPECT_EQ((*sub)->checker().losses(), 0u);
  analysis::MultipositionOptions o;
  o.latitude_deg = c.site.latitude_deg;
  o.height_m = c.site.height_m;
  Result<analysis::MultipositionResult> r = analysis::AnalyzeMultiposition(means, o);
  ASSERT_TRUE(r.ok()) << r.status();
  // Within k·σ of the reported uncertainties. k = 5 (a seeded draw beyond 5σ is a bias, not
  // luck) times 1.5: the fit takes the stops as independent, which the continuous
  // Gauss–Markov instability makes 1.3–1.5x optimistic for the biases (the result's own
  // warning; analysis/multiposition_mc_test.cc measures it).
  constexpr double kK = 5 * 1.5;
  const analysis::AccelerometerEstimate& acc = r->accelerometer;
  const analysis::GyroEstimate& gyro = r->gyro;
  for (int i = 0; i < 3; ++i) {
    const auto iu = static_cast<std::size_t>(i);
    EXPECT_NEAR(acc.bias_mps2[iu], truth.accel_bias_mps2[iu], kK * acc.bias_mps2_uncertainty[iu]);
    EXPECT_NEAR(acc.k2_per_mps2[iu], truth.accel_k2_per_mps2[iu],
                kK * acc.k2_per_mps2_uncertainty[iu]);
    EXPECT_NEAR(gyro.bias_dph[iu], truth.gyro_bias_dph[iu], kK * gyro.bias_dph_uncertainty[iu]);
    for (int j = 0; j < 3; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      EXPECT_NEAR(acc.scale_misalignment[iu][ju], truth.accel_scale_misalignment[iu][ju],
                  kK * acc.scale_misalignment_uncertainty[iu][ju])
          << i << j;
      EXPECT_NEAR(gyro.g_sensitivity_dph_per_g[iu][ju], truth.gyro_g_sensitivity_dph_per_g[iu][ju],
                  kK * gyro.g_sensitivity_dph_per_g_uncertainty[iu][ju])
          << i << j;
    }
  }
}

}  // namespace
}  // namespace gyrocal
