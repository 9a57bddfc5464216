#include "gyrocal/analysis/result_json.h"
#include "json_util.h"

namespace gyrocal::analysis {

nlohmann::json UncertaintyBudgetToJson(const UncertaintyBudget& b) {
  using json_util::Num;
  nlohmann::json comps = nlohmann::json::array();
  for (const UncertaintyComponent& c : b.components()) {
    comps.push_back({{"name", c.name},
                     {"type", UncertaintyKindName(c.kind)},
                     {"standard_uncertainty", Num(c.standard_uncertainty)},
                     {"unit", c.unit},
                     {"sensitivity", Num(c.sensitivity)},
                     {"contribution", Num(c.contribution())},
                     {"dof", Num(c.dof)}});
  }
  return {{"quantity", b.quantity()},
          {"unit", b.unit()},
          {"value", Num(b.value())},
          {"components", comps},
          {"combined_standard_uncertainty", Num(b.combined_standard_uncertainty())},
          {"coverage_factor", b.coverage_factor()},
          {"expanded_uncertainty", Num(b.expanded_uncertainty())},
          {"effective_dof", Num(b.effective_dof())}};
}

}  // namespace gyrocal::analysis
