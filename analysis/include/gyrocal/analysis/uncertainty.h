// Uncertainty budgets (docs/methods.md §10; GUM, JCGM 100:2008 §5, uncorrelated inputs).
//
// A budget belongs to one reported number y (its quantity name, unit and value). Each
// component is one input quantity x_i with its standard uncertainty u(x_i) in its own
// unit and its sensitivity coefficient c_i = ∂y/∂x_i, so its contribution to y is
// u_i(y) = |c_i|·u(x_i) in y's unit. The combined standard uncertainty is
// u_c = sqrt(Σ u_i(y)²), the effective degrees of freedom ν_eff follow Welch–Satterthwaite
// (components with no dof given count as infinite, as type B components usually do), and
// the expanded uncertainty is U = k·u_c with k = CoverageFactor(ν_eff), the Student-t
// factor for a 95 % coverage interval (GUM Annex G), unless the budget sets k itself.
//
// The reference standard enters as an ordinary component (kind kTypeB, named by its
// certificate), so a station's certificate flows into every result that uses it.
//
// Value type; not thread-safe for concurrent mutation.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

enum class UncertaintyKind {
  kTypeA,  // evaluated statistically: scatter, fit covariance
  kTypeB,  // other means: certificate, resolution, timing, model
};

// "A" or "B".
const char* UncertaintyKindName(UncertaintyKind kind);

// The coverage probability of every expanded uncertainty gyrocal states by default.
inline constexpr double kCoverageProbability = 0.95;

// k(ν) = t_0.975(ν), the two-sided 95 % coverage factor for a result whose combined standard
// uncertainty has ν (effective) degrees of freedom (GUM G.3–G.4, docs/methods.md §10): the
// exact quantile of Student's t for any real ν > 0 — Welch–Satterthwaite gives non-integer
// ν — and the normal quantile 1.959964 for ν = ∞. NaN for ν ≤ 0 or NaN.
double CoverageFactor(double dof);

struct UncertaintyComponent {
  std::string name;  // e.g. "reference standard (certificate PTB-1234)", "fit covariance"
  UncertaintyKind kind = UncertaintyKind::kTypeB;
  double standard_uncertainty = 0;  // u(x_i), in `unit`
  std::string unit;                 // unit of x_i (may differ from the budget's unit)
  double sensitivity = 1;           // c_i = ∂y/∂x_i, budget unit per `unit`
  // Degrees of freedom of u(x_i); infinity when exactly known (most type B).
  double dof = std::numeric_limits<double>::infinity();

  // |c_i|·u(x_i), in the budget's unit.
  double contribution() const;
};

class UncertaintyBudget {
 public:
  UncertaintyBudget() = default;
  UncertaintyBudget(std::string quantity, std::string unit, double value);

  // Adds a component. A relative component (u given as a fraction of y, e.g. a
  // certificate's 0.05 % = 5e-4) is added with AddRelative: its sensitivity is |y| and
  // its unit "1".
  UncertaintyBudget& Add(UncertaintyComponent component);
  UncertaintyBudget& Add(std::string name, UncertaintyKind kind, double standard_uncertainty,
                         std::string unit, double sensitivity = 1,
                         double dof = std::numeric_limits<double>::infinity());
  UncertaintyBudget& AddRelative(std::string name, UncertaintyKind kind,
                                 double relative_standard_uncertainty,
                                 double dof = std::numeric_limits<double>::infinity());

  const std::string& quantity() const { return quantity_; }
  const std::string& unit() const { return unit_; }
  double value() const { return value_; }
  const std::vector<UncertaintyComponent>& components() const { return components_; }

  // u_c = sqrt(Σ (c_i u_i)²); 0 for an empty budget; NaN if any component is NaN.
  double combined_standard_uncertainty() const;
  // Welch–Satterthwaite ν_eff = u_c⁴ / Σ (c_i u_i)⁴/ν_i; infinity when every ν_i is.
  double effective_dof() const;
  // The k of U = k·u_c: the one set_coverage_factor gave, else CoverageFactor(ν_eff).
  double coverage_factor() const;
  // A coverage factor of the method's own choice, in place of the 95 % factor k(ν_eff).
  void set_coverage_factor(double k) { coverage_factor_ = k; }
  // k·u_c.
  double expanded_uncertainty() const;

  // Every component finite, u ≥ 0, dof > 0 (or infinite), a k that was set > 0.
  Status Validate() const;

 private:
  std::string quantity_;
  std::string unit_;
  double value_ = 0;
  std::optional<double> coverage_factor_;  // unset: k(ν_eff)
  std::vector<UncertaintyComponent> components_;
};

// A value and its expanded uncertainty as text with the digits the uncertainty supports
// (GUM §7.2.6): U rounded to two significant digits, the value rounded to the same decimal
// place, e.g. (6.6012345, 0.000234) → "6.60123", "0.00023"; (12345.6, 230) → "12350",
// "230"; in scientific notation with one exponent each when fixed notation would need more
// than 9 decimals or the numbers are huge, e.g. (6.6012e-12, 2.3e-15) → "6.6012e-12",
// "2.3e-15". With U not positive or not finite (no uncertainty stated) the value keeps 6
// significant digits and `uncertainty` is empty.
struct RoundedMeasurement {
  std::string value;
  std::string uncertainty;
};
RoundedMeasurement RoundToUncertainty(double value, double expanded_uncertainty);

}  // namespace gyrocal::analysis

namespace gyrocal::analysis {

// The budget of the mean of n repeated measurements of one quantity (docs/methods.md §10
// "Means of repeats"), each with its own budget: the value is the mean of theirs; the type A
// components are independent between repeats, so their part is sqrt(Σ u_A,i²)/n — or, when
// larger, the observed scatter s/√n (n − 1 dof: what the repeats really did, including any
// variation no per-repeat budget knows of); each type B component (a reference certificate,
// a time base, a synchronisation: common to every repeat) is carried once, at the mean of
// its contributions, as it does not average down. `quantity` and `unit` name the result.
// The repeats must share the unit; an empty span gives an empty budget.
// `observed_scatter` false: the inputs are not repeats of one quantity but different ones
// averaged by definition (e.g. the means at different pulse widths of a width-dependent
// delay), whose spread is no uncertainty of that mean: the type A part is propagated only.
UncertaintyBudget MeanOfRepeats(std::string quantity, std::string unit,
                                const std::vector<UncertaintyBudget>& repeats,
                                bool observed_scatter = true);

}  // namespace gyrocal::analysis
