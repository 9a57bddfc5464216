// Sensitivity and phase lag at one excitation frequency (ISO 16063-15 style):
// docs/methods.md §7.2.
//
// Both channels are fitted with the sine model of sine_fit.h over the same samples; the
// reference (amplitude R_r, phase φ_r, in its own quantity) is converted to the quantity
// the DUT senses by k = (DUT order) − (reference order), orders angle 0, rate 1,
// acceleration 2: amplitude R_r·ω^k, phase φ_r + k·90° (exact for a pure sinusoid; k < 0
// integrates, e.g. a rate reference for an angle DUT). Then
//   sensitivity   S = R_out / (R_r·ω^k)          output unit per converted reference unit
//   phase lag     Δφ = (φ_r + k·90°) − φ_out     deg, wrapped to (−180, 180]; > 0: output lags
// with both phases referred to t = 0 of the t column (so t = 0 must be the instant the two
// clocks agree when the DUT runs on its own clock).
//
// Whole periods: by default the record is trimmed at its end to the largest whole number
// of periods of the nominal frequency (samples_used), which removes the leakage bias of
// harmonics and drift (sizes: docs/validation.md §4.2).
// DUT clock: with dut_free_frequency the DUT channel gets the 4-parameter fit (its own
// frequency, started at the nominal one), the reference keeps the 3-parameter fit at the
// nominal frequency; the fitted ratio gives the DUT clock offset.
//
// Uncertainty budgets (UncertaintyBudget): for S — both fits' amplitude covariance
// (type A), the reference standard's relative amplitude uncertainty and the channels'
// resolution (type B); for Δφ — both fits' phase covariance (type A), the reference
// standard's phase uncertainty, the inter-channel timing skew (360°·f·u(Δt)) and the
// resolution (type B). Resolution q enters as white noise q/√12 through the sine-fit
// bound √(2/N)·(q/√12)/R; it is already inside the residual scatter, so state it only
// for a quantiser the residuals cannot show (default 0).
//
// Pure; thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/analysis/sine_fit.h"
#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/sample_view.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

enum class MotionQuantity {
  kAngle = 0,         // e.g. deg
  kRate = 1,          // e.g. deg/s
  kAcceleration = 2,  // e.g. deg/s²
};

// "angle", "rate", "acceleration".
const char* MotionQuantityName(MotionQuantity q);
// Inverse of MotionQuantityName; INVALID_ARGUMENT otherwise.
Result<MotionQuantity> ParseMotionQuantity(std::string_view name);

struct SineResponseOptions {
  MotionQuantity reference_quantity = MotionQuantity::kAngle;
  MotionQuantity dut_quantity = MotionQuantity::kRate;
  // Fit options for both channels; the drift column is on by default (docs/methods.md §7.2).
  SineFitOptions fit = {.fit_drift = true};
  // Trim the record at its end to whole periods of the nominal frequency.
  bool trim_to_whole_periods = true;
  // 4-parameter fit (frequency free) on the DUT channel.
  bool dut_free_frequency = false;
  // Reference standard (from its certificate), type B: relative standard uncertainty of
  // the reference amplitude (1) and standard uncertainty of its phase (deg).
  double reference_amplitude_rel_uncertainty = 0;
  double reference_phase_uncertainty_deg = 0;
  // Standard uncertainty of the time skew between the two channels, s (type B, phase only).
  double timing_skew_uncertainty_s = 0;
  // Resolution (quantisation step) of each channel, in its unit; 0 = not stated.
  double reference_resolution = 0;
  double output_resolution = 0;
  // Warn when a channel's SNR (sine rms / residual rms) is below this, dB.
  double min_snr_db = 20;
  // Warn when fewer whole periods than this are used.
  double warn_below_periods = 5;

  Status Validate() const;
};

struct SineResponseResult {
  SineResponseOptions effective_options;
  double frequency_hz = 0;             // nominal excitation frequency f
  int conversion_order = 0;            // k: reference converted by ω^k, +k·90°
  double sensitivity = 0;              // S, output unit per (reference unit·s^−k)
  double sensitivity_uncertainty = 0;  // combined standard uncertainty of S
  double phase_lag_deg = 0;            // Δφ, (−180, 180]
  double phase_lag_uncertainty_deg = 0;
  double reference_amplitude = 0;     // R_r·ω^k, converted to the DUT's quantity
  double reference_phase_deg = 0;     // φ_r + k·90°, at t = 0, (−180, 180]
  double output_amplitude = 0;        // R_out, output unit
  double output_phase_deg = 0;        // φ_out at t = 0
  double residual_rms = 0;            // of the DUT output fit, output unit
  double reference_residual_rms = 0;  // of the reference fit, reference unit
  double reference_snr_db = 0;        // 20·log10(R/(√2·s)) per channel
  double output_snr_db = 0;
  double dut_frequency_hz = 0;  // the DUT fit's frequency (= frequency_hz unless free)
  double dut_frequency_uncertainty_hz = 0;
  std::optional<double> dut_clock_offset_ppm;  // (f_dut/f − 1)·10⁶, free frequency only
  std::size_t samples_total = 0;
  std::size_t samples_used = 0;  // after whole-period trimming
  double periods_used = 0;
  SineFit reference_fit;  // in the reference's own quantity and unit
  SineFit output_fit;
  UncertaintyBudget sensitivity_budget;
  UncertaintyBudget phase_lag_budget;
  std::vector<std::string> warnings;
};

// Errors (INVALID_ARGUMENT): invalid options; channels of different lengths; the errors
// of the sine fits (non-finite samples, t not increasing, Nyquist, fewer than one whole
// period — 1.5 for the free-frequency DUT fit —, no convergence); a zero reference
// amplitude.
Result<SineResponseResult> AnalyzeSineResponse(SampleView t_s, SampleView reference,
                                               SampleView output, double frequency_hz,
                                               const SineResponseOptions& options = {});

}  // namespace gyrocal::analysis
