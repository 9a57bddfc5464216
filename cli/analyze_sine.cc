// gyrocal analyze sine — PLACEHOLDER while issue 3 is in progress; replaced by its owner.
#include "cli/commands.h"

namespace gyrocal::cli {

int RunAnalyzeSine(const GlobalArgs&, const AnalyzeSineArgs&) {
  return ReportError(Status(StatusCode::kUnimplemented, "analyze sine: not built yet"));
}

}  // namespace gyrocal::cli
