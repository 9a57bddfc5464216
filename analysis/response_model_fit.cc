// Start values and the Ceres fit of one response-model candidate.
#include <ceres/ceres.h>

#include <algorithm>
#include <limits>

#include "response_model_internal.h"

namespace gyrocal::analysis::response_internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ScalarOf(double v) { return v; }
template <int N>
double ScalarOf(const ceres::Jet<double, N>& v) {
  return v.a;
}

template <int NP>
struct LogResidual {
  double f_hz, ln_s, lag_rad, w_mag, w_phase;

  template <typename T>
  bool operator()(const T* x, T* r) const {
    T ln_mag, lag;
    ModelLogFixed<NP>(x, f_hz, &ln_mag, &lag);
    r[0] = w_mag * (ln_s - ln_mag);
    T d = lag_rad - lag;  // measured − model
    // Whole turns are no error: remove them (a constant, so derivatives are unchanged).
    d -= kTwoPi * std::round(ScalarOf(d) / kTwoPi);
    r[1] = w_phase * d;
    return true;
  }
};

// Weighted LS line y = a + b·x over points [0, m).
void Line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w,
          std::size_t m, double* a, double* b) {
  double sw = 0, sx = 0, sy = 0;
  for (std::size_t i = 0; i < m; ++i) {
    sw += w[i] * w[i];
    sx += w[i] * w[i] * x[i];
    sy += w[i] * w[i] * y[i];
  }
  const double mx = sx / sw, my = sy / sw;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < m; ++i) {
    sxx += w[i] * w[i] * (x[i] - mx) * (x[i] - mx);
    sxy += w[i] * w[i] * (x[i] - mx) * (y[i] - my);
  }
  *b = sxx > 0 ? sxy / sxx : 0;
  *a = my - *b * mx;
}

// Levy's linear LS on 1/G = a0 − a2ω² + j·a1ω, G = H·e^{sτ}, each equation weighted by
// |G| (so its error is relative). Returns {ln S0, f_n, ζ, τ} or empty when the
// coefficients are not those of a damped 2nd-order low-pass.
std::vector<double> Levy(const Data& d, double tau_s) {
  const std::size_t n = d.size();
  const double w_max = kTwoPi * d.f_hz.back();
  Eigen::MatrixXd a(n, 2);
  Eigen::VectorXd y(n);
  double num1 = 0, den1 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = kTwoPi * d.f_hz[i], s = std::exp(d.ln_s[i]);
    const double ph = d.lag_rad[i] - w * tau_s;  // lag of G
    const double re = std::cos(ph) / s, im = std::sin(ph) / s;
    a(i, 0) = s;
    a(i, 1) = -s * (w / w_max) * (w / w_max);
    y(i) = s * re;
    num1 += s * s * w * im;
    den1 += s * s * w * w;
  }
  const Eigen::Vector2d c = a.colPivHouseholderQr().solve(y);
  const double a0 = c(0), a2 = c(1) / (w_max * w_max), a1 = num1 / den1;
  if (!(a0 > 0) || !(a2 > 0) || !(a1 > 0)) return {};
  const double wn = std::sqrt(a0 / a2);
  const double zeta = std::clamp(a1 * wn / (2 * a0), 1e-3, 10.0);
  return {-std::log(a0), wn / kTwoPi, zeta, tau_s};
}

}  // namespace

double Chi2(const Data& d, ResponseModelKind kind, const std::vector<double>& x) {
  double chi2 = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    double ln_mag = 0, lag = 0;
    ModelLog(kind, x.data(), d.f_hz[i], &ln_mag, &lag);
    const double rm = d.w_mag[i] * (d.ln_s[i] - ln_mag);
    const double rp = d.w_phase[i] * WrapRad(d.lag_rad[i] - lag);
    chi2 += rm * rm + rp * rp;
  }
  return chi2;
}

double PhaseSlopeDelay(Data& d) {
  const std::size_t m = std::max<std::size_t>(2, (d.size() + 2) / 3);
  std::vector<double> w_rad(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) w_rad[i] = kTwoPi * d.f_hz[i];
  double a = 0, b = 0;
  Line(w_rad, d.lag_rad, d.w_phase, m, &a, &b);
  // A causal response has ≈ 0 lag at f → 0: an intercept near a whole turn means the
  // first point was given on another branch.
  const double turns = std::round(a / kTwoPi);
  if (turns != 0) {
    for (double& v : d.lag_rad) v -= kTwoPi * turns;
  }
  return b;
}

std::vector<double> DelayStart(const Data& d) {
  std::vector<double> w_rad(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) w_rad[i] = kTwoPi * d.f_hz[i];
  double sw = 0, sl = 0, num = 0, den = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    sw += d.w_mag[i] * d.w_mag[i];
    sl += d.w_mag[i] * d.w_mag[i] * d.ln_s[i];
    const double wp2 = d.w_phase[i] * d.w_phase[i];
    num += wp2 * w_rad[i] * d.lag_rad[i];
    den += wp2 * w_rad[i] * w_rad[i];
  }
  return {sl / sw, num / den};
}

std::vector<std::vector<double>> LowPassStarts(const Data& d, double tau_g0_s) {
  std::vector<std::vector<double>> starts;
  // τ_g0 = τ + 2ζ/ω_n: the pure delay lies somewhere in [0, τ_g0]; scan it.
  std::vector<double> best;
  double best_chi2 = std::numeric_limits<double>::infinity();
  constexpr int kScan = 16;
  for (int j = 0; j <= kScan; ++j) {
    std::vector<double> x = Levy(d, tau_g0_s * j / kScan);
    if (x.empty()) continue;
    const double c = Chi2(d, ResponseModelKind::kLowPass2Delay, x);
    if (c < best_chi2) {
      best_chi2 = c;
      best = x;
    }
  }
  if (!best.empty()) starts.push_back(best);
  // Roll-off beyond the band: f_n = 3·f_max, ζ = 0.7, τ = τ_g0 − 2ζ/ω_n.
  const std::vector<double> delay = DelayStart(d);
  const double fn = 3 * d.f_hz.back();
  starts.push_back({delay[0], fn, 0.7, tau_g0_s - 2 * 0.7 / (kTwoPi * fn)});
  return starts;
}

CandidateFit FitCandidate(const Data& d, ResponseModelKind kind,
                          const std::vector<std::vector<double>>& starts, int max_iterations) {
  const int np = NumParameters(kind);
  CandidateFit best;
  best.kind = kind;
  best.chi2 = std::numeric_limits<double>::infinity();
  for (const std::vector<double>& x0 : starts) {
    std::vector<double> x = x0;
    ceres::Problem problem;
    for (std::size_t i = 0; i < d.size(); ++i) {
      ceres::CostFunction* cost = nullptr;
      if (np == 2) {
        cost = new ceres::AutoDiffCostFunction<LogResidual<2>, 2, 2>(
            new LogResidual<2>{d.f_hz[i], d.ln_s[i], d.lag_rad[i], d.w_mag[i], d.w_phase[i]});
      } else {
        cost = new ceres::AutoDiffCostFunction<LogResidual<4>, 2, 4>(
            new LogResidual<4>{d.f_hz[i], d.ln_s[i], d.lag_rad[i], d.w_mag[i], d.w_phase[i]});
      }
      problem.AddResidualBlock(cost, nullptr, x.data());
    }
    double lo[4] = {}, hi[4] = {};
    if (kind == ResponseModelKind::kLowPass2Delay) {
      lo[1] = d.f_hz.front() / 1000;
      hi[1] = d.f_hz.back() * 1000;
      lo[2] = 1e-4;
      hi[2] = 20;
      x[1] = std::clamp(x[1], lo[1], hi[1]);
      x[2] = std::clamp(x[2], lo[2], hi[2]);
      for (int j = 1; j <= 2; ++j) {
        problem.SetParameterLowerBound(x.data(), j, lo[j]);
        problem.SetParameterUpperBound(x.data(), j, hi[j]);
      }
    }
    ceres::Solver::Options opt;
    opt.linear_solver_type = ceres::DENSE_QR;
    opt.max_num_iterations = max_iterations;
    opt.function_tolerance = 1e-15;
    opt.gradient_tolerance = 1e-16;
    opt.parameter_tolerance = 1e-14;
    opt.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(opt, &problem, &summary);
    const double chi2 = 2 * summary.final_cost;  // Ceres' cost is ½Σr²
    if (!(chi2 < best.chi2)) continue;
    best.x = x;
    best.chi2 = chi2;
    best.converged = summary.termination_type == ceres::CONVERGENCE;
    best.message = summary.message;
    best.at_bound = false;
    if (kind == ResponseModelKind::kLowPass2Delay) {
      for (int j = 1; j <= 2; ++j) {
        best.at_bound |= x[j] <= lo[j] * (1 + 1e-6) || x[j] >= hi[j] * (1 - 1e-6);
      }
    }
    // (JᵀWJ)⁻¹ at the solution (the residuals are already weighted).
    ceres::CRSMatrix crs;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr, nullptr, &crs);
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r) {
      for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) j(r, crs.cols[k]) = crs.values[k];
    }
    // Columns scaled to unit norm first: the parameters differ by many decades in size.
    Eigen::VectorXd norm = j.colwise().norm().transpose();
    for (int c = 0; c < np; ++c) norm(c) = norm(c) > 0 ? norm(c) : 1.0;
    const Eigen::MatrixXd js = j * norm.cwiseInverse().asDiagonal();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(js, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::VectorXd sv = svd.singularValues();
    if (sv(np - 1) > 1e-10 * sv(0)) {
      const Eigen::MatrixXd v = norm.cwiseInverse().asDiagonal() * svd.matrixV();
      best.cov = v * sv.cwiseInverse().cwiseAbs2().asDiagonal() * v.transpose();
    } else {
      best.cov = Eigen::MatrixXd::Constant(np, np, kNaN);
    }
  }
  return best;
}

}  // namespace gyrocal::analysis::response_internal
