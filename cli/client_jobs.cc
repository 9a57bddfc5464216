// gyrocal submit | jobs: submitting jobs and plans, listing, reading and cancelling jobs.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli/client_common.h"
#include "gyrocal/server/job_types.h"
#include "gyrocal/v1/jobs.grpc.pb.h"

namespace gyrocal::cli {

namespace {

// The plan file with short type names ("allan_variance") mapped to the enum names.
Result<std::string> NormalizePlan(const std::string& text, const std::string& path) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("jobs") || !j["jobs"].is_array()) {
    return InvalidArgumentError("--plan " + path + ": must be a JSON object {\"jobs\": [...]}");
  }
  for (std::size_t i = 0; i < j["jobs"].size(); ++i) {
    nlohmann::json& spec = j["jobs"][i];
    if (!spec.is_object() || !spec.contains("type") || !spec["type"].is_string()) continue;
    Result<v1::JobType> t = ParseJobType(spec["type"].get<std::string>());
    if (!t.ok()) {
      return InvalidArgumentError("--plan " + path + ": jobs[" + std::to_string(i) +
                                  "].type: " + t.status().message());
    }
    spec["type"] = v1::JobType_Name(*t);
  }
  return j.dump();
}

std::string StepText(const v1::Job& j) {
  if (j.progress().steps() == 0) return "-";
  return std::to_string(j.progress().step()) + "/" + std::to_string(j.progress().steps());
}

void PrintJob(const v1::Job& j) {
  std::printf("job_id: %s\ntype: %s\nstate: %s\ndut_id: %s\n", j.job_id().c_str(),
              JobTypeShort(j.spec().type()).c_str(), JobStateShort(j.state()).c_str(),
              j.spec().dut_id().c_str());
  if (!j.plan_id().empty()) std::printf("plan_id: %s\n", j.plan_id().c_str());
  std::printf("priority: %d\nstation_id: %s\nattempts: %d\nsubmitted_by: %s\n", j.spec().priority(),
              j.station_id().c_str(), j.attempts(), j.submitted_by().c_str());
  std::printf("step: %s\n", StepText(j).c_str());
  if (!j.progress().activity().empty())
    std::printf("activity: %s\n", j.progress().activity().c_str());
  if (!j.result_id().empty()) std::printf("result_id: %s\n", j.result_id().c_str());
  std::printf("verdict: %s\n", VerdictShort(j.verdict()).c_str());
  if (!j.message().empty()) std::printf("message: %s\n", j.message().c_str());
  std::printf("created: %s\nupdated: %s\n", FormatTime(j.create_time()).c_str(),
              FormatTime(j.update_time()).c_str());
}

// Without --request-id, the generated id is printed just before the call, so that a retry
// of a call that may have reached the server can reuse it. With --json stdout holds only
// the JSON object, so the id goes to stderr.
void PrintGeneratedId(const SubmitArgs& a, const std::string& request_id) {
  if (!a.request_id.empty()) return;
  std::fprintf(a.client.json ? stderr : stdout, "request_id: %s\n", request_id.c_str());
  std::fflush(a.client.json ? stderr : stdout);
}

int SubmitOne(const Connection& c, const SubmitArgs& a, const std::string& request_id) {
  Result<v1::JobType> type = ParseJobType(a.type);
  if (!type.ok()) return ReportClientError(type.status().WithContext("--type"));
  v1::SubmitJobRequest req;
  req.set_request_id(request_id);
  v1::JobSpec* spec = req.mutable_job();
  spec->set_type(*type);
  spec->set_dut_id(a.dut_id);
  spec->set_priority(a.priority);
  google::protobuf::Message* params = server::MutableSpecParams(*server::FindJobType(*type), spec);
  if (!a.params.empty()) {
    Result<std::string> text = TextOrFile(a.params, "--params");
    if (!text.ok()) return ReportClientError(text.status());
    Status s = FromJson(*text, "--params", params);
    if (!s.ok()) return ReportClientError(s);
  }
  auto stub = v1::JobService::NewStub(c.channel());
  PrintGeneratedId(a, request_id);
  Result<v1::Job> submitted = Call(c, *stub, &v1::JobService::Stub::SubmitJob, req);
  if (!submitted.ok()) return ReportClientError(submitted.status());
  const v1::Job& job = *submitted;
  if (a.client.json) {
    PrintJson(job);
  } else {
    std::printf("job_id: %s\nstate: %s\n", job.job_id().c_str(),
                JobStateShort(job.state()).c_str());
  }
  return kExitOk;
}

int SubmitPlan(const Connection& c, const SubmitArgs& a, const std::string& request_id) {
  Result<std::string> text = TextOrFile("@" + a.plan_file, "--plan");
  if (!text.ok()) return ReportClientError(text.status());
  Result<std::string> json = NormalizePlan(*text, a.plan_file);
  if (!json.ok()) return ReportClientError(json.status());
  v1::SubmitPlanRequest req;
  Status s = FromJson(*json, "--plan " + a.plan_file, &req);
  if (!s.ok()) return ReportClientError(s);
  req.set_dut_id(a.dut_id);
  req.set_request_id(request_id);
  auto stub = v1::JobService::NewStub(c.channel());
  PrintGeneratedId(a, request_id);
  Result<v1::Plan> submitted = Call(c, *stub, &v1::JobService::Stub::SubmitPlan, req);
  if (!submitted.ok()) return ReportClientError(submitted.status());
  const v1::Plan& plan = *submitted;
  if (a.client.json) {
    PrintJson(plan);
    return kExitOk;
  }
  std::printf("plan_id: %s\n", plan.plan_id().c_str());
  for (const v1::Job& j : plan.jobs()) {
    std::printf("job_id: %s %s\n", j.job_id().c_str(), JobTypeShort(j.spec().type()).c_str());
  }
  return kExitOk;
}

}  // namespace

std::string JobTypeNames() { return server::JobTypeList(); }

int RunSubmit(const GlobalArgs&, const SubmitArgs& a) {
  if (a.type.empty() == a.plan_file.empty()) {
    return ReportClientError(InvalidArgumentError("submit needs exactly one of --type or --plan"));
  }
  if (!a.plan_file.empty() && (!a.params.empty() || a.priority != 0)) {
    return ReportClientError(
        InvalidArgumentError("--params and --priority go into the plan file's job specs"));
  }
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  const std::string request_id = a.request_id.empty() ? NewUuid() : a.request_id;
  return a.plan_file.empty() ? SubmitOne(**c, a, request_id) : SubmitPlan(**c, a, request_id);
}

int RunJobsList(const GlobalArgs&, const JobsArgs& a) {
  if (a.limit < 1) return ReportClientError(InvalidArgumentError("--limit must be >= 1"));
  v1::ListJobsRequest req;
  for (const std::string& name : a.states) {
    Result<v1::JobState> s = ParseJobState(name);
    if (!s.ok()) return ReportClientError(s.status());
    req.add_states(*s);
  }
  req.set_dut_id(a.dut_id);
  req.set_station_id(a.station_id);
  req.set_plan_id(a.plan_id);
  req.set_page_size(std::min(a.limit, 500));
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  auto stub = v1::JobService::NewStub((*c)->channel());
  v1::ListJobsResponse all;
  Status s = ForEachPage(**c, *stub, &v1::JobService::Stub::ListJobs, req,
                         [&](const v1::ListJobsResponse& resp) {
                           for (const v1::Job& j : resp.jobs()) {
                             if (all.jobs_size() < a.limit) *all.add_jobs() = j;
                           }
                           all.set_next_page_token(resp.next_page_token());
                           return all.jobs_size() < a.limit;
                         });
  if (!s.ok()) return ReportClientError(s);
  if (a.client.json) {
    PrintJson(all);
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const v1::Job& j : all.jobs()) {
    rows.push_back({j.job_id(), JobTypeShort(j.spec().type()), JobStateShort(j.state()),
                    j.station_id().empty() ? "-" : j.station_id(), StepText(j),
                    VerdictShort(j.verdict()), j.message()});
  }
  PrintTable({"job_id", "type", "state", "station", "step", "verdict", "message"}, rows);
  return kExitOk;
}

int RunJobsGet(const GlobalArgs&, const JobsArgs& a) {
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  auto stub = v1::JobService::NewStub((*c)->channel());
  v1::GetJobRequest req;
  req.set_job_id(a.job_id);
  Result<v1::Job> j = Call(**c, *stub, &v1::JobService::Stub::GetJob, req);
  if (!j.ok()) return ReportClientError(j.status());
  a.client.json ? PrintJson(*j) : PrintJob(*j);
  return kExitOk;
}

int RunJobsCancel(const GlobalArgs&, const JobsArgs& a) {
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  auto stub = v1::JobService::NewStub((*c)->channel());
  v1::CancelJobRequest req;
  req.set_job_id(a.job_id);
  req.set_reason(a.reason);
  Result<v1::Job> cancelled = Call(**c, *stub, &v1::JobService::Stub::CancelJob, req);
  if (!cancelled.ok()) return ReportClientError(cancelled.status());
  const v1::Job& j = *cancelled;
  if (a.client.json) {
    PrintJson(j);
  } else {
    std::printf("job_id: %s\nstate: %s\n", j.job_id().c_str(), JobStateShort(j.state()).c_str());
    if (!j.message().empty()) std::printf("message: %s\n", j.message().c_str());
  }
  return kExitOk;
}

}  // namespace gyrocal::cli
