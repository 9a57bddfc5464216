// Quadrature decoding of encoder / interferometer signals: docs/methods.md §8.1.
//
// Signal model (Heydemann parameterisation), Φ the encoder/interference phase:
//   u_x = a·cos Φ + p
//   u_y = (a/r)·sin(Φ + α) + q
// p, q: offsets (signal unit); r: amplitude ratio a_x/a_y; α: quadrature error (rad),
// positive when u_y leads its ideal position sin Φ. The Lissajous figure is an ellipse;
// FitQuadrature fits it with the Halir–Flusser form of Fitzgibbon's direct ellipse fit
// (ellipse-specific, on centred and scaled data) and reads the parameters off the conic.
// Correction to a circle of radius a:
//   x' = u_x − p,  y' = [r·(u_y − q) − x'·sin α] / cos α   (= a cos Φ, a sin Φ)
// then Φ_i = atan2(y'_i, x'_i) + 2π k_i with k_i chosen so |Φ_i − Φ_{i−1}| < π, and
// angle = pitch · Φ / (2π). Sign convention: Φ (and the angle) increases when the point
// (u_x, u_y) turns counter-clockwise, i.e. when u_y leads u_x by 90°.
//
// Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

struct QuadratureParams {
  double offset_x = 0;              // p, signal unit
  double offset_y = 0;              // q, signal unit
  double amplitude = 0;             // a, amplitude of u_x, signal unit (> 0)
  double amplitude_ratio = 1;       // r = a_x / a_y (> 0)
  double quadrature_error_rad = 0;  // α, in (−π/2, π/2)
};

struct QuadratureFitOptions {
  // Minimum arc the data must cover, in signal periods (the unwrapped phase span / 2π
  // after correction). Below about one period the ellipse is poorly determined
  // (below about half a period the fit fails outright: docs/validation.md §5.1).
  double min_arc_periods = 1.0;
  // Decoding refuses a wrapped phase step per sample larger than this (rad). A true step
  // ≥ π aliases to one of the opposite sign; a step this close to π means the fringe rate
  // is within a few percent of f_s/2, where one noise sample can alias it.
  double max_phase_step_rad = 0.9 * 3.14159265358979323846;

  Status Validate() const;
};

struct QuadratureFit {
  QuadratureParams params;
  // RMS over the samples of (|corrected point| / a − 1): radial misfit relative to the
  // amplitude, dimensionless. White noise σ on both signals gives ≈ σ/a; the phase noise
  // is then ≈ (σ/a)·sqrt((1 + r²)/(2 cos² α)) rad.
  double radius_residual_rms = 0;
  double arc_periods = 0;  // unwrapped phase span / 2π
  std::size_t n_samples = 0;
};

struct QuadratureDecodeResult {
  QuadratureFit fit;
  std::vector<double> phase_rad;  // unwrapped Φ_i, rad (Φ_0 in (−π, π])
  std::vector<double> angle_deg;  // pitch_deg · Φ_i / (2π), deg
};

// Fits the ellipse. Errors (INVALID_ARGUMENT): fewer than 6 samples, lengths differ, a
// non-finite sample, degenerate data (all points on a line or a point, no ellipse fits),
// or an arc coverage below options.min_arc_periods (the message gives the coverage).
Result<QuadratureFit> FitQuadrature(std::span<const double> ux, std::span<const double> uy,
                                    const QuadratureFitOptions& options = {});

// Corrects and unwraps with known parameters. Errors (INVALID_ARGUMENT): lengths differ,
// a non-finite sample, pitch_deg not finite and > 0, invalid params, or a wrapped phase
// step larger than options.max_phase_step_rad (the message names the sample index:
// aliasing, the fringe rate reached f_s/2 there).
Result<QuadratureDecodeResult> DecodeWithParams(std::span<const double> ux,
                                                std::span<const double> uy,
                                                const QuadratureParams& params, double pitch_deg,
                                                const QuadratureFitOptions& options = {});

// FitQuadrature, then DecodeWithParams with the fitted parameters (the fit's arc
// coverage comes from that decode). Errors as both.
Result<QuadratureDecodeResult> DecodeQuadrature(std::span<const double> ux,
                                                std::span<const double> uy, double pitch_deg,
                                                const QuadratureFitOptions& options = {});

}  // namespace gyrocal::analysis
