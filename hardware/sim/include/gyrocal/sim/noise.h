// Elementary seeded noise generators and the angle quantizer of the simulated lab.
//
// Each generator is unit-agnostic: its output has the unit of its sigma (deg/s for a rate
// error, mV for an output, ...). w_k below are independent N(0, 1) draws from a
// gyrocal::sim::Rng seeded with the constructor's `seed` (random.h), consumed in sample
// order, so a seed fixes the sequence bit for bit however the samples are requested
// (Next() one by one or Fill() in blocks of any size).
//
// Preconditions (CHECKed, they are programming errors): sigmas >= 0 and finite, times > 0.
// User-supplied parameters are validated one level up (GyroErrorParams::Validate()).
//
// Thread-safety: values with mutable state; one object per thread.
// All arithmetic lives in the .cc files, which are compiled without FMA contraction
// (CMakeLists.txt), so a sequence does not depend on the caller's compiler flags or CPU.
// Longer-correlated generators: flicker_noise.h (Kasdin 1/f), bias_instability.h
// (a flat-Allan sum of Gauss–Markov processes).
#pragma once

#include <cstdint>
#include <span>

#include "gyrocal/sim/random.h"

namespace gyrocal::sim {

// x_k = sigma·w_k. Allan variance sigma²/m at τ = m·τ0; as a rate record with period τ0
// it is angle random walk N = sigma·sqrt(τ0) (IEEE 952: σ²(τ) = N²/τ).
class WhiteNoise {
 public:
  WhiteNoise(double sigma, std::uint64_t seed);
  double Next();
  void Fill(std::span<double> out);
  double sigma() const { return sigma_; }

 private:
  double sigma_;
  Rng rng_;
};

// b_0 = initial_value, b_{k+1} = b_k + step_sigma·w_k; Next() returns b_k, then advances.
// As a rate record with period τ0 it is rate random walk K = step_sigma/sqrt(τ0)
// (IEEE 952: σ²(τ) = K²τ/3 for τ ≫ τ0; exactly step_sigma²·(2m² + 1)/(6m) at τ = m·τ0).
class RandomWalk {
 public:
  RandomWalk(double step_sigma, std::uint64_t seed, double initial_value = 0);
  double Next();
  void Fill(std::span<double> out);
  double value() const { return value_; }  // b_k that the next Next() returns
  double step_sigma() const { return step_sigma_; }

 private:
  double step_sigma_;
  double value_;
  Rng rng_;
};

// First-order Gauss–Markov, exact discretization of dx/dt = −x/τc + white noise:
//   φ = exp(−dt/τc), x_0 = sigma·w_0 (stationary start),
//   x_k = φ·x_{k−1} + sigma·sqrt(1 − φ²)·w_k;  Next() returns x_0, x_1, ...
// Stationary: variance sigma², autocovariance sigma²·φ^|k|, one-sided PSD
// 4·sigma²·τc / (1 + (2πf·τc)²) for f ≪ 1/dt. Allan variance: GaussMarkovAllanVariance
// (continuous) and SampledGaussMarkovAllanVariance (this sequence).
class GaussMarkov {
 public:
  GaussMarkov(double sigma, double tau_c_s, double dt_s, std::uint64_t seed);
  double Next();
  void Fill(std::span<double> out);
  double sigma() const { return sigma_; }
  double tau_c_s() const { return tau_c_s_; }
  double phi() const { return phi_; }

 private:
  double sigma_;
  double tau_c_s_;
  double phi_;
  double drive_sigma_;  // sigma·sqrt(1 − φ²)
  Rng rng_;
  double x_ = 0;
};

// Allan variance of a continuous-time Gauss–Markov process of stationary standard
// deviation `sigma` and correlation time Tc at averaging time τ (IEEE 952 Annex C with
// (qc·Tc)² = 2·sigma²·Tc; derivation in noise.cc):
//   σ²(τ) = (2·sigma²·Tc/τ)·[1 − (Tc/(2τ))·(3 − 4e^(−τ/Tc) + e^(−2τ/Tc))].
// Limits: 2·sigma²·τ/(3·Tc) for τ ≪ Tc; 2·sigma²·Tc/τ for τ ≫ Tc; maximum
// 0.38114·sigma² (ADEV 0.61736·sigma) at τ = 1.8926·Tc. Relative error < 1e-12 for all
// τ > 0: a series replaces the closed form for τ < 0.1·Tc, where the latter cancels.
double GaussMarkovAllanVariance(double sigma, double tau_c_s, double tau_s);

// Exact Allan variance at τ = m·dt of the sampled sequence of GaussMarkov(sigma, Tc, dt),
// i.e. of averages of m samples (not integrals): with a_k = (2m − 3k)/m² for 1 ≤ k ≤ m and
// a_k = −(2m − k)/m² for m < k < 2m (the autocorrelation of the Allan difference filter),
//   σ²(m) = Σ_{k=1}^{2m−1} a_k·(R_k − R_0) = sigma²·Σ a_k·expm1(−k·dt/Tc).
// The two differ (averaging samples is not integrating) and agree as m → ∞; at m = 1 this
// is sigma²·(1 − φ). Cost O(m), without cancellation (each term is small). m >= 1.
double SampledGaussMarkovAllanVariance(double sigma, double tau_c_s, double dt_s, std::int64_t m);

// Increment quantizer with residual carry-over (pulse output of an RLG/FOG; docs/simulator.md
// "Noise processes"). Quantum Q > 0 in the unit of the increments:
//   q_k = Q·round((Δθ_k + r_{k−1})/Q),  r_k = Δθ_k + r_{k−1} − q_k,  r_{−1} = initial_residual,
// round = half away from zero (std::round). Σq − ΣΔθ = r_{−1} − r_k and |r_k| <= Q/2, so
// the output angle never drifts from the true angle by more than Q/2 (plus |r_{−1}|).
// With an input that dithers the residual (increment noise per sample ≳ Q), the angle error is
// white and uniform, variance Q²/12, and the rate record y_k = q_k/τ0 shows IEEE 952
// quantization noise σ(τ) = √3·Q_ieee/τ with Q_ieee = Q/√12, i.e. σ(τ) = Q/(2τ).
class AngleQuantizer {
 public:
  explicit AngleQuantizer(double quantum, double initial_residual = 0);
  double Quantize(double increment);
  // Replaces each increment of `increments` by its quantized value, in order.
  void QuantizeInPlace(std::span<double> increments);
  double residual() const { return residual_; }
  double quantum() const { return quantum_; }
  // IEEE 952 quantization coefficient Q_ieee = quantum/√12 (angle unit).
  double IeeeQuantizationCoefficient() const;

 private:
  double quantum_;
  double residual_;
};

}  // namespace gyrocal::sim
