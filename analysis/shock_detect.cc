// Pulse detection for AnalyzeShock (shock.cc): candidates from the reference angle.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "gyrocal/analysis/differentiate.h"
#include "shock_detect.h"

namespace gyrocal::analysis::shock_internal {
namespace {

constexpr double kMadToSigma = 1.482602218505602;  // σ of a normal per unit of MAD
// Samples beyond this many first-pass σ are excluded from the second MAD pass, so that
// pulses covering a sizeable part of the record do not inflate the noise floor.
constexpr double kNoiseClipSigma = 5;
// Detection low-pass: f_det = 3/min_width (the −6 dB point of a half-sine's spectrum lies
// near 0.6/T, so 3/T keeps the pulse shape while cutting the noise as f_det^2.5).
constexpr double kDetectionCutoffFactor = 3;
constexpr double kMaxDetectionCutoffFraction = 0.125;  // f_det ≤ f_s/8
// Above half its peak a half-sine spans 2/3 of its base T.
constexpr double kHalfLevelSpan = 2.0 / 3.0;
// Filtered edge artefacts reach the record's last 2/f_det (the detection filter's
// settling); a candidate whose base reaches into them is not a whole pulse.
constexpr double kEdgeGuardCutoffPeriods = 2;

double Median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double RobustSigma(const std::vector<double>& acc) {
  std::vector<double> a(acc.size());
  for (std::size_t i = 0; i < acc.size(); ++i) a[i] = std::abs(acc[i]);
  const double s0 = kMadToSigma * Median(a);
  if (!(s0 > 0)) return s0;
  std::vector<double> quiet;
  quiet.reserve(a.size());
  for (double v : a) {
    if (v <= kNoiseClipSigma * s0) quiet.push_back(v);
  }
  // The clipped set loses the normal's tails beyond 5σ (6e-7 of it): negligible.
  return quiet.empty() ? s0 : kMadToSigma * Median(std::move(quiet));
}

}  // namespace

Result<Detection> DetectPulses(std::span<const double> angle_deg, double t0, double dt,
                               double min_width_s, double threshold_sigma,
                               double threshold_fraction) {
  const double fs = 1 / dt;
  Detection det;
  det.cutoff_hz = std::min(kDetectionCutoffFactor / min_width_s, kMaxDetectionCutoffFraction * fs);
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> rate, Differentiate(angle_deg, dt, 1));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> rate_f, ZeroPhaseLowPass(rate, fs, det.cutoff_hz));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> acc, Differentiate(rate_f, dt, 1));
  const std::size_t n = acc.size();
  double amax = 0;
  for (double v : acc) amax = std::max(amax, std::abs(v));
  det.noise_floor_dps2 = RobustSigma(acc);
  det.threshold_dps2 = std::max(threshold_sigma * det.noise_floor_dps2, threshold_fraction * amax);
  if (!(amax > 0) || !(det.threshold_dps2 > 0)) return det;

  const auto guard =
      static_cast<std::size_t>(std::ceil(kEdgeGuardCutoffPeriods * fs / det.cutoff_hz));
  std::size_t i = 0;
  while (i < n) {
    if (std::abs(acc[i]) <= det.threshold_dps2) {
      ++i;
      continue;
    }
    const int sign = acc[i] > 0 ? 1 : -1;
    std::size_t j = i, ipk = i;
    while (j < n && sign * acc[j] > det.threshold_dps2) {
      if (sign * acc[j] > sign * acc[ipk]) ipk = j;
      ++j;
    }
    // Half-level crossings around the run's extremum give the coarse width.
    const double half = 0.5 * sign * acc[ipk];
    std::size_t lo = ipk, hi = ipk + 1;
    while (lo > 0 && sign * acc[lo - 1] >= half) --lo;
    while (hi < n && sign * acc[hi] >= half) ++hi;
    Candidate c;
    c.sign = sign;
    c.width_s = static_cast<double>(hi - lo) * dt / kHalfLevelSpan;
    c.centre_s = t0 + 0.5 * static_cast<double>(lo + hi - 1) * dt;
    const double base_lo = c.centre_s - 0.5 * c.width_s, base_hi = c.centre_s + 0.5 * c.width_s;
    const double first = t0 + static_cast<double>(guard) * dt;
    const double last = t0 + static_cast<double>(n - 1 - std::min(n - 1, guard)) * dt;
    if (base_lo < first || base_hi > last) {
      det.rejected.push_back(
          fmt::format("the pulse at t = {:.6g} s is cut by the record {} (filter edge)", c.centre_s,
                      base_lo < first ? "start" : "end"));
    } else if (!det.candidates.empty() && det.candidates.back().sign == sign &&
               c.centre_s - det.candidates.back().centre_s <
                   0.5 * (c.width_s + det.candidates.back().width_s)) {
      // The same pulse, split by a noise dip below the threshold: keep the larger part.
      Candidate& prev = det.candidates.back();
      if (c.width_s > prev.width_s) prev = c;
    } else {
      det.candidates.push_back(c);
    }
    i = std::max(j, hi);
  }
  return det;
}

}  // namespace gyrocal::analysis::shock_internal
