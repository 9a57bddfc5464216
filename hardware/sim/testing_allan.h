// Test-only helpers: a naive overlapping Allan variance (docs/methods.md §1) and the simple
// equivalent-degrees-of-freedom formulas of NIST SP 1065 Table 5, written out here so
// that the noise models are checked independently of gyrocal::analysis.
#pragma once

#include <cstdint>
#include <numeric>
#include <span>
#include <vector>

namespace gyrocal::sim::testing {

// Overlapping Allan variance at τ = m·τ0 of the rate record y (unit of y squared):
// σ² = Σ_{k=0}^{M−2m−1} (X_{k+2m} − 2X_{k+m} + X_k)² / (2m²(M − 2m)), X the running
// sum of y − ȳ (in units of τ0), M = n + 1.
inline double OverlappingAvar(std::span<const double> y, std::int64_t m) {
  const auto n = static_cast<std::int64_t>(y.size());
  const double mean = std::accumulate(y.begin(), y.end(), 0.0) / static_cast<double>(n);
  std::vector<double> x(static_cast<std::size_t>(n + 1), 0.0);
  for (std::int64_t k = 0; k < n; ++k) x[k + 1] = x[k] + (y[k] - mean);
  const std::int64_t terms = n + 1 - 2 * m;
  double sum = 0;
  for (std::int64_t k = 0; k < terms; ++k) {
    const double d = x[k + 2 * m] - 2 * x[k + m] + x[k];
    sum += d * d;
  }
  return sum / (2.0 * static_cast<double>(m) * static_cast<double>(m) * static_cast<double>(terms));
}

// SP 1065 Table 5, N phase points (record length + 1), averaging factor m.
inline double EdfWhiteFm(double n, double m) {
  return (3 * (n - 1) / (2 * m) - 2 * (n - 2) / n) * 4 * m * m / (4 * m * m + 5);
}
inline double EdfFlickerFm(double n, double m) {
  return m == 1 ? 2 * (n - 2) / (2.3 * n - 4.9) : 5 * n * n / (4 * m * (n + 3 * m));
}
inline double EdfRandomWalkFm(double n, double m) {
  return (n - 2) / (m * (n - 3) * (n - 3)) * ((n - 1) * (n - 1) - 3 * m * (n - 1) + 4 * m * m);
}

}  // namespace gyrocal::sim::testing
