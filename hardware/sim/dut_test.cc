// The simulated DUT's dynamics against the truth it states (docs/simulator.md "DUT
// dynamics"): the DUT itself (SimDut, its gyro and IMU models without errors or noise) is
// driven through its InputAt callback by a ramp, a constant and sines, and what comes out is
// measured numerically — the lag of a ramp is the low-frequency group delay, a whole number
// of periods of a sine gives gain and phase — against DutDynamics::ToJson.
#include "gyrocal/sim/dut.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

namespace gyrocal::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Case {
  const char* name;  // the test's name suffix
  const char* what;
  double sample_rate_hz;
  DutDynamics dynamics;
};

// The dynamics of the lab's IMU (deploy/lab-sim.toml): 120 Hz, ζ = 0.6, 0.5 ms.
constexpr DutDynamics kLabImu{.delay_s = 5e-4, .bandwidth_hz = 120, .damping = 0.6};

// The four stations of deploy/lab-sim.toml (1 kHz, 250 Hz — the IMU's low-pass just below
// Nyquist — and 5 kHz for the exciter and the shock table), a faster and a better damped
// DUT, and a pure delay.
const Case kCases[] = {
    {"RateTable1kHz", "rate table 1 kHz", 1000, kLabImu},
    {"PositionTable250Hz", "position table 250 Hz", 250, kLabImu},
    {"ExciterShockTable5kHz", "exciter and shock table 5 kHz", 5000, kLabImu},
    {"At10kHz300Hz",
     "10 kHz, 300 Hz, 0.7",
     10000,
     {.delay_s = 8e-4, .bandwidth_hz = 300, .damping = 0.7}},
    {"PureDelay", "pure delay", 1000, {.delay_s = 3e-4, .bandwidth_hz = 0, .damping = 0.7}},
};

// A single-axis gyro without errors or noise (K = 1, the default GyroErrorParams) sensing z.
std::unique_ptr<SimDut> Gyro(const Case& c) {
  GyroErrorParams g;
  g.sample_rate_hz = c.sample_rate_hz;
  Result<std::unique_ptr<SimDut>> d = MakeSingleAxisGyroDut(g, c.dynamics, 2, 1);
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? *std::move(d) : nullptr;
}

// The DUT's output to ω_z(t) at samples k = 0 .. n−1 (t = k/f_s): channel 0 of the gyro,
// dut.gz (channel 5) of the IMU.
std::vector<double> Drive(SimDut& dut, std::size_t channel, std::size_t n,
                          const std::function<double(double)>& omega_z) {
  std::vector<double> y(n), row(dut.channels().size());
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / dut.sample_rate_hz();
    dut.Sample(
        t,
        [&](double tq) {
          SensedInput s;
          s.omega_dps = {0, 0, omega_z(tq)};
          return s;
        },
        row);
    y[k] = row[channel];
  }
  return y;
}

// Pole radius ρ of the stated biquad (1 + a1 z⁻¹ + a2 z⁻²: ρ² = a2 for complex poles, the
// larger root's modulus otherwise); 0 for the pass-through. Its start-up transient decays
// as ρ^k, and it bounds the rounding noise gain Σ|h_k| ≤ |b|₁/(1 − ρ)².
double PoleRadius(const nlohmann::json& biquad) {
  const double a1 = biquad["a"][1].get<double>(), a2 = biquad["a"][2].get<double>();
  const double disc = a1 * a1 - 4 * a2;
  if (disc < 0) return std::sqrt(a2);
  return std::max(std::abs(-a1 + std::sqrt(disc)), std::abs(-a1 - std::sqrt(disc))) / 2;
}

// Samples until the start-up transient is below 1e-18 of the input's scale.
std::size_t Settle(double rho) {
  return rho == 0 ? 1 : static_cast<std::size_t>(std::ceil(std::log(1e-18) / std::log(rho))) + 1;
}

// The rounding floor of one output sample of scale |y|: each of the biquad's steps rounds
// its state to a few ulp (≤ 4·ε·|y| per step, the products and sums of one DF2T step), and
// the recursion amplifies them by at most Σ|h_k|.
double RoundingFloor(const nlohmann::json& biquad, double y_scale) {
  const double rho = PoleRadius(biquad);
  double b1 = 0;
  for (const auto& v : biquad["b"]) b1 += std::abs(v.get<double>());
  return 4 * DBL_EPSILON * y_scale * (1 + b1 / ((1 - rho) * (1 - rho)));
}

// How far the rounded coefficients move the DC gain from 1: each of them is off by up to
// ε/2 relative, and the gain (b0 + b1 + b2)/(1 + a1 + a2) divides by a sum that cancels
// to ≈ (ω_nT)².
double CoefficientRoundingGain(const nlohmann::json& biquad) {
  double sum_abs = 0, sum_a = 0;
  for (const auto& v : biquad["b"]) sum_abs += std::abs(v.get<double>());
  for (const auto& v : biquad["a"]) sum_abs += std::abs(v.get<double>()), sum_a += v.get<double>();
  return 4 * DBL_EPSILON * sum_abs / std::abs(sum_a);
}

// One case per test: its truth, and a fresh DUT (at rest before its first sample).
class DutDynamicsTest : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    dut = Gyro(c);
    ASSERT_TRUE(dut);
  }
  const Case& c = GetParam();
  const nlohmann::json truth = c.dynamics.ToJson(c.sample_rate_hz);
  std::unique_ptr<SimDut> dut;
};

TEST_P(DutDynamicsTest, ARampComesOutLateByTheStatedGroupDelay) {
  // ω_z = r·t; after the transient y_k = r·(t_k − τ_g) exactly, τ_g the first moment of the
  // delayed impulse response, i.e. the group delay at ω → 0.
  constexpr double kR = 100;  // deg/s per s
  const std::size_t settle = Settle(PoleRadius(truth["biquad"]));
  const std::size_t n = settle + 1000;
  const std::vector<double> y = Drive(*dut, 0, n, [](double t) { return kR * t; });
  const double t_end = static_cast<double>(n - 1) / c.sample_rate_hz;
  // The lag is (r·t − y)/r: the floor of y over r, the rounding of t_k itself, and the
  // realised DC gain's offset from 1, which leaves (1 − g)·t in the lag.
  const double tol = RoundingFloor(truth["biquad"], kR * t_end) / kR +
                     (4 * DBL_EPSILON + CoefficientRoundingGain(truth["biquad"])) * t_end;
  const double want = truth["group_delay_s"].get<double>();
  EXPECT_EQ(want, c.dynamics.GroupDelay(c.sample_rate_hz));
  double worst = 0;
  for (std::size_t k = settle; k < n; ++k) {
    const double t = static_cast<double>(k) / c.sample_rate_hz;
    worst = std::max(worst, std::abs((kR * t - y[k]) / kR - want));
  }
  EXPECT_LE(worst, tol) << "group delay stated " << want << " s";
  std::printf("%s: group delay %.9g s stated, ramp lag off by at most %.2g s (bound %.2g s)\n",
              c.what, want, worst, tol);
  EXPECT_LT(tol, 1e-10);  // 1e-4 of the ~1 µs a delay measurement resolves
  EXPECT_EQ(dut->Truth()["dynamics"], truth);
  // The bilinear DUT is not the analog one: its group delay is shorter by
  // (2ζ/ω_n)·(1 − x/tan x), x = ω_nT/2 — 3 µs at 5 kHz, 76 µs at 1 kHz for the lab's IMU.
  if (c.dynamics.bandwidth_hz > 0) {
    const double x = kPi * c.dynamics.bandwidth_hz / c.sample_rate_hz;
    const double analog = truth["continuous_group_delay_s"].get<double>();
    EXPECT_NEAR(analog - want, (analog - c.dynamics.delay_s) * (1 - x / std::tan(x)), 1e-15);
    EXPECT_GT(analog - want, 1e-6);
  } else {
    EXPECT_EQ(want, c.dynamics.delay_s);
  }
}

TEST_P(DutDynamicsTest, AConstantPassesWithTheStatedDcGain) {
  // Started in steady state (SecondOrderLowPass::Reset): no transient at all.
  const std::vector<double> y = Drive(*dut, 0, 500, [](double) { return 250.0; });
  // The stated gain is the exact 1 of the bilinear transform; the DUT realises it up to
  // its rounded coefficients and its recursion's rounding.
  EXPECT_EQ(truth["dc_gain"].get<double>(), 1.0);
  double worst = 0;
  for (double v : y) worst = std::max(worst, std::abs(v / 250 - 1));
  const double tol = CoefficientRoundingGain(truth["biquad"]) + RoundingFloor(truth["biquad"], 1);
  EXPECT_LE(worst, tol);
  EXPECT_LT(tol, 1e-12);  // far below any sensitivity uncertainty (≳ 1e-6)
}

// Gain and phase of the steady-state output to cos ωt, by projecting a whole number of
// periods on cos and sin (exact for a sinusoid up to rounding).
std::complex<double> MeasuredResponse(SimDut& dut, std::size_t channel, double f_hz,
                                      const nlohmann::json& truth) {
  const double fs = dut.sample_rate_hz();
  const std::size_t settle = Settle(PoleRadius(truth["biquad"]));
  // 20 periods, f chosen so that they are a whole number of samples.
  const auto n = static_cast<std::size_t>(std::llround(20 * fs / f_hz));
  const double w = 2 * kPi * f_hz;
  const std::vector<double> y =
      Drive(dut, channel, settle + n, [&](double t) { return std::cos(w * t); });
  std::complex<double> acc = 0;
  for (std::size_t k = settle; k < settle + n; ++k) {
    acc += y[k] * std::polar(1.0, -w * static_cast<double>(k) / fs);
  }
  return 2.0 * acc / static_cast<double>(n);
}

TEST_P(DutDynamicsTest, SinesShowTheStatedResponseAndBandwidth) {
  // Frequencies with a whole number of samples in 20 periods, each on a fresh DUT.
  for (double f : {c.sample_rate_hz / 400, c.sample_rate_hz / 40, c.sample_rate_hz / 10}) {
    dut = Gyro(c);
    ASSERT_TRUE(dut);
    const std::complex<double> h = MeasuredResponse(*dut, 0, f, truth);
    const std::complex<double> want = c.dynamics.Response(f, c.sample_rate_hz);
    // The projection's rounding over n samples of unit scale: ~n·ε, with the filter's floor.
    const double tol =
        20 * c.sample_rate_hz / f * DBL_EPSILON * 8 + RoundingFloor(truth["biquad"], 1);
    EXPECT_LT(std::abs(h - want), tol) << f << " Hz: measured " << h << ", stated " << want;
  }
  if (c.dynamics.bandwidth_hz == 0) {
    EXPECT_TRUE(truth["bandwidth_3db_hz"].is_null());
    return;
  }
  // At the stated −3 dB frequency |H| = 1/√2 (the delay does not change the magnitude).
  const double f3 = truth["bandwidth_3db_hz"].get<double>();
  const double mag = std::abs(c.dynamics.Response(f3, c.sample_rate_hz));
  EXPECT_NEAR(mag, 1 / std::sqrt(2.0), 1e-12);
}

// The coefficients the truth states are those the DUT runs: the stated biquad, run here in
// direct form on the delayed input, reproduces the DUT's output of an arbitrary input.
TEST_P(DutDynamicsTest, TheStatedBiquadIsTheFilterTheDutRuns) {
  EXPECT_EQ(truth["sample_rate_hz"].get<double>(), c.sample_rate_hz);
  EXPECT_EQ(truth["discretisation"], c.dynamics.bandwidth_hz > 0 ? "bilinear_prewarped" : "none");
  const auto input = [](double t) { return 50 * std::sin(7 * t) + 20 * std::cos(130 * t) + t; };
  const std::size_t n = 2000;
  const std::vector<double> y = Drive(*dut, 0, n, input);
  std::vector<double> b, a;
  for (const auto& v : truth["biquad"]["b"]) b.push_back(v.get<double>());
  for (const auto& v : truth["biquad"]["a"]) a.push_back(v.get<double>());
  const double delay = truth["delay_s"].get<double>(), fs = c.sample_rate_hz;
  // Before the first sample the DUT holds its first input (steady state).
  const auto x = [&](std::ptrdiff_t k) {
    return input(static_cast<double>(std::max<std::ptrdiff_t>(k, 0)) / fs - delay);
  };
  std::vector<double> z(n);
  const double y0 = x(0);  // steady state at the first input: y = x for DC gain 1
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::ptrdiff_t>(k);
    const double ym1 = k >= 1 ? z[k - 1] : y0, ym2 = k >= 2 ? z[k - 2] : y0;
    z[k] = b[0] * x(i) + b[1] * x(i - 1) + b[2] * x(i - 2) - a[1] * ym1 - a[2] * ym2;
  }
  // Two realisations of one recursion: they differ by the rounding floor of each (scale
  // ~100 deg/s), twice.
  const double tol = 2 * RoundingFloor(truth["biquad"], 100);
  for (std::size_t k = 0; k < n; ++k) ASSERT_NEAR(y[k], z[k], tol) << "sample " << k;
}

INSTANTIATE_TEST_SUITE_P(LabStationsAndMore, DutDynamicsTest, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

// The IMU of the demo lab: its gz channel has the same dynamics (one InputPath for every
// sensed component) and states them the same way.
TEST(ImuDutDynamicsTest, TheImuStatesAndRunsTheSameDynamics) {
  const Case& c = kCases[2];
  ImuErrorParams p;
  p.sample_rate_hz = c.sample_rate_hz;
  Result<std::unique_ptr<SimDut>> imu = MakeImuDut(p, c.dynamics, 3);
  ASSERT_TRUE(imu.ok()) << imu.status();
  const nlohmann::json truth = (*imu)->Truth();
  EXPECT_EQ(truth["dynamics"], c.dynamics.ToJson(c.sample_rate_hz));
  const std::complex<double> h =
      MeasuredResponse(**imu, 5, c.sample_rate_hz / 40, truth["dynamics"]);
  const std::complex<double> want = c.dynamics.Response(c.sample_rate_hz / 40, c.sample_rate_hz);
  // As for the gyro, plus the IMU's deg/s → deg/h → deg/s round trip (2 ulp per sample).
  EXPECT_LT(std::abs(h - want), 1e-11);
}

}  // namespace
}  // namespace gyrocal::sim
