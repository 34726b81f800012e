#include "services/common/metrics.h"

#include <exception>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/common/version.h"
#include "httplib.h"
#include "prometheus/text_serializer.h"

namespace forklane::services {

std::string StatusCodeName(grpc::StatusCode code) {
  // absl::StatusCode and grpc::StatusCode share google.rpc.Code's numbering.
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

Metrics::Metrics(std::string service)
    : service_(std::move(service)), registry_(std::make_shared<prometheus::Registry>()) {
  handled_ = &prometheus::BuildCounter()
                  .Name("forklane_rpc_server_handled_total")
                  .Help("RPCs completed by the server, by method and status code.")
                  .Register(*registry_);
  handling_ = &prometheus::BuildHistogram()
                   .Name("forklane_rpc_server_handling_seconds")
                   .Help("Time to handle an RPC, by method.")
                   .Register(*registry_);
  prometheus::BuildGauge()
      .Name("forklane_build_info")
      .Help("Always 1; labels name the service and its version.")
      .Register(*registry_)
      .Add({{"service", service_}, {"version", Version()}})
      .Set(1);
}

struct Metrics::HttpServer {
  httplib::Server server;
  std::thread thread;
};

Metrics::~Metrics() {
  if (http_) {
    http_->server.stop();
    if (http_->thread.joinable()) http_->thread.join();
  }
}

absl::Status Metrics::Expose(const std::string& address) {
  const size_t colon = address.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(address.substr(colon + 1), &port) || port < 0 ||
      port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat("metrics: bad listen address '", address,
                                                   "' (expected host:port)"));
  }
  std::string host = address.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  auto http = std::make_unique<HttpServer>();
  std::weak_ptr<prometheus::Registry> registry = registry_;
  http->server.set_tcp_nodelay(true);  // headers and body in two writes: no delayed-ACK wait
  http->server.Get("/metrics", [registry](const httplib::Request&, httplib::Response& res) {
    std::shared_ptr<prometheus::Registry> r = registry.lock();
    if (!r) {
      res.status = 503;
      return;
    }
    res.set_content(prometheus::TextSerializer().Serialize(r->Collect()),
                    "text/plain; version=0.0.4; charset=utf-8");
  });
  port_ = port == 0 ? http->server.bind_to_any_port(host) : (http->server.bind_to_port(host, port) ? port : -1);
  if (port_ <= 0) {
    port_ = 0;
    return absl::UnavailableError(absl::StrCat("metrics: cannot listen on ", address));
  }
  http->thread = std::thread([server = &http->server] { server->listen_after_bind(); });
  http_ = std::move(http);
  return absl::OkStatus();
}

void Metrics::RecordRpc(absl::string_view method, grpc::StatusCode code, double seconds) {
  const std::string m(method);
  handled_->Add({{"service", service_}, {"method", m}, {"code", StatusCodeName(code)}})
      .Increment();
  handling_
      ->Add({{"service", service_}, {"method", m}},
            prometheus::Histogram::BucketBoundaries{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                    0.1, 0.25, 0.5, 1, 2.5, 5, 10})
      .Observe(seconds);
}

}  // namespace forklane::services
