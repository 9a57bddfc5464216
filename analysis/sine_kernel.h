// Internal building blocks of the sine fits (not installed, not public): the time axis,
// fast cos/sin of ω(t_i − t_c) over a record, a tall-skinny QR accumulator, and the
// Hann-windowed DFT bins of the interpolated-DFT frequency start.
//
// Pure; thread-compatible (each object used by one thread).
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <vector>

#include "gyrocal/common/sample_view.h"

namespace gyrocal::analysis::sine_internal {

// The record's time axis. Built by MakeTimeAxis from a validated (finite, strictly
// increasing, ≥ 2 samples) t column.
struct TimeAxis {
  SampleView t;
  std::size_t n = 0;
  double t_first_s = 0;
  double t_last_s = 0;
  double t_centre_s = 0;   // t_c = mean of t: the constant and τ columns are then orthogonal
  double dt_s = 0;         // mean sample interval (t_last − t_first)/(n − 1)
  double half_span_s = 0;  // max |t_i − t_c|
  // t_i = t_first + i·dt_s to within a few ulps of max |t|: cos/sin may then come from a
  // rotating phasor (exact sin/cos every kAnchor samples) instead of one call per sample.
  bool uniform = false;

  double duration_s() const { return dt_s * static_cast<double>(n); }  // n intervals
};

TimeAxis MakeTimeAxis(SampleView t);

// Samples between exact re-anchorings of the phasor recurrence: its rounding error grows
// by ~1 ulp per step, so 64 steps keep cos/sin within ~1e-14 of the direct calls.
inline constexpr std::size_t kAnchor = 64;

// Calls fn(i, τ_i, c, s) for i in [0, n) with τ_i = t_i − t_c, c = cos ωτ_i, s = sin ωτ_i.
template <typename Fn>
void ForEachPhasor(const TimeAxis& ax, double omega_rad_s, Fn&& fn) {
  if (ax.uniform) {
    const double step = omega_rad_s * ax.dt_s;
    const double cr = std::cos(step), sr = std::sin(step);
    const double tau0 = ax.t_first_s - ax.t_centre_s;
    for (std::size_t k0 = 0; k0 < ax.n; k0 += kAnchor) {
      const double angle = omega_rad_s * (tau0 + static_cast<double>(k0) * ax.dt_s);
      double c = std::cos(angle), s = std::sin(angle);
      const std::size_t k1 = std::min(ax.n, k0 + kAnchor);
      for (std::size_t k = k0; k < k1; ++k) {
        fn(k, tau0 + static_cast<double>(k) * ax.dt_s, c, s);
        const double cn = c * cr - s * sr;
        s = s * cr + c * sr;
        c = cn;
      }
    }
  } else {
    for (std::size_t k = 0; k < ax.n; ++k) {
      const double tau = ax.t[k] - ax.t_centre_s;
      fn(k, tau, std::cos(omega_rad_s * tau), std::sin(omega_rad_s * tau));
    }
  }
}

// R factor of the row-stacked matrix [X | y] by tall-skinny QR: rows are buffered in
// chunks and each chunk is folded into R by a Householder QR of [R; chunk]. Memory is
// O(chunk·cols) whatever the number of rows; accuracy is that of one Householder QR of
// the whole matrix. The last column is the right-hand side, so the solution is
// R₁₁⁻¹R₁₂ and the residual norm |R(p, p)| (p = cols − 1), with no cancellation.
class QrAccumulator {
 public:
  explicit QrAccumulator(int cols);

  // Row of `cols` values; the pointer must stay valid only for the call.
  void AddRow(const double* row) {
    for (int j = 0; j < cols_; ++j) buf_(cols_ + fill_, j) = row[j];
    if (++fill_ == kChunk) Flush();
  }
  // Folds the pending rows; R() is then the R of all rows so far.
  void Flush();
  Eigen::MatrixXd R() const { return buf_.topRows(cols_).triangularView<Eigen::Upper>(); }
  std::size_t rows() const { return rows_; }

 private:
  static constexpr int kChunk = 1024;
  int cols_;
  int fill_ = 0;
  std::size_t rows_ = 0;
  Eigen::MatrixXd buf_;  // top cols_ rows: R so far; below: pending rows
  Eigen::HouseholderQR<Eigen::MatrixXd> qr_;
};

// Least-squares solution of an accumulated [X·diag(scale) | y] (column j was multiplied
// by scale_j to make it O(1)): β of the unscaled X, (XᵀX)⁻¹ of β, and the residual sum of
// squares.
struct LinearSolution {
  Eigen::VectorXd beta;
  Eigen::MatrixXd xtx_inverse;
  double ssr = 0;
  bool full_rank = true;  // false: a pivot below 1e-12 of the largest (collinear columns)
};
LinearSolution Solve(const Eigen::MatrixXd& r_augmented, const Eigen::VectorXd& scale);

// Hann-windowed DFT H(k), k = k_lo … k_hi, of x (sample index n = 0 … N−1, mean removed by
// the caller): H(k) = ½X(k) − ¼X(k−1) − ¼X(k+1) from plain bins evaluated directly.
std::vector<std::complex<double>> HannBins(SampleView x, double mean, long k_lo, long k_hi);

// Peak bin of the Hann-windowed spectrum within [k_min, k_max] (N-sample bin units,
// clamped to 1 ≤ k < N/2) from an FFT of the largest power-of-two prefix (≥ N/2; fast for
// Eigen's FFT), mapped back to the N-sample bin scale.
double CoarsePeakBin(SampleView x, double mean, double k_min, double k_max);

// Interpolated DFT (Hann, 2-point): the fractional bin k + δ of the peak of |H| within
// bins [k_lo, k_hi]; nullopt-like NaN when the largest bin lies on the edge.
double InterpolatedPeakBin(const std::vector<std::complex<double>>& h, long k_lo);

}  // namespace gyrocal::analysis::sine_internal
