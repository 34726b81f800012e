// The fleet monitor over real gRPC on loopback, wired to a real routing
// service: forklift streams, dispatch, status 1 (a late forklift is replanned
// by routing and gets its new route down the stream), status 2 (a fault or
// silence raises an alert and takes the forklift out), fleet events, metrics.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <atomic>
#include <memory>
#include <thread>
#include <vector>
#include <initializer_list>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "services/common/client.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/fleet_monitor/fleet_monitor_service.h"
#include "services/routing/routing_service.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/forklift_link.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/process.h"
#include "tests/testing/routing_calls.h"
#include "tests/testing/wait.h"

namespace forklane::services::fleet_monitor {
namespace {

using ::testing::HasSubstr;
namespace routing_v1 = ::forklane::routing::v1;
namespace common_v1 = ::forklane::common::v1;

class FleetMonitorServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
    routing_metrics_ = std::make_unique<Metrics>("routing");
    routing_service_ = std::make_unique<routing::RoutingService>(*map_, map::MotionModel{}, *routing_metrics_);
    auto routing_server = ServerRunner::Start({"127.0.0.1:0", {}}, {routing_service_.get()});
    ASSERT_TRUE(routing_server.ok());
    routing_server_ = std::move(*routing_server);
    routing_server_->SetServing(true);
    routing_ = routing_v1::Routing::NewStub(
        grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials()));

    metrics_ = std::make_unique<Metrics>("fleet_monitor");
    ASSERT_TRUE(metrics_->Expose("127.0.0.1:0").ok());
    fleet::MonitorConfig config;
    config.lateness_tolerance = 5 * kTicksPerSecond;
    config.silence_timeout = 10 * kTicksPerSecond;
    std::shared_ptr<routing_v1::Routing::StubInterface> peer = routing_v1::Routing::NewStub(
        grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials()));
    service_ = std::make_unique<FleetMonitorService>(*map_, clock_, config, *metrics_, peer);
    auto server = ServerRunner::Start({"127.0.0.1:0", {"forklane.fleet.v1.FleetMonitor"}}, {service_.get()});
    ASSERT_TRUE(server.ok());
    server_ = std::move(*server);
    server_->SetServing(true);
    stub_ = fleet_v1::FleetMonitor::NewStub(grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override {
    if (service_) service_->Stop();
    if (server_) server_->Shutdown(absl::Seconds(1));
    if (routing_server_) routing_server_->Shutdown(absl::Seconds(1));
  }

  static std::unique_ptr<grpc::ClientContext> Ctx() {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    return ctx;
  }

  // A simulated forklift's end of its monitor stream (tests/testing/forklift_link.h).
  using Link = forklane::testing::ForkliftLink;
  Link Connect(const std::string& id, const std::string& node) {
    return forklane::testing::ConnectForklift(*stub_, id, node);
  }
  // Connects `id` again after the monitor ended its link, as a forklift
  // does: a Hello that comes while the monitor is still settling the old
  // link (its client already saw the cancel) is refused, "already
  // connected", and the forklift tries again. Back in service, it is idle.
  // (One Connect, on a busy machine, was refused and waited 60 s.)
  Link Reconnect(const std::string& id, const std::string& node) {
    for (int attempt = 1;; ++attempt) {
      Link link = Connect(id, node);
      const absl::Duration wait = attempt < 10 ? absl::Seconds(2) : forklane::testing::kWaitLimit;
      if (forklane::testing::WaitUntil([&] { return StateOf(id) == fleet_v1::FORKLIFT_STATE_IDLE; }, wait) ||
          attempt >= 10) {
        return link;
      }
      (void)Close(link);
    }
  }
  // Waits until the monitor lists `id` and routing knows it (the monitor
  // registers a connecting forklift with routing).
  bool WaitListed(const std::string& id) {
    return forklane::testing::WaitUntil([&] {
      fleet_v1::ListForkliftsResponse resp;
      bool listed = false;
      if (stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &resp).ok()) {
        for (const auto& f : resp.forklifts()) listed = listed || f.forklift_id() == id;
      }
      routing_v1::GetRouteRequest get;
      get.set_forklift_id(id);
      routing_v1::GetRouteResponse route;
      return listed && routing_->GetRoute(Ctx().get(), get, &route).ok();
    });
  }
  // The state the monitor lists `id` in (UNSPECIFIED when not listed).
  fleet_v1::ForkliftState StateOf(const std::string& id) {
    fleet_v1::ListForkliftsResponse list;
    EXPECT_TRUE(stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok());
    for (const auto& f : list.forklifts()) {
      if (f.forklift_id() == id) return f.state();
    }
    return fleet_v1::FORKLIFT_STATE_UNSPECIFIED;
  }
  // The next message on `link` other than a nearby body (BodySeen).
  static bool ReadSkippingBodies(Link& link, fleet_v1::MonitorMessage* m) {
    while (link.stream->Read(m)) {
      if (!m->has_body_seen()) return true;
    }
    return false;
  }
  // Waits until the monitor has the report of `id` at `time_s`.
  bool WaitReported(const std::string& id, double time_s) {
    return forklane::testing::WaitUntil([&] {
      fleet_v1::ListForkliftsResponse resp;
      if (!stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &resp).ok()) return false;
      for (const auto& f : resp.forklifts()) {
        if (f.forklift_id() == id && f.last_report_s() >= time_s) return true;
      }
      return false;
    });
  }
  // Waits until no link has a message read and not handled yet: the last
  // report's handling is over, up to the monitor's last word on it (the time
  // its link last spoke, from which its silence counts).
  bool WaitHandled() {
    return forklane::testing::WaitUntil(
        [&] { return Scrape().find("\nforklane_fleet_messages_waiting 0\n") != std::string::npos; });
  }
  routing_v1::PlanMissionResponse PlanMission(const std::string& id, std::vector<std::string> stations) {
    routing_v1::PlanMissionRequest req;
    req.set_forklift_id(id);
    req.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
    req.set_start_time_s(TicksToSeconds(clock_.Now()));  // it registered now
    for (const std::string& s : stations) req.add_stops()->set_station(s);
    routing_v1::PlanMissionResponse resp;
    EXPECT_TRUE(routing_->PlanMission(Ctx().get(), req, &resp).ok());
    return resp;
  }
  // Plans F1's mission to A-01 and back to its depot, dispatches it (for
  // `order_id`) and reads the route the monitor sends down `link`.
  void DispatchMission(Link& link, routing_v1::PlanMissionResponse* plan, fleet_v1::MonitorMessage* sent,
                       const std::string& order_id = "") {
    *plan = PlanMission("F1", {"A-01", "depot-1"});
    ASSERT_EQ(plan->outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << plan->reason();
    fleet_v1::DispatchRequest dispatch;
    *dispatch.mutable_route() = plan->route();
    dispatch.set_order_id(order_id);
    fleet_v1::DispatchResponse dispatched;
    ASSERT_TRUE(stub_->Dispatch(Ctx().get(), dispatch, &dispatched).ok());
    ASSERT_TRUE(link.stream->Read(sent));
  }
  void Progress(Link& link, double time_s, const std::string& reached, fleet_v1::Problem problem = fleet_v1::PROBLEM_NONE) {
    fleet_v1::ForkliftMessage m;
    m.mutable_progress()->set_time_s(time_s);
    m.mutable_progress()->set_reached_node(reached);
    m.mutable_progress()->set_problem(problem);
    const std::optional<map::NodeIndex> n = map_->FindNode(reached);
    if (n) {
      m.mutable_progress()->mutable_pose()->set_x(map_->node(*n).x);
      m.mutable_progress()->mutable_pose()->set_y(map_->node(*n).y);
    }
    ASSERT_TRUE(link.stream->Write(m));
  }
  std::string Scrape() { return forklane::testing::ScrapeMetrics(metrics_->port()); }
  // Ends a link whose stream may still hold messages the test did not read.
  static grpc::Status Close(Link& link) {
    link.stream->WritesDone();
    fleet_v1::MonitorMessage unread;
    while (link.stream->Read(&unread)) {
    }
    return link.stream->Finish();
  }

  testing::FakeClock clock_{1000};
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<Metrics> routing_metrics_;
  std::unique_ptr<routing::RoutingService> routing_service_;
  std::unique_ptr<ServerRunner> routing_server_;
  std::unique_ptr<routing_v1::Routing::Stub> routing_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<FleetMonitorService> service_;
  std::unique_ptr<ServerRunner> server_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> stub_;
};

TEST_F(FleetMonitorServiceTest, StreamMustStartWithHello) {
  auto ctx = Ctx();
  auto stream = stub_->Connect(ctx.get());
  fleet_v1::ForkliftMessage m;
  m.mutable_progress()->set_time_s(1);
  stream->Write(m);
  stream->WritesDone();
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(FleetMonitorServiceTest, UnknownNodeAndDuplicateConnectionAreRefused) {
  Link bad = Connect("F9", "nowhere");
  bad.stream->WritesDone();
  EXPECT_EQ(bad.stream->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
  Link first = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  Link second = Connect("F1", "D2");
  second.stream->WritesDone();
  EXPECT_EQ(second.stream->Finish().error_code(), grpc::StatusCode::ALREADY_EXISTS);
  first.stream->WritesDone();
  EXPECT_TRUE(first.stream->Finish().ok());
}

TEST_F(FleetMonitorServiceTest, DispatchedRouteGoesDownTheStream) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));  // registered with routing too
  routing_v1::PlanMissionResponse plan;
  fleet_v1::MonitorMessage got;
  ASSERT_NO_FATAL_FAILURE(DispatchMission(link, &plan, &got));
  ASSERT_TRUE(got.has_route());
  EXPECT_EQ(got.route().waypoints_size(), plan.route().waypoints_size());
  // Unknown forklift: NOT_FOUND.
  fleet_v1::DispatchRequest ghost;
  *ghost.mutable_route() = plan.route();
  ghost.mutable_route()->set_forklift_id("ghost");
  fleet_v1::DispatchResponse dispatched;
  EXPECT_EQ(stub_->Dispatch(Ctx().get(), ghost, &dispatched).error_code(), grpc::StatusCode::NOT_FOUND);
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

// The listing's views: FULL (and unspecified) with the route, BASIC without
// it; both name where the route ends. An unknown view is refused.
TEST_F(FleetMonitorServiceTest, BasicListingLeavesTheRoutesOutButSaysWhereTheyEnd) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  routing_v1::PlanMissionResponse plan;
  fleet_v1::MonitorMessage got;
  ASSERT_NO_FATAL_FAILURE(DispatchMission(link, &plan, &got));
  const std::string end = plan.route().waypoints(plan.route().waypoints_size() - 1).node();
  for (const auto view : {fleet_v1::FORKLIFT_STATUS_VIEW_UNSPECIFIED, fleet_v1::FORKLIFT_STATUS_VIEW_FULL,
                          fleet_v1::FORKLIFT_STATUS_VIEW_BASIC}) {
    fleet_v1::ListForkliftsRequest request;
    request.set_view(view);
    fleet_v1::ListForkliftsResponse list;
    ASSERT_TRUE(stub_->ListForklifts(Ctx().get(), request, &list).ok());
    ASSERT_EQ(list.forklifts_size(), 1);
    const fleet_v1::ForkliftStatus& f1 = list.forklifts(0);
    EXPECT_EQ(f1.destination_node(), end) << fleet_v1::ForkliftStatusView_Name(view);
    EXPECT_EQ(f1.route().waypoints_size(),
              view == fleet_v1::FORKLIFT_STATUS_VIEW_BASIC ? 0 : plan.route().waypoints_size())
        << fleet_v1::ForkliftStatusView_Name(view);
    EXPECT_EQ(f1.home_node(), "D1");
  }
  fleet_v1::ListForkliftsRequest bad;
  bad.set_view(static_cast<fleet_v1::ForkliftStatusView>(7));
  fleet_v1::ListForkliftsResponse none;
  const grpc::Status refused = stub_->ListForklifts(Ctx().get(), bad, &none);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), ::testing::HasSubstr("view"));
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

// Status 1: late beyond the tolerance, the forklift is replanned by routing
// and the new route comes down its stream; the event is published.
TEST_F(FleetMonitorServiceTest, LateForkliftIsReroutedThroughRouting) {
  auto watch_ctx = Ctx();
  auto watch = stub_->WatchFleet(watch_ctx.get(), fleet_v1::WatchFleetRequest());
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  routing_v1::PlanMissionResponse plan;
  fleet_v1::MonitorMessage first;
  ASSERT_NO_FATAL_FAILURE(DispatchMission(link, &plan, &first));
  // It has not reached the next node long after it should have (it names no
  // node: D1 is also where its route ends, so naming it would mean "done").
  const double due = plan.route().waypoints(1).arrive_s();
  clock_.AdvanceSeconds(due + 30);
  Progress(link, due + 30, "");
  fleet_v1::MonitorMessage rerouted;
  ASSERT_TRUE(link.stream->Read(&rerouted));
  ASSERT_TRUE(rerouted.has_route());
  ASSERT_GE(rerouted.route().waypoints_size(), 2);
  EXPECT_EQ(rerouted.route().waypoints(0).node(), "D1");
  EXPECT_GE(rerouted.route().waypoints(1).arrive_s(), due + 30);
  fleet_v1::FleetEvent event;
  ASSERT_TRUE(watch->Read(&event));
  EXPECT_EQ(event.forklift_id(), "F1");
  EXPECT_TRUE(event.has_status());
  EXPECT_THAT(event.note(), HasSubstr("late by"));
  EXPECT_THAT(event.note(), HasSubstr("sub-routes replanned"));
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_reroutes_total 1"));
  watch_ctx->TryCancel();
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

// Status 2: a fault calls the operator; the forklift is out of service in the
// monitor and in routing.
TEST_F(FleetMonitorServiceTest, FaultRaisesAnAlertAndTakesTheForkliftOut) {
  auto watch_ctx = Ctx();
  auto watch = stub_->WatchFleet(watch_ctx.get(), fleet_v1::WatchFleetRequest());
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  Progress(link, 2.0, "D1", fleet_v1::PROBLEM_FAULT);
  fleet_v1::FleetEvent event;
  ASSERT_TRUE(watch->Read(&event));
  EXPECT_THAT(event.alert(), HasSubstr("F1 out of service"));
  fleet_v1::ListForkliftsResponse list;
  ASSERT_TRUE(stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok());
  ASSERT_EQ(list.forklifts_size(), 1);
  EXPECT_EQ(list.forklifts(0).state(), fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE);
  routing_v1::GetRouteRequest get;
  get.set_forklift_id("F1");
  routing_v1::GetRouteResponse route;
  EXPECT_EQ(routing_->GetRoute(Ctx().get(), get, &route).error_code(), grpc::StatusCode::NOT_FOUND);
  const std::string metrics = Scrape();
  EXPECT_THAT(metrics, HasSubstr("forklane_fleet_alerts_total 1"));
  EXPECT_THAT(metrics, HasSubstr(R"(forklane_fleet_forklifts{state="out_of_service"} 1)"));
  fleet_v1::MonitorMessage told;  // its reservations are gone: it is told to stand
  ASSERT_TRUE(link.stream->Read(&told));
  ASSERT_TRUE(told.has_stop());
  EXPECT_THAT(told.stop().reason(), HasSubstr("out of service"));
  watch_ctx->TryCancel();
  EXPECT_TRUE(Close(link).ok());
}

// Status 1 that routing cannot serve: the only arc out of the depot is
// blocked, so no new route exists. The forklift is sound: it waits at the
// depot in service (a one-step route there), its orders go to others, and
// no operator alert is raised.
TEST_F(FleetMonitorServiceTest, ForkliftThatCannotBeReroutedWaitsInService) {
  auto watch_ctx = Ctx();
  auto watch = stub_->WatchFleet(watch_ctx.get(), fleet_v1::WatchFleetRequest());
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  routing_v1::PlanMissionResponse plan;
  fleet_v1::MonitorMessage first;
  ASSERT_NO_FATAL_FAILURE(DispatchMission(link, &plan, &first));
  fleet_v1::ForkliftMessage blocked;
  fleet_v1::Progress* p = blocked.mutable_progress();
  p->set_time_s(TicksToSeconds(clock_.Now()) + 1);
  p->set_problem(fleet_v1::PROBLEM_BLOCKED_ARC);
  p->mutable_blocked_arc()->set_from("D1");
  p->mutable_blocked_arc()->set_to(plan.route().waypoints(1).node());
  ASSERT_TRUE(link.stream->Write(blocked));
  fleet_v1::FleetEvent event;
  ASSERT_TRUE(watch->Read(&event));
  EXPECT_EQ(event.alert(), "");
  EXPECT_THAT(event.note(), HasSubstr("waits at node D1 in service"));
  EXPECT_THAT(event.note(), HasSubstr("cannot be rerouted"));
  fleet_v1::MonitorMessage told;
  ASSERT_TRUE(link.stream->Read(&told));
  ASSERT_TRUE(told.has_route()) << told.DebugString();
  ASSERT_EQ(told.route().waypoints_size(), 1);
  EXPECT_EQ(told.route().waypoints(0).node(), "D1");
  fleet_v1::ListForkliftsResponse list;
  ASSERT_TRUE(stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok());
  ASSERT_EQ(list.forklifts_size(), 1);
  EXPECT_NE(list.forklifts(0).state(), fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE);
  const std::string metrics = Scrape();
  EXPECT_THAT(metrics, HasSubstr("forklane_fleet_alerts_total 0"));
  EXPECT_THAT(metrics, HasSubstr("forklane_fleet_waits_total 1"));
  watch_ctx->TryCancel();
  EXPECT_TRUE(Close(link).ok());
}

// The listing says where each forklift is, where it came from and what it
// serves; the trajectory holds the node events the forklift reported.
TEST_F(FleetMonitorServiceTest, ListingAndTrajectoryFollowTheReports) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  routing_v1::PlanMissionResponse plan;
  fleet_v1::MonitorMessage first;
  ASSERT_NO_FATAL_FAILURE(DispatchMission(link, &plan, &first, "o-7"));
  const common_v1::Waypoint& w0 = plan.route().waypoints(0);
  const common_v1::Waypoint& w1 = plan.route().waypoints(1);
  fleet_v1::ForkliftMessage m;
  m.mutable_progress()->set_time_s(w1.arrive_s());
  m.mutable_progress()->set_reached_node(w1.node());
  m.mutable_progress()->mutable_pose()->set_x(w1.x());
  m.mutable_progress()->mutable_pose()->set_y(w1.y());
  for (auto [node, departed, t] : {std::tuple{w0.node(), true, w0.depart_s()}, {w1.node(), false, w1.arrive_s()}}) {
    fleet_v1::NodeEvent* e = m.mutable_progress()->add_node_events();
    e->set_node(node);
    e->set_departed(departed);
    e->set_time_s(t);
  }
  clock_.AdvanceSeconds(w1.arrive_s() - TicksToSeconds(clock_.Now()));
  ASSERT_TRUE(link.stream->Write(m));
  fleet_v1::GetTrajectoriesResponse trajectories;
  (void)forklane::testing::WaitUntil([&] {
    trajectories.Clear();
    return stub_->GetTrajectories(Ctx().get(), fleet_v1::GetTrajectoriesRequest(), &trajectories).ok() &&
           trajectories.trajectories_size() == 1 && trajectories.trajectories(0).visits_size() == 2;
  });
  ASSERT_EQ(trajectories.trajectories_size(), 1);
  const fleet_v1::Trajectory& t = trajectories.trajectories(0);
  EXPECT_EQ(t.forklift_id(), "F1");
  EXPECT_FALSE(t.out_of_service());
  ASSERT_EQ(t.visits_size(), 2);
  EXPECT_EQ(t.visits(0).node(), "D1");
  EXPECT_TRUE(t.visits(0).has_depart());
  EXPECT_DOUBLE_EQ(t.visits(0).depart_s(), w0.depart_s());
  EXPECT_EQ(t.visits(1).node(), w1.node());
  EXPECT_DOUBLE_EQ(t.visits(1).arrive_s(), w1.arrive_s());
  EXPECT_FALSE(t.visits(1).has_depart());
  EXPECT_EQ(trajectories.kept_since_s(), 0.0);  // this monitor keeps every visit
  fleet_v1::ListForkliftsResponse list;
  ASSERT_TRUE(stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok());
  ASSERT_EQ(list.forklifts_size(), 1);
  EXPECT_EQ(list.forklifts(0).home_node(), "D1");
  EXPECT_EQ(list.forklifts(0).last_node(), w1.node());
  EXPECT_EQ(list.forklifts(0).order_id(), "o-7");
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

TEST_F(FleetMonitorServiceTest, SilentForkliftIsTakenOutOnce) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  clock_.AdvanceSeconds(11);
  service_->CheckSilence();
  service_->CheckSilence();
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_alerts_total 1"));
  EXPECT_EQ(Close(link).error_code(), grpc::StatusCode::CANCELLED);  // the monitor ended its link
}

TEST_F(FleetMonitorServiceTest, MetricsPassPromtool) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const std::string text = Scrape();
  ASSERT_THAT(text, HasSubstr(R"(forklane_fleet_forklifts{state="idle"} 1)"));
  const forklane::testing::CommandResult lint = forklane::testing::PromtoolCheckMetrics(
      FL_PROMTOOL, text, absl::StrCat(::testing::TempDir(), "/fleet_metrics-", getpid(), ".txt"));
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  link.stream->WritesDone();
  EXPECT_TRUE(link.stream->Finish().ok());
}

// Fault injection (docs/faults.md).

fleet_v1::Fault ObstacleAt(double x, double y) {
  fleet_v1::Fault f;
  f.set_kind(fleet_v1::FAULT_KIND_OBSTACLE);
  f.mutable_position()->set_x(x);
  f.mutable_position()->set_y(y);
  return f;
}

TEST_F(FleetMonitorServiceTest, WorldFaultReachesEveryForkliftAndLaterOnesUntilCleared) {
  Link f1 = Connect("F1", "D1");
  Link f2 = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F1"));
  ASSERT_TRUE(WaitListed("F2"));
  fleet_v1::Fault injected;
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), ObstacleAt(11.0, 3.0), &injected).ok());
  EXPECT_EQ(injected.id(), "fault-1");
  EXPECT_DOUBLE_EQ(injected.radius_m(), fleet::kDefaultObstacleRadiusM);
  for (Link* link : {&f1, &f2}) {
    fleet_v1::MonitorMessage m;
    ASSERT_TRUE(link->stream->Read(&m));
    EXPECT_EQ(m.fault().id(), "fault-1");
    EXPECT_EQ(m.fault().kind(), fleet_v1::FAULT_KIND_OBSTACLE);
  }
  Link f3 = Connect("F3", "D3");  // connects later: still told
  fleet_v1::MonitorMessage late;
  ASSERT_TRUE(f3.stream->Read(&late));
  EXPECT_EQ(late.fault().id(), "fault-1");
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_faults_active 1"));

  fleet_v1::ClearFaultRequest clear;
  clear.set_id("fault-1");
  fleet_v1::Fault cleared;
  ASSERT_TRUE(stub_->ClearFault(Ctx().get(), clear, &cleared).ok());
  EXPECT_EQ(cleared.kind(), fleet_v1::FAULT_KIND_OBSTACLE);
  for (Link* link : {&f1, &f2, &f3}) {
    fleet_v1::MonitorMessage m;
    ASSERT_TRUE(link->stream->Read(&m));
    EXPECT_EQ(m.fault_cleared(), "fault-1");
  }
  fleet_v1::ListFaultsResponse list;
  ASSERT_TRUE(stub_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &list).ok());
  EXPECT_EQ(list.faults_size(), 0);
  EXPECT_EQ(stub_->ClearFault(Ctx().get(), clear, &cleared).error_code(), grpc::StatusCode::NOT_FOUND);
  for (Link* link : {&f1, &f2, &f3}) EXPECT_TRUE(Close(*link).ok());
}

TEST_F(FleetMonitorServiceTest, ForkliftFaultGoesToThatForkliftAlone) {
  Link f1 = Connect("F1", "D1");
  Link f2 = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F1"));
  ASSERT_TRUE(WaitListed("F2"));
  fleet_v1::Fault stall;
  stall.set_kind(fleet_v1::FAULT_KIND_STALL_FORKLIFT);
  stall.set_forklift_id("F1");
  stall.set_duration_s(20.0);
  fleet_v1::Fault injected;
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), stall, &injected).ok());
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), ObstacleAt(11.0, 3.0), &injected).ok());
  fleet_v1::MonitorMessage m;
  ASSERT_TRUE(f1.stream->Read(&m));
  EXPECT_EQ(m.fault().kind(), fleet_v1::FAULT_KIND_STALL_FORKLIFT);
  EXPECT_DOUBLE_EQ(m.fault().duration_s(), 20.0);
  ASSERT_TRUE(f2.stream->Read(&m));  // F2's first message is the obstacle: the stall was not its
  EXPECT_EQ(m.fault().kind(), fleet_v1::FAULT_KIND_OBSTACLE);
  // The stall ends by itself once its time is over.
  clock_.AdvanceSeconds(21);
  service_->CheckSilence();
  fleet_v1::ListFaultsResponse list;
  ASSERT_TRUE(stub_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &list).ok());
  ASSERT_EQ(list.faults_size(), 1);
  EXPECT_EQ(list.faults(0).kind(), fleet_v1::FAULT_KIND_OBSTACLE);
  // Both were silent for 21 s meanwhile: taken out, their links ended.
  for (Link* link : {&f1, &f2}) EXPECT_EQ(Close(*link).error_code(), grpc::StatusCode::CANCELLED);
}

TEST_F(FleetMonitorServiceTest, BadFaultsAreRefusedAndNothingIsKept) {
  fleet_v1::Fault injected;
  EXPECT_EQ(stub_->InjectFault(Ctx().get(), fleet_v1::Fault(), &injected).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  fleet_v1::Fault kill;
  kill.set_kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  kill.set_forklift_id("F9");
  grpc::Status s = stub_->InjectFault(Ctx().get(), kill, &injected);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(s.error_message(), HasSubstr("'F9' is not connected"));
  fleet_v1::Fault arc;
  arc.set_kind(fleet_v1::FAULT_KIND_BLOCK_ARC);
  arc.mutable_arc()->set_from("D1");
  arc.mutable_arc()->set_to("A-01");
  EXPECT_EQ(stub_->InjectFault(Ctx().get(), arc, &injected).error_code(), grpc::StatusCode::NOT_FOUND);

  Link f1 = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  kill.set_forklift_id("F1");
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), kill, &injected).ok());
  EXPECT_EQ(stub_->InjectFault(Ctx().get(), kill, &injected).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  fleet_v1::ListFaultsResponse list;
  ASSERT_TRUE(stub_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &list).ok());
  EXPECT_EQ(list.faults_size(), 1);
  EXPECT_TRUE(Close(f1).ok());
}

TEST_F(FleetMonitorServiceTest, DeadForkliftLeavesAWreckThatClosesItsArcsUntilCleared) {
  Link f1 = Connect("F1", "D1");
  Link f2 = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F1"));
  ASSERT_TRUE(WaitListed("F2"));
  Progress(f1, 2.0, "D1", fleet_v1::PROBLEM_FAULT);  // dies at its depot, D1
  fleet_v1::MonitorMessage m;
  ASSERT_TRUE(f2.stream->Read(&m));
  ASSERT_EQ(m.fault().kind(), fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  EXPECT_EQ(m.fault().forklift_id(), "F1");
  const map::Node& d1 = map_->node(*map_->FindNode("D1"));
  EXPECT_DOUBLE_EQ(m.fault().position().x(), d1.x);
  EXPECT_DOUBLE_EQ(m.fault().position().y(), d1.y);
  EXPECT_DOUBLE_EQ(m.fault().radius_m(), fleet::WreckRadiusM());
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_closed_arcs 1"));  // D1's only arc, to W-06
  // Routing avoids the wreck: nobody can reach depot-1 now.
  routing_v1::PlanMissionResponse blocked = PlanMission("F2", {"depot-1"});
  EXPECT_NE(blocked.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE);

  fleet_v1::ClearFaultRequest clear;
  clear.set_id(m.fault().id());
  fleet_v1::Fault cleared;
  ASSERT_TRUE(stub_->ClearFault(Ctx().get(), clear, &cleared).ok());
  ASSERT_TRUE(f2.stream->Read(&m));
  EXPECT_EQ(m.fault_cleared(), cleared.id());
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_closed_arcs 0"));
  EXPECT_EQ(PlanMission("F2", {"depot-1"}).outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE);
  // F1 still speaks: with its wreck towed, its link is ended so that it comes
  // back through a new Hello.
  EXPECT_EQ(Close(f1).error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(Close(f2).ok());
  Link again = Reconnect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  EXPECT_EQ(StateOf("F1"), fleet_v1::FORKLIFT_STATE_IDLE);
  EXPECT_TRUE(Close(again).ok());
}

// A forklift silent past the timeout is told to stop and its link is ended;
// when it connects again it is back in service where it says it is, and the
// wreck it left is towed (its arcs reopen, the others are told).
TEST_F(FleetMonitorServiceTest, SilentForkliftIsStoppedAndComesBackWhenItConnectsAgain) {
  Link f1 = Connect("F1", "D1");
  Link f2 = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F1"));
  ASSERT_TRUE(WaitListed("F2"));
  // The clock starts at 1 s, when they registered: a report must be later
  // to be told from the registration.
  clock_.AdvanceSeconds(1);
  Progress(f1, 2.0, "D1");  // where its wreck will be
  ASSERT_TRUE(WaitReported("F1", 2.0));
  ASSERT_TRUE(WaitHandled());  // F1 last spoke at 2 s (a busy machine may still be at it)
  clock_.AdvanceSeconds(6);
  Progress(f2, 8.0, "D2");  // F2 speaks, F1 does not
  ASSERT_TRUE(WaitReported("F2", 8.0));
  ASSERT_TRUE(WaitHandled());
  clock_.AdvanceSeconds(5);
  service_->CheckSilence();  // F1 silent for 11 s
  fleet_v1::MonitorMessage m;
  // It is told to stop, and its link is ended; the end may overtake the stop
  // (the forklift stops when its link goes anyway).
  if (ReadSkippingBodies(f1, &m)) {
    EXPECT_TRUE(m.has_stop()) << m.DebugString();
  }
  EXPECT_EQ(Close(f1).error_code(), grpc::StatusCode::CANCELLED);  // its link is ended
  ASSERT_TRUE(ReadSkippingBodies(f2, &m));  // F2 is told of F1's wreck
  ASSERT_EQ(m.fault().kind(), fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  const std::string wreck = m.fault().id();
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_closed_arcs 1"));
  routing_v1::GetRouteRequest get;
  get.set_forklift_id("F1");
  routing_v1::GetRouteResponse route;
  EXPECT_EQ(routing_->GetRoute(Ctx().get(), get, &route).error_code(), grpc::StatusCode::NOT_FOUND);

  Link back = Reconnect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));  // also in routing again
  ASSERT_TRUE(ReadSkippingBodies(f2, &m));
  EXPECT_EQ(m.fault_cleared(), wreck);
  fleet_v1::ListFaultsResponse faults;
  ASSERT_TRUE(stub_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok());
  EXPECT_EQ(faults.faults_size(), 0);
  const std::string metrics = Scrape();
  EXPECT_THAT(metrics, HasSubstr("forklane_fleet_closed_arcs 0"));
  EXPECT_THAT(metrics, HasSubstr(R"(forklane_fleet_forklifts{state="idle"} 2)"));
  EXPECT_EQ(PlanMission("F1", {"A-01"}).outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE);
  for (Link* link : {&back, &f2}) EXPECT_TRUE(Close(*link).ok());
}

// A forklift whose stream ends without a Goodbye lost its link: status 2 at
// once (it stands where it is), an alert and a wreck where it was. One that
// says Goodbye first signs off: out of service too, released, but no alert
// and no wreck.
TEST_F(FleetMonitorServiceTest, LostLinkIsStatusTwoButAGoodbyeSignsOffQuietly) {
  Link f1 = Connect("F1", "D1");
  Link f2 = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F1"));
  ASSERT_TRUE(WaitListed("F2"));
  clock_.AdvanceSeconds(1);
  Progress(f1, 2.0, "D1");
  Progress(f2, 2.0, "D2");
  ASSERT_TRUE(WaitReported("F1", 2.0));
  ASSERT_TRUE(WaitReported("F2", 2.0));

  fleet_v1::ForkliftMessage bye;
  bye.mutable_goodbye()->set_reason("shift over");
  ASSERT_TRUE(f2.stream->Write(bye));
  EXPECT_TRUE(Close(f2).ok());
  EXPECT_TRUE(Close(f1).ok());  // no Goodbye
  (void)forklane::testing::WaitUntil([&] {
    return StateOf("F1") == fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE &&
           StateOf("F2") == fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE;
  });
  EXPECT_EQ(StateOf("F1"), fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE);
  EXPECT_EQ(StateOf("F2"), fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE);
  EXPECT_THAT(Scrape(), HasSubstr("forklane_fleet_alerts_total 1"));  // F1's alone
  fleet_v1::ListFaultsResponse faults;
  ASSERT_TRUE(stub_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok());
  ASSERT_EQ(faults.faults_size(), 1);  // F1's wreck, none of F2
  EXPECT_EQ(faults.faults(0).forklift_id(), "F1");
  // F2's body stays where it signed off: routing keeps D2 for it, with no
  // route, so that nobody is planned into it.
  const routing_v1::ListReservationsResponse held = forklane::testing::ReservationsOf(*routing_, "F2");
  ASSERT_EQ(held.reservations_size(), 1);
  EXPECT_EQ(held.reservations(0).node(), "D2");
  EXPECT_FALSE(held.reservations(0).has_end());
}

// A monitor that restarted does not know the forklifts that connect to it,
// but routing may still hold reservations of their earlier life: a Hello
// starts the forklift afresh there too, parked where it says it stands.
TEST_F(FleetMonitorServiceTest, HelloDropsReservationsOfAnEarlierLife) {
  routing_v1::RegisterForkliftRequest reg;
  reg.set_forklift_id("F1");
  reg.set_node("D1");
  routing_v1::RegisterForkliftResponse registered;
  ASSERT_TRUE(routing_->RegisterForklift(Ctx().get(), reg, &registered).ok());
  ASSERT_EQ(PlanMission("F1", {"A-01"}).outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE);  // before "the restart"
  routing_v1::GetRouteRequest get;
  get.set_forklift_id("F1");
  routing_v1::GetRouteResponse before;
  ASSERT_TRUE(routing_->GetRoute(Ctx().get(), get, &before).ok());
  ASSERT_GT(before.route().waypoints_size(), 1);

  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  routing_v1::GetRouteResponse after;
  ASSERT_TRUE(routing_->GetRoute(Ctx().get(), get, &after).ok());
  EXPECT_EQ(after.route().waypoints_size(), 0) << "the old route is still reserved";
  EXPECT_TRUE(Close(link).ok());
}

// Issue 13: at 200 forklifts the monitor died with SIGSEGV in Send: a session
// kept its stream after the stream's handler had returned, while the body
// relay or a broadcast still wrote to it (the session registry closes a
// session before its handler returns). Forklifts standing together report
// without pause, so that every report is relayed to the others, while more
// forklifts connect and drop their links abruptly (cancelled, no Goodbye) and
// world faults are injected and cleared (broadcasts to all): the monitor
// keeps serving, and the links that stayed still work. (A stray write to an
// ended stream is a use after free: it crashes here at times, always under
// AddressSanitizer.)
TEST_F(FleetMonitorServiceTest, LinksEndingWhileBodiesAndBroadcastsAreWrittenDoNotCrashTheMonitor) {
  constexpr int kReporters = 4;
  constexpr int kChurners = 3;
  const absl::Duration kFor = absl::Seconds(3);
  std::vector<Link> reporters;
  for (int i = 0; i < kReporters; ++i) {
    reporters.push_back(Connect(absl::StrCat("F", i + 1), absl::StrCat("D", i + 1)));
    ASSERT_TRUE(WaitListed(absl::StrCat("F", i + 1)));
  }
  std::atomic<bool> stop{false};
  std::atomic<int64_t> reports{0}, churned{0}, broadcasts{0};
  std::vector<std::thread> threads, readers;
  for (int i = 0; i < kReporters; ++i) {
    Link* link = &reporters[static_cast<size_t>(i)];
    readers.emplace_back([link] {  // its reader: bodies and faults
      fleet_v1::MonitorMessage m;
      while (link->stream->Read(&m)) {
      }
    });
    threads.emplace_back([&, link, i] {
      for (int k = 1; !stop.load(); ++k) {
        fleet_v1::ForkliftMessage m;
        m.mutable_progress()->set_time_s(k * 1e-3);
        m.mutable_progress()->mutable_pose()->set_x(1.5 + 0.01 * (k % 50));  // moving: relayed every time
        m.mutable_progress()->mutable_pose()->set_y(6.0 + i);
        m.mutable_progress()->set_speed_mps(0.5);
        if (!link->stream->Write(m)) return;
        ++reports;
      }
    });
  }
  for (int c = 0; c < kChurners; ++c) {
    threads.emplace_back([&, c] {
      for (int k = 0; !stop.load(); ++k) {
        Link link = Connect(absl::StrCat("C", c, "-", k % 4), "D6");
        for (int j = 0; j < 5; ++j) {
          fleet_v1::ForkliftMessage m;
          m.mutable_progress()->set_time_s(j * 1e-3);
          m.mutable_progress()->mutable_pose()->set_x(1.5);
          m.mutable_progress()->mutable_pose()->set_y(7.0);
          if (!link.stream->Write(m)) break;
        }
        link.ctx->TryCancel();  // gone, mid-stream
        (void)link.stream->Finish();
        ++churned;
      }
    });
  }
  threads.emplace_back([&] {
    while (!stop.load()) {
      fleet_v1::Fault obstacle;
      obstacle.set_kind(fleet_v1::FAULT_KIND_OBSTACLE);
      obstacle.mutable_position()->set_x(30);
      obstacle.mutable_position()->set_y(30);
      fleet_v1::Fault injected;
      if (!stub_->InjectFault(Ctx().get(), obstacle, &injected).ok()) continue;
      fleet_v1::ClearFaultRequest clear;
      clear.set_id(injected.id());
      fleet_v1::Fault cleared;
      (void)stub_->ClearFault(Ctx().get(), clear, &cleared);
      ++broadcasts;
    }
  });
  absl::SleepFor(kFor);  // the load runs this long; nothing waits on a condition
  stop = true;
  for (std::thread& t : threads) t.join();
  for (Link& link : reporters) link.stream->WritesDone();
  for (std::thread& t : readers) t.join();
  for (Link& link : reporters) EXPECT_TRUE(link.stream->Finish().ok());
  EXPECT_GT(reports.load(), 0);
  EXPECT_GT(churned.load(), 0);
  EXPECT_GT(broadcasts.load(), 0);
  // Still serving.
  fleet_v1::ListForkliftsResponse list;
  EXPECT_TRUE(stub_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok());
  EXPECT_GE(list.forklifts_size(), kReporters);
}

// A forklift that stops reading its stream (a hung vehicle computer, a link
// that takes data but delivers none) holds up no one: what the monitor has
// for it waits in its queue, a dispatch to it is answered at once, and the
// other forklifts are served as ever. When it reads again, every route is
// there, in order. (With a thread per stream and blocking writes, the first
// write that met its full flow-control window held the dispatch, and every
// writer behind it, until the stream ended.)
TEST_F(FleetMonitorServiceTest, ForkliftThatDoesNotReadHoldsUpNoOne) {
  grpc::ChannelArguments small_window;
  small_window.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  small_window.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 1024);
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> hung_stub = fleet_v1::FleetMonitor::NewStub(
      grpc::CreateCustomChannel(server_->target(), grpc::InsecureChannelCredentials(), small_window));
  Link hung = forklane::testing::ConnectForklift(*hung_stub, "F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const routing_v1::PlanMissionResponse plan = PlanMission("F1", {"A-08", "depot-1"});
  ASSERT_EQ(plan.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << plan.reason();
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = plan.route();
  constexpr int kRoutes = 300;  // far more than its window and the sockets' buffers
  for (int i = 0; i < kRoutes; ++i) {
    auto ctx = ::forklane::services::DeadlineContext(absl::Seconds(20));
    fleet_v1::DispatchResponse dispatched;
    const grpc::Status s = stub_->Dispatch(ctx.get(), dispatch, &dispatched);
    ASSERT_TRUE(s.ok()) << "dispatch #" << i << ": " << s.error_message();
  }
  // Another forklift meanwhile: its route comes down at once.
  Link other = Connect("F2", "D2");
  ASSERT_TRUE(WaitListed("F2"));
  const routing_v1::PlanMissionResponse plan2 = PlanMission("F2", {"B-01", "depot-2"});
  ASSERT_EQ(plan2.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << plan2.reason();
  fleet_v1::DispatchRequest dispatch2;
  *dispatch2.mutable_route() = plan2.route();
  fleet_v1::DispatchResponse dispatched2;
  {
    auto ctx = ::forklane::services::DeadlineContext(absl::Seconds(20));
    ASSERT_TRUE(stub_->Dispatch(ctx.get(), dispatch2, &dispatched2).ok());
  }
  fleet_v1::MonitorMessage m;
  ASSERT_TRUE(ReadSkippingBodies(other, &m));
  EXPECT_TRUE(m.has_route());
  // The hung one reads at last: all its routes.
  int routes = 0;
  while (routes < kRoutes && ReadSkippingBodies(hung, &m)) {
    if (m.has_route()) ++routes;
  }
  EXPECT_EQ(routes, kRoutes);
  EXPECT_TRUE(Close(other).ok());
  EXPECT_TRUE(Close(hung).ok());
}

// A routing service whose RegisterForklift of one forklift waits until the
// test lets it go (forwarding to a real routing service otherwise): a slow
// peer that holds up one of the monitor's workers.
class StallingRouting final : public routing_v1::Routing::Service {
 public:
  StallingRouting(routing_v1::Routing::StubInterface& real, std::string stalled)
      : real_(real), stalled_(std::move(stalled)) {}
  grpc::Status RegisterForklift(grpc::ServerContext*, const routing_v1::RegisterForkliftRequest* request,
                                routing_v1::RegisterForkliftResponse* response) override {
    if (request->forklift_id() == stalled_) {
      entered.Notify();
      release.WaitForNotificationWithTimeout(absl::Seconds(60));
    }
    auto ctx = ::forklane::services::DeadlineContext(absl::Seconds(20));
    return real_.RegisterForklift(ctx.get(), *request, response);
  }
  grpc::Status ReleaseForklift(grpc::ServerContext*, const routing_v1::ReleaseForkliftRequest* request,
                               routing_v1::ReleaseForkliftResponse* response) override {
    auto ctx = ::forklane::services::DeadlineContext(absl::Seconds(20));
    return real_.ReleaseForklift(ctx.get(), *request, response);
  }
  absl::Notification entered;
  absl::Notification release;

 private:
  routing_v1::Routing::StubInterface& real_;
  const std::string stalled_;
};

// A fleet monitor with one worker, whose routing service stalls the Hello of
// F2 until the test lets it go: F2's Hello holds the only worker.
struct OneWorkerMonitor {
  OneWorkerMonitor(const map::WarehouseMap& map, const fleet::Clock& clock, routing_v1::Routing::StubInterface& real)
      : stalling(real, "F2"), metrics("fleet_monitor") {
    auto routing_server = ServerRunner::Start({"127.0.0.1:0", {}}, {&stalling});
    EXPECT_TRUE(routing_server.ok());
    stalling_server = std::move(*routing_server);
    EXPECT_TRUE(metrics.Expose("127.0.0.1:0").ok());
    fleet::MonitorConfig config;
    config.silence_timeout = 10 * kTicksPerSecond;
    service = std::make_unique<FleetMonitorService>(
        map, clock, config, metrics,
        routing_v1::Routing::NewStub(grpc::CreateChannel(stalling_server->target(), grpc::InsecureChannelCredentials())),
        nullptr, /*workers=*/1);
    auto monitor_server = ServerRunner::Start({"127.0.0.1:0", {}}, {service.get()});
    EXPECT_TRUE(monitor_server.ok());
    server = std::move(*monitor_server);
    stub = fleet_v1::FleetMonitor::NewStub(grpc::CreateChannel(server->target(), grpc::InsecureChannelCredentials()));
  }
  ~OneWorkerMonitor() {
    Release();
    service->Stop();
    server->Shutdown(absl::Seconds(1));
    stalling_server->Shutdown(absl::Seconds(1));
  }
  void Release() {
    if (!stalling.release.HasBeenNotified()) stalling.release.Notify();
  }
  fleet_v1::ForkliftState StateOf(const std::string& id) {
    fleet_v1::ListForkliftsResponse list;
    auto ctx = ::forklane::services::DeadlineContext(absl::Seconds(20));
    EXPECT_TRUE(stub->ListForklifts(ctx.get(), fleet_v1::ListForkliftsRequest(), &list).ok());
    for (const auto& f : list.forklifts()) {
      if (f.forklift_id() == id) return f.state();
    }
    return fleet_v1::FORKLIFT_STATE_UNSPECIFIED;
  }
  bool MetricReads(const std::string& line) {
    return forklane::testing::WaitUntil(
        [&] { return absl::StrContains(forklane::testing::ScrapeMetrics(metrics.port()), line); });
  }
  // F1 connected and idle, then F2's Hello holding the worker.
  void HoldTheWorker(forklane::testing::ForkliftLink& f1, forklane::testing::ForkliftLink& f2) {
    f1 = forklane::testing::ConnectForklift(*stub, "F1", "D1");
    ASSERT_TRUE(forklane::testing::WaitUntil([&] { return StateOf("F1") == fleet_v1::FORKLIFT_STATE_IDLE; }));
    f2 = forklane::testing::ConnectForklift(*stub, "F2", "D2");
    ASSERT_TRUE(stalling.entered.WaitForNotificationWithTimeout(absl::Seconds(30)));
  }

  StallingRouting stalling;
  std::unique_ptr<ServerRunner> stalling_server;
  Metrics metrics;
  std::unique_ptr<FleetMonitorService> service;
  std::unique_ptr<ServerRunner> server;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> stub;
};

// Silence is the link saying nothing: a forklift whose report has arrived
// and waits for a worker (all of them busy: here the only one waits on a
// slow routing service for another forklift's Hello) is not silent, however
// long the wait. (Issue 13: at 2,000 forklifts the Hellos of the start held
// the workers for seconds.)
TEST_F(FleetMonitorServiceTest, ForkliftWhoseReportWaitsForAWorkerIsNotSilent) {
  OneWorkerMonitor monitor(*map_, clock_, *routing_);
  Link f1, f2;
  ASSERT_NO_FATAL_FAILURE(monitor.HoldTheWorker(f1, f2));
  Progress(f1, TicksToSeconds(clock_.Now()), "D1");
  ASSERT_TRUE(monitor.MetricReads("forklane_fleet_messages_waiting 1"));
  clock_.AdvanceSeconds(11);  // past the timeout since F1 was last handled
  monitor.service->CheckSilence();
  EXPECT_EQ(monitor.StateOf("F1"), fleet_v1::FORKLIFT_STATE_IDLE);
  monitor.Release();
  ASSERT_TRUE(monitor.MetricReads("forklane_fleet_messages_waiting 0"));
  EXPECT_EQ(monitor.StateOf("F1"), fleet_v1::FORKLIFT_STATE_IDLE);
  EXPECT_TRUE(monitor.MetricReads("forklane_fleet_alerts_total 0"));
}

// Nor is one that said Goodbye and closed its stream while the end of its
// link waits for a worker: it signs off, without an alert. (Issue 13: at the
// end of a 2,000-forklift run the sign-offs queued for seconds, and 242
// forklifts that had said Goodbye were taken out as silent, with alerts.)
TEST_F(FleetMonitorServiceTest, ForkliftSigningOffWhileTheWorkersAreBusyIsNotSilent) {
  OneWorkerMonitor monitor(*map_, clock_, *routing_);
  Link f1 = forklane::testing::ConnectForklift(*monitor.stub, "F1", "D1");
  ASSERT_TRUE(forklane::testing::WaitUntil([&] { return monitor.StateOf("F1") == fleet_v1::FORKLIFT_STATE_IDLE; }));
  fleet_v1::ForkliftMessage bye;
  bye.mutable_goodbye()->set_reason("shift over");
  ASSERT_TRUE(f1.stream->Write(bye));
  ASSERT_TRUE(monitor.MetricReads("forklane_fleet_message_handling_seconds_count 1"));  // the Goodbye
  Link f2 = forklane::testing::ConnectForklift(*monitor.stub, "F2", "D2");
  ASSERT_TRUE(monitor.stalling.entered.WaitForNotificationWithTimeout(absl::Seconds(30)));  // the worker is held
  f1.stream->WritesDone();  // the end of its link now waits for the worker
  ASSERT_TRUE(monitor.MetricReads("forklane_fleet_messages_waiting 1"));
  clock_.AdvanceSeconds(11);
  monitor.service->CheckSilence();
  monitor.Release();
  EXPECT_TRUE(monitor.MetricReads(R"(forklane_fleet_forklifts{state="out_of_service"} 1)"));  // signed off
  EXPECT_TRUE(monitor.MetricReads("forklane_fleet_alerts_total 0"));
  fleet_v1::MonitorMessage unread;
  while (f1.stream->Read(&unread)) {
  }
  EXPECT_TRUE(f1.stream->Finish().ok());
}

TEST(FleetMonitorBinaryTest, MissingMapIsAnError) {
  const forklane::testing::CommandResult run =
      forklane::testing::RunCommand(absl::StrCat(FL_FLEET_MONITOR_BINARY, " --listen 127.0.0.1:0"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--map is required"));
}

// The binary with `--<flag>=<bad>` for each of `bads`: exit 1 with `message`.
void ExpectFlagRefused(const std::string& flag, std::initializer_list<const char*> bads, const std::string& message) {
  for (const char* bad : bads) {
    const forklane::testing::CommandResult run = forklane::testing::RunCommand(
        absl::StrCat(FL_FLEET_MONITOR_BINARY, " --listen 127.0.0.1:0 --metrics_listen 127.0.0.1:0 --map ",
                     FL_SOURCE_DIR, "/sim/scenarios/paper-warehouse.json --", flag, "=", bad));
    EXPECT_EQ(run.exit_code, 1) << flag << "=" << bad;
    EXPECT_THAT(run.output, HasSubstr(message)) << flag << "=" << bad;
  }
}

TEST(FleetMonitorBinaryTest, NegativeTrajectoryRetentionIsAnError) {
  ExpectFlagRefused("trajectory_retention_s", {"-1", "nan", "inf"}, "--trajectory_retention_s must be a number >= 0");
}

TEST(FleetMonitorBinaryTest, FanOutParallelOutOfRangeIsAnError) {
  ExpectFlagRefused("fan_out_parallel", {"0", "17", "-3"}, "--fan_out_parallel must be between 1 and 16");
}

TEST(FleetMonitorBinaryTest, RerouteLeadOutOfRangeIsAnError) {
  ExpectFlagRefused("reroute_lead", {"-0.5", "nan", "inf", "3601"},
                    "--reroute_lead must be a number of warehouse seconds in [0, 3600]");
}

}  // namespace
}  // namespace forklane::services::fleet_monitor
