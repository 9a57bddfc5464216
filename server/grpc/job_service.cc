// JobService: submit (idempotent by request_id), read, list, cancel and watch jobs.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "adapter.h"
#include "gyrocal/v1/jobs.grpc.pb.h"

namespace gyrocal::server::api {
namespace {

using grpc::ServerContext;

// The DUT's overall verdict over the plan's jobs (verdicts.h); a job whose result left a
// limit unchecked or not judged is read from its result.
Status SetPlanVerdict(State& st, v1::Plan* plan) {
  std::vector<PlanJob> jobs;
  for (const v1::Job& j : plan->jobs()) {
    PlanJob pj{fmt::format("job {} ({})", j.job_id(), JobTypeName(j.spec().type())),
               static_cast<storage::JobState>(static_cast<int>(j.state())),
               static_cast<Verdict>(static_cast<int>(j.verdict())),
               j.message(),
               {}};
    if (j.verdict() == v1::VERDICT_NOT_EVALUATED && !j.result_id().empty()) {
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t rid, ParseId("result_id", j.result_id()));
      GYROCAL_ASSIGN_OR_RETURN(storage::StoredResult r, st.store.GetResult(rid));
      for (const storage::SpecLimit& l : UncheckedLimits(r.r)) pj.unchecked.push_back(l.metric);
      pj.not_judged = NotJudgedMetrics(r.r);
    }
    jobs.push_back(std::move(pj));
  }
  const PlanVerdict v = SummarizePlan(jobs);
  plan->set_done(v.done);
  plan->set_jobs_completed(v.jobs_completed);
  plan->set_jobs_failed(v.jobs_failed);
  plan->set_verdict(ToProto(v.verdict));
  plan->set_message(v.message);
  return Status();
}

class Jobs final : public v1::JobService::Service {
 public:
  explicit Jobs(State& st) : st_(st) {}

  grpc::Status SubmitJob(ServerContext* c, const v1::SubmitJobRequest* req, v1::Job* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"operator"}));
      if (req->request_id().empty() || req->request_id().size() > 128) {
        return InvalidArgumentError("request_id is required (a UUID, at most 128 characters)");
      }
      const v1::JobSpec& spec = req->job();
      GYROCAL_ASSIGN_OR_RETURN(SpecParams p, ParamsFromSpec(spec, st_.options.limits));
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t dut, ParseId("job.dut_id", spec.dut_id()));
      GYROCAL_RETURN_IF_ERROR(Admit(dut, *p.type, &p.params));
      storage::NewJob j;
      j.request_id = req->request_id();
      j.job_type = std::string(p.type->name);
      j.dut_id = dut;
      j.parameters_json = p.params.dump();
      j.priority = spec.priority();
      GYROCAL_ASSIGN_OR_RETURN(storage::SubmitOutcome o,
                               st_.store.SubmitJob(j, Ctx(st_, user, "SubmitJob")));
      return JobToProto(st_, o.job, out);
    });
  }

  // Every spec is validated before any job is written, then all jobs are written in one
  // transaction; the jobs' request ids are "<request_id>/<index>" and the plan id is the
  // request id, so a retry returns the same plan.
  grpc::Status SubmitPlan(ServerContext* c, const v1::SubmitPlanRequest* req,
                          v1::Plan* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"operator"}));
      if (req->request_id().empty() || req->request_id().size() > 100) {
        return InvalidArgumentError("request_id is required (a UUID, at most 100 characters)");
      }
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t dut, ParseId("dut_id", req->dut_id()));
      if (req->jobs_size() < 1 || req->jobs_size() > 64) {
        return InvalidArgumentError("jobs: 1 to 64 job specs");
      }
      std::vector<storage::NewJob> todo;
      for (int i = 0; i < req->jobs_size(); ++i) {
        const v1::JobSpec& spec = req->jobs(i);
        const std::string where = fmt::format("jobs[{}]", i);
        if (!spec.dut_id().empty() && spec.dut_id() != req->dut_id()) {
          return InvalidArgumentError(where + ".dut_id must be empty or equal dut_id");
        }
        Result<SpecParams> p = ParamsFromSpec(spec, st_.options.limits);
        if (!p.ok()) return p.status().WithContext(where);
        GYROCAL_RETURN_IF_ERROR(Admit(dut, *p->type, &p->params).WithContext(where));
        storage::NewJob j;
        j.request_id = fmt::format("{}/{}", req->request_id(), i);
        j.job_type = std::string(p->type->name);
        j.dut_id = dut;
        j.parameters_json = p->params.dump();
        j.priority = spec.priority();
        j.plan_id = req->request_id();
        todo.push_back(std::move(j));
      }
      out->set_plan_id(req->request_id());
      out->set_dut_id(req->dut_id());
      GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::SubmitOutcome> done,
                               st_.store.SubmitJobs(todo, Ctx(st_, user, "SubmitPlan")));
      for (const storage::SubmitOutcome& o : done) {
        GYROCAL_RETURN_IF_ERROR(JobToProto(st_, o.job, out->add_jobs()));
      }
      GYROCAL_RETURN_IF_ERROR(SetPlanVerdict(st_, out));
      return Status();
    });
  }

  grpc::Status GetPlan(ServerContext* c, const v1::GetPlanRequest* req, v1::Plan* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      if (req->plan_id().empty()) return InvalidArgumentError("plan_id is required");
      storage::JobFilter f;
      f.plan_id = req->plan_id();
      f.limit = 1000;  // a plan has at most 64 jobs (SubmitPlan)
      GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Job> jobs, st_.store.ListJobs(f));
      if (jobs.empty()) return NotFoundError("plan '" + req->plan_id() + "' not found");
      out->set_plan_id(req->plan_id());
      out->set_dut_id(std::to_string(jobs.front().dut_id));
      for (const storage::Job& j : jobs) {
        GYROCAL_RETURN_IF_ERROR(JobToProto(st_, j, out->add_jobs()));
      }
      GYROCAL_RETURN_IF_ERROR(SetPlanVerdict(st_, out));
      return Status();
    });
  }

  grpc::Status CancelJob(ServerContext* c, const v1::CancelJobRequest* req, v1::Job* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"operator"}));
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t id, ParseId("job_id", req->job_id()));
      const std::string reason = req->reason().empty() ? "CancelJob" : req->reason();
      GYROCAL_ASSIGN_OR_RETURN(storage::Job j, st_.store.RequestCancel(id, Ctx(st_, user, reason)));
      return JobToProto(st_, j, out);
    });
  }

  grpc::Status GetJob(ServerContext* c, const v1::GetJobRequest* req, v1::Job* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t id, ParseId("job_id", req->job_id()));
      GYROCAL_ASSIGN_OR_RETURN(storage::Job j, st_.store.GetJob(id));
      return JobToProto(st_, j, out);
    });
  }

  grpc::Status ListJobs(ServerContext* c, const v1::ListJobsRequest* req,
                        v1::ListJobsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      GYROCAL_ASSIGN_OR_RETURN(int size, PageSize(req->page_size()));
      std::vector<int> states(req->states().begin(), req->states().end());
      std::string filters =
          fmt::format("jobs|{}|{}|{}|", req->dut_id(), req->station_id(), req->plan_id());
      for (int s : states) {
        if (s < 1 || s > 7) {
          return InvalidArgumentError(fmt::format("states: {} is not a job state", s));
        }
        filters += std::to_string(s) + ",";
      }
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t after, DecodePageToken(req->page_token(), filters));
      std::int64_t dut = 0;
      if (!req->dut_id().empty()) {
        GYROCAL_ASSIGN_OR_RETURN(dut, ParseId("dut_id", req->dut_id()));
      }
      storage::JobFilter f;
      f.station_id = req->station_id();
      f.plan_id = req->plan_id();
      if (states.size() == 1) f.state = static_cast<storage::JobState>(states[0]);
      // When the store applies every filter, one more row than the page tells whether another
      // page exists; otherwise (DUT or several states, filtered here) scan in larger chunks.
      f.limit = (dut == 0 && states.size() <= 1) ? size + 1 : 500;
      f.after_id = after;
      std::int64_t last = after;
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Job> page, st_.store.ListJobs(f));
        for (const storage::Job& j : page) {
          f.after_id = std::max(f.after_id, j.id);
          if (dut != 0 && j.dut_id != dut) continue;
          if (!states.empty() &&
              std::find(states.begin(), states.end(), static_cast<int>(j.state)) == states.end()) {
            continue;
          }
          if (out->jobs_size() == size) {  // one more exists: not the last page
            out->set_next_page_token(EncodePageToken(last, filters));
            return Status();
          }
          GYROCAL_RETURN_IF_ERROR(JobToProto(st_, j, out->add_jobs()));
          last = j.id;
        }
        if (static_cast<int>(page.size()) < f.limit) return Status();
      }
    });
  }

  grpc::Status WatchJob(ServerContext* c, const v1::WatchJobRequest* req,
                        grpc::ServerWriter<v1::JobEvent>* w) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa"}).status());
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t id, ParseId("job_id", req->job_id()));
      std::string last;
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(storage::Job j, st_.store.GetJob(id));
        v1::JobEvent ev;
        GYROCAL_RETURN_IF_ERROR(JobToProto(st_, j, ev.mutable_job()));
        std::string now = ev.job().SerializeAsString();
        if (now != last) {
          SetTime(ev.mutable_time(), st_.clock.NowUs());
          if (!w->Write(ev)) return CancelledError("the client went away");
          last = std::move(now);
        }
        if (storage::IsTerminal(j.state)) return Status();
        // Shutting down first: a server in shutdown may already have cancelled the call's
        // context, and the client should learn to watch again rather than "cancelled".
        if (st_.stopping) return UnavailableError("the server is shutting down; watch again");
        if (c->IsCancelled()) return CancelledError("cancelled by the client");
        std::this_thread::sleep_for(st_.options.watch_period);
      }
    });
  }

 private:
  // Job admission (job_admission.h): a station that can run it, then the DUT's channels.
  Status Admit(std::int64_t dut, const JobTypeInfo& type, nlohmann::json* params) {
    const std::vector<ApiStation> live = st_.stations ? st_.stations() : std::vector<ApiStation>{};
    GYROCAL_RETURN_IF_ERROR(CheckRunnable(st_.store, st_.clock.NowUs(), live, type, params));
    return CheckDutChannels(st_.store, dut, type, *params);
  }

  State& st_;
};

}  // namespace

std::unique_ptr<grpc::Service> MakeJobService(State& st) { return std::make_unique<Jobs>(st); }

}  // namespace gyrocal::server::api
