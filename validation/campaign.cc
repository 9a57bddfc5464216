#include "gyrocal/validation/campaign.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <thread>

#include "gyrocal/server/procedure.h"
#include "gyrocal/validation/sim_bench.h"
#include "gyrocal/validation/truth.h"

namespace gyrocal::validation {
namespace {

struct Observation {
  std::string metric, unit;
  double value = 0, truth = 0, u = 0, k = 2;
};

struct RunOutcome {
  Status status;
  int retries = 0;
  std::vector<Observation> observations;
};

RunOutcome RunOne(const CampaignOptions& o, std::uint64_t seed, int worker) {
  RunOutcome out;
  // A station id (and DDS topic) of its own: the pid keeps parallel processes apart, the
  // worker parallel runs.
  const std::string id = fmt::format("val_{}_{}_{}", o.procedure, ::getpid(), worker);
  Result<ValidationSetup> setup = MakeValidationSetup(o.procedure, seed, id, o.speed);
  if (!setup.ok()) {
    out.status = setup.status();
    return out;
  }
  Result<SimBench> bench =
      StartSimBench(std::move(setup->station), std::move(setup->dut), setup->paced);
  if (!bench.ok()) {
    out.status = bench.status();
    return out;
  }
  bench->station.certificate = setup->certificate;
  bench->station.reference_relative_uncertainty = setup->certificate_relative;
  Result<std::unique_ptr<server::Procedure>> p =
      server::MakeProcedure(o.procedure, setup->params, bench->station);
  if (!p.ok()) {
    out.status = p.status();
    return out;
  }
  BenchContext ctx(*bench->table, bench->stream());
  Result<server::ProcedureOutput> r = RunProcedure(**p, ctx, 3, &out.retries, setup->dut_context);
  (void)bench->table->Stop();
  if (!r.ok()) {
    out.status = r.status();
    return out;
  }
  const std::map<std::string, double> truth = setup->truth(*r);
  for (const server::MetricValue& m : r->metrics) {
    auto t = truth.find(m.metric);
    if (t == truth.end()) continue;  // no truth stated: not compared (docs/validation.md)
    out.observations.push_back({m.metric, m.unit, m.value, t->second, m.standard_uncertainty,
                                server::CoverageFactorOf(m)});
  }
  return out;
}

}  // namespace

nlohmann::json CampaignResult::ToJson() const {
  nlohmann::json ms = nlohmann::json::array();
  for (const MetricSummary& m : metrics) {
    ms.push_back({{"metric", m.metric},
                  {"unit", m.unit},
                  {"runs", m.runs},
                  {"not_evaluated", m.not_evaluated},
                  {"mean_normalized_error", m.mean_normalized_error},
                  {"rms_normalized_error", m.rms_normalized_error},
                  {"coverage_95", m.coverage_95},
                  {"max_abs_normalized_error", m.max_abs_normalized_error},
                  {"mean_standard_uncertainty", m.mean_standard_uncertainty},
                  {"mean_expanded_uncertainty", m.mean_expanded_uncertainty},
                  {"mean_coverage_factor", m.mean_coverage_factor}});
  }
  return {{"procedure", procedure},
          {"runs", runs},
          {"seed", seed},
          {"failed_runs", failed_runs},
          {"retried_steps", retried_steps},
          {"failures", failures},
          {"wall_s", wall_s},
          {"metrics", ms}};
}

Result<CampaignResult> RunCampaign(const CampaignOptions& o) {
  if (o.runs < 1) return InvalidArgumentError(fmt::format("runs must be >= 1, got {}", o.runs));
  GYROCAL_RETURN_IF_ERROR(MakeValidationSetup(o.procedure, o.seed, "val_check", o.speed).status());
  const auto t0 = std::chrono::steady_clock::now();
  const int jobs = std::clamp(
      o.jobs > 0 ? o.jobs : static_cast<int>(std::thread::hardware_concurrency()), 1, o.runs);
  std::vector<RunOutcome> outcomes(static_cast<std::size_t>(o.runs));
  std::atomic<int> next{0};
  std::mutex progress_mu;
  int done = 0;
  std::vector<std::jthread> workers;
  for (int w = 0; w < jobs; ++w) {
    workers.emplace_back([&, w] {
      for (int i = next++; i < o.runs; i = next++) {
        outcomes[static_cast<std::size_t>(i)] =
            RunOne(o, o.seed + static_cast<std::uint64_t>(i), w);
        std::lock_guard lock(progress_mu);
        ++done;
        if (o.progress) o.progress(done, o.runs);
      }
    });
  }
  workers.clear();  // joins

  CampaignResult res;
  res.procedure = o.procedure;
  res.runs = o.runs;
  res.seed = o.seed;
  std::vector<std::string> order;
  struct Acc {
    std::string unit;
    int n = 0, not_evaluated = 0, covered = 0;
    double sum_e = 0, sum_e2 = 0, max_e = 0, sum_u = 0, sum_U = 0, sum_k = 0;
  };
  std::map<std::string, Acc> acc;
  for (int i = 0; i < o.runs; ++i) {
    const RunOutcome& r = outcomes[static_cast<std::size_t>(i)];
    res.retried_steps += r.retries;
    if (!r.status.ok()) {
      ++res.failed_runs;
      if (res.failures.size() < 10) {
        res.failures.push_back(fmt::format("seed {}: {}", o.seed + static_cast<std::uint64_t>(i),
                                           r.status.ToString()));
      }
      continue;
    }
    for (const Observation& ob : r.observations) {
      if (!acc.contains(ob.metric)) order.push_back(ob.metric);
      Acc& a = acc[ob.metric];
      a.unit = ob.unit;
      if (!(ob.u > 0) || !std::isfinite(ob.u)) {
        ++a.not_evaluated;
        continue;
      }
      const double e = (ob.value - ob.truth) / ob.u;
      ++a.n;
      a.sum_e += e;
      a.sum_e2 += e * e;
      a.max_e = std::max(a.max_e, std::abs(e));
      a.sum_u += ob.u;
      a.sum_U += ob.k * ob.u;
      a.sum_k += ob.k;
      if (std::abs(ob.value - ob.truth) <= ob.k * ob.u) ++a.covered;
    }
  }
  for (const std::string& m : order) {
    const Acc& a = acc[m];
    MetricSummary s;
    s.metric = m;
    s.unit = a.unit;
    s.runs = a.n;
    s.not_evaluated = a.not_evaluated;
    if (a.n > 0) {
      const double n = a.n;
      s.mean_normalized_error = a.sum_e / n;
      s.rms_normalized_error = std::sqrt(a.sum_e2 / n);
      s.coverage_95 = a.covered / n;
      s.max_abs_normalized_error = a.max_e;
      s.mean_standard_uncertainty = a.sum_u / n;
      s.mean_expanded_uncertainty = a.sum_U / n;
      s.mean_coverage_factor = a.sum_k / n;
    }
    res.metrics.push_back(std::move(s));
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (res.failed_runs == o.runs) {
    return UnavailableError(fmt::format("every run of {} failed; the first: {}", o.procedure,
                                        res.failures.empty() ? "" : res.failures.front()));
  }
  return res;
}

}  // namespace gyrocal::validation
