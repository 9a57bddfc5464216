// JobService: submit (idempotent by request_id), read, list, cancel and watch jobs.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "adapter.h"
#include "gyrocal/v1/jobs.grpc.pb.h"

namespace gyrocal::server::api {
namespace {

using grpc::ServerContext;

bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_COMPLETED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

std::string JobLabel(const v1::Job& j) {
  return fmt::format("job {} ({})", j.job_id(), JobTypeName(j.spec().type()));
}

// The DUT's overall verdict over a plan's jobs (docs/api.md "Plans"): FAIL as soon as one
// job completed FAIL; otherwise undecided until every job is final; then NOT_EVALUATED when
// a job failed or was cancelled (the DUT was not fully tested) or no job had a limit to
// check, else PASS.
void SetPlanVerdict(v1::Plan* plan) {
  std::vector<std::string> failed_limits, not_run, pending;
  int completed = 0, passed = 0;
  for (const v1::Job& j : plan->jobs()) {
    if (j.state() == v1::JOB_STATE_COMPLETED) {
      ++completed;
      if (j.verdict() == v1::VERDICT_FAIL) failed_limits.push_back(JobLabel(j));
      if (j.verdict() == v1::VERDICT_PASS) ++passed;
    } else if (IsFinal(j.state())) {
      not_run.push_back(JobLabel(j) +
                        (j.state() == v1::JOB_STATE_FAILED ? " failed" : " was cancelled") +
                        (j.message().empty() ? "" : ": " + j.message()));
    } else {
      pending.push_back(JobLabel(j));
    }
  }
  const int n = plan->jobs_size();
  plan->set_done(pending.empty());
  plan->set_jobs_completed(completed);
  plan->set_jobs_failed(static_cast<int>(not_run.size()));
  if (!failed_limits.empty()) {
    plan->set_verdict(v1::VERDICT_FAIL);
    plan->set_message(fmt::format("out of spec: {}", fmt::join(failed_limits, ", ")));
  } else if (!pending.empty()) {
    plan->set_verdict(v1::VERDICT_UNSPECIFIED);
    plan->set_message(fmt::format("{} of {} jobs still to finish: {}", pending.size(), n,
                                  fmt::join(pending, ", ")));
  } else if (!not_run.empty()) {
    plan->set_verdict(v1::VERDICT_NOT_EVALUATED);
    plan->set_message(
        fmt::format("not fully tested (resubmit the job): {}", fmt::join(not_run, "; ")));
  } else if (passed == 0) {
    plan->set_verdict(v1::VERDICT_NOT_EVALUATED);
    plan->set_message("no job had a spec limit to check");
  } else {
    plan->set_verdict(v1::VERDICT_PASS);
    plan->set_message(passed == n ? fmt::format("all {} jobs passed", n)
                                  : fmt::format("{} jobs passed, {} had no spec limit to check",
                                                passed, n - passed));
  }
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
      GYROCAL_ASSIGN_OR_RETURN(nlohmann::json params, ParamsToJson(spec));
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t dut, ParseId("job.dut_id", spec.dut_id()));
      const std::string type = JobTypeName(spec.type());
      GYROCAL_RETURN_IF_ERROR(Validate(type, &params));
      GYROCAL_RETURN_IF_ERROR(CheckChannels(dut, type, params));
      storage::NewJob j;
      j.request_id = req->request_id();
      j.job_type = type;
      j.dut_id = dut;
      j.parameters_json = params.dump();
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
        Result<nlohmann::json> params = ParamsToJson(spec);
        if (!params.ok()) return params.status().WithContext(where);
        const std::string type = JobTypeName(spec.type());
        GYROCAL_RETURN_IF_ERROR(Validate(type, &*params).WithContext(where));
        GYROCAL_RETURN_IF_ERROR(CheckChannels(dut, type, *params).WithContext(where));
        storage::NewJob j;
        j.request_id = fmt::format("{}/{}", req->request_id(), i);
        j.job_type = type;
        j.dut_id = dut;
        j.parameters_json = params->dump();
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
      SetPlanVerdict(out);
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
      SetPlanVerdict(out);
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
  // The DUT channels the job analyses must be channels of the DUT's model (when the model
  // names its channels; a model stored with a count only is not checked). NOT_FOUND for an
  // unknown DUT.
  Status CheckChannels(std::int64_t dut_id, const std::string& type, const nlohmann::json& params) {
    GYROCAL_ASSIGN_OR_RETURN(storage::Dut dut, st_.store.GetDut(dut_id));
    GYROCAL_ASSIGN_OR_RETURN(storage::DutModel model, st_.store.GetDutModel(dut.model_id));
    if (model.channel_list.empty()) return Status();
    std::vector<std::string> used;
    std::string field;
    if (type == "multiposition") {
      field = "channels";
      used = {"ax", "ay", "az", "gx", "gy", "gz"};
      if (params.contains("channels") && params.at("channels").is_array()) {
        used.clear();
        for (const auto& c : params.at("channels")) {
          if (c.is_string()) used.push_back(c.get<std::string>());
        }
      }
    } else {
      field = "channel";
      used = {params.contains("channel") && params.at("channel").is_string()
                  ? params.at("channel").get<std::string>()
                  : std::string("out")};
    }
    std::vector<std::string> names;
    for (const storage::DutChannel& c : model.channel_list) names.push_back(c.name);
    for (const std::string& u : used) {
      if (std::find(names.begin(), names.end(), u) != names.end()) continue;
      return InvalidArgumentError(
          fmt::format("job.{}.{}: '{}' is not a channel of model {} (its channels: {}){}", type,
                      field, u, model.name, fmt::join(names, ", "),
                      params.contains(field) ? "" : "; name the channel to analyse"));
    }
    return Status();
  }

  // The job must be runnable by a configured, reachable, certified station that lists its
  // type; MakeProcedure checks the parameters against that station's capabilities.
  Status Validate(const std::string& type, nlohmann::json* params) {
    GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Station> rows, st_.store.ListStations());
    GYROCAL_ASSIGN_OR_RETURN(auto ready, st_.store.Readiness(st_.clock.NowUs()));
    const std::vector<ApiStation> live = st_.stations ? st_.stations() : std::vector<ApiStation>{};
    std::vector<std::string> why;
    std::optional<Status> invalid;
    for (const storage::Station& s : rows) {
      if (std::find(s.job_types.begin(), s.job_types.end(), type) == s.job_types.end()) continue;
      auto a = std::find_if(live.begin(), live.end(),
                            [&](const ApiStation& x) { return x.context.station_id == s.id; });
      if (a == live.end() || !a->reachable) {
        why.push_back(fmt::format("station {} is not reachable (no capabilities)", s.id));
        continue;
      }
      nlohmann::json p = *params;
      if (type == "shock_delay" && a->grating_pitch_deg > 0 && !p.contains("grating_pitch_deg")) {
        p["grating_pitch_deg"] = a->grating_pitch_deg;
      }
      Result<std::unique_ptr<Procedure>> proc = MakeProcedure(type, p, a->context);
      if (!proc.ok()) {
        if (proc.status().code() == StatusCode::kInvalidArgument && !invalid) {
          invalid = proc.status().WithContext("job");
        }
        why.push_back(proc.status().message());
        continue;
      }
      auto r = std::find_if(ready.begin(), ready.end(), [&](const storage::StationReadiness& x) {
        return x.station_id == s.id;
      });
      if (r == ready.end() || !r->certified) {
        why.push_back(fmt::format("station {} is not certified: {}", s.id,
                                  r == ready.end() ? "unknown" : r->reason));
        continue;
      }
      *params = std::move(p);
      return Status();
    }
    if (invalid) return *invalid;
    if (why.empty()) return FailedPreconditionError(fmt::format("no station runs {} jobs", type));
    std::string all;
    for (const std::string& w : why) all += (all.empty() ? "" : "; ") + w;
    return FailedPreconditionError(fmt::format("no station can run this {} job: {}", type, all));
  }

  State& st_;
};

}  // namespace

std::unique_ptr<grpc::Service> MakeJobService(State& st) { return std::make_unique<Jobs>(st); }

}  // namespace gyrocal::server::api
