#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "shock_internal.h"

namespace gyrocal::analysis::shock_internal {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::size_t kMinHalfSineSamples = 8;
constexpr int kMaxGaussNewtonIterations = 50;
// Relative step at which Gauss–Newton has converged: far below any uncertainty.
constexpr double kGaussNewtonTolerance = 1e-12;

// Σ (y − S·x_d − b)² with S, b solved linearly for this shift. Three passes (means,
// centred moments, then the residuals themselves): the textbook cyy − S·cxy cancels to
// ε·cyy·√n at the minimum, which on a 150 ms pulse is a 1e-8 s floor in the delay.
struct ShiftCost {
  std::span<const double> x, y;
  double dt;
  std::size_t lo, hi;
  mutable std::vector<double> xd;  // x(t_i − d) for the current d

  double operator()(double d, double* gain = nullptr, double* offset = nullptr) const {
    const double shift = d / dt;
    const std::size_t n = hi - lo;
    xd.resize(n);
    double sx = 0, sy = 0;
    for (std::size_t k = 0; k < n; ++k) {
      xd[k] = Interpolate(x, static_cast<double>(lo + k) - shift);
      sx += xd[k];
      sy += y[lo + k];
    }
    const double mx = sx / static_cast<double>(n), my = sy / static_cast<double>(n);
    double cxx = 0, cxy = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double xv = xd[k] - mx;
      cxx += xv * xv;
      cxy += xv * (y[lo + k] - my);
    }
    const double s = cxx > 0 ? cxy / cxx : 0;
    if (gain) *gain = s;
    if (offset) *offset = my - s * mx;
    double cost = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double r = (y[lo + k] - my) - s * (xd[k] - mx);
      cost += r * r;
    }
    return cost;
  }
};

// Brent's minimiser (golden section with parabolic steps) on [a, b].
template <typename F>
double BrentMin(F f, double a, double b, double tol) {
  const double c = 0.5 * (3 - std::sqrt(5.0));
  double x = a + c * (b - a), w = x, v = x, fx = f(x), fw = fx, fv = fx, d = 0, e = 0;
  for (int iter = 0; iter < 200; ++iter) {
    const double m = 0.5 * (a + b), tol1 = tol + 1e-12 * std::abs(x), tol2 = 2 * tol1;
    if (std::abs(x - m) <= tol2 - 0.5 * (b - a)) break;
    bool golden = true;
    if (std::abs(e) > tol1) {
      const double r = (x - w) * (fx - fv);
      double q = (x - v) * (fx - fw);
      double p = (x - v) * q - (x - w) * r;
      q = 2 * (q - r);
      if (q > 0) p = -p;
      q = std::abs(q);
      if (std::abs(p) < std::abs(0.5 * q * e) && p > q * (a - x) && p < q * (b - x)) {
        e = d;
        d = p / q;
        const double u = x + d;
        if (u - a < tol2 || b - u < tol2) d = x < m ? tol1 : -tol1;
        golden = false;
      }
    }
    if (golden) {
      e = (x < m ? b : a) - x;
      d = c * e;
    }
    const double u = std::abs(d) >= tol1 ? x + d : x + (d > 0 ? tol1 : -tol1);
    const double fu = f(u);
    if (fu <= fx) {
      (u < x ? b : a) = x;
      v = w, fv = fw, w = x, fw = fx, x = u, fx = fu;
    } else {
      (u < x ? a : b) = u;
      if (fu <= fw || w == x) {
        v = w, fv = fw, w = u, fw = fu;
      } else if (fu <= fv || v == x || v == w) {
        v = u, fv = fu;
      }
    }
  }
  return x;
}

}  // namespace

std::optional<HalfSineFit> FitHalfSine(std::span<const double> y, double t0, double dt,
                                       std::size_t search_lo, std::size_t search_hi, int sign,
                                       double level) {
  search_hi = std::min(search_hi, y.size());
  if (search_lo >= search_hi) return std::nullopt;
  std::size_t ipk = search_lo;
  for (std::size_t i = search_lo; i < search_hi; ++i) {
    if (sign * y[i] > sign * y[ipk]) ipk = i;
  }
  const double peak = sign * y[ipk];
  if (!(peak > 0)) return std::nullopt;
  std::size_t lo = ipk, hi = ipk + 1;
  while (lo > 0 && sign * y[lo - 1] >= level * peak) --lo;
  while (hi < y.size() && sign * y[hi] >= level * peak) ++hi;
  const std::size_t n = hi - lo;
  if (n < kMinHalfSineSamples) return std::nullopt;
  // Local time about the run's centre keeps the normal equations well conditioned. Above
  // a fraction `level` the half-sine spans T·(1 − 2·asin(level)/π): the width's start.
  const double tm = t0 + 0.5 * static_cast<double>(lo + hi - 1) * dt;
  double a = sign * peak, c = 0;
  double w = static_cast<double>(n) * dt / (1 - 2 * std::asin(level) / kPi);
  Eigen::Matrix3d jtj;
  double cost = 0;
  for (int iter = 0; iter < kMaxGaussNewtonIterations; ++iter) {
    jtj.setZero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    cost = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      const double tau = t0 + static_cast<double>(i) * dt - tm - c;
      const double ph = kPi * tau / w, cs = std::cos(ph), sn = std::sin(ph);
      const double r = y[i] - a * cs;
      const Eigen::Vector3d j(cs, a * sn * kPi / w, a * sn * kPi * tau / (w * w));
      jtj.noalias() += j * j.transpose();
      jtr += j * r;
      cost += r * r;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(jtr);
    if (!step.allFinite()) return std::nullopt;
    a += step(0);
    c += step(1);
    w += step(2);
    if (!(w > 0)) return std::nullopt;
    if (std::abs(step(0)) <= kGaussNewtonTolerance * std::abs(a) &&
        std::abs(step(1)) + std::abs(step(2)) <= kGaussNewtonTolerance * w) {
      break;
    }
  }
  const Eigen::Matrix3d cov = jtj.inverse();
  HalfSineFit f;
  f.amplitude = a;
  f.centre_s = tm + c;
  f.width_s = w;
  f.u_amplitude_unit = std::sqrt(cov(0, 0));
  f.u_centre_unit = std::sqrt(cov(1, 1));
  f.u_width_unit = std::sqrt(cov(2, 2));
  f.residual_sd = std::sqrt(cost / static_cast<double>(n - 3));
  f.n_used = n;
  if (!std::isfinite(f.amplitude) || !std::isfinite(f.width_s)) return std::nullopt;
  return f;
}

LineFit FitLine(std::span<const double> y, double t0, double dt, std::size_t first,
                std::size_t count, double at) {
  double sx = 0, sy = 0;
  for (std::size_t i = first; i < first + count; ++i) {
    sx += static_cast<double>(i);
    sy += y[i];
  }
  const double n = static_cast<double>(count), im = sx / n, ym = sy / n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = first; i < first + count; ++i) {
    const double di = static_cast<double>(i) - im;
    sxx += di * di;
    sxy += di * (y[i] - ym);
  }
  const double slope_idx = sxy / sxx;
  double ss = 0;
  for (std::size_t i = first; i < first + count; ++i) {
    const double r = y[i] - ym - slope_idx * (static_cast<double>(i) - im);
    ss += r * r;
  }
  LineFit f;
  const double at_idx = (at - t0) / dt;
  f.slope = slope_idx / dt;
  f.value = ym + slope_idx * (at_idx - im);
  f.u_slope_unit = 1 / (std::sqrt(sxx) * dt);
  f.u_value_unit = std::sqrt(1 / n + (at_idx - im) * (at_idx - im) / sxx);
  f.residual_sd = count > 2 ? std::sqrt(ss / (n - 2)) : 0;
  f.n = count;
  return f;
}

double Interpolate(std::span<const double> x, double u) {
  const double fl = std::floor(u);
  const auto i = static_cast<std::size_t>(fl);
  const double f = u - fl;
  const double x0 = x[i - 1], x1 = x[i], x2 = x[i + 1], x3 = x[i + 2];
  return x1 +
         0.5 * f *
             ((x2 - x0) + f * ((2 * x0 - 5 * x1 + 4 * x2 - x3) + f * (3 * (x1 - x2) + x3 - x0)));
}

double InterpolateDerivative(std::span<const double> x, double u) {
  const double fl = std::floor(u);
  const auto i = static_cast<std::size_t>(fl);
  const double f = u - fl;
  const double x0 = x[i - 1], x1 = x[i], x2 = x[i + 1], x3 = x[i + 2];
  return 0.5 * ((x2 - x0) +
                f * (2 * (2 * x0 - 5 * x1 + 4 * x2 - x3) + 3 * f * (3 * (x1 - x2) + x3 - x0)));
}

DelayFit FitDelay(std::span<const double> x, std::span<const double> y, double dt,
                  std::size_t fit_lo, std::size_t fit_hi, double min_delay_s, double max_delay_s,
                  double grid_step_s) {
  const ShiftCost cost{x, y, dt, fit_lo, fit_hi, {}};
  const int steps =
      std::max(2, static_cast<int>(std::ceil((max_delay_s - min_delay_s) / grid_step_s)));
  const double h = (max_delay_s - min_delay_s) / steps;
  int best = 0;
  double best_cost = cost(min_delay_s);
  for (int k = 1; k <= steps; ++k) {
    const double c = cost(min_delay_s + k * h);
    if (c < best_cost) {
      best_cost = c;
      best = k;
    }
  }
  // The cost is smooth on the scale of the grid (both channels are band-limited to
  // f_c and the grid step is ≤ 1/(4 f_c)), so the best cell brackets the minimum.
  const double lo = min_delay_s + std::max(0, best - 1) * h;
  const double hi = min_delay_s + std::min(steps, best + 1) * h;
  const double d = BrentMin([&](double s) { return cost(s); }, lo, hi, 1e-6 * dt);
  DelayFit f;
  f.delay_s = d;
  const double c = cost(d, &f.gain, &f.offset);
  f.n = fit_hi - fit_lo;
  f.residual_sd = f.n > 3 ? std::sqrt(c / static_cast<double>(f.n - 3)) : 0;
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  for (std::size_t i = fit_lo; i < fit_hi; ++i) {
    const double u = static_cast<double>(i) - d / dt;
    const Eigen::Vector3d j(-f.gain * InterpolateDerivative(x, u) / dt, Interpolate(x, u), 1.0);
    jtj.noalias() += j * j.transpose();
  }
  f.u_delay_unit = std::sqrt(jtj.inverse()(0, 0));
  return f;
}

double HalfSineAngle(double peak_dps2, double width_s, double tau_s) {
  if (tau_s <= 0) return 0;
  const double w = peak_dps2 * width_s / kPi;  // half the plateau rate
  if (tau_s >= width_s) return w * width_s + 2 * w * (tau_s - width_s);
  return w * (tau_s - width_s / kPi * std::sin(kPi * tau_s / width_s));
}

}  // namespace gyrocal::analysis::shock_internal
