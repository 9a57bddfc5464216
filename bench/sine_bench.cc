// Sine fits of 10^6 samples (3-parameter; 4-parameter with a nominal-frequency guess and
// without one) and a response-model fit of 31 points. docs/performance.md.
#include <benchmark/benchmark.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include "gyrocal/analysis/frequency_response.h"
#include "gyrocal/analysis/response_model.h"
#include "gyrocal/analysis/sine_fit.h"

namespace {

using namespace gyrocal::analysis;
constexpr double kPi = std::numbers::pi;
constexpr std::size_t kN = 1'000'000;
constexpr double kFs = 10'000, kF = 100;

struct Record {
  std::vector<double> t, ref, out;
};

// 100 s at 10 kHz: reference angle, DUT rate on a clock 50 ppm fast, 1 % noise.
const Record& TheRecord() {
  static const Record r = [] {
    Record x;
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0, 0.01);
    const double w = 2 * kPi * kF;
    for (std::size_t i = 0; i < kN; ++i) {
      const double t = static_cast<double>(i) / kFs;
      x.t.push_back(t);
      x.ref.push_back(std::cos(w * t + 0.3) + noise(rng));
      x.out.push_back(w * std::cos(w * t * (1 + 50e-6) + 0.3 + kPi / 2 - 0.2) + w * noise(rng));
    }
    return x;
  }();
  return r;
}

void BM_SineFit3Param(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) benchmark::DoNotOptimize(FitSineKnownFrequency(r.t, r.ref, kF));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kN));
}
BENCHMARK(BM_SineFit3Param)->Unit(benchmark::kMillisecond);

void BM_SineFit4ParamWithGuess(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) benchmark::DoNotOptimize(FitSineFreeFrequency(r.t, r.out, kF));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kN));
}
BENCHMARK(BM_SineFit4ParamWithGuess)->Unit(benchmark::kMillisecond);

void BM_SineFit4ParamNoGuess(benchmark::State& state) {
  const Record& r = TheRecord();
  for (auto _ : state) benchmark::DoNotOptimize(FitSineFreeFrequency(r.t, r.out, std::nullopt));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kN));
}
BENCHMARK(BM_SineFit4ParamNoGuess)->Unit(benchmark::kMillisecond);

// What `analyze sine --free-frequency` computes: both channels, drift column, trimming.
void BM_SineResponseFreeFrequency(benchmark::State& state) {
  const Record& r = TheRecord();
  SineResponseOptions o;
  o.dut_free_frequency = true;
  for (auto _ : state) benchmark::DoNotOptimize(AnalyzeSineResponse(r.t, r.ref, r.out, kF, o));
}
BENCHMARK(BM_SineResponseFreeFrequency)->Unit(benchmark::kMillisecond);

// docs/validation.md §4.3: 31 points 1–1000 Hz, 0.1 % / 0.1° noise, both models fitted.
void BM_ResponseModelFit31(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> unit(0, 1);
  std::vector<ResponsePoint> pts;
  for (int i = 0; i < 31; ++i) {
    const double f = std::pow(1000.0, i / 30.0);
    const std::complex<double> s(0, 2 * kPi * f);
    const double wn = 2 * kPi * 400;
    const std::complex<double> h =
        wn * wn / (s * s + 2 * 0.55 * wn * s + wn * wn) * std::exp(-s * 0.6e-3);
    pts.push_back({f, std::abs(h) * (1 + 1e-3 * unit(rng)),
                   -std::arg(h) * 180 / kPi + 0.1 * unit(rng), 1e-3 * std::abs(h), 0.1});
  }
  for (auto _ : state) benchmark::DoNotOptimize(FitResponseModel(pts));
}
BENCHMARK(BM_ResponseModelFit31)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
