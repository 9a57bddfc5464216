// Internal to the gRPC adapter: shared state, auth, status mapping, pagination and the
// proto <-> storage conversions used by more than one service.
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/codegen/service_type.h>

#include <atomic>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/server/grpc_server.h"
#include "gyrocal/server/job_types.h"
#include "gyrocal/server/verdicts.h"
#include "gyrocal/server/waiting_reasons.h"
#include "gyrocal/v1/catalog.pb.h"
#include "gyrocal/v1/jobs.pb.h"
#include "gyrocal/v1/results.pb.h"

namespace gyrocal::server::api {

namespace v1 = ::gyrocal::v1;

struct State {
  storage::Store& store;
  JobEngine* engine;
  Clock& clock;
  std::function<std::vector<ApiStation>()> stations;
  GrpcServerOptions options;
  std::atomic<bool> stopping{false};
  // Queued jobs' messages; a station the engine cannot use now is named with its reason.
  WaitingReasons waiting{store, [e = engine](const std::string& id) {
                           return e != nullptr ? e->StationProblem(id) : std::string();
                         }};
};

grpc::Status ToGrpc(const Status& s);

// Runs `f` (returning Status), mapping exceptions to INTERNAL: never crash on a request.
template <class F>
grpc::Status Guard(F&& f) {
  try {
    return ToGrpc(f());
  } catch (const std::exception& e) {
    return grpc::Status(grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "internal error");
  }
}

// The caller's user name when its token is known and has one of `roles`.
Result<std::string> Authorize(const State& st, const grpc::ServerContext* ctx,
                              std::initializer_list<std::string_view> roles);
storage::Context Ctx(State& st, const std::string& user, std::string reason);

// page_size: 0 -> 50, at most 500, negative -> INVALID_ARGUMENT.
Result<int> PageSize(std::int32_t page_size);
// Opaque token "<after_id>.<filter hash>" (base 16); a token from other filters is
// INVALID_ARGUMENT. Empty token: 0.
Result<std::int64_t> DecodePageToken(const std::string& token, const std::string& filters);
std::string EncodePageToken(std::int64_t after_id, const std::string& filters);

// A positive decimal id, else INVALID_ARGUMENT naming `field`.
Result<std::int64_t> ParseId(std::string_view field, const std::string& text);

void SetTime(google::protobuf::Timestamp* t, storage::TimeUs us);
storage::TimeUs FromTime(const google::protobuf::Timestamp& t);

// Models are stored under their model_id (storage DutModel::name).
Result<storage::DutModel> FindModel(State& st, const std::string& model_id);
Result<std::string> ModelName(State& st, std::int64_t id);

// The registry's name of a type ("" for unspecified or unknown) and back.
std::string JobTypeName(v1::JobType t);
v1::JobType JobTypeFromName(std::string_view name);
Status JobToProto(State& st, const storage::Job& j, v1::Job* out);
v1::Verdict ToProto(Verdict v);
// A limit with its decision rule, SIMPLE_ACCEPTANCE or GUARD_BAND (never UNSPECIFIED).
void SpecLimitToProto(const storage::SpecLimit& l, v1::SpecLimit* out);

std::unique_ptr<grpc::Service> MakeCatalogService(State& st);
std::unique_ptr<grpc::Service> MakeJobService(State& st);
std::unique_ptr<grpc::Service> MakeResultService(State& st);
std::unique_ptr<grpc::Service> MakeAuditService(State& st);

}  // namespace gyrocal::server::api
