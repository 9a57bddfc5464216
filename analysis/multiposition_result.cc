// Assembling the multi-position result from the per-axis solutions: estimates and their
// uncertainties, residuals, compensation maps, uncertainty budgets, warnings.
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>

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

double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The fitted model's output of sensor axis k (0..2 accelerometer x..z, 3..5 gyro x..z) at the
// references `ref`: what the DUT would read there.
double Predict(const MultipositionResult& r, int k, const PositionReference& ref) {
  const int i = k % 3;
  const Vec3& f = ref.f_body_mps2;
  if (k < 3) {
    const AccelerometerEstimate& a = r.accelerometer;
    return a.bias_mps2[i] + Dot(a.scale_misalignment[i], f) + a.k2_per_mps2[i] * f[i] * f[i];
  }
  const GyroEstimate& g = r.gyro;
  return g.bias_dph[i] + Dot(g.scale_misalignment_used()[i], ref.omega_body_dph) +
         Dot(g.g_sensitivity_dph_per_g[i], f) / kStandardGravityMps2;
}

// ∂θ/∂x for a reference input x the fit used (g, latitude, heading), to first order: the
// outputs follow the true x and the fit the one it used, so θ = A·y moves by −A·∂h/∂x,
// h_q the model's output at position q (docs/methods.md §9.6).
Eigen::VectorXd InputSensitivity(const AxisSolution& s, const Eigen::VectorXd& dh_dx) {
  return -(s.estimator * dh_dx);
}

// ∂h/∂x of every sensor axis (6 × n) from the references at x − δ and x + δ.
Eigen::MatrixXd CentralDifference(const MultipositionResult& r,
                                  const std::vector<PositionReference>& minus,
                                  const std::vector<PositionReference>& plus, double delta) {
  Eigen::MatrixXd d(6, static_cast<Eigen::Index>(minus.size()));
  for (int k = 0; k < 6; ++k) {
    for (std::size_t q = 0; q < minus.size(); ++q) {
      d(k, static_cast<Eigen::Index>(q)) =
          (Predict(r, k, plus[q]) - Predict(r, k, minus[q])) / (2 * delta);
    }
  }
  return d;
}

// Budgets of every parameter (multiposition.h: MultipositionResult::budgets, their order and
// components).
void AddBudgets(const std::vector<PositionReference>& refs, const std::vector<AxisProblem>& pr,
                const std::vector<AxisSolution>& sols, const std::vector<Eigen::VectorXd>& th,
                MultipositionResult* r) {
  const MultipositionOptions& o = r->effective_options;
  const std::string gravity_name = "gravity reference (" + r->gravity_source + ")";
  const bool normal_gravity = o.gravity_mps2 == 0;
  const double g = r->gravity_mps2;
  const auto n = static_cast<Eigen::Index>(refs.size());

  // ∂h/∂g: every specific force scales with g (f ∝ g), ω does not.
  Eigen::MatrixXd dh_dg(6, n);
  for (Eigen::Index q = 0; q < n; ++q) {
    const Vec3& f = refs[static_cast<std::size_t>(q)].f_body_mps2;
    for (int i = 0; i < 3; ++i) {
      dh_dg(i, q) = (Dot(r->accelerometer.scale_misalignment[i], f) +
                     2 * r->accelerometer.k2_per_mps2[i] * f[i] * f[i]) /
                    g;
      dh_dg(3 + i, q) = Dot(r->gyro.g_sensitivity_dph_per_g[i], f) / (kStandardGravityMps2 * g);
    }
  }
  // Latitude (deg): the Earth rate, and normal gravity when it is the reference. Heading
  // (deg): one turn of every position about Up. Central differences of 1e-3°: truncation
  // ~(δ in rad)²/6 ≈ 5e-11 relative, rounding ~1e-16·|h|/(|∂h|·δ) about the same.
  constexpr double kDeltaDeg = 1e-3;
  auto refs_at = [&](double lat, double heading) {
    const double gg = normal_gravity ? NormalGravityMps2(lat, o.height_m) : g;
    std::vector<PositionReference> out;
    for (const PositionReference& ref : refs) {
      out.push_back(ReferenceAt(ref.position, lat, heading, gg));
    }
    return out;
  };
  const Eigen::MatrixXd dh_dlat =
      CentralDifference(*r, refs_at(o.latitude_deg - kDeltaDeg, o.heading_deg),
                        refs_at(o.latitude_deg + kDeltaDeg, o.heading_deg), kDeltaDeg);
  const Eigen::MatrixXd dh_dheading =
      CentralDifference(*r, refs_at(o.latitude_deg, o.heading_deg - kDeltaDeg),
                        refs_at(o.latitude_deg, o.heading_deg + kDeltaDeg), kDeltaDeg);

  struct AxisInputs {
    std::vector<double> a2;                      // |a_q|² of the table angle, per position
    Eigen::VectorXd gravity, latitude, heading;  // ∂θ/∂x, per parameter
  };
  std::vector<AxisInputs> in(6);
  for (int k = 0; k < 6; ++k) {
    const int i = k % 3;
    // |a_q|² per position: accelerometer a = f × S_i (δy = S_i·(δφ × f)); gyro
    // a = ω × S_g,i + f × G_i/g_n. The K2 term's share (2·K2·f·δf) is second order.
    for (const PositionReference& ref : refs) {
      if (k < 3) {
        in[k].a2.push_back(Norm2(Cross(ref.f_body_mps2, r->accelerometer.scale_misalignment[i])));
      } else {
        const Vec3 wa = Cross(ref.omega_body_dph, r->gyro.scale_misalignment_used()[i]);
        Vec3 gi = r->gyro.g_sensitivity_dph_per_g[i];
        for (double& x : gi) x /= kStandardGravityMps2;
        const Vec3 fa = Cross(ref.f_body_mps2, gi);
        in[k].a2.push_back(Norm2({wa[0] + fa[0], wa[1] + fa[1], wa[2] + fa[2]}));
      }
    }
    in[k].gravity = InputSensitivity(sols[k], dh_dg.row(k).transpose());
    in[k].latitude = InputSensitivity(sols[k], dh_dlat.row(k).transpose());
    in[k].heading = InputSensitivity(sols[k], dh_dheading.row(k).transpose());
  }

  // Axis problem k, parameter j (pr[k].names[j]) as `quantity` in `unit`.
  auto budget = [&](int k, Eigen::Index j, const std::string& quantity, const std::string& unit) {
    const AxisSolution& s = sols[k];
    const bool model = pr[k].stop_covariance.size() > 0;
    const double fit_dof = model || pr[k].sigma_known ? std::numeric_limits<double>::infinity()
                                                      : static_cast<double>(s.dof);
    UncertaintyBudget b(quantity, unit, th[static_cast<std::size_t>(k)](j));
    // The noise model's covariance is evaluated from the channel's noise terms, not from
    // the scatter of this test: type B.
    b.Add("fit covariance (" +
              std::string(model               ? "noise model, correlated stops"
                          : pr[k].sigma_known ? "given sigma"
                                              : "residual scatter") +
              ")",
          model ? UncertaintyKind::kTypeB : UncertaintyKind::kTypeA, std::sqrt(s.covariance(j, j)),
          unit, 1.0, fit_dof);
    b.Add(gravity_name, UncertaintyKind::kTypeB, r->gravity_uncertainty_mps2, "m/s^2",
          in[k].gravity(j));
    b.Add("table angle (per position and axis, independent)", UncertaintyKind::kTypeB,
          o.table_angle_uncertainty_rad, "rad", AngleSensitivity(s, j, in[k].a2));
    b.Add(normal_gravity ? "site latitude (Earth rate and normal gravity)"
                         : "site latitude (Earth rate)",
          UncertaintyKind::kTypeB, o.latitude_uncertainty_deg, "deg", in[k].latitude(j));
    b.Add("table heading (one error common to every position)", UncertaintyKind::kTypeB,
          o.heading_uncertainty_deg, "deg", in[k].heading(j));
    r->budgets.push_back(std::move(b));
    r->budget_parameters.push_back(pr[k].names[static_cast<std::size_t>(j)]);
  };
  // First the nine of the original layout (docs/analysis-json.md), in its order.
  for (int k = 0; k < 6; ++k) {
    const int i = k % 3;
    if (k < 3) {
      budget(k, 0, fmt::format("accelerometer {} bias", kAxisName[i]), "m/s^2");
      budget(k, 1 + i,
             fmt::format("accelerometer {} scale factor (I + M_a)[{}][{}]", kAxisName[i], i, i),
             "1");
    } else {
      budget(k, 0, fmt::format("gyro {} bias", kAxisName[i]), "deg/h");
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (j == i) continue;
      budget(
          i, 1 + j,
          fmt::format("accelerometer {} scale/misalignment (I + M_a)[{}][{}]", kAxisName[i], i, j),
          "1");
    }
    budget(i, 4, fmt::format("accelerometer {} K2", kAxisName[i]), "1/(m/s^2)");
  }
  for (int i = 0; i < 3; ++i) {
    const int k = 3 + i;
    const Eigen::Index g0 = r->gyro.scale_misalignment_estimated ? 4 : 1;
    if (r->gyro.scale_misalignment_estimated) {
      for (int j = 0; j < 3; ++j) {
        budget(k, 1 + j,
               fmt::format("gyro {} {} (I + M_g)[{}][{}]", kAxisName[i],
                           i == j ? "scale factor" : "scale/misalignment", i, j),
               "1");
      }
    }
    for (int j = 0; j < 3; ++j) {
      budget(k, g0 + j, fmt::format("gyro {} g-sensitivity G[{}][{}]", kAxisName[i], i, j),
             "deg/h/g");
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
    f.covariance_source = pr[k].stop_covariance.size() > 0 ? CovarianceSource::kNoiseModel
                          : pr[k].sigma_known              ? CovarianceSource::kGivenSigma
                                                           : CovarianceSource::kResidualScatter;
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
      pres.start_s = pos[static_cast<std::size_t>(q)].start_s;
      pres.duration_s = pos[static_cast<std::size_t>(q)].duration_s;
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
  AddBudgets(refs, pr, sols, th, r);

  for (int k = 0; k < 6; ++k) {
    if (!pr[k].sigma_known && sols[k].dof == 0) {
      r->warnings.push_back(fmt::format(
          "{} {}: no residual degrees of freedom and no sigma given, so the uncertainties are "
          "undefined (null); give the sigma of the position means",
          pr[k].sensor, kAxisName[pr[k].axis]));
    }
  }
  // The axes left to the independent-stop covariance (no noise model for their channel).
  std::vector<std::string> independent;
  for (int k = 0; k < 6; ++k) {
    if (pr[k].stop_covariance.size() == 0) {
      independent.push_back(pr[k].sensor + " " + kAxisName[pr[k].axis]);
    }
  }
  if (independent.size() == 6) {
    r->warnings.push_back(
        "uncertainties treat the position means as independent; bias instability correlated "
        "across stops makes the actual errors larger (about 1.1-1.9x for a Gauss-Markov "
        "instability at the dwell time, docs/methods.md §9)");
  } else if (!independent.empty()) {
    std::string list;
    for (const std::string& a : independent) list += (list.empty() ? "" : ", ") + a;
    r->warnings.push_back(
        "uncertainties of " + list +
        " treat the position means as independent (no noise model for their channels); bias "
        "instability correlated across stops makes the actual errors larger (about 1.1-1.9x "
        "for a Gauss-Markov instability at the dwell time, docs/methods.md §9)");
  }
}

}  // namespace gyrocal::analysis::mp_internal
