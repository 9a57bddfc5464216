// gyrocal analyze response — PLACEHOLDER while issue 3 is in progress; replaced by its owner.
#include "cli/commands.h"

namespace gyrocal::cli {

int RunAnalyzeResponse(const GlobalArgs&, const AnalyzeResponseArgs&) {
  return ReportError(Status(StatusCode::kUnimplemented, "analyze response: not built yet"));
}

}  // namespace gyrocal::cli
