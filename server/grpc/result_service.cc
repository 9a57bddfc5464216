// ResultService (results, trends) and AuditService (record verification).
#include <fmt/format.h>

#include <limits>

#include "adapter.h"
#include "gyrocal/v1/results.grpc.pb.h"

namespace gyrocal::server::api {
namespace {

using grpc::ServerContext;

// A stored metric (storage::Metric or a trend's MetricPoint) as a Quantity: k and U = k·u
// from the one helper the decision rules read too (verdicts.h), so a guard band is formed
// from the U reported here; an uncertainty not evaluated is flagged with every number of it
// 0 (docs/api.md "Quantities").
template <typename StoredMetric>
void QuantityToProto(const StoredMetric& m, v1::Quantity* q) {
  q->set_value(m.value);
  q->set_unit(m.unit);
  if (!m.uncertainty_evaluated) {
    q->set_uncertainty_not_evaluated(true);
    return;
  }
  q->set_standard_uncertainty(m.uncertainty);
  q->set_coverage_factor(CoverageFactor(m));
  q->set_expanded_uncertainty(ExpandedUncertainty(m));
  q->set_effective_dof(m.dof.value_or(0));  // 0: not known
}

Status ResultToProto(State& st, const storage::StoredResult& s, v1::Result* out) {
  const storage::NewResult& r = s.r;
  out->set_result_id(std::to_string(s.id));
  out->set_name("results/" + out->result_id());
  out->set_job_id(r.job_id ? std::to_string(r.job_id) : "");
  out->set_dut_id(std::to_string(r.dut_id));
  GYROCAL_ASSIGN_OR_RETURN(storage::Dut dut, st.store.GetDut(r.dut_id));
  GYROCAL_ASSIGN_OR_RETURN(std::string model, ModelName(st, dut.model_id));
  out->set_model_id(model);
  if (r.job_id) {
    GYROCAL_ASSIGN_OR_RETURN(storage::Job j, st.store.GetJob(r.job_id));
    out->set_type(JobTypeFromName(j.job_type));
    out->set_station_id(j.station_id);
  }
  for (const storage::Metric& m : r.metrics) {
    v1::Metric* pm = out->add_metrics();
    pm->set_metric(m.metric);
    QuantityToProto(m, pm->mutable_quantity());
    pm->set_verdict(v1::VERDICT_NOT_EVALUATED);
    for (const storage::Verdict& v : r.verdicts) {
      if (v.metric != m.metric) continue;
      pm->set_verdict(ToProto(VerdictOf(storage::DecisionOf(v))));
      SpecLimitToProto({v.metric, v.unit, v.lower, v.upper, v.rule, v.guard_band_multiple},
                       pm->mutable_limit());
      pm->set_guard_band(v.guard_band);
      pm->set_verdict_reason(v.reason);
    }
  }
  // A limit the job left unchecked: a metric row without a quantity, NOT_EVALUATED.
  for (const storage::SpecLimit& u : UncheckedLimits(r)) {
    v1::Metric* pm = out->add_metrics();
    pm->set_metric(u.metric);
    pm->set_verdict(v1::VERDICT_NOT_EVALUATED);
    SpecLimitToProto(u, pm->mutable_limit());
    pm->set_verdict_reason("this job did not report the metric");
  }
  out->set_verdict(ToProto(ResultVerdict(r)));
  // A result stored before limits had revisions was judged against the model's only limits,
  // those of its creation: revision 1 (docs/api.md "Revisable limits").
  out->set_limits_revision(r.limits_revision.value_or(1));
  out->set_analysis_json(r.summary_json);
  out->set_software_version(r.software_version);
  out->set_reference_certificate(r.reference_certificate);
  for (const std::string& h : r.raw_blob_hashes) out->add_raw_data_sha256(h);
  if (r.supersedes) out->set_supersedes_result_id(std::to_string(*r.supersedes));
  SetTime(out->mutable_create_time(), s.created_at_us);
  return Status();
}

class Results final : public v1::ResultService::Service {
 public:
  explicit Results(State& st) : st_(st) {}

  grpc::Status GetResult(ServerContext* c, const v1::GetResultRequest* req,
                         v1::Result* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t id, ParseId("result_id", req->result_id()));
      GYROCAL_ASSIGN_OR_RETURN(storage::StoredResult r, st_.store.GetResult(id));
      return ResultToProto(st_, r, out);
    });
  }

  // The store has no result listing: ids are dense and increasing, so a page probes
  // GetResult from the token's id on until NOT_FOUND.
  grpc::Status ListResults(ServerContext* c, const v1::ListResultsRequest* req,
                           v1::ListResultsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      GYROCAL_ASSIGN_OR_RETURN(int size, PageSize(req->page_size()));
      const std::string filters =
          fmt::format("results|{}|{}|{}", req->dut_id(), req->model_id(), int(req->type()));
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t after, DecodePageToken(req->page_token(), filters));
      storage::ResultFilter f;
      if (!req->dut_id().empty()) {
        GYROCAL_ASSIGN_OR_RETURN(f.dut_id, ParseId("dut_id", req->dut_id()));
      }
      if (!req->model_id().empty()) {
        GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
        f.model_id = m.id;
      }
      if (req->type() != v1::JOB_TYPE_UNSPECIFIED) {
        f.job_type = JobTypeName(req->type());
        if (f.job_type.empty()) {
          return InvalidArgumentError(fmt::format("type: {} is not a job type", int(req->type())));
        }
      }
      f.after_id = after;
      f.limit = size + 1;  // one more than the page: is there a next page?
      GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::StoredResult> rs, st_.store.ListResults(f));
      for (std::size_t i = 0; i < rs.size() && out->results_size() < size; ++i) {
        GYROCAL_RETURN_IF_ERROR(ResultToProto(st_, rs[i], out->add_results()));
      }
      if (static_cast<int>(rs.size()) > size) {
        out->set_next_page_token(EncodePageToken(rs[size - 1].id, filters));
      }
      return Status();
    });
  }

  grpc::Status QueryTrend(ServerContext* c, const v1::QueryTrendRequest* req,
                          v1::QueryTrendResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"qa"}).status());
      if (req->metric().empty()) return InvalidArgumentError("metric is required");
      if (req->max_points() < 0) return InvalidArgumentError("max_points must be >= 0");
      // At most 40 000 points: about 100 bytes each on the wire (a 9-character serial, ids
      // of 5-6 digits, a 10-character unit, every Quantity number set) stays just inside the
      // 4 MiB limit (97 %); much longer serials would not (docs/performance.md).
      const int limit = req->max_points() == 0 ? 10000 : std::min(req->max_points(), 40000);
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
      const storage::TimeUs from = req->has_start_time() ? FromTime(req->start_time())
                                                         : std::numeric_limits<std::int64_t>::min();
      const storage::TimeUs to = req->has_end_time() ? FromTime(req->end_time())
                                                     : std::numeric_limits<std::int64_t>::max();
      if (from >= to) return InvalidArgumentError("start_time must be before end_time");
      GYROCAL_ASSIGN_OR_RETURN(auto pts,
                               st_.store.QueryTrend(m.id, req->metric(), from, to, limit));
      for (const storage::MetricPoint& p : pts) {
        v1::TrendPoint* t = out->add_points();
        SetTime(t->mutable_time(), p.measured_at_us);
        t->set_dut_id(std::to_string(p.dut_id));
        t->set_serial(p.serial);
        t->set_result_id(std::to_string(p.result_id));
        QuantityToProto(p, t->mutable_quantity());
        // metrics.verdict, or (a row stored without it) PASS or FAIL by metrics.pass.
        t->set_verdict(p.decision ? ToProto(VerdictOf(*p.decision))
                       : !p.pass  ? v1::VERDICT_NOT_EVALUATED
                       : *p.pass  ? v1::VERDICT_PASS
                                  : v1::VERDICT_FAIL);
      }
      return Status();
    });
  }

 private:
  State& st_;
};

class Audit final : public v1::AuditService::Service {
 public:
  explicit Audit(State& st) : st_(st) {}
  grpc::Status VerifyRecords(ServerContext* c, const v1::VerifyRecordsRequest*,
                             v1::VerifyRecordsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(storage::VerifyReport rep, st_.store.Verify());
      out->set_ok(rep.ok());
      for (const storage::VerifyCheck& k : rep.checks) {
        v1::VerifyCheck* p = out->add_checks();
        p->set_check(k.name);
        p->set_ok(k.ok());
        std::string detail = k.summary;
        for (const std::string& pr : k.problems) detail += (detail.empty() ? "" : "; ") + pr;
        p->set_detail(detail);
      }
      return Status();
    });
  }

 private:
  State& st_;
};

}  // namespace

std::unique_ptr<grpc::Service> MakeResultService(State& st) {
  return std::make_unique<Results>(st);
}
std::unique_ptr<grpc::Service> MakeAuditService(State& st) { return std::make_unique<Audit>(st); }

}  // namespace gyrocal::server::api
