// The linear least-squares machinery of the multi-position fit (multiposition_internal.h).
#include <ceres/ceres.h>

#include <cmath>
#include <limits>
#include <memory>

#include "multiposition_internal.h"

namespace gyrocal::analysis::mp_internal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Column norms of X; zero columns get 1 so the scaling stays finite (the column still
// shows up as a zero singular value).
Eigen::VectorXd ColumnScale(const Eigen::MatrixXd& X) {
  Eigen::VectorXd d(X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    const double n = X.col(j).norm();
    d(j) = n > 0 ? 1.0 / n : 1.0;
  }
  return d;
}

// One position and axis: r = (x·θ − y)/σ. Linear, so the Jacobian x/σ is exact.
class LinearRowCost final : public ceres::CostFunction {
 public:
  LinearRowCost(Eigen::VectorXd x, double y, double sigma)
      : x_(std::move(x)), y_(y), w_(1 / sigma) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(x_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    double s = 0;
    for (Eigen::Index j = 0; j < x_.size(); ++j) s += x_(j) * parameters[0][j];
    residuals[0] = (s - y_) * w_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (Eigen::Index j = 0; j < x_.size(); ++j) jacobians[0][j] = x_(j) * w_;
    }
    return true;
  }

 private:
  Eigen::VectorXd x_;
  double y_;
  double w_;
};

}  // namespace

RankReport AnalyzeRank(const Eigen::MatrixXd& X, double relative_threshold) {
  const Eigen::VectorXd d = ColumnScale(X);
  const Eigen::MatrixXd Xs = X * d.asDiagonal();
  // Full V even when n < p, so every direction gets a singular value (0 beyond n).
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Xs, Eigen::ComputeFullV);
  const Eigen::Index p = X.cols();
  Eigen::VectorXd sv = Eigen::VectorXd::Zero(p);
  sv.head(svd.singularValues().size()) = svd.singularValues();
  const double smax = sv.size() > 0 ? sv(0) : 0;
  RankReport r;
  r.relative_singular_values = smax > 0 ? Eigen::VectorXd(sv / smax) : sv;
  for (Eigen::Index i = 0; i < p; ++i) {
    if (r.relative_singular_values(i) > relative_threshold) ++r.rank;
  }
  const Eigen::Index k = p - r.rank;
  r.null_directions.resize(p, k);
  r.null_singular_values.resize(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    // Back to parameter units: Xs·v = 0 ⇔ X·(D·v) = 0.
    Eigen::VectorXd v = d.asDiagonal() * svd.matrixV().col(r.rank + i);
    Eigen::Index imax = 0;
    v.cwiseAbs().maxCoeff(&imax);
    v /= v(imax);  // sign fixed too: the largest component is +1
    // Components at rounding level are exact zeros of the direction.
    for (Eigen::Index j = 0; j < p; ++j) {
      if (std::abs(v(j)) < 1e-12) v(j) = 0;
    }
    r.null_directions.col(i) = v;
    r.null_singular_values(i) = r.relative_singular_values(r.rank + i);
  }
  return r;
}

AxisSolution SolveDirect(const AxisProblem& pr) {
  const Eigen::Index n = pr.X.rows(), p = pr.X.cols();
  const Eigen::VectorXd w = pr.sigma.cwiseInverse();  // 1/σ
  const Eigen::VectorXd d = ColumnScale(pr.X);
  const Eigen::MatrixXd A = w.asDiagonal() * pr.X * d.asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sinv = svd.singularValues().cwiseInverse();
  // θ = D·V·Σ⁻¹·Uᵀ·diag(w)·y: the weighted LS estimator as an explicit linear map.
  AxisSolution s;
  s.estimator = d.asDiagonal() * svd.matrixV() * sinv.asDiagonal() * svd.matrixU().transpose() *
                w.asDiagonal();
  s.theta = s.estimator * pr.y;
  const Eigen::MatrixXd dv = d.asDiagonal() * svd.matrixV();
  s.unscaled_covariance = dv * sinv.cwiseAbs2().asDiagonal() * dv.transpose();
  s.residual = pr.y - pr.X * s.theta;
  s.rss = s.residual.squaredNorm();
  s.chi2 = s.residual.cwiseProduct(w).squaredNorm();
  s.dof = static_cast<int>(n - p);
  s.residual_sigma = kNaN;
  s.covariance = s.unscaled_covariance;
  if (!pr.sigma_known) {
    // Unknown σ: the residual variance stands in for it (σ² estimated with n − p dof).
    s.residual_sigma = s.dof > 0 ? std::sqrt(s.rss / s.dof) : kNaN;
    s.covariance *= s.residual_sigma * s.residual_sigma;
  }
  if (pr.stop_covariance.size() > 0) {
    // Correlated stops (docs/methods.md §9.5): the sandwich of the estimator's linear map.
    s.covariance = s.estimator * pr.stop_covariance * s.estimator.transpose();
  }
  return s;
}

Result<std::vector<Eigen::VectorXd>> SolveWithCeres(const std::vector<AxisProblem>& problems,
                                                    SolverSummary* summary) {
  std::vector<Eigen::VectorXd> params;
  params.reserve(problems.size());
  for (const AxisProblem& pr : problems) params.push_back(pr.start);
  ceres::Problem problem;
  for (std::size_t k = 0; k < problems.size(); ++k) {
    const AxisProblem& pr = problems[k];
    for (Eigen::Index i = 0; i < pr.X.rows(); ++i) {
      problem.AddResidualBlock(new LinearRowCost(pr.X.row(i).transpose(), pr.y(i), pr.sigma(i)),
                               nullptr, params[k].data());
    }
  }
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // A huge initial radius makes the first LM step the Gauss–Newton step, which solves a
  // linear problem exactly; the next iteration then sees no further decrease.
  o.initial_trust_region_radius = 1e16;
  o.max_trust_region_radius = 1e32;
  o.max_num_iterations = 20;
  o.function_tolerance = 1e-15;
  o.gradient_tolerance = 1e-30;
  o.parameter_tolerance = 1e-15;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary s;
  ceres::Solve(o, &problem, &s);
  summary->converged = s.termination_type == ceres::CONVERGENCE;
  summary->iterations = static_cast<int>(s.iterations.size()) - 1;  // iteration 0 = start
  summary->termination =
      std::string(ceres::TerminationTypeToString(s.termination_type)) + ": " + s.message;
  summary->initial_cost = s.initial_cost;
  summary->final_cost = s.final_cost;
  if (!summary->converged) {
    return InternalError("multi-position fit: Ceres did not converge (" + summary->termination +
                         ")");
  }
  return params;
}

}  // namespace gyrocal::analysis::mp_internal
