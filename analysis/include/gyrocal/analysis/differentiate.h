// Differentiation and zero-phase low-pass filtering of uniformly sampled records, for
// angular shock (docs/methods.md §8.2).
//
// Two differentiators, both exact for polynomials of degree ≤ 2:
//   time domain  first derivative by central differences (x[i+1] − x[i−1])/(2Δt),
//                second by (x[i+1] − 2x[i] + x[i−1])/Δt²; second-order one-sided
//                formulas at the two ends. Truncation: −(ωΔt)²/6 (first) and
//                −(ωΔt)²/12 (second) relative at angular frequency ω.
//   DFT          a smooth baseline (cubic Hermite matching the value and slope of
//                straight-line fits to both record ends) is removed so the periodic
//                extension has no jump or kink (otherwise the post-pulse rate ramp
//                rings through the whole record); the rest is zero-padded to a fast FFT
//                length and multiplied by (j2πf)ⁿ (Nyquist bin zeroed); the baseline's
//                own derivative is added back. No taper: the low-pass that follows (the
//                same one as for the time-domain route) bounds the noise.
// Low-pass: a 4th-order Butterworth (two bilinear biquads, cut-off prewarped) run forward
// then backward: zero phase, effective order 8, |H(f)| = 1/(1 + (f/f_c)⁸) in the analog
// limit, so −6.02 dB at f_c. The record is extended at both ends by odd reflection about
// its end values and each pass starts in the steady state of its first input, so
// constants and straight lines pass through without an edge transient.
//
// Pure functions; thread-safe.
#pragma once

#include <span>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

enum class Differentiator {
  kCentralDifference,  // time-domain differences (default)
  kDft,                // DFT-based, baseline removed
};

// "central_difference" or "dft".
const char* DifferentiatorName(Differentiator d);

// d/dt (order 1) or d²/dt² (order 2) of x sampled every dt_s. Errors
// (INVALID_ARGUMENT): order not 1 or 2, dt_s not finite and > 0, fewer than 4 samples
// (central differences) or 16 samples (DFT).
Result<std::vector<double>> Differentiate(
    std::span<const double> x, double dt_s, int order,
    Differentiator method = Differentiator::kCentralDifference);

// Zero-phase 4th-order Butterworth forward–backward low-pass (effective order 8, −6 dB
// at cutoff_hz). Errors (INVALID_ARGUMENT): sample_rate_hz or cutoff_hz not finite and
// > 0, cutoff_hz ≥ 0.45·sample_rate_hz (the bilinear design degrades near Nyquist),
// fewer than 3 samples.
Result<std::vector<double>> ZeroPhaseLowPass(std::span<const double> x, double sample_rate_hz,
                                             double cutoff_hz);

// The same filter's amplitude response at f_hz (the digital response, |H(e^{jωΔt})|² of
// the one-way 4th-order design, which the forward–backward run squares).
double ZeroPhaseLowPassGain(double f_hz, double sample_rate_hz, double cutoff_hz);

// Equivalent noise bandwidth of the forward–backward filter, ∫₀^∞ |H(f)|⁴ df of the
// analog prototype, in Hz: (7/8)·(π/8)/sin(π/8)·f_c = 0.898·f_c. White noise of variance
// σ² sampled at f_s leaves σ²·2·B/f_s after filtering.
double ZeroPhaseLowPassNoiseBandwidthHz(double cutoff_hz);

}  // namespace gyrocal::analysis
