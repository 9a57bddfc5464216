// Overlapping Allan deviation of a static rate record, with confidence intervals and the
// IEEE Std 952 noise terms. Definitions: docs/methods.md §1–§4.
//
//   Phase: X_0 = 0, X_{k+1} = X_k + (y_k − ȳ)·τ0, k = 0..N−1 (M = N + 1 points),
//          formed with compensated (Neumaier) summation.
//   σ²(τ) = Σ_{k=0}^{M−2m−1} (X_{k+2m} − 2X_{k+m} + X_k)² / (2 τ² (M − 2m)), τ = m·τ0,
//          1 <= m <= ⌊(M−1)/2⌋.
//
// Usage:
//   AllanOptions opt;  opt.sample_rate_hz = 100;  opt.executor = &pool;
//   GYROCAL_ASSIGN_OR_RETURN(AllanResult r, AnalyzeAllan(samples, opt));
//
// Pure (no I/O, threads only through options.executor). Thread-safe for distinct calls.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gyrocal/analysis/noise_fit.h"
#include "gyrocal/analysis/taus.h"
#include "gyrocal/analysis/units.h"
#include "gyrocal/common/executor.h"
#include "gyrocal/common/sample_view.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

// The phase points of a rate record: X_k in units of (rate unit)·sample, i.e. the sum of
// mean-removed samples (multiply by τ0 for rate unit·s), k = 0..N.
//
// The points are not stored: an array of N doubles would be fresh memory as large as the
// record, and on the project's VMs first touching it costs more than the whole analysis.
// The record keeps a view of the samples and exact anchors X_{256c} (compensated sums);
// the kernels rebuild windows of X as they go (docs/methods.md, "Computing many taus").
//
// Lifetime: the samples viewed by `rates` must outlive the record. Move-only.
// Thread-safety: const methods may be called concurrently.
class PhaseRecord {
 public:
  static constexpr std::size_t kAnchorStride = 256;

  // One pass over `rates`, split over the executor. Errors: INVALID_ARGUMENT for fewer
  // than 2 samples or a non-finite sample (the message names its index).
  static Result<PhaseRecord> FromRates(SampleView rates, Executor* executor = nullptr);

  std::size_t n_samples() const { return rates_.size(); }
  std::size_t n_points() const { return rates_.size() + 1; }
  // Mean ȳ of the rate samples, rate unit.
  double mean() const { return reference_ + delta_; }
  // X_k for 0 <= k <= N.
  double PhaseAt(std::size_t k) const;
  // out[i] = X_{k0+i}; requires k0 + out.size() <= N + 1.
  void PhaseRange(std::size_t k0, std::span<double> out) const;

  // For the kernels: d_i = (y_i − reference) − delta, anchors()[c] = X_{256c}.
  SampleView rates() const { return rates_; }
  double reference() const { return reference_; }
  double delta() const { return delta_; }
  std::span<const double> anchors() const { return anchors_; }

 private:
  SampleView rates_;
  double reference_ = 0;
  double delta_ = 0;
  std::vector<double> anchors_;
};

struct AllanOptions {
  // Sample rate of the record, Hz. Required, > 0 and finite.
  double sample_rate_hz = 0;
  // Which averaging times (see taus.h). Default: octave.
  TauSpec taus;
  // Unit of the input samples; the deviations are reported in the same unit and the
  // noise terms in customary units (deg, deg/√h, deg/h, deg/h/√h, deg/h²).
  RateUnit unit = RateUnit::kDegPerSec;
  // Two-sided confidence level of adev_lo/adev_hi; default ±1σ (erf(1/√2)).
  double confidence = 0.682689492137086;
  // Also compute the modified Allan deviation (MDEV) at the same taus.
  bool modified = false;
  // Also compute the overlapping Hadamard deviation (OHDEV) at the same taus.
  bool hadamard = false;
  // Fit the IEEE 952 noise terms.
  bool fit_noise = true;
  NoiseFitOptions noise_fit;
  // Where the work runs; not owned; inline when null.
  Executor* executor = nullptr;

  Status Validate() const;
};

struct AllanPoint {
  std::int64_t m = 0;        // averaging factor, τ = m / sample_rate_hz
  double tau_s = 0;          // averaging time actually used, s
  std::int64_t n_terms = 0;  // number of second differences, M − 2m
  double adev = 0;           // overlapping Allan deviation, input rate unit
  double adev_lo = 0;        // confidence interval bounds, input rate unit
  double adev_hi = 0;
  double edf = 0;                     // Greenhall–Riley equivalent degrees of freedom
  int noise_alpha = 0;                // power-law exponent used for the EDF (edf.h)
  bool noise_alpha_measured = false;  // false: inherited from the nearest measured τ
  std::optional<double> mdev;         // modified Allan deviation, when requested
  std::optional<double> hdev;         // overlapping Hadamard deviation, when requested and defined
};

// One IEEE 952 noise term in customary units.
struct NoiseTermReport {
  NoiseTerm term = NoiseTerm::kQuantization;
  bool resolved = false;
  double value = 0;        // customary unit; meaningful only when resolved
  double uncertainty = 0;  // standard uncertainty, customary unit; when resolved
  double upper_limit = 0;  // when not resolved: rough upper limit, customary unit
  // The fitted coefficient and its standard uncertainty (customary unit) whether resolved
  // or not, possibly compatible with zero (0 on the bound): what the allan_variance job
  // reports as its metrics (docs/methods.md §4, "What is reported"). NaN when the fit did
  // not run or does not determine every enabled term.
  double estimate = 0;
  double estimate_uncertainty = 0;
  // Degrees of freedom of the uncertainty: the fit's points − free parameters when it was
  // scaled by the reduced χ² (a residual-based estimate), infinite when it is the noise
  // model's own covariance.
  double dof = 0;
  std::string unit;  // "deg", "deg/sqrt(h)", "deg/h", "deg/h/sqrt(h)", "deg/h^2"
  // What the number is: continuous-time density vs coefficient vs per-sample sigma.
  std::string meaning;
  // Measured τ range where the term dominates the fitted curve; NaN when nowhere.
  double dominant_tau_min_s = 0;
  double dominant_tau_max_s = 0;
  // For N and K: the discrete per-sample standard deviation at this sample rate, in the
  // input rate unit (N·√f for white noise, K/√f for the rate random walk step);
  // NaN for other terms or when not resolved.
  double per_sample_sigma = 0;
};

struct AllanResult {
  AllanOptions effective_options;  // executor cleared
  std::int64_t n_samples = 0;
  double sample_rate_hz = 0;
  double mean = 0;                     // mean rate, input unit
  std::vector<AllanPoint> points;      // ascending τ
  std::vector<NoiseTermReport> noise;  // five terms in NoiseTerm order (empty if not fitted)
  NoiseFitSummary noise_fit;           // raw fit summary (native units)
  std::vector<std::string> warnings;   // e.g. explicit τ rounded, term not resolved
};

Result<AllanResult> AnalyzeAllan(SampleView rates, const AllanOptions& options);
Result<AllanResult> AnalyzeAllan(const PhaseRecord& phase, const AllanOptions& options);

// Lower level, with M = N + 1 phase points: Σ_k (X_{k+2m} − 2X_{k+m} + X_k)² for every m
// (ascending, unique, each 1 <= m <= (M−1)/2), in phase units². Large m share memory
// passes (docs/methods.md). RESOURCE_EXHAUSTED when the working windows (about 1 MB per
// thread) cannot be mapped.
Result<std::vector<double>> OverlappingAllanSums(const PhaseRecord& phase,
                                                 std::span<const std::int64_t> m,
                                                 Executor* executor = nullptr);
// Σ_k (X_{k+3m} − 3X_{k+2m} + 3X_{k+m} − X_k)², 1 <= m <= (M−1)/3.
Result<std::vector<double>> OverlappingHadamardSums(const PhaseRecord& phase,
                                                    std::span<const std::int64_t> m,
                                                    Executor* executor = nullptr);
// Σ_j (Σ_{i=j}^{j+m−1} (X_{i+2m} − 2X_{i+m} + X_i))², j = 0..M−3m, 1 <= m <= M/3.
Result<std::vector<double>> ModifiedAllanSums(const PhaseRecord& phase,
                                              std::span<const std::int64_t> m,
                                              Executor* executor = nullptr);

}  // namespace gyrocal::analysis
