// Multi-position fit: input checks, references, identifiability, solve, result
// (contract in multiposition.h; method in docs/methods.md §9).
#include "gyrocal/analysis/multiposition.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <map>

#include "gyrocal/analysis/earth.h"
#include "multiposition_internal.h"

namespace gyrocal::analysis {

namespace mp_internal {
// multiposition_result.cc
void FillResult(const std::vector<PositionMeans>& positions,
                const std::vector<PositionReference>& refs,
                const std::vector<AxisProblem>& problems, const std::vector<AxisSolution>& sols,
                const std::vector<Eigen::VectorXd>& thetas, MultipositionResult* r);
}  // namespace mp_internal

namespace {

using mp_internal::AxisProblem;
using mp_internal::AxisSolution;
using mp_internal::RankReport;

constexpr const char* kAxisName[] = {"x", "y", "z"};
// Earth's surface gravity stays within about 9.76–9.84 m/s²; outside this band a
// "measured" g is more likely a unit slip than a site value (a warning, not an error).
constexpr double kPlausibleGravityMinMps2 = 9.7;
constexpr double kPlausibleGravityMaxMps2 = 9.9;
// Ceres and the SVD solve the same linear problem; they must agree to far below the
// parameter's statistical uncertainty (both are backward stable: ~1e-12 relative).
constexpr double kSolverAgreement = 1e-6;

bool AllFinite(const Vec3& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
bool AllZero(const Vec3& v) { return v[0] == 0 && v[1] == 0 && v[2] == 0; }
bool AllPositive(const Vec3& v) { return v[0] > 0 && v[1] > 0 && v[2] > 0; }

Status CheckPositions(const std::vector<PositionMeans>& pos, MultipositionScheme scheme) {
  const int n = PositionCount(scheme);
  if (static_cast<int>(pos.size()) != n) {
    return InvalidArgumentError(
        fmt::format("the {}-position scheme needs {} positions (one row each); the input has {}", n,
                    n, pos.size()));
  }
  std::map<int, std::size_t> seen;
  for (std::size_t k = 0; k < pos.size(); ++k) {
    const PositionMeans& p = pos[k];
    if (p.position < 1 || p.position > n) {
      return InvalidArgumentError(
          fmt::format("row {}: position {} is outside 1..{} of the {}-position scheme", k + 1,
                      p.position, n, n));
    }
    if (auto it = seen.find(p.position); it != seen.end()) {
      return InvalidArgumentError(fmt::format("position {} appears twice (rows {} and {})",
                                              p.position, it->second + 1, k + 1));
    }
    seen[p.position] = k;
    const std::pair<const Vec3*, const char*> fields[] = {{&p.f_mps2, "accelerometer output"},
                                                          {&p.omega_dph, "gyro output"},
                                                          {&p.f_sigma_mps2, "accelerometer sigma"},
                                                          {&p.omega_sigma_dph, "gyro sigma"}};
    for (const auto& [v, what] : fields) {
      for (int i = 0; i < 3; ++i) {
        if (!std::isfinite((*v)[i])) {
          return InvalidArgumentError(fmt::format("position {}: {} {} is not finite ({})",
                                                  p.position, what, kAxisName[i], (*v)[i]));
        }
        if (v == &p.f_sigma_mps2 || v == &p.omega_sigma_dph) {
          if ((*v)[i] < 0) {
            return InvalidArgumentError(
                fmt::format("position {}: {} {} is negative", p.position, what, kAxisName[i]));
          }
        }
      }
    }
  }
  for (const PositionMeans& p : pos) {
    if (!std::isfinite(p.start_s) || !std::isfinite(p.duration_s) || p.duration_s < 0) {
      return InvalidArgumentError(
          fmt::format("position {}: start_s {} and duration_s {} must be finite, the duration >= 0",
                      p.position, p.start_s, p.duration_s));
    }
  }
  for (int q = 1; q <= n; ++q) {
    if (!seen.contains(q)) return InvalidArgumentError(fmt::format("position {} is missing", q));
  }
  return Status();
}

// Orientation check (PX4 #15600): each accelerometer axis within tol·g of its reference.
Status CheckOrientation(const std::vector<PositionMeans>& pos,
                        const std::vector<PositionReference>& refs, double g, double tol,
                        MultipositionScheme scheme) {
  for (std::size_t k = 0; k < pos.size(); ++k) {
    for (int i = 0; i < 3; ++i) {
      const double meas = pos[k].f_mps2[i], ref = refs[k].f_body_mps2[i];
      if (std::abs(meas - ref) <= tol * g) continue;
      const bool wrong_sign = std::abs(ref) > tol * g && meas * ref < 0;
      return InvalidArgumentError(fmt::format(
          "position {} ({}): accelerometer {} reads {:+.4g} m/s², expected about {:+.4g} m/s² "
          "({}); the DUT is not oriented as position {} of the {}-position table "
          "(docs/methods.md §9.1), or an axis is inverted",
          pos[k].position, PositionDescription(pos[k].position), kAxisName[i], meas, ref,
          wrong_sign ? "wrong sign of g" : "tolerance " + fmt::format("{:.3g}", tol) + " g",
          pos[k].position, PositionCount(scheme)));
    }
  }
  return Status();
}

// σ of one sensor triad: per position if given there, else per sensor, else unknown.
Result<SigmaSource> ResolveSigma(const std::vector<PositionMeans>& pos, Vec3 PositionMeans::*field,
                                 const Vec3& per_sensor, const char* sensor) {
  int given = 0;
  for (const PositionMeans& p : pos) {
    const Vec3& s = p.*field;
    if (AllZero(s)) continue;
    if (!AllPositive(s)) {
      return InvalidArgumentError(fmt::format(
          "position {}: {} sigma must be given for all three axes or none", p.position, sensor));
    }
    ++given;
  }
  if (given == static_cast<int>(pos.size())) return SigmaSource::kPerPosition;
  if (given > 0) {
    return InvalidArgumentError(
        fmt::format("{} sigma is given for {} of {} positions: give it for every position or none",
                    sensor, given, pos.size()));
  }
  if (!AllZero(per_sensor)) return SigmaSource::kPerSensor;  // Validate(): all positive
  return SigmaSource::kResiduals;
}

Eigen::VectorXd Sigmas(const std::vector<PositionMeans>& pos, Vec3 PositionMeans::*field,
                       const Vec3& per_sensor, SigmaSource src, int axis) {
  Eigen::VectorXd s(static_cast<Eigen::Index>(pos.size()));
  for (std::size_t k = 0; k < pos.size(); ++k) {
    s(static_cast<Eigen::Index>(k)) = src == SigmaSource::kPerPosition ? (pos[k].*field)[axis]
                                      : src == SigmaSource::kPerSensor ? per_sensor[axis]
                                                                       : 1.0;
  }
  return s;
}

// The noise model's covariance of the stop means of one channel, or an empty matrix when
// the model gives no term.
Result<Eigen::MatrixXd> StopCovariance(const std::vector<PositionMeans>& pos,
                                       const StopNoiseModel& model, const char* sensor, int axis) {
  if (!model.given()) return Eigen::MatrixXd();
  std::vector<StopInterval> stops;
  for (const PositionMeans& p : pos) {
    if (!(p.duration_s > 0)) {
      return InvalidArgumentError(fmt::format(
          "position {}: the {} {} noise model needs every position's start_s and duration_s",
          p.position, sensor, kAxisName[axis]));
    }
    stops.push_back({p.start_s, p.duration_s});
  }
  Result<std::vector<double>> c = StopMeanCovariance(model, stops);
  if (!c.ok()) {
    return c.status().WithContext(fmt::format("the {} {} noise model", sensor, kAxisName[axis]));
  }
  const auto n = static_cast<Eigen::Index>(pos.size());
  return Eigen::MatrixXd(
      Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(c->data(), n, n));
}

std::string Idx(const char* sensor, const char* name, int i) {
  return fmt::format("{}.{}[{}]", sensor, name, i);
}
std::string Idx(const char* sensor, const char* name, int i, int j) {
  return fmt::format("{}.{}[{}][{}]", sensor, name, i, j);
}

}  // namespace

const char* SigmaSourceName(SigmaSource s) {
  switch (s) {
    case SigmaSource::kPerPosition:
      return "per-position";
    case SigmaSource::kPerSensor:
      return "per-sensor";
    case SigmaSource::kResiduals:
      return "residuals";
  }
  return "?";
}

const char* CovarianceSourceName(CovarianceSource s) {
  switch (s) {
    case CovarianceSource::kGivenSigma:
      return "given sigma";
    case CovarianceSource::kResidualScatter:
      return "residual scatter";
    case CovarianceSource::kNoiseModel:
      return "noise model";
  }
  return "?";
}

const UncertaintyBudget* MultipositionResult::FindBudget(std::string_view parameter) const {
  for (std::size_t i = 0; i < budgets.size() && i < budget_parameters.size(); ++i) {
    if (budget_parameters[i] == parameter) return &budgets[i];
  }
  return nullptr;
}

Status MultipositionOptions::Validate() const {
  if (scheme != MultipositionScheme::kEightPosition &&
      scheme != MultipositionScheme::kSixteenPosition) {
    return InvalidArgumentError("scheme must be 8 or 16 positions");
  }
  GYROCAL_RETURN_IF_ERROR(ValidateSite(latitude_deg, height_m));
  if (!std::isfinite(heading_deg)) return InvalidArgumentError("heading_deg is not finite");
  if (!std::isfinite(gravity_mps2) || gravity_mps2 < 0) {
    return InvalidArgumentError(fmt::format(
        "gravity {} m/s² must be positive (or 0 for WGS-84 normal gravity)", gravity_mps2));
  }
  for (const auto& [v, name] :
       {std::pair{gravity_uncertainty_mps2, "gravity_uncertainty_mps2"},
        {normal_gravity_uncertainty_mps2, "normal_gravity_uncertainty_mps2"},
        {table_angle_uncertainty_rad, "table_angle_uncertainty_rad"},
        {latitude_uncertainty_deg, "latitude_uncertainty_deg"},
        {heading_uncertainty_deg, "heading_uncertainty_deg"}}) {
    if (!std::isfinite(v) || v < 0) {
      return InvalidArgumentError(fmt::format("{} must be finite and >= 0", name));
    }
  }
  for (const auto& [v, name] :
       {std::pair{&accel_sigma_mps2, "accel_sigma_mps2"}, {&gyro_sigma_dph, "gyro_sigma_dph"}}) {
    if (!AllFinite(*v) || (!AllZero(*v) && !AllPositive(*v))) {
      return InvalidArgumentError(
          fmt::format("{} must be positive for all three axes, or all zero", name));
    }
  }
  for (const Vec3& row : gyro_scale_misalignment_fixed) {
    if (!AllFinite(row)) return InvalidArgumentError("gyro_scale_misalignment_fixed is not finite");
  }
  if (!Invert3(gyro_scale_misalignment_fixed).ok()) {
    return InvalidArgumentError("gyro_scale_misalignment_fixed is singular");
  }
  if (!(rank_threshold > 0 && rank_threshold < 1)) {
    return InvalidArgumentError("rank_threshold must be in (0, 1)");
  }
  if (!(orientation_tolerance_g > 0 && orientation_tolerance_g < 1)) {
    return InvalidArgumentError("orientation_tolerance_g must be in (0, 1)");
  }
  for (int i = 0; i < 3; ++i) {
    GYROCAL_RETURN_IF_ERROR(
        accel_noise[i].Validate().WithContext(fmt::format("accel_noise[{}]", kAxisName[i])));
    GYROCAL_RETURN_IF_ERROR(
        gyro_noise[i].Validate().WithContext(fmt::format("gyro_noise[{}]", kAxisName[i])));
  }
  return Status();
}

Result<MultipositionResult> AnalyzeMultiposition(const std::vector<PositionMeans>& pos,
                                                 const MultipositionOptions& opt) {
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  GYROCAL_RETURN_IF_ERROR(CheckPositions(pos, opt.scheme));
  MultipositionResult r;
  r.effective_options = opt;
  if (opt.gravity_mps2 > 0) {
    r.gravity_mps2 = opt.gravity_mps2;
    r.gravity_source = "measured";
    r.gravity_uncertainty_mps2 = opt.gravity_uncertainty_mps2;
    if (r.gravity_mps2 < kPlausibleGravityMinMps2 || r.gravity_mps2 > kPlausibleGravityMaxMps2) {
      r.warnings.push_back(
          fmt::format("gravity {} m/s² is outside {}–{} m/s², the range of Earth's surface gravity",
                      r.gravity_mps2, kPlausibleGravityMinMps2, kPlausibleGravityMaxMps2));
    }
  } else {
    r.gravity_mps2 = NormalGravityMps2(opt.latitude_deg, opt.height_m);
    r.gravity_source = "WGS-84 normal gravity";
    r.gravity_uncertainty_mps2 = opt.normal_gravity_uncertainty_mps2;
  }
  r.earth_rate_enu_dph = EarthRateEnuDph(opt.latitude_deg);
  const double g = r.gravity_mps2;

  std::vector<PositionReference> refs;
  for (const PositionMeans& p : pos) {
    refs.push_back(ReferenceAt(p.position, opt.latitude_deg, opt.heading_deg, g));
  }
  GYROCAL_RETURN_IF_ERROR(CheckOrientation(pos, refs, g, opt.orientation_tolerance_g, opt.scheme));

  GYROCAL_ASSIGN_OR_RETURN(
      const SigmaSource acc_src,
      ResolveSigma(pos, &PositionMeans::f_sigma_mps2, opt.accel_sigma_mps2, "accelerometer"));
  GYROCAL_ASSIGN_OR_RETURN(
      const SigmaSource gyr_src,
      ResolveSigma(pos, &PositionMeans::omega_sigma_dph, opt.gyro_sigma_dph, "gyro"));

  const Eigen::Index n = static_cast<Eigen::Index>(pos.size());
  std::vector<AxisProblem> problems;
  // Accelerometer i: [1, f_x, f_y, f_z, f_i²] → b, (I+M_a) row i, K2_i.
  for (int i = 0; i < 3; ++i) {
    AxisProblem pr;
    pr.sensor = "accelerometer";
    pr.axis = i;
    pr.names = {
        Idx("accelerometer", "bias_mps2", i), Idx("accelerometer", "scale_misalignment", i, 0),
        Idx("accelerometer", "scale_misalignment", i, 1),
        Idx("accelerometer", "scale_misalignment", i, 2), Idx("accelerometer", "k2_per_mps2", i)};
    pr.X.resize(n, 5);
    pr.y.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const Vec3& f = refs[k].f_body_mps2;
      pr.X.row(k) << 1.0, f[0], f[1], f[2], f[i] * f[i];
      pr.y(k) = pos[k].f_mps2[i];
    }
    pr.sigma = Sigmas(pos, &PositionMeans::f_sigma_mps2, opt.accel_sigma_mps2, acc_src, i);
    pr.sigma_known = acc_src != SigmaSource::kResiduals;
    pr.sigma_source = acc_src;
    pr.start = Eigen::VectorXd::Zero(5);
    pr.start(1 + i) = 1.0;
    GYROCAL_ASSIGN_OR_RETURN(pr.stop_covariance,
                             StopCovariance(pos, opt.accel_noise[i], "accelerometer", i));
    const RankReport rank = mp_internal::AnalyzeRank(pr.X, opt.rank_threshold);
    if (rank.rank < 5) {
      return InvalidArgumentError(fmt::format(
          "the {}-position scheme cannot identify the accelerometer {} model (rank {} of 5)",
          PositionCount(opt.scheme), kAxisName[i], rank.rank));
    }
    problems.push_back(std::move(pr));
  }

  // Gyro: the full design [1, ω, f/g_n] is the same for every axis; its null space is what
  // the scheme cannot separate.
  Eigen::MatrixXd full(n, 7);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec3& w = refs[k].omega_body_dph;
    const Vec3& f = refs[k].f_body_mps2;
    full.row(k) << 1.0, w[0], w[1], w[2], f[0] / kStandardGravityMps2, f[1] / kStandardGravityMps2,
        f[2] / kStandardGravityMps2;
  }
  const RankReport gyro_rank = mp_internal::AnalyzeRank(full, opt.rank_threshold);
  const bool estimate_mg =
      gyro_rank.rank == 7 &&
      opt.gyro_scale_misalignment == GyroScaleMisalignmentMode::kEstimateIfIdentifiable;
  r.gyro.scale_misalignment_estimated = estimate_mg;
  r.gyro.scale_misalignment_fixed = opt.gyro_scale_misalignment_fixed;
  const std::string handling =
      estimate_mg ? std::string()
      : opt.gyro_scale_misalignment == GyroScaleMisalignmentMode::kFixed
          ? "gyro.scale_misalignment fixed at the given matrix (option); bias and "
            "g_sensitivity estimated with it"
          : "gyro.scale_misalignment not estimated: fixed at the assumed matrix "
            "(default I, i.e. M_g = 0); bias and g_sensitivity estimated with it, "
            "so g_sensitivity absorbs M_g·ω along these directions";
  for (int i = 0; i < 3; ++i) {
    const std::vector<std::string> names = {Idx("gyro", "bias_dph", i),
                                            Idx("gyro", "scale_misalignment", i, 0),
                                            Idx("gyro", "scale_misalignment", i, 1),
                                            Idx("gyro", "scale_misalignment", i, 2),
                                            Idx("gyro", "g_sensitivity_dph_per_g", i, 0),
                                            Idx("gyro", "g_sensitivity_dph_per_g", i, 1),
                                            Idx("gyro", "g_sensitivity_dph_per_g", i, 2)};
    for (Eigen::Index c = 0; c < gyro_rank.null_directions.cols(); ++c) {
      UnidentifiableCombination u;
      u.sensor = "gyro";
      u.axis = i;
      for (int j = 0; j < 7; ++j) {
        const double v = gyro_rank.null_directions(j, c);
        if (v == 0) continue;
        u.parameters.push_back(names[j]);
        u.direction.push_back(v);
      }
      u.relative_singular_value = gyro_rank.null_singular_values(c);
      u.handling = handling;
      r.unidentifiable.push_back(std::move(u));
    }
    AxisProblem pr;
    pr.sensor = "gyro";
    pr.axis = i;
    pr.sigma = Sigmas(pos, &PositionMeans::omega_sigma_dph, opt.gyro_sigma_dph, gyr_src, i);
    pr.sigma_known = gyr_src != SigmaSource::kResiduals;
    pr.sigma_source = gyr_src;
    GYROCAL_ASSIGN_OR_RETURN(pr.stop_covariance, StopCovariance(pos, opt.gyro_noise[i], "gyro", i));
    pr.y.resize(n);
    if (estimate_mg) {
      pr.names = names;
      pr.X = full;
      for (Eigen::Index k = 0; k < n; ++k) pr.y(k) = pos[k].omega_dph[i];
      pr.start = Eigen::VectorXd::Zero(7);
      pr.start(1 + i) = 1.0;
    } else {
      // ω̃_i − (I + M_g)_fixed,i·ω = b_i + G_i·f/g_n.
      pr.names = {names[0], names[4], names[5], names[6]};
      pr.X.resize(n, 4);
      pr.X.col(0) = full.col(0);
      pr.X.rightCols(3) = full.rightCols(3);
      const Vec3& s = opt.gyro_scale_misalignment_fixed[i];
      for (Eigen::Index k = 0; k < n; ++k) {
        const Vec3& w = refs[k].omega_body_dph;
        pr.y(k) = pos[k].omega_dph[i] - (s[0] * w[0] + s[1] * w[1] + s[2] * w[2]);
      }
      pr.start = Eigen::VectorXd::Zero(4);
      const RankReport reduced = mp_internal::AnalyzeRank(pr.X, opt.rank_threshold);
      if (reduced.rank < 4) {
        return InvalidArgumentError(fmt::format(
            "the {}-position scheme cannot identify the gyro {} bias and g-sensitivity (rank {} "
            "of 4)",
            PositionCount(opt.scheme), kAxisName[i], reduced.rank));
      }
    }
    problems.push_back(std::move(pr));
  }
  if (gyro_rank.rank < 7) {
    r.warnings.push_back(fmt::format(
        "the {}-position scheme cannot separate gyro scale/misalignment from g-sensitivity "
        "({} combinations per axis, listed in unidentifiable): gyro.scale_misalignment is not "
        "reported; it was fixed at {} and g_sensitivity is estimated with it. Take M_g from a "
        "rate-table test (analyze rate) or use the 16-position scheme",
        PositionCount(opt.scheme), gyro_rank.null_directions.cols(),
        opt.gyro_scale_misalignment == GyroScaleMisalignmentMode::kFixed ? "the given matrix"
                                                                         : "I (M_g = 0)"));
  }

  std::vector<AxisSolution> sols;
  for (const AxisProblem& pr : problems) sols.push_back(mp_internal::SolveDirect(pr));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<Eigen::VectorXd> thetas,
                           mp_internal::SolveWithCeres(problems, &r.solver));
  for (std::size_t k = 0; k < problems.size(); ++k) {
    const Eigen::VectorXd scale = sols[k].unscaled_covariance.diagonal().cwiseSqrt();
    const double worst = ((thetas[k] - sols[k].theta).cwiseQuotient(scale)).cwiseAbs().maxCoeff();
    if (!(worst <= kSolverAgreement)) {
      return InternalError(
          fmt::format("multi-position fit: Ceres and the direct solution differ by {:.3g} standard "
                      "deviations ({} {})",
                      worst, problems[k].sensor, kAxisName[problems[k].axis]));
    }
  }
  mp_internal::FillResult(pos, refs, problems, sols, thetas, &r);
  return r;
}

}  // namespace gyrocal::analysis
