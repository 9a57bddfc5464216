// Half-sine angular shock: per-pulse width, peaks, peak-ratio sensitivity and delay.
// docs/methods.md §8.3–§8.5 (the definitions below are the contract; the doc derives
// them).
//
// Input: one uniformly sampled record t_i (s), the reference table angle θ_i (deg; from
// an encoder or decoded quadrature signals) and the DUT output u_i (DUT unit), with one
// or more half-sine acceleration pulses α(τ) = α̂·sin(πτ/T), 0 ≤ τ ≤ T.
//
// Per pulse:
//   width_s      T, the base duration of the half-sine, from a least-squares fit of
//                a·cos(π(t − c)/T) to the filtered reference acceleration above 50 % of
//                its peak; start_s = c − T/2.
//   cut-off      f_c = cutoff_factor / T (default 10/T: < 1 ppm peak bias); the same
//                zero-phase 4th-order Butterworth (forward–backward) filters the
//                differentiated reference and the DUT output.
//   peaks, by the DUT's quantity (reference unit deg, deg/s or deg/s²):
//     rate          the plateau rate change Δω = ω_after − ω_before (= ω_end = 2α̂T/π for
//                   a pure half-sine from rest): slopes of straight lines fitted to the
//                   reference angle over a window before and after the pulse; the DUT
//                   peak is the change of its mean output over the same two windows.
//     acceleration  α̂: amplitude of the local half-sine fit (above) to the filtered
//                   signal after removing the baseline (the straight line through the
//                   means of the two plateau windows); the same fit on the filtered DUT
//                   output around its own peak.
//     angle         the angle swept by the pulse θ(t_e) − θ(t_s): straight lines fitted to
//                   the raw angle before and after the pulse, evaluated at the pulse start
//                   and end; the DUT's lines are evaluated at those times plus the delay.
//   sensitivity  peak_output / peak_reference (DUT unit per reference unit).
//   delay_s      d minimising Σ (y_i − S·x(t_i − d) − b)² over the delay-fit window, x the
//                filtered reference and y the filtered output in the DUT's quantity (S, b
//                solved linearly for each d; x by cubic interpolation; a grid over
//                ±max_delay then Brent). Positive = the output lags.
// Uncertainties are standard uncertainties (k = 1); the budgets give the components and
// the expanded value (95 %, k from the effective dof: uncertainty.h).
//
// Pure; thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/analysis/differentiate.h"
#include "gyrocal/analysis/quadrature.h"
#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

enum class ShockQuantity { kAngle, kRate, kAcceleration };

// "angle", "rate", "acceleration".
const char* ShockQuantityName(ShockQuantity q);
// The reference unit of that quantity: "deg", "deg/s", "deg/s^2".
const char* ShockQuantityUnit(ShockQuantity q);

struct ShockOptions {
  ShockQuantity dut_quantity = ShockQuantity::kRate;
  // k in f_c = k/T (dimensionless). Peak bias −123 ppm at 5, < 1 ppm at 10; noise grows as
  // k^2.5 for acceleration (docs/methods.md §8.2).
  double cutoff_factor = 10;
  Differentiator differentiator = Differentiator::kCentralDifference;
  // Shortest pulse searched for, s. Detection low-passes the reference acceleration at
  // min(3/min_width_s, f_s/8).
  double min_width_s = 1e-3;
  // Detection threshold on |α|: max(threshold_sigma · robust noise floor,
  // threshold_fraction · largest |α| of the record).
  double detection_threshold_sigma = 8;
  double detection_threshold_fraction = 0.05;
  // Plateau windows: they end (before) / start (after) margin_factor·T from the pulse
  // and are at most window_factor·T long (shorter where a neighbour or the record end
  // is nearer). Dimensionless.
  double plateau_margin_factor = 1.0;
  double plateau_window_factor = 2.0;
  // Delay search range ±max_delay_s, s; 0: ±T.
  double max_delay_s = 0;
  // Pulses whose widths differ by at most this fraction are one width group.
  double same_width_tolerance = 0.02;
  // Largest |Δt_i − mean Δt| / mean Δt accepted as uniform sampling.
  double max_dt_relative_deviation = 1e-4;
  // Type B inputs of the budgets (standard uncertainties; 0 = not given):
  double reference_scale_relative_uncertainty = 0;  // angle scale / grating pitch, relative
  double timebase_relative_uncertainty = 0;         // reference DAQ clock, relative
  double timing_standard_uncertainty_s = 0;         // reference/DUT synchronisation, s
  double reference_resolution_deg = 0;              // angle quantisation step, deg
  double output_resolution = 0;                     // DUT output LSB, DUT unit

  Status Validate() const;
};

struct TimeWindow {
  double start_s = 0;  // record time, s
  double end_s = 0;
};

struct ShockPulse {
  double start_s = 0;  // t_s = c − T/2, record time, s
  double start_s_uncertainty = 0;
  double width_s = 0;  // T, s
  double width_s_uncertainty = 0;
  double cutoff_hz = 0;                   // f_c = cutoff_factor / T
  double peak_acceleration_dps2 = 0;      // α̂ of the half-sine fit (signed), deg/s²
  double plateau_rate_change_dps = 0;     // Δω from the angle line fits (signed), deg/s
  double peak_reference = 0;              // in ShockQuantityUnit(dut_quantity), signed
  double peak_reference_uncertainty = 0;  // type A
  double peak_output = 0;                 // DUT unit, signed
  double peak_output_uncertainty = 0;     // type A
  double sensitivity = 0;                 // peak_output / peak_reference
  double sensitivity_uncertainty = 0;     // combined standard (the budget's u_c)
  double delay_s = 0;                     // positive: output lags
  double delay_s_uncertainty = 0;         // combined standard
  double delay_fit_residual_rms = 0;      // of the filtered output, DUT unit
  // Relative bias of the reference peak (and width) from differentiation, filtering and
  // the local fit, computed on the ideal half-sine of this pulse (0 where unfiltered).
  double reference_peak_bias_relative = 0;
  TimeWindow plateau_before, plateau_after, delay_fit;
  UncertaintyBudget sensitivity_budget;
  UncertaintyBudget delay_budget;
};

// Pulses of about the same width (repeatability per width).
struct ShockWidthGroup {
  double width_s = 0;  // mean width, s
  std::size_t n_pulses = 0;
  double sensitivity_mean = 0;
  double sensitivity_std = 0;  // sample standard deviation; NaN with one pulse
  double delay_mean_s = 0;
  double delay_std_s = 0;                  // NaN with one pulse
  std::vector<std::size_t> pulse_indices;  // into ShockResult::pulses
};

struct ShockResult {
  ShockOptions effective_options;
  std::size_t n_samples = 0;
  double sample_rate_hz = 0;
  double detection_cutoff_hz = 0;
  double noise_floor_dps2 = 0;  // robust σ of the detection acceleration, deg/s²
  double detection_threshold_dps2 = 0;
  std::vector<ShockPulse> pulses;       // in time order
  std::vector<ShockWidthGroup> widths;  // ascending width
  // Set by AnalyzeShockQuadrature.
  std::optional<QuadratureFit> quadrature;
  double grating_pitch_deg = 0;
  std::vector<std::string> warnings;  // e.g. a detected pulse that was skipped, and why
};

// Errors (INVALID_ARGUMENT): invalid options; lengths differ; fewer than 64 samples; a
// non-finite value; t not strictly increasing or not uniform (the message names the
// row); no pulse found; every detected pulse rejected (too short for the sample rate:
// f_c = k/T above f_s/8; cut by the record end; no quiet plateau) — the message gives
// the first reason.
Result<ShockResult> AnalyzeShock(std::span<const double> t_s, std::span<const double> angle_deg,
                                 std::span<const double> output, const ShockOptions& options = {});

// Decodes (u_x, u_y) with DecodeQuadrature (angle = pitch·Φ/2π), then AnalyzeShock.
// Errors: those of both.
Result<ShockResult> AnalyzeShockQuadrature(std::span<const double> t_s, std::span<const double> ux,
                                           std::span<const double> uy,
                                           std::span<const double> output, double pitch_deg,
                                           const ShockOptions& options = {},
                                           const QuadratureFitOptions& quadrature_options = {});

}  // namespace gyrocal::analysis
