#include "forklift/forklift_agent.h"

#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/str_format.h"
#include "core/common/time.h"
#include "services/common/client.h"
#include "services/common/route_proto.h"
#include "spdlog/spdlog.h"

namespace forklane::forklift {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;

}  // namespace

absl::StatusOr<std::unique_ptr<ForkliftAgent>> ForkliftAgent::Create(const map::WarehouseMap& map,
                                                                     const fleet::Clock& clock, AgentConfig config,
                                                                     services::Metrics* metrics) {
  absl::StatusOr<std::unique_ptr<ForkliftBody>> body =
      MakeBody(config.motion, map, map::MotionModel{}, config.start, config.heading_deg, config.seed, clock.Now());
  if (!body.ok()) return body.status();
  std::unique_ptr<ForkliftAgent> agent(new ForkliftAgent(map, clock, std::move(config), *std::move(body), metrics));
  if (!agent->config_.trace_path.empty()) {
    agent->trace_.reset(std::fopen(agent->config_.trace_path.c_str(), "w"));
    if (agent->trace_ == nullptr) {
      return absl::NotFoundError(absl::StrCat("--trace_file: cannot write '", agent->config_.trace_path, "'"));
    }
    std::fputs(sim::TraceCsvHeader().c_str(), agent->trace_.get());
  }
  return agent;
}

ForkliftAgent::ForkliftAgent(const map::WarehouseMap& map, const fleet::Clock& clock, AgentConfig config,
                             std::unique_ptr<ForkliftBody> body, services::Metrics* metrics)
    : map_(map), clock_(clock), config_(std::move(config)), body_(std::move(body)) {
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
  problems_ = &prometheus::BuildCounter()
                   .Name("forklane_forklift_problems_total")
                   .Help("Problems its local navigation reported (Table II), by kind.")
                   .Register(r);
  for (auto p : {fleet_v1::PROBLEM_EXCEEDED_TIME, fleet_v1::PROBLEM_BLOCKED_ARC, fleet_v1::PROBLEM_OBSTACLE,
                 fleet_v1::PROBLEM_FAULT}) {
    problems_->Add({{"problem", fleet_v1::Problem_Name(p)}});
  }
  faults_ = &prometheus::BuildCounter()
                 .Name("forklane_forklift_faults_total")
                 .Help("Faults of the simulated world received from the fleet monitor.")
                 .Register(r)
                 .Add({});
  field_ = &prometheus::BuildCounter()
                .Name("forklane_forklift_protective_field_total")
                .Help("Times its protective field began to hold its speed down for a body ahead.")
                .Register(r)
                .Add({});
  battery_ = &prometheus::BuildGauge()
                  .Name("forklane_forklift_battery")
                  .Help("Battery level, 0..1.")
                  .Register(r)
                  .Add({});
  battery_->Set(1.0);
}

void ForkliftAgent::Stop() {
  stopping_ = true;
  absl::MutexLock lock(&mu_);
  // Linked: the session says Goodbye and closes its stream within a report
  // period. Not (yet): the attempt is cancelled.
  if (context_ != nullptr && !linked_) context_->TryCancel();
}

void ForkliftAgent::Run() {
  const absl::Duration first_backoff = absl::Milliseconds(100);
  absl::Duration backoff = first_backoff;
  while (!stopping_) {
    if (Session()) backoff = first_backoff;  // it was connected: the next try is quick again
    if (stopping_) break;
    {
      absl::MutexLock lock(&mu_);
      if (death_reported_) {
        spdlog::warn("forklift={} is dead: no more reconnections", config_.id);
        return;
      }
    }
    std::this_thread::sleep_for(absl::ToChronoNanoseconds(backoff));
    backoff = std::min(backoff * 2, absl::Seconds(2));
  }
}

bool ForkliftAgent::Session() {
  // The services' keepalive, but pinging also while no call is open and with
  // no limit on pings between data frames; no retry filter, which grows a
  // long-lived stream's memory with every report (client.h).
  services::ChannelOptions options;
  options.keepalive_permit_without_calls = true;
  options.max_pings_without_data = 0;
  options.retries = false;
  auto stub = fleet_v1::FleetMonitor::NewStub(services::MakeChannel(config_.fleet_address, options));
  grpc::ClientContext context;  // no deadline: the stream lives as long as the forklift
  {
    absl::MutexLock lock(&mu_);
    if (stopping_) return false;
    context_ = &context;
  }
  auto stream = stub->Connect(&context);
  fleet_v1::ForkliftMessage hello;
  {
    absl::MutexLock lock(&mu_);
    body_->Advance(clock_.Now());
    const sim::Pose pose = body_->pose();
    hello.mutable_hello()->set_forklift_id(config_.id);
    hello.mutable_hello()->set_node(map_.node(body_->node()).id);
    hello.mutable_hello()->mutable_pose()->set_x(pose.x);
    hello.mutable_hello()->mutable_pose()->set_y(pose.y);
    hello.mutable_hello()->mutable_pose()->set_heading_deg(pose.heading_deg);
    hello.mutable_hello()->set_battery(body_->battery());
  }
  if (!stream->Write(hello)) {
    (void)stream->Finish();
    absl::MutexLock lock(&mu_);
    context_ = nullptr;
    return false;
  }
  {
    absl::MutexLock lock(&mu_);
    linked_ = true;
  }
  spdlog::info("connected forklift={} fleet={}", config_.id, config_.fleet_address);
  if (connects_ != nullptr) {
    connects_->Increment();
    connected_->Set(1);
  }
  std::atomic<bool> open{true};
  std::thread reader([&] {
    fleet_v1::MonitorMessage message;
    while (stream->Read(&message)) OnMessage(message);
    open = false;
  });
  while (open && !stopping_) {
    fleet_v1::ForkliftMessage m;
    bool last = false;
    {
      absl::MutexLock lock(&mu_);
      m = Report();
      last = death_reported_;
    }
    if (!stream->Write(m)) break;
    if (reports_ != nullptr) reports_->Increment();
    if (last) break;  // dead: the rest is silence
    std::this_thread::sleep_for(absl::ToChronoNanoseconds(config_.report_period));
  }
  if (stopping_ && open) {
    // Off duty on purpose: not a lost link.
    fleet_v1::ForkliftMessage bye;
    bye.mutable_goodbye()->set_reason("shut down");
    (void)stream->Write(bye);
  }
  stream->WritesDone();
  // The monitor ends its side once it has read all: let it, for a moment,
  // so that a Goodbye is not lost to the cancellation below.
  for (int i = 0; i < 100 && open && stopping_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (connected_ != nullptr) connected_->Set(0);
  {
    absl::MutexLock lock(&mu_);
    context_->TryCancel();
  }
  reader.join();
  const grpc::Status status = stream->Finish();
  absl::MutexLock lock(&mu_);
  context_ = nullptr;
  linked_ = false;
  spdlog::info("disconnected forklift={} code={} message=\"{}\"", config_.id, static_cast<int>(status.error_code()),
               status.error_message());
  if (!stopping_ && !death_reported_) {
    // Without its link it drives no further: the monitor may release its
    // reservations while it cannot hear, and plans it afresh when it is back.
    body_->SetRoute(routing::Route{}, clock_.Now());
    done_reported_ = true;
    spdlog::warn("forklift={} stands where it is until its link is back", config_.id);
  }
  return true;
}

void ForkliftAgent::OnMessage(const fleet_v1::MonitorMessage& message) {
  absl::MutexLock lock(&mu_);
  const Ticks now = clock_.Now();
  if (message.has_route()) {
    absl::StatusOr<routing::Route> route = services::RouteFromProto(map_, message.route());
    if (!route.ok()) {
      spdlog::warn("bad route forklift={} error=\"{}\"", config_.id, std::string(route.status().message()));
      return;
    }
    body_->SetRoute(*route, now);
    if (routes_ != nullptr) routes_->Increment();
    reported_step_ = -1;
    done_reported_ = false;
    spdlog::info("route forklift={} waypoints={}", config_.id, route->steps.size());
    if (spdlog::should_log(spdlog::level::debug)) {
      std::string steps;
      for (const routing::RouteStep& step : route->steps) {
        absl::StrAppendFormat(&steps, " %s@%.3f-%.3f", map_.node(step.node).id, TicksToSeconds(step.arrive),
                              TicksToSeconds(step.depart));
      }
      spdlog::debug("route forklift={} now={:.3f} steps:{}", config_.id, TicksToSeconds(now), steps);
    }
  } else if (message.has_stop()) {
    body_->SetRoute(routing::Route{}, now);
    done_reported_ = true;
  } else if (message.has_fault()) {
    if (faults_ != nullptr) faults_->Increment();
    const absl::Status s = body_->ApplyFault(message.fault(), config_.id, now);
    if (s.ok()) {
      // Its own faults warn; those of the world (every forklift is told of
      // each) are news.
      const bool own = message.fault().forklift_id() == config_.id;
      spdlog::log(own ? spdlog::level::warn : spdlog::level::info, "fault forklift={} fault={} kind={}", config_.id,
                  message.fault().id(), fleet_v1::FaultKind_Name(message.fault().kind()));
    } else {
      spdlog::error("fault not applied forklift={} fault={} error=\"{}\"", config_.id, message.fault().id(),
                    std::string(s.message()));
    }
  } else if (message.has_fault_cleared()) {
    body_->ClearFault(message.fault_cleared(), now);
    spdlog::info("fault cleared forklift={} fault={}", config_.id, message.fault_cleared());
  } else if (message.has_body_seen()) {
    const fleet_v1::BodySeen& seen = message.body_seen();
    if (seen.forklift_id() == config_.id || !std::isfinite(seen.pose().x()) || !std::isfinite(seen.pose().y()) ||
        !std::isfinite(seen.pose().heading_deg()) || !std::isfinite(seen.speed_mps()) ||
        !std::isfinite(seen.time_s())) {
      return;
    }
    sim::OtherBody body;
    body.id = seen.forklift_id();
    body.pose = {seen.pose().x(), seen.pose().y(), sim::DegToRad(seen.pose().heading_deg())};
    body.speed_mps = seen.speed_mps();
    body.time = SecondsToTicks(seen.time_s());
    body_->SenseBody(body, now);
  }
}

fleet_v1::ForkliftMessage ForkliftAgent::Report() {
  const Ticks now = clock_.Now();
  body_->Advance(now);
  if (trace_ != nullptr) {
    for (const sim::TraceSample& sample : body_->TakeTrace()) std::fputs(sim::TraceCsvLine(sample).c_str(), trace_.get());
    std::fflush(trace_.get());
  }
  fleet_v1::ForkliftMessage m;
  const sim::Pose pose = body_->pose();
  fleet_v1::Progress* p = m.mutable_progress();
  p->set_time_s(TicksToSeconds(now));
  p->mutable_pose()->set_x(pose.x);
  p->mutable_pose()->set_y(pose.y);
  p->mutable_pose()->set_heading_deg(pose.heading_deg);
  p->set_problem(fleet_v1::PROBLEM_NONE);
  p->set_battery(body_->battery());
  p->set_speed_factor(body_->speed_factor());
  p->set_stalled_until_s(body_->stalled_until() > now ? TicksToSeconds(body_->stalled_until()) : 0.0);
  p->set_speed_mps(body_->speed_mps());
  if (battery_ != nullptr) battery_->Set(body_->battery());
  if (field_ != nullptr) {
    const int64_t activations = body_->protective_field_activations();
    if (activations > field_counted_) {
      field_->Increment(static_cast<double>(activations - field_counted_));
      spdlog::warn("protective field forklift={} slowed it for a body ahead (x={:.2f} y={:.2f})", config_.id, pose.x,
                   pose.y);
      field_counted_ = activations;
    }
  }
  for (const sim::NodeEvent& e : body_->TakeEvents()) {
    fleet_v1::NodeEvent* out = p->add_node_events();
    out->set_node(map_.node(e.node).id);
    out->set_departed(e.departed);
    out->set_time_s(TicksToSeconds(e.time));
    if (arrivals_ != nullptr) (e.departed ? departures_ : arrivals_)->Increment();
  }
  const int step = body_->reached_step();
  if (step > reported_step_ && static_cast<size_t>(step) < body_->route().steps.size()) {
    reported_step_ = step;
    p->set_reached_node(map_.node(body_->route().steps[static_cast<size_t>(step)].node).id);
  }
  if (body_->route_done() && !done_reported_) {
    done_reported_ = true;
    p->set_route_done(true);
  }
  std::optional<BodyProblem> problem = body_->TakeProblem();
  if (body_->dead_and_still() && !death_reported_) {
    death_reported_ = true;
    problem = BodyProblem{fleet_v1::PROBLEM_FAULT};
    spdlog::error("forklift={} is dead at x={:.2f} y={:.2f}", config_.id, pose.x, pose.y);
  }
  if (problem) {
    p->set_problem(problem->problem);
    if (problem->problem == fleet_v1::PROBLEM_BLOCKED_ARC) {
      p->mutable_blocked_arc()->set_from(map_.node(problem->arc_from).id);
      p->mutable_blocked_arc()->set_to(map_.node(problem->arc_to).id);
    }
    if (problems_ != nullptr) problems_->Add({{"problem", fleet_v1::Problem_Name(problem->problem)}}).Increment();
    spdlog::warn("problem forklift={} problem={} x={:.2f} y={:.2f}", config_.id,
                 fleet_v1::Problem_Name(problem->problem), pose.x, pose.y);
  }
  return m;
}

}  // namespace forklane::forklift
