// SimDut: a device under test mounted on a simulated table. The station samples it at the
// DUT's own rate; each sample reads the DUT's sensed input (kinematics.h) through its
// dynamics and error model.
//
// Dynamics (docs/simulator.md "DUT dynamics"), applied to every input the DUT senses
// (angular rate, specific force, angular acceleration), in this order:
//   pure delay      the input is evaluated at t − delay_s (exact in a simulator: the station
//                   keeps the input history at its physics rate and interpolates it by cubic
//                   Hermite between steps, which is exact at the steps and shifts nothing);
//   2nd-order       H(s) = ω_n²/(s² + 2ζω_n s + ω_n²), ω_n = 2π·bandwidth_hz, discretised
//   low-pass        at the DUT rate f_s = 1/T by the bilinear transform prewarped at ω_n
//                   (0 = none). The DUT therefore IS the digital system
//                   H(z) = b0(1 + z⁻¹)²/(1 + a1 z⁻¹ + a2 z⁻²), whose response at ω is the
//                   analog one at ω' = ω_n·tan(ωT/2)/tan(ω_nT/2). Its own numbers, which
//                   the truth states (DutDynamics::ToJson), are not the analog H(s)'s:
//                     DC gain                    1 (analog 1)
//                     low-frequency group delay  ζT/tan(ω_nT/2) (analog 2ζ/ω_n)
//                     −3 dB frequency            (f_s/π)·atan(g·tan(πf_n/f_s)) (analog g·f_n)
//                   with g = √(1 − 2ζ² + √((1 − 2ζ²)² + 1)).
// The output of the sample at t_k is the filter's output at t_k (no extra sample of
// latency), and the station stamps it with the same t_k as the table's own channels of that
// row: nothing else shifts a delay.
// Saturation and quantization belong to the error models (GyroModel; ImuModel has neither).
//
// Thread-safety: SimDut has one owner (the station's physics thread); DutDynamics and
// SecondOrderLowPass are values (const members safe from any thread).
#pragma once

#include <array>
#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/acquisition.h"
#include "gyrocal/sim/gyro_model.h"
#include "gyrocal/sim/imu_model.h"
#include "gyrocal/sim/kinematics.h"

namespace gyrocal::sim {

struct DutDynamics {
  double delay_s = 0;       // >= 0
  double bandwidth_hz = 0;  // natural frequency of the 2nd-order low-pass; 0: none
  double damping = 0.7;     // ζ; > 0

  Status Validate(double sample_rate_hz) const;
  // The discrete system a DUT sampling at sample_rate_hz runs (the header above): its
  // response e^{−jωτ}·H(e^{jωT}) at f_hz, evaluated from the biquad's own coefficients.
  std::complex<double> Response(double f_hz, double sample_rate_hz) const;
  // Its low-frequency group delay −dφ/dω at ω → 0: delay_s + ζT/tan(ω_nT/2) (delay_s
  // without a low-pass). A slow ramp comes out this much late, exactly.
  double GroupDelay(double sample_rate_hz) const;
  // Its −3 dB frequency (|H| = |H(0)|/√2; the delay does not change it); +inf without a
  // low-pass.
  double Bandwidth3dB(double sample_rate_hz) const;
  // The truth of `gyrocal sim --truth-dir` (docs/simulator.md "Truth files"): the parameters,
  // the discrete system's group delay, DC gain, −3 dB frequency and biquad coefficients,
  // and the analog system's for comparison. Needs Validate(sample_rate_hz) to pass.
  nlohmann::json ToJson(double sample_rate_hz) const;
};

// Direct-form-II-transposed biquad of the 2nd-order low-pass above (DC gain 1 up to
// rounding: (b0 + b1 + b2)/(1 + a1 + a2) = 1 algebraically).
class SecondOrderLowPass {
 public:
  SecondOrderLowPass() = default;  // pass-through
  SecondOrderLowPass(double bandwidth_hz, double damping, double sample_rate_hz);
  double Step(double x);
  // Starts in steady state at input x (no start-up transient).
  void Reset(double x);
  // H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(a0 + a1 z⁻¹ + a2 z⁻²), a0 = 1; the pass-through is
  // b = {1, 0, 0}, a = {1, 0, 0}.
  std::array<double, 3> b() const { return {b0_, b1_, b2_}; }
  std::array<double, 3> a() const { return {1, a1_, a2_}; }
  // H(e^{jωT}) at ω = 2π·f_hz, T = 1/sample_rate_hz (the rate the filter was built for).
  std::complex<double> Response(double f_hz, double sample_rate_hz) const;

 private:
  bool active_ = false;
  double b0_ = 1, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
  double z1_ = 0, z2_ = 0;
};

class SimDut {
 public:
  using InputAt = std::function<SensedInput(double t_s)>;
  virtual ~SimDut() = default;
  virtual double sample_rate_hz() const = 0;
  // Output channels, named "dut.<name>" with their units (docs/dds.md).
  virtual const std::vector<hardware::ChannelInfo>& channels() const = 0;
  // The outputs of the sample at station time t_s (called at t_s = k / sample_rate).
  virtual void Sample(double t_s, const InputAt& input_at, std::span<double> out) = 0;
  // Every true parameter (written by `gyrocal sim --truth-dir`).
  virtual nlohmann::json Truth() const = 0;
};

// One gyro whose input axis is body axis `input_axis` (0 x, 1 y, 2 z); channel "dut.out" in
// the model's output unit.
Result<std::unique_ptr<SimDut>> MakeSingleAxisGyroDut(const GyroErrorParams& params,
                                                      const DutDynamics& dynamics, int input_axis,
                                                      std::uint64_t seed);
// An IMU: channels dut.ax, dut.ay, dut.az (m/s²) and dut.gx, dut.gy, dut.gz (deg/s).
Result<std::unique_ptr<SimDut>> MakeImuDut(const ImuErrorParams& params,
                                           const DutDynamics& dynamics, std::uint64_t seed);

}  // namespace gyrocal::sim
