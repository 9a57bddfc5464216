// Angular shock on synthetic records with known truth: widths 5–150 ms, a pure-delay DUT
// and a 2nd-order low-pass + delay DUT (exactly discretised), several pulses per record,
// noise against the reported uncertainties, and the errors.
#include "gyrocal/analysis/shock.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "gyrocal/analysis/testing/half_sine.h"

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;
constexpr double kPi = std::numbers::pi;

// Angle, Rate and Accel of a pulse come with it (found by argument-dependent lookup).
using Pulse = testing::HalfSinePulse;

// Response of ω_n²/(s² + 2ζω_n s + ω_n²) to one pulse's rate, at sorted times t_i − delay:
// exact, by the matrix exponential of the system augmented with the oscillator that
// generates the input (states y, y', cos Ωτ, sin Ωτ, 1), split at the pulse end.
std::vector<double> SecondOrderRate(const Pulse& p, double fn_hz, double zeta, double delay_s,
                                    double t0, double dt, std::size_t n) {
  using M5 = Eigen::Matrix<double, 5, 5>;
  using V5 = Eigen::Matrix<double, 5, 1>;
  const double wn = 2 * kPi * fn_hz, om = kPi / p.width_s, c = p.peak_dps2 * p.width_s / kPi;
  M5 during = M5::Zero(), after = M5::Zero();
  during(0, 1) = after(0, 1) = 1;
  during(1, 0) = after(1, 0) = -wn * wn;
  during(1, 1) = after(1, 1) = -2 * zeta * wn;
  during(1, 2) = -wn * wn * c;  // u = c(1 − cos Ωτ)
  during(1, 4) = wn * wn * c;
  during(2, 3) = -om;
  during(3, 2) = om;
  after(1, 4) = 2 * wn * wn * c;  // u = 2c
  std::vector<double> y(n, 0.0);
  V5 s;
  s << 0, 0, 1, 0, 1;
  double tau = 0;  // state time
  const M5 step_during = (during * dt).exp(), step_after = (after * dt).exp();
  for (std::size_t i = 0; i < n; ++i) {
    const double target = t0 + dt * static_cast<double>(i) - delay_s - p.start_s;
    if (target <= 0) continue;
    if (tau == 0 && target > 0) {  // first step from the pulse start
      if (target <= p.width_s) {
        s = (during * target).exp() * s;
      } else {
        s = (after * (target - p.width_s)).exp() * ((during * p.width_s).exp() * s);
      }
    } else if (target <= p.width_s) {
      s = step_during * s;
    } else if (tau < p.width_s) {
      s = (after * (target - p.width_s)).exp() * ((during * (p.width_s - tau)).exp() * s);
    } else {
      s = step_after * s;
    }
    tau = target;
    y[i] = s(0);
  }
  return y;
}

constexpr double kFs = 100000;  // reference DAQ, Hz

struct Record {
  std::vector<double> t, angle, output;
};

Record Make(const std::vector<Pulse>& pulses, double fs, double duration_s) {
  Record r;
  const auto n = static_cast<std::size_t>(duration_s * fs);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    double th = 0;
    for (const Pulse& p : pulses) th += Angle(p, t);
    r.t.push_back(t);
    r.angle.push_back(th);
  }
  r.output.assign(n, 0.0);
  return r;
}

// The LS-shift delay of the noiseless model, by the estimator's definition (shock.h):
// both channels through the same zero-phase low-pass at the pulse's cut-off, then
// min over d of Σ (y_f − S·ω_f(t − d) − b)² on the same window; here on the exact reference
// rate ω (no differentiation, no interpolation: ω is sampled at t_i − d and filtered,
// which equals the filtered ω shifted, the pulse being band-limited far below f_s/2).
double ModelDelay(const Record& r, const std::vector<double>& y, const Pulse& p,
                  const TimeWindow& w, double cutoff_hz, double lo, double hi) {
  const std::vector<double> yf = *ZeroPhaseLowPass(y, kFs, cutoff_hz);
  auto cost = [&](double d) {
    std::vector<double> x(r.t.size());
    for (std::size_t i = 0; i < r.t.size(); ++i) x[i] = Rate(p, r.t[i] - d);
    x = *ZeroPhaseLowPass(x, kFs, cutoff_hz);
    std::vector<double> xs, ys;
    for (std::size_t i = 0; i < r.t.size(); ++i) {
      if (r.t[i] < w.start_s - 1e-12 || r.t[i] > w.end_s + 1e-12) continue;
      xs.push_back(x[i]);
      ys.push_back(yf[i]);
    }
    double mx = 0, my = 0;
    for (std::size_t k = 0; k < xs.size(); ++k) mx += xs[k], my += ys[k];
    mx /= xs.size(), my /= xs.size();
    double cxx = 0, cxy = 0;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      cxx += (xs[k] - mx) * (xs[k] - mx), cxy += (xs[k] - mx) * (ys[k] - my);
    }
    double c = 0;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      c += std::pow(ys[k] - my - cxy / cxx * (xs[k] - mx), 2);
    }
    return c;
  };
  const double g = (std::sqrt(5.0) - 1) / 2;
  double a = lo, b = hi;
  while (b - a > 1e-12) {
    const double c1 = b - g * (b - a), c2 = a + g * (b - a);
    (cost(c1) < cost(c2) ? b : a) = cost(c1) < cost(c2) ? c2 : c1;
  }
  return 0.5 * (a + b);
}

constexpr double kGain = 0.987;  // DUT sensitivity, output per deg/s (or per deg, deg/s²)
constexpr double kBias = 0.02;   // DUT bias, output unit
// Noise-free rate sensitivity: the plateau line fits and means are exact on straight
// lines; rounding of angles up to ~300 deg over windows of 10^3–10^4 samples leaves ≲ 1e-12.
constexpr double kNoiseFreeSensitivityTol = 1e-9;
// Noise-free delay: Brent stops within 2·(1e-6·Δt) = 2e-11 s; Catmull–Rom interpolation
// of the filtered reference shifts a pulse by ≲ 0.01·Δt³(π/T)² (4e-12 s at 5 ms). The LS
// cost is summed from the residuals themselves, so rounding adds ~1e-13 s.
constexpr double kNoiseFreeDelayTolS = 3e-11;
double NoiseFreeDelayTol(double /*width_s*/) { return kNoiseFreeDelayTolS; }

class ShockWidthTest : public ::testing::TestWithParam<double> {};

TEST_P(ShockWidthTest, PureDelayRateDutIsRecovered) {
  const double w = GetParam(), a = 15000, delay = 8e-4;
  const Pulse p{0.05 + 3 * w, w, a};
  Record r = Make({p}, kFs, 0.1 + 9 * w);
  for (std::size_t i = 0; i < r.t.size(); ++i)
    r.output[i] = kBias + kGain * Rate(p, r.t[i] - delay);
  Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output);
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->pulses.size(), 1u);
  const ShockPulse& q = res->pulses[0];
  // Width and start from the local half-sine fit of the filtered acceleration: its shape
  // bias at k = 10 is ~1e-5 (docs/validation.md §5.2, "−10 ppm"); 1e-4·T bounds it.
  EXPECT_NEAR(q.width_s, w, 1e-4 * w);
  EXPECT_NEAR(q.start_s, p.start_s, 1e-4 * w);
  EXPECT_NEAR(q.peak_reference, 2 * a * w / kPi, kNoiseFreeSensitivityTol * 2 * a * w / kPi);
  EXPECT_NEAR(q.sensitivity, kGain, kNoiseFreeSensitivityTol);
  EXPECT_NEAR(q.delay_s, delay, NoiseFreeDelayTol(w));
  EXPECT_NEAR(q.cutoff_hz, 10 / w, 1e-3 * 10 / w);
}

TEST_P(ShockWidthTest, SecondOrderPlusDelayRateDutIsRecovered) {
  // 300 Hz, ζ = 0.7, 0.8 ms: the reference DUT of docs/validation.md §5.3.
  const double w = GetParam(), a = 15000, delay = 8e-4, fn = 300, zeta = 0.7;
  const Pulse p{0.05 + 3 * w, w, a};
  Record r = Make({p}, kFs, 0.1 + 9 * w);
  const std::vector<double> y = SecondOrderRate(p, fn, zeta, delay, 0, 1 / kFs, r.t.size());
  for (std::size_t i = 0; i < r.t.size(); ++i) r.output[i] = kBias + kGain * y[i];
  Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output);
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->pulses.size(), 1u);
  const ShockPulse& q = res->pulses[0];
  // Plateau ratio: the DC gain, except for what is left of the DUT's transient in the
  // windows after the pulse; bound it from the model itself.
  double transient = 0;
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    if (r.t[i] >= q.plateau_after.start_s && r.t[i] <= q.plateau_after.end_s) {
      transient = std::max(transient, std::abs(y[i] / (2 * a * w / kPi) - 1));
    }
  }
  EXPECT_NEAR(q.sensitivity, kGain, kNoiseFreeSensitivityTol + kGain * transient);
  // "The delay" of a non-flat DUT is that of the LS-shift criterion for this pulse: the
  // noiseless model's own LS shift over the same window (not τ + 2ζ/ω_n).
  std::vector<double> yg(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) yg[i] = kBias + kGain * y[i];
  const double expected = ModelDelay(r, yg, p, q.delay_fit, q.cutoff_hz, 1.4e-3, 1.7e-3);
  const double group = delay + 2 * zeta / (2 * kPi * fn);
  // Beyond the noise-free floor: the reference is the central-difference rate, whose
  // error (Δt²/6)·α' the exact ω of `expected` does not share. It is no shift (it is
  // even about the pulse), but on a non-flat DUT it can move the LS optimum by at most its
  // size over the slope it is matched against, (Δt²/6)·(π/T), plus its gain part
  // (πΔt/T)²/6 times the delay.
  const double dt = 1 / kFs;
  const double cd_shape_s = dt * dt / 6 * kPi / w;
  const double cd_gain_error = std::pow(kPi * dt / w, 2) / 6;
  EXPECT_NEAR(q.delay_s, expected, kNoiseFreeDelayTolS + cd_shape_s + cd_gain_error * expected);
  // The pulse dependence is real (docs/validation.md §5.3: +21 µs at 5 ms in its setup;
  // +28 µs in this window): comparing with τ + 2ζ/ω_n would be wrong for short pulses.
  // It falls as the pulse spectrum (~1/T) moves below f_n: τ_g(f) − τ_g(0) ∝ (f/f_n)².
  if (w == 5e-3) {
    EXPECT_GT(expected - group, 10e-6);
  }
  if (w >= 70e-3) {
    EXPECT_LT(std::abs(expected - group), 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(Widths5To150ms, ShockWidthTest,
                         ::testing::Values(5e-3, 10e-3, 30e-3, 70e-3, 150e-3));

TEST(ShockTest, AccelerationAndAngleDutsWithPureDelay) {
  const double w = 10e-3, a = 5000, delay = 3e-4;
  const Pulse p{0.06, w, a};
  Record r = Make({p}, kFs, 0.2);
  for (ShockQuantity q : {ShockQuantity::kAcceleration, ShockQuantity::kAngle}) {
    SCOPED_TRACE(ShockQuantityName(q));
    for (std::size_t i = 0; i < r.t.size(); ++i) {
      const double td = r.t[i] - delay;
      r.output[i] = kBias + kGain * (q == ShockQuantity::kAngle ? Angle(p, td) : Accel(p, td));
    }
    ShockOptions o;
    o.dut_quantity = q;
    Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output, o);
    ASSERT_TRUE(res.ok()) << res.status();
    ASSERT_EQ(res->pulses.size(), 1u);
    const ShockPulse& s = res->pulses[0];
    EXPECT_NEAR(s.delay_s, delay, NoiseFreeDelayTol(w));
    if (q == ShockQuantity::kAcceleration) {
      // Both peaks pass the same filter and fit: their shape biases cancel in the ratio,
      // except the reference's central-difference bias (πΔt/T)²/12 = 8e-6 and the
      // sampling of the DUT at t − d (its filtered shape differs by < 1e-6).
      EXPECT_NEAR(s.sensitivity, kGain, 2e-5);
      // The reference peak itself is off by the ideal-pulse bias the result reports.
      EXPECT_NEAR(s.peak_reference / a - 1, s.reference_peak_bias_relative, 1e-6);
      EXPECT_LT(std::abs(s.reference_peak_bias_relative), 1e-4);
    } else {
      // Swept angle α̂T²/π from exact line fits evaluated at the fitted t_s, t_e: the post
      // line's slope ω_end turns the end time's bias (≤ 1e-4·T, as for the width) into
      // ω_end·1e-4·T. The DUT's lines are read at the same times + d̂, so S is exact.
      EXPECT_NEAR(s.peak_reference, a * w * w / kPi, 2 * a * w / kPi * 1e-4 * w);
      EXPECT_NEAR(s.sensitivity, kGain, 1e-6);
    }
  }
}

TEST(ShockTest, SeveralPulsesOfDifferentWidthsAndSignsInOneRecord) {
  const std::vector<Pulse> pulses = {
      {0.05, 5e-3, 15000}, {0.15, 5e-3, -15000}, {0.30, 20e-3, 3000}, {0.55, 20e-3, -3000}};
  Record r = Make(pulses, kFs, 0.75);
  const double delay = 5e-4;
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    double rate = 0;
    for (const Pulse& p : pulses) rate += Rate(p, r.t[i] - delay);
    r.output[i] = kBias + kGain * rate;
  }
  Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output);
  ASSERT_TRUE(res.ok()) << res.status();
  ASSERT_EQ(res->pulses.size(), pulses.size());
  for (std::size_t k = 0; k < pulses.size(); ++k) {
    SCOPED_TRACE(k);
    const ShockPulse& q = res->pulses[k];
    EXPECT_NEAR(q.width_s, pulses[k].width_s, 1e-4 * pulses[k].width_s);
    EXPECT_NEAR(q.peak_acceleration_dps2 / pulses[k].peak_dps2, 1, 1e-4);
    EXPECT_NEAR(q.sensitivity, kGain, kNoiseFreeSensitivityTol);
    EXPECT_NEAR(q.delay_s, delay, NoiseFreeDelayTol(pulses[k].width_s));
  }
  ASSERT_EQ(res->widths.size(), 2u);
  EXPECT_EQ(res->widths[0].n_pulses, 2u);
  EXPECT_NEAR(res->widths[0].width_s, 5e-3, 1e-6);
  EXPECT_NEAR(res->widths[1].sensitivity_mean, kGain, kNoiseFreeSensitivityTol);
}

TEST(ShockTest, NoisyRecordsScatterAsTheReportedUncertainties) {
  // docs/validation.md §5.3: 15000 deg/s², 5 ms, 0.01 deg/s DUT noise (±22 ppm, ±0.2 µs
  // there), interferometer-grade angle noise 1e-7 deg.
  constexpr int kTrials = 24;
  const double w = 5e-3, a = 15000, delay = 8e-4;
  const Pulse p{0.05, w, a};
  const Record clean = Make({p}, kFs, 0.12);
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> nd(0.0, 1.0);
  double zs2 = 0, zd2 = 0;
  for (int k = 0; k < kTrials; ++k) {
    Record r = clean;
    for (std::size_t i = 0; i < r.t.size(); ++i) {
      r.angle[i] += 1e-7 * nd(rng);
      r.output[i] = kBias + kGain * Rate(p, r.t[i] - delay) + 0.01 * nd(rng);
    }
    Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output);
    ASSERT_TRUE(res.ok()) << res.status();
    ASSERT_EQ(res->pulses.size(), 1u);
    const ShockPulse& q = res->pulses[0];
    const double zs = (q.sensitivity - kGain) / q.sensitivity_uncertainty;
    const double zd = (q.delay_s - delay) / q.delay_s_uncertainty;
    EXPECT_LT(std::abs(zs), 4.5);  // Gaussian: 4.5σ is exceeded once in 1.5e5
    EXPECT_LT(std::abs(zd), 4.5);
    zs2 += zs * zs;
    zd2 += zd * zd;
  }
  // rms of 24 unit-variance z: sd ≈ 1/sqrt(48) = 0.14 → [0.6, 1.45] is ±3 sd.
  EXPECT_GT(std::sqrt(zs2 / kTrials), 0.6);
  EXPECT_LT(std::sqrt(zs2 / kTrials), 1.45);
  // The delay's u assumes the residual white before filtering; the reference's
  // differentiated (blue) noise makes it conservative, never optimistic.
  EXPECT_LT(std::sqrt(zd2 / kTrials), 1.45);
}

TEST(ShockTest, BudgetsCarryTheReferenceStandardAndTiming) {
  const Pulse p{0.05, 10e-3, 5000};
  Record r = Make({p}, kFs, 0.2);
  for (std::size_t i = 0; i < r.t.size(); ++i) r.output[i] = Rate(p, r.t[i]);
  ShockOptions o;
  o.reference_scale_relative_uncertainty = 1e-4;
  o.timebase_relative_uncertainty = 1e-6;
  o.timing_standard_uncertainty_s = 2e-6;
  Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output, o);
  ASSERT_TRUE(res.ok()) << res.status();
  const ShockPulse& q = res->pulses[0];
  // Noise-free: the type B inputs dominate. Rate: scale 1e-4 and time base 1e-6 (once).
  EXPECT_NEAR(q.sensitivity_uncertainty, std::hypot(1e-4, 1e-6) * q.sensitivity, 1e-9);
  EXPECT_NEAR(q.delay_s_uncertainty, 2e-6, 1e-9);
  EXPECT_GE(q.sensitivity_budget.components().size(), 4u);
}

// methods.md §10: a type-B input that is not given is listed at u = 0, not left out.
TEST(ShockTest, BudgetsListTypeBComponentsThatWereNotGiven) {
  const Pulse p{0.05, 10e-3, 5000};
  Record r = Make({p}, kFs, 0.2);
  for (std::size_t i = 0; i < r.t.size(); ++i) r.output[i] = Rate(p, r.t[i]);
  Result<ShockResult> res = AnalyzeShock(r.t, r.angle, r.output);  // every type B input 0
  ASSERT_TRUE(res.ok()) << res.status();
  const ShockPulse& q = res->pulses[0];
  auto listed = [](const UncertaintyBudget& b, const std::string& name) {
    for (const UncertaintyComponent& c : b.components()) {
      if (c.name == name) return c.contribution() == 0;
    }
    return false;
  };
  for (const char* name : {"reference standard: angle scale (grating pitch)", "reference time base",
                           "reference angle resolution", "output resolution"}) {
    EXPECT_TRUE(listed(q.sensitivity_budget, name)) << name;
  }
  EXPECT_TRUE(listed(q.delay_budget, "reference/DUT synchronisation"));
  EXPECT_TRUE(listed(q.delay_budget, "reference time base"));
}

Record OnePulse(double w = 10e-3) {
  const Pulse p{0.05, w, 5000};
  Record r = Make({p}, kFs, 0.2);
  for (std::size_t i = 0; i < r.t.size(); ++i) r.output[i] = Rate(p, r.t[i]);
  return r;
}

TEST(ShockTest, BadInputsGiveClearErrors) {
  Record r = OnePulse();
  auto msg = [](const Result<ShockResult>& x) {
    return x.ok() ? std::string("ok") : x.status().message();
  };
  Record flat = r;
  std::fill(flat.angle.begin(), flat.angle.end(), 1.0);
  EXPECT_THAT(msg(AnalyzeShock(flat.t, flat.angle, flat.output)), HasSubstr("no pulse found"));
  Record back = r;
  back.t[500] = back.t[498];
  EXPECT_THAT(msg(AnalyzeShock(back.t, back.angle, back.output)),
              HasSubstr("not strictly increasing at row 499"));
  Record uneven = r;
  for (std::size_t i = 1000; i < uneven.t.size(); ++i) uneven.t[i] += 0.3e-5;
  EXPECT_THAT(msg(AnalyzeShock(uneven.t, uneven.angle, uneven.output)),
              HasSubstr("not uniformly sampled"));
  // 0.5 ms pulse at 100 kHz: T = 50 samples, f_c = 20 kHz > f_s/8.
  ShockOptions o;
  o.min_width_s = 2e-4;
  Record shorty = OnePulse(5e-4);
  EXPECT_THAT(msg(AnalyzeShock(shorty.t, shorty.angle, shorty.output, o)),
              HasSubstr("too short for the sample rate"));
  // A pulse cut by the record end.
  Record cut = OnePulse();
  cut.t.resize(5300), cut.angle.resize(5300), cut.output.resize(5300);
  EXPECT_THAT(msg(AnalyzeShock(cut.t, cut.angle, cut.output)), HasSubstr("cut by the record end"));
  EXPECT_FALSE(AnalyzeShock(std::vector<double>(10, 0.0), std::vector<double>(10, 0.0),
                            std::vector<double>(10, 0.0))
                   .ok());
  o = {};
  o.cutoff_factor = 1;
  EXPECT_THAT(msg(AnalyzeShock(r.t, r.angle, r.output, o)), HasSubstr("cutoff_factor"));
}

TEST(ShockTest, QuadratureReferenceGivesTheSameResultAsItsAngle) {
  const Pulse p{0.05, 10e-3, 5000};
  Record r = Make({p}, kFs, 0.2);
  for (std::size_t i = 0; i < r.t.size(); ++i) r.output[i] = Rate(p, r.t[i]);
  constexpr double kPitchDeg = 0.01;  // ω_end = 31.8 deg/s → 0.32 periods per sample max
  std::vector<double> ux, uy;
  for (double th : r.angle) {
    const double ph = 2 * kPi * th / kPitchDeg + 0.2;
    ux.push_back(1.1 * std::cos(ph) + 0.04);
    uy.push_back(1.1 / 1.05 * std::sin(ph + 0.05) - 0.02);
  }
  Result<ShockResult> q = AnalyzeShockQuadrature(r.t, ux, uy, r.output, kPitchDeg);
  ASSERT_TRUE(q.ok()) << q.status();
  ASSERT_TRUE(q->quadrature.has_value());
  EXPECT_NEAR(q->quadrature->params.amplitude_ratio, 1.05, 1e-9);
  ASSERT_EQ(q->pulses.size(), 1u);
  EXPECT_NEAR(q->pulses[0].sensitivity, 1.0, kNoiseFreeSensitivityTol);
  EXPECT_NEAR(q->pulses[0].delay_s, 0.0, NoiseFreeDelayTol(p.width_s));
}

}  // namespace
}  // namespace gyrocal::analysis
