// SimDut: a device under test mounted on a simulated table. The station samples it at the
// DUT's own rate; each sample reads the DUT's sensed input (kinematics.h) through its
// dynamics and error model.
//
// Dynamics (docs/simulator.md "Physics"), applied to every input
// the DUT senses (angular rate, specific force, angular acceleration):
//   pure delay      the input is evaluated at t − delay_s (exact in a simulator: the station
//                   keeps the input history at its physics rate and interpolates linearly);
//   2nd-order       H(s) = ω_n²/(s² + 2ζω_n s + ω_n²), ω_n = 2π·bandwidth_hz, discretised
//   low-pass        at the DUT rate by the bilinear transform prewarped at ω_n (0 = none).
//                   Its low-frequency group delay is 2ζ/ω_n.
// Saturation and quantization belong to the error models (GyroModel; ImuModel has neither).
//
// Thread-safety: one owner (the station's physics thread).
#pragma once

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
  nlohmann::json ToJson() const;
};

// Direct-form-II-transposed biquad of the 2nd-order low-pass above (DC gain exactly 1).
class SecondOrderLowPass {
 public:
  SecondOrderLowPass() = default;  // pass-through
  SecondOrderLowPass(double bandwidth_hz, double damping, double sample_rate_hz);
  double Step(double x);
  // Starts in steady state at input x (no start-up transient).
  void Reset(double x);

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
