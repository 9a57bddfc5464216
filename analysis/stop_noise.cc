// Covariance of stop means from a channel's noise model (contract in stop_noise.h; method in
// docs/methods.md §9.5).
#include "gyrocal/analysis/stop_noise.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace gyrocal::analysis {

namespace {

constexpr double kPi = 3.14159265358979323846;
// As the simulator's flat instability (hardware/sim/bias_instability.h), two components per
// decade of correlation time. The simulator fits the weights by least squares and reaches
// a factor 3 beyond the flat band; equal weights need a factor 10 for the same edges
// (the Allan floor within 2.5 % of 0.6643·B over the band, 0.2 % in its middle).
constexpr double kComponentsPerDecade = 2.0;
constexpr double kBandExtension = 10.0;
// The flat band's lower end per shortest stop: components much faster than a stop average
// out in it like white noise, so where the band starts below the stop hardly matters.
constexpr double kFlickerLowPerShortestStop = 0.1;

// 2(x − 1 + e^(−x))/x²: the variance of a T-second mean of a unit Gauss–Markov process,
// x = T/T_c. Below x = 1e-2 its series 1 − x/3 + x²/12 − x³/60 + x⁴/360 (error < 1e-14)
// avoids the cancellation of x − 1 + e^(−x).
double GaussMarkovMeanVariance(double x) {
  if (x < 1e-2) return 1 - x / 3 + x * x / 12 - x * x * x / 60 + x * x * x * x / 360;
  return 2 * (x + std::expm1(-x)) / (x * x);
}

// Adds the Gauss–Markov (σ, T_c) covariance of the stop means to c (n × n row-major).
void AddGaussMarkov(double sigma, double tau_c, const std::vector<StopInterval>& s,
                    const std::vector<std::size_t>& order, std::vector<double>& c) {
  const std::size_t n = s.size();
  const double v = sigma * sigma;
  for (std::size_t i = 0; i < n; ++i) {
    c[i * n + i] += v * GaussMarkovMeanVariance(s[i].duration_s / tau_c);
  }
  for (std::size_t p = 0; p < n; ++p) {
    const StopInterval& e = s[order[p]];  // earlier
    const double fe = -std::expm1(-e.duration_s / tau_c) * tau_c / e.duration_s;
    for (std::size_t q = p + 1; q < n; ++q) {
      const StopInterval& l = s[order[q]];  // later
      const double gap = l.start_s - (e.start_s + e.duration_s);
      const double fl = -std::expm1(-l.duration_s / tau_c) * tau_c / l.duration_s;
      const double cov = v * fe * fl * std::exp(-gap / tau_c);
      c[order[p] * n + order[q]] += cov;
      c[order[q] * n + order[p]] += cov;
    }
  }
}

}  // namespace

Status StopNoiseModel::Validate() const {
  for (const auto& [v, name] : {std::pair{white, "white"},
                                {bias_instability, "bias_instability"},
                                {correlation_time_s, "correlation_time_s"},
                                {rate_random_walk, "rate_random_walk"}}) {
    if (!std::isfinite(v) || v < 0) {
      return InvalidArgumentError(fmt::format("noise model: {} must be finite and >= 0", name));
    }
  }
  return Status();
}

std::vector<FlickerComponent> FlickerMixture(double b, double tau_lo_s, double tau_hi_s) {
  const double tc_lo = tau_lo_s / (kBandExtension * kGaussMarkovPeakTauPerTauC);
  const double tc_hi = tau_hi_s * kBandExtension / kGaussMarkovPeakTauPerTauC;
  const int n = std::max(
      2, static_cast<int>(std::ceil(std::log10(tc_hi / tc_lo) * kComponentsPerDecade)) + 1);
  // The actual ratio of neighbouring correlation times, r ≤ √10, sets each weight.
  const double log_r = std::log(tc_hi / tc_lo) / (n - 1);
  const double sigma = b * std::sqrt(log_r / kPi);
  std::vector<FlickerComponent> out;
  for (int i = 0; i < n; ++i) out.push_back({sigma, tc_lo * std::exp(log_r * i)});
  return out;
}

Result<std::vector<double>> StopMeanCovariance(const StopNoiseModel& m,
                                               const std::vector<StopInterval>& s) {
  GYROCAL_RETURN_IF_ERROR(m.Validate());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s[i].start_s) || !std::isfinite(s[i].duration_s) || !(s[i].duration_s > 0)) {
      return InvalidArgumentError(
          fmt::format("stop {}: start {} s and duration {} s must be finite, the duration > 0",
                      i + 1, s[i].start_s, s[i].duration_s));
    }
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return s[a].start_s < s[b].start_s; });
  for (std::size_t p = 1; p < n; ++p) {
    const StopInterval& e = s[order[p - 1]];
    if (s[order[p]].start_s < e.start_s + e.duration_s) {
      return InvalidArgumentError(
          fmt::format("stops {} and {} overlap in time", order[p - 1] + 1, order[p] + 1));
    }
  }
  std::vector<double> c(n * n, 0.0);
  if (n == 0) return c;
  const double t0 = s[order.front()].start_s;
  double end = t0, shortest = s[0].duration_s;
  for (const StopInterval& x : s) {
    end = std::max(end, x.start_s + x.duration_s);
    shortest = std::min(shortest, x.duration_s);
  }
  if (m.white > 0) {
    for (std::size_t i = 0; i < n; ++i) c[i * n + i] += m.white * m.white / s[i].duration_s;
  }
  if (m.bias_instability > 0) {
    if (m.correlation_time_s > 0) {
      AddGaussMarkov(kGaussMarkovSigmaPerBiasInstability * m.bias_instability, m.correlation_time_s,
                     s, order, c);
    } else {
      const double lo = kFlickerLowPerShortestStop * shortest;
      const double hi = std::max(end - t0, lo * 10);  // one stop: a decade above its tenth
      for (const FlickerComponent& f : FlickerMixture(m.bias_instability, lo, hi)) {
        AddGaussMarkov(f.sigma, f.tau_c_s, s, order, c);
      }
    }
  }
  if (m.rate_random_walk > 0) {
    const double k2 = m.rate_random_walk * m.rate_random_walk;
    for (std::size_t p = 0; p < n; ++p) {
      const StopInterval& e = s[order[p]];
      const double a = e.start_s - t0;
      c[order[p] * n + order[p]] += k2 * (a + e.duration_s / 3);
      for (std::size_t q = p + 1; q < n; ++q) {
        const double cov = k2 * (a + e.duration_s / 2);
        c[order[p] * n + order[q]] += cov;
        c[order[q] * n + order[p]] += cov;
      }
    }
  }
  return c;
}

}  // namespace gyrocal::analysis
