// GrpcServer: builds the gRPC server with the four services, health and reflection.
#include "gyrocal/server/grpc_server.h"

#include <fmt/format.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "adapter.h"

namespace gyrocal::server {

struct GrpcServer::Impl {
  std::unique_ptr<api::State> state;
  std::vector<std::unique_ptr<grpc::Service>> services;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::string host;
  bool down = false;
};

GrpcServer::GrpcServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GrpcServer::~GrpcServer() { Shutdown(); }

Result<std::unique_ptr<GrpcServer>> GrpcServer::Start(
    storage::Store& store, JobEngine* engine, Clock& clock,
    std::function<std::vector<ApiStation>()> stations, GrpcServerOptions options) {
  const std::size_t colon = options.address.rfind(':');
  if (colon == std::string::npos) {
    return InvalidArgumentError(
        fmt::format("server.address must be host:port, got '{}'", options.address));
  }
  if (options.max_message_bytes < 1024) {
    return InvalidArgumentError("server max message size must be >= 1024 bytes");
  }
  if (options.tls_cert_pem.empty() != options.tls_key_pem.empty()) {
    return InvalidArgumentError("TLS needs both a certificate and its private key");
  }
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  const bool tls = !options.tls_cert_pem.empty();
  if (tls) {
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({options.tls_key_pem, options.tls_cert_pem});
    credentials = grpc::SslServerCredentials(ssl);
  }
  auto impl = std::make_unique<Impl>();
  impl->host = options.address.substr(0, colon);
  const int max_bytes = options.max_message_bytes;
  const std::string address = options.address;
  impl->state = std::unique_ptr<api::State>(
      new api::State{store, engine, clock, std::move(stations), std::move(options)});
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder b;
  b.AddListeningPort(address, credentials, &impl->port);
  b.SetMaxReceiveMessageSize(max_bytes);
  b.SetMaxSendMessageSize(max_bytes);
  impl->services.push_back(api::MakeCatalogService(*impl->state));
  impl->services.push_back(api::MakeJobService(*impl->state));
  impl->services.push_back(api::MakeResultService(*impl->state));
  impl->services.push_back(api::MakeAuditService(*impl->state));
  for (auto& s : impl->services) b.RegisterService(s.get());
  impl->server = b.BuildAndStart();
  if (!impl->server || impl->port == 0) {
    return UnavailableError(fmt::format("cannot listen on {}{}", address,
                                        tls ? " (in use, or a bad TLS certificate or key)" : ""));
  }
  return std::unique_ptr<GrpcServer>(new GrpcServer(std::move(impl)));
}

int GrpcServer::port() const { return impl_->port; }
std::string GrpcServer::address() const { return fmt::format("{}:{}", impl_->host, impl_->port); }

void GrpcServer::Shutdown() {
  if (!impl_ || impl_->down) return;
  impl_->down = true;
  impl_->state->stopping = true;
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  impl_->server->Wait();
}

}  // namespace gyrocal::server
