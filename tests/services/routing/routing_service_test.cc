// The routing service over a real gRPC channel on loopback: health,
// reflection, every RPC's good path and documented errors, concurrent
// planning checked by the independent conflict checker, the /metrics
// endpoint (values and promtool's lint), and the binary's graceful shutdown.
#include <cmath>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/check/conflict_checker.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/routing/routing_service.h"
#include "tests/testing/free_port.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/process.h"
#include "tests/testing/routing_calls.h"
#include "tests/testing/wait.h"
#include "tests/testing/wait_serving.h"


namespace forklane::services::routing {
namespace {

using ::testing::HasSubstr;
namespace v1 = ::forklane::routing::v1;
namespace cv1 = ::forklane::common::v1;

class RoutingServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
    metrics_ = std::make_unique<Metrics>("routing");
    ASSERT_TRUE(metrics_->Expose("127.0.0.1:0").ok());
    service_ = std::make_unique<RoutingService>(*map_, motion_, *metrics_);
    absl::StatusOr<std::unique_ptr<ServerRunner>> server =
        ServerRunner::Start({"127.0.0.1:0", {"forklane.routing.v1.Routing"}}, {service_.get()});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    server_->SetServing(true);
    channel_ = grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials());
    stub_ = v1::Routing::NewStub(channel_);
  }
  void TearDown() override {
    stub_.reset();
    channel_.reset();
    if (server_) server_->Shutdown(absl::Seconds(1));
  }

  std::unique_ptr<grpc::ClientContext> Ctx() {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(forklane::testing::kWaitLimit));
    return ctx;
  }
  grpc::Status Register(const std::string& id, const std::string& node, double t = 0) {
    v1::RegisterForkliftRequest req;
    req.set_forklift_id(id);
    req.set_node(node);
    req.set_time_s(t);
    v1::RegisterForkliftResponse resp;
    return stub_->RegisterForklift(Ctx().get(), req, &resp);
  }
  v1::PlanMissionRequest Mission(const std::string& id, std::vector<std::string> stations,
                                 v1::PlannerMode mode = v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS) {
    v1::PlanMissionRequest req;
    req.set_forklift_id(id);
    req.set_mode(mode);
    for (const std::string& s : stations) req.add_stops()->set_station(s);
    return req;
  }
  std::string Scrape() { return forklane::testing::ScrapeMetrics(metrics_->port()); }

  map::MotionModel motion_;
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<RoutingService> service_;
  std::unique_ptr<ServerRunner> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Routing::Stub> stub_;
};

TEST_F(RoutingServiceTest, HealthReportsServingForServerAndService) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  for (const std::string name : {"", "forklane.routing.v1.Routing"}) {
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(name);
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(Ctx().get(), req, &resp).ok()) << name;
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING) << name;
  }
  server_->SetServing(false);
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  ASSERT_TRUE(health->Check(Ctx().get(), req, &resp).ok());
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
}

TEST_F(RoutingServiceTest, GetMapReturnsTheWholeMap) {
  v1::GetMapResponse resp;
  ASSERT_TRUE(stub_->GetMap(Ctx().get(), v1::GetMapRequest(), &resp).ok());
  EXPECT_EQ(resp.map().name(), "paper-warehouse");
  EXPECT_EQ(resp.map().nodes_size(), map_->num_nodes());
  EXPECT_EQ(resp.map().arcs_size(), map_->num_arcs());
  EXPECT_EQ(resp.map().stations_size(), static_cast<int>(map_->stations().size()));
  for (const cv1::Station& s : resp.map().stations()) EXPECT_NE(s.kind(), cv1::STATION_KIND_UNSPECIFIED);
}

TEST_F(RoutingServiceTest, PlansAMissionFromWhereTheForkliftStands) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse resp;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01", "dock-1", "depot-1"}), &resp).ok());
  ASSERT_EQ(resp.outcome(), v1::PLAN_OUTCOME_FEASIBLE) << resp.reason();
  ASSERT_GE(resp.route().waypoints_size(), 3);
  EXPECT_EQ(resp.route().waypoints(0).node(), "D1");
  EXPECT_EQ(resp.route().leg_ends_size(), 3);
  const cv1::Waypoint& load = resp.route().waypoints(resp.route().leg_ends(0));
  EXPECT_EQ(load.action(), cv1::ACTION_LOAD);
  EXPECT_EQ(load.station(), "A-01");
  EXPECT_GE(load.depart_s() - load.arrive_s(), motion_.load_seconds);
  // The same route is served by GetRoute, and its reservations are listed.
  v1::GetRouteRequest get;
  get.set_forklift_id("F1");
  v1::GetRouteResponse route;
  ASSERT_TRUE(stub_->GetRoute(Ctx().get(), get, &route).ok());
  EXPECT_EQ(route.route().waypoints_size(), resp.route().waypoints_size());
  v1::ListReservationsRequest list;
  list.set_forklift_id("F1");
  v1::ListReservationsResponse holds;
  ASSERT_TRUE(stub_->ListReservations(Ctx().get(), list, &holds).ok());
  EXPECT_GE(holds.reservations_size(), resp.route().waypoints_size());
}

TEST_F(RoutingServiceTest, DocumentedErrors) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse plan;
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), Mission("nobody", {"A-01"}), &plan).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}, v1::PLANNER_MODE_UNSPECIFIED), &plan)
                .error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  const grpc::Status unknown_station = stub_->PlanMission(Ctx().get(), Mission("F1", {"Z-99"}), &plan);
  EXPECT_EQ(unknown_station.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(unknown_station.error_message(), HasSubstr("Z-99"));
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), Mission("F1", {}), &plan).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::PlanMissionRequest empty_stop = Mission("F1", {"A-01"});
  empty_stop.add_stops();
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), empty_stop, &plan).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::PlanMissionRequest negative = Mission("F1", {"A-01"});
  negative.set_start_time_s(-5);
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), negative, &plan).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Register("F1", "D2").error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_EQ(Register("F2", "D1").error_code(), grpc::StatusCode::ALREADY_EXISTS);  // node taken
  EXPECT_EQ(Register("F3", "nowhere").error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Register("", "D3").error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // Busy: a second mission may not start before the first one ends.
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &plan).ok());
  ASSERT_EQ(plan.outcome(), v1::PLAN_OUTCOME_FEASIBLE);
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), Mission("F1", {"B-01"}), &plan).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  v1::CloseArcRequest close;
  close.mutable_arc()->set_from("D1");
  close.mutable_arc()->set_to("D6");
  v1::CloseArcResponse closed;
  EXPECT_EQ(stub_->CloseArc(Ctx().get(), close, &closed).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::ListReservationsRequest list;
  list.set_from_s(10);
  list.set_to_s(5);
  v1::ListReservationsResponse holds;
  EXPECT_EQ(stub_->ListReservations(Ctx().get(), list, &holds).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  v1::ReleaseForkliftRequest release;
  release.set_forklift_id("ghost");
  v1::ReleaseForkliftResponse released;
  EXPECT_EQ(stub_->ReleaseForklift(Ctx().get(), release, &released).error_code(), grpc::StatusCode::NOT_FOUND);
}

// A forklift slowed to half speed, stalled half-way along its first arc:
// the new route starts at the node ahead when it can be there, at its
// speed, and routing holds the arc it stands on until then.
TEST_F(RoutingServiceTest, ReplansAStalledSlowForkliftFromTheArcItIsOn) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse plan;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01", "dock-1"}), &plan).ok());
  ASSERT_EQ(plan.outcome(), v1::PLAN_OUTCOME_FEASIBLE) << plan.reason();
  const cv1::Waypoint& w0 = plan.route().waypoints(0);
  const cv1::Waypoint& w1 = plan.route().waypoints(1);
  const double length = std::hypot(map_->node(*map_->FindNode(w1.node())).x - map_->node(*map_->FindNode(w0.node())).x,
                                    map_->node(*map_->FindNode(w1.node())).y - map_->node(*map_->FindNode(w0.node())).y);
  v1::SetSpeedFactorRequest slow;
  slow.set_forklift_id("F1");
  slow.set_speed_factor(0.5);
  v1::SetSpeedFactorResponse slowed;
  ASSERT_TRUE(stub_->SetSpeedFactor(Ctx().get(), slow, &slowed).ok());

  const double now = w0.depart_s() + 1.0;
  v1::ReplanRequest replan;
  replan.set_forklift_id("F1");
  replan.set_node(w1.node());
  replan.set_time_s(now);
  replan.set_next_stop(0);
  replan.mutable_arriving_on()->set_from(w0.node());
  replan.mutable_arriving_on()->set_to(w1.node());
  replan.set_remaining_m(length / 2);
  replan.set_ready_s(now + 10.0);
  v1::ReplanResponse replanned;
  ASSERT_TRUE(stub_->Replan(Ctx().get(), replan, &replanned).ok());
  ASSERT_EQ(replanned.outcome(), v1::PLAN_OUTCOME_FEASIBLE) << replanned.reason();
  ASSERT_GE(replanned.route().waypoints_size(), 2);
  EXPECT_EQ(replanned.route().waypoints(0).node(), w1.node());
  // Ready 10 s from now, then half the arc at half of 1 m/s.
  EXPECT_NEAR(replanned.route().waypoints(0).arrive_s(), now + 10.0 + length, 0.002);
  // Every later arc takes twice its full-speed time.
  const cv1::Waypoint& a = replanned.route().waypoints(0);
  const cv1::Waypoint& b = replanned.route().waypoints(1);
  const double ab = std::hypot(map_->node(*map_->FindNode(b.node())).x - map_->node(*map_->FindNode(a.node())).x,
                               map_->node(*map_->FindNode(b.node())).y - map_->node(*map_->FindNode(a.node())).y);
  EXPECT_NEAR(b.arrive_s() - a.depart_s(), 2 * ab, 0.002);

  v1::ListReservationsRequest list;
  list.set_forklift_id("F1");
  v1::ListReservationsResponse holds;
  ASSERT_TRUE(stub_->ListReservations(Ctx().get(), list, &holds).ok());
  bool arc_held = false;
  for (const cv1::Reservation& r : holds.reservations()) {
    if (r.kind() != cv1::RESOURCE_KIND_ARC) continue;
    const bool same = (r.arc().from() == w0.node() && r.arc().to() == w1.node()) ||
                      (r.arc().from() == w1.node() && r.arc().to() == w0.node());
    if (same && r.from_s() <= now + 1e-3 && r.to_s() >= now + 10.0 + length - 0.01) arc_held = true;
  }
  EXPECT_TRUE(arc_held) << holds.DebugString();
}

TEST_F(RoutingServiceTest, SpeedFactorAndReplanStartErrors) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse plan;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &plan).ok());
  ASSERT_EQ(plan.outcome(), v1::PLAN_OUTCOME_FEASIBLE) << plan.reason();
  v1::SetSpeedFactorRequest slow;
  slow.set_forklift_id("F1");
  slow.set_speed_factor(0.0);
  v1::SetSpeedFactorResponse slowed;
  const grpc::Status zero = stub_->SetSpeedFactor(Ctx().get(), slow, &slowed);
  EXPECT_EQ(zero.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(zero.error_message(), HasSubstr("speed factor"));
  slow.set_forklift_id("ghost");
  slow.set_speed_factor(0.5);
  EXPECT_EQ(stub_->SetSpeedFactor(Ctx().get(), slow, &slowed).error_code(), grpc::StatusCode::NOT_FOUND);

  v1::ReplanRequest replan;
  replan.set_forklift_id("F1");
  replan.set_node(plan.route().waypoints(1).node());
  replan.set_time_s(1.0);
  replan.set_next_stop(0);
  replan.mutable_arriving_on()->set_from("D1");
  replan.mutable_arriving_on()->set_to("nowhere");
  v1::ReplanResponse replanned;
  const grpc::Status unknown = stub_->Replan(Ctx().get(), replan, &replanned);
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(unknown.error_message(), HasSubstr("nowhere"));
  // An arc that does not lead to the node.
  replan.set_node("D1");
  replan.mutable_arriving_on()->set_from(plan.route().waypoints(1).node());
  replan.mutable_arriving_on()->set_to(plan.route().waypoints(2).node());
  const grpc::Status elsewhere = stub_->Replan(Ctx().get(), replan, &replanned);
  EXPECT_EQ(elsewhere.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(elsewhere.error_message(), HasSubstr("'D1'"));
  replan.clear_arriving_on();
  replan.set_ready_s(-3);
  const grpc::Status negative = stub_->Replan(Ctx().get(), replan, &replanned);
  EXPECT_EQ(negative.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(negative.error_message(), HasSubstr("ready_s"));
}

TEST_F(RoutingServiceTest, ClosedArcIsAvoidedAndReopenedArcUsedAgain) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse first;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &first).ok());
  ASSERT_EQ(first.outcome(), v1::PLAN_OUTCOME_FEASIBLE);
  ASSERT_GE(first.route().waypoints_size(), 2);
  // Close the first arc it drove, take it out, and plan again from the depot.
  v1::CloseArcRequest close;
  close.mutable_arc()->set_from(first.route().waypoints(0).node());
  close.mutable_arc()->set_to(first.route().waypoints(1).node());
  v1::CloseArcResponse closed;
  ASSERT_TRUE(stub_->CloseArc(Ctx().get(), close, &closed).ok());
  v1::ReleaseForkliftRequest release;
  release.set_forklift_id("F1");
  v1::ReleaseForkliftResponse released;
  ASSERT_TRUE(stub_->ReleaseForklift(Ctx().get(), release, &released).ok());
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse blocked;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &blocked).ok());
  // The depot has one way out: closing it makes the shelf unreachable.
  EXPECT_EQ(blocked.outcome(), v1::PLAN_OUTCOME_UNREACHABLE) << blocked.reason();
  v1::OpenArcRequest open;
  *open.mutable_arc() = close.arc();
  v1::OpenArcResponse opened;
  ASSERT_TRUE(stub_->OpenArc(Ctx().get(), open, &opened).ok());
  v1::PlanMissionResponse again;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &again).ok());
  EXPECT_EQ(again.outcome(), v1::PLAN_OUTCOME_FEASIBLE);
  EXPECT_EQ(again.route().waypoints(1).node(), first.route().waypoints(1).node());
}

TEST_F(RoutingServiceTest, AMissionNeverSentIsTakenBackAndTheForkliftParkedInOneStep) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  ASSERT_TRUE(Register("F2", "D2").ok());
  v1::PlanMissionResponse plan;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &plan).ok());
  ASSERT_EQ(plan.outcome(), v1::PLAN_OUTCOME_FEASIBLE);
  v1::ReleaseForkliftRequest back;
  back.set_forklift_id("F1");
  v1::ReleaseForkliftResponse released;
  // Bad requests change nothing: the mission is still F1's.
  back.set_park_node("Z9");
  EXPECT_EQ(stub_->ReleaseForklift(Ctx().get(), back, &released).error_code(), grpc::StatusCode::NOT_FOUND);
  back.set_park_node("D1");
  back.set_park_time_s(-1);
  const grpc::Status negative = stub_->ReleaseForklift(Ctx().get(), back, &released);
  EXPECT_EQ(negative.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(negative.error_message(), HasSubstr("park_time_s"));
  back.set_park_node("D2");  // F2 stands there
  back.set_park_time_s(1);
  const grpc::Status taken = stub_->ReleaseForklift(Ctx().get(), back, &released);
  EXPECT_EQ(taken.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_THAT(taken.error_message(), HasSubstr("'F2'"));
  v1::GetRouteRequest which;
  which.set_forklift_id("F1");
  v1::GetRouteResponse route;
  ASSERT_TRUE(stub_->GetRoute(Ctx().get(), which, &route).ok());
  EXPECT_EQ(route.route().waypoints_size(), plan.route().waypoints_size());

  // A body that cannot move aside is refused a node that another forklift
  // is planned through later.
  v1::PlanMissionResponse f2;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F2", {"A-02"}), &f2).ok());
  ASSERT_GE(f2.route().waypoints_size(), 2);
  back.set_park_node(f2.route().waypoints(1).node());
  back.set_park_time_s(0);
  back.set_park_for_good(true);
  const grpc::Status later = stub_->ReleaseForklift(Ctx().get(), back, &released);
  EXPECT_EQ(later.error_code(), grpc::StatusCode::ALREADY_EXISTS) << later.error_message();
  EXPECT_THAT(later.error_message(), HasSubstr("'F2' from"));

  back.set_park_node("D1");
  back.set_park_time_s(1);
  ASSERT_TRUE(stub_->ReleaseForklift(Ctx().get(), back, &released).ok());
  ASSERT_TRUE(stub_->GetRoute(Ctx().get(), which, &route).ok());
  EXPECT_EQ(route.route().waypoints_size(), 0);  // parked, in service
  // It holds D1 from 1 s for good, and nothing of the mission.
  const v1::ListReservationsResponse held = forklane::testing::ReservationsOf(*stub_, "F1");
  ASSERT_EQ(held.reservations_size(), 1);
  EXPECT_EQ(held.reservations(0).node(), "D1");
  EXPECT_EQ(held.reservations(0).from_s(), 1.0);
  EXPECT_FALSE(held.reservations(0).has_end());
  EXPECT_EQ(Register("F3", "D1", 50).error_code(), grpc::StatusCode::ALREADY_EXISTS);
  v1::PlanMissionRequest again = Mission("F1", {"A-01"});
  again.set_start_time_s(2);
  v1::PlanMissionResponse replanned;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), again, &replanned).ok());
  EXPECT_EQ(replanned.outcome(), v1::PLAN_OUTCOME_FEASIBLE);
  EXPECT_EQ(replanned.route().waypoints(0).node(), "D1");
}

TEST_F(RoutingServiceTest, TravelTimesAreTurnFreeShortestTimes) {
  v1::TravelTimesRequest req;
  req.add_from("D1");
  req.add_from("D2");
  req.add_to("D1");
  v1::TravelTimesResponse resp;
  ASSERT_TRUE(stub_->TravelTimes(Ctx().get(), req, &resp).ok());
  ASSERT_EQ(resp.seconds_size(), 2);
  EXPECT_EQ(resp.seconds(0), 0.0);
  EXPECT_GT(resp.seconds(1), 0.0);
  req.add_to("nowhere");
  EXPECT_EQ(stub_->TravelTimes(Ctx().get(), req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
}

// Many clients plan at once: six forklifts, one client thread each, every
// thread planning four missions back to back (load, unload, back to the
// depot, as in Fig. 3). The reservations never overlap,
// as the independent checker confirms on all the missions' routes together.
TEST_F(RoutingServiceTest, ConcurrentPlanningNeverOverlaps) {
  std::vector<std::string> loads, unloads;
  for (const map::Station& s : map_->stations()) {
    if (s.kind == map::StationKind::kLoading) loads.push_back(s.id);
    if (s.kind == map::StationKind::kUnloading) unloads.push_back(s.id);
  }
  constexpr int kForklifts = 6;
  constexpr int kMissions = 4;
  std::vector<plan::ForkliftPlan> plans(kForklifts);
  std::vector<int> feasible(kForklifts, 0);
  std::vector<std::thread> threads;
  for (int f = 0; f < kForklifts; ++f) {
    threads.emplace_back([&, f] {
      const std::string id = absl::StrCat("F", f + 1);
      if (!Register(id, absl::StrCat("D", f + 1)).ok()) return;
      plans[static_cast<size_t>(f)].id = id;
      double start = 0.0;
      for (int k = 0; k < kMissions; ++k) {
        v1::PlanMissionRequest req =
            Mission(id, {loads[static_cast<size_t>(f * 5 + k * 3) % loads.size()],
                         unloads[static_cast<size_t>(f + k) % unloads.size()], absl::StrCat("depot-", f + 1)});
        req.set_start_time_s(start);
        v1::PlanMissionResponse resp;
        if (!stub_->PlanMission(Ctx().get(), req, &resp).ok() ||
            resp.outcome() != v1::PLAN_OUTCOME_FEASIBLE) {
          return;
        }
        ++feasible[static_cast<size_t>(f)];
        std::vector<plan::Waypoint>& out = plans[static_cast<size_t>(f)].waypoints;
        for (int w = 0; w < resp.route().waypoints_size(); ++w) {
          const cv1::Waypoint& in = resp.route().waypoints(w);
          plan::Waypoint p{in.node(), in.x(), in.y(), in.arrive_s(), in.depart_s(), plan::Action::kNone, in.station()};
          if (in.action() == cv1::ACTION_LOAD) p.action = plan::Action::kLoad;
          if (in.action() == cv1::ACTION_UNLOAD) p.action = plan::Action::kUnload;
          if (w == 0 && !out.empty()) {
            out.back().depart = p.depart;  // the forklift waited there between missions
            continue;
          }
          out.push_back(p);
        }
        start = resp.route().waypoints(resp.route().waypoints_size() - 1).depart_s();
      }
    });
  }
  for (std::thread& th : threads) th.join();
  plan::Plan plan;
  for (int f = 0; f < kForklifts; ++f) {
    EXPECT_EQ(feasible[static_cast<size_t>(f)], kMissions) << "F" << f + 1;
    plan.forklifts.push_back(plans[static_cast<size_t>(f)]);
  }
  const check::CheckReport report = check::CheckPlan(*map_, motion_, plan);
  EXPECT_TRUE(report.ok()) << (report.problems.empty() ? "" : report.problems.front().message);
}

TEST_F(RoutingServiceTest, MetricsCountWhatHappenedAndPassPromtool) {
  ASSERT_TRUE(Register("F1", "D1").ok());
  v1::PlanMissionResponse resp;
  ASSERT_TRUE(stub_->PlanMission(Ctx().get(), Mission("F1", {"A-01"}), &resp).ok());
  EXPECT_EQ(stub_->PlanMission(Ctx().get(), Mission("ghost", {"A-01"}), &resp).error_code(),
            grpc::StatusCode::NOT_FOUND);
  const std::string text = Scrape();
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(text, HasSubstr(
      R"(forklane_rpc_server_handled_total{code="OK",method="PlanMission",service="routing"} 1)"));
  EXPECT_THAT(text, HasSubstr(
      R"(forklane_rpc_server_handled_total{code="NOT_FOUND",method="PlanMission",service="routing"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_routing_plans_total{outcome="feasible"} 1)"));
  EXPECT_THAT(text, HasSubstr("forklane_routing_forklifts 1"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_build_info{service="routing",version=")"));
  // promtool's lint of the exposition (naming conventions, types, help).
  const std::string scratch = absl::StrCat(::testing::TempDir(), "/routing_metrics_", getpid(), ".txt");
  const forklane::testing::CommandResult lint = forklane::testing::PromtoolCheckMetrics(FL_PROMTOOL, text, scratch);
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  unlink(scratch.c_str());
}

// The real binary: serves, then exits 0 on SIGTERM.
TEST(RoutingBinaryTest, StopsGracefullyOnSigterm) {
  const std::string map = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json";
  const std::string listen = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  std::vector<std::string> args = {FL_ROUTING_BINARY, "--map", map, "--listen", listen,
                                   "--metrics_listen", "127.0.0.1:0", "--log_level", "warn"};
  forklane::testing::ChildProcess routing(args);
  ASSERT_TRUE(routing.started());
  EXPECT_TRUE(forklane::testing::WaitServing(listen)) << "the server did not come up on " << listen;
  const int status = routing.Stop(SIGTERM);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(RoutingBinaryTest, MissingMapIsAnError) {
  const forklane::testing::CommandResult run =
      forklane::testing::RunCommand(absl::StrCat(FL_ROUTING_BINARY, " --listen 127.0.0.1:0"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--map is required"));
}

// A weight out of [1, 1000] is refused before anything starts (the metrics
// server, whose threads kept the first version alive after its error, with
// SIGTERM blocked: hence the kill after 30 s).
TEST(RoutingBinaryTest, HeuristicWeightOutOfRangeIsAnError) {
  for (const char* bad : {"0.5", "1001", "nan", "-inf"}) {
    const forklane::testing::CommandResult run = forklane::testing::RunCommand(
        absl::StrCat("timeout -s KILL 30 ", FL_ROUTING_BINARY, " --listen 127.0.0.1:0 --metrics_listen 127.0.0.1:0 --map ",
                     FL_SOURCE_DIR, "/sim/scenarios/paper-warehouse.json --heuristic_weight=", bad));
    EXPECT_EQ(run.exit_code, 1) << bad << ": " << run.output;
    EXPECT_THAT(run.output, HasSubstr("--heuristic_weight must be a number in [1, 1000]")) << bad;
  }
}

}  // namespace
}  // namespace forklane::services::routing
