// forklane-gateway: the public front door of a warehouse (docs/api.md). Serves
// forklane.gateway.v1.Gateway over gRPC (with health and reflection) and as
// REST/JSON with Server-Sent Events, forwarding each call to task allocation,
// the fleet monitor or routing; Prometheus metrics on their own port. Health
// is SERVING once both listeners are up. On SIGTERM/SIGINT: NOT_SERVING, the
// REST server and its event streams stop, the event hub stops, running gRPC
// calls drain for --drain_seconds, exit 0.
#include <iostream>
#include <string>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "core/common/cli.h"
#include "services/common/logging.h"
#include "services/common/malloc_arenas.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/common/warehouse_clock.h"
#include "services/gateway/event_hub.h"
#include "services/gateway/gateway_service.h"
#include "services/gateway/rest_server.h"
#include "spdlog/spdlog.h"

ABSL_FLAG(std::string, listen, "0.0.0.0:50051", "gRPC listen address, host:port");
ABSL_FLAG(std::string, http_listen, "0.0.0.0:8080", "REST/JSON (and SSE) listen address, host:port");
ABSL_FLAG(std::string, metrics_listen, "0.0.0.0:9101", "Prometheus /metrics listen address, host:port");
ABSL_FLAG(std::string, allocation, "127.0.0.1:50053", "Task-allocation service address, host:port");
ABSL_FLAG(std::string, fleet, "127.0.0.1:50054", "Fleet-monitor service address, host:port");
ABSL_FLAG(std::string, routing, "127.0.0.1:50052", "Routing service address, host:port");
ABSL_FLAG(double, rpc_timeout, 5.0, "Deadline of every call to a service behind the gateway, s");
ABSL_FLAG(double, time_scale, 1.0, "Warehouse seconds per wall-clock second");
ABSL_FLAG(double, clock_epoch, 0.0,
          "Unix time at which the warehouse clock read 0 (shared by all processes); 0: now");
ABSL_FLAG(double, drain_seconds, 5.0, "On SIGTERM, time given to running calls, s");
ABSL_FLAG(std::string, log_level, "info", "trace, debug, info, warn, error, critical or off");

namespace {

int Fail(const absl::Status& status) {
  std::cerr << "forklane-gateway: " << status.message() << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  namespace svc = forklane::services;
  namespace gw = forklane::services::gateway;
  svc::LimitMallocArenas();
  svc::BlockTerminationSignals();
  forklane::cli::ParseFlags(argc, argv, "forklane-gateway",
                            "the public API of the warehouse: REST/JSON with Server-Sent Events, and gRPC.\n\n"
                            "  forklane-gateway --allocation 127.0.0.1:50053 --fleet 127.0.0.1:50054 "
                            "--routing 127.0.0.1:50052",
                            "services/gateway");
  if (absl::Status s = svc::InitLogging("gateway", absl::GetFlag(FLAGS_log_level)); !s.ok()) return Fail(s);
  const double rpc_timeout = absl::GetFlag(FLAGS_rpc_timeout);
  if (!(rpc_timeout > 0) || !(absl::GetFlag(FLAGS_drain_seconds) >= 0)) {
    return Fail(absl::InvalidArgumentError("--rpc_timeout must be > 0 and --drain_seconds >= 0"));
  }
  absl::StatusOr<forklane::fleet::ScaledSystemClock> clock =
      svc::MakeWarehouseClock(absl::GetFlag(FLAGS_time_scale), absl::GetFlag(FLAGS_clock_epoch));
  if (!clock.ok()) return Fail(clock.status());

  gw::Backends backends =
      gw::ConnectBackends(absl::GetFlag(FLAGS_allocation), absl::GetFlag(FLAGS_fleet), absl::GetFlag(FLAGS_routing));
  svc::Metrics metrics("gateway");
  if (absl::Status s = metrics.Expose(absl::GetFlag(FLAGS_metrics_listen)); !s.ok()) return Fail(s);
  gw::EventHub hub(backends.allocation, backends.fleet);
  gw::GatewayService service(backends, *clock, absl::Seconds(rpc_timeout), hub, metrics);
  absl::StatusOr<std::unique_ptr<svc::ServerRunner>> server =
      svc::ServerRunner::Start({absl::GetFlag(FLAGS_listen), {"forklane.gateway.v1.Gateway"}}, {&service});
  if (!server.ok()) return Fail(server.status());
  gw::RestOptions rest_options;
  rest_options.listen = absl::GetFlag(FLAGS_http_listen);
  absl::StatusOr<std::unique_ptr<gw::RestServer>> rest = gw::RestServer::Start(rest_options, service, hub, metrics);
  if (!rest.ok()) return Fail(rest.status());
  hub.Start();
  (*server)->SetServing(true);
  spdlog::info("serving grpc_port={} http_port={} metrics_port={} allocation={} fleet={} routing={}",
               (*server)->port(), (*rest)->port(), metrics.port(), absl::GetFlag(FLAGS_allocation),
               absl::GetFlag(FLAGS_fleet), absl::GetFlag(FLAGS_routing));

  const int signal = svc::WaitForTerminationSignal();
  spdlog::info("shutting down signal={}", signal);
  (*server)->SetServing(false);
  (*rest)->Stop();
  hub.Stop();
  (*server)->Shutdown(absl::Seconds(absl::GetFlag(FLAGS_drain_seconds)));
  spdlog::info("stopped");
  return 0;
}
