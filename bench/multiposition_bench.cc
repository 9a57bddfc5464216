// One 16-position fit (accelerometer 3 × 5 and gyro 3 × 7 parameters): rank analysis,
// direct SVD solve, Ceres solve, covariance, budgets. docs/performance.md "16-position fit".
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "gyrocal/analysis/earth.h"
#include "gyrocal/analysis/multiposition.h"

namespace {

using namespace gyrocal::analysis;

std::vector<PositionMeans> Positions(MultipositionScheme scheme, double lat, double g) {
  AccelerometerErrorModel am;
  am.bias_mps2 = {0.003, -0.002, 0.004};
  am.scale_misalignment = {{{1.0003, 2e-4, -1e-4}, {1e-4, 0.9997, 3e-4}, {-2e-4, 1e-4, 1.0002}}};
  am.k2_per_mps2 = {3e-6, -2e-6, 1e-6};
  GyroErrorModel gm;
  gm.bias_dph = {1.5, -0.8, 0.3};
  gm.g_sensitivity_dph_per_g = {{{0.3, 0.1, -0.2}, {0.05, -0.3, 0.1}, {0.2, 0.0, 0.4}}};
  std::vector<PositionMeans> out;
  for (int p = 1; p <= PositionCount(scheme); ++p) {
    const PositionReference r = ReferenceAt(p, lat, 0, g);
    PositionMeans m;
    m.position = p;
    m.f_mps2 = AccelerometerOutput(am, r.f_body_mps2);
    m.omega_dph = GyroOutput(gm, r.omega_body_dph, r.f_body_mps2);
    // A deterministic perturbation of noise size, so residuals and χ² are not zero.
    for (int i = 0; i < 3; ++i) {
      m.f_mps2[i] += 1e-4 * std::sin(1.7 * p + i);
      m.omega_dph[i] += 0.05 * std::cos(2.3 * p + i);
    }
    out.push_back(m);
  }
  return out;
}

void BM_SixteenPositionFit(benchmark::State& state) {
  MultipositionOptions o;
  o.scheme = MultipositionScheme::kSixteenPosition;
  o.latitude_deg = 45;
  o.height_m = 100;
  const auto pos = Positions(o.scheme, o.latitude_deg, NormalGravityMps2(45, 100));
  for (auto _ : state) {
    auto r = AnalyzeMultiposition(pos, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SixteenPositionFit)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
