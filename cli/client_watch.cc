// gyrocal watch: one WatchJob stream per job (a thread each), one line per event; a
// stream that ends UNAVAILABLE or CANCELLED (server restart) is reopened every second for
// up to --reconnect-s.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <mutex>
#include <thread>

#include "cli/client_common.h"
#include "gyrocal/v1/jobs.grpc.pb.h"

namespace gyrocal::cli {

namespace {

std::string EventLine(const v1::JobEvent& ev) {
  const v1::Job& j = ev.job();
  std::time_t t = static_cast<std::time_t>(ev.time().seconds());
  if (t == 0) t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char hms[16];
  std::strftime(hms, sizeof hms, "%H:%M:%S", &tm);
  std::string line = std::string(hms) + " job " + j.job_id() + " " + JobTypeShort(j.spec().type()) +
                     " " + JobStateShort(j.state());
  if (j.progress().steps() > 0) {
    line +=
        " step " + std::to_string(j.progress().step()) + "/" + std::to_string(j.progress().steps());
    if (j.progress().attempt() > 1 && !IsFinal(j.state())) {
      line += " (attempt " + std::to_string(j.progress().attempt()) + ")";
    }
  }
  if (!j.progress().activity().empty() && !IsFinal(j.state())) {
    line += " " + j.progress().activity();
  }
  const double eta = j.progress().eta_s();
  if (!IsFinal(j.state()) && std::isfinite(eta) && eta > 0) {
    line += " (eta " + std::to_string(static_cast<long long>(std::lround(eta))) + " s)";
  }
  if (j.state() == v1::JOB_STATE_QUEUED && !j.message().empty()) line += ": " + j.message();
  if (j.state() == v1::JOB_STATE_COMPLETED) line += " verdict " + VerdictShort(j.verdict());
  if (IsFinal(j.state()) && !j.message().empty() && j.message() != VerdictShort(j.verdict())) {
    line += ": " + j.message();
  }
  return line;
}

// What one stream ended with: the final job, or the error that stopped the watch.
struct Outcome {
  v1::Job job;
  Status status;
};

Outcome WatchOne(const Connection& c, const std::string& job_id, double reconnect_s,
                 std::mutex& out_mu) {
  auto stub = v1::JobService::NewStub(c.channel());
  v1::WatchJobRequest req;
  req.set_job_id(job_id);
  Outcome out;
  std::string last_printed;
  // Time spent retrying since the last stream that delivered an event, s.
  double retried_s = 0;
  while (true) {
    auto ctx = c.NewContext(/*deadline=*/false);
    std::unique_ptr<grpc::ClientReader<v1::JobEvent>> reader = stub->WatchJob(ctx.get(), req);
    v1::JobEvent ev;
    while (reader->Read(&ev)) {
      retried_s = 0;
      out.job = ev.job();
      std::string key = ev.job().SerializeAsString();
      if (key == last_printed) continue;  // the first event again after a reconnect
      last_printed = std::move(key);
      const std::string line = EventLine(ev);
      std::lock_guard<std::mutex> lock(out_mu);
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
    }
    const grpc::Status s = reader->Finish();
    if (s.ok() && IsFinal(out.job.state())) return out;
    // This client never cancels its streams, so CANCELLED comes from the server's side: a
    // gRPC server shutting down ends calls not yet handed to a handler with CANCELLED
    // "CANCELLED" (grpc/grpc#41785). Reconnect as for UNAVAILABLE.
    if (s.ok() || s.error_code() == grpc::StatusCode::UNAVAILABLE ||
        s.error_code() == grpc::StatusCode::CANCELLED) {
      if (retried_s >= reconnect_s) {
        out.status = s.ok() ? UnavailableError("UNAVAILABLE: the stream of job " + job_id +
                                               " ended before a final state")
                            : c.Check(s);
        return out;
      }
      std::this_thread::sleep_for(std::chrono::seconds(1));
      retried_s += 1;
      continue;
    }
    out.status = c.Check(s);
    return out;
  }
}

}  // namespace

int RunWatch(const GlobalArgs&, const WatchArgs& a) {
  if (a.job_ids.empty() == a.plan_id.empty()) {
    return ReportClientError(InvalidArgumentError("watch needs JOB_ID... or --plan PLAN_ID"));
  }
  if (!(a.reconnect_s >= 0)) {
    return ReportClientError(InvalidArgumentError("--reconnect-s must be >= 0"));
  }
  Result<std::unique_ptr<Connection>> c = Connection::Open(a.client);
  if (!c.ok()) return ReportClientError(c.status());
  std::vector<std::string> ids = a.job_ids;
  if (!a.plan_id.empty()) {
    Result<std::vector<v1::Job>> jobs = ListPlanJobs(**c, a.plan_id);
    if (!jobs.ok()) return ReportClientError(jobs.status());
    for (const v1::Job& j : *jobs) ids.push_back(j.job_id());
  }
  std::mutex out_mu;
  std::vector<Outcome> outcomes(ids.size());
  {
    std::vector<std::jthread> threads;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      threads.emplace_back([&, i] { outcomes[i] = WatchOne(**c, ids[i], a.reconnect_s, out_mu); });
    }
  }
  int code = kExitOk;
  bool not_completed = false;
  for (const Outcome& o : outcomes) {
    if (!o.status.ok()) {
      code = std::max(code, ReportClientError(o.status));
      continue;
    }
    not_completed |= o.job.state() != v1::JOB_STATE_COMPLETED;
  }
  if (code != kExitOk) return code;
  if (!a.plan_id.empty()) {
    Result<v1::Plan> plan = FetchPlan(**c, a.plan_id);
    if (!plan.ok()) return ReportClientError(plan.status());
    std::printf("plan %s: verdict %s (%d completed, %d failed or cancelled)%s%s\n",
                plan->plan_id().c_str(), VerdictShort(plan->verdict()).c_str(),
                plan->jobs_completed(), plan->jobs_failed(), plan->message().empty() ? "" : ": ",
                plan->message().c_str());
  }
  return not_completed ? kExitJobsNotCompleted : kExitOk;
}

}  // namespace gyrocal::cli
