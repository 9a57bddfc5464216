// ImuModel: the sensor model in its noise-free form, the stop-mean covariance formula
// against its defining double sum, and the simulated stop means against that covariance.
#include "gyrocal/sim/imu_model.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

namespace gyrocal::sim {
namespace {

ImuErrorParams NoiseFree() {
  ImuErrorParams p;
  p.accel_bias_mps2 = {0.1, -0.2, 0.3};
  p.accel_scale_misalignment = {
      {{1.01, 0.002, -0.003}, {0.001, 0.99, 0.004}, {-0.002, 0.003, 1.02}}};
  p.accel_k2_per_mps2 = {1e-4, -2e-4, 3e-4};
  p.gyro_bias_dph = {10, -20, 30};
  p.gyro_scale_misalignment = {{{1.001, 0.01, 0}, {0, 0.999, 0.02}, {0.03, 0, 1.0}}};
  p.gyro_g_sensitivity_dph_per_g = {{{1, 2, 3}, {4, 5, 6}, {7, 8, 9}}};
  return p;
}

TEST(ImuModelTest, NoiseFreeStopIsTheSensorModel) {
  Result<ImuModel> m = ImuModel::Create(NoiseFree(), 1);
  ASSERT_TRUE(m.ok()) << m.status();
  const Vec3d f = {0, 0, 9.8}, w = {0, 10.6, 10.6};
  const StopMean s = m->Stop(f, w, 1.0, 2.0);
  EXPECT_EQ(s.samples, 200);
  // f̃_x = 0.1 + (−0.003)·9.8 + 0 (K2 acts on f_x = 0); exact arithmetic up to rounding.
  constexpr double kRounding = 1e-13;
  EXPECT_NEAR(s.f_mps2[0], 0.1 - 0.003 * 9.8, kRounding);
  EXPECT_NEAR(s.f_mps2[2], 0.3 + 1.02 * 9.8 + 3e-4 * 9.8 * 9.8, kRounding);
  // ω̃_y = −20 + 0.999·10.6 + 0.02·10.6 + 6·(9.8/g_n).
  EXPECT_NEAR(s.omega_dph[1], -20 + 0.999 * 10.6 + 0.02 * 10.6 + 6 * 9.8 / kStandardGravityMps2,
              kRounding * 100);
}

TEST(ImuModelTest, ValidateRejectsNegativeNoise) {
  ImuErrorParams p;
  p.gyro_arw_deg_per_sqrt_h = -1;
  EXPECT_FALSE(ImuModel::Create(p, 1).ok());
  p = ImuErrorParams();
  p.bias_instability_tau_c_s = 0;
  EXPECT_FALSE(p.Validate().ok());
}

// The closed form equals Σ_k Σ_l Cov(x_{s_i+k}, x_{s_j+l})/m² with Cov = σ²φ^|Δ| (+ white).
TEST(ImuModelTest, StopMeanCovarianceMatchesTheDoubleSum) {
  constexpr int kStops = 3;
  constexpr std::int64_t kSettle = 7, kDwell = 11;
  constexpr double kWhite = 0.3, kGm = 2.0, kTau = 0.05, kDt = 0.01;
  const std::vector<double> c = StopMeanCovariance(kStops, kSettle, kDwell, kWhite, kGm, kTau, kDt);
  const double phi = std::exp(-kDt / kTau);
  for (int i = 0; i < kStops; ++i) {
    for (int j = 0; j < kStops; ++j) {
      const std::int64_t si = kSettle + i * (kSettle + kDwell),
                         sj = kSettle + j * (kSettle + kDwell);
      double sum = 0;
      for (std::int64_t k = 0; k < kDwell; ++k) {
        for (std::int64_t l = 0; l < kDwell; ++l) {
          sum += kGm * kGm * std::pow(phi, std::abs(static_cast<double>((sj + l) - (si + k))));
          if (i == j && k == l) sum += kWhite * kWhite;
        }
      }
      sum /= static_cast<double>(kDwell * kDwell);
      // Closed-form geometric sums vs 121 explicit terms: a few ulp per term.
      EXPECT_NEAR(c[i * kStops + j], sum, 1e-13 * sum) << i << "," << j;
    }
  }
}

// Simulated stop means whitened by the exact covariance: Σz² over R runs × stops is
// χ² with ν = 3 axes · R runs · stops dof (mean ν, sd sqrt(2ν)); ±5 sd is a 6e-7
// two-sided chance for a correct model, while a 10 % error in the covariance moves Σz² by
// 0.1·ν ≈ 6 sd here.
TEST(ImuModelTest, StopMeansFollowTheExactCovariance) {
  constexpr int kRuns = 800, kStops = 3;
  constexpr double kSettleS = 0.2, kDwellS = 0.5;
  ImuErrorParams p;
  p.accel_noise_density_mps2_per_sqrt_hz = 0.01;
  p.accel_bias_instability_mps2 = 0.02;
  p.gyro_arw_deg_per_sqrt_h = 0.1;
  p.gyro_bias_instability_dph = 3;
  p.bias_instability_tau_c_s = 0.3;
  const double dt = 1 / p.sample_rate_hz;
  const auto settle = static_cast<std::int64_t>(std::llround(kSettleS / dt));
  const auto dwell = static_cast<std::int64_t>(std::llround(kDwellS / dt));
  auto whitener = [&](double white, double b) {
    const std::vector<double> c =
        StopMeanCovariance(kStops, settle, dwell, white, kGaussMarkovSigmaPerBiasInstability * b,
                           p.bias_instability_tau_c_s, dt);
    const Eigen::Map<const Eigen::Matrix<double, kStops, kStops, Eigen::RowMajor>> cm(c.data());
    return Eigen::Matrix<double, kStops, kStops>(cm).llt();
  };
  const auto la = whitener(AccelWhiteSigmaPerSample(p), p.accel_bias_instability_mps2);
  const auto lg = whitener(GyroWhiteSigmaPerSample(p), p.gyro_bias_instability_dph);
  double chi2_a = 0, chi2_g = 0;
  for (int r = 0; r < kRuns; ++r) {
    ImuModel m = *ImuModel::Create(p, 1000 + r);
    Eigen::Matrix<double, kStops, 3> a, g;
    for (int s = 0; s < kStops; ++s) {
      const StopMean sm = m.Stop({0, 0, 0}, {0, 0, 0}, kSettleS, kDwellS);
      for (int i = 0; i < 3; ++i) {
        a(s, i) = sm.f_mps2[i];
        g(s, i) = sm.omega_dph[i];
      }
    }
    for (int i = 0; i < 3; ++i) {
      chi2_a += la.matrixL().solve(Eigen::Vector3d(a.col(i))).squaredNorm();
      chi2_g += lg.matrixL().solve(Eigen::Vector3d(g.col(i))).squaredNorm();
    }
  }
  const double nu = 3.0 * kRuns * kStops;
  const double band = 5 * std::sqrt(2 * nu);
  EXPECT_NEAR(chi2_a, nu, band);
  EXPECT_NEAR(chi2_g, nu, band);
}

TEST(ImuModelTest, GradeDrawsAreSeededAndScaled) {
  const ImuErrorParams a = DrawImu(ImuGrade::kTactical, 5), b = DrawImu(ImuGrade::kTactical, 5);
  EXPECT_EQ(a.accel_bias_mps2, b.accel_bias_mps2);
  EXPECT_EQ(a.gyro_g_sensitivity_dph_per_g, b.gyro_g_sensitivity_dph_per_g);
  EXPECT_NE(DrawImu(ImuGrade::kTactical, 6).accel_bias_mps2, a.accel_bias_mps2);
  EXPECT_TRUE(a.Validate().ok());
  // A draw is N(0, scale²): beyond 6 scales is a 2e-9 event per term.
  const ImuGradeSpec s = GradeSpec(ImuGrade::kTactical);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(a.accel_bias_mps2[i]), 6 * s.accel_bias_mps2);
    EXPECT_LT(std::abs(a.accel_scale_misalignment[i][i] - 1), 6 * s.accel_scale_factor);
  }
  EXPECT_EQ(ImuGradeName(ImuGrade::kNavigation), "navigation");
}

}  // namespace
}  // namespace gyrocal::sim
