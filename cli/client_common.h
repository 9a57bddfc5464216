// Shared by the client verbs (cli/client_*.cc): the channel, per-RPC contexts with the
// bearer token and deadline, gRPC error reporting with the CLI's exit codes, protobuf
// JSON in and out, enum names, times and plain-text tables. Internal to cli/.
#pragma once

#include <google/protobuf/message.h>
#include <google/protobuf/timestamp.pb.h>
#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "cli/commands.h"
#include "gyrocal/common/status.h"
#include "gyrocal/v1/catalog.pb.h"
#include "gyrocal/v1/jobs.pb.h"
#include "gyrocal/v1/results.pb.h"

namespace gyrocal::cli {

namespace v1 = ::gyrocal::v1;

// An open channel and the settings every RPC uses. Thread-safe: NewContext may be
// called from several threads (each RPC gets its own context).
class Connection {
 public:
  // Resolves --server / GYROCAL_SERVER / 127.0.0.1:50051, --token / GYROCAL_TOKEN and
  // --ca-cert / GYROCAL_CA_CERT; INVALID_ARGUMENT when the CA file cannot be read or the
  // timeout is not positive.
  static Result<std::unique_ptr<Connection>> Open(const ClientArgs& a);

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const std::string& address() const { return address_; }

  // A context with the authorization metadata and, when `deadline` is true, the
  // per-RPC deadline (--timeout). Streams are opened without a deadline.
  std::unique_ptr<grpc::ClientContext> NewContext(bool deadline = true) const;

  // A failed RPC as a Status with the same code and the message "<CODE>: <details>"
  // (UNAVAILABLE names the address that could not be reached). OK stays OK.
  Status Check(const grpc::Status& s) const;

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::string address_;
  std::string token_;
  double timeout_s_ = 10;
};

// One unary RPC with a fresh context: the response, or the failed call as a Status (Check).
template <class Stub, class Request, class Response>
Result<Response> Call(const Connection& c, Stub& stub,
                      grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Request&, Response*),
                      const Request& req) {
  Response resp;
  auto ctx = c.NewContext();
  GYROCAL_RETURN_IF_ERROR(c.Check((stub.*rpc)(ctx.get(), req, &resp)));
  return resp;
}

// Calls a paged List RPC from `req`'s page onwards, handing each response to `page`,
// until the last page or until `page` returns false (it has what it wants).
template <class Stub, class Request, class Response, class OnPage>
Status ForEachPage(const Connection& c, Stub& stub,
                   grpc::Status (Stub::*rpc)(grpc::ClientContext*, const Request&, Response*),
                   Request req, OnPage page) {
  do {
    GYROCAL_ASSIGN_OR_RETURN(const Response resp, Call(c, stub, rpc, req));
    if (!page(resp)) break;
    req.set_page_token(resp.next_page_token());
  } while (!req.page_token().empty());
  return Status();
}

// Prints "gyrocal: error: <message>" on one line to stderr and returns the client exit
// status: 2 for INVALID_ARGUMENT, NOT_FOUND, ALREADY_EXISTS, PERMISSION_DENIED,
// UNAUTHENTICATED, FAILED_PRECONDITION, OUT_OF_RANGE; 1 otherwise.
int ReportClientError(const Status& s);
// kExitOk, or ReportClientError.
inline int ClientExit(const Status& s) { return s.ok() ? kExitOk : ReportClientError(s); }
std::string_view GrpcCodeName(grpc::StatusCode code);

// Protobuf JSON with the proto field names (one object, no trailing newline).
std::string ToJson(const google::protobuf::Message& m);
void PrintJson(const google::protobuf::Message& m);
// Parses protobuf JSON into `m`; INVALID_ARGUMENT naming `what` on a bad document.
Status FromJson(const std::string& json, const std::string& what, google::protobuf::Message* m);
// "@FILE" reads FILE; anything else is the text itself.
Result<std::string> TextOrFile(const std::string& arg, const std::string& what);

// Short lower-case names: "rate_scale_factor", "running", "gyro", "rate_table", "PASS".
std::string JobTypeShort(v1::JobType t);
// Accepts "rate_scale_factor" (any case) and "JOB_TYPE_RATE_SCALE_FACTOR": the registry's types.
Result<v1::JobType> ParseJobType(const std::string& name);
std::string JobStateShort(v1::JobState s);  // "RUNNING"
Result<v1::JobState> ParseJobState(const std::string& name);
bool IsFinal(v1::JobState s);
std::string VerdictShort(v1::Verdict v);  // "PASS", "FAIL", "NOT_EVALUATED", "-"
std::string DutKindShort(v1::DutKind k);
std::string StationKindShort(v1::StationKind k);

// "2026-12-14T00:49:51Z" (empty for an unset timestamp); "2026-12-14" for dates.
std::string FormatTime(const google::protobuf::Timestamp& t);
std::string FormatDate(const google::protobuf::Timestamp& t);
// YYYY-MM-DD (00:00 UTC) or YYYY-MM-DDTHH:MM:SSZ; INVALID_ARGUMENT naming `flag`.
Status ParseTime(const std::string& text, const std::string& flag, google::protobuf::Timestamp* t);

// Shortest text that reads back as the same double ("nan", "inf" for those).
std::string Num(double v);
// A compact number for tables (%.6g).
std::string Short(double v);

// "[lower, upper]" with -inf / inf for an absent side.
std::string LimitText(const v1::SpecLimit& l);
// The limit's decision rule: "simple_acceptance", or "guard_band r=R" (R its multiple).
std::string RuleText(const v1::SpecLimit& l);

// Prints rows under a header, columns padded to their widest cell.
void PrintTable(const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows);

// A random UUID version 4.
std::string NewUuid();

// The plan from GetPlan; while the server does not implement it, the plan is assembled
// from ListJobs(plan_id) with the verdict rules of the Plan message (jobs.proto).
Result<v1::Plan> FetchPlan(const Connection& c, const std::string& plan_id);
// Every job of a plan (all pages), in id order.
Result<std::vector<v1::Job>> ListPlanJobs(const Connection& c, const std::string& plan_id);

}  // namespace gyrocal::cli
