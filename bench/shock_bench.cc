// The angular-shock pipeline on one 10^5-sample record: 1 s at 100 kHz with
// an accelerating and a braking 10 ms half-sine (5000 deg/s²), raw quadrature signals
// (pitch 0.002 deg, Heydemann imperfections, 60 dB noise) and a rate DUT with a 0.3 ms
// delay and noise. Numbers: docs/performance.md.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "gyrocal/analysis/quadrature.h"
#include "gyrocal/analysis/shock.h"
#include "gyrocal/analysis/testing/half_sine.h"

namespace {

using namespace gyrocal::analysis;
constexpr double kPi = std::numbers::pi;
constexpr std::size_t kN = 100000;
constexpr double kFs = 100000, kPitchDeg = 0.002;

using gyrocal::analysis::testing::HalfSinePulse;  // with its Angle and Rate
const HalfSinePulse kPulses[] = {{0.2, 10e-3, 5000}, {0.6, 10e-3, -5000}};

struct Record {
  std::vector<double> t, angle, ux, uy, output;
};

const Record& TheRecord() {
  static const Record r = [] {
    Record r;
    std::mt19937_64 rng(5);
    std::normal_distribution<double> nd(0.0, 1.0);
    for (std::size_t i = 0; i < kN; ++i) {
      const double t = static_cast<double>(i) / kFs;
      double th = 0, w = 0;
      for (const HalfSinePulse& p : kPulses) th += Angle(p, t), w += Rate(p, t - 3e-4);
      const double ph = 2 * kPi * th / kPitchDeg;
      r.t.push_back(t);
      r.angle.push_back(th);
      r.ux.push_back(std::cos(ph) + 0.05 + 1e-3 * nd(rng));
      r.uy.push_back(std::sin(ph + 0.07) / 1.08 - 0.03 + 1e-3 * nd(rng));
      r.output.push_back(0.01 + 0.98 * w + 0.01 * nd(rng));
    }
    return r;
  }();
  return r;
}

void BM_QuadratureDecode(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) {
    auto d = DecodeQuadrature(r.ux, r.uy, kPitchDeg);
    if (!d.ok()) state.SkipWithError(d.status().message().c_str());
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_QuadratureDecode)->Unit(benchmark::kMillisecond);

void BM_ShockFromAngle(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) {
    auto s = AnalyzeShock(r.t, r.angle, r.output);
    if (!s.ok() || s->pulses.size() != 2) state.SkipWithError("shock analysis failed");
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ShockFromAngle)->Unit(benchmark::kMillisecond);

// The whole pipeline: decode + differentiation + detection + per-pulse fits.
void BM_ShockPipelineFromQuadrature(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) {
    auto s = AnalyzeShockQuadrature(r.t, r.ux, r.uy, r.output, kPitchDeg);
    if (!s.ok() || s->pulses.size() != 2) state.SkipWithError("shock pipeline failed");
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ShockPipelineFromQuadrature)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
