// Assembling the multi-position result from the per-axis solutions: estimates and their
// uncertainties, residuals, compensation maps, uncertainty budgets, warnings.
#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "gyrocal/analysis/earth.h"
#include "multiposition_internal.h"

namespace gyrocal::analysis::mp_internal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kAxisName[] = {"x", "y", "z"};

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Norm2(const Vec3& v) { return v[0] * v[0] + v[1] * v[1] + v[2] * v[2]; }

// Standard uncertainty of (S⁻¹)_ij to first order, d(S⁻¹) = −C·dS·C with C = S⁻¹, rows of
// S independent (separate fits) with 3 × 3 covariances row_cov[k]:
//   Var((S⁻¹)_ij) = Σ_k C_ik² · c_jᵀ·row_cov[k]·c_j,  c_j = column j of C.
Mat3 InverseUncertainty(const Mat3& c, const std::array<Eigen::Matrix3d, 3>& row_cov) {
  Mat3 u{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d cj(c[0][j], c[1][j], c[2][j]);
      double var = 0;
      for (int k = 0; k < 3; ++k) var += c[i][k] * c[i][k] * cj.dot(row_cov[k] * cj);
      u[i][j] = std::sqrt(var);
    }
  }
  return u;
}

// Standard deviation of parameter j from independent table-angle errors of unit standard
// deviation (1 rad) about each axis at every position: δy_k = δφ_k·a_k, so
// Var(θ_j) = Σ_k A_jk²·|a_k|² (a_k per sensor: see AddBudgets).
double AngleSensitivity(const AxisSolution& s, Eigen::Index j, const std::vector<double>& a2) {
  double var = 0;
  for (Eigen::Index k = 0; k < s.estimator.cols(); ++k) {
    var += s.estimator(j, k) * s.estimator(j, k) * a2[static_cast<std::size_t>(k)];
  }
  return std::sqrt(var);
}

void AddBudgets(const std::vector<PositionReference>& refs, const std::vector<AxisProblem>& pr,
                const std::vector<AxisSolution>& sols, MultipositionResult* r) {
  const MultipositionOptions& o = r->effective_options;
  const std::string gravity_name = "gravity reference (" + r->gravity_source + ")";
  const double g = r->gravity_mps2;
  for (int k = 0; k < 6; ++k) {
    const bool acc = k < 3;
    const int i = k % 3;
    const AxisSolution& s = sols[k];
    const double fit_dof =
        pr[k].sigma_known ? std::numeric_limits<double>::infinity() : static_cast<double>(s.dof);
    // |a_k|² per position: accelerometer a = f × S_i (δy = S_i·(δφ × f)); gyro
    // a = ω × S_g,i + f × G_i/g_n. The K2 term's share (2·K2·f·δf) is second order.
    std::vector<double> a2;
    for (const PositionReference& ref : refs) {
      if (acc) {
        a2.push_back(Norm2(Cross(ref.f_body_mps2, r->accelerometer.scale_misalignment[i])));
      } else {
        const Vec3 wa = Cross(ref.omega_body_dph, r->gyro.scale_misalignment_used()[i]);
        Vec3 gi = r->gyro.g_sensitivity_dph_per_g[i];
        for (double& x : gi) x /= kStandardGravityMps2;
        const Vec3 fa = Cross(ref.f_body_mps2, gi);
        a2.push_back(Norm2({wa[0] + fa[0], wa[1] + fa[1], wa[2] + fa[2]}));
      }
    }
    auto budget = [&](const std::string& quantity, const std::string& unit, double value,
                      Eigen::Index j, double gravity_sensitivity) {
      UncertaintyBudget b(quantity, unit, value);
      b.Add("fit covariance (" +
                std::string(pr[k].sigma_known ? "given sigma" : "residual scatter") + ")",
            UncertaintyKind::kTypeA, std::sqrt(s.covariance(j, j)), unit, 1.0, fit_dof);
      b.Add(gravity_name, UncertaintyKind::kTypeB, r->gravity_uncertainty_mps2, "m/s^2",
            gravity_sensitivity);
      b.Add("table angle (per position and axis, independent)", UncertaintyKind::kTypeB,
            o.table_angle_uncertainty_rad, "rad", AngleSensitivity(s, j, a2));
      r->budgets.push_back(std::move(b));
    };
    if (acc) {
      // A reference scaled by (1 + ε) scales the fitted (I + M_a) by 1/(1 + ε) and leaves
      // the bias unchanged: ∂b/∂g = 0, ∂S_ii/∂g = −S_ii/g.
      budget(fmt::format("accelerometer {} bias", kAxisName[i]), "m/s^2",
             r->accelerometer.bias_mps2[i], 0, 0.0);
      const double sii = r->accelerometer.scale_misalignment[i][i];
      budget(fmt::format("accelerometer {} scale factor (I + M_a)[{}][{}]", kAxisName[i], i, i),
             "1", sii, 1 + i, -sii / g);
    } else {
      budget(fmt::format("gyro {} bias", kAxisName[i]), "deg/h", r->gyro.bias_dph[i], 0, 0.0);
    }
  }
}

}  // namespace

void FillResult(const std::vector<PositionMeans>& pos, const std::vector<PositionReference>& refs,
                const std::vector<AxisProblem>& pr, const std::vector<AxisSolution>& sols,
                const std::vector<Eigen::VectorXd>& th, MultipositionResult* r) {
  auto u = [&](int k, Eigen::Index j) { return std::sqrt(sols[k].covariance(j, j)); };
  std::array<Eigen::Matrix3d, 3> acc_row_cov, gyr_row_cov;
  for (int i = 0; i < 3; ++i) {
    AccelerometerEstimate& a = r->accelerometer;
    a.bias_mps2[i] = th[i](0);
    a.bias_mps2_uncertainty[i] = u(i, 0);
    for (int j = 0; j < 3; ++j) {
      a.scale_misalignment[i][j] = th[i](1 + j);
      a.scale_misalignment_uncertainty[i][j] = u(i, 1 + j);
    }
    a.k2_per_mps2[i] = th[i](4);
    a.k2_per_mps2_uncertainty[i] = u(i, 4);
    acc_row_cov[i] = sols[i].covariance.block<3, 3>(1, 1);

    GyroEstimate& gy = r->gyro;
    const int k = 3 + i;
    gy.bias_dph[i] = th[k](0);
    gy.bias_dph_uncertainty[i] = u(k, 0);
    const Eigen::Index g0 = gy.scale_misalignment_estimated ? 4 : 1;
    for (int j = 0; j < 3; ++j) {
      gy.g_sensitivity_dph_per_g[i][j] = th[k](g0 + j);
      gy.g_sensitivity_dph_per_g_uncertainty[i][j] = u(k, g0 + j);
      if (gy.scale_misalignment_estimated) {
        gy.scale_misalignment[i][j] = th[k](1 + j);
        gy.scale_misalignment_uncertainty[i][j] = u(k, 1 + j);
      }
    }
    gyr_row_cov[i] = gy.scale_misalignment_estimated
                         ? Eigen::Matrix3d(sols[k].covariance.block<3, 3>(1, 1))
                         : Eigen::Matrix3d::Zero();
  }

  // Compensation. Invert3 cannot fail here: a fitted I + M that far from I fails the
  // orientation check first; CHECK it anyway.
  Result<Mat3> ca = Invert3(r->accelerometer.scale_misalignment);
  Result<Mat3> cg = Invert3(r->gyro.scale_misalignment_used());
  GYROCAL_CHECK(ca.ok() && cg.ok(), "fitted scale/misalignment matrix is singular");
  r->compensation.accel_inverse_scale_misalignment = *ca;
  r->compensation.accel_inverse_scale_misalignment_uncertainty =
      InverseUncertainty(*ca, acc_row_cov);
  r->compensation.gyro_inverse_scale_misalignment = *cg;
  r->compensation.gyro_inverse_scale_misalignment_uncertainty =
      InverseUncertainty(*cg, gyr_row_cov);

  // Residuals of the Ceres solution, and the fit statistics.
  r->residuals.resize(pos.size());
  for (int k = 0; k < 6; ++k) {
    const AxisSolution& s = sols[k];
    const Eigen::VectorXd res = pr[k].y - pr[k].X * th[k];
    const double sigma_res = s.residual_sigma;
    AxisFit f;
    f.sensor = pr[k].sensor;
    f.axis = pr[k].axis;
    f.positions = static_cast<int>(pr[k].X.rows());
    f.parameters = static_cast<int>(pr[k].X.cols());
    f.dof = s.dof;
    f.sigma_source = pr[k].sigma_source;
    f.residual_rms = std::sqrt(res.squaredNorm() / static_cast<double>(res.size()));
    f.residual_sigma = sigma_res;
    f.parameter_names = pr[k].names;
    f.covariance.assign(s.covariance.data(), s.covariance.data() + s.covariance.size());
    double chi2 = 0;
    for (Eigen::Index q = 0; q < res.size(); ++q) {
      const double sig = pr[k].sigma_known ? pr[k].sigma(q) : sigma_res;
      const double z = res(q) / sig;
      chi2 += z * z;
      PositionResidual& pres = r->residuals[static_cast<std::size_t>(q)];
      pres.position = pos[static_cast<std::size_t>(q)].position;
      pres.f_reference_mps2 = refs[static_cast<std::size_t>(q)].f_body_mps2;
      pres.omega_reference_dph = refs[static_cast<std::size_t>(q)].omega_body_dph;
      if (k < 3) {
        pres.f_residual_mps2[pr[k].axis] = res(q);
        pres.f_normalized_residual[pr[k].axis] = z;
      } else {
        pres.omega_residual_dph[pr[k].axis] = res(q);
        pres.omega_normalized_residual[pr[k].axis] = z;
      }
    }
    f.chi2 = chi2;
    r->fits.push_back(std::move(f));
  }
  AddBudgets(refs, pr, sols, r);

  for (int k = 0; k < 6; ++k) {
    if (!pr[k].sigma_known && sols[k].dof == 0) {
      r->warnings.push_back(fmt::format(
          "{} {}: no residual degrees of freedom and no sigma given, so the uncertainties are "
          "undefined (null); give the sigma of the position means",
          pr[k].sensor, kAxisName[pr[k].axis]));
    }
  }
  r->warnings.push_back(
      "uncertainties treat the position means as independent; bias instability correlated "
      "across stops makes the actual errors larger (about 1.1-1.9x for a Gauss-Markov "
      "instability at the dwell time, docs/methods.md §9)");
}

}  // namespace gyrocal::analysis::mp_internal
