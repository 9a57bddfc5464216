// Least-squares sine fits (IEEE Std 1057 / 1241): docs/methods.md §7.1.
//
// Model, with τ = t − t_c measured from the record's mean time t_c (centring keeps the
// columns nearly orthogonal, whatever the t origin, e.g. epoch seconds):
//   u(t) = a·cos ωτ − b·sin ωτ + c [+ d·τ]            (d: optional linear drift)
// amplitude R = √(a² + b²) ≥ 0 and phase at the centre φ_c = atan2(b, a), so that
// u = R·cos(ωτ + φ_c) + c [+ dτ]. The reported phase refers to the time origin t = 0 of
// the input's t column:
//   u(t) = R·cos(ωt + φ) + …,  φ = φ_c − ω·t_c, wrapped to (−180°, 180°].
// Cosine convention: a tone peaking at t = 0 has φ = 0; delaying it by δ gives φ = −ωδ.
//
// FitSineKnownFrequency: the 3-parameter fit (4 with drift) at a given frequency: linear,
// by a tall-skinny Householder QR of the centred design (no normal equations).
// FitSineFreeFrequency: the 4-parameter fit (5 with drift), frequency free: start from
// an interpolated DFT (Hann window, 2-point interpolation), then Gauss–Newton on the
// centred model (IEEE 1057 form: each step solves the linear parameters and Δω together),
// with step halving when the residual grows; converged when the last frequency step
// moves the phase at the record ends by less than phase_step_tolerance_rad (or by less
// than 1e-2 of its own standard uncertainty) and the linearised residual matches the
// true one to 1e-6 relative.
//
// Uncertainties: standard uncertainties from s²·(JᵀJ)⁻¹, s² = SSR/(N − p), propagated
// linearly to R, φ (including the t_c·ω covariance for the free-frequency fit). White,
// uncorrelated residuals are assumed (then they approach the Cramér–Rao bound
// σ_R ≈ √(2/N)·σ, σ_φ ≈ √(2/N)·σ/R).
//
// Pure; thread-safe (no shared state).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/sample_view.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

struct SineFitOptions {
  // Fit a linear drift d·τ besides the offset (absorbs exciter or bias drift).
  bool fit_drift = false;
  // Fewest periods f·N·Δt the record must span: below it the fit is refused.
  double min_periods_known_frequency = 1.0;
  double min_periods_free_frequency = 1.5;  // Gauss–Newton from the IpDFT start is reliable ≥ 1.5
  // Free frequency: Gauss–Newton iterations at most, and the convergence threshold on
  // |Δω|·max|τ| (the phase change the last step makes at the record ends), rad.
  int max_iterations = 30;
  double phase_step_tolerance_rad = 1e-9;
  // Free frequency with a guess: the true frequency is searched within ±this fraction of
  // the guess (and at least ±3 DFT bins). 2e-4 covers a ±100 ppm crystal with margin; the
  // search costs about one pass per 8 bins (wider ranges are located by an FFT).
  double guess_relative_range = 2e-4;

  Status Validate() const;
};

struct SineFit {
  double frequency_hz = 0;              // f: given, or fitted (free frequency)
  double frequency_uncertainty_hz = 0;  // 0 when given
  double amplitude = 0;                 // R, unit of u
  double amplitude_uncertainty = 0;
  double phase_deg = 0;              // φ at t = 0 of the t column, (−180, 180]
  double phase_uncertainty_deg = 0;  // includes t_c²·u²(ω) − 2t_c·cov(φ_c, ω) (free frequency)
  double phase_at_centre_deg = 0;  // φ_c, at t = t_c
  double phase_at_centre_uncertainty_deg = 0;
  double offset = 0;  // c, value of the non-sinusoidal part at t_c, unit of u
  double offset_uncertainty = 0;
  double drift_per_s = 0;  // d, unit of u per s; 0 when not fitted
  double drift_uncertainty_per_s = 0;
  double centre_time_s = 0;  // t_c, s
  double duration_s = 0;     // N·Δt (Δt the mean sample interval), s
  double periods = 0;        // f·duration_s
  double residual_rms = 0;   // √(SSR/N), unit of u
  double residual_std = 0;   // s = √(SSR/(N − p)), the noise estimate behind the uncertainties
  std::size_t samples = 0;   // N
  int parameters = 0;        // p
  int dof = 0;               // N − p
  int iterations = 0;        // Gauss–Newton passes (0 for the known-frequency fit)
  std::vector<std::string> warnings;
};

// Errors (INVALID_ARGUMENT): invalid options; t and u of different lengths or too short
// (N < p + 2); a non-finite sample (its 0-based row named); t not strictly increasing;
// frequency not positive and finite, or at/above the Nyquist frequency 1/(2Δt); fewer
// periods than the options' minimum; a rank-deficient design.
Result<SineFit> FitSineKnownFrequency(SampleView t_s, SampleView u, double frequency_hz,
                                      const SineFitOptions& options = {});

// As above, plus: the guess (when given) must be positive and below Nyquist; errors when
// no spectral peak is found, when Gauss–Newton leaves the ±1.5-bin basin around its start
// (diverged) or does not converge within max_iterations. Without a guess the start is the
// largest peak of the Hann-windowed spectrum (one FFT of the record).
Result<SineFit> FitSineFreeFrequency(SampleView t_s, SampleView u,
                                     std::optional<double> frequency_guess_hz,
                                     const SineFitOptions& options = {});

}  // namespace gyrocal::analysis
