// The fleet monitor's wire <-> domain conversions (services/fleet_monitor/
// convert.h) on the paper warehouse: what is refused and with which code,
// and that what goes in comes back out unchanged.
#include "services/fleet_monitor/convert.h"

#include <limits>
#include <memory>
#include <string>

#include "core/common/time.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::services::fleet_monitor {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::google::protobuf::util::MessageDifferencer;
using ::testing::HasSubstr;

class ConvertTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
  }
  void AddWaypoint(common_v1::Route* route, const std::string& node, double arrive_s, double depart_s, int stop,
                   common_v1::Action action, const std::string& station = "") const {
    const map::Node& n = map_->node(*map_->FindNode(node));
    common_v1::Waypoint* w = route->add_waypoints();
    w->set_node(node);
    w->set_x(n.x);
    w->set_y(n.y);
    w->set_arrive_s(arrive_s);
    w->set_depart_s(depart_s);
    w->set_stop(stop);
    w->set_action(action);
    w->set_station(station);
  }
  std::unique_ptr<map::WarehouseMap> map_;
};

TEST_F(ConvertTest, UnknownNodesAreNotFoundNamingThem) {
  fleet_v1::Hello hello;
  hello.set_forklift_id("F1");
  hello.set_node("nowhere");
  EXPECT_THAT(HelloFromProto(*map_, hello).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("hello.node: node 'nowhere' is not in map")));
  fleet_v1::Progress p;
  p.set_reached_node("nowhere");
  EXPECT_THAT(ReportFromProto(*map_, p).status(), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'nowhere'")));
  p.set_reached_node("D1");
  p.set_problem(fleet_v1::PROBLEM_BLOCKED_ARC);
  p.mutable_blocked_arc()->set_from("D1");
  p.mutable_blocked_arc()->set_to("nowhere");
  EXPECT_THAT(ReportFromProto(*map_, p).status(), StatusIs(absl::StatusCode::kNotFound, HasSubstr("blocked_arc")));
  p.clear_problem();
  fleet_v1::NodeEvent* e = p.add_node_events();
  e->set_node("gone");
  EXPECT_THAT(ReportFromProto(*map_, p).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("node_events: node 'gone'")));
}

TEST_F(ConvertTest, ReportKeepsWhatWasSetAndNoTimeMeansNow) {
  fleet_v1::Progress p;
  absl::StatusOr<fleet::ForkliftReport> none = ReportFromProto(*map_, p);
  ASSERT_THAT(none.status(), IsOk());
  EXPECT_FALSE(none->time.has_value());  // time_s 0: now
  EXPECT_FALSE(none->pose.has_value());
  EXPECT_FALSE(none->battery.has_value());
  EXPECT_FALSE(none->speed_factor.has_value());
  p.set_time_s(12.3456);
  p.mutable_pose()->set_x(1.5);
  p.mutable_pose()->set_heading_deg(90);
  p.set_reached_node("W-06");
  p.set_battery(0.4);
  p.set_speed_factor(0.5);
  p.set_stalled_until_s(20);
  p.set_speed_mps(0.7);
  p.set_route_done(true);
  fleet_v1::NodeEvent* e = p.add_node_events();
  e->set_node("D1");
  e->set_departed(true);
  e->set_time_s(11.0);
  absl::StatusOr<fleet::ForkliftReport> r = ReportFromProto(*map_, p);
  ASSERT_THAT(r.status(), IsOk());
  EXPECT_EQ(r->time, SecondsToTicks(12.3456));
  ASSERT_TRUE(r->pose.has_value());
  EXPECT_DOUBLE_EQ(r->pose->heading_deg, 90);
  EXPECT_EQ(r->reached_node, map_->FindNode("W-06"));
  EXPECT_EQ(r->battery, 0.4);
  EXPECT_EQ(r->speed_factor, 0.5);
  EXPECT_EQ(r->stalled_until_s, 20.0);
  EXPECT_EQ(r->speed_mps, 0.7);
  EXPECT_TRUE(r->route_done);
  ASSERT_EQ(r->node_events.size(), 1u);
  EXPECT_TRUE(r->node_events[0].departed);
  EXPECT_EQ(r->node_events[0].time, 11 * kTicksPerSecond);
}

TEST_F(ConvertTest, RouteComesBackAsItWent) {
  common_v1::Route route;
  route.set_forklift_id("F1");
  AddWaypoint(&route, "D1", 0, 2.5, -1, common_v1::ACTION_NONE);
  AddWaypoint(&route, "W-06", 5.25, 5.25, -1, common_v1::ACTION_NONE);
  AddWaypoint(&route, "A-01", 20, 35, 0, common_v1::ACTION_LOAD, "A-01");
  AddWaypoint(&route, "W-06", 50, 50, 1, common_v1::ACTION_NONE);
  AddWaypoint(&route, "D1", 60, TicksToSeconds(kForever), 2, common_v1::ACTION_NONE);  // parked for good
  route.add_leg_ends(2);
  route.add_leg_ends(3);
  route.add_leg_ends(4);
  route.set_first_stop(0);
  route.set_turns(3);
  absl::StatusOr<fleet::DispatchedRoute> domain = RouteFromWire(*map_, route);
  ASSERT_THAT(domain.status(), IsOk());
  EXPECT_EQ(domain->LastUnloadStep(), -1);
  ASSERT_EQ(domain->served.size(), 1u);  // only the load serves something
  EXPECT_EQ(domain->served[0].step, 2u);
  EXPECT_EQ(domain->served[0].station, "A-01");
  EXPECT_EQ(domain->ServedAt(1), nullptr);
  common_v1::Route back;
  RouteToWire(*map_, *domain, "F1", &back);
  std::string diff;
  MessageDifferencer differ;
  differ.ReportDifferencesToString(&diff);
  EXPECT_TRUE(differ.Compare(route, back)) << diff;
  route.mutable_waypoints(1)->set_node("nowhere");
  EXPECT_THAT(RouteFromWire(*map_, route).status(), StatusIs(absl::StatusCode::kNotFound));
}

TEST_F(ConvertTest, FaultsComeBackAsTheyWentAndAnUnknownKindIsRefused) {
  fleet_v1::Fault f;
  EXPECT_THAT(FaultFromProto(f).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kind must be one of FAULT_KIND_BLOCK_ARC")));
  f.set_kind(static_cast<fleet_v1::FaultKind>(99));
  EXPECT_THAT(FaultFromProto(f).status(), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("got 99")));
  for (int k = fleet_v1::FAULT_KIND_BLOCK_ARC; k <= fleet_v1::FAULT_KIND_DRAIN_BATTERY; ++k) {
    fleet_v1::Fault in;
    in.set_id("fault-3");
    in.set_kind(static_cast<fleet_v1::FaultKind>(k));
    in.mutable_arc()->set_from("A-02");
    in.mutable_arc()->set_to("A-01");
    in.mutable_position()->set_x(3.5);
    in.mutable_position()->set_y(-1);
    in.set_radius_m(0.7);
    in.set_forklift_id("F2");
    in.set_duration_s(4);
    in.set_speed_factor(0.25);
    in.set_battery_level(0.2);
    in.set_drain_s(9);
    in.set_injected_s(12.5);
    absl::StatusOr<fleet::Fault> domain = FaultFromProto(in);
    ASSERT_THAT(domain.status(), IsOk());
    EXPECT_EQ(FaultKindToProto(domain->kind), in.kind());
    EXPECT_EQ(fleet::FaultKindName(domain->kind), fleet_v1::FaultKind_Name(in.kind()));
    domain->injected = SecondsToTicks(12.5);  // set by the book, not read from the caller
    std::string diff;
    MessageDifferencer differ;
    differ.ReportDifferencesToString(&diff);
    EXPECT_TRUE(differ.Compare(in, FaultToProto(*domain))) << diff;
  }
}

TEST_F(ConvertTest, ReplanRequestCarriesWhereTheForkliftReallyIs) {
  fleet::ReplanQuery q;
  q.forklift = "F1";
  q.node = *map_->FindNode("W-06");
  q.time = 12'345;
  q.next_stop = 1;
  routing_v1::ReplanRequest plain = ReplanToProto(*map_, q);
  EXPECT_EQ(plain.node(), "W-06");
  EXPECT_DOUBLE_EQ(plain.time_s(), 12.345);
  EXPECT_FALSE(plain.has_heading());
  EXPECT_FALSE(plain.has_arriving_on());
  EXPECT_FALSE(plain.has_faulty_arc());
  EXPECT_EQ(plain.ready_s(), 0.0);
  q.heading_deg = 90;
  q.arriving_on = {*map_->FindNode("D1"), *map_->FindNode("W-06")};
  q.remaining_m = 2.5;
  q.ready = 20'000;
  q.faulty_arc = map_->FindArc(*map_->FindNode("D1"), *map_->FindNode("W-06"));
  routing_v1::ReplanRequest full = ReplanToProto(*map_, q);
  EXPECT_TRUE(full.has_heading());
  EXPECT_EQ(full.heading_deg(), 90);
  EXPECT_EQ(full.arriving_on().from(), "D1");
  EXPECT_EQ(full.arriving_on().to(), "W-06");
  EXPECT_EQ(full.remaining_m(), 2.5);
  EXPECT_EQ(full.ready_s(), 20.0);
  EXPECT_TRUE(full.has_faulty_arc());
}

TEST_F(ConvertTest, AnUnspecifiedOutcomeIsNotFeasible) {
  EXPECT_EQ(OutcomeFromProto(routing_v1::PLAN_OUTCOME_FEASIBLE), routing::PlanOutcome::kFeasible);
  EXPECT_NE(OutcomeFromProto(routing_v1::PLAN_OUTCOME_UNSPECIFIED), routing::PlanOutcome::kFeasible);
  EXPECT_EQ(OutcomeFromProto(routing_v1::PLAN_OUTCOME_NO_ROUTE_IN_WINDOW), routing::PlanOutcome::kNoRouteInWindow);
}

}  // namespace
}  // namespace forklane::services::fleet_monitor
