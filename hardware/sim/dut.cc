#include "gyrocal/sim/dut.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <optional>

namespace gyrocal::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

nlohmann::json Mat(const Mat3d& m) { return nlohmann::json::array({m[0], m[1], m[2]}); }

// f_3dB/f_n of the analog 2nd-order low-pass of damping ζ: √(1 − 2ζ² + √((1 − 2ζ²)² + 1)).
double ThreeDbOverNatural(double zeta) {
  const double q = 1 - 2 * zeta * zeta;
  return std::sqrt(q + std::sqrt(q * q + 1));
}
}  // namespace

Status DutDynamics::Validate(double sample_rate_hz) const {
  if (!(delay_s >= 0) || !std::isfinite(delay_s)) {
    return InvalidArgumentError(fmt::format("dut delay_s must be >= 0, got {}", delay_s));
  }
  if (!(bandwidth_hz >= 0) || !std::isfinite(bandwidth_hz) || !(damping > 0)) {
    return InvalidArgumentError("dut bandwidth_hz must be >= 0 and damping > 0");
  }
  if (bandwidth_hz >= sample_rate_hz / 2) {
    return InvalidArgumentError(
        fmt::format("dut bandwidth {} Hz must be below half the sample rate ({} Hz)", bandwidth_hz,
                    sample_rate_hz / 2));
  }
  return Status();
}

std::complex<double> DutDynamics::Response(double f_hz, double sample_rate_hz) const {
  const SecondOrderLowPass lp(bandwidth_hz, damping, sample_rate_hz);
  return lp.Response(f_hz, sample_rate_hz) * std::polar(1.0, -2 * kPi * f_hz * delay_s);
}

double DutDynamics::GroupDelay(double sample_rate_hz) const {
  if (!(bandwidth_hz > 0)) return delay_s;
  // H(e^{jωT}) = H_analog(jω'), ω' = k·tan(ωT/2), k = ω_n/tan(ω_nT/2): the group delay is
  // the analog one at ω' times dω'/dω, at ω → 0 (2ζ/ω_n)·(kT/2) = ζT/tan(ω_nT/2)
  // (docs/simulator.md "DUT dynamics").
  const double half_wn_t = kPi * bandwidth_hz / sample_rate_hz;
  return delay_s + damping / sample_rate_hz / std::tan(half_wn_t);
}

double DutDynamics::Bandwidth3dB(double sample_rate_hz) const {
  if (!(bandwidth_hz > 0)) return std::numeric_limits<double>::infinity();
  // The analog −3 dB frequency g·f_n, mapped back through the prewarped frequency warping.
  const double g = ThreeDbOverNatural(damping);
  return sample_rate_hz / kPi * std::atan(g * std::tan(kPi * bandwidth_hz / sample_rate_hz));
}

nlohmann::json DutDynamics::ToJson(double sample_rate_hz) const {
  const bool lowpass = bandwidth_hz > 0;
  const SecondOrderLowPass lp(bandwidth_hz, damping, sample_rate_hz);
  const auto or_null = [&](double v) { return lowpass ? nlohmann::json(v) : nlohmann::json(); };
  return {{"delay_s", delay_s},
          {"bandwidth_hz", bandwidth_hz},
          {"damping", damping},
          {"sample_rate_hz", sample_rate_hz},
          {"discretisation", lowpass ? "bilinear_prewarped" : "none"},
          {"biquad", {{"b", lp.b()}, {"a", lp.a()}}},
          // Exactly 1 for the bilinear transform (its rounded coefficients realise it to
          // ~1e-13, tested in dut_test.cc).
          {"dc_gain", 1.0},
          {"group_delay_s", GroupDelay(sample_rate_hz)},
          {"bandwidth_3db_hz", or_null(Bandwidth3dB(sample_rate_hz))},
          {"continuous_group_delay_s",
           delay_s + (lowpass ? 2 * damping / (2 * kPi * bandwidth_hz) : 0)},
          {"continuous_bandwidth_3db_hz", or_null(bandwidth_hz * ThreeDbOverNatural(damping))}};
}

SecondOrderLowPass::SecondOrderLowPass(double f_n, double zeta, double fs) {
  if (!(f_n > 0)) return;
  active_ = true;
  const double wn = 2 * kPi * f_n;
  const double k = wn / std::tan(wn / (2 * fs));  // prewarped bilinear: s = k(z−1)/(z+1)
  const double a0 = k * k + 2 * zeta * wn * k + wn * wn;
  b0_ = wn * wn / a0;
  b1_ = 2 * b0_;
  b2_ = b0_;
  a1_ = 2 * (wn * wn - k * k) / a0;
  a2_ = (k * k - 2 * zeta * wn * k + wn * wn) / a0;
}

double SecondOrderLowPass::Step(double x) {
  if (!active_) return x;
  const double y = b0_ * x + z1_;
  z1_ = b1_ * x - a1_ * y + z2_;
  z2_ = b2_ * x - a2_ * y;
  return y;
}

std::complex<double> SecondOrderLowPass::Response(double f_hz, double sample_rate_hz) const {
  const std::complex<double> zi = std::polar(1.0, -2 * kPi * f_hz / sample_rate_hz);  // z⁻¹
  return (b0_ + zi * (b1_ + zi * b2_)) / (1.0 + zi * (a1_ + zi * a2_));
}

void SecondOrderLowPass::Reset(double x) {
  if (!active_) return;
  // Steady state y = x: z2 = (b2 − a2)x, z1 = (b1 − a1)x + z2.
  z2_ = (b2_ - a2_) * x;
  z1_ = (b1_ - a1_) * x + z2_;
}

namespace {

// Delay + 2nd-order low-pass on the 9 sensed components (ω, f, α).
class InputPath {
 public:
  InputPath(const DutDynamics& d, double fs) : d_(d) {
    for (auto& f : filters_) f = SecondOrderLowPass(d.bandwidth_hz, d.damping, fs);
  }
  SensedInput operator()(double t_s, const SimDut::InputAt& input_at) {
    SensedInput s = input_at(t_s - d_.delay_s);
    double* v[9] = {&s.omega_dps[0],  &s.omega_dps[1],  &s.omega_dps[2],
                    &s.f_mps2[0],     &s.f_mps2[1],     &s.f_mps2[2],
                    &s.alpha_dps2[0], &s.alpha_dps2[1], &s.alpha_dps2[2]};
    for (int i = 0; i < 9; ++i) {
      if (!started_) filters_[i].Reset(*v[i]);
      *v[i] = filters_[i].Step(*v[i]);
    }
    started_ = true;
    return s;
  }

 private:
  DutDynamics d_;
  SecondOrderLowPass filters_[9];
  bool started_ = false;
};

class SingleAxisGyroDut final : public SimDut {
 public:
  SingleAxisGyroDut(std::unique_ptr<GyroModel> m, const DutDynamics& d, int axis)
      : model_(std::move(m)), dyn_(d), path_(d, model_->sample_rate_hz()), axis_(axis) {
    channels_ = {{"dut.out", model_->output_unit()}};
  }
  double sample_rate_hz() const override { return model_->sample_rate_hz(); }
  const std::vector<hardware::ChannelInfo>& channels() const override { return channels_; }
  void Sample(double t_s, const InputAt& input_at, std::span<double> out) override {
    const SensedInput s = path_(t_s, input_at);
    out[0] = model_->Step(s.omega_dps[static_cast<std::size_t>(axis_)]);
  }
  nlohmann::json Truth() const override {
    nlohmann::json params = nlohmann::json::object();
    for (const TruthEntry& e : model_->Truth())
      params[e.key] = {{"value", e.value}, {"unit", e.unit}};
    return {{"kind", "single_axis_gyro"},
            {"input_axis", std::string(1, "xyz"[axis_])},
            {"dynamics", dyn_.ToJson(model_->sample_rate_hz())},
            {"gyro", params}};
  }

 private:
  std::unique_ptr<GyroModel> model_;
  DutDynamics dyn_;
  InputPath path_;
  int axis_;
  std::vector<hardware::ChannelInfo> channels_;
};

class ImuDut final : public SimDut {
 public:
  ImuDut(ImuModel m, const DutDynamics& d)
      : model_(std::move(m)), dyn_(d), path_(d, model_.params().sample_rate_hz) {
    channels_ = {{"dut.ax", "m/s^2"}, {"dut.ay", "m/s^2"}, {"dut.az", "m/s^2"},
                 {"dut.gx", "deg/s"}, {"dut.gy", "deg/s"}, {"dut.gz", "deg/s"}};
  }
  double sample_rate_hz() const override { return model_.params().sample_rate_hz; }
  const std::vector<hardware::ChannelInfo>& channels() const override { return channels_; }
  void Sample(double t_s, const InputAt& input_at, std::span<double> out) override {
    const SensedInput s = path_(t_s, input_at);
    const Vec3d w_dph = {s.omega_dps[0] * 3600, s.omega_dps[1] * 3600, s.omega_dps[2] * 3600};
    const ImuSample y = model_.Step(s.f_mps2, w_dph);
    for (int i = 0; i < 3; ++i) {
      out[static_cast<std::size_t>(i)] = y.f_mps2[static_cast<std::size_t>(i)];
      out[static_cast<std::size_t>(3 + i)] = y.omega_dph[static_cast<std::size_t>(i)] / 3600;
    }
  }
  nlohmann::json Truth() const override {
    const ImuErrorParams& p = model_.params();
    return {{"kind", "imu"},
            {"dynamics", dyn_.ToJson(p.sample_rate_hz)},
            {"sample_rate_hz", p.sample_rate_hz},
            {"accelerometer",
             {{"bias_mps2", p.accel_bias_mps2},
              {"scale_misalignment", Mat(p.accel_scale_misalignment)},
              {"k2_per_mps2", p.accel_k2_per_mps2},
              {"noise_density_mps2_per_sqrt_hz", p.accel_noise_density_mps2_per_sqrt_hz},
              {"bias_instability_mps2", p.accel_bias_instability_mps2}}},
            {"gyro",
             {{"bias_dph", p.gyro_bias_dph},
              {"scale_misalignment", Mat(p.gyro_scale_misalignment)},
              {"g_sensitivity_dph_per_g", Mat(p.gyro_g_sensitivity_dph_per_g)},
              {"arw_deg_per_sqrt_h", p.gyro_arw_deg_per_sqrt_h},
              {"bias_instability_dph", p.gyro_bias_instability_dph}}},
            {"bias_instability_tau_c_s", p.bias_instability_tau_c_s}};
  }

 private:
  ImuModel model_;
  DutDynamics dyn_;
  InputPath path_;
  std::vector<hardware::ChannelInfo> channels_;
};

}  // namespace

Result<std::unique_ptr<SimDut>> MakeSingleAxisGyroDut(const GyroErrorParams& params,
                                                      const DutDynamics& dynamics, int input_axis,
                                                      std::uint64_t seed) {
  GYROCAL_RETURN_IF_ERROR(dynamics.Validate(params.sample_rate_hz));
  if (input_axis < 0 || input_axis > 2) {
    return InvalidArgumentError(fmt::format("gyro input axis {} (need 0, 1 or 2)", input_axis));
  }
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<GyroModel> m, GyroModel::Create(params, seed));
  return std::unique_ptr<SimDut>(new SingleAxisGyroDut(std::move(m), dynamics, input_axis));
}

Result<std::unique_ptr<SimDut>> MakeImuDut(const ImuErrorParams& params,
                                           const DutDynamics& dynamics, std::uint64_t seed) {
  GYROCAL_RETURN_IF_ERROR(dynamics.Validate(params.sample_rate_hz));
  GYROCAL_ASSIGN_OR_RETURN(ImuModel m, ImuModel::Create(params, seed));
  return std::unique_ptr<SimDut>(new ImuDut(std::move(m), dynamics));
}

}  // namespace gyrocal::sim
