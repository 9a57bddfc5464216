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
#include <memory>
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
  // phasor table (exact sin/cos every kPhasorSegment samples) instead of one call per sample.
  bool uniform = false;

  double duration_s() const { return dt_s * static_cast<double>(n); }  // n intervals
};

TimeAxis MakeTimeAxis(SampleView t);

// Samples between exact re-anchorings of a rotating-phasor recurrence (DirectBin): its
// rounding error grows by ~1 ulp per step, so 64 steps keep cos/sin within ~1e-14.
inline constexpr std::size_t kAnchor = 64;

// Samples between exact sin/cos calls of the sine-fit rows. Within a segment cos/sin of
// ω(τ_a + i·dt) come from the anchor's exact phasor times a per-pass table of exact
// cos/sin(i·ω·dt) (angle addition), not from a recurrence, so the error does not grow
// along the segment: each value is within a few ulps of the direct call, plus the
// rounding of the table argument i·(ω·dt), ≈ ε·ω·256·dt at most, no more than the
// ε·ω·max|τ| rounding of the anchor angle itself. The rows of a segment are independent
// (no loop-carried dependence), so the loop runs at full SIMD throughput.
inline constexpr std::size_t kPhasorSegment = 256;

// τ_i = t_i − t_c, cos ωτ_i and −sin ωτ_i for blocks of rows (the first two columns of
// the sine-fit design).
class PhasorGenerator {
 public:
  PhasorGenerator(const TimeAxis& ax, double omega_rad_s);
  // Rows k0 … k0 + m − 1; k0 must be a multiple of kPhasorSegment.
  void Fill(std::size_t k0, std::size_t m, double* tau, double* cos_out,
            double* minus_sin_out) const;

 private:
  const TimeAxis& ax_;
  double omega_;
  double tau0_ = 0;
  double table_c_[kPhasorSegment] = {}, table_s_[kPhasorSegment] = {};
};

// R factor of the row-stacked matrix [X | y] (N columns, the last the right-hand side)
// by tall-skinny QR: the caller writes up to kRows rows column by column into the
// pending block (col(j)) and folds them into R with Fold. Memory is O(kRows·N) whatever
// the number of rows. The solution is R₁₁⁻¹R₁₂ and the residual norm |R(N−1, N−1)|.
//
// Fold is one Householder QR of [R; block] that exploits the structure: R is upper
// triangular, so reflector j touches only row j of R and block column j (LAPACK's
// dtpqrt, full pentagon). That is the same backward-stable orthogonal reduction as the
// dynamic-size Eigen QR of [R; chunk] it replaces, so the accuracy is that of one
// Householder QR of the whole matrix and R(N−1, N−1) carries the residual with no
// cancellation, which the normal equations (XᵀX) would lose: a noiseless record needs
// R(N−1, N−1) to ~1e-10·‖u‖, i.e. an SSR 1e-20 below Σu². Why blocks and not row-by-row
// Givens: each Givens row needs N square roots and divisions on a loop-carried chain
// through R (tens of cycles per row); a block pays them once per kRows rows and leaves
// only dot products and axpys over contiguous, L1-resident columns (≈ 2N² flops per
// row, SIMD). N is a compile-time constant, so the column loops unroll; reflector j's
// update of column k and the dot product x_{j+1}·y_k that reflector j + 1 needs are one
// sweep (see Fold). Every reduction runs in eight fixed partial sums and there are no
// threads or run-time dispatch, so results are bit-for-bit reproducible.
template <int N>
class BlockQr {
 public:
  static constexpr std::size_t kRows = 512;  // N·kRows doubles: 24 KiB at N = 6, in L1
  static_assert(N >= 2 && N <= 8);
  static_assert(kRows % kPhasorSegment == 0);

  double* col(int j) {
    return std::assume_aligned<64>(block_ + static_cast<std::size_t>(j) * kRows);
  }
  // Folds the first m ≤ kRows rows of the pending block into R (the block is clobbered).
  void Fold(std::size_t m);
  Eigen::MatrixXd R() const { return r_; }
  std::size_t rows() const { return rows_; }

 private:
  Eigen::Matrix<double, N, N> r_ = Eigen::Matrix<double, N, N>::Zero();
  std::size_t rows_ = 0;
  alignas(64) double block_[static_cast<std::size_t>(N) * kRows];
};

namespace detail {

// Fixed-order reductions over m doubles in 8 lanes (independent partial sums the
// compiler maps onto SIMD registers; the order is fixed by the code, so results are
// reproducible). The restrict-qualified pointers never alias (distinct columns).
inline double Lanes(const double* s) {
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

inline double Dot(const double* __restrict a, const double* __restrict b, std::size_t m) {
  double s[8] = {};
  std::size_t i = 0;
  for (; i + 8 <= m; i += 8) {
    for (int q = 0; q < 8; ++q) s[q] += a[i + q] * b[i + q];
  }
  for (; i < m; ++i) s[0] += a[i] * b[i];
  return Lanes(s);
}

// y −= alpha·x, returning z·y of the updated y (z ≠ y; for z = y use AxpyNorm).
inline double AxpyDot(double* __restrict y, double alpha, const double* __restrict x,
                      const double* __restrict z, std::size_t m) {
  double s[8] = {};
  std::size_t i = 0;
  for (; i + 8 <= m; i += 8) {
    for (int q = 0; q < 8; ++q) {
      y[i + q] -= alpha * x[i + q];
      s[q] += z[i + q] * y[i + q];
    }
  }
  for (; i < m; ++i) {
    y[i] -= alpha * x[i];
    s[0] += z[i] * y[i];
  }
  return Lanes(s);
}

// y −= alpha·x, returning ‖y‖² of the updated y.
inline double AxpyNorm(double* __restrict y, double alpha, const double* __restrict x,
                       std::size_t m) {
  double s[8] = {};
  std::size_t i = 0;
  for (; i + 8 <= m; i += 8) {
    for (int q = 0; q < 8; ++q) {
      y[i + q] -= alpha * x[i + q];
      s[q] += y[i + q] * y[i + q];
    }
  }
  for (; i < m; ++i) {
    y[i] -= alpha * x[i];
    s[0] += y[i] * y[i];
  }
  return Lanes(s);
}

}  // namespace detail

template <int N>
void BlockQr<N>::Fold(std::size_t m) {
  if (m == 0) return;
  // dot[k] = x_j·y_k of the current block columns (k > j; dot[j] = ‖x_j‖²). Step j
  // applies reflector j to the columns k > j and, in the same sweep over the rows,
  // sums the dot products step j + 1 needs from the freshly updated columns.
  double dot[N];
  for (int k = 0; k < N; ++k) dot[k] = detail::Dot(col(0), col(k), m);
  for (int j = 0; j < N; ++j) {
    const double sigma = dot[j];
    const double alpha = r_(j, j);
    if (sigma == 0) {  // the reflector is the identity
      for (int k = j + 1; k < N; ++k) dot[k] = detail::Dot(col(j + 1), col(k), m);
      continue;
    }
    const double norm = std::sqrt(alpha * alpha + sigma);
    const double beta = alpha >= 0 ? -norm : norm;  // −sign(α)·‖·‖: α − β has no cancellation
    r_(j, j) = beta;
    if (j == N - 1) break;  // right-hand side: only its norm is needed
    // H = I − τ·v·vᵀ with v = [1 (row j of R); x/(α − β)], τ = (β − α)/β. The tail of v
    // is left unscaled (x_j) and the factor 1/(α − β) goes into w.
    const double inv = 1 / (alpha - beta);
    const double tau = (beta - alpha) / beta;
    const double* x = col(j);
    double* next = col(j + 1);
    for (int k = j + 1; k < N; ++k) {
      const double w = tau * (r_(j, k) + inv * dot[k]);
      r_(j, k) -= w;
      dot[k] = k == j + 1 ? detail::AxpyNorm(next, w * inv, x, m)
                          : detail::AxpyDot(col(k), w * inv, x, next, m);
    }
  }
  rows_ += m;
}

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
