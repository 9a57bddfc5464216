// Multi-position fit on exact (noise-free) data: recovery, identifiability reporting, heading,
// both directions, orientation and input checks, weighting and budgets.
#include "gyrocal/analysis/multiposition.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include <fmt/format.h>

#include "gyrocal/analysis/earth.h"
#include "gyrocal/sim/imu_model.h"
#include "multiposition_test_util.h"

namespace gyrocal::analysis {
namespace {

using ::testing::AllOf;
using testing::ExactPositions;
using ::testing::HasSubstr;

constexpr double kLat = 45.0, kHeight = 100.0;
const double kG = NormalGravityMps2(kLat, kHeight);

// Exact data: the least-squares solution reproduces the truth up to rounding, which is
// ~ cond·n·eps·|y|. With |y| ≲ 10 m/s² (accelerometer) and ≲ 1e3 deg/h (consumer gyro
// bias), eps = 2.2e-16 and cond·n ≲ 1e3 (unit-scaled columns, 16 rows), the parameter
// errors stay below:
constexpr double kExactAccelBias = 1e-11;   // m/s²   (1e3·eps·10)·~5
constexpr double kExactAccelScale = 1e-12;  // 1      (/g)
constexpr double kExactK2 = 1e-13;          // 1/(m/s²) (/g²)
constexpr double kExactGyroBias = 1e-9;     // deg/h  (1e3·eps·1e3)·~5
constexpr double kExactGyroScale = 1e-10;   // 1      (/|ω| ≈ 15 deg/h)
constexpr double kExactGSens = 1e-9;        // deg/h per g

MultipositionOptions Options(MultipositionScheme s, double heading = 0) {
  MultipositionOptions o;
  o.scheme = s;
  o.latitude_deg = kLat;
  o.height_m = kHeight;
  o.heading_deg = heading;
  return o;
}

void ExpectAccelExact(const MultipositionResult& r, const sim::ImuErrorParams& t) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.accelerometer.bias_mps2[i], t.accel_bias_mps2[i], kExactAccelBias) << i;
    EXPECT_NEAR(r.accelerometer.k2_per_mps2[i], t.accel_k2_per_mps2[i], kExactK2) << i;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(r.accelerometer.scale_misalignment[i][j], t.accel_scale_misalignment[i][j],
                  kExactAccelScale)
          << i << j;
    }
  }
}

void ExpectGyroBiasAndGExact(const MultipositionResult& r, const sim::ImuErrorParams& t) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.gyro.bias_dph[i], t.gyro_bias_dph[i], kExactGyroBias) << i;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(r.gyro.g_sensitivity_dph_per_g[i][j], t.gyro_g_sensitivity_dph_per_g[i][j],
                  kExactGSens)
          << i << j;
    }
  }
}

TEST(MultipositionTest, SixteenPositionRecoversEveryParameterExactly) {
  for (sim::ImuGrade grade : {sim::ImuGrade::kConsumerMems, sim::ImuGrade::kTactical}) {
    const sim::ImuErrorParams t = sim::DrawImu(grade, 11);
    const auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
    Result<MultipositionResult> r =
        AnalyzeMultiposition(pos, Options(MultipositionScheme::kSixteenPosition));
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_TRUE(r->unidentifiable.empty());
    ASSERT_TRUE(r->gyro.scale_misalignment_estimated);
    ExpectAccelExact(*r, t);
    ExpectGyroBiasAndGExact(*r, t);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        EXPECT_NEAR(r->gyro.scale_misalignment[i][j], t.gyro_scale_misalignment[i][j],
                    kExactGyroScale);
      }
    }
    EXPECT_EQ(r->gravity_source, "WGS-84 normal gravity");
    EXPECT_DOUBLE_EQ(r->gravity_mps2, kG);
    // A linear problem: one Gauss–Newton step, then a step that confirms the minimum.
    EXPECT_TRUE(r->solver.converged) << r->solver.termination;
    EXPECT_LE(r->solver.iterations, 3);
    EXPECT_EQ(r->residuals.size(), 16u);
    ASSERT_EQ(r->fits.size(), 6u);
    EXPECT_EQ(r->fits[0].dof, 16 - 5);
    EXPECT_EQ(r->fits[3].dof, 16 - 7);
    EXPECT_EQ(r->fits[0].sigma_source, SigmaSource::kResiduals);
  }
}

// Design of the gyro model for the references of a fit: [1, ω, f/g_n] per position.
Eigen::MatrixXd GyroDesign(const MultipositionResult& r) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(r.residuals.size()), 7);
  for (std::size_t k = 0; k < r.residuals.size(); ++k) {
    const auto& w = r.residuals[k].omega_reference_dph;
    const auto& f = r.residuals[k].f_reference_mps2;
    x.row(static_cast<Eigen::Index>(k)) << 1, w[0], w[1], w[2], f[0] / kStandardGravityMps2,
        f[1] / kStandardGravityMps2, f[2] / kStandardGravityMps2;
  }
  return x;
}

TEST(MultipositionTest, EightPositionReportsTheGyroScaleVersusGSensitivityConfusion) {
  sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 3);
  const auto pos = ExactPositions(t, MultipositionScheme::kEightPosition, kLat, 0, kG);
  Result<MultipositionResult> r =
      AnalyzeMultiposition(pos, Options(MultipositionScheme::kEightPosition));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->gyro.scale_misalignment_estimated);
  // Rank 15/21 (docs/methods.md §9.7), i.e. two combinations per gyro axis.
  ASSERT_EQ(r->unidentifiable.size(), 6u);
  const Eigen::MatrixXd x = GyroDesign(*r);
  const std::vector<std::string> names = {"bias_dph", "scale_misalignment", "g_sensitivity"};
  for (const UnidentifiableCombination& u : r->unidentifiable) {
    EXPECT_EQ(u.sensor, "gyro");
    EXPECT_LT(u.relative_singular_value, 1e-12);  // exactly collinear: rounding level
    bool has_scale = false, has_g = false;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(7);
    for (std::size_t k = 0; k < u.parameters.size(); ++k) {
      const std::string& p = u.parameters[k];
      EXPECT_THAT(p, HasSubstr("gyro."));
      EXPECT_THAT(p, ::testing::Not(HasSubstr("bias")));  // the bias is identifiable
      has_scale |= p.find("scale_misalignment") != std::string::npos;
      has_g |= p.find("g_sensitivity") != std::string::npos;
      const int col = p.find("scale_misalignment") != std::string::npos
                          ? 1 + (p[p.size() - 2] - '0')
                          : 4 + (p[p.size() - 2] - '0');
      d(col) = u.direction[k];
    }
    EXPECT_TRUE(has_scale && has_g);
    // The direction changes no reference-driven output (|X·d| at rounding of |X|·|d|).
    EXPECT_LT((x * d).norm(), 1e-12 * x.norm() * d.norm());
    EXPECT_THAT(u.handling, HasSubstr("not estimated"));
  }
  EXPECT_THAT(r->warnings,
              ::testing::Contains(AllOf(HasSubstr("cannot separate"), HasSubstr("16-position"))));
  ExpectAccelExact(*r, t);
  // The gyro bias is orthogonal to the confusion (every f and ω column sums to zero over
  // each tumble), so it is exact even though M_g ≠ 0 was assumed 0.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r->gyro.bias_dph[i], t.gyro_bias_dph[i], kExactGyroBias);
  // With the true M_g supplied (as from a rate test), G is exact too.
  MultipositionOptions o = Options(MultipositionScheme::kEightPosition);
  o.gyro_scale_misalignment_fixed = t.gyro_scale_misalignment;
  Result<MultipositionResult> k = AnalyzeMultiposition(pos, o);
  ASSERT_TRUE(k.ok()) << k.status();
  ExpectGyroBiasAndGExact(*k, t);
}

TEST(MultipositionTest, NonZeroHeadingIsUsed) {
  constexpr double kHeading = 30.0;
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 4);
  const auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, kHeading, kG);
  Result<MultipositionResult> r =
      AnalyzeMultiposition(pos, Options(MultipositionScheme::kSixteenPosition, kHeading));
  ASSERT_TRUE(r.ok()) << r.status();
  ExpectAccelExact(*r, t);
  ExpectGyroBiasAndGExact(*r, t);
  // The same data taken as heading 0: Earth rate is misassigned, the gyro fit cannot
  // match (residuals of the order of Ω·sin 30° ≈ 5 deg/h, far above rounding).
  Result<MultipositionResult> wrong =
      AnalyzeMultiposition(pos, Options(MultipositionScheme::kSixteenPosition, 0));
  ASSERT_TRUE(wrong.ok());
  EXPECT_GT(wrong->fits[3].residual_rms, 0.1);
  EXPECT_LT(r->fits[3].residual_rms, kExactGyroBias);
}

TEST(MultipositionTest, CompensationInvertsTheSensorModel) {
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kConsumerMems, 8);
  const auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  Result<MultipositionResult> r =
      AnalyzeMultiposition(pos, Options(MultipositionScheme::kSixteenPosition));
  ASSERT_TRUE(r.ok()) << r.status();
  const AccelerometerErrorModel am = r->accelerometer.model();
  const GyroErrorModel gm = r->gyro.model();
  const Vec3 f = {3.0, -7.0, 5.5}, w = {100.0, -50.0, 20.0};
  Result<Vec3> fc = CompensateAccelerometer(am, AccelerometerOutput(am, f));
  Result<Vec3> wc = CompensateGyro(gm, GyroOutput(gm, w, f), f);
  ASSERT_TRUE(fc.ok() && wc.ok());
  // Round trip through a 1 % matrix and its inverse: a few ulp of |f|, |ω|.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR((*fc)[i], f[i], 1e-13);
    EXPECT_NEAR((*wc)[i], w[i], 1e-11);
  }
  // The reported inverse is the inverse of the reported sensor matrix.
  const Mat3& s = r->accelerometer.scale_misalignment;
  const Mat3& c = r->compensation.accel_inverse_scale_misalignment;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double p = 0;
      for (int k = 0; k < 3; ++k) p += s[i][k] * c[k][j];
      EXPECT_NEAR(p, i == j ? 1 : 0, 1e-14);
    }
  }
}

TEST(MultipositionTest, WrongOrientationIsCaughtNamingThePosition) {
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kConsumerMems, 2);
  auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  auto flipped = pos;
  flipped[2].f_mps2[2] = -flipped[2].f_mps2[2];  // position 3 with z inverted
  Result<MultipositionResult> r =
      AnalyzeMultiposition(flipped, Options(MultipositionScheme::kSixteenPosition));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(),
              AllOf(HasSubstr("position 3 (x E, y S, z D)"), HasSubstr("accelerometer z"),
                    HasSubstr("wrong sign of g")));
  // Positions 5 and 6 recorded in each other's orientation.
  auto swapped = pos;
  std::swap(swapped[4].position, swapped[5].position);
  r = AnalyzeMultiposition(swapped, Options(MultipositionScheme::kSixteenPosition));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("position 6"));
}

TEST(MultipositionTest, BadInputsAreRejected) {
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 1);
  const auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  const MultipositionOptions o = Options(MultipositionScheme::kSixteenPosition);
  auto fails_with = [&](std::vector<PositionMeans> p, MultipositionOptions opt, const char* text) {
    Result<MultipositionResult> r = AnalyzeMultiposition(p, opt);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr(text));
  };
  fails_with({pos.begin(), pos.end() - 1}, o, "needs 16 positions");
  fails_with(pos, Options(MultipositionScheme::kEightPosition), "needs 8 positions");
  auto dup = pos;
  dup[9].position = 3;
  fails_with(dup, o, "position 3 appears twice (rows 3 and 10)");
  auto out = pos;
  out[0].position = 17;
  fails_with(out, o, "position 17 is outside 1..16");
  auto nan = pos;
  nan[4].omega_dph[1] = std::nan("");
  fails_with(nan, o, "position 5: gyro output y is not finite");
  MultipositionOptions no_lat = o;
  no_lat.latitude_deg = std::nan("");
  fails_with(pos, no_lat, "latitude");
  MultipositionOptions neg_g = o;
  neg_g.gravity_mps2 = -9.8;
  fails_with(pos, neg_g, "must be positive");
  auto partial = pos;
  partial[0].f_sigma_mps2 = {1e-4, 1e-4, 1e-4};
  fails_with(partial, o, "accelerometer sigma is given for 1 of 16 positions");
}

TEST(MultipositionTest, GivenSigmaSetsTheCovarianceAndResidualsScaleItOtherwise) {
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 9);
  auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  // A known perturbation so the residual variance is not zero.
  for (std::size_t k = 0; k < pos.size(); ++k) pos[k].f_mps2[0] += (k % 3 == 0 ? 1e-4 : -0.5e-4);
  MultipositionOptions o = Options(MultipositionScheme::kSixteenPosition);
  Result<MultipositionResult> est = AnalyzeMultiposition(pos, o);
  o.accel_sigma_mps2 = {2e-4, 2e-4, 2e-4};
  Result<MultipositionResult> given = AnalyzeMultiposition(pos, o);
  ASSERT_TRUE(est.ok() && given.ok());
  EXPECT_EQ(given->fits[0].sigma_source, SigmaSource::kPerSensor);
  // Same weights (uniform), so the covariances differ exactly by s²/σ².
  const double s = est->fits[0].residual_sigma;
  ASSERT_GT(s, 0);
  const double ratio =
      given->accelerometer.bias_mps2_uncertainty[0] / est->accelerometer.bias_mps2_uncertainty[0];
  EXPECT_NEAR(ratio, 2e-4 / s, 1e-12);
  // χ² with estimated σ is the dof by construction.
  EXPECT_NEAR(est->fits[0].chi2, est->fits[0].dof, 1e-9);
  // Budgets: every parameter, the original nine first (accelerometer bias and scale factor
  // per axis, gyro bias per axis), then 6 accelerometer off-diagonals, 3 K2, 9 I + M_g
  // (estimated: 16 positions) and 9 G.
  ASSERT_EQ(given->budgets.size(), 36u);
  ASSERT_EQ(given->budget_parameters.size(), 36u);
  EXPECT_EQ(given->budget_parameters[1], "accelerometer.scale_misalignment[0][0]");
  EXPECT_EQ(given->budget_parameters[6], "gyro.bias_dph[0]");
  EXPECT_EQ(given->FindBudget("gyro.g_sensitivity_dph_per_g[2][1]")->unit(), "deg/h/g");
  const UncertaintyBudget& sf = given->budgets[1];
  EXPECT_THAT(sf.quantity(), HasSubstr("scale factor"));
  ASSERT_EQ(sf.components().size(), 5u);
  EXPECT_EQ(sf.value(), given->accelerometer.scale_misalignment[0][0]);
  // Gravity: a reference scaled by (1 + ε) scales the fitted S by 1/(1 + ε).
  EXPECT_NEAR(sf.components()[1].contribution(),
              given->accelerometer.scale_misalignment[0][0] * 3e-4 / kG, 1e-15);
  EXPECT_EQ(sf.components()[0].standard_uncertainty,
            given->accelerometer.scale_misalignment_uncertainty[0][0]);
  // K2 and G follow g too: f ∝ g turns K2·f² into K2·(1 + ε)²·f² and G·f into G·(1 + ε)·f.
  const UncertaintyBudget* k2 = given->FindBudget("accelerometer.k2_per_mps2[0]");
  // (−A·∂h/∂g: exact up to the rounding of A·X = I, ~1e-12 relative of the larger terms
  // S·f that K2 and G ride on, so 1e-8 of these small values.)
  constexpr double kRoundingRelative = 1e-8;
  EXPECT_NEAR(k2->components()[1].sensitivity, -2 * given->accelerometer.k2_per_mps2[0] / kG,
              kRoundingRelative * std::abs(given->accelerometer.k2_per_mps2[0]) / kG);
  const UncertaintyBudget* gs = given->FindBudget("gyro.g_sensitivity_dph_per_g[1][2]");
  EXPECT_NEAR(gs->components()[1].sensitivity, -given->gyro.g_sensitivity_dph_per_g[1][2] / kG,
              kRoundingRelative * std::abs(given->gyro.g_sensitivity_dph_per_g[1][2]) / kG);
  // The gyro biases and scale factors do not depend on g.
  EXPECT_NEAR(given->FindBudget("gyro.bias_dph[0]")->components()[1].sensitivity, 0, 1e-9);
}

// The latitude and heading components: their sensitivities predict what a refit of exact
// data taken at a slightly different latitude or heading gives. δ = 0.01°: the second-order
// remainder is ~δ (in rad, 1.7e-4) relative, so 1e-3 of the shift, plus the rounding of
// exact data (kExact*).
TEST(MultipositionTest, LatitudeAndHeadingSensitivitiesPredictARefit) {
  constexpr double kDeltaDeg = 0.01;
  constexpr double kRelative = 1e-3;
  for (const MultipositionScheme scheme :
       {MultipositionScheme::kEightPosition, MultipositionScheme::kSixteenPosition}) {
    const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 5);
    MultipositionOptions o = Options(scheme, 20);
    // The 8-position scheme cannot estimate I + M_g: give it the truth, else the model's
    // outputs (and so its sensitivities) are off by M_g (300 ppm) of the Earth rate.
    o.gyro_scale_misalignment_fixed = t.gyro_scale_misalignment;
    Result<MultipositionResult> base =
        AnalyzeMultiposition(ExactPositions(t, scheme, kLat, 20, kG), o);
    ASSERT_TRUE(base.ok()) << base.status();
    const double g_moved = NormalGravityMps2(kLat + kDeltaDeg, kHeight);
    Result<MultipositionResult> lat =
        AnalyzeMultiposition(ExactPositions(t, scheme, kLat + kDeltaDeg, 20, g_moved), o);
    Result<MultipositionResult> head =
        AnalyzeMultiposition(ExactPositions(t, scheme, kLat, 20 + kDeltaDeg, kG), o);
    ASSERT_TRUE(lat.ok() && head.ok());
    for (std::size_t b = 0; b < base->budgets.size(); ++b) {
      const UncertaintyBudget& u = base->budgets[b];
      const double exact = u.unit() == "m/s^2"   ? kExactAccelBias
                           : u.unit() == "deg/h" ? kExactGyroBias
                                                 : kExactGSens;
      // The fit used kLat (heading 20) while the data followed kLat + δ: θ moved by −c·δ.
      for (const auto& [moved, c] : {std::pair{&*lat, 3}, std::pair{&*head, 4}}) {
        const double shift = moved->budgets[b].value() - u.value();
        const double predicted = -u.components()[c].sensitivity * kDeltaDeg;
        EXPECT_NEAR(shift, predicted, kRelative * std::abs(predicted) + 2 * exact)
            << PositionCount(scheme) << " positions, " << u.quantity() << ", "
            << u.components()[c].name;
      }
    }
    // A common heading error δA turns the horizontal Earth rate Ω·cos φ: in the 8-position
    // scheme the x and y gyros see ∓Ω·cos φ·δA along the tumble axis in half of the
    // positions, so their biases move by ½·Ω·cos φ·δA; the heading reversal of the
    // 16-position scheme cancels it.
    // At heading 0 (at A it is cos A of that); the tactical draw's I + M_g differs from I by
    // a few 1e-4, which scales these terms: 2e-3 relative.
    constexpr double kGyroScaleRelative = 2e-3;
    Result<MultipositionResult> north =
        AnalyzeMultiposition(ExactPositions(t, scheme, kLat, 0, kG), Options(scheme, 0));
    ASSERT_TRUE(north.ok());
    const double half = 0.5 * kEarthRateDph * std::cos(kLat * M_PI / 180) * M_PI / 180;
    for (int i = 0; i < 2; ++i) {
      const double c =
          north->FindBudget(fmt::format("gyro.bias_dph[{}]", i))->components()[4].sensitivity;
      if (scheme == MultipositionScheme::kEightPosition) {
        EXPECT_NEAR(std::abs(c), half, kGyroScaleRelative * half) << i;
      } else {
        EXPECT_NEAR(c, 0, kGyroScaleRelative * half) << i;
      }
    }
  }
}

// A noise model of a channel replaces its independent-stop covariance by A·Σ·Aᵀ with the
// model's Σ (here white + Gauss–Markov, checked against the simulator's exact discrete
// covariance of its means: the continuous form differs by O(dt/T_c) ≈ 2e-4); the estimates
// do not change, and the independence warning names only the axes without a model.
TEST(MultipositionTest, NoiseModelGivesTheSandwichCovarianceOfCorrelatedStops) {
  constexpr double kDt = 0.01, kSettle = 10, kDwell = 120;
  constexpr double kContinuousVsSampled = 2e-3;
  const sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 3);
  auto pos = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  for (std::size_t k = 0; k < pos.size(); ++k) {
    pos[k].f_mps2[1] += (k % 2 == 0 ? 3e-5 : -2e-5);  // residuals, so s > 0
    pos[k].start_s = static_cast<double>(k) * (kSettle + kDwell) + kSettle;
    pos[k].duration_s = kDwell;
  }
  MultipositionOptions o = Options(MultipositionScheme::kSixteenPosition);
  Result<MultipositionResult> plain = AnalyzeMultiposition(pos, o);
  const double n_a = 5e-4, b_a = 2.5e-4, tau_c = 120 / kGaussMarkovPeakTauPerTauC;
  o.accel_noise[1] = {
      .white = n_a, .bias_instability = b_a, .correlation_time_s = tau_c, .source = "test"};
  Result<MultipositionResult> model = AnalyzeMultiposition(pos, o);
  ASSERT_TRUE(plain.ok() && model.ok()) << model.status();
  EXPECT_EQ(model->accelerometer.bias_mps2[1], plain->accelerometer.bias_mps2[1]);
  EXPECT_EQ(model->fits[1].covariance_source, CovarianceSource::kNoiseModel);
  EXPECT_EQ(model->fits[0].covariance_source, CovarianceSource::kResidualScatter);
  // Σ of the simulator's sampled process: consecutive stops of settle + dwell samples.
  const std::vector<double> c = sim::StopMeanCovariance(
      16, std::llround(kSettle / kDt), std::llround(kDwell / kDt), n_a / std::sqrt(kDt),
      sim::kGaussMarkovSigmaPerBiasInstability * b_a, tau_c, kDt);
  const Eigen::MatrixXd sigma =
      Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(c.data(), 16, 16);
  Eigen::MatrixXd x(16, 5);
  for (int k = 0; k < 16; ++k) {
    const Vec3 f = ReferenceAt(k + 1, kLat, 0, kG).f_body_mps2;
    x.row(k) << 1, f[0], f[1], f[2], f[1] * f[1];
  }
  const Eigen::MatrixXd a = x.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd want = a * sigma * a.transpose();
  const Eigen::Map<const Eigen::Matrix<double, 5, 5, Eigen::RowMajor>> got(
      model->fits[1].covariance.data());
  for (int j = 0; j < 5; ++j) {
    EXPECT_NEAR(std::sqrt(got(j, j)) / std::sqrt(want(j, j)), 1, kContinuousVsSampled) << j;
  }
  EXPECT_EQ(model->accelerometer.bias_mps2_uncertainty[1], std::sqrt(got(0, 0)));
  // Type B with infinite dof: evaluated from the noise terms, not from this test's scatter.
  const UncertaintyComponent& fit = model->budgets[2].components()[0];
  EXPECT_THAT(fit.name, HasSubstr("noise model"));
  EXPECT_EQ(fit.kind, UncertaintyKind::kTypeB);
  EXPECT_TRUE(std::isinf(fit.dof));
  EXPECT_THAT(model->warnings,
              ::testing::Contains(AllOf(HasSubstr("uncertainties of accelerometer x, accelerometer "
                                                  "z, gyro x, gyro y, gyro z treat"),
                                        HasSubstr("independent"))));
  for (int i = 0; i < 3; ++i) {
    o.accel_noise[i] = o.accel_noise[1];
    o.gyro_noise[i] = {.white = 0.05 * 60, .source = "test"};
  }
  Result<MultipositionResult> all = AnalyzeMultiposition(pos, o);
  ASSERT_TRUE(all.ok());
  EXPECT_THAT(all->warnings, ::testing::Not(::testing::Contains(HasSubstr("independent"))));
  // A model needs the stops' times.
  pos[3].duration_s = 0;
  EXPECT_THAT(AnalyzeMultiposition(pos, o).status().message(),
              HasSubstr("position 4: the accelerometer x noise model needs every position's "
                        "start_s and duration_s"));
  pos[3].duration_s = kDwell;
  pos[3].start_s = pos[2].start_s + 1;
  EXPECT_THAT(AnalyzeMultiposition(pos, o).status().message(), HasSubstr("overlap"));
}

// Table angle: independent random rotations of each position (σ_θ about each axis) acting
// on exact data move the estimates; their RMS over many draws must match the budget's
// first-order prediction. 400 draws estimate an RMS to ±3.5 % (1σ); 5σ ≈ 18 %.
TEST(MultipositionTest, TableAngleBudgetMatchesRandomOrientationErrors) {
  constexpr int kDraws = 400;
  constexpr double kSigmaRad = 1e-5;  // 2″
  constexpr double kRmsTolerance = 0.18;
  sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, 21);
  t.accel_noise_density_mps2_per_sqrt_hz = t.accel_bias_instability_mps2 = 0;
  t.gyro_arw_deg_per_sqrt_h = t.gyro_bias_instability_dph = 0;
  sim::ImuModel imu = *sim::ImuModel::Create(t, 1);
  MultipositionOptions o = Options(MultipositionScheme::kSixteenPosition);
  o.table_angle_uncertainty_rad = kSigmaRad;
  o.accel_sigma_mps2 = {1e-5, 1e-5, 1e-5};  // any σ: the budget's angle part does not use it
  o.gyro_sigma_dph = {0.01, 0.01, 0.01};
  const auto nominal = ExactPositions(t, MultipositionScheme::kSixteenPosition, kLat, 0, kG);
  Result<MultipositionResult> base = AnalyzeMultiposition(nominal, o);
  ASSERT_TRUE(base.ok());
  sim::Rng rng(77);
  double ss_ab = 0, ss_sf = 0, ss_gb = 0;
  for (int d = 0; d < kDraws; ++d) {
    auto pos = nominal;
    for (PositionMeans& p : pos) {
      const PositionReference r = ReferenceAt(p.position, kLat, 0, kG);
      const Vec3 phi = {kSigmaRad * rng.Gaussian(), kSigmaRad * rng.Gaussian(),
                        kSigmaRad * rng.Gaussian()};
      auto rot = [&](const Vec3& v) {  // v − φ × v: first-order rotation
        return Vec3{v[0] - (phi[1] * v[2] - phi[2] * v[1]), v[1] - (phi[2] * v[0] - phi[0] * v[2]),
                    v[2] - (phi[0] * v[1] - phi[1] * v[0])};
      };
      const Vec3 f = rot(r.f_body_mps2), w = rot(r.omega_body_dph);
      p.f_mps2 = imu.AccelerometerOutput(f);
      p.omega_dph = imu.GyroOutput(w, f);
    }
    Result<MultipositionResult> r = AnalyzeMultiposition(pos, o);
    ASSERT_TRUE(r.ok());
    ss_ab += std::pow(r->accelerometer.bias_mps2[0] - base->accelerometer.bias_mps2[0], 2);
    ss_sf += std::pow(
        r->accelerometer.scale_misalignment[0][0] - base->accelerometer.scale_misalignment[0][0],
        2);
    ss_gb += std::pow(r->gyro.bias_dph[0] - base->gyro.bias_dph[0], 2);
  }
  auto predicted = [&](int b) { return base->budgets[b].components()[2].contribution(); };
  EXPECT_NEAR(std::sqrt(ss_ab / kDraws) / predicted(0), 1.0, kRmsTolerance);
  EXPECT_NEAR(std::sqrt(ss_sf / kDraws) / predicted(1), 1.0, kRmsTolerance);
  EXPECT_NEAR(std::sqrt(ss_gb / kDraws) / predicted(6), 1.0, kRmsTolerance);
}

}  // namespace
}  // namespace gyrocal::analysis
