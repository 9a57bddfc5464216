#include "gyrocal/analysis/quadrature.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace gyrocal::analysis {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr std::size_t kMinSamples = 6;  // a conic has 5 degrees of freedom
// |sin α| above this (α beyond ±84°) leaves the corrected y' = (…)/cos α amplified by
// more than 10: the two signals are then nearly the same, not in quadrature.
constexpr double kMaxSinQuadratureError = 0.995;
// S3 = D2ᵀD2 of the centred, scaled data is the moment matrix of (X, Y, 1); its
// smallest pivot relative to n falls below this only when all points lie on a line.
constexpr double kMinRelativePivot = 1e-12;
// A per-sample phase step that changes by more than this from one sample to the next is
// aliasing too: a true step that crossed π reads as one of the opposite sign. Real motion
// sampled fast enough to be decoded changes its step by orders of magnitude less
// (1000 rad/s² on a 5 µrad grating at 1 MS/s: 1.3e-3 rad per sample).
constexpr double kMaxStepChangeRad = std::numbers::pi / 2;

Status CheckInputs(std::span<const double> ux, std::span<const double> uy) {
  if (ux.size() != uy.size()) {
    return InvalidArgumentError(
        fmt::format("quadrature: ux has {} samples, uy has {}", ux.size(), uy.size()));
  }
  for (std::size_t i = 0; i < ux.size(); ++i) {
    if (!std::isfinite(ux[i]) || !std::isfinite(uy[i])) {
      return InvalidArgumentError(fmt::format("quadrature: sample {} is not finite", i));
    }
  }
  return Status();
}

Status CheckParams(const QuadratureParams& p) {
  if (!std::isfinite(p.offset_x) || !std::isfinite(p.offset_y) || !(p.amplitude > 0) ||
      !std::isfinite(p.amplitude) || !(p.amplitude_ratio > 0) ||
      !std::isfinite(p.amplitude_ratio) ||
      !(std::abs(std::sin(p.quadrature_error_rad)) < kMaxSinQuadratureError)) {
    return InvalidArgumentError(
        "quadrature: parameters need finite offsets, amplitude > 0, ratio > 0 and |alpha| < 84 "
        "deg");
  }
  return Status();
}

// Corrected phase of one sample, in (−π, π].
struct Corrector {
  explicit Corrector(const QuadratureParams& p)
      : p_(p), sin_a_(std::sin(p.quadrature_error_rad)), cos_a_(std::cos(p.quadrature_error_rad)) {}
  void Point(double ux, double uy, double* x, double* y) const {
    *x = ux - p_.offset_x;
    *y = (p_.amplitude_ratio * (uy - p_.offset_y) - *x * sin_a_) / cos_a_;
  }
  QuadratureParams p_;
  double sin_a_, cos_a_;
};

// Unwrapped phase span / 2π, without the aliasing check (used to judge the fit).
double ArcPeriods(std::span<const double> ux, std::span<const double> uy,
                  const QuadratureParams& p) {
  const Corrector c(p);
  double x, y;
  c.Point(ux[0], uy[0], &x, &y);
  double prev = std::atan2(y, x), phase = prev, lo = phase, hi = phase;
  for (std::size_t i = 1; i < ux.size(); ++i) {
    c.Point(ux[i], uy[i], &x, &y);
    const double w = std::atan2(y, x);
    phase += std::remainder(w - prev, kTwoPi);
    prev = w;
    lo = std::min(lo, phase);
    hi = std::max(hi, phase);
  }
  return (hi - lo) / kTwoPi;
}

}  // namespace

Status QuadratureFitOptions::Validate() const {
  if (!(min_arc_periods >= 0) || !std::isfinite(min_arc_periods)) {
    return InvalidArgumentError("quadrature: min_arc_periods must be finite and >= 0");
  }
  if (!(max_phase_step_rad > 0 && max_phase_step_rad < std::numbers::pi)) {
    return InvalidArgumentError("quadrature: max_phase_step_rad must be in (0, pi)");
  }
  return Status();
}

Result<QuadratureFit> FitQuadrature(std::span<const double> ux, std::span<const double> uy,
                                    const QuadratureFitOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_RETURN_IF_ERROR(CheckInputs(ux, uy));
  const std::size_t n = ux.size();
  if (n < kMinSamples) {
    return InvalidArgumentError(
        fmt::format("quadrature: {} samples; the ellipse fit needs at least {}", n, kMinSamples));
  }
  // Centre and scale (isotropically, so r and α are unchanged): the scatter matrices of
  // raw signals with large offsets or amplitudes far from 1 would be ill-conditioned.
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += ux[i];
    my += uy[i];
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double ss = 0;
  for (std::size_t i = 0; i < n; ++i)
    ss += (ux[i] - mx) * (ux[i] - mx) + (uy[i] - my) * (uy[i] - my);
  const double scale = std::sqrt(ss / (2.0 * static_cast<double>(n)));
  if (!(scale > 0)) return InvalidArgumentError("quadrature: degenerate data (all samples equal)");

  // Halir & Flusser (1998): scatter matrix split into the quadratic part D1 = [X², XY, Y²]
  // and the linear part D2 = [X, Y, 1]; the linear coefficients are eliminated and the
  // constrained eigenproblem 4AC − B² = 1 becomes a 3×3 one.
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(),
                  s3 = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double x = (ux[i] - mx) / scale, y = (uy[i] - my) / scale;
    const Eigen::Vector3d d1(x * x, x * y, y * y), d2(x, y, 1.0);
    s1.noalias() += d1 * d1.transpose();
    s2.noalias() += d1 * d2.transpose();
    s3.noalias() += d2 * d2.transpose();
  }
  Eigen::LDLT<Eigen::Matrix3d> s3_ldlt(s3);
  const double min_pivot = s3_ldlt.vectorD().cwiseAbs().minCoeff();
  if (s3_ldlt.info() != Eigen::Success ||
      !(min_pivot > kMinRelativePivot * static_cast<double>(n))) {
    return InvalidArgumentError("quadrature: degenerate data (the samples lie on a line)");
  }
  const Eigen::Matrix3d t = -s3_ldlt.solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  Eigen::Matrix3d mc;  // C1⁻¹·M with C1 the constraint matrix [[0,0,2],[0,−1,0],[2,0,0]]
  mc.row(0) = m.row(2) / 2;
  mc.row(1) = -m.row(1);
  mc.row(2) = m.row(0) / 2;
  Eigen::EigenSolver<Eigen::Matrix3d> eig(mc);
  if (eig.info() != Eigen::Success) return InvalidArgumentError("quadrature: ellipse fit failed");
  int best = -1;
  double best_cond = 0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d v = eig.eigenvectors().col(k).real();
    const double cond = 4 * v(0) * v(2) - v(1) * v(1);
    if (cond > best_cond) {
      best_cond = cond;
      best = k;
    }
  }
  if (best < 0) return InvalidArgumentError("quadrature: degenerate data (no ellipse fits)");
  Eigen::Vector3d a1 = eig.eigenvectors().col(best).real();
  if (a1(0) < 0) a1 = -a1;  // A > 0 fixes the sign of the conic
  const Eigen::Vector3d a2 = t * a1;
  const double ca = a1(0), cb = a1(1), cc = a1(2), cd = a2(0), ce = a2(1), cf = a2(2);

  // Centred form A x'² + B x'y'' + C y''² = −F': comparing with the model,
  // x'² − 2r sin α x'y'' + r² y''² = a² cos² α (docs/methods.md §8).
  const double det = 4 * ca * cc - cb * cb;
  const double x0 = (cb * ce - 2 * cc * cd) / det, y0 = (cb * cd - 2 * ca * ce) / det;
  const double f0 = cf + (cd * x0 + ce * y0) / 2;
  const double r = std::sqrt(cc / ca);
  const double sin_a = -cb / (2 * std::sqrt(ca * cc));
  const double a2cos2 = -f0 / ca;
  if (!(a2cos2 > 0) || !std::isfinite(r) || !(std::abs(sin_a) < kMaxSinQuadratureError)) {
    return InvalidArgumentError("quadrature: degenerate data (no usable ellipse fits)");
  }
  const double alpha = std::asin(sin_a);
  QuadratureFit fit;
  fit.params.offset_x = mx + scale * x0;
  fit.params.offset_y = my + scale * y0;
  fit.params.amplitude = scale * std::sqrt(a2cos2) / std::cos(alpha);
  fit.params.amplitude_ratio = r;
  fit.params.quadrature_error_rad = alpha;
  fit.n_samples = n;
  GYROCAL_RETURN_IF_ERROR(CheckParams(fit.params));

  const Corrector c(fit.params);
  double sr = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double x, y;
    c.Point(ux[i], uy[i], &x, &y);
    const double e = std::hypot(x, y) / fit.params.amplitude - 1;
    sr += e * e;
  }
  fit.radius_residual_rms = std::sqrt(sr / static_cast<double>(n));
  fit.arc_periods = ArcPeriods(ux, uy, fit.params);
  if (fit.arc_periods < options.min_arc_periods) {
    return InvalidArgumentError(fmt::format(
        "quadrature: the signals cover {:.3g} signal periods of arc; the ellipse fit needs at "
        "least {:.3g}",
        fit.arc_periods, options.min_arc_periods));
  }
  return fit;
}

Result<QuadratureDecodeResult> DecodeWithParams(std::span<const double> ux,
                                                std::span<const double> uy,
                                                const QuadratureParams& params, double pitch_deg,
                                                const QuadratureFitOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_RETURN_IF_ERROR(CheckInputs(ux, uy));
  GYROCAL_RETURN_IF_ERROR(CheckParams(params));
  if (!(pitch_deg > 0) || !std::isfinite(pitch_deg)) {
    return InvalidArgumentError("quadrature: the grating pitch must be finite and > 0 deg");
  }
  const std::size_t n = ux.size();
  QuadratureDecodeResult out;
  out.fit.params = params;
  out.fit.n_samples = n;
  out.phase_rad.resize(n);
  out.angle_deg.resize(n);
  if (n == 0) return out;
  const Corrector c(params);
  double x, y, sr = 0;
  double prev = 0, phase = 0, lo = 0, hi = 0, prev_step = 0;
  for (std::size_t i = 0; i < n; ++i) {
    c.Point(ux[i], uy[i], &x, &y);
    const double e = std::hypot(x, y) / params.amplitude - 1;
    sr += e * e;
    const double w = std::atan2(y, x);
    if (i == 0) {
      phase = lo = hi = w;
    } else {
      // remainder() gives the step in [−π, π]: the 2π k_i of the unwrapping.
      const double step = std::remainder(w - prev, kTwoPi);
      if (std::abs(step) > options.max_phase_step_rad) {
        return InvalidArgumentError(fmt::format(
            "quadrature: phase step of {:.3g} rad between samples {} and {} (limit {:.3g}): the "
            "fringe rate reaches half the sample rate there (aliasing)",
            step, i - 1, i, options.max_phase_step_rad));
      }
      if (i >= 2 && std::abs(step - prev_step) > kMaxStepChangeRad) {
        return InvalidArgumentError(fmt::format(
            "quadrature: the phase step jumps from {:.3g} to {:.3g} rad at sample {}: a step "
            "beyond pi aliased there (sample faster)",
            prev_step, step, i));
      }
      prev_step = step;
      phase += step;
      lo = std::min(lo, phase);
      hi = std::max(hi, phase);
    }
    prev = w;
    out.phase_rad[i] = phase;
    out.angle_deg[i] = pitch_deg * phase / kTwoPi;
  }
  out.fit.radius_residual_rms = std::sqrt(sr / static_cast<double>(n));
  out.fit.arc_periods = (hi - lo) / kTwoPi;
  return out;
}

Result<QuadratureDecodeResult> DecodeQuadrature(std::span<const double> ux,
                                                std::span<const double> uy, double pitch_deg,
                                                const QuadratureFitOptions& options) {
  if (!(pitch_deg > 0) || !std::isfinite(pitch_deg)) {
    return InvalidArgumentError("quadrature: the grating pitch must be finite and > 0 deg");
  }
  GYROCAL_ASSIGN_OR_RETURN(QuadratureFit fit, FitQuadrature(ux, uy, options));
  GYROCAL_ASSIGN_OR_RETURN(QuadratureDecodeResult out,
                           DecodeWithParams(ux, uy, fit.params, pitch_deg, options));
  out.fit = fit;
  return out;
}

}  // namespace gyrocal::analysis
