// GyroModel: a single-axis rate gyro of the simulated lab, with the error terms that a rate
// table and a static record can reveal (docs/simulator.md "DUT models"). Parameters are in the
// customary datasheet units named in each field.
//
// Signal chain for sample k (t_k = k·dt, dt = 1/sample_rate_hz, Ω = true input rate):
//   1. sensitivity   u = (1 + ε₀ ± a/2)·Ω + 10⁻⁶·[c₂·Ω²/FS + c₂ₐ·Ω|Ω|/FS + c₃·Ω³/FS²]
//                    with ε₀ = scale_factor_error_ppm·10⁻⁶, a = asymmetry_ppm·10⁻⁶, "+"
//                    for Ω >= 0 and "−" for Ω < 0, FS = full_scale_dps and c₂, c₂ₐ, c₃
//                    the nonlinearity_*_ppm_fs terms (each term equals c·10⁻⁶·FS at
//                    Ω = FS: ppm of full scale of the nominal output K·FS).
//   2. dynamics      none in this class: u passes unchanged. In the simulated lab the DUT's
//                    delay and low-pass act on the input before this model (SimDut,
//                    dut.h); `gyrocal synth` records have none.
//   3. bias + noise  e_k = b₀ + b_BI(t_k) + b_RRW(t_k) + R·t_k + n_k   (deg/s)
//                    b₀ = bias_dps; b_BI bias instability B (model below); b_RRW a random
//                    walk with steps K_rrw·sqrt(dt), b_RRW(0) = 0; R the rate ramp; n_k
//                    white, σ = N/sqrt(dt). Conversions: N[°/√s] = N[°/√h]/60,
//                    K_rrw[°/s/√s] = K_rrw[°/h/√h]/(3600·60), R[°/s²] = R[°/h²]/3600²,
//                    B[°/s] = B[°/h]/3600.
//   4. scale         y = K·(u + e_k), K = scale_factor (output unit per deg/s).
//   5. saturation    y clipped to ±|K|·saturation_dps (when saturation_dps > 0).
//   6. quantization  increment output (angle_quantum_deg = Q > 0): y·dt is quantized by
//                    AngleQuantizer(|K|·Q) (carry-over, noise.h) and y = q/dt; IEEE 952
//                    Q_ieee = Q/√12 (deg; |K|·Q/√12 in output unit·s). Rate output
//                    (output_lsb > 0): y = lsb·round(y/lsb), half away from zero.
// Bias instability: kGaussMarkovSum (bias_instability.h; flat Allan floor 0.6643·B over
// [bias_instability_tau_min_s, bias_instability_tau_max_s], streaming) or kFlicker
// (flicker_noise.h; true 1/f up to ≈ flicker_filter_length·dt/10, block-generated).
//
// Randomness: the model's seed feeds independent streams, DeriveSeed(seed, s) (random.h):
// s = 0 white noise, 1 bias instability, 2 rate random walk (stable numbering: changing
// it changes every record). A zero-valued term draws nothing, so turning one term off
// leaves the others' sequences unchanged.
//
// Thread-safety: a value with mutable state; one object per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/sim/bias_instability.h"
#include "gyrocal/sim/flicker_noise.h"
#include "gyrocal/sim/noise.h"
#include "gyrocal/sim/rate_sensor.h"

namespace gyrocal::sim {

// Stored with the truth: never renumber.
enum class BiasInstabilityModel : int {
  kGaussMarkovSum = 0,
  kFlicker = 1,
};
// "gauss-markov-sum", "flicker".
std::string_view BiasInstabilityModelName(BiasInstabilityModel model);

// The ground truth of one gyro axis: every parameter of the model.
struct GyroErrorParams {
  // Output.
  std::string output_unit = "deg/s";  // unit of the output samples, e.g. "deg/s", "mV"
  double scale_factor = 1.0;          // K, nominal, output unit per deg/s; != 0
  double sample_rate_hz = 100.0;      // output sample rate, Hz; > 0

  // Sensitivity (step 1). ppm values are of the nominal K (FS: of K·full_scale_dps).
  double scale_factor_error_ppm = 0;      // ε₀, ppm; > −10⁶
  double asymmetry_ppm = 0;               // a: sensitivity K(1 + ε₀ ± a/2) for Ω ≷ 0, ppm
  double nonlinearity_square_ppm_fs = 0;  // c₂ (even, Ω²), ppm of full scale
  double nonlinearity_abs_square_ppm_fs = 0;  // c₂ₐ (odd, Ω|Ω|), ppm of full scale
  // c₃ < 0 is a sensitivity sag at high rate: the per-step sensitivity U/Ω falls by
  // |c₃|·10⁻⁶·K at ±FS.
  double nonlinearity_cube_ppm_fs = 0;  // c₃ (odd, Ω³), ppm of full scale
  double full_scale_dps = 0;            // FS of the nonlinearity terms, deg/s; > 0 when any is != 0
  double saturation_dps = 0;            // output clipped to ±|K|·saturation_dps; 0: no clipping

  // Bias and noise, referred to the input (step 3).
  double bias_dps = 0;                    // b₀, turn-on bias, deg/s
  double arw_deg_per_sqrt_h = 0;          // N, angle random walk, deg/√h; >= 0
  double bias_instability_deg_per_h = 0;  // B, IEEE 952 bias instability, deg/h; >= 0
  BiasInstabilityModel bias_instability_model = BiasInstabilityModel::kGaussMarkovSum;
  double bias_instability_tau_min_s = 0.1;  // kGaussMarkovSum: flat band, s (>= 1/rate)
  double bias_instability_tau_max_s = 1e4;  // kGaussMarkovSum: flat band, s
  std::int64_t flicker_filter_length = std::int64_t{1} << 20;  // kFlicker: Kasdin L
  double rrw_deg_per_h_per_sqrt_h = 0;  // K_rrw, rate random walk, deg/h/√h; >= 0
  double rate_ramp_deg_per_h2 = 0;      // R, rate ramp, deg/h²

  // Quantization (step 6); at most one of the two is > 0.
  double angle_quantum_deg = 0;  // Δθ per output pulse (increment output), deg; 0: none
  double output_lsb = 0;         // rate output resolution, output unit; 0: none

  // INVALID_ARGUMENT naming the first offending field.
  Status Validate() const;
  // Every numeric field above in declaration order, key = field name (output_unit, a
  // string, appears in the unit of scale_factor and output_lsb; the model enum as its
  // number).
  std::vector<TruthEntry> ToKeyValues() const;
};

class GyroModel final : public RateSensor {
 public:
  // INVALID_ARGUMENT when the parameters do not validate.
  static Result<std::unique_ptr<GyroModel>> Create(const GyroErrorParams& params,
                                                   std::uint64_t seed);

  GyroModel(const GyroModel&) = delete;
  GyroModel& operator=(const GyroModel&) = delete;

  double sample_rate_hz() const override { return params_.sample_rate_hz; }
  const std::string& output_unit() const override { return params_.output_unit; }
  double time_s() const override;
  double Step(double true_rate_dps) override;
  // clip(K·(u(Ω) + b₀)): steps 1, 4 and 5 with the noise, drift and ramp terms at their
  // initial value of zero. The mean of a dwell's samples equals it up to the noise, the
  // drift, and: with increment quantization |K|·Q/(2·dwell); with rate quantization the
  // LSB rounding (a bias when the noise is much smaller than the LSB); near saturation
  // the clipping of noisy samples.
  double MeanOutput(double rate_dps) const override;
  std::vector<TruthEntry> Truth() const override { return params_.ToKeyValues(); }

  const GyroErrorParams& params() const { return params_; }
  // u(Ω) of step 1, deg/s.
  double SensedRate(double rate_dps) const;

 private:
  GyroModel(const GyroErrorParams& params, std::uint64_t seed);

  double ClipAndScale(double sensed_dps) const;

  GyroErrorParams params_;
  double dt_s_;
  double ramp_dps_per_s_;
  std::optional<WhiteNoise> white_;
  std::optional<RandomWalk> rrw_;
  std::variant<std::monostate, GaussMarkovSum, FlickerNoise> bias_instability_;
  std::optional<AngleQuantizer> quantizer_;
  std::int64_t k_ = 0;  // index of the next sample
};

}  // namespace gyrocal::sim
