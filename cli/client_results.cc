// gyrocal result | trend | verify --server: the ResultService and AuditService verbs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "cli/client_common.h"
#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/v1/catalog.grpc.pb.h"
#include "gyrocal/v1/jobs.grpc.pb.h"
#include "gyrocal/v1/results.grpc.pb.h"

namespace gyrocal::cli {

namespace {

// The value and "U (k=K)" with the digits U supports (GUM §7.2.6: U to two significant
// digits, the value to the same decimal place) and the k the server used to three digits
// (GUM Table G.2 prints two decimals); or the value to 6 significant digits and "not
// evaluated" when the method evaluated no uncertainty, "not stated" when the server sends
// none without saying so (u = 0 from a server older than the flag).
std::pair<std::string, std::string> ValueAndUncertainty(const v1::Quantity& q) {
  if (q.uncertainty_not_evaluated()) return {Short(q.value()), "not evaluated"};
  if (q.standard_uncertainty() == 0) return {Short(q.value()), "not stated"};
  const analysis::RoundedMeasurement r =
      analysis::RoundToUncertainty(q.value(), q.expanded_uncertainty());
  char k[32];
  std::snprintf(k, sizeof k, "%.3g", q.coverage_factor());
  return {r.value, r.uncertainty + " (k=" + k + ")"};
}

void PrintResult(const Connection& c, const v1::Result& r) {
  // The serial is not on the Result; a DUT the caller cannot read leaves it blank.
  std::string serial;
  {
    auto stub = v1::CatalogService::NewStub(c.channel());
    v1::GetDutRequest req;
    req.set_dut_id(r.dut_id());
    v1::Dut d;
    auto ctx = c.NewContext();
    if (stub->GetDut(ctx.get(), req, &d).ok()) serial = d.serial();
  }
  std::printf("result_id: %s\njob_id: %s\ndut_id: %s\nserial: %s\nmodel_id: %s\ntype: %s\n",
              r.result_id().c_str(), r.job_id().c_str(), r.dut_id().c_str(), serial.c_str(),
              r.model_id().c_str(), JobTypeShort(r.type()).c_str());
  std::printf("station_id: %s\nreference_certificate: %s\nsoftware_version: %s\n",
              r.station_id().c_str(), r.reference_certificate().c_str(),
              r.software_version().c_str());
  for (const std::string& h : r.raw_data_sha256()) std::printf("raw_data_sha256: %s\n", h.c_str());
  if (!r.supersedes_result_id().empty()) {
    std::printf("supersedes_result_id: %s\n", r.supersedes_result_id().c_str());
  }
  if (r.limits_revision() != 0) {
    std::printf("limits_revision: %lld\n", static_cast<long long>(r.limits_revision()));
  }
  std::printf("created: %s\n\n", FormatTime(r.create_time()).c_str());
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> notes;
  for (const v1::Metric& m : r.metrics()) {
    const v1::Quantity& q = m.quantity();
    // A limit the job did not evaluate has no quantity.
    const auto [value, u] =
        m.has_quantity() ? ValueAndUncertainty(q) : std::pair<std::string, std::string>{"-", "-"};
    // The rule each verdict was decided by, with the guard band it used (docs/cli.md).
    std::string rule = "-";
    if (m.has_limit()) {
      rule = RuleText(m.limit());
      if (m.limit().decision_rule() == v1::DECISION_RULE_GUARD_BAND && m.guard_band() > 0) {
        // w to two significant digits, as U is printed (it is r·U).
        rule += " w=" + analysis::RoundToUncertainty(0, m.guard_band()).uncertainty;
      }
    }
    rows.push_back({m.metric(), value, u, q.unit().empty() ? "-" : q.unit(),
                    m.has_limit() ? LimitText(m.limit()) : "-", VerdictShort(m.verdict()), rule});
    if (!m.verdict_reason().empty() && m.verdict() != v1::VERDICT_PASS) {
      notes.push_back(m.metric() + ": " + VerdictShort(m.verdict()) + ", " + m.verdict_reason());
    }
  }
  PrintTable({"metric", "value", "U", "unit", "limit", "verdict", "rule"}, rows);
  if (!notes.empty()) std::printf("\n");
  for (const std::string& n : notes) std::printf("note: %s\n", n.c_str());
  std::printf("\nverdict: %s\n", VerdictShort(r.verdict()).c_str());
}

Result<v1::Result> GetResult(const Connection& c, const std::string& id) {
  auto stub = v1::ResultService::NewStub(c.channel());
  v1::GetResultRequest req;
  req.set_result_id(id);
  return Call(c, *stub, &v1::ResultService::Stub::GetResult, req);
}

Result<std::string> ResultIdOfJob(const Connection& c, const std::string& job_id) {
  auto stub = v1::JobService::NewStub(c.channel());
  v1::GetJobRequest req;
  req.set_job_id(job_id);
  GYROCAL_ASSIGN_OR_RETURN(const v1::Job j, Call(c, *stub, &v1::JobService::Stub::GetJob, req));
  if (j.result_id().empty()) {
    return FailedPreconditionError("job " + job_id + " has no result (state " +
                                   JobStateShort(j.state()) + ")");
  }
  return j.result_id();
}

int ResultOfPlan(const Connection& c, const ResultArgs& a) {
  Result<v1::Plan> plan = FetchPlan(c, a.plan_id);
  if (!plan.ok()) return ReportClientError(plan.status());
  std::vector<v1::Result> results;
  for (const v1::Job& j : plan->jobs()) {
    if (j.result_id().empty()) continue;
    Result<v1::Result> r = GetResult(c, j.result_id());
    if (!r.ok()) return ReportClientError(r.status());
    results.push_back(std::move(*r));
  }
  if (a.client.json) {
    std::string out = "{\"plan\":" + ToJson(*plan) + ",\"results\":[";
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (i > 0) out += ',';
      out += ToJson(results[i]);
    }
    std::printf("%s]}\n", out.c_str());
    return kExitOk;
  }
  for (const v1::Job& j : plan->jobs()) {
    if (!j.result_id().empty()) continue;
    std::printf("job %s %s: %s, no result%s%s\n\n", j.job_id().c_str(),
                JobTypeShort(j.spec().type()).c_str(), JobStateShort(j.state()).c_str(),
                j.message().empty() ? "" : ": ", j.message().c_str());
  }
  for (const v1::Result& r : results) {
    PrintResult(c, r);
    std::printf("\n");
  }
  std::printf("plan_id: %s\nplan verdict: %s (%d completed, %d failed or cancelled%s)\n",
              plan->plan_id().c_str(), VerdictShort(plan->verdict()).c_str(),
              plan->jobs_completed(), plan->jobs_failed(), plan->done() ? "" : ", not done");
  if (!plan->message().empty()) std::printf("plan message: %s\n", plan->message().c_str());
  return kExitOk;
}

}  // namespace

int RunResult(const GlobalArgs&, const ResultArgs& a) {
  const int given = !a.result_id.empty() + !a.job_id.empty() + !a.plan_id.empty();
  if (given != 1) {
    return ReportClientError(
        InvalidArgumentError("result needs exactly one of RESULT_ID, --job or --plan"));
  }
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  if (!a.plan_id.empty()) return ResultOfPlan(**c, a);
  std::string id = a.result_id;
  if (!a.job_id.empty()) {
    Result<std::string> r = ResultIdOfJob(**c, a.job_id);
    if (!r.ok()) return ReportClientError(r.status());
    id = *r;
  }
  Result<v1::Result> r = GetResult(**c, id);
  if (!r.ok()) return ReportClientError(r.status());
  a.client.json ? PrintJson(*r) : PrintResult(**c, *r);
  return kExitOk;
}

int RunTrend(const GlobalArgs&, const TrendArgs& a) {
  if (a.csv && a.client.json) {
    return ReportClientError(InvalidArgumentError("--csv and --json cannot be combined"));
  }
  v1::QueryTrendRequest req;
  req.set_model_id(a.model_id);
  req.set_metric(a.metric);
  req.set_max_points(a.max_points);
  Status s;
  if (!a.since.empty()) s = ParseTime(a.since, "--since", req.mutable_start_time());
  if (s.ok() && !a.until.empty()) s = ParseTime(a.until, "--until", req.mutable_end_time());
  if (!s.ok()) return ReportClientError(s);
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  auto stub = v1::ResultService::NewStub((*c)->channel());
  Result<v1::QueryTrendResponse> trend =
      Call(**c, *stub, &v1::ResultService::Stub::QueryTrend, req);
  if (!trend.ok()) return ReportClientError(trend.status());
  const v1::QueryTrendResponse& resp = *trend;
  if (a.client.json) {
    PrintJson(resp);
    return kExitOk;
  }
  if (a.csv) {
    // The columns are a contract: new ones only at the end (docs/cli.md).
    std::printf(
        "time,dut_id,serial,result_id,value,unit,standard_uncertainty,verdict,coverage_factor,"
        "effective_dof,uncertainty_not_evaluated\n");
    for (const v1::TrendPoint& p : resp.points()) {
      const v1::Quantity& q = p.quantity();
      std::printf("%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%d\n", FormatTime(p.time()).c_str(),
                  p.dut_id().c_str(), p.serial().c_str(), p.result_id().c_str(),
                  Num(q.value()).c_str(), q.unit().c_str(), Num(q.standard_uncertainty()).c_str(),
                  VerdictShort(p.verdict()).c_str(), Num(q.coverage_factor()).c_str(),
                  Num(q.effective_dof()).c_str(), q.uncertainty_not_evaluated() ? 1 : 0);
    }
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  double sum = 0, lo = INFINITY, hi = -INFINITY;
  int fails = 0;
  for (const v1::TrendPoint& p : resp.points()) {
    const v1::Quantity& q = p.quantity();
    const auto [value, u] = ValueAndUncertainty(q);
    rows.push_back({FormatTime(p.time()), p.serial(), value, u, VerdictShort(p.verdict())});
    sum += q.value();
    lo = std::min(lo, q.value());
    hi = std::max(hi, q.value());
    fails += p.verdict() == v1::VERDICT_FAIL;
  }
  PrintTable({"time", "serial", "value", "U", "verdict"}, rows);
  const int n = resp.points_size();
  const std::string unit = n > 0 ? resp.points(0).quantity().unit() : "";
  if (n == 0) {
    std::printf("\nn: 0\n");
    return kExitOk;
  }
  const double mean = sum / n;
  double ss = 0;
  for (const v1::TrendPoint& p : resp.points()) {
    ss += (p.quantity().value() - mean) * (p.quantity().value() - mean);
  }
  // Sample standard deviation (n - 1); undefined for one point.
  const std::string sd = n > 1 ? Short(std::sqrt(ss / (n - 1))) : "-";
  std::printf("\nn: %d\nmean: %s %s\nstd_dev: %s\nmin: %s\nmax: %s\nFAIL: %d\n", n,
              Short(mean).c_str(), unit.c_str(), sd.c_str(), Short(lo).c_str(), Short(hi).c_str(),
              fails);
  return kExitOk;
}

bool VerifyUsesServer(const ClientArgs& client, const std::string& data_dir) {
  if (!client.server.empty()) return true;
  const char* env = std::getenv("GYROCAL_SERVER");
  return env != nullptr && *env != '\0' && data_dir.empty();
}

int RunVerifyServer(const GlobalArgs&, const ClientArgs& a) {
  Result<std::unique_ptr<Connection>> c = Connection::Open(a);
  if (!c.ok()) return ReportClientError(c.status());
  auto stub = v1::AuditService::NewStub((*c)->channel());
  Result<v1::VerifyRecordsResponse> verified =
      Call(**c, *stub, &v1::AuditService::Stub::VerifyRecords, v1::VerifyRecordsRequest());
  if (!verified.ok()) return ReportClientError(verified.status());
  const v1::VerifyRecordsResponse& resp = *verified;
  // The lines of the local `gyrocal verify`; the server joins a check's problems with "; ".
  std::size_t problems = 0;
  for (const v1::VerifyCheck& k : resp.checks()) {
    if (k.ok()) {
      std::printf("ok: %s (%s)\n", k.check().c_str(), k.detail().c_str());
    } else {
      std::printf("FAILED: %s: %s\n", k.check().c_str(), k.detail().c_str());
      ++problems;
    }
  }
  const std::string& where = (*c)->address();
  if (problems == 0 && resp.ok()) {
    std::printf("verify: %s: all %d checks passed\n", where.c_str(), resp.checks_size());
    return kExitOk;
  }
  problems = std::max<std::size_t>(problems, 1);
  std::printf("verify: %s: %zu problem%s found\n", where.c_str(), problems,
              problems == 1 ? "" : "s");
  return kExitFailure;
}

}  // namespace gyrocal::cli
