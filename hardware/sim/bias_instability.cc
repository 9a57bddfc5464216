#include "gyrocal/sim/bias_instability.h"

#include <algorithm>
#include <cmath>

#include "gyrocal/common/check.h"
#include "gyrocal/sim/random.h"

namespace gyrocal::sim {
namespace {

// τ/Tc at which a single Gauss–Markov Allan deviation peaks (root of dσ²/dτ = 0).
constexpr double kPeakTauOverTc = 1.8926;
// Correlation times extend this factor beyond the band on each side, so that the band's
// edges are not the edges of the mixture's spectrum (docs/simulator.md "Noise
// processes").
constexpr double kBandExtension = 3.0;
constexpr double kComponentsPerDecade = 2.0;
constexpr double kFitPointsPerDecade = 40.0;
constexpr double kFlatnessPointsPerDecade = 100.0;
constexpr double kMaxBandRatio = 1e12;

// (2·ln2/π): Allan variance floor per B².
double FloorVariancePerB2() { return kBiasInstabilityAllanFloor * kBiasInstabilityAllanFloor; }

std::vector<double> LogSpaced(double lo, double hi, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  const double a = std::log(lo);
  const double b = std::log(hi);
  for (int i = 0; i < n; ++i) {
    v[i] = n == 1 ? lo : std::exp(a + (b - a) * i / (n - 1));
  }
  v.back() = hi;
  return v;
}

// min ||A·w − b||₂ by Householder QR without pivoting; `a` is rows × cols, row-major, of
// full column rank. Plain scalar loops on purpose: no SIMD library code, so with FMA
// contraction off (CMakeLists.txt) the weights, and with them every generated sample, are
// the same bits on every CPU.
std::vector<double> SolveLeastSquares(std::vector<double> a, std::size_t rows, std::size_t cols,
                                      std::vector<double> b) {
  GYROCAL_CHECK(rows >= cols && a.size() == rows * cols && b.size() == rows,
                "SolveLeastSquares: bad shape");
  auto at = [&](std::size_t i, std::size_t j) -> double& { return a[i * cols + j]; };
  std::vector<double> v(rows);
  for (std::size_t j = 0; j < cols; ++j) {
    double norm2 = 0;
    for (std::size_t i = j; i < rows; ++i) norm2 += at(i, j) * at(i, j);
    const double alpha = at(j, j) > 0 ? -std::sqrt(norm2) : std::sqrt(norm2);
    double v_norm2 = 0;
    for (std::size_t i = j; i < rows; ++i) {
      v[i] = at(i, j) - (i == j ? alpha : 0.0);
      v_norm2 += v[i] * v[i];
    }
    GYROCAL_CHECK(v_norm2 > 0, "SolveLeastSquares: rank-deficient design matrix");
    auto reflect = [&](auto&& element) {  // x ← x − 2·v·(vᵀx)/(vᵀv)
      double dot = 0;
      for (std::size_t i = j; i < rows; ++i) dot += v[i] * element(i);
      const double f = 2 * dot / v_norm2;
      for (std::size_t i = j; i < rows; ++i) element(i) -= f * v[i];
    };
    for (std::size_t k = j; k < cols; ++k)
      reflect([&](std::size_t i) -> double& { return at(i, k); });
    reflect([&](std::size_t i) -> double& { return b[i]; });
  }
  std::vector<double> w(cols);
  for (std::size_t j = cols; j-- > 0;) {
    double s = b[j];
    for (std::size_t k = j + 1; k < cols; ++k) s -= at(j, k) * w[k];
    w[j] = s / at(j, j);
  }
  return w;
}

int PointCount(double lo, double hi, double per_decade) {
  return std::max(2, static_cast<int>(std::ceil(std::log10(hi / lo) * per_decade)) + 1);
}

}  // namespace

Status GaussMarkovSumOptions::Validate() const {
  if (!std::isfinite(bias_instability) || bias_instability < 0) {
    return InvalidArgumentError("Gauss-Markov sum: bias_instability must be finite and >= 0");
  }
  if (!std::isfinite(dt_s) || dt_s <= 0) {
    return InvalidArgumentError("Gauss-Markov sum: dt_s must be finite and > 0");
  }
  if (!std::isfinite(tau_min_s) || !std::isfinite(tau_max_s) || tau_min_s < dt_s ||
      tau_max_s <= tau_min_s || tau_max_s > kMaxBandRatio * tau_min_s) {
    return InvalidArgumentError(
        "Gauss-Markov sum: need dt_s <= tau_min_s < tau_max_s <= 1e12·tau_min_s");
  }
  return Status::Ok();
}

std::vector<GaussMarkovComponent> GaussMarkovSum::Design(const GaussMarkovSumOptions& o) {
  GYROCAL_CHECK(o.Validate().ok(), "GaussMarkovSum::Design: invalid options");
  const double tc_lo = o.tau_min_s / (kBandExtension * kPeakTauOverTc);
  const double tc_hi = o.tau_max_s * kBandExtension / kPeakTauOverTc;
  const std::vector<double> tc =
      LogSpaced(tc_lo, tc_hi, PointCount(tc_lo, tc_hi, kComponentsPerDecade));
  const std::vector<double> tau = LogSpaced(
      o.tau_min_s, o.tau_max_s, PointCount(o.tau_min_s, o.tau_max_s, kFitPointsPerDecade));

  // Linear in the variances: A(j, i) = AVAR of component i (unit sigma) at τ_j relative to
  // the floor, so the least-squares residual is the relative AVAR error.
  const double floor = FloorVariancePerB2();
  std::vector<double> a(tau.size() * tc.size());
  for (std::size_t j = 0; j < tau.size(); ++j) {
    for (std::size_t i = 0; i < tc.size(); ++i) {
      a[j * tc.size() + i] = GaussMarkovAllanVariance(1.0, tc[i], tau[j]) / floor;
    }
  }
  const std::vector<double> w =  // σ_i²/B²
      SolveLeastSquares(std::move(a), tau.size(), tc.size(), std::vector<double>(tau.size(), 1.0));

  std::vector<GaussMarkovComponent> components(tc.size());
  for (std::size_t i = 0; i < tc.size(); ++i) {
    GYROCAL_CHECK(w[i] > 0, "GaussMarkovSum::Design: non-positive variance (design bug)");
    components[i] = {.sigma = o.bias_instability * std::sqrt(w[i]), .tau_c_s = tc[i]};
  }
  return components;
}

Result<GaussMarkovSum> GaussMarkovSum::Create(const GaussMarkovSumOptions& options,
                                              std::uint64_t seed) {
  GYROCAL_RETURN_IF_ERROR(options.Validate());
  return GaussMarkovSum(options, Design(options), seed);
}

GaussMarkovSum::GaussMarkovSum(const GaussMarkovSumOptions& options,
                               std::vector<GaussMarkovComponent> components, std::uint64_t seed)
    : options_(options), components_(std::move(components)) {
  generators_.reserve(components_.size());
  for (std::size_t i = 0; i < components_.size(); ++i) {
    generators_.emplace_back(components_[i].sigma, components_[i].tau_c_s, options_.dt_s,
                             DeriveSeed(seed, i));
  }
  if (options_.bias_instability > 0) {
    const double target = kBiasInstabilityAllanFloor * options_.bias_instability;
    for (double t :
         LogSpaced(options_.tau_min_s, options_.tau_max_s,
                   PointCount(options_.tau_min_s, options_.tau_max_s, kFlatnessPointsPerDecade))) {
      flatness_ = std::max(flatness_, std::abs(std::sqrt(AllanVariance(t)) / target - 1.0));
    }
  }
}

double GaussMarkovSum::Next() {
  double sum = 0;
  for (GaussMarkov& g : generators_) sum += g.Next();
  return sum;
}

void GaussMarkovSum::Fill(std::span<double> out) {
  for (double& x : out) x = Next();
}

double GaussMarkovSum::AllanVariance(double tau_s) const {
  double sum = 0;
  for (const GaussMarkovComponent& c : components_) {
    sum += GaussMarkovAllanVariance(c.sigma, c.tau_c_s, tau_s);
  }
  return sum;
}

double GaussMarkovSum::SampledAllanVariance(std::int64_t m) const {
  double sum = 0;
  for (const GaussMarkovComponent& c : components_) {
    sum += SampledGaussMarkovAllanVariance(c.sigma, c.tau_c_s, options_.dt_s, m);
  }
  return sum;
}

}  // namespace gyrocal::sim
