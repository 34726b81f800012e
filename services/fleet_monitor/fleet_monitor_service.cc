#include "services/fleet_monitor/fleet_monitor_service.h"

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "absl/strings/str_cat.h"
#include "services/common/grpc_status.h"
#include "services/fleet_monitor/convert.h"
#include "spdlog/spdlog.h"

namespace forklane::services::fleet_monitor {
namespace {

constexpr fleet::ForkliftState kStates[] = {fleet::ForkliftState::kIdle, fleet::ForkliftState::kMoving,
                                            fleet::ForkliftState::kRerouting, fleet::ForkliftState::kOutOfService};

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

void Write(const fleet::LogLine& line) {
  switch (line.level) {
    case fleet::LogLevel::kDebug: spdlog::debug("{}", line.text); break;
    case fleet::LogLevel::kInfo: spdlog::info("{}", line.text); break;
    case fleet::LogLevel::kWarn: spdlog::warn("{}", line.text); break;
    case fleet::LogLevel::kError: spdlog::error("{}", line.text); break;
  }
}

// Closes a forklift's session when its Connect handler returns, on every path.
class SessionGuard {
 public:
  SessionGuard(SessionRegistry& registry, std::string id, std::shared_ptr<SessionRegistry::Session> session)
      : registry_(registry), id_(std::move(id)), session_(std::move(session)) {}
  ~SessionGuard() { registry_.Close(id_, session_); }
  SessionGuard(const SessionGuard&) = delete;
  SessionGuard& operator=(const SessionGuard&) = delete;

 private:
  SessionRegistry& registry_;
  std::string id_;
  std::shared_ptr<SessionRegistry::Session> session_;
};

}  // namespace

FleetMonitorService::StatsExporter::StatsExporter(prometheus::Registry& r) {
  forklifts_ = &prometheus::BuildGauge()
                    .Name("forklane_fleet_forklifts")
                    .Help("Forklifts known to the fleet monitor, by state.")
                    .Register(r);
  for (fleet::ForkliftState s : kStates) forklifts_->Add({{"state", std::string(fleet::ForkliftStateName(s))}});
  reroutes_ = &prometheus::BuildCounter()
                   .Name("forklane_fleet_reroutes_total")
                   .Help("Status 1 decisions: a forklift late, blocked or facing an obstacle was replanned.")
                   .Register(r)
                   .Add({});
  alerts_ = &prometheus::BuildCounter()
                 .Name("forklane_fleet_alerts_total")
                 .Help("Status 2 decisions: operator alerts, the forklift taken out of service.")
                 .Register(r)
                 .Add({});
  reports_ = &prometheus::BuildCounter()
                  .Name("forklane_fleet_progress_reports_total")
                  .Help("Progress reports received from forklifts.")
                  .Register(r)
                  .Add({});
  orders_done_ = &prometheus::BuildCounter()
                      .Name("forklane_fleet_orders_done_total")
                      .Help("Routes dispatched for an order that the forklift finished.")
                      .Register(r)
                      .Add({});
  faults_injected_ = &prometheus::BuildCounter()
                          .Name("forklane_fleet_faults_injected_total")
                          .Help("Faults injected into the simulated warehouse (wrecks included), by kind.")
                          .Register(r);
  for (int k = 1; k < fleet::kNumFaultKinds; ++k) {
    faults_injected_->Add({{"kind", std::string(fleet::FaultKindName(static_cast<fleet::FaultKind>(k)))}});
  }
  faults_active_ = &prometheus::BuildGauge()
                        .Name("forklane_fleet_faults_active")
                        .Help("Faults not cleared yet (wrecks included).")
                        .Register(r)
                        .Add({});
  closed_arcs_ = &prometheus::BuildGauge()
                      .Name("forklane_fleet_closed_arcs")
                      .Help("Arcs closed in routing for a reported blockage or a wreck, until cleared.")
                      .Register(r)
                      .Add({});
}

void FleetMonitorService::StatsExporter::StatsChanged(const fleet::SupervisorStats& now) {
  absl::MutexLock lock(&mu_);
  fleet::SupervisorStats& was = exported_;
  auto add = [](prometheus::Counter* c, int64_t now_count, int64_t& was_count) {
    if (now_count > was_count) c->Increment(static_cast<double>(now_count - was_count));
    was_count = std::max(was_count, now_count);
  };
  add(reports_, now.reports, was.reports);
  add(reroutes_, now.reroutes, was.reroutes);
  add(alerts_, now.alerts, was.alerts);
  add(orders_done_, now.orders_done, was.orders_done);
  for (int k = 1; k < fleet::kNumFaultKinds; ++k) {
    const size_t i = static_cast<size_t>(k);
    if (now.faults_injected[i] == was.faults_injected[i]) continue;
    add(&faults_injected_->Add({{"kind", std::string(fleet::FaultKindName(static_cast<fleet::FaultKind>(k)))}}),
        now.faults_injected[i], was.faults_injected[i]);
  }
  if (now.forklifts != was.forklifts) {
    for (fleet::ForkliftState s : kStates) {
      forklifts_->Add({{"state", std::string(fleet::ForkliftStateName(s))}})
          .Set(now.forklifts[static_cast<size_t>(s)]);
    }
    was.forklifts = now.forklifts;
  }
  faults_active_->Set(now.faults_active);
  closed_arcs_->Set(now.closed_arcs);
}

FleetMonitorService::FleetMonitorService(
    const map::WarehouseMap& map, const fleet::Clock& clock, fleet::MonitorConfig config, Metrics& metrics,
    std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing,
    std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation)
    : map_(map),
      metrics_(metrics),
      routing_(routing ? std::make_unique<GrpcRoutingPort>(map, std::move(routing)) : nullptr),
      allocation_(allocation ? std::make_unique<GrpcAllocationPort>(std::move(allocation)) : nullptr),
      stats_(metrics.registry()),
      supervisor_(map, clock, config, routing_.get(), allocation_.get(), &stats_) {}

FleetMonitorService::~FleetMonitorService() { Stop(); }

void FleetMonitorService::Stop() {
  supervisor_.Stop();
  events_.Stop();
  sessions_.CancelAll();
}

void FleetMonitorService::Executor::Execute(const fleet::Commands& commands) {
  const map::WarehouseMap& map = service_.map_;
  auto send = [this](const std::string& id, const fleet_v1::MonitorMessage& m, int64_t seq = 0) {
    return service_.sessions_.Send(id, m, seq);
  };
  for (const fleet::Command& command : commands) {
    std::visit(
        Overloaded{
            [&](const fleet::SendRoute& c) {
              fleet_v1::MonitorMessage m;
              RouteToWire(map, c.route, c.forklift, m.mutable_route());
              const SessionRegistry::Sent sent = send(c.forklift, m, c.seq);
              if (!route_failure_.ok()) return;  // the first one is kept
              if (sent == SessionRegistry::Sent::kNoSession) {
                route_failure_ = absl::NotFoundError(absl::StrCat("forklift '", c.forklift, "' is not connected"));
              } else if (sent == SessionRegistry::Sent::kClosed) {
                route_failure_ = absl::UnavailableError(absl::StrCat("forklift '", c.forklift, "': its stream is closed"));
              }
            },
            [&](const fleet::StopForklift& c) {
              fleet_v1::MonitorMessage m;
              m.mutable_stop()->set_reason(c.reason);
              (void)send(c.forklift, m, c.seq);
            },
            [&](const fleet::BodySeen& c) {
              fleet_v1::MonitorMessage m;
              *m.mutable_body_seen() = BodyToProto(c);
              for (const std::string& id : c.to) (void)send(id, m);
            },
            [&](const fleet::SendFault& c) {
              fleet_v1::MonitorMessage m;
              *m.mutable_fault() = FaultToProto(c.fault);
              for (const std::string& id : c.to) {
                if (send(id, m) != SessionRegistry::Sent::kSent && c.targeted) {
                  spdlog::error("fault not delivered fault={} forklift={}", c.fault.id, id);
                }
              }
            },
            [&](const fleet::SendFaultCleared& c) {
              fleet_v1::MonitorMessage m;
              m.set_fault_cleared(c.fault_id);
              for (const std::string& id : c.to) (void)send(id, m);
            },
            [&](const fleet::EndLink& c) {
              if (service_.sessions_.Cancel(c.forklift)) {
                spdlog::info("ending the link of forklift={}: it comes back through a new Hello", c.forklift);
              }
            },
            [&](const fleet::PublishEvent& c) {
              fleet_v1::FleetEvent event = EventToProto(map, c.event);
              service_.events_.Append([&event](int64_t) { return std::move(event); });
            },
            [&](const fleet::LogLine& c) { Write(c); },
        },
        command);
  }
}

grpc::Status FleetMonitorService::Connect(grpc::ServerContext* context, SessionRegistry::Stream* stream) {
  RpcScope rpc(metrics_, "Connect");
  fleet_v1::ForkliftMessage first;
  if (!stream->Read(&first) || !first.has_hello() || first.hello().forklift_id().empty()) {
    return rpc.Done(ToGrpcStatus(
        absl::InvalidArgumentError("the first message of a stream must be a Hello naming the forklift")));
  }
  absl::StatusOr<fleet::Hello> hello = HelloFromProto(map_, first.hello());
  if (!hello.ok()) return rpc.Done(ToGrpcStatus(hello.status()));
  const std::string id = hello->forklift;
  absl::StatusOr<std::shared_ptr<SessionRegistry::Session>> session = sessions_.Open(id, context, stream);
  if (!session.ok()) return rpc.Done(ToGrpcStatus(session.status()));
  const SessionGuard guard(sessions_, id, *session);  // no write reaches the stream once this returns
  Executor executor(*this);
  if (absl::Status s = supervisor_.Connect(*hello, executor); !s.ok()) return rpc.Done(ToGrpcStatus(s));
  spdlog::info("forklift connected forklift={} node={}", id, first.hello().node());

  fleet_v1::ForkliftMessage message;
  std::optional<std::string> goodbye;  // it signed off, and why
  while (stream->Read(&message)) {
    if (message.has_goodbye()) {
      goodbye = message.goodbye().reason().empty() ? "no reason given" : message.goodbye().reason();
      continue;
    }
    if (!message.has_progress()) continue;
    absl::StatusOr<fleet::ForkliftReport> report = ReportFromProto(map_, message.progress());
    if (!report.ok()) {
      spdlog::debug("progress rejected forklift={} error=\"{}\"", id, std::string(report.status().message()));
      continue;
    }
    if (absl::Status s = supervisor_.Report(id, *report, executor); !s.ok()) {
      spdlog::debug("progress rejected forklift={} error=\"{}\"", id, std::string(s.message()));
    }
  }
  // Decided while the session is still open, so that the forklift cannot
  // come back (a new Hello) before its earlier life is settled.
  spdlog::info("forklift disconnected forklift={}", id);
  supervisor_.Disconnect(id, goodbye, executor);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::Dispatch(grpc::ServerContext*, const fleet_v1::DispatchRequest* request,
                                           fleet_v1::DispatchResponse*) {
  RpcScope rpc(metrics_, "Dispatch");
  const std::string& id = request->route().forklift_id();
  if (id.empty()) return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("route.forklift_id: required")));
  absl::StatusOr<fleet::DispatchedRoute> route = RouteFromWire(map_, request->route());
  if (!route.ok()) return rpc.Done(ToGrpcStatus(route.status()));
  Executor executor(*this);
  if (absl::Status s = supervisor_.Dispatch(id, *std::move(route), request->order_id(), executor); !s.ok()) {
    return rpc.Done(ToGrpcStatus(s));
  }
  return rpc.Done(ToGrpcStatus(executor.route_failure()));
}

grpc::Status FleetMonitorService::ListForklifts(grpc::ServerContext*, const fleet_v1::ListForkliftsRequest*,
                                                fleet_v1::ListForkliftsResponse* response) {
  RpcScope rpc(metrics_, "ListForklifts");
  for (const fleet::ForkliftView& view : supervisor_.Fleet()) *response->add_forklifts() = ViewToProto(map_, view);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::WatchFleet(grpc::ServerContext* context, const fleet_v1::WatchFleetRequest*,
                                             grpc::ServerWriter<fleet_v1::FleetEvent>* writer) {
  RpcScope rpc(metrics_, "WatchFleet");
  int64_t seen = events_.last_seq();  // only new events
  while (!context->IsCancelled()) {
    EventLog<fleet_v1::FleetEvent>::Batch batch = events_.Wait(seen, absl::Milliseconds(200));
    if (batch.stopped) break;
    seen = batch.last_seq;
    for (const fleet_v1::FleetEvent& e : batch.events) {
      if (!writer->Write(e)) return rpc.Done(grpc::Status::OK);
    }
  }
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::GetTrajectories(grpc::ServerContext*, const fleet_v1::GetTrajectoriesRequest*,
                                                  fleet_v1::GetTrajectoriesResponse* response) {
  RpcScope rpc(metrics_, "GetTrajectories");
  for (const fleet::Trajectory& t : supervisor_.Trajectories()) {
    *response->add_trajectories() = TrajectoryToProto(map_, t);
  }
  return rpc.Done(grpc::Status::OK);
}

void FleetMonitorService::CheckSilence() {
  Executor executor(*this);
  supervisor_.Tick(executor);
}

grpc::Status FleetMonitorService::InjectFault(grpc::ServerContext*, const fleet_v1::Fault* request,
                                              fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "InjectFault");
  absl::StatusOr<fleet::Fault> fault = FaultFromProto(*request);
  if (!fault.ok()) return rpc.Done(ToGrpcStatus(fault.status()));
  Executor executor(*this);
  absl::StatusOr<fleet::Fault> injected = supervisor_.InjectFault(*std::move(fault), executor);
  if (!injected.ok()) return rpc.Done(ToGrpcStatus(injected.status()));
  *response = FaultToProto(*injected);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::ListFaults(grpc::ServerContext*, const fleet_v1::ListFaultsRequest*,
                                             fleet_v1::ListFaultsResponse* response) {
  RpcScope rpc(metrics_, "ListFaults");
  for (const fleet::Fault& f : supervisor_.ActiveFaults()) *response->add_faults() = FaultToProto(f);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::ClearFault(grpc::ServerContext*, const fleet_v1::ClearFaultRequest* request,
                                             fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "ClearFault");
  Executor executor(*this);
  absl::StatusOr<fleet::Fault> cleared = supervisor_.ClearFault(request->id(), executor);
  if (!cleared.ok()) return rpc.Done(ToGrpcStatus(cleared.status()));
  *response = FaultToProto(*cleared);
  return rpc.Done(grpc::Status::OK);
}

}  // namespace forklane::services::fleet_monitor
