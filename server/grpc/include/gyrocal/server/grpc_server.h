// GrpcServer: the gyrocal.v1 gRPC API (docs/api.md) over the Store and the JobEngine.
//
// Thin adapters: each handler checks the caller's bearer token and role, validates the
// request (INVALID_ARGUMENT naming the field and the rule), translates proto <-> storage
// types and calls the Store or the engine; Status codes map one to one to gRPC codes.
// Health checking and server reflection are enabled. No gRPC header is included here.
//
// Thread-safety: Start/Shutdown from one controlling thread; handlers run on gRPC threads.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/server/access.h"
#include "gyrocal/server/clock.h"
#include "gyrocal/server/job_admission.h"
#include "gyrocal/server/job_engine.h"
#include "gyrocal/server/job_limits.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

struct GrpcServerOptions {
  std::string address = "127.0.0.1:50051";  // "127.0.0.1:0": an ephemeral port
  std::vector<ApiToken> tokens;
  int max_message_bytes = 4 * 1024 * 1024;
  // PEM certificate chain and private key: both set → TLS only; both empty → plaintext.
  std::string tls_cert_pem, tls_key_pem;
  std::chrono::milliseconds watch_period{100};  // WatchJob polling
  // The job limits a request's parameters are checked against before they are converted
  // (ParamsFromSpec, job_types.h); the server config's [limits].
  JobLimits limits;
};

class GrpcServer {
 public:
  // `store`, `clock` and `engine` (may be null: no live progress) must outlive the server.
  // `stations` returns the stations the engine serves. UNAVAILABLE when the bind fails.
  static Result<std::unique_ptr<GrpcServer>> Start(
      storage::Store& store, JobEngine* engine, Clock& clock,
      std::function<std::vector<ApiStation>()> stations, GrpcServerOptions options);
  ~GrpcServer();  // Shutdown()
  GrpcServer(const GrpcServer&) = delete;
  GrpcServer& operator=(const GrpcServer&) = delete;

  int port() const;
  std::string address() const;  // "host:port" actually bound
  // Ends open streams and stops accepting calls (waits at most 2 s for handlers).
  void Shutdown();

  struct Impl;

 private:
  explicit GrpcServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gyrocal::server
