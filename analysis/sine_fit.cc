#include "gyrocal/analysis/sine_fit.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "sine_kernel.h"

namespace gyrocal::analysis {
namespace {

using sine_internal::LinearSolution;
using sine_internal::TimeAxis;

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kRadToDeg = 57.295779513082320876798154814105;

double WrapDeg(double deg) {
  double w = std::remainder(deg, 360.0);  // [−180, 180]
  if (w <= -180.0) w += 360.0;
  return w;
}

// φ_c − ω·t_c reduced mod 2π without losing the fraction of f·t_c: the product is split
// exactly (fma) so that f·t_c = 10^9 cycles still keeps its fractional part.
double PhaseAtOriginRad(double phase_centre_rad, double f_hz, double t_c) {
  const double cycles = f_hz * t_c;
  const double err = std::fma(f_hz, t_c, -cycles);
  const double frac = (cycles - std::round(cycles)) + err;
  return phase_centre_rad - kTwoPi * frac;
}

Status ValidateRecord(SampleView t, SampleView u, int p) {
  if (t.size() != u.size()) {
    return InvalidArgumentError(
        fmt::format("t has {} samples but the signal has {}", t.size(), u.size()));
  }
  if (t.size() < static_cast<std::size_t>(p) + 2) {
    return InvalidArgumentError(
        fmt::format("{} samples are too few for a {}-parameter sine fit (need at least {})",
                    t.size(), p, p + 2));
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i]) || !std::isfinite(u[i])) {
      return InvalidArgumentError(
          fmt::format("row {} (0-based) is not finite (t = {}, u = {})", i, t[i], u[i]));
    }
    if (i > 0 && !(t[i] > t[i - 1])) {
      return InvalidArgumentError(fmt::format(
          "t is not strictly increasing at row {} (0-based): t = {} after {}", i, t[i], t[i - 1]));
    }
  }
  return Status::Ok();
}

Status CheckFrequency(const TimeAxis& ax, double f_hz, double min_periods, const char* what) {
  if (!std::isfinite(f_hz) || !(f_hz > 0)) {
    return InvalidArgumentError(fmt::format("{} must be positive and finite, got {}", what, f_hz));
  }
  const double nyquist_hz = 0.5 / ax.dt_s;
  if (f_hz >= nyquist_hz) {
    return InvalidArgumentError(fmt::format(
        "{} {} Hz is at or above the Nyquist frequency {} Hz of the record (mean sample "
        "interval {} s)",
        what, f_hz, nyquist_hz, ax.dt_s));
  }
  const double periods = f_hz * ax.duration_s();
  if (periods < min_periods) {
    return InvalidArgumentError(fmt::format(
        "the record spans {:.3g} periods of {} Hz ({} s); the fit needs at least {:g}: record "
        "a longer run",
        periods, f_hz, ax.duration_s(), min_periods));
  }
  return Status::Ok();
}

// Linear parameters a, b, c, d of the model at one ω.
struct Linear {
  double a = 0, b = 0, c = 0, d = 0;
};

struct Pass {
  LinearSolution sol;
  double true_ssr = 0;  // SSR of `current` at ω (free-frequency passes only)
};

// One pass over the record at ω: the QR of [cos, −sin, 1, (τ), (∂u/∂ω) | u]. With
// `current` (free frequency) the ∂u/∂ω column τ·(−a sin − b cos) is added and the true
// residual of `current` at ω is summed. Columns are scaled to O(1) by 1/max|τ| and
// 1/(R·max|τ|). N = p + 1 columns, a compile-time constant so that the block QR unrolls;
// rows are generated a block at a time straight into the QR's column buffers.
template <int N>
Pass RunPassN(const TimeAxis& ax, SampleView u, double omega, bool drift, const Linear* current,
              const Eigen::VectorXd& scale) {
  using Qr = sine_internal::BlockQr<N>;
  constexpr std::size_t kRows = Qr::kRows;
  constexpr int p = N - 1;
  Qr acc;
  const sine_internal::PhasorGenerator phasors(ax, omega);
  alignas(64) double tau[kRows];
  double true_ssr = 0;
  u.Visit([&](const auto* base, std::ptrdiff_t stride) {
    for (std::size_t k0 = 0; k0 < ax.n; k0 += kRows) {
      const std::size_t m = std::min(kRows, ax.n - k0);
      double* c = acc.col(0);
      double* ms = acc.col(1);  // −sin
      phasors.Fill(k0, m, tau, c, ms);
      double* one = acc.col(2);
      for (std::size_t i = 0; i < m; ++i) one[i] = 1;
      double* y = acc.col(p);
      const auto* src = base + static_cast<std::ptrdiff_t>(k0) * stride;
      for (std::size_t i = 0; i < m; ++i) {
        y[i] = static_cast<double>(src[static_cast<std::ptrdiff_t>(i) * stride]);
      }
      int j = 3;
      if (drift) {
        double* d = acc.col(j++);
        const double sd = scale(3);
        for (std::size_t i = 0; i < m; ++i) d[i] = tau[i] * sd;
      }
      if (current) {
        double* g = acc.col(j++);
        const double a = current->a, b = current->b, c0 = current->c, d0 = current->d;
        const double sg = scale(p - 1);
        double part[4] = {};  // fixed-order partial sums of the true residual
        for (std::size_t i = 0; i < m; ++i) {
          g[i] = tau[i] * (a * ms[i] - b * c[i]) * sg;
          const double r = y[i] - (a * c[i] + b * ms[i] + c0 + d0 * tau[i]);
          part[i % 4] += r * r;
        }
        true_ssr += (part[0] + part[1]) + (part[2] + part[3]);
      }
      acc.Fold(m);
    }
  });
  return {sine_internal::Solve(acc.R(), scale), true_ssr};
}

Pass RunPass(const TimeAxis& ax, SampleView u, double omega, bool drift, const Linear* current) {
  const int p = 3 + (drift ? 1 : 0) + (current ? 1 : 0);
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(p);
  const double h = ax.half_span_s > 0 ? ax.half_span_s : 1.0;
  if (drift) scale(3) = 1 / h;
  if (current) {
    const double amp = std::hypot(current->a, current->b);
    scale(p - 1) = 1 / (h * (amp > 0 ? amp : 1.0));
  }
  switch (p) {
    case 3:
      return RunPassN<4>(ax, u, omega, drift, current, scale);
    case 4:
      return RunPassN<5>(ax, u, omega, drift, current, scale);
    default:
      return RunPassN<6>(ax, u, omega, drift, current, scale);
  }
}

Linear LinearOf(const Eigen::VectorXd& beta, bool drift) {
  return {beta(0), beta(1), beta(2), drift ? beta(3) : 0.0};
}

// Fills the result from the final solution; `omega_index` is the position of ω in β
// (−1 for the known-frequency fit).
SineFit MakeFit(const TimeAxis& ax, const LinearSolution& sol, double f_hz, bool drift,
                int omega_index) {
  const int p = static_cast<int>(sol.beta.size());
  SineFit fit;
  fit.samples = ax.n;
  fit.parameters = p;
  fit.dof = static_cast<int>(ax.n) - p;
  fit.residual_rms = std::sqrt(sol.ssr / static_cast<double>(ax.n));
  fit.residual_std = std::sqrt(sol.ssr / fit.dof);
  const Eigen::MatrixXd cov = (sol.ssr / fit.dof) * sol.xtx_inverse;
  const double a = sol.beta(0), b = sol.beta(1);
  const double r = std::hypot(a, b);
  const double r2 = r > 0 ? r * r : std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd g_amp = Eigen::VectorXd::Zero(p), g_phase = Eigen::VectorXd::Zero(p);
  g_amp(0) = a / r;
  g_amp(1) = b / r;
  g_phase(0) = -b / r2;
  g_phase(1) = a / r2;
  const double phase_c = std::atan2(b, a);
  fit.frequency_hz = f_hz;
  fit.amplitude = r;
  fit.amplitude_uncertainty = std::sqrt(g_amp.dot(cov * g_amp));
  fit.phase_at_centre_deg = WrapDeg(phase_c * kRadToDeg);
  fit.phase_at_centre_uncertainty_deg = std::sqrt(g_phase.dot(cov * g_phase)) * kRadToDeg;
  Eigen::VectorXd g_origin = g_phase;
  if (omega_index >= 0) {
    g_origin(omega_index) = -ax.t_centre_s;
    fit.frequency_uncertainty_hz = std::sqrt(cov(omega_index, omega_index)) / kTwoPi;
  }
  fit.phase_deg = WrapDeg(PhaseAtOriginRad(phase_c, f_hz, ax.t_centre_s) * kRadToDeg);
  fit.phase_uncertainty_deg = std::sqrt(g_origin.dot(cov * g_origin)) * kRadToDeg;
  fit.offset = sol.beta(2);
  fit.offset_uncertainty = std::sqrt(cov(2, 2));
  if (drift) {
    fit.drift_per_s = sol.beta(3);
    fit.drift_uncertainty_per_s = std::sqrt(cov(3, 3));
  }
  fit.centre_time_s = ax.t_centre_s;
  fit.duration_s = ax.duration_s();
  fit.periods = f_hz * fit.duration_s;
  return fit;
}

double Mean(SampleView u) {
  double s = 0;
  for (std::size_t i = 0; i < u.size(); ++i) s += u[i];
  return s / static_cast<double>(u.size());
}

// Σ_n w_n·e^{j2πxn/N} for the periodic Hann window: ½D(x) − ¼D(x − 1) − ¼D(x + 1) with the
// Dirichlet kernel D(x) = e^{jπx(N−1)/N}·sin(πx)/sin(πx/N).
std::complex<double> HannKernel(double x, std::size_t n) {
  const double nd = static_cast<double>(n);
  auto d = [&](double y) {
    const double den = std::sin(kTwoPi / 2 * y / nd);
    const double mag = std::abs(den) < 1e-300 ? nd : std::sin(kTwoPi / 2 * y) / den;
    return std::polar(mag, kTwoPi / 2 * y * (nd - 1) / nd);
  };
  return 0.5 * d(x) - 0.25 * (d(x - 1) + d(x + 1));
}

struct Start {
  double f_hz = 0;
  Linear linear;  // a, b, c at ω0 from the peak bin (no extra pass over the record)
};

// Interpolated-DFT start, the peak searched within [k_min, k_max] bins. The peak bin
// H(k) ≈ (R/2)·e^{jφ₀}·W(δ) (φ₀ the phase at the first sample, δ the bin offset) gives
// the amplitude and phase the first Gauss–Newton step needs for its ∂u/∂ω column.
Result<Start> StartFrequency(const TimeAxis& ax, SampleView u, double k_min, double k_max) {
  const double mean = Mean(u);
  // Direct bins are cheap for a narrow window (Goertzel, 3 flops per bin and sample); a
  // wide one is located by an FFT first.
  constexpr double kMaxDirectBins = 24;
  long k_lo = 0, k_hi = 0;
  if (k_max - k_min > kMaxDirectBins) {
    const long k_c = std::lround(sine_internal::CoarsePeakBin(u, mean, k_min, k_max));
    k_lo = k_c - 3;
    k_hi = k_c + 3;
  } else {
    k_lo = static_cast<long>(std::floor(k_min)) - 1;
    k_hi = static_cast<long>(std::ceil(k_max)) + 1;
  }
  k_lo = std::max(0L, k_lo);
  const std::vector<std::complex<double>> bins = sine_internal::HannBins(u, mean, k_lo, k_hi);
  const double k = sine_internal::InterpolatedPeakBin(bins, k_lo);
  if (!std::isfinite(k) || !(k > 0)) {
    return InvalidArgumentError(fmt::format(
        "no spectral peak found between {:.6g} and {:.6g} Hz (the largest DFT bin lies on the "
        "edge of the searched range)",
        k_min / ax.duration_s(), k_max / ax.duration_s()));
  }
  const long m = std::lround(k);
  const std::complex<double> z = bins[static_cast<std::size_t>(std::clamp(m, k_lo, k_hi) - k_lo)] /
                                 HannKernel(k - static_cast<double>(m), ax.n);
  Start s;
  s.f_hz = k / ax.duration_s();
  const double phase_c = std::arg(z) + kTwoPi * s.f_hz * (ax.t_centre_s - ax.t_first_s);
  s.linear = {2 * std::abs(z) * std::cos(phase_c), 2 * std::abs(z) * std::sin(phase_c), mean, 0};
  return s;
}

}  // namespace

Status SineFitOptions::Validate() const {
  if (!(min_periods_known_frequency > 0) || !std::isfinite(min_periods_known_frequency) ||
      !(min_periods_free_frequency > 0) || !std::isfinite(min_periods_free_frequency)) {
    return InvalidArgumentError(
        "min_periods_known_frequency and min_periods_free_frequency "
        "must be positive and finite");
  }
  if (max_iterations < 1) {
    return InvalidArgumentError(fmt::format("max_iterations must be >= 1, got {}", max_iterations));
  }
  if (!(phase_step_tolerance_rad > 0) || !std::isfinite(phase_step_tolerance_rad)) {
    return InvalidArgumentError("phase_step_tolerance_rad must be positive and finite");
  }
  if (!(guess_relative_range >= 0) || !(guess_relative_range < 0.5)) {
    return InvalidArgumentError(
        fmt::format("guess_relative_range must be in [0, 0.5), got {}", guess_relative_range));
  }
  return Status::Ok();
}

Result<SineFit> FitSineKnownFrequency(SampleView t_s, SampleView u, double frequency_hz,
                                      const SineFitOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate().WithContext("SineFitOptions"));
  const bool drift = options.fit_drift;
  GYROCAL_RETURN_IF_ERROR(ValidateRecord(t_s, u, 3 + (drift ? 1 : 0)));
  const TimeAxis ax = sine_internal::MakeTimeAxis(t_s);
  GYROCAL_RETURN_IF_ERROR(
      CheckFrequency(ax, frequency_hz, options.min_periods_known_frequency, "frequency"));
  const Pass pass = RunPass(ax, u, kTwoPi * frequency_hz, drift, nullptr);
  if (!pass.sol.full_rank) {
    return InvalidArgumentError("the sine-fit design is rank deficient (collinear columns)");
  }
  return MakeFit(ax, pass.sol, frequency_hz, drift, -1);
}

Result<SineFit> FitSineFreeFrequency(SampleView t_s, SampleView u,
                                     std::optional<double> frequency_guess_hz,
                                     const SineFitOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate().WithContext("SineFitOptions"));
  const bool drift = options.fit_drift;
  const int p = 4 + (drift ? 1 : 0);
  GYROCAL_RETURN_IF_ERROR(ValidateRecord(t_s, u, p));
  const TimeAxis ax = sine_internal::MakeTimeAxis(t_s);
  const double bins_per_hz = ax.duration_s();
  double k_min = 1, k_max = 0.5 * static_cast<double>(ax.n);
  if (frequency_guess_hz) {
    GYROCAL_RETURN_IF_ERROR(CheckFrequency(ax, *frequency_guess_hz,
                                           options.min_periods_free_frequency, "frequency guess"));
    const double k_g = *frequency_guess_hz * bins_per_hz;
    const double half = std::max(3.0, options.guess_relative_range * k_g);
    k_min = std::max(0.5, k_g - half);
    k_max = std::min(k_max, k_g + half);
  }
  GYROCAL_ASSIGN_OR_RETURN(const Start start, StartFrequency(ax, u, k_min, k_max));
  const double f0_hz = start.f_hz;
  GYROCAL_RETURN_IF_ERROR(
      CheckFrequency(ax, f0_hz, options.min_periods_free_frequency, "start frequency"));

  const double omega0 = kTwoPi * f0_hz;
  const double basin = 1.5 * kTwoPi / ax.duration_s();  // ±1.5 DFT bins around the start
  Linear current = start.linear;
  double omega = omega0;
  double ssr_accepted = std::numeric_limits<double>::infinity();
  double omega_accepted = omega0;
  Linear accepted = current;
  double sum_sq = 0;
  const double mean = Mean(u);
  for (std::size_t i = 0; i < ax.n; ++i) sum_sq += (u[i] - mean) * (u[i] - mean);
  // Residual sums below this are rounding noise of the data themselves (1e-10 relative rms).
  const double ssr_floor = 1e-20 * sum_sq;

  int halvings = 0;
  for (int it = 1; it <= options.max_iterations; ++it) {
    const Pass pass = RunPass(ax, u, omega, drift, &current);
    if (!pass.sol.full_rank) {
      return InvalidArgumentError("the 4-parameter sine-fit design is rank deficient");
    }
    if (it > 1 && pass.true_ssr > ssr_accepted * (1 + 1e-9) + ssr_floor) {
      // The last step raised the residual: halve it (from the last accepted point).
      if (++halvings > 20) break;
      omega = omega_accepted + 0.5 * (omega - omega_accepted);
      current = accepted;
      continue;
    }
    ssr_accepted = pass.true_ssr;
    omega_accepted = omega;
    accepted = current;
    const double d_omega = pass.sol.beta(p - 1);
    const double sigma_omega = std::sqrt(pass.sol.ssr / (static_cast<double>(ax.n) - p) *
                                         pass.sol.xtx_inverse(p - 1, p - 1));
    const bool small_step =
        std::abs(d_omega) * ax.half_span_s <= options.phase_step_tolerance_rad ||
        std::abs(d_omega) <= 1e-2 * sigma_omega;
    const bool residual_settled =
        std::abs(pass.true_ssr - pass.sol.ssr) <= 1e-6 * pass.true_ssr + ssr_floor;
    current = LinearOf(pass.sol.beta, drift);
    omega += d_omega;
    if (!(std::abs(omega - omega0) <= basin)) {
      return InvalidArgumentError(fmt::format(
          "the 4-parameter sine fit diverged: the frequency left ±1.5 DFT bins around its "
          "interpolated-DFT start {} Hz (record of {:.3g} periods; noisy or multi-tone signal?)",
          f0_hz, f0_hz * ax.duration_s()));
    }
    if (small_step && residual_settled) {
      SineFit fit = MakeFit(ax, pass.sol, omega / kTwoPi, drift, p - 1);
      fit.iterations = it;
      if (frequency_guess_hz &&
          std::abs(fit.frequency_hz / *frequency_guess_hz - 1) > options.guess_relative_range) {
        fit.warnings.push_back(fmt::format(
            "the fitted frequency {} Hz differs from the guess {} Hz by more than {:g} relative",
            fit.frequency_hz, *frequency_guess_hz, options.guess_relative_range));
      }
      return fit;
    }
  }
  return InvalidArgumentError(fmt::format(
      "the 4-parameter sine fit did not converge in {} iterations (start {} Hz, last {} Hz)",
      options.max_iterations, f0_hz, omega / kTwoPi));
}

}  // namespace gyrocal::analysis
