// Internals of the multi-position fit shared by multiposition*.cc and their tests: one
// weighted linear least-squares problem per sensor axis, its rank analysis, the direct
// (SVD) solution with covariance and estimator matrix, and the Ceres solve.
// Not installed; not a public API.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "gyrocal/analysis/multiposition.h"

namespace gyrocal::analysis::mp_internal {

// y ≈ X·θ with independent errors of standard deviation sigma (per row).
struct AxisProblem {
  std::string sensor;              // "accelerometer" or "gyro"
  int axis = 0;                    // 0..2
  std::vector<std::string> names;  // parameter names, JSON paths ("gyro.bias_dph[0]")
  Eigen::MatrixXd X;               // n × p
  Eigen::VectorXd y;               // n: mean outputs minus any fixed model terms
  Eigen::VectorXd sigma;           // n, > 0; ones when not known
  bool sigma_known = false;        // false: covariance scaled by the residual variance
  SigmaSource sigma_source = SigmaSource::kResiduals;
  Eigen::VectorXd start;  // p: the nominal parameters (Ceres' start)
  // n × n covariance of y from the channel's noise model (stop_noise.h); empty: none. With
  // it the solution's covariance is the sandwich A·Σ·Aᵀ.
  Eigen::MatrixXd stop_covariance;
};

struct RankReport {
  int rank = 0;
  Eigen::VectorXd relative_singular_values;  // descending, σ_i/σ_max of the scaled design
  // p × (p − rank): directions δθ (parameter units) with X·δθ ≈ 0, max |component| = 1,
  // the right singular vectors of the unidentifiable singular values.
  Eigen::MatrixXd null_directions;
  Eigen::VectorXd null_singular_values;  // their relative singular values
};

// Rank of X with its columns scaled to unit Euclidean length (so the threshold does not
// depend on parameter units); a zero column counts as one unidentifiable direction.
RankReport AnalyzeRank(const Eigen::MatrixXd& X, double relative_threshold);

struct AxisSolution {
  Eigen::VectorXd theta;  // p
  // p × p: A·Σ·Aᵀ with a stop covariance Σ; else (scaled by s² when sigma is not known).
  Eigen::MatrixXd covariance;
  // p × p covariance with the given σ (or unit σ), before any residual scaling.
  Eigen::MatrixXd unscaled_covariance;
  Eigen::MatrixXd estimator;  // p × n: θ = estimator·y for this problem's weights
  Eigen::VectorXd residual;   // y − X·θ
  double chi2 = 0;            // Σ (r/σ)²
  double rss = 0;             // Σ r²
  int dof = 0;                // n − p
  double residual_sigma = 0;  // s = sqrt(rss/dof) when !sigma_known (NaN at dof 0), else NaN
};

// Weighted least squares by SVD of diag(1/σ)·X·D (D: column scaling). X must have full
// column rank (CHECKed via the caller's AnalyzeRank).
AxisSolution SolveDirect(const AxisProblem& problem);

// Solves every problem in one Ceres problem (Levenberg–Marquardt, dense QR, analytic
// Jacobian) from problem.start. The parameters, in problem order.
Result<std::vector<Eigen::VectorXd>> SolveWithCeres(const std::vector<AxisProblem>& problems,
                                                    SolverSummary* summary);

}  // namespace gyrocal::analysis::mp_internal
