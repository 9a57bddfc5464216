// RateSensor: one simulated single-axis rate-sensor channel (a DUT axis), truth in,
// output samples out. `gyrocal synth` drives a RateSensor with known rates; the simulated
// lab mounts a GyroModel through SimDut (dut.h), which adds the DUT's dynamics. A new
// single-axis error model is one new class implementing this interface (GyroModel,
// gyro_model.h, is the only one so far).
//
// Time: sample k covers [t_k, t_k + dt) with t_k = k/sample_rate_hz() since turn-on;
// Step() takes the mean true input rate over that interval and returns sample k.
//
// Thread-safety: implementations are values with mutable state; one object per thread.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::sim {

// One ground-truth parameter, for writing the truth next to a record (`gyrocal synth
// --truth` writes them as JSON).
struct TruthEntry {
  std::string key;   // the parameter's field name, e.g. "arw_deg_per_sqrt_h"
  double value = 0;  // in `unit`
  std::string unit;  // e.g. "deg/sqrt(h)", "ppm", "mV/(deg/s)"
};

// Result of RateSensor::AverageOverDwell.
struct DwellAverage {
  double mean_output = 0;    // mean of the simulated samples, output unit
  std::int64_t samples = 0;  // number of samples averaged
  double dwell_s = 0;        // samples / sample_rate_hz, the dwell actually simulated, s
};

class RateSensor {
 public:
  virtual ~RateSensor() = default;

  virtual double sample_rate_hz() const = 0;
  // Unit of the output samples, e.g. "deg/s" or "mV".
  virtual const std::string& output_unit() const = 0;
  // t_k of the sample the next Step() returns, s.
  virtual double time_s() const = 0;

  // Sample k for the mean true input rate over [t_k, t_k + dt), deg/s; advances to k + 1.
  virtual double Step(double true_rate_dps) = 0;
  // Noise-free steady-state mean output for a constant input rate, output unit: the
  // transfer function that rate-table tests recover. Pure (no state change).
  virtual double MeanOutput(double rate_dps) const = 0;
  // Every parameter of the model, as {key, value, unit}.
  virtual std::vector<TruthEntry> Truth() const = 0;

  // out[i] = Step(rate_dps) for i = 0 … out.size() − 1 (a static record).
  virtual void GenerateConstantRate(double rate_dps, std::span<double> out);
  // out[i] = Step(rate_dps[i]); the spans must have the same size (CHECKed).
  virtual void Generate(std::span<const double> rate_dps, std::span<double> out);
  // Simulates n = round(dwell_s·sample_rate_hz()) samples at constant rate_dps and returns
  // their mean (compensated summation). The state advances, so successive dwells share
  // drift, bias instability and quantization residual as in a real rate-step test.
  // INVALID_ARGUMENT when dwell_s is not finite or n < 1.
  virtual Result<DwellAverage> AverageOverDwell(double rate_dps, double dwell_s);
};

}  // namespace gyrocal::sim
