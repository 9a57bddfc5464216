#include "cli/json_output.h"

#include <cstdio>

#include "cli/version.h"

namespace gyrocal::cli {

void PrintResultJson(nlohmann::json j, nlohmann::json input) {
  j["input"] = std::move(input);
  j["software"] = {{"name", "gyrocal"}, {"version", kVersion}};
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace gyrocal::cli
