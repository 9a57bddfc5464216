// Reading a procedure's JSON parameters with errors that name the field and the rule.
#pragma once

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::server::params {

// Refuses keys outside `known` (a typo must not silently become a default).
inline Status OnlyKeys(const nlohmann::json& j, std::string_view type,
                       const std::set<std::string>& known) {
  if (!j.is_object())
    return InvalidArgumentError(fmt::format("{}: parameters must be an object", type));
  for (const auto& [k, v] : j.items()) {
    if (!known.count(k))
      return InvalidArgumentError(fmt::format("{}: unknown parameter '{}'", type, k));
  }
  return Status();
}

// A number in [lo, hi]; `fallback` when absent.
inline Result<double> Number(const nlohmann::json& j, std::string_view type, const char* key,
                             double fallback, double lo, double hi) {
  if (!j.contains(key)) return fallback;
  const nlohmann::json& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo ||
      v.get<double>() > hi) {
    return InvalidArgumentError(
        fmt::format("{}: {} must be a number in [{}, {}], got {}", type, key, lo, hi, v.dump()));
  }
  return v.get<double>();
}

// A non-empty array of numbers, each in (lo, hi].
inline Result<std::vector<double>> Numbers(const nlohmann::json& j, std::string_view type,
                                           const char* key, double lo, double hi) {
  if (!j.contains(key) || !j.at(key).is_array() || j.at(key).empty()) {
    return InvalidArgumentError(
        fmt::format("{}: {} must be a non-empty array of numbers", type, key));
  }
  std::vector<double> out;
  for (const nlohmann::json& v : j.at(key)) {
    if (!v.is_number() || !(v.get<double>() > lo) || v.get<double>() > hi) {
      return InvalidArgumentError(
          fmt::format("{}: every {} must be in ({}, {}], got {}", type, key, lo, hi, v.dump()));
    }
    out.push_back(v.get<double>());
  }
  return out;
}

inline Result<std::string> String(const nlohmann::json& j, std::string_view type, const char* key,
                                  std::string fallback) {
  if (!j.contains(key)) return fallback;
  if (!j.at(key).is_string()) {
    return InvalidArgumentError(fmt::format("{}: {} must be a string", type, key));
  }
  return j.at(key).get<std::string>();
}

inline Result<bool> Bool(const nlohmann::json& j, std::string_view type, const char* key,
                         bool fallback) {
  if (!j.contains(key)) return fallback;
  if (!j.at(key).is_boolean()) {
    return InvalidArgumentError(fmt::format("{}: {} must be true or false", type, key));
  }
  return j.at(key).get<bool>();
}

}  // namespace gyrocal::server::params
