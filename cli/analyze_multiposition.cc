// gyrocal analyze multiposition — PLACEHOLDER while issue 3 is in progress; replaced by its owner.
#include "cli/commands.h"

namespace gyrocal::cli {

int RunAnalyzeMultiposition(const GlobalArgs&, const AnalyzeMultipositionArgs&) {
  return ReportError(Status(StatusCode::kUnimplemented, "analyze multiposition: not built yet"));
}

}  // namespace gyrocal::cli
