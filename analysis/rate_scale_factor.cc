#include "gyrocal/analysis/rate_scale_factor.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace gyrocal::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPpm = 1e6;
constexpr double kPercent = 100.0;

// Pivots of the column-scaled polynomial design below this fraction of the largest one
// count as zero: terms that nearly collinear would have their uncertainties amplified
// by more than 1e10, which no rate set worth fitting produces (exactly collinear terms
// leave pivots of order n·eps ≈ 1e-14).
constexpr double kRankThreshold = 1e-10;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// Steps at one rate. Steps of different sign are never the same rate; within a sign a
// group holds the steps within same_rate_tolerance_dps of its smallest rate.
struct RateGroup {
  double rate_dps = 0;          // mean of the members' rates
  std::vector<size_t> members;  // step indices, input order
  bool zero = false;            // all members at Ω = 0 exactly
};

int Sign(double x) { return (x > 0) - (x < 0); }

std::vector<RateGroup> GroupRates(std::span<const RateStep> steps, double tol_dps) {
  std::vector<size_t> order(steps.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return steps[a].rate_dps < steps[b].rate_dps; });
  std::vector<RateGroup> groups;
  double first_dps = 0;
  for (size_t i : order) {
    const double r = steps[i].rate_dps;
    if (groups.empty() || Sign(r) != Sign(first_dps) || r - first_dps > tol_dps) {
      groups.push_back({.rate_dps = 0, .members = {}, .zero = r == 0});
      first_dps = r;
    }
    groups.back().members.push_back(i);
  }
  for (RateGroup& g : groups) {
    double sum = 0;
    for (size_t i : g.members) sum += steps[i].rate_dps;
    g.rate_dps = sum / static_cast<double>(g.members.size());
  }
  return groups;
}

// Number of distinct |Ω| values (0 included) among the groups.
int DistinctMagnitudes(const std::vector<RateGroup>& groups, double tol_dps, bool count_zero) {
  std::vector<double> mags;
  for (const RateGroup& g : groups) {
    if (count_zero || !g.zero) mags.push_back(std::abs(g.rate_dps));
  }
  std::sort(mags.begin(), mags.end());
  int count = 0;
  double first = 0;
  for (double m : mags) {
    if (count == 0 || m - first > tol_dps) {
      ++count;
      first = m;
    }
  }
  return count;
}

struct MeanStd {
  double mean = 0;
  double std = 0;  // sample (n − 1)
};

MeanStd SampleMeanStd(const std::vector<double>& x) {
  const double n = static_cast<double>(x.size());
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  double ss = 0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return {mean, std::sqrt(ss / (n - 1))};
}

// Mean of (U_i − b)/Ω_i over the group: the sensitivity with the bias removed.
double MeanSensitivity(std::span<const RateStep> steps, const RateGroup& g, double bias) {
  double sum = 0;
  for (size_t i : g.members) sum += (steps[i].output - bias) / steps[i].rate_dps;
  return sum / static_cast<double>(g.members.size());
}

std::vector<PerRateAsymmetry> PerRateAsymmetries(std::span<const RateStep> steps,
                                                 const std::vector<RateGroup>& groups,
                                                 double tol_dps, double bias,
                                                 std::vector<std::string>& warnings) {
  std::vector<PerRateAsymmetry> out;
  std::vector<bool> used(groups.size(), false);
  for (const RateGroup& pos : groups) {  // ascending, so output is ascending in |Ω|
    if (pos.rate_dps <= 0) continue;
    // The negative group nearest in magnitude, within tolerance.
    const RateGroup* neg = nullptr;
    size_t neg_index = 0;
    for (size_t j = 0; j < groups.size(); ++j) {
      const double d = std::abs(-groups[j].rate_dps - pos.rate_dps);
      if (groups[j].rate_dps < 0 && !used[j] && d <= tol_dps &&
          (neg == nullptr || d < std::abs(-neg->rate_dps - pos.rate_dps))) {
        neg = &groups[j];
        neg_index = j;
      }
    }
    if (neg == nullptr) continue;
    used[neg_index] = true;
    const double s_pos = MeanSensitivity(steps, pos, bias);
    const double s_neg = MeanSensitivity(steps, *neg, bias);
    const double mean = (s_pos + s_neg) / 2;
    const double rate_dps = (pos.rate_dps - neg->rate_dps) / 2;
    if (mean == 0) {
      warnings.push_back("per-rate asymmetry at " + Num(rate_dps) +
                         " deg/s is undefined: S(+rate) + S(-rate) = 0");
      continue;
    }
    out.push_back(
        {.rate_dps = rate_dps, .value = kPercent * std::abs(s_pos - s_neg) / std::abs(mean)});
  }
  return out;
}

std::vector<RateRepeatability> Repeatabilities(std::span<const RateStep> steps,
                                               const std::vector<RateGroup>& groups) {
  std::vector<RateRepeatability> out;
  for (const RateGroup& g : groups) {  // ascending Ω
    if (g.members.size() < 2) continue;
    std::vector<double> u, s;
    for (size_t i : g.members) {
      u.push_back(steps[i].output);
      if (!g.zero) s.push_back(steps[i].output / steps[i].rate_dps);
    }
    const MeanStd mu = SampleMeanStd(u);
    RateRepeatability r{.rate_dps = g.rate_dps,
                        .repeats = static_cast<int>(g.members.size()),
                        .output_mean = mu.mean,
                        .output_std = mu.std,
                        .sensitivity_std_ppm = std::nullopt};
    if (!g.zero) {
      const MeanStd ms = SampleMeanStd(s);
      if (ms.mean != 0) r.sensitivity_std_ppm = kPpm * ms.std / std::abs(ms.mean);
    }
    out.push_back(r);
  }
  return out;
}

struct Term {
  const char* name;
  bool even;  // function of |Ω| only
  double (*f)(double);
};

Result<PolynomialFit> FitPolynomial(std::span<const RateStep> steps,
                                    const std::vector<RateGroup>& groups,
                                    const RateScaleFactorOptions& options,
                                    std::vector<std::string>& warnings) {
  std::vector<Term> terms = {{"bias", true, [](double) { return 1.0; }},
                             {"k1", false, [](double w) { return w; }}};
  if (options.poly_abs) terms.push_back({"k_abs", true, [](double w) { return std::abs(w); }});
  if (options.poly_square) terms.push_back({"k2", true, [](double w) { return w * w; }});
  if (options.poly_cube) terms.push_back({"k3", false, [](double w) { return w * w * w; }});

  const int n = static_cast<int>(steps.size());
  const int p = static_cast<int>(terms.size());
  const int n_rates = static_cast<int>(groups.size());
  std::string names, even_names;
  int n_even = 0;
  for (const Term& t : terms) {
    names += (names.empty() ? "" : ", ") + std::string(t.name);
    if (t.even) even_names += (n_even++ == 0 ? "" : ", ") + std::string(t.name);
  }
  const std::string model = "polynomial model (" + names + ")";
  if (p > n_rates) {
    return InvalidArgumentError(model + " has " + std::to_string(p) + " terms but the steps have " +
                                "only " + std::to_string(n_rates) + " distinct rates; it needs " +
                                "at least " + std::to_string(p) +
                                " distinct rates (add rates or drop terms)");
  }
  // Necessary conditions, checked first for a precise message: the even columns take
  // one value per distinct |Ω|, the odd ones one value (up to sign) per nonzero |Ω|.
  const double tol = options.same_rate_tolerance_dps;
  const int n_mag = DistinctMagnitudes(groups, tol, /*count_zero=*/true);
  const int n_mag_nonzero = DistinctMagnitudes(groups, tol, /*count_zero=*/false);
  if (n_even > n_mag) {
    return InvalidArgumentError(model + ": its " + std::to_string(n_even) + " even terms (" +
                                even_names + ") need at least " + std::to_string(n_even) +
                                " distinct |rate| values, got " + std::to_string(n_mag) +
                                "; add rate magnitudes or drop terms");
  }
  if (p - n_even > n_mag_nonzero) {
    return InvalidArgumentError(model + ": its odd terms k1, k3 need at least 2 distinct " +
                                "nonzero |rate| values, got " + std::to_string(n_mag_nonzero) +
                                "; add rate magnitudes or drop k3");
  }
  const bool has_pos = groups.back().rate_dps > 0;
  const bool has_neg = groups.front().rate_dps < 0;
  if (options.poly_abs && !(has_pos && has_neg)) {
    return InvalidArgumentError(model + ": k_abs cannot be told from k1 without steps in both " +
                                "directions; add " + (has_pos ? "negative" : "positive") +
                                " rates or set poly_abs = false");
  }

  // Columns scaled to unit length: the QR is then independent of the units and of the
  // rate range, and the condition number says how well these rates separate the terms.
  Eigen::MatrixXd a(n, p);
  Eigen::VectorXd u(n);
  for (int i = 0; i < n; ++i) {
    u(i) = steps[i].output;
    for (int j = 0; j < p; ++j) a(i, j) = terms[j].f(steps[i].rate_dps);
  }
  const Eigen::VectorXd col_norm = a.colwise().norm().transpose();
  for (int j = 0; j < p; ++j) a.col(j) /= col_norm(j);

  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(n, p);
  qr.setThreshold(kRankThreshold);
  qr.compute(a);
  if (qr.rank() < p) {
    return InvalidArgumentError(model + " cannot be separated by these rates (design rank " +
                                std::to_string(qr.rank()) + " of " + std::to_string(p) +
                                "); add distinct rates in both directions or drop terms");
  }
  const Eigen::VectorXd beta = qr.solve(u);
  const Eigen::VectorXd resid = u - a * beta;
  const double ssr = resid.squaredNorm();

  const Eigen::MatrixXd r = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd r_inv =
      r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(r).singularValues();

  PolynomialFit fit;
  fit.dof = n - p;
  fit.residual_rms = std::sqrt(ssr / n);
  fit.condition_number = sv(0) / sv(p - 1);
  const double s2 = fit.dof > 0 ? ssr / fit.dof : kNaN;
  if (fit.dof == 0) {
    warnings.push_back(
        model + ": " + std::to_string(n) + " steps for " + std::to_string(p) +
        " terms leave no residual degrees of freedom; term uncertainties are not defined "
        "(null)");
  }
  // cov(β) = s²·(AᵀA)⁻¹ = s²·P R⁻¹R⁻ᵀ Pᵀ; position k of A·P is column perm(k) of A.
  std::vector<double> var(p);
  const auto& perm = qr.colsPermutation().indices();
  for (int k = 0; k < p; ++k) var[perm(k)] = s2 * r_inv.row(k).squaredNorm();
  for (int j = 0; j < p; ++j) {
    fit.terms.push_back({.name = terms[j].name,
                         .value = beta(j) / col_norm(j),
                         .uncertainty = std::sqrt(var[j]) / col_norm(j)});
  }
  if (options.poly_abs) {
    const double k1 = fit.terms[1].value;
    if (k1 != 0) {
      fit.asymmetry_ppm = kPpm * 2 * fit.terms[2].value / k1;
    } else {
      warnings.push_back(model + ": k1 = 0, so the asymmetry 2*k_abs/k1 is undefined");
    }
  }
  return fit;
}

// K₊, K₋ and b of one joint least-squares fit U = K₊·Ω₊ + K₋·Ω₋ + b (Ω₊ = Ω for
// positive steps, else 0; Ω₋ likewise), with their covariance s²(AᵀA)⁻¹, s² from the
// n − 3 residual degrees of freedom (docs/methods.md §5). Empty when the three columns are
// not independent: steps in one direction only, or one |Ω| per direction and no zero-rate
// step (K₊ − K₋ is then confounded with b).
struct JointFit {
  double k_pos = 0, k_neg = 0, bias = 0;
  double var_pos = kNaN, var_neg = kNaN, cov_pos_neg = kNaN;  // NaN when dof = 0
  int dof = 0;
  // From the steps' noise (HaveStepNoise) rather than the residuals; then the rows of A⁺
  // for K₊ and K₋ (their coefficients on each U_i), for the dof.
  bool propagated = false;
  std::vector<double> pinv_pos, pinv_neg;
};

// Every step states the noise of its mean (RateStep::standard_error).
bool HaveStepNoise(std::span<const RateStep> steps) {
  return std::ranges::all_of(steps, [](const RateStep& s) {
    return s.standard_error > 0 && std::isfinite(s.standard_error) && s.standard_error_dof > 0;
  });
}

// Welch–Satterthwaite dof of y = Σ c_i U_i with u(U_i) = standard_error_i.
double PropagatedDof(std::span<const RateStep> steps, const std::vector<double>& c) {
  double var = 0, den = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const double v = c[i] * c[i] * steps[i].standard_error * steps[i].standard_error;
    var += v;
    if (std::isfinite(steps[i].standard_error_dof)) den += v * v / steps[i].standard_error_dof;
  }
  return den > 0 ? var * var / den : std::numeric_limits<double>::infinity();
}

std::optional<JointFit> FitJoint(std::span<const RateStep> steps) {
  const int n = static_cast<int>(steps.size());
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd u(n);
  for (int i = 0; i < n; ++i) {
    const double w = steps[i].rate_dps;
    a(i, 0) = w > 0 ? w : 0;
    a(i, 1) = w < 0 ? w : 0;
    a(i, 2) = 1;
    u(i) = steps[i].output;
  }
  const Eigen::VectorXd col_norm = a.colwise().norm().transpose();
  if ((col_norm.array() == 0).any()) return std::nullopt;
  for (int j = 0; j < 3; ++j) a.col(j) /= col_norm(j);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(n, 3);
  qr.setThreshold(kRankThreshold);
  qr.compute(a);
  if (qr.rank() < 3) return std::nullopt;
  const Eigen::VectorXd beta = qr.solve(u);
  const double ssr = (u - a * beta).squaredNorm();
  JointFit f;
  f.k_pos = beta(0) / col_norm(0);
  f.k_neg = beta(1) / col_norm(1);
  f.bias = beta(2) / col_norm(2);
  f.dof = n - 3;
  if (HaveStepNoise(steps)) {
    // The rows of the pseudo-inverse A⁺ = R⁻¹Qᵀ (scaled columns): β = A⁺u, so
    // cov(β) = A⁺ diag(σ_i²) A⁺ᵀ, whatever the residuals hold.
    const Eigen::MatrixXd pinv = qr.solve(Eigen::MatrixXd::Identity(n, n));
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double v = steps[i].standard_error * steps[i].standard_error;
      cov += v * pinv.col(i) * pinv.col(i).transpose();
    }
    f.var_pos = cov(0, 0) / (col_norm(0) * col_norm(0));
    f.var_neg = cov(1, 1) / (col_norm(1) * col_norm(1));
    f.cov_pos_neg = cov(0, 1) / (col_norm(0) * col_norm(1));
    f.propagated = true;
    f.pinv_pos.resize(n);
    f.pinv_neg.resize(n);
    for (int i = 0; i < n; ++i) {
      f.pinv_pos[i] = pinv(0, i) / col_norm(0);
      f.pinv_neg[i] = pinv(1, i) / col_norm(1);
    }
  } else if (f.dof > 0) {
    // (AᵀA)⁻¹ of the scaled columns from R: P R⁻¹ R⁻ᵀ Pᵀ.
    const Eigen::Matrix3d r = qr.matrixR().topLeftCorner(3, 3).triangularView<Eigen::Upper>();
    const Eigen::Matrix3d r_inv =
        r.triangularView<Eigen::Upper>().solve(Eigen::Matrix3d::Identity());
    const Eigen::Matrix3d perm = qr.colsPermutation() * Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d cov = (ssr / f.dof) * perm * r_inv * r_inv.transpose() * perm.transpose();
    f.var_pos = cov(0, 0) / (col_norm(0) * col_norm(0));
    f.var_neg = cov(1, 1) / (col_norm(1) * col_norm(1));
    f.cov_pos_neg = cov(0, 1) / (col_norm(0) * col_norm(1));
  }
  return f;
}

}  // namespace

Status RateScaleFactorOptions::Validate() const {
  if (!std::isfinite(same_rate_tolerance_dps) || same_rate_tolerance_dps < 0) {
    return InvalidArgumentError("same_rate_tolerance_dps must be finite and >= 0, got " +
                                Num(same_rate_tolerance_dps));
  }
  if (!std::isfinite(reference_rate_rel_uncertainty) || reference_rate_rel_uncertainty < 0 ||
      reference_rate_rel_uncertainty >= 1) {
    return InvalidArgumentError(
        "reference_rate_rel_uncertainty must be in [0, 1) (a relative standard uncertainty), "
        "got " +
        Num(reference_rate_rel_uncertainty));
  }
  return Status::Ok();
}

Result<RateScaleFactorResult> AnalyzeRateScaleFactor(std::span<const RateStep> steps,
                                                     const RateScaleFactorOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate().WithContext("RateScaleFactorOptions"));
  if (steps.empty()) {
    return InvalidArgumentError("no rate steps given: need steps at two or more distinct rates");
  }
  for (size_t i = 0; i < steps.size(); ++i) {
    for (const auto& [name, v] :
         {std::pair{"rate_dps", steps[i].rate_dps}, std::pair{"output", steps[i].output}}) {
      if (!std::isfinite(v)) {
        return InvalidArgumentError("step " + std::to_string(i) + " (0-based): " + name +
                                    " is not finite (" + Num(v) + ")");
      }
    }
  }
  const double tol = options.same_rate_tolerance_dps;
  const std::vector<RateGroup> groups = GroupRates(steps, tol);
  if (groups.size() < 2) {
    return InvalidArgumentError("need at least two distinct rates, got 1 (" +
                                Num(groups[0].rate_dps) + " deg/s); rates within " +
                                "same_rate_tolerance_dps = " + Num(tol) + " count as one");
  }

  RateScaleFactorResult res;
  res.effective_options = options;
  const size_t n = steps.size();
  const double nd = static_cast<double>(n);

  // Centred least squares: K = Σ dΩ·dU / Σ dΩ², B = Ū − K·Ω̄. Centring removes the
  // cancellation of the raw normal equations (Σ Ω² ≈ 1e6·n at ±1000 deg/s).
  double mean_rate = 0, mean_u = 0;
  for (const RateStep& s : steps) {
    mean_rate += s.rate_dps;
    mean_u += s.output;
    res.full_scale_rate_dps = std::max(res.full_scale_rate_dps, std::abs(s.rate_dps));
  }
  mean_rate /= nd;
  mean_u /= nd;
  double sxx = 0, sxy = 0;
  for (const RateStep& s : steps) {
    sxx += (s.rate_dps - mean_rate) * (s.rate_dps - mean_rate);
    sxy += (s.rate_dps - mean_rate) * (s.output - mean_u);
  }
  const double k = sxy / sxx;
  if (k == 0) {
    return InvalidArgumentError(
        "the fitted scale factor K is exactly 0 (the output does not change with rate): "
        "nonlinearity and asymmetry are undefined; check the DUT output channel");
  }
  const double b = mean_u - k * mean_rate;
  if (!std::isfinite(k) || !std::isfinite(b)) {
    return InvalidArgumentError("the linear fit is not finite (K = " + Num(k) + ", B = " + Num(b) +
                                "): rates or outputs are too large or too small to square");
  }
  res.scale_factor = k;
  res.bias = b;

  double ssr = 0, max_abs_resid = 0;
  for (const RateStep& s : steps) {
    const double resid = (s.output - mean_u) - k * (s.rate_dps - mean_rate);
    ssr += resid * resid;
    max_abs_resid = std::max(max_abs_resid, std::abs(resid));
    res.steps.push_back({.rate_dps = s.rate_dps,
                         .output = s.output,
                         .sensitivity = s.rate_dps != 0
                                            ? std::optional<double>(s.output / s.rate_dps)
                                            : std::nullopt,
                         .residual = resid});
  }
  res.dof = static_cast<int>(n) - 2;
  res.residual_rms = std::sqrt(ssr / nd);
  const bool step_noise = HaveStepNoise(steps);
  double k_dof = res.dof, b_dof = res.dof;
  if (step_noise) {
    // K = Σ c_i U_i with c_i = (Ω_i − Ω̄)/Sxx, B = Σ d_i U_i with d_i = 1/n − Ω̄·c_i.
    std::vector<double> c(n), d(n);
    double var_k = 0, var_b = 0, chi2 = 0;
    for (size_t i = 0; i < n; ++i) {
      c[i] = (steps[i].rate_dps - mean_rate) / sxx;
      d[i] = 1 / nd - mean_rate * c[i];
      const double v = steps[i].standard_error * steps[i].standard_error;
      var_k += c[i] * c[i] * v;
      var_b += d[i] * d[i] * v;
      chi2 += res.steps[i].residual * res.steps[i].residual / v;
    }
    res.scale_factor_uncertainty = std::sqrt(var_k);
    res.bias_uncertainty = std::sqrt(var_b);
    k_dof = PropagatedDof(steps, c);
    b_dof = PropagatedDof(steps, d);
    // The residuals against the noise: a line that fits leaves χ² ≈ n − 2; far more is the
    // DUT's nonlinearity (or a drift), which the nonlinearity reports and the line's
    // uncertainty does not hold (K and B are the least-squares line's by definition).
    if (res.dof > 0 && chi2 > 9 * res.dof) {
      res.warnings.push_back(fmt::format(
          "the residuals are {:.3g} times the steps' noise (rms): the output is not a straight "
          "line over these rates; K and B are the least-squares line's, their uncertainties "
          "the noise's, and the departure is the nonlinearity",
          std::sqrt(chi2 / static_cast<double>(n))));
    }
  } else if (res.dof > 0) {
    const double s2 = ssr / res.dof;
    res.scale_factor_uncertainty = std::sqrt(s2 / sxx);
    res.bias_uncertainty = std::sqrt(s2 * (1 / nd + mean_rate * mean_rate / sxx));
  } else {
    res.scale_factor_uncertainty = kNaN;
    res.bias_uncertainty = kNaN;
    res.warnings.push_back(
        "only 2 steps: no residual degrees of freedom, so the uncertainties of K and B are not "
        "defined (null); "
        "add steps or repeats");
  }
  res.nonlinearity_ppm = kPpm * max_abs_resid / std::abs(k * res.full_scale_rate_dps);
  {
    // u of the largest residual r_j = U_j − (KΩ_j + B) = Σ_i (δ_ij − h_ji)·U_i with the
    // centred line's hat matrix h_ji = 1/n + (Ω_j − Ω̄)(Ω_i − Ω̄)/Sxx: var(r_j) =
    // Σ_i (δ_ij − h_ji)²σ_i² from the steps' noise, else s²(1 − h_jj).
    std::size_t j = 0;
    for (size_t i = 0; i < n; ++i) {
      if (std::abs(res.steps[i].residual) > std::abs(res.steps[j].residual)) j = i;
    }
    double var_r = kNaN, dof_r = res.dof;
    if (res.dof <= 0) {
      // Two steps: the line passes through both, every residual is 0 whatever the noise,
      // and so is the nonlinearity; nothing to evaluate.
    } else if (step_noise) {
      std::vector<double> c(n);
      var_r = 0;
      for (size_t i = 0; i < n; ++i) {
        const double h =
            1 / nd + (steps[j].rate_dps - mean_rate) * (steps[i].rate_dps - mean_rate) / sxx;
        c[i] = (i == j ? 1.0 : 0.0) - h;
        var_r += c[i] * c[i] * steps[i].standard_error * steps[i].standard_error;
      }
      dof_r = PropagatedDof(steps, c);
    } else {
      const double hjj =
          1 / nd + (steps[j].rate_dps - mean_rate) * (steps[j].rate_dps - mean_rate) / sxx;
      var_r = ssr / res.dof * (1 - hjj);
    }
    res.nonlinearity_budget = UncertaintyBudget("nonlinearity_ppm", "ppm", res.nonlinearity_ppm);
    if (std::isfinite(var_r)) {
      res.nonlinearity_budget.Add(step_noise ? "steps' noise in the largest residual (propagated)"
                                             : "fit residual scatter in the largest residual",
                                  UncertaintyKind::kTypeA, std::sqrt(var_r), "output",
                                  kPpm / std::abs(k * res.full_scale_rate_dps), dof_r);
    }
  }

  // Budgets of K and B (docs/methods.md §5 and §10).
  const std::string reference =
      "reference standard (rate" +
      (options.reference_name.empty() ? std::string() : ", " + options.reference_name) + ")";
  res.scale_factor_budget = UncertaintyBudget("scale_factor", "output/(deg/s)", k);
  res.bias_budget = UncertaintyBudget("bias", "output", b);
  if (step_noise) {
    const char* name = "steps' noise (within-step scatter, propagated through the fit)";
    res.scale_factor_budget.Add(name, UncertaintyKind::kTypeA, res.scale_factor_uncertainty,
                                "output/(deg/s)", 1, k_dof);
    res.bias_budget.Add(name, UncertaintyKind::kTypeA, res.bias_uncertainty, "output", 1, b_dof);
  } else if (res.dof > 0) {
    res.scale_factor_budget.Add("fit covariance", UncertaintyKind::kTypeA,
                                res.scale_factor_uncertainty, "output/(deg/s)", 1, res.dof);
    res.bias_budget.Add("fit covariance", UncertaintyKind::kTypeA, res.bias_uncertainty, "output",
                        1, res.dof);
  }
  if (options.reference_rate_rel_uncertainty > 0) {
    // Applied rates Ω(1 + ε): the fitted K is K(1 + ε), ∂K/∂ε = K. A common relative rate
    // error moves B by −K·ε·Ω̄ (0 on a symmetric set).
    res.scale_factor_budget.AddRelative(reference, UncertaintyKind::kTypeB,
                                        options.reference_rate_rel_uncertainty);
    if (mean_rate != 0) {
      res.bias_budget.Add(reference, UncertaintyKind::kTypeB,
                          options.reference_rate_rel_uncertainty, "1", std::abs(k * mean_rate));
    }
  }

  // K₊, K₋ and b of the joint fit (docs/methods.md §5).
  const bool has_pos = groups.back().rate_dps > 0;
  const bool has_neg = groups.front().rate_dps < 0;
  if (!has_pos || !has_neg) {
    res.warnings.push_back(std::string("no ") + (has_pos ? "negative" : "positive") +
                           "-rate steps: asymmetry needs steps in both directions");
  } else if (std::optional<JointFit> jf = FitJoint(steps); !jf) {
    res.warnings.push_back(
        "one rate magnitude per direction and no zero-rate step: K+ - K- cannot be told from "
        "the bias, so asymmetry and per-rate asymmetry are not identifiable; add a second "
        "|rate| or a 0 deg/s step");
  } else {
    res.scale_factor_positive = jf->k_pos;
    res.scale_factor_negative = jf->k_neg;
    res.asymmetry_bias = jf->bias;
    const double sum = jf->k_pos + jf->k_neg;
    if (sum != 0) {
      res.asymmetry_ppm = kPpm * 2 * (jf->k_pos - jf->k_neg) / sum;
      // a = 2(K₊ − K₋)/(K₊ + K₋): ∂a/∂K₊ = 4K₋/(K₊ + K₋)², ∂a/∂K₋ = −4K₊/(K₊ + K₋)².
      const double gp = 4 * jf->k_neg / (sum * sum), gn = -4 * jf->k_pos / (sum * sum);
      const double var =
          gp * gp * jf->var_pos + gn * gn * jf->var_neg + 2 * gp * gn * jf->cov_pos_neg;
      // NaN without residual dof (the covariance is NaN then; std::max would turn it into 0).
      res.asymmetry_uncertainty_ppm = jf->dof > 0 ? kPpm * std::sqrt(std::max(0.0, var)) : kNaN;
      res.asymmetry_dof = jf->dof;
      UncertaintyBudget ab("asymmetry_ppm", "ppm", *res.asymmetry_ppm);
      if (jf->propagated) {
        std::vector<double> ca(n);
        for (size_t i = 0; i < n; ++i) ca[i] = gp * jf->pinv_pos[i] + gn * jf->pinv_neg[i];
        ab.Add("steps' noise (within-step scatter, propagated through the joint fit)",
               UncertaintyKind::kTypeA, *res.asymmetry_uncertainty_ppm, "ppm", 1,
               PropagatedDof(steps, ca));
      } else if (jf->dof > 0) {
        ab.Add("joint fit covariance", UncertaintyKind::kTypeA, *res.asymmetry_uncertainty_ppm,
               "ppm", 1, jf->dof);
      }
      res.asymmetry_budget = std::move(ab);
      if (jf->dof == 0 && !jf->propagated) {
        res.warnings.push_back(
            "3 steps for the joint fit of K+, K- and b: no residual degrees of freedom, so the "
            "asymmetry's uncertainty is not defined (null)");
      }
    } else {
      res.warnings.push_back("K+ + K- = 0: asymmetry is undefined");
    }
    res.per_rate_asymmetry_pct = PerRateAsymmetries(steps, groups, tol, jf->bias, res.warnings);
    if (res.per_rate_asymmetry_pct.empty()) {
      res.warnings.push_back(
          "no rate magnitude was applied in both directions: per-rate asymmetry is empty");
    }
  }
  res.repeatability = Repeatabilities(steps, groups);

  if (options.fit_polynomial) {
    GYROCAL_ASSIGN_OR_RETURN(res.polynomial, FitPolynomial(steps, groups, options, res.warnings));
  }
  return res;
}

}  // namespace gyrocal::analysis
