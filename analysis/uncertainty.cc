#include "gyrocal/analysis/uncertainty.h"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <utility>

namespace gyrocal::analysis {

const char* UncertaintyKindName(UncertaintyKind kind) {
  return kind == UncertaintyKind::kTypeA ? "A" : "B";
}

double CoverageFactor(double dof) {
  // Two-sided: the quantile at (1 + p)/2 = 0.975.
  constexpr double kUpper = 0.5 * (1 + kCoverageProbability);
  if (!(dof > 0)) return std::numeric_limits<double>::quiet_NaN();
  if (std::isinf(dof)) {
    return boost::math::quantile(boost::math::normal_distribution<double>(), kUpper);
  }
  return boost::math::quantile(boost::math::students_t_distribution<double>(dof), kUpper);
}

double UncertaintyComponent::contribution() const {
  return std::abs(sensitivity) * standard_uncertainty;
}

UncertaintyBudget::UncertaintyBudget(std::string quantity, std::string unit, double value)
    : quantity_(std::move(quantity)), unit_(std::move(unit)), value_(value) {}

UncertaintyBudget& UncertaintyBudget::Add(UncertaintyComponent component) {
  components_.push_back(std::move(component));
  return *this;
}

UncertaintyBudget& UncertaintyBudget::Add(std::string name, UncertaintyKind kind,
                                          double standard_uncertainty, std::string unit,
                                          double sensitivity, double dof) {
  return Add(UncertaintyComponent{std::move(name), kind, standard_uncertainty, std::move(unit),
                                  sensitivity, dof});
}

UncertaintyBudget& UncertaintyBudget::AddRelative(std::string name, UncertaintyKind kind,
                                                  double relative_standard_uncertainty,
                                                  double dof) {
  return Add(UncertaintyComponent{std::move(name), kind, relative_standard_uncertainty, "1",
                                  std::abs(value_), dof});
}

double UncertaintyBudget::combined_standard_uncertainty() const {
  // Scaled sum of squares: contributions can span many decades.
  double scale = 0;
  for (const UncertaintyComponent& c : components_) {
    const double u = c.contribution();
    if (std::isnan(u)) return u;
    scale = std::max(scale, u);
  }
  if (scale == 0 || !std::isfinite(scale)) return scale;
  double s = 0;
  for (const UncertaintyComponent& c : components_) {
    const double r = c.contribution() / scale;
    s += r * r;
  }
  return scale * std::sqrt(s);
}

double UncertaintyBudget::effective_dof() const {
  const double uc = combined_standard_uncertainty();
  if (!(uc > 0)) return std::numeric_limits<double>::infinity();
  double denom = 0;
  for (const UncertaintyComponent& c : components_) {
    if (std::isinf(c.dof)) continue;
    const double r = c.contribution() / uc;
    denom += r * r * r * r / c.dof;
  }
  return denom > 0 ? 1.0 / denom : std::numeric_limits<double>::infinity();
}

double UncertaintyBudget::coverage_factor() const {
  return coverage_factor_ ? *coverage_factor_ : CoverageFactor(effective_dof());
}

double UncertaintyBudget::expanded_uncertainty() const {
  return coverage_factor() * combined_standard_uncertainty();
}

Status UncertaintyBudget::Validate() const {
  if (coverage_factor_ && (!(*coverage_factor_ > 0) || !std::isfinite(*coverage_factor_))) {
    return InvalidArgumentError(
        fmt::format("{}: coverage factor must be positive, got {}", quantity_, *coverage_factor_));
  }
  for (const UncertaintyComponent& c : components_) {
    if (!std::isfinite(c.standard_uncertainty) || c.standard_uncertainty < 0) {
      return InvalidArgumentError(
          fmt::format("{}: component '{}' has standard uncertainty {} (must be finite and >= 0)",
                      quantity_, c.name, c.standard_uncertainty));
    }
    if (!std::isfinite(c.sensitivity)) {
      return InvalidArgumentError(
          fmt::format("{}: component '{}' has sensitivity {}", quantity_, c.name, c.sensitivity));
    }
    if (!(c.dof > 0)) {
      return InvalidArgumentError(fmt::format(
          "{}: component '{}' has {} degrees of freedom (must be > 0)", quantity_, c.name, c.dof));
    }
  }
  return Status();
}

RoundedMeasurement RoundToUncertainty(double value, double u) {
  if (!(u > 0) || !std::isfinite(u) || !std::isfinite(value)) {
    return {fmt::format("{:.6g}", value), ""};
  }
  // U = d.d × 10^e after rounding to two significant digits (a carry, 9.96 → 10, moves e).
  int e = static_cast<int>(std::floor(std::log10(u)));
  double q = std::pow(10.0, e - 1);
  double ur = std::round(u / q) * q;
  if (ur >= std::pow(10.0, e + 1)) {
    ++e;
    q *= 10;
    ur = std::round(u / q) * q;
  }
  const int decimals = 1 - e;
  const double vr = std::round(value / q) * q;
  if (decimals >= 0 && decimals <= 9 && std::abs(vr) < 1e12) {
    return {fmt::format("{:.{}f}", vr, decimals), fmt::format("{:.{}f}", ur, decimals)};
  }
  if (decimals < 0 && std::abs(vr) < 1e15 && ur < 1e15) {
    return {fmt::format("{:.0f}", vr), fmt::format("{:.0f}", ur)};
  }
  // Scientific: the value's digits down to U's second digit.
  const int ev = vr != 0 ? static_cast<int>(std::floor(std::log10(std::abs(vr)))) : e;
  const int digits = std::max(0, ev - (e - 1));
  return {fmt::format("{:.{}e}", vr, digits), fmt::format("{:.1e}", ur)};
}

}  // namespace gyrocal::analysis

namespace gyrocal::analysis {

UncertaintyBudget MeanOfRepeats(std::string quantity, std::string unit,
                                const std::vector<UncertaintyBudget>& repeats,
                                bool observed_scatter) {
  if (repeats.empty()) return UncertaintyBudget(std::move(quantity), std::move(unit), 0);
  const auto n = static_cast<double>(repeats.size());
  double mean = 0;
  for (const UncertaintyBudget& b : repeats) mean += b.value() / n;
  UncertaintyBudget out(std::move(quantity), unit, mean);
  // Type A: each repeat's part, combined; its dof by Welch–Satterthwaite over the repeats.
  double var_a = 0, den_a = 0;
  // Type B: by component name, the mean contribution (the first repeat's order).
  std::vector<std::pair<std::string, double>> common;
  std::vector<double> common_dof;
  for (const UncertaintyBudget& b : repeats) {
    double va = 0, da = 0;
    for (const UncertaintyComponent& c : b.components()) {
      const double u = c.contribution();
      if (c.kind == UncertaintyKind::kTypeA) {
        va += u * u;
        if (std::isfinite(c.dof)) da += u * u * u * u / c.dof;
        continue;
      }
      auto it = std::find_if(common.begin(), common.end(),
                             [&](const auto& e) { return e.first == c.name; });
      if (it == common.end()) {
        common.emplace_back(c.name, 0);
        common_dof.push_back(c.dof);
        it = common.end() - 1;
      }
      it->second += u / n;
    }
    var_a += va / (n * n);
    den_a += da / (n * n * n * n);
  }
  double scatter = 0;
  for (const UncertaintyBudget& b : repeats) scatter += (b.value() - mean) * (b.value() - mean);
  const double s_mean = repeats.size() > 1 ? std::sqrt(scatter / (n - 1) / n) : 0;
  const double u_a = std::sqrt(var_a);
  if (observed_scatter && repeats.size() > 1 && s_mean > u_a) {
    out.Add("scatter of the repeats (observed, s/sqrt(n))", UncertaintyKind::kTypeA, s_mean, unit,
            1, n - 1);
  } else if (u_a > 0) {
    out.Add(fmt::format("type A of the {} repeats (propagated, independent)", repeats.size()),
            UncertaintyKind::kTypeA, u_a, unit, 1,
            den_a > 0 ? var_a * var_a / den_a : std::numeric_limits<double>::infinity());
  }
  for (std::size_t i = 0; i < common.size(); ++i) {
    out.Add(common[i].first, UncertaintyKind::kTypeB, common[i].second, unit, 1, common_dof[i]);
  }
  return out;
}

}  // namespace gyrocal::analysis
