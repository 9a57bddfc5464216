#include "sine_kernel.h"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cstdint>
#include <limits>

namespace gyrocal::analysis::sine_internal {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kEps = std::numeric_limits<double>::epsilon();

// t_i may differ from t_first + i·dt by the rounding of its own computation (i/fs,
// printed and parsed back): a few ulps of max |t|. 16 ulps still moves ω·t by < 1e-9 rad
// for 10^5 cycles, far below the 1e-5° the fits are tested to.
constexpr double kUniformUlps = 16;

}  // namespace

TimeAxis MakeTimeAxis(SampleView t) {
  TimeAxis ax;
  ax.t = t;
  ax.n = t.size();
  ax.t_first_s = t[0];
  ax.t_last_s = t[ax.n - 1];
  ax.dt_s = (ax.t_last_s - ax.t_first_s) / static_cast<double>(ax.n - 1);
  const double tol = kUniformUlps * kEps * std::max(std::abs(ax.t_first_s), std::abs(ax.t_last_s));
  // One typed pass: the mean as t_first + mean(t_i − t_first) (the differences are small
  // and exact-ish; four fixed partial sums) and the uniform-grid test.
  double sum[4] = {};
  bool uniform = true;
  t.Visit([&](const auto* base, std::ptrdiff_t stride) {
    const double t0 = ax.t_first_s, dt = ax.dt_s;
    double fi = 0;  // i as a double (exact below 2^53; cheaper than converting i)
    for (std::size_t i = 0; i < ax.n; ++i, fi += 1) {
      const double ti = static_cast<double>(base[static_cast<std::ptrdiff_t>(i) * stride]);
      sum[i % 4] += ti - t0;
      uniform &= std::abs(ti - (t0 + fi * dt)) <= tol;
    }
  });
  ax.t_centre_s =
      ax.t_first_s + ((sum[0] + sum[1]) + (sum[2] + sum[3])) / static_cast<double>(ax.n);
  ax.half_span_s = std::max(ax.t_last_s - ax.t_centre_s, ax.t_centre_s - ax.t_first_s);
  ax.uniform = uniform;
  return ax;
}

PhasorGenerator::PhasorGenerator(const TimeAxis& ax, double omega_rad_s)
    : ax_(ax), omega_(omega_rad_s), tau0_(ax.t_first_s - ax.t_centre_s) {
  if (!ax.uniform) return;
  const double step = omega_rad_s * ax.dt_s;
  for (std::size_t i = 0; i < kPhasorSegment; ++i) {
    table_c_[i] = std::cos(static_cast<double>(i) * step);
    table_s_[i] = std::sin(static_cast<double>(i) * step);
  }
}

namespace {

// One segment of PhasorGenerator::Fill; restrict-qualified so that the loop vectorizes.
void FillSegment(std::size_t len, double tau0, double fka, double dt, double ca, double sa,
                 const double* __restrict table_c, const double* __restrict table_s,
                 double* __restrict t, double* __restrict c, double* __restrict ms) {
  for (std::size_t i = 0; i < len; ++i) {
    // ka + i = fka + i exactly (integers below 2^53).
    t[i] = tau0 + (fka + static_cast<double>(static_cast<std::int32_t>(i))) * dt;
    // cos(A + B) and −sin(A + B) from the anchor A and the table entry B = i·ω·dt.
    c[i] = ca * table_c[i] - sa * table_s[i];
    ms[i] = -(sa * table_c[i] + ca * table_s[i]);
  }
}

}  // namespace

void PhasorGenerator::Fill(std::size_t k0, std::size_t m, double* tau, double* cos_out,
                           double* minus_sin_out) const {
  if (!ax_.uniform) {
    for (std::size_t i = 0; i < m; ++i) {
      const double ti = ax_.t[k0 + i] - ax_.t_centre_s;
      tau[i] = ti;
      cos_out[i] = std::cos(omega_ * ti);
      minus_sin_out[i] = -std::sin(omega_ * ti);
    }
    return;
  }
  for (std::size_t a = 0; a < m; a += kPhasorSegment) {
    const std::size_t ka = k0 + a;
    const double angle = omega_ * (tau0_ + static_cast<double>(ka) * ax_.dt_s);
    FillSegment(std::min(kPhasorSegment, m - a), tau0_, static_cast<double>(ka), ax_.dt_s,
                std::cos(angle), std::sin(angle), table_c_, table_s_, tau + a, cos_out + a,
                minus_sin_out + a);
  }
}

LinearSolution Solve(const Eigen::MatrixXd& r_aug, const Eigen::VectorXd& scale) {
  const int p = static_cast<int>(r_aug.cols()) - 1;
  LinearSolution s;
  const Eigen::MatrixXd r11 = r_aug.topLeftCorner(p, p);
  double max_pivot = 0;
  for (int j = 0; j < p; ++j) max_pivot = std::max(max_pivot, std::abs(r11(j, j)));
  for (int j = 0; j < p; ++j) {
    if (!(std::abs(r11(j, j)) > 1e-12 * max_pivot)) s.full_rank = false;
  }
  const Eigen::MatrixXd r_inv =
      r11.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::VectorXd gamma = r_inv * r_aug.col(p).head(p);
  s.beta = scale.cwiseProduct(gamma);
  s.xtx_inverse = scale.asDiagonal() * (r_inv * r_inv.transpose()) * scale.asDiagonal();
  s.ssr = r_aug(p, p) * r_aug(p, p);
  return s;
}

namespace {

// Goertzel recurrence for G bins at once (independent chains, so the loop runs at the
// throughput of 3 flops per bin and sample instead of its latency). Returns the plain
// DFT X(k) = e^{jω}·s₁ − s₂ of each bin (integer k, so e^{−jω(N−1)} = e^{jω}). Its
// rounding error grows like N·ε/sin ω (about 1e-9 relative at ω = 0.06 rad and N = 10^6),
// harmless for a start value; bins with ω < 1e-3 rad/sample use the direct sum instead.
// s₀ = (v − s₂) + coeff·s₁: v − s₂ does not depend on the previous step, so the
// loop-carried path is one multiply and one add.
typedef double v2d __attribute__((vector_size(16)));  // two bins per SSE2 register

template <int G, typename T>
void GoertzelGroup(const T* x, std::ptrdiff_t stride, std::size_t n, double mean, const long* k,
                   std::complex<double>* out) {
  // Lane-wise IEEE operations: each bin gets exactly the scalar recurrence's result; the
  // vectors only make sure the G chains run two per instruction and stay in registers.
  constexpr int V = (G + 1) / 2;
  v2d coeff[V], s1[V] = {}, s2[V] = {};
  for (int q = 0; q < V; ++q) {
    const long k0 = k[2 * q], k1 = k[std::min(2 * q + 1, G - 1)];
    coeff[q] = v2d{2 * std::cos(kTwoPi * k0 / static_cast<double>(n)),
                   2 * std::cos(kTwoPi * k1 / static_cast<double>(n))};
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double xv = static_cast<double>(x[static_cast<std::ptrdiff_t>(i) * stride]) - mean;
    const v2d v = {xv, xv};
    for (int q = 0; q < V; ++q) {
      const v2d s0 = (v - s2[q]) + coeff[q] * s1[q];
      s2[q] = s1[q];
      s1[q] = s0;
    }
  }
  for (int g = 0; g < G; ++g) {
    const double w = kTwoPi * k[g] / static_cast<double>(n);
    out[g] = std::complex<double>(std::cos(w), std::sin(w)) * s1[g / 2][g % 2] - s2[g / 2][g % 2];
  }
}

// Largest group: enough chains to cover the recurrence latency and the SIMD width
// without running out of registers (3 arrays of G doubles).
constexpr int kMaxGroup = 10;

template <typename T, int G = 1>
void GoertzelDispatch(int g, const T* x, std::ptrdiff_t stride, std::size_t n, double mean,
                      const long* k, std::complex<double>* out) {
  if constexpr (G < kMaxGroup) {
    if (g != G) return GoertzelDispatch<T, G + 1>(g, x, stride, n, mean, k, out);
  }
  GoertzelGroup<G>(x, stride, n, mean, k, out);
}

// Direct DFT of one bin by a re-anchored rotating phasor (accurate for any ω).
template <typename T>
std::complex<double> DirectBin(const T* x, std::ptrdiff_t stride, std::size_t n, double mean,
                               long k) {
  const auto nn = static_cast<std::int64_t>(n);
  const double step = -kTwoPi * static_cast<double>(k) / static_cast<double>(n);
  const double rc = std::cos(step), rs = std::sin(step);
  double re = 0, im = 0;
  for (std::size_t k0 = 0; k0 < n; k0 += kAnchor) {
    std::int64_t m = (static_cast<std::int64_t>(k) * static_cast<std::int64_t>(k0)) % nn;
    if (m < 0) m += nn;
    const double angle = -kTwoPi * static_cast<double>(m) / static_cast<double>(n);
    double zc = std::cos(angle), zs = std::sin(angle);
    const std::size_t k1 = std::min(n, k0 + kAnchor);
    for (std::size_t i = k0; i < k1; ++i) {
      const double v = static_cast<double>(x[static_cast<std::ptrdiff_t>(i) * stride]) - mean;
      re += v * zc;
      im += v * zs;
      const double c = zc * rc - zs * rs;
      zs = zs * rc + zc * rs;
      zc = c;
    }
  }
  return {re, im};
}

}  // namespace

std::vector<std::complex<double>> HannBins(SampleView x, double mean, long k_lo, long k_hi) {
  const std::size_t n = x.size();
  // Plain bins k_lo − 1 … k_hi + 1.
  std::vector<long> ks;
  for (long k = k_lo - 1; k <= k_hi + 1; ++k) ks.push_back(k);
  std::vector<std::complex<double>> plain(ks.size());
  constexpr double kMinGoertzelOmega = 1e-3;
  x.Visit([&](const auto* base, std::ptrdiff_t stride) {
    std::vector<long> fast;
    std::vector<std::size_t> fast_index;
    for (std::size_t b = 0; b < ks.size(); ++b) {
      if (std::abs(kTwoPi * ks[b] / static_cast<double>(n)) < kMinGoertzelOmega) {
        plain[b] = DirectBin(base, stride, n, mean, ks[b]);
      } else {
        fast.push_back(ks[b]);
        fast_index.push_back(b);
      }
    }
    // As few passes as possible, the bins split evenly among them (no padded chains).
    const std::size_t passes = (fast.size() + kMaxGroup - 1) / kMaxGroup;
    std::complex<double> out[kMaxGroup];
    std::size_t g = 0;
    for (std::size_t q = 0; q < passes; ++q) {
      const std::size_t m = (fast.size() - g) / (passes - q);
      GoertzelDispatch(static_cast<int>(m), base, stride, n, mean, fast.data() + g, out);
      for (std::size_t j = 0; j < m; ++j) plain[fast_index[g + j]] = out[j];
      g += m;
    }
  });
  std::vector<std::complex<double>> h(static_cast<std::size_t>(k_hi - k_lo + 1));
  for (std::size_t b = 1; b + 1 < plain.size(); ++b) {
    h[b - 1] = 0.5 * plain[b] - 0.25 * (plain[b - 1] + plain[b + 1]);
  }
  return h;
}

double CoarsePeakBin(SampleView x, double mean, double k_min, double k_max) {
  const std::size_t n = x.size();
  // A power-of-two prefix (≥ n/2): kissfft's radix-4 path is several times faster than a
  // mixed-radix length near n, and the coarse peak only has to land within the caller's
  // ±3-bin direct window (one m-bin is at most two n-bins).
  std::size_t m = 1;
  while (2 * m <= n) m *= 2;
  // Window cos(2πi/m) by angle addition from exact values every 256 samples and a table
  // (the coarse peak needs no more than a few ulps), with typed access to x.
  constexpr std::size_t kSeg = 256;
  std::vector<double> w(m);
  double tc[kSeg], ts[kSeg];
  const double step = kTwoPi / static_cast<double>(m);
  for (std::size_t q = 0; q < kSeg; ++q) {
    tc[q] = std::cos(static_cast<double>(q) * step);
    ts[q] = std::sin(static_cast<double>(q) * step);
  }
  x.Visit([&](const auto* base, std::ptrdiff_t stride) {
    for (std::size_t a = 0; a < m; a += kSeg) {
      const double angle = kTwoPi * static_cast<double>(a) / static_cast<double>(m);
      const double ca = std::cos(angle), sa = std::sin(angle);
      const std::size_t len = std::min(kSeg, m - a);
      for (std::size_t q = 0; q < len; ++q) {
        const double hann = 0.5 - 0.5 * (ca * tc[q] - sa * ts[q]);
        const double v = static_cast<double>(base[static_cast<std::ptrdiff_t>(a + q) * stride]);
        w[a + q] = hann * (v - mean);
      }
    }
  });
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<std::complex<double>> spec;
  fft.fwd(spec, w);
  const double to_m = static_cast<double>(m) / static_cast<double>(n);
  const auto lo = static_cast<std::size_t>(std::max(1.0, std::floor(k_min * to_m)));
  const auto hi = static_cast<std::size_t>(std::max(1.0, std::ceil(k_max * to_m)));
  std::size_t best = lo;
  double best_power = -1;
  for (std::size_t k = lo; k <= hi && k < spec.size() && 2 * k < m; ++k) {
    const double p = std::norm(spec[k]);
    if (p > best_power) {
      best_power = p;
      best = k;
    }
  }
  return static_cast<double>(best) * static_cast<double>(n) / static_cast<double>(m);
}

double InterpolatedPeakBin(const std::vector<std::complex<double>>& h, long k_lo) {
  std::size_t m = 0;
  for (std::size_t i = 1; i < h.size(); ++i) {
    if (std::abs(h[i]) > std::abs(h[m])) m = i;
  }
  if (m == 0 || m + 1 >= h.size()) return std::numeric_limits<double>::quiet_NaN();
  const int eps = std::abs(h[m + 1]) > std::abs(h[m - 1]) ? 1 : -1;
  const double alpha = std::abs(h[m + eps]) / std::abs(h[m]);
  // Hann window: |W(δ)| ∝ sinc(δ)/(1 − δ²), so the ratio of the two largest bins gives
  // δ = ε(2α − 1)/(α + 1) exactly for a single tone.
  const double delta = eps * (2 * alpha - 1) / (alpha + 1);
  return static_cast<double>(k_lo) + static_cast<double>(m) + delta;
}

}  // namespace gyrocal::analysis::sine_internal
