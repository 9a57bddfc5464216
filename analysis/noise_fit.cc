#include "gyrocal/analysis/noise_fit.h"

#include <ceres/ceres.h>

#include <boost/math/special_functions/digamma.hpp>
#include <boost/math/special_functions/trigamma.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <new>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace gyrocal::analysis {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using IndexList = std::vector<Index>;
using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A scaled parameter p_j at or below this sits on the bound. p_j = 1 makes term j touch
// the measured curve where it is most prominent (see the scales in Fit), so this is a
// term below 1e-12 of the curve at every τ: invisible to a log fit in double precision.
constexpr double kAtBoundScaled = 1e-12;
// Singular values of the column-normalised Jacobian below this fraction of the largest
// are taken as directions the data do not determine (a few thousand ulps of roundoff).
constexpr double kRankTolerance = 1e-12;
// KKT test on the bound: a held parameter is released when the cost falls by more than
// this many conditional standard uncertainties per unit step; below it is roundoff.
constexpr double kKktSlope = 1e-8;
// τ/τ0 of a point of a stated record must be a whole number to this relative precision
// (τ = m/rate is exact to a few ulps).
constexpr double kWholeMultipleTolerance = 1e-9;
// Generalised least squares stops iterating once no scaled parameter moved by more than
// this many of its standard uncertainties in a round.
constexpr double kGlsSettled = 1e-3;

// f_j(τ): the Allan variance of term j per unit of its variance-scale parameter a_j = c_j².
double Basis(int j, double tau_s) {
  switch (j) {
    case 0:
      return 3.0 / (tau_s * tau_s);
    case 1:
      return 1.0 / tau_s;
    case 2:
      return 2.0 * std::numbers::ln2 / std::numbers::pi;
    case 3:
      return tau_s / 3.0;
    case 4:
      return tau_s * tau_s / 2.0;
  }
  GYROCAL_CHECK(false, "noise term index out of range");
  return 0;
}

IndexList Where(const Mask& mask, bool value) {
  IndexList out;
  for (Index c = 0; c < mask.size(); ++c) {
    if (mask[c] == value) out.push_back(c);
  }
  return out;
}

// The curve in scaled parameters: model_i = Σ_j D_ij p_j with D_ij = s_j f_j(τ_i); log
// residual g_i = ln(model_i / avar_i) + offset_i (offset: the expected ln(avar_i/model_i),
// 0 for the independent fit). Residuals r = W g with W = diag(weight) (independent
// points, weight_i = sqrt(edf_i / 2)) or, for generalised least squares, W = whiten =
// L⁻¹ with L Lᵀ the covariance of the log points; Jacobian J = W diag(1/model) D. ln of
// the ratio, not a difference of two logs, keeps full relative precision at any scale.
struct ScaledCurve {
  MatrixXd design;
  VectorXd avar;
  VectorXd weight;
  VectorXd offset;  // empty: zero
  MatrixXd whiten;  // empty: diag(weight)

  VectorXd LogResiduals(const VectorXd& p) const {
    VectorXd g = ((design * p).array() / avar.array()).log().matrix();
    if (offset.size() > 0) g += offset;
    return g;
  }
  VectorXd Whiten(const VectorXd& v) const {
    return whiten.size() > 0 ? VectorXd(whiten * v) : VectorXd(weight.cwiseProduct(v));
  }
  // Wᵀ v, for the Hessian of the whitened cost.
  VectorXd WhitenTransposed(const VectorXd& v) const {
    return whiten.size() > 0 ? VectorXd(whiten.transpose() * v) : VectorXd(weight.cwiseProduct(v));
  }
  VectorXd Residuals(const VectorXd& p) const { return Whiten(LogResiduals(p)); }
  MatrixXd Jacobian(const VectorXd& p) const {
    const MatrixXd jg = (design * p).cwiseInverse().asDiagonal() * design;
    return whiten.size() > 0 ? MatrixXd(whiten * jg) : MatrixXd(weight.asDiagonal() * jg);
  }
};

// ScaledCurve restricted to the free columns (the held parameters are exactly 0 and
// drop out) as a Ceres cost, with the same analytic Jacobian the covariance uses.
class LogAvarCost final : public ceres::CostFunction {
 public:
  explicit LogAvarCost(ScaledCurve sub) : sub_(std::move(sub)) {
    set_num_residuals(static_cast<int>(sub_.design.rows()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(sub_.design.cols()));
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const VectorXd> p(parameters[0], sub_.design.cols());
    const VectorXd model = sub_.design * p;
    // All free terms at zero (only a trial step can get there): reject the step.
    if (!(model.array() > 0).all() || !model.allFinite()) return false;
    VectorXd::Map(residuals, model.size()) = sub_.Residuals(p);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
      RowMajor::Map(jacobians[0], sub_.design.rows(), sub_.design.cols()) = sub_.Jacobian(p);
    }
    return true;
  }

 private:
  ScaledCurve sub_;
};

// Lawson–Hanson active-set non-negative least squares, min ‖A x − b‖ s.t. x >= 0, for
// the handful of columns here. The iteration caps only guard against roundoff cycles.
VectorXd Nnls(const MatrixXd& a, const VectorXd& b) {
  const Index k = a.cols();
  VectorXd x = VectorXd::Zero(k);
  Mask passive = Mask::Constant(k, false);
  const double tol = 1e-12 * a.norm() * b.norm();
  for (int outer = 0; outer < 4 * k + 4; ++outer) {
    const VectorXd w = a.transpose() * (b - a * x);
    Index best = -1;
    double w_max = tol;
    for (Index j = 0; j < k; ++j) {
      if (!passive[j] && w[j] > w_max) {
        w_max = w[j];
        best = j;
      }
    }
    if (best < 0) break;  // KKT holds: no column at zero would improve the fit
    passive[best] = true;
    for (int inner = 0; inner < 4 * k + 4; ++inner) {
      const IndexList cols = Where(passive, true);
      VectorXd z = VectorXd::Zero(k);
      z(cols) = a(Eigen::all, cols).colPivHouseholderQr().solve(b);
      double alpha = 1.0;
      for (Index j : cols) {
        if (z[j] <= 0) alpha = std::min(alpha, x[j] / (x[j] - z[j]));
      }
      if (alpha == 1.0 && (z(cols).array() > 0).all()) {
        x = z;
        break;
      }
      x += alpha * (z - x);
      for (Index j : cols) {
        if (x[j] <= 0) {
          passive[j] = false;
          x[j] = 0;
        }
      }
    }
  }
  return x.cwiseMax(0.0);
}

// Covariance (JᵀJ)⁻¹ of the parameters in columns `cols` of j, by SVD of the
// column-normalised submatrix. A parameter with a component in the numerical null space
// (not determined by the data, e.g. fewer points than parameters) gets NaN entries.
MatrixXd Covariance(const MatrixXd& j, const IndexList& cols) {
  MatrixXd sub = j(Eigen::all, cols);
  const VectorXd norm = sub.colwise().norm().transpose();
  sub = sub * norm.cwiseInverse().asDiagonal();
  const Eigen::JacobiSVD<MatrixXd> svd(sub, Eigen::ComputeFullV);
  const VectorXd& sv = svd.singularValues();
  const MatrixXd& v = svd.matrixV();
  const Index m = sub.cols();
  MatrixXd cov = MatrixXd::Zero(m, m);
  VectorXd null_weight = VectorXd::Zero(m);
  for (Index i = 0; i < m; ++i) {
    const double s = i < sv.size() ? sv[i] : 0.0;
    if (s > kRankTolerance * sv[0]) {
      cov += v.col(i) * v.col(i).transpose() / (s * s);
    } else {
      null_weight += v.col(i).cwiseAbs2();
    }
  }
  for (Index c = 0; c < m; ++c) {
    if (null_weight[c] > kRankTolerance) {
      cov.row(c).setConstant(kNaN);
      cov.col(c).setConstant(kNaN);
    }
  }
  return norm.cwiseInverse().asDiagonal() * cov * norm.cwiseInverse().asDiagonal();
}

// Flags the scaled parameters on the bound and sets them to exactly 0.
Mask Bound(VectorXd& p) {
  const Mask at = !(p.array() > kAtBoundScaled);
  p = at.select(0.0, p);
  return at;
}

// Stops the solve once an accepted step has put a parameter on its bound (needs
// update_state_every_iteration), so the active set is updated instead of LM crawling
// along the bound. A parameter just released starts at 0 and counts once it has left.
class StopOnBound final : public ceres::IterationCallback {
 public:
  explicit StopOnBound(const VectorXd& q) : q_(q), left_(q.array() > kAtBoundScaled) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    const Mask off = q_.array() > kAtBoundScaled;
    if ((left_ && !off).any()) return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    left_ = left_ || off;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const VectorXd& q_;
  Mask left_;
};

// Bounded LM (p >= 0) over the columns `cols`, from and back into p. Termination type
// USER_SUCCESS means it stopped because a parameter reached the bound.
ceres::Solver::Summary SolveBounded(const ScaledCurve& curve, const IndexList& cols,
                                    int max_iterations, VectorXd& p) {
  VectorXd q = p(cols);
  ceres::Problem problem;
  problem.AddResidualBlock(new LogAvarCost({curve.design(Eigen::all, cols), curve.avar,
                                            curve.weight, curve.offset, curve.whiten}),
                           nullptr, q.data());
  for (int c = 0; c < static_cast<int>(q.size()); ++c) {
    problem.SetParameterLowerBound(q.data(), c, 0.0);
  }
  StopOnBound stop(q);
  ceres::Solver::Options solver;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  solver.max_num_iterations = max_iterations;
  solver.num_threads = 1;
  // Converge on the step, not on the cost: a relative cost change of ε still leaves the
  // parameters ~√ε standard uncertainties off, so the cost test is off (it then fires
  // only when the cost does not change at all).
  solver.function_tolerance = 0;
  solver.gradient_tolerance = 1e-15;
  solver.parameter_tolerance = 1e-14;
  solver.update_state_every_iteration = true;
  solver.callbacks.push_back(&stop);
  ceres::Solver::Summary report;
  ceres::Solve(solver, &problem, &report);
  p(cols) = q;
  return report;
}

// Primal active-set method around bounded LM. Ceres enforces bounds by clamping the
// step, which converges only linearly while a parameter presses on its bound; so each
// LM solve runs over the free parameters and stops when one reaches 0, which is then
// held at exactly 0. When a solve converges without a new bound, the held parameters
// are tested for the KKT condition (the cost must not fall when one grows) and the
// worst violator is released. Starts from the NNLS active set. Fills converged,
// iterations and message of `out`; returns the bound flags.
Mask ActiveSetSolve(const ScaledCurve& curve, int max_iterations, VectorXd& p,
                    NoiseFitSummary& out) {
  Mask held = Bound(p);
  int used = 0;
  out.converged = false;
  // Each round adds a bound or releases one; the cap stops a cycle caused by roundoff.
  const int max_rounds = 4 * static_cast<int>(p.size()) + 4;
  for (int round = 0; round < max_rounds; ++round) {
    const ceres::Solver::Summary report =
        SolveBounded(curve, Where(held, false), max_iterations - used, p);
    used += std::max(0, static_cast<int>(report.iterations.size()) - 1);
    out.iterations = used;
    out.message = report.message;
    const bool hit_bound = report.termination_type == ceres::USER_SUCCESS;
    if (!hit_bound && report.termination_type != ceres::CONVERGENCE) return Bound(p);
    held = Bound(p);
    if (!hit_bound) {
      // ∂(χ²/2)/∂p_j = (Jᵀr)_j, per ‖J_j‖ so that the threshold is scale-free.
      const MatrixXd jac = curve.Jacobian(p);
      const VectorXd slope =
          (jac.transpose() * curve.Residuals(p)).cwiseQuotient(jac.colwise().norm().transpose());
      Index worst = -1;
      double worst_slope = -kKktSlope;
      for (Index c : Where(held, true)) {
        if (slope[c] < worst_slope) {
          worst_slope = slope[c];
          worst = c;
        }
      }
      if (worst < 0) {
        out.converged = true;
        return held;
      }
      held[worst] = false;
    }
    if (used >= max_iterations) {
      out.message += " Iteration cap reached before the terms on the zero bound settled.";
      return held;
    }
  }
  out.message += " The set of terms on the zero bound did not settle.";
  return held;
}

// Newton polish of the free parameters after LM. LM accepts a step only when the cost
// measurably falls, and a cost of O(n) in double precision stops resolving changes
// within ~1e-7 standard uncertainties of the optimum. Newton steps on the exact Hessian
// H = JᵀJ − Σ_i (Wᵀr)_i D_i D_iᵀ / m_i² (r = W g the whitened residuals; for independent
// points Σ_i (w_i² − w_i r_i) D_i D_iᵀ / m_i²) converge quadratically there; a step is
// kept only when it shrinks the gradient, which stays accurate where the cost no longer
// is. p is left as it is when a step would leave the feasible set or H is not positive.
void NewtonPolish(const ScaledCurve& curve, const IndexList& cols, VectorXd& p) {
  if (cols.empty()) return;
  auto gradient = [&](const VectorXd& x, VectorXd& g, MatrixXd& h) {
    const VectorXd model = curve.design * x;
    const VectorXd r = curve.Residuals(x);
    const MatrixXd jac = curve.Jacobian(x)(Eigen::all, cols);
    const VectorXd wr = curve.WhitenTransposed(r);
    g = jac.transpose() * r;
    h = jac.transpose() * jac;
    for (Index i = 0; i < curve.design.rows(); ++i) {
      const VectorXd d = curve.design(i, cols).transpose() / model[i];
      h -= wr[i] * d * d.transpose();
    }
  };
  VectorXd g;
  MatrixXd h;
  gradient(p, g, h);
  for (int step = 0; step < 8; ++step) {
    const Eigen::LDLT<MatrixXd> ldlt(h);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) return;
    VectorXd trial = p;
    trial(cols) -= ldlt.solve(g);
    if (!(trial(cols).array() > kAtBoundScaled).all()) return;
    VectorXd g_trial;
    MatrixXd h_trial;
    gradient(trial, g_trial, h_trial);
    if (!(g_trial.norm() < g.norm())) return;  // roundoff floor reached
    p = trial;
    g = g_trial;
    h = h_trial;
  }
}

// Generalised least-squares weights for the curve at the variance scales `a` (native,
// all five terms): the covariance C of the Allan points under that model
// (OverlappingAvarCovariance), each point's EDF ν_i = 2 model_i² / C_ii, the exact mean
// ψ(ν_i/2) − ln(ν_i/2) and variance ψ′(ν_i/2) of ln(χ²_ν/ν) for the log residual, and the
// correlations of C between points; whiten = L⁻¹ of the log covariance. False (curve
// unchanged) when that covariance is not positive definite in double precision.
bool SetGlsWeights(std::span<const AvarPoint> points, const NoiseFitOptions& options,
                   const std::array<double, kNumNoiseTerms>& a, ScaledCurve& curve, VectorXd& edf) {
  const auto n = static_cast<Index>(points.size());
  std::vector<std::int64_t> m;
  for (const AvarPoint& pt : points) {
    m.push_back(static_cast<std::int64_t>(std::llround(pt.tau_s / options.tau0_s)));
  }
  const std::vector<double> c =
      OverlappingAvarCovariance(m, options.n_phase_points, options.tau0_s, a);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      cov(c.data(), n, n);
  VectorXd sd(n), offset(n);
  edf.resize(n);
  for (Index i = 0; i < n; ++i) {
    double model = 0;
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      model += a[static_cast<std::size_t>(j)] * Basis(j, points[static_cast<std::size_t>(i)].tau_s);
    }
    if (!(cov(i, i) > 0) || !(model > 0)) return false;
    edf[i] = 2 * model * model / cov(i, i);
    sd[i] = std::sqrt(boost::math::trigamma(edf[i] / 2));
    offset[i] = boost::math::digamma(edf[i] / 2) - std::log(edf[i] / 2);
  }
  const VectorXd inv_root = cov.diagonal().cwiseSqrt().cwiseInverse();
  const MatrixXd log_cov =
      (sd.cwiseProduct(inv_root)).asDiagonal() * cov * (sd.cwiseProduct(inv_root)).asDiagonal();
  const Eigen::LLT<MatrixXd> llt(log_cov);
  if (llt.info() != Eigen::Success) return false;
  curve.whiten = llt.matrixL().solve(MatrixXd::Identity(n, n));
  curve.offset = offset;
  return true;
}

Status ValidatePoints(std::span<const AvarPoint> points, const NoiseFitOptions& options) {
  if (points.size() < 2) {
    return InvalidArgumentError("noise fit needs at least 2 Allan variance points, got " +
                                std::to_string(points.size()));
  }
  auto bad = [](double v) { return !std::isfinite(v) || !(v > 0); };
  for (std::size_t i = 0; i < points.size(); ++i) {
    const AvarPoint& p = points[i];
    if (bad(p.tau_s) || bad(p.avar) || bad(p.edf)) {
      return InvalidArgumentError(
          "Allan variance point " + std::to_string(i) +
          ": tau_s, avar and edf must be finite and > 0 (tau_s=" + std::to_string(p.tau_s) +
          ", avar=" + std::to_string(p.avar) + ", edf=" + std::to_string(p.edf) + ")");
    }
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      if (bad(Basis(j, p.tau_s)) || bad(p.avar / Basis(j, p.tau_s))) {
        return InvalidArgumentError("Allan variance point " + std::to_string(i) +
                                    ": tau_s or avar outside the representable range");
      }
    }
  }
  if (options.tau0_s > 0) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double m = points[i].tau_s / options.tau0_s;
      const double mr = std::round(m);
      if (!(mr >= 1) || std::abs(m - mr) > kWholeMultipleTolerance * mr ||
          2 * mr > static_cast<double>(options.n_phase_points - 1)) {
        return InvalidArgumentError(
            "Allan variance point " + std::to_string(i) +
            ": tau_s=" + std::to_string(points[i].tau_s) +
            " is not m·tau0_s with 1 <= m <= (M − 1)/2 (tau0_s=" + std::to_string(options.tau0_s) +
            ", M=" + std::to_string(options.n_phase_points) + ")");
      }
    }
  }
  std::vector<double> taus;
  for (const AvarPoint& p : points) taus.push_back(p.tau_s);
  std::sort(taus.begin(), taus.end());
  if (const auto dup = std::adjacent_find(taus.begin(), taus.end()); dup != taus.end()) {
    return InvalidArgumentError("duplicate averaging time tau_s=" + std::to_string(*dup) +
                                " in the Allan variance curve");
  }
  return Status::Ok();
}

Result<NoiseFitSummary> Fit(std::span<const AvarPoint> points, const NoiseFitOptions& options) {
  // The enabled terms are the parameters; a disabled term is held at 0.
  std::vector<int> terms;
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    if (options.enabled[static_cast<std::size_t>(j)]) terms.push_back(j);
  }
  const auto n = static_cast<Index>(points.size());
  const auto k = static_cast<Index>(terms.size());

  // Scales s_j = min_i avar_i / f_j(τ_i): the largest a_j for which term j alone stays at
  // or below the measured curve. The fit works in p_j = a_j / s_j, so every plausible
  // p_j is O(1) or less, whatever the units and however far apart (up to 20 orders of
  // magnitude) the five a_j are.
  VectorXd scale = VectorXd::Constant(k, std::numeric_limits<double>::infinity());
  ScaledCurve curve{MatrixXd(n, k), VectorXd(n), VectorXd(n), {}, {}};
  for (Index i = 0; i < n; ++i) {
    const AvarPoint& pt = points[static_cast<std::size_t>(i)];
    curve.avar[i] = pt.avar;
    curve.weight[i] = std::sqrt(pt.edf / 2.0);
    for (Index c = 0; c < k; ++c) {
      curve.design(i, c) = Basis(terms[static_cast<std::size_t>(c)], pt.tau_s);
      scale[c] = std::min(scale[c], pt.avar / curve.design(i, c));
    }
  }
  curve.design = curve.design * scale.asDiagonal();

  // Initial guess: NNLS of the linearised log residual w_i (model_i / avar_i − 1), i.e.
  // rows weighted by w_i / avar_i (relative error, as in nmayorov/allan-variance, plus the
  // EDF weights of the real objective). It is never all zero (A, b > 0). Its zeros start
  // held on the bound; the model is linear in p with a non-zero slope there, so the KKT
  // test in ActiveSetSolve releases any that should grow.
  VectorXd p =
      Nnls(curve.weight.cwiseQuotient(curve.avar).asDiagonal() * curve.design, curve.weight);
  NoiseFitSummary out;
  Mask at_bound = ActiveSetSolve(curve, options.max_iterations, p, out);
  IndexList free_cols = Where(at_bound, false);
  if (out.converged) NewtonPolish(curve, free_cols, p);
  if (options.tau0_s > 0 && out.converged) {
    // Generalised least squares from the independent fit: weights from the model just
    // fitted, refit, until the parameters settle (docs/methods.md §4).
    int iterations = out.iterations;
    for (int round = 0; round < options.gls_rounds; ++round) {
      std::array<double, kNumNoiseTerms> a{};
      for (Index c = 0; c < k; ++c) a[static_cast<std::size_t>(terms[c])] = scale[c] * p[c];
      VectorXd edf;
      if (!SetGlsWeights(points, options, a, curve, edf)) {
        out.message +=
            " Covariance of the Allan points not positive definite: points taken as independent.";
        curve.whiten.resize(0, 0);
        curve.offset.resize(0);
        break;
      }
      const VectorXd before = p;
      at_bound = ActiveSetSolve(curve, options.max_iterations, p, out);
      iterations += out.iterations;
      free_cols = Where(at_bound, false);
      if (!out.converged) break;
      NewtonPolish(curve, free_cols, p);
      out.generalized = true;
      out.gls_rounds = round + 1;
      out.model_edf.assign(edf.data(), edf.data() + edf.size());
      // Settled: no parameter moved by kGlsSettled of its standard uncertainty.
      const MatrixXd jac = curve.Jacobian(p);
      IndexList all(static_cast<std::size_t>(k));
      for (Index c = 0; c < k; ++c) all[static_cast<std::size_t>(c)] = c;
      const VectorXd sd = Covariance(jac, all).diagonal().cwiseSqrt();
      bool settled = true;
      for (Index c = 0; c < k; ++c) {
        if (std::isfinite(sd[c]) && std::abs(p[c] - before[c]) > kGlsSettled * sd[c])
          settled = false;
      }
      if (settled) break;
    }
    out.iterations = iterations;
    // The reported χ², covariance and EDFs are those of the weights at the final
    // parameters (a round that stopped at the cap used the previous round's).
    if (out.generalized) {
      std::array<double, kNumNoiseTerms> a{};
      for (Index c = 0; c < k; ++c) a[static_cast<std::size_t>(terms[c])] = scale[c] * p[c];
      VectorXd edf;
      if (SetGlsWeights(points, options, a, curve, edf)) {
        out.model_edf.assign(edf.data(), edf.data() + edf.size());
      }
    }
  }
  if (!((curve.design * p).array() > 0).all()) {  // LM rejects such steps: not expected
    return InternalError("noise fit: every noise term reached zero");
  }

  // Parameters on the bound are held (the constraint is active), so the covariance and
  // the degrees of freedom count the free ones only.
  out.chi2 = curve.Residuals(p).squaredNorm();
  out.dof = static_cast<int>(n - static_cast<Index>(free_cols.size()));
  out.reduced_chi2 = out.dof > 0 ? out.chi2 / out.dof : kNaN;
  out.covariance_scaled = out.dof > 0 && out.reduced_chi2 > 1.0;
  const double cov_factor = out.covariance_scaled ? out.reduced_chi2 : 1.0;
  const MatrixXd jac = curve.Jacobian(p);
  VectorXd var_p = VectorXd::Constant(k, kNaN);
  if (!free_cols.empty()) var_p(free_cols) = Covariance(jac, free_cols).diagonal();
  // A parameter on the bound: the curvature of the chi-square profile along it, i.e. its
  // marginal variance when freed alongside the free ones (so correlated terms may
  // compensate). Wider than the conditional 1/(J_jᵀJ_j), so the more cautious limit.
  for (Index c : Where(at_bound, true)) {
    IndexList with_c = free_cols;
    with_c.push_back(c);
    var_p[c] = Covariance(jac, with_c)(with_c.size() - 1, with_c.size() - 1);
  }

  std::array<double, kNumNoiseTerms> a{};  // variance-scale parameters, 0 when disabled
  int undetermined = 0;
  for (NoiseCoefficient& t : out.terms) {
    t.uncertainty = t.upper_limit = t.variance_scale_uncertainty = kNaN;
    t.dominant_tau_min_s = t.dominant_tau_max_s = kNaN;
  }
  for (Index c = 0; c < k; ++c) {
    const auto j = static_cast<std::size_t>(terms[static_cast<std::size_t>(c)]);
    NoiseCoefficient& t = out.terms[j];
    a[j] = scale[c] * p[c];
    const double sa = scale[c] * std::sqrt(var_p[c] * cov_factor);  // NaN stays NaN
    t.variance_scale = a[j];
    t.variance_scale_uncertainty = sa;
    t.at_lower_bound = at_bound[c];
    t.value = std::sqrt(a[j]);
    // Delta method σ_c = σ_a / (2c), capped at √σ_a: the two meet at c = √σ_a / 2, deep
    // in the region where the delta method has failed; at c = 0 the cap is the
    // coefficient whose variance scale is one standard uncertainty above zero.
    t.uncertainty = t.value > 0 ? std::min(sa / (2 * t.value), std::sqrt(sa)) : std::sqrt(sa);
    t.upper_limit = std::sqrt(a[j] + 2 * sa);
    if (std::isnan(sa)) ++undetermined;
  }

  // Dominance: the largest contribution at each measured τ. The log contributions are
  // lines of distinct slopes in ln τ, so each term dominates one contiguous range.
  for (const AvarPoint& pt : points) {
    int best = -1;
    double best_v = 0;
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      const double v = a[static_cast<std::size_t>(j)] * Basis(j, pt.tau_s);
      if (v > best_v) {
        best_v = v;
        best = j;
      }
    }
    if (best < 0) continue;
    NoiseCoefficient& t = out.terms[static_cast<std::size_t>(best)];
    t.dominant_tau_min_s =
        std::isnan(t.dominant_tau_min_s) ? pt.tau_s : std::min(t.dominant_tau_min_s, pt.tau_s);
    t.dominant_tau_max_s =
        std::isnan(t.dominant_tau_max_s) ? pt.tau_s : std::max(t.dominant_tau_max_s, pt.tau_s);
  }
  for (NoiseCoefficient& t : out.terms) {
    t.resolved = !t.at_lower_bound && t.variance_scale > 0 &&
                 std::isfinite(t.variance_scale_uncertainty) &&
                 t.variance_scale >= options.resolve_sigma * t.variance_scale_uncertainty &&
                 !std::isnan(t.dominant_tau_min_s);
  }
  if (undetermined > 0) {
    // Some combination of the enabled terms is free (typically fewer points than terms),
    // so the estimates depend on which terms the solver left at zero and the
    // uncertainties of the others are conditional on that choice.
    for (NoiseCoefficient& t : out.terms) t.resolved = false;
    out.message += " The " + std::to_string(n) + " points do not determine " +
                   std::to_string(undetermined) +
                   " of the enabled terms (uncertainty NaN); no term is reported as resolved.";
  }
  return out;
}

}  // namespace

std::string_view NoiseTermKey(NoiseTerm term) {
  switch (term) {
    case NoiseTerm::kQuantization:
      return "quantization";
    case NoiseTerm::kAngleRandomWalk:
      return "angle_random_walk";
    case NoiseTerm::kBiasInstability:
      return "bias_instability";
    case NoiseTerm::kRateRandomWalk:
      return "rate_random_walk";
    case NoiseTerm::kRateRamp:
      return "rate_ramp";
  }
  return "unknown";
}

Status NoiseFitOptions::Validate() const {
  if (!std::isfinite(resolve_sigma) || !(resolve_sigma > 0)) {
    return InvalidArgumentError("noise fit: resolve_sigma must be finite and > 0, got " +
                                std::to_string(resolve_sigma));
  }
  if (max_iterations < 1) {
    return InvalidArgumentError("noise fit: max_iterations must be >= 1, got " +
                                std::to_string(max_iterations));
  }
  if (std::none_of(enabled.begin(), enabled.end(), [](bool e) { return e; })) {
    return InvalidArgumentError("noise fit: at least one noise term must be enabled");
  }
  if (!std::isfinite(tau0_s) || tau0_s < 0) {
    return InvalidArgumentError("noise fit: tau0_s must be finite and >= 0, got " +
                                std::to_string(tau0_s));
  }
  if (tau0_s > 0 && (n_phase_points < 3 || gls_rounds < 1)) {
    return InvalidArgumentError(
        "noise fit: with tau0_s, n_phase_points must be >= 3 and gls_rounds >= 1, got " +
        std::to_string(n_phase_points) + " and " + std::to_string(gls_rounds));
  }
  return Status::Ok();
}

double NoiseTermAvar(NoiseTerm term, double coefficient, double tau_s) {
  return coefficient * coefficient * Basis(static_cast<int>(term), tau_s);
}

double NoiseModelAvar(const std::array<double, kNumNoiseTerms>& coefficients, double tau_s) {
  double sum = 0;
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    sum +=
        NoiseTermAvar(static_cast<NoiseTerm>(j), coefficients[static_cast<std::size_t>(j)], tau_s);
  }
  return sum;
}

Result<NoiseFitSummary> FitAllanNoise(std::span<const AvarPoint> points,
                                      const NoiseFitOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  GYROCAL_RETURN_IF_ERROR(ValidatePoints(points, options));
  // Third-party code (Ceres, Eigen, the standard library) may throw; nothing escapes.
  try {
    return Fit(points, options);
  } catch (const std::bad_alloc&) {
    return ResourceExhaustedError("noise fit: out of memory");
  } catch (const std::exception& e) {
    return InternalError(std::string("noise fit: ") + e.what());
  }
}

}  // namespace gyrocal::analysis
