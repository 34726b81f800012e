#include "services/forklift_sim/forklift_agent.h"

#include <thread>

#include "grpcpp/create_channel.h"
#include "services/common/route_proto.h"
#include "spdlog/spdlog.h"

namespace forklane::services::forklift_sim {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;

}  // namespace

ForkliftAgent::ForkliftAgent(const map::WarehouseMap& map, const fleet::Clock& clock, AgentConfig config,
                             Metrics* metrics)
    : map_(map), clock_(clock), config_(std::move(config)), follower_(map, config_.start, config_.heading_deg) {
  if (metrics == nullptr) return;
  prometheus::Registry& r = metrics->registry();
  connected_ = &prometheus::BuildGauge()
                    .Name("forklane_forklift_connected")
                    .Help("1 while the stream to the fleet monitor is up.")
                    .Register(r)
                    .Add({});
  connects_ = &prometheus::BuildCounter()
                   .Name("forklane_forklift_connects_total")
                   .Help("Streams opened to the fleet monitor (the first and every reconnection).")
                   .Register(r)
                   .Add({});
  routes_ = &prometheus::BuildCounter()
                 .Name("forklane_forklift_routes_received_total")
                 .Help("Routes received from the fleet monitor.")
                 .Register(r)
                 .Add({});
  reports_ = &prometheus::BuildCounter()
                  .Name("forklane_forklift_progress_reports_total")
                  .Help("Progress reports sent to the fleet monitor.")
                  .Register(r)
                  .Add({});
  auto& events = prometheus::BuildCounter()
                     .Name("forklane_forklift_node_events_total")
                     .Help("Nodes of its routes arrived at and departed from.")
                     .Register(r);
  arrivals_ = &events.Add({{"event", "arrived"}});
  departures_ = &events.Add({{"event", "departed"}});
}

void ForkliftAgent::Stop() {
  stopping_ = true;
  absl::MutexLock lock(&mu_);
  if (context_ != nullptr) context_->TryCancel();
}

void ForkliftAgent::Run() {
  absl::Duration backoff = absl::Milliseconds(100);
  while (!stopping_) {
    Session();
    if (stopping_) break;
    std::this_thread::sleep_for(absl::ToChronoNanoseconds(backoff));
    backoff = std::min(backoff * 2, absl::Seconds(2));
  }
}

void ForkliftAgent::Session() {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 10000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5000);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  auto stub = fleet_v1::FleetMonitor::NewStub(
      grpc::CreateCustomChannel(config_.fleet_address, grpc::InsecureChannelCredentials(), args));
  grpc::ClientContext context;  // no deadline: the stream lives as long as the forklift
  {
    absl::MutexLock lock(&mu_);
    if (stopping_) return;
    context_ = &context;
  }
  auto stream = stub->Connect(&context);
  fleet_v1::ForkliftMessage hello;
  {
    absl::MutexLock lock(&mu_);
    const sim::FollowState s = follower_.At(clock_.Now());
    hello.mutable_hello()->set_forklift_id(config_.id);
    const int step = s.reached_step;
    hello.mutable_hello()->set_node(step >= 0 ? map_.node(follower_.route().steps[static_cast<size_t>(step)].node).id
                                              : map_.node(config_.start).id);
    hello.mutable_hello()->mutable_pose()->set_x(s.pose.x);
    hello.mutable_hello()->mutable_pose()->set_y(s.pose.y);
    hello.mutable_hello()->mutable_pose()->set_heading_deg(s.pose.heading_deg);
    hello.mutable_hello()->set_battery(1.0);
  }
  if (!stream->Write(hello)) {
    (void)stream->Finish();
    absl::MutexLock lock(&mu_);
    context_ = nullptr;
    return;
  }
  spdlog::info("connected forklift={} fleet={}", config_.id, config_.fleet_address);
  if (connects_ != nullptr) {
    connects_->Increment();
    connected_->Set(1);
  }
  std::atomic<bool> open{true};
  std::thread reader([&] {
    fleet_v1::MonitorMessage message;
    while (stream->Read(&message)) {
      absl::MutexLock lock(&mu_);
      if (message.has_route()) {
        absl::StatusOr<routing::Route> route = RouteFromProto(map_, message.route());
        if (!route.ok()) {
          spdlog::warn("bad route forklift={} error=\"{}\"", config_.id, std::string(route.status().message()));
          continue;
        }
        follower_.SetRoute(*route, clock_.Now());
        if (routes_ != nullptr) routes_->Increment();
        reported_step_ = -1;
        done_reported_ = false;
        spdlog::info("route forklift={} waypoints={}", config_.id, route->steps.size());
      } else if (message.has_stop()) {
        follower_.SetRoute(routing::Route{}, clock_.Now());
        done_reported_ = true;
      }
    }
    open = false;
  });
  while (open && !stopping_) {
    fleet_v1::ForkliftMessage m;
    {
      absl::MutexLock lock(&mu_);
      const Ticks now = clock_.Now();
      const sim::FollowState s = follower_.At(now);
      fleet_v1::Progress* p = m.mutable_progress();
      p->set_time_s(TicksToSeconds(now));
      p->mutable_pose()->set_x(s.pose.x);
      p->mutable_pose()->set_y(s.pose.y);
      p->mutable_pose()->set_heading_deg(s.pose.heading_deg);
      p->set_problem(fleet_v1::PROBLEM_NONE);
      p->set_battery(1.0);
      for (const sim::NodeEvent& e : follower_.TakeEvents(now)) {
        fleet_v1::NodeEvent* out = p->add_node_events();
        out->set_node(map_.node(e.node).id);
        out->set_departed(e.departed);
        out->set_time_s(TicksToSeconds(e.time));
        if (arrivals_ != nullptr) (e.departed ? departures_ : arrivals_)->Increment();
      }
      if (s.reached_step > reported_step_) {
        reported_step_ = s.reached_step;
        p->set_reached_node(map_.node(follower_.route().steps[static_cast<size_t>(s.reached_step)].node).id);
      }
      if (s.done && !done_reported_) {
        done_reported_ = true;
        p->set_route_done(true);
      }
    }
    if (!stream->Write(m)) break;
    if (reports_ != nullptr) reports_->Increment();
    std::this_thread::sleep_for(absl::ToChronoNanoseconds(config_.report_period));
  }
  stream->WritesDone();
  if (connected_ != nullptr) connected_->Set(0);
  {
    absl::MutexLock lock(&mu_);
    context_->TryCancel();
  }
  reader.join();
  (void)stream->Finish();
  absl::MutexLock lock(&mu_);
  context_ = nullptr;
  spdlog::info("disconnected forklift={}", config_.id);
}

}  // namespace forklane::services::forklift_sim
