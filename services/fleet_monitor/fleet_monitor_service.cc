#include "services/fleet_monitor/fleet_monitor_service.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>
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

const prometheus::Histogram::BucketBoundaries kLatencyBuckets = {
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5};

prometheus::Histogram* AddHistogram(prometheus::Registry& registry, const std::string& name, const std::string& help,
                                    const prometheus::Histogram::BucketBoundaries& buckets = kLatencyBuckets) {
  return &prometheus::BuildHistogram().Name(name).Help(help).Register(registry).Add({}, buckets);
}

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
  waits_ = &prometheus::BuildCounter()
                .Name("forklane_fleet_waits_total")
                .Help("Forklifts that routing could not move, told to wait where they stand, in service, their "
                      "orders back in the queue.")
                .Register(r)
                .Add({});
  sent_home_ = &prometheus::BuildCounter()
                    .Name("forklane_fleet_sent_home_total")
                    .Help("Forklifts that routing could not move on their mission, sent home instead (away from "
                          "home, with a way there), their orders back in the queue.")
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
  add(waits_, now.waits, was.waits);
  add(sent_home_, now.sent_home, was.sent_home);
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
    std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> allocation, int workers)
    : map_(map),
      clock_(clock),
      metrics_(metrics),
      routing_(routing ? std::make_unique<GrpcRoutingPort>(map, std::move(routing)) : nullptr),
      allocation_(allocation ? std::make_unique<GrpcAllocationPort>(std::move(allocation)) : nullptr),
      stats_(metrics.registry()),
      supervisor_(map, clock, config, routing_.get(), allocation_.get(), &stats_),
      messages_waiting_(&prometheus::BuildGauge()
                             .Name("forklane_fleet_messages_waiting")
                             .Help("Forklifts with a message read and not handled yet (waiting for a worker or "
                                   "being handled).")
                             .Register(metrics.registry())
                             .Add({})),
      bodies_dropped_(&prometheus::BuildCounter()
                           .Name("forklane_fleet_bodies_dropped_total")
                           .Help("BodySeen messages not queued for a forklift whose stream had too many waiting "
                                 "(one that does not read).")
                           .Register(metrics.registry())
                           .Add({})),
      message_wait_(AddHistogram(metrics.registry(), "forklane_fleet_message_wait_seconds",
                                 "From a forklift's message read to its handling starting (waiting for a worker).")),
      message_handling_(AddHistogram(metrics.registry(), "forklane_fleet_message_handling_seconds",
                                     "Handling one forklift message: the supervisor's decisions, calls to routing "
                                     "and allocation included, and queueing the writes they make.")),
      report_age_(AddHistogram(metrics.registry(), "forklane_fleet_report_age_seconds",
                               "Warehouse seconds from the time a progress report names to its handling starting "
                               "(the link's delay and the wait for a worker; a clock skew shows here too).",
                               {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 25})),
      write_time_(AddHistogram(metrics.registry(), "forklane_fleet_link_write_seconds",
                               "From a message queued for a forklift to its write done (the wait behind the "
                               "messages before it included).")),
      workers_(workers) {}

FleetMonitorService::~FleetMonitorService() { Stop(); }

void FleetMonitorService::Stop() {
  supervisor_.Stop();
  events_.Stop();
  sessions_.CancelAll();
}

void FleetMonitorService::Executor::Execute(const fleet::Commands& commands) {
  const map::WarehouseMap& map = service_.map_;
  using Message = std::shared_ptr<const fleet_v1::MonitorMessage>;
  auto send = [this](const std::string& id, const Message& m, int64_t seq = 0) {
    return service_.sessions_.Send(id, m, seq);
  };
  for (const fleet::Command& command : commands) {
    std::visit(
        Overloaded{
            [&](const fleet::SendRoute& c) {
              auto m = std::make_shared<fleet_v1::MonitorMessage>();
              RouteToWire(map, c.route, c.forklift, m->mutable_route());
              const SessionRegistry::Sent sent = send(c.forklift, std::move(m), c.seq);
              if (!route_failure_.ok()) return;  // the first one is kept
              if (sent == SessionRegistry::Sent::kNoSession) {
                route_failure_ = absl::NotFoundError(absl::StrCat("forklift '", c.forklift, "' is not connected"));
              } else if (sent == SessionRegistry::Sent::kClosed) {
                route_failure_ = absl::UnavailableError(absl::StrCat("forklift '", c.forklift, "': its stream is closed"));
              }
            },
            [&](const fleet::StopForklift& c) {
              auto m = std::make_shared<fleet_v1::MonitorMessage>();
              m->mutable_stop()->set_reason(c.reason);
              (void)send(c.forklift, std::move(m), c.seq);
            },
            [&](const fleet::BodySeen& c) {
              auto body = std::make_shared<fleet_v1::MonitorMessage>();
              *body->mutable_body_seen() = BodyToProto(c);
              const Message m = std::move(body);
              for (const std::string& id : c.to) (void)send(id, m);
            },
            [&](const fleet::SendFault& c) {
              auto notice = std::make_shared<fleet_v1::MonitorMessage>();
              *notice->mutable_fault() = FaultToProto(c.fault);
              const Message m = std::move(notice);
              for (const std::string& id : c.to) {
                if (send(id, m) != SessionRegistry::Sent::kSent && c.targeted) {
                  spdlog::error("fault not delivered fault={} forklift={}", c.fault.id, id);
                }
              }
            },
            [&](const fleet::SendFaultCleared& c) {
              auto cleared = std::make_shared<fleet_v1::MonitorMessage>();
              cleared->set_fault_cleared(c.fault_id);
              const Message m = std::move(cleared);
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

// One forklift's stream: the reactor of its Connect call, and the write end
// its session writes through. Its handling runs on the service's workers,
// one message at a time (the next read starts when a message is handled);
// gRPC's callback threads only post it and carry on with the writes.
class FleetMonitorService::Link final
    : public grpc::ServerBidiReactor<fleet_v1::ForkliftMessage, fleet_v1::MonitorMessage>,
      public SessionRegistry::Link {
 public:
  Link(FleetMonitorService& service, grpc::CallbackServerContext* context)
      : service_(service), context_(context), start_(std::chrono::steady_clock::now()) {
    StartRead(&in_);
  }

  bool Write(std::shared_ptr<const fleet_v1::MonitorMessage> message) override {
    const fleet_v1::MonitorMessage* first = nullptr;
    {
      absl::MutexLock lock(&write_mu_);
      if (write_failed_ || ending_.has_value()) return false;
      if (message->has_body_seen()) {
        // A newer pose of a body replaces the one still waiting (the front
        // is under way): a forklift that reads slower than its neighbours
        // report gets their latest poses, not a backlog.
        for (size_t i = 1; i < queue_.size(); ++i) {
          const fleet_v1::MonitorMessage& waiting = *queue_[i].message;
          if (waiting.has_body_seen() && waiting.body_seen().forklift_id() == message->body_seen().forklift_id()) {
            queue_[i].message = std::move(message);
            return true;
          }
        }
        if (queue_.size() >= kMaxQueuedWrites) {
          service_.bodies_dropped_->Increment();
          return true;  // it does not read; its neighbours' next reports come again
        }
      }
      queue_.push_back({std::move(message), std::chrono::steady_clock::now()});
      if (writing_) return true;
      writing_ = true;
      first = queue_.front().message.get();
    }
    StartWrite(first);
    return true;
  }

  void Cancel() override { context_->TryCancel(); }

  void OnReadDone(bool ok) override {
    // It spoke (a message, or the end of its stream: a Goodbye is followed
    // by that): not silent while this waits for a worker.
    if (opened_) SetWaiting(true);
    if (ok) {
      service_.workers_.Post([this, read = std::chrono::steady_clock::now()] {
        const auto start = std::chrono::steady_clock::now();
        service_.message_wait_->Observe(std::chrono::duration<double>(start - read).count());
        Handle(start);
      });
    } else {
      service_.workers_.Post([this] { End(); });
    }
  }

  void OnWriteDone(bool ok) override {
    const fleet_v1::MonitorMessage* next = nullptr;
    grpc::WriteOptions options;
    std::optional<grpc::Status> finish;
    {
      absl::MutexLock lock(&write_mu_);
      service_.write_time_->Observe(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - queue_.front().since).count());
      queue_.pop_front();
      if (!ok) write_failed_ = true;  // the stream is broken: its read ends too
      if (!ok || ending_.has_value()) queue_.clear();
      if (!queue_.empty()) {
        next = queue_.front().message.get();
        // More waiting: gRPC may hold this one and send it with the next
        // (one system call for the lot); the last one is sent at once.
        if (queue_.size() > 1) options.set_buffer_hint();
      } else {
        writing_ = false;
        finish = ending_;
      }
    }
    if (next != nullptr) {
      StartWrite(next, options);
    } else if (finish.has_value()) {
      Finish(*std::move(finish));
    }
  }

  void OnDone() override {
    const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start_;
    service_.metrics_.RecordRpc("Connect", status_code_, elapsed.count());
    delete this;
  }

 private:
  // A message read: the Hello first, then progress and a Goodbye.
  void Handle(std::chrono::steady_clock::time_point start) {
    if (!opened_) return Open();
    if (in_.has_goodbye()) {
      goodbye_ = in_.goodbye().reason().empty() ? "no reason given" : in_.goodbye().reason();
    } else if (in_.has_progress()) {
      absl::StatusOr<fleet::ForkliftReport> report = ReportFromProto(service_.map_, in_.progress());
      absl::Status s = report.status();
      if (report.ok() && report->time.has_value()) {
        service_.report_age_->Observe(TicksToSeconds(service_.clock_.Now() - *report->time));
      }
      if (report.ok()) {
        Executor executor(service_);
        s = service_.supervisor_.Report(id_, *report, executor);
      }
      if (!s.ok()) spdlog::debug("progress rejected forklift={} error=\"{}\"", id_, std::string(s.message()));
    }
    service_.message_handling_->Observe(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    SetWaiting(false);
    StartRead(&in_);  // last: the next message may be handled at once, on another worker
  }

  void Open() {
    if (!in_.has_hello() || in_.hello().forklift_id().empty()) {
      return End(absl::InvalidArgumentError("the first message of a stream must be a Hello naming the forklift"));
    }
    absl::StatusOr<fleet::Hello> hello = HelloFromProto(service_.map_, in_.hello());
    if (!hello.ok()) return End(hello.status());
    absl::StatusOr<std::shared_ptr<SessionRegistry::Session>> session = service_.sessions_.Open(hello->forklift, this);
    if (!session.ok()) return End(session.status());
    id_ = hello->forklift;
    session_ = *std::move(session);
    opened_ = true;
    Executor executor(service_);
    if (absl::Status s = service_.supervisor_.Connect(*hello, executor); !s.ok()) return End(s);
    spdlog::info("forklift connected forklift={} node={}", id_, in_.hello().node());
    StartRead(&in_);
  }

  void SetWaiting(bool waiting) {
    absl::MutexLock lock(&service_.waiting_mu_);
    if (waiting) {
      service_.waiting_.insert(id_);
    } else {
      service_.waiting_.erase(id_);
    }
    service_.messages_waiting_->Set(static_cast<double>(service_.waiting_.size()));
  }

  // The stream ended (`status` OK: the forklift closed it or it was
  // cancelled). Its life is settled while the session is still open, so
  // that the forklift cannot come back (a new Hello) before; then the
  // session is closed, and no write reaches this link any more.
  void End(absl::Status status = absl::OkStatus()) {
    if (session_ != nullptr) {
      if (status.ok()) {
        spdlog::info("forklift disconnected forklift={}", id_);
        Executor executor(service_);
        service_.supervisor_.Disconnect(id_, goodbye_, executor);
      }
      SetWaiting(false);  // before the close: a new link of the forklift may follow
      service_.sessions_.Close(id_, session_);
      session_ = nullptr;
    } else if (status.ok() && !opened_) {
      status = absl::InvalidArgumentError("the first message of a stream must be a Hello naming the forklift");
    }
    const grpc::Status end = ToGrpcStatus(status);
    status_code_ = end.error_code();
    bool now = false;
    {
      absl::MutexLock lock(&write_mu_);
      ending_ = end;
      if (!writing_) {
        queue_.clear();
        now = true;
      }
    }
    if (now) Finish(end);  // else the write under way finishes it
  }

  FleetMonitorService& service_;
  grpc::CallbackServerContext* const context_;
  const std::chrono::steady_clock::time_point start_;
  // The handling's own: one task at a time touches these.
  fleet_v1::ForkliftMessage in_;
  bool opened_ = false;
  std::string id_;
  std::shared_ptr<SessionRegistry::Session> session_;
  std::optional<std::string> goodbye_;  // it signed off, and why
  grpc::StatusCode status_code_ = grpc::StatusCode::OK;
  // The writes.
  absl::Mutex write_mu_;
  struct Queued {
    std::shared_ptr<const fleet_v1::MonitorMessage> message;
    std::chrono::steady_clock::time_point since;
  };
  std::deque<Queued> queue_ ABSL_GUARDED_BY(write_mu_);  // front: under way
  bool writing_ ABSL_GUARDED_BY(write_mu_) = false;
  bool write_failed_ ABSL_GUARDED_BY(write_mu_) = false;
  std::optional<grpc::Status> ending_ ABSL_GUARDED_BY(write_mu_);  // finish once the write under way is done
};

grpc::ServerBidiReactor<fleet_v1::ForkliftMessage, fleet_v1::MonitorMessage>* FleetMonitorService::Connect(
    grpc::CallbackServerContext* context) {
  return new Link(*this, context);
}

grpc::Status FleetMonitorService::Dispatch(grpc::ServerContext* context, const fleet_v1::DispatchRequest* request,
                                           fleet_v1::DispatchResponse*) {
  RpcScope rpc(metrics_, "Dispatch");
  const std::string& id = request->route().forklift_id();
  if (id.empty()) return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("route.forklift_id: required")));
  absl::StatusOr<fleet::DispatchedRoute> route = RouteFromWire(map_, request->route());
  if (!route.ok()) return rpc.Done(ToGrpcStatus(route.status()));
  Executor executor(*this);
  if (absl::Status s = supervisor_.Dispatch(id, *std::move(route), request->order_id(), executor,
                                            absl::FromChrono(context->deadline()));
      !s.ok()) {
    return rpc.Done(ToGrpcStatus(s));
  }
  return rpc.Done(ToGrpcStatus(executor.route_failure()));
}

grpc::Status FleetMonitorService::ListForklifts(grpc::ServerContext*, const fleet_v1::ListForkliftsRequest* request,
                                                fleet_v1::ListForkliftsResponse* response) {
  RpcScope rpc(metrics_, "ListForklifts");
  if (!fleet_v1::ForkliftStatusView_IsValid(request->view())) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError(
        absl::StrCat("view: unknown ForkliftStatusView ", static_cast<int>(request->view())))));
  }
  const bool with_route = request->view() != fleet_v1::FORKLIFT_STATUS_VIEW_BASIC;
  for (const fleet::ForkliftView& view : supervisor_.Fleet(with_route)) {
    *response->add_forklifts() = ViewToProto(map_, view);
  }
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
  response->set_kept_since_s(TicksToSeconds(supervisor_.TrajectoriesKeptSince()));
  return rpc.Done(grpc::Status::OK);
}

bool FleetMonitorService::RerouteQueued(absl::Duration wait) {
  Executor executor(*this);
  return supervisor_.RerouteDeferred(executor, wait);
}

void FleetMonitorService::CheckSilence() {
  absl::flat_hash_set<std::string> waiting;
  {
    absl::MutexLock lock(&waiting_mu_);
    waiting = waiting_;
  }
  Executor executor(*this);
  supervisor_.Tick(executor, std::move(waiting));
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
