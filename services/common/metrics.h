// Prometheus metrics of a service: one registry per process (prometheus-cpp),
// served as text on GET /metrics by a small cpp-httplib server on its own port
// (prometheus-cpp's civetweb Exposer takes two seconds to stop, which every
// graceful shutdown would pay), and the RPC metrics every server records:
//   forklane_rpc_server_handled_total{service,method,code}     counter
//   forklane_rpc_server_handling_seconds{service,method}       histogram
//   forklane_build_info{service,version}                       gauge, 1
// Label values come from small fixed sets (method names, status codes).
#ifndef FORKLANE_SERVICES_COMMON_METRICS_H_
#define FORKLANE_SERVICES_COMMON_METRICS_H_

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/support/status.h"
#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"

namespace forklane::services {

class Metrics {
 public:
  // `service` is the short service name ("routing"). Does not listen yet.
  explicit Metrics(std::string service);
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  // Serves GET /metrics on `address` ("0.0.0.0:9100", port 0 for any).
  // kUnavailable when the address cannot be bound.
  absl::Status Expose(const std::string& address);
  // The bound port, once exposed (0 before).
  int port() const { return port_; }

  prometheus::Registry& registry() { return *registry_; }
  const std::string& service() const { return service_; }

  // Records one handled RPC.
  void RecordRpc(absl::string_view method, grpc::StatusCode code, double seconds);

 private:
  std::string service_;
  std::shared_ptr<prometheus::Registry> registry_;
  struct HttpServer;
  std::unique_ptr<HttpServer> http_;
  int port_ = 0;
  prometheus::Family<prometheus::Counter>* handled_;
  prometheus::Family<prometheus::Histogram>* handling_;
};

// Times one RPC handler; Done() records it and passes the status through.
class RpcScope {
 public:
  RpcScope(Metrics& metrics, absl::string_view method)
      : metrics_(metrics), method_(method), start_(std::chrono::steady_clock::now()) {}
  grpc::Status Done(grpc::Status status) {
    const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start_;
    metrics_.RecordRpc(method_, status.error_code(), elapsed.count());
    return status;
  }

 private:
  Metrics& metrics_;
  absl::string_view method_;
  std::chrono::steady_clock::time_point start_;
};

// The name of a status code as Prometheus labels and logs show it ("OK",
// "NOT_FOUND", ...).
std::string StatusCodeName(grpc::StatusCode code);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_METRICS_H_
