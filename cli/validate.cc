// gyrocal validate (docs/validation.md, docs/cli.md).
#include <unistd.h>

#include <cstdio>

#include "cli/commands.h"
#include "gyrocal/validation/campaign.h"

namespace gyrocal::cli {

int RunValidate(const GlobalArgs& g, const ValidateArgs& a) {
  validation::CampaignOptions o;
  o.procedure = a.procedure;
  o.runs = a.runs;
  o.seed = a.seed;
  o.speed = a.speed;
  o.jobs = g.threads;
  // Progress on a terminal only: a log file gets the table alone.
  if (::isatty(2)) {
    o.progress = [](int done, int total) {
      std::fprintf(stderr, "\rrun %d/%d", done, total);
      if (done == total) std::fprintf(stderr, "\n");
    };
  }
  Result<validation::CampaignResult> r = validation::RunCampaign(o);
  if (!r.ok()) return ReportError(r.status());
  if (a.json) {
    std::printf("%s\n", r->ToJson().dump(2).c_str());
    return kExitOk;
  }
  std::printf("%s: %d runs from seed %llu, %d failed, %d steps retried, %.0f s\n",
              r->procedure.c_str(), r->runs, static_cast<unsigned long long>(r->seed),
              r->failed_runs, r->retried_steps, r->wall_s);
  for (const std::string& f : r->failures) std::printf("  failed: %s\n", f.c_str());
  std::printf("%-36s %5s %9s %9s %9s %8s %12s %s\n", "metric", "runs", "mean_ne", "rms_ne",
              "cov_95", "max|ne|", "mean u", "unit");
  for (const validation::MetricSummary& m : r->metrics) {
    std::printf("%-36s %5d %9.3f %9.3f %9.3f %8.2f %12.4g %s", m.metric.c_str(), m.runs,
                m.mean_normalized_error, m.rms_normalized_error, m.coverage_95,
                m.max_abs_normalized_error, m.mean_standard_uncertainty, m.unit.c_str());
    if (m.not_evaluated > 0) std::printf("  (%d runs without an uncertainty)", m.not_evaluated);
    std::printf("\n");
  }
  return kExitOk;
}

}  // namespace gyrocal::cli
