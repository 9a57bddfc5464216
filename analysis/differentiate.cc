#include "gyrocal/analysis/differentiate.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <unsupported/Eigen/FFT>

namespace gyrocal::analysis {
namespace {

constexpr double kPi = std::numbers::pi;
// The slowest pole of the 4th-order Butterworth has damping cos(3π/8) = 0.383, so its
// impulse response decays with time constant 1/(0.383·2π f_c) = 0.42/f_c; 10/f_c of
// reflected padding is 24 time constants (e⁻²⁴ ≈ 4e-11) of settling before the data.
constexpr double kPadCutoffPeriods = 10;
constexpr double kMaxCutoffFraction = 0.45;

struct Biquad {
  double b0, b1, b2, a1, a2;
};

// The two sections of a 4th-order Butterworth low-pass, bilinear with prewarping.
std::array<Biquad, 2> Design(double fs, double fc) {
  const double k = std::tan(kPi * fc / fs);
  std::array<Biquad, 2> s{};
  const double qs[2] = {1 / (2 * std::cos(kPi / 8)), 1 / (2 * std::cos(3 * kPi / 8))};
  for (int i = 0; i < 2; ++i) {
    const double q = qs[i];
    const double norm = 1 / (1 + k / q + k * k);
    const double b0 = k * k * norm;
    s[i] = {b0, 2 * b0, b0, 2 * (k * k - 1) * norm, (1 - k / q + k * k) * norm};
  }
  return s;
}

// One pass in transposed direct form II, starting in the steady state of x[0].
void Pass(const Biquad& q, std::vector<double>& x) {
  double z1 = (q.b1 - q.a1 + q.b2 - q.a2) * x[0];
  double z2 = (q.b2 - q.a2) * x[0];
  for (double& v : x) {
    const double in = v;
    const double y = q.b0 * in + z1;
    z1 = q.b1 * in - q.a1 * y + z2;
    z2 = q.b2 * in - q.a2 * y;
    v = y;
  }
}

// Smallest 2^a·3^b·5^c ≥ n: kissfft's radices, so the FFT stays O(n log n).
std::size_t FastLength(std::size_t n) {
  for (std::size_t m = n;; ++m) {
    std::size_t r = m;
    for (std::size_t p : {2, 3, 5}) {
      while (r % p == 0) r /= p;
    }
    if (r == 1) return m;
  }
}

// Straight line fitted to x[first, first+m) (index time): value and slope at `at`.
void LineFit(std::span<const double> x, std::size_t first, std::size_t m, double at, double* value,
             double* slope) {
  double st = 0, sx = 0;
  for (std::size_t i = 0; i < m; ++i) {
    st += static_cast<double>(first + i);
    sx += x[first + i];
  }
  const double tm = st / static_cast<double>(m), xm = sx / static_cast<double>(m);
  double stt = 0, stx = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const double dt = static_cast<double>(first + i) - tm;
    stt += dt * dt;
    stx += dt * (x[first + i] - xm);
  }
  *slope = stx / stt;
  *value = xm + *slope * (at - tm);
}

std::vector<double> CentralDifference(std::span<const double> x, double dt, int order) {
  const std::size_t n = x.size();
  std::vector<double> d(n);
  if (order == 1) {
    for (std::size_t i = 1; i + 1 < n; ++i) d[i] = (x[i + 1] - x[i - 1]) / (2 * dt);
    d[0] = (-3 * x[0] + 4 * x[1] - x[2]) / (2 * dt);
    d[n - 1] = (3 * x[n - 1] - 4 * x[n - 2] + x[n - 3]) / (2 * dt);
  } else {
    const double dt2 = dt * dt;
    for (std::size_t i = 1; i + 1 < n; ++i) d[i] = (x[i + 1] - 2 * x[i] + x[i - 1]) / dt2;
    d[0] = (2 * x[0] - 5 * x[1] + 4 * x[2] - x[3]) / dt2;
    d[n - 1] = (2 * x[n - 1] - 5 * x[n - 2] + 4 * x[n - 3] - x[n - 4]) / dt2;
  }
  return d;
}

std::vector<double> DftDerivative(std::span<const double> x, double dt, int order) {
  const std::size_t n = x.size();
  // Baseline: cubic Hermite through the end lines (value and slope), in index time.
  const std::size_t m = std::clamp<std::size_t>(n / 100, 8, n / 4);
  const double last = static_cast<double>(n - 1);
  double v0, s0, v1, s1;
  LineFit(x, 0, m, 0.0, &v0, &s0);
  LineFit(x, n - m, m, last, &v1, &s1);
  const std::size_t len = FastLength(n);
  std::vector<double> rest(len, 0.0), base_d(n);
  const double l = last;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / l, u2 = u * u, u3 = u2 * u;
    const double b = (2 * u3 - 3 * u2 + 1) * v0 + (u3 - 2 * u2 + u) * l * s0 +
                     (-2 * u3 + 3 * u2) * v1 + (u3 - u2) * l * s1;
    rest[i] = x[i] - b;
    if (order == 1) {
      base_d[i] = ((6 * u2 - 6 * u) * v0 + (3 * u2 - 4 * u + 1) * l * s0 + (-6 * u2 + 6 * u) * v1 +
                   (3 * u2 - 2 * u) * l * s1) /
                  (l * dt);
    } else {
      base_d[i] =
          ((12 * u - 6) * v0 + (6 * u - 4) * l * s0 + (-12 * u + 6) * v1 + (6 * u - 2) * l * s1) /
          (l * l * dt * dt);
    }
  }
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spec;
  fft.fwd(spec, rest);
  const double df = 1.0 / (static_cast<double>(len) * dt);
  for (std::size_t k = 0; k < len; ++k) {
    if (2 * k == len) {
      spec[k] = 0;  // the Nyquist bin has no sign: its derivative is undefined
      continue;
    }
    const double f = (2 * k < len ? static_cast<double>(k) : static_cast<double>(k) - len) * df;
    const std::complex<double> jw(0.0, 2 * kPi * f);
    spec[k] *= order == 1 ? jw : jw * jw;
  }
  std::vector<double> d;
  fft.inv(d, spec);
  d.resize(n);
  for (std::size_t i = 0; i < n; ++i) d[i] += base_d[i];
  return d;
}

}  // namespace

const char* DifferentiatorName(Differentiator d) {
  return d == Differentiator::kDft ? "dft" : "central_difference";
}

Result<std::vector<double>> Differentiate(std::span<const double> x, double dt_s, int order,
                                          Differentiator method) {
  if (order != 1 && order != 2) {
    return InvalidArgumentError(fmt::format("differentiate: order {} (1 or 2)", order));
  }
  if (!(dt_s > 0) || !std::isfinite(dt_s)) {
    return InvalidArgumentError("differentiate: the sample interval must be finite and > 0");
  }
  const std::size_t min_n = method == Differentiator::kDft ? 16 : 4;
  if (x.size() < min_n) {
    return InvalidArgumentError(fmt::format("differentiate: {} samples; {} needs at least {}",
                                            x.size(), DifferentiatorName(method), min_n));
  }
  return method == Differentiator::kDft ? DftDerivative(x, dt_s, order)
                                        : CentralDifference(x, dt_s, order);
}

Result<std::vector<double>> ZeroPhaseLowPass(std::span<const double> x, double sample_rate_hz,
                                             double cutoff_hz) {
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz) || !(cutoff_hz > 0) ||
      !std::isfinite(cutoff_hz)) {
    return InvalidArgumentError("low-pass: sample rate and cut-off must be finite and > 0");
  }
  if (cutoff_hz >= kMaxCutoffFraction * sample_rate_hz) {
    return InvalidArgumentError(
        fmt::format("low-pass: cut-off {:.6g} Hz is not below {} of the sample rate {:.6g} Hz",
                    cutoff_hz, kMaxCutoffFraction, sample_rate_hz));
  }
  const std::size_t n = x.size();
  if (n < 3) return InvalidArgumentError("low-pass: fewer than 3 samples");
  const std::size_t pad = std::min<std::size_t>(
      n - 1, static_cast<std::size_t>(std::ceil(kPadCutoffPeriods * sample_rate_hz / cutoff_hz)));
  std::vector<double> y(n + 2 * pad);
  for (std::size_t k = 0; k < pad; ++k) {
    y[pad - 1 - k] = 2 * x[0] - x[k + 1];
    y[pad + n + k] = 2 * x[n - 1] - x[n - 2 - k];
  }
  std::copy(x.begin(), x.end(), y.begin() + static_cast<std::ptrdiff_t>(pad));
  const std::array<Biquad, 2> sections = Design(sample_rate_hz, cutoff_hz);
  for (const Biquad& q : sections) Pass(q, y);
  std::reverse(y.begin(), y.end());
  for (const Biquad& q : sections) Pass(q, y);
  std::reverse(y.begin(), y.end());
  return std::vector<double>(y.begin() + static_cast<std::ptrdiff_t>(pad),
                             y.begin() + static_cast<std::ptrdiff_t>(pad + n));
}

double ZeroPhaseLowPassGain(double f_hz, double sample_rate_hz, double cutoff_hz) {
  const std::complex<double> z = std::polar(1.0, 2 * kPi * f_hz / sample_rate_hz);
  const std::complex<double> zi = 1.0 / z;
  double g = 1;
  for (const Biquad& q : Design(sample_rate_hz, cutoff_hz)) {
    const std::complex<double> h =
        (q.b0 + q.b1 * zi + q.b2 * zi * zi) / (1.0 + q.a1 * zi + q.a2 * zi * zi);
    g *= std::norm(h);
  }
  return g;
}

double ZeroPhaseLowPassNoiseBandwidthHz(double cutoff_hz) {
  return 7.0 / 8.0 * (kPi / 8) / std::sin(kPi / 8) * cutoff_hz;
}

}  // namespace gyrocal::analysis
