// Printing an analysis result as the one JSON object of `--json` (docs/analysis-json.md):
// the result's own keys plus `input` (what was analysed: at least {"path": ...}) and
// `software` (name, version).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace gyrocal::cli {

void PrintResultJson(nlohmann::json j, nlohmann::json input);

}  // namespace gyrocal::cli
