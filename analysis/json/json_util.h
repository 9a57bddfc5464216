// Helpers shared by the result_json translation units (not installed, not public).
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <optional>
#include <vector>

namespace gyrocal::analysis::json_util {

// Non-finite numbers are written as null (the contract: undefined = null).
inline nlohmann::json Num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}
inline nlohmann::json Num(const std::optional<double>& v) {
  return v ? Num(*v) : nlohmann::json(nullptr);
}
inline nlohmann::json NumVector(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(Num(x));
  return a;
}

}  // namespace gyrocal::analysis::json_util
