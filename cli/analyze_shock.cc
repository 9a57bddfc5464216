// gyrocal analyze shock — PLACEHOLDER while issue 3 is in progress; replaced by its owner.
#include "cli/commands.h"

namespace gyrocal::cli {

int RunAnalyzeShock(const GlobalArgs&, const AnalyzeShockArgs&) {
  return ReportError(Status(StatusCode::kUnimplemented, "analyze shock: not built yet"));
}

}  // namespace gyrocal::cli
