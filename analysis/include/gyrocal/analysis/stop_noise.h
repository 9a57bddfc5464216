// The covariance of the stop means of one sensor channel from a noise model of that channel
// (docs/methods.md §9.5): the means of a multi-position test share the channel's slow
// noise (bias instability, rate random walk), so they are correlated in time, and a fit
// that treats them as independent under-states its uncertainties.
//
// The model, per channel, in the channel's unit u (m/s² for an accelerometer, deg/h for a
// gyro) and seconds:
//   white            density N (ARW of a gyro, VRW of an accelerometer), u·√s: two-sided
//                    PSD N², so the mean over T seconds has variance N²/T;
//   bias instability the IEEE 952 coefficient B, u (the Allan floor is 0.6643·B), either
//                    - a first-order Gauss–Markov process with correlation time T_c > 0,
//                      E[b(s)b(t)] = σ²·exp(−|s − t|/T_c) with σ = 1.0760·B, so that its Allan
//                      deviation peaks at 0.6643·B at τ = 1.8926·T_c (the simulated IMU's
//                      instability, docs/simulator.md "Noise processes"), or
//                    - flicker (T_c = 0): like the simulator's flat instability, a sum of
//                      first-order Gauss–Markov processes, two per decade of T_c, each of
//                      variance B²·ln(r)/π, r ≤ √10 the ratio of neighbouring T_c (the
//                      weights that turn a sum of Lorentzians into the 1/f PSD B²/(π f),
//                      one-sided), spanning T_c from τ_lo/(10·1.8926) to 10·τ_hi/1.8926, so
//                      that the Allan deviation is 0.6643·B within 2.5 % over [τ_lo, τ_hi] =
//                      [shortest stop/10, first start to last end]: wander slower than the
//                      test is a constant over it, i.e. part of the bias it measures;
//   rate random walk K, u/√s: the bias wanders as K·W(t − t_0), W a Wiener process and t_0
//                    the start of the earliest stop (the bias estimated is the one at t_0).
// Closed forms of the time averages m_i = (1/T_i)∫ over [a_i, a_i + T_i] (i ≠ j, i earlier,
// gap g = a_j − a_i − T_i ≥ 0; a_i measured from t_0):
//   white   C_ii = N²/T_i, C_ij = 0
//   GM      C_ii = σ²·2(x − 1 + e^(−x))/x², x = T_i/T_c;
//           C_ij = σ²·T_c²/(T_i·T_j)·(1 − e^(−T_i/T_c))·(1 − e^(−T_j/T_c))·e^(−g/T_c)
//   RW      C_ii = K²·(a_i + T_i/3), C_ij = K²·(a_i + T_i/2)   (the double integral of min(s,t))
// and the terms add (independent processes).
//
// Pure; thread-safe.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

// σ of a first-order Gauss–Markov instability per unit of B: the IEEE 952 floor 0.66428·B
// over the Gauss–Markov Allan peak 0.61736·σ (the simulator's constant, imu_model.h).
inline constexpr double kGaussMarkovSigmaPerBiasInstability = 0.6642824702679601 / 0.61736;
// τ at which a Gauss–Markov Allan deviation peaks, per correlation time.
inline constexpr double kGaussMarkovPeakTauPerTauC = 1.8926;

// The noise of one channel (units in the file comment). Every term 0: no model.
struct StopNoiseModel {
  double white = 0;               // N, u·√s
  double bias_instability = 0;    // B, u
  double correlation_time_s = 0;  // T_c of a Gauss–Markov B, s; 0: flicker
  double rate_random_walk = 0;    // K, u/√s
  // Where the model came from, for the result (e.g. "DUT model imu-t"); free text.
  std::string source;

  bool given() const { return white > 0 || bias_instability > 0 || rate_random_walk > 0; }
  // INVALID_ARGUMENT unless every term is finite and >= 0.
  Status Validate() const;
};

// The averaging interval of one stop: its first averaged sample's time (any fixed origin,
// s) and its length (samples × sample period, s).
struct StopInterval {
  double start_s = 0;
  double duration_s = 0;
};

// One flicker component (the mixture of the file comment).
struct FlickerComponent {
  double sigma = 0;    // u
  double tau_c_s = 0;  // s
};
// The Gauss–Markov mixture that stands for a flicker instability B flat over [tau_lo_s,
// tau_hi_s] (0 < tau_lo_s < tau_hi_s).
std::vector<FlickerComponent> FlickerMixture(double bias_instability, double tau_lo_s,
                                             double tau_hi_s);

// The covariance of the stop means (stops × stops, row-major, u²), stops in any order.
// INVALID_ARGUMENT for an invalid model, a non-finite start, a duration <= 0 or two stops
// whose intervals overlap.
Result<std::vector<double>> StopMeanCovariance(const StopNoiseModel& model,
                                               const std::vector<StopInterval>& stops);

}  // namespace gyrocal::analysis
