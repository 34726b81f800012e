// The physical forklift (sim/vehicle/vehicle.h) on the paper's warehouse
// (sim/scenarios/paper-warehouse.json) with routes planned by the routing
// library: timing against the plan, localization, physical limits, detours,
// blocked arcs, the faults, a new route mid-arc and determinism. Tests that
// measure print the figures quoted in docs/vehicle.md on lines starting with
// "[vehicle]".
#include "sim/vehicle/vehicle.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/map/dimensions.h"
#include "core/map/map_json.h"
#include "core/routing/fleet_planner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "sim/navigation/astar.h"
#include "tests/testing/status_matchers.h"

namespace forklane::sim {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

constexpr Ticks kSlice = 100;  // the tests advance the forklift in 100 ms slices

// Everything a run produced.
struct Recording {
  std::vector<NodeEvent> events;
  std::vector<ProblemReport> problems;
  std::vector<TraceSample> trace;
  double max_estimate_error_m = 0.0;
};

// Advances `vehicle` to `until` in slices, collecting into `run`.
void RunUntil(Vehicle& vehicle, Ticks until, Recording& run) {
  for (Ticks t = vehicle.now() + kSlice; t <= until; t += kSlice) {
    vehicle.AdvanceTo(t);
    const Pose2D e = vehicle.estimate();
    const Pose2D truth = vehicle.true_pose();
    run.max_estimate_error_m =
        std::max(run.max_estimate_error_m, std::hypot(e.x - truth.x, e.y - truth.y));
    for (const NodeEvent& event : vehicle.TakeEvents()) run.events.push_back(event);
    while (std::optional<ProblemReport> p = vehicle.TakeProblem()) run.problems.push_back(*p);
    for (const TraceSample& s : vehicle.TakeTrace()) run.trace.push_back(s);
  }
}

std::vector<NavProblem> ProblemsOf(const Recording& run) {
  std::vector<NavProblem> out;
  for (const ProblemReport& p : run.problems) out.push_back(p.problem);
  return out;
}

double DistanceTo(const Pose2D& pose, const map::Node& node) {
  return std::hypot(pose.x - node.x, pose.y - node.y);
}

class VehicleTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<map::WarehouseMap> loaded =
        map::LoadMapFile(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_THAT(loaded, IsOk());
    map_ = new map::WarehouseMap(*std::move(loaded));
  }
  static void TearDownTestSuite() {
    delete map_;
    map_ = nullptr;
  }

  static const map::WarehouseMap& Map() { return *map_; }
  static map::NodeIndex N(absl::string_view id) {
    const std::optional<map::NodeIndex> n = map_->FindNode(id);
    EXPECT_TRUE(n.has_value()) << id;
    return n.value_or(map::NodeIndex(0));
  }
  static const map::Node& NodeAt(absl::string_view id) { return map_->node(N(id)); }

  // The stop of station `id` (20 s to load or unload, its heading).
  static routing::Stop StationStop(absl::string_view id, plan::Action action) {
    const map::Station* station = map_->FindStation(id);
    EXPECT_NE(station, nullptr) << id;
    routing::Stop stop;
    stop.node = station->node;
    stop.action = action;
    stop.station = std::string(id);
    stop.service = action == plan::Action::kNone ? 0 : 20 * kTicksPerSecond;
    stop.heading_deg = station->heading_deg;
    return stop;
  }
  static routing::Stop NodeStop(absl::string_view id) {
    routing::Stop stop;
    stop.node = N(id);
    return stop;
  }

  // A route planned by the routing library for a forklift alone in the
  // warehouse, standing at `start` facing `heading_deg` at `t`.
  static routing::Route Plan(absl::string_view start, double heading_deg,
                             std::vector<routing::Stop> stops, Ticks t = 0) {
    routing::FleetPlanner fleet(*map_, motion_);
    absl::StatusOr<routing::OwnerId> f = fleet.AddForklift("F1", N(start), t, heading_deg);
    EXPECT_THAT(f, IsOk());
    absl::StatusOr<routing::PlanResult> planned =
        fleet.PlanMission(*f, std::move(stops), t, routing::PlannerMode::kTimeWindowsManeuvers);
    EXPECT_THAT(planned, IsOk());
    EXPECT_EQ(planned->outcome, routing::PlanOutcome::kFeasible) << planned->reason;
    return planned->route;
  }

  static Vehicle MakeVehicle(absl::string_view start, double heading_deg,
                             const VehicleConfig& config = {}, Ticks t = 0) {
    absl::StatusOr<Vehicle> vehicle =
        Vehicle::Create(*map_, motion_, config, N(start), heading_deg, t);
    EXPECT_THAT(vehicle, IsOk());
    return *std::move(vehicle);
  }

  // Aisle 2 from B-01 (9, 9) east to B-03 (17, 9): two 4 m arcs, straight
  // through B-02; and on to M-09 (25, 9), 16 m.
  static routing::Route AlongAisleTwo(absl::string_view to) {
    return Plan("B-01", 0.0, {NodeStop(to)});
  }

  static map::WarehouseMap* map_;
  static const map::MotionModel motion_;  // the paper's: 1 m/s, 5 deg/s, 20 s service
};

map::WarehouseMap* VehicleTest::map_ = nullptr;
const map::MotionModel VehicleTest::motion_ = {};

// F1's mission of sim/scenarios/paper-orders.json, alone in the warehouse:
// from depot D1 load at D-05, unload at dock-2, load at A-02, unload at
// dock-1, back to depot-1. Station turns, 90- and 180-degree turns, the
// slow dock spurs, 5 sub-routes; driven once for the tests below.
class PaperMissionTest : public VehicleTest {
 protected:
  static void SetUpTestSuite() {
    VehicleTest::SetUpTestSuite();
    route_ = new routing::Route(Plan(
        "D1", 0.0,
        {StationStop("D-05", plan::Action::kLoad), StationStop("dock-2", plan::Action::kUnload),
         StationStop("A-02", plan::Action::kLoad), StationStop("dock-1", plan::Action::kUnload),
         StationStop("depot-1", plan::Action::kNone)}));
    Vehicle vehicle = MakeVehicle("D1", 0.0);
    vehicle.SetRoute(*route_, 0);
    run_ = new Recording;
    run_->trace = vehicle.TakeTrace();
    RunUntil(vehicle, route_->end_time() + 2 * kTicksPerSecond, *run_);
    done_ = vehicle.route_done();
    final_pose_ = vehicle.true_pose();
    battery_ = vehicle.battery();
  }
  static void TearDownTestSuite() {
    delete route_;
    delete run_;
    VehicleTest::TearDownTestSuite();
  }

  static routing::Route* route_;
  static Recording* run_;
  static bool done_;
  static Pose2D final_pose_;
  static double battery_;
};

routing::Route* PaperMissionTest::route_ = nullptr;
Recording* PaperMissionTest::run_ = nullptr;
bool PaperMissionTest::done_ = false;
Pose2D PaperMissionTest::final_pose_;
double PaperMissionTest::battery_ = 0.0;

TEST_F(PaperMissionTest, ReachesEveryNodeInOrderWithinHalfASecondOfThePlan) {
  const std::vector<routing::RouteStep>& steps = route_->steps;
  ASSERT_GT(route_->turns, 5);
  // Arrival at every step, departure from every step but the last.
  ASSERT_EQ(run_->events.size(), 2 * steps.size() - 1);
  Ticks earliest = kForever;
  Ticks latest = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    const NodeEvent& arrival = run_->events[2 * k];
    const std::string where = absl::StrCat("step ", k, " '", Map().node(steps[k].node).id, "'");
    EXPECT_EQ(arrival.node, steps[k].node) << where;
    EXPECT_FALSE(arrival.departed) << where;
    EXPECT_GE(arrival.time, steps[k].arrive) << where;
    EXPECT_LE(arrival.time, steps[k].arrive + 500) << where;
    if (k > 0) earliest = std::min(earliest, arrival.time - steps[k].arrive);  // 0 is set
    latest = std::max(latest, arrival.time - steps[k].arrive);
    if (k + 1 == steps.size()) break;
    const NodeEvent& departure = run_->events[2 * k + 1];
    EXPECT_EQ(departure.node, steps[k].node) << where;
    EXPECT_TRUE(departure.departed) << where;
    EXPECT_GE(departure.time, steps[k].depart) << where;
    EXPECT_GE(departure.time, arrival.time) << where;
    EXPECT_LT(departure.time, run_->events[2 * k + 2].time) << where;
  }
  std::printf(
      "[vehicle] paper mission: %zu steps, %d turns, %.1f s; arrivals (after step 0) +%.3f to "
      "+%.3f s\n",
      steps.size(), route_->turns, TicksToSeconds(route_->end_time()), TicksToSeconds(earliest),
      TicksToSeconds(latest));
}

TEST_F(PaperMissionTest, EndsDoneAtTheLastNode) {
  EXPECT_TRUE(done_);
  const map::Node& last = Map().node(route_->steps.back().node);
  EXPECT_LE(DistanceTo(final_pose_, last), 0.15) << last.id;
}

TEST_F(PaperMissionTest, FacesTheStationWhileServing) {
  const std::vector<routing::RouteStep>& steps = route_->steps;
  // Seconds the plan gives a turn between two headings (degrees).
  const auto turn_ticks = [](double from, double to) {
    return DurationToTicksCeil(map::HeadingDeltaDeg(from, to) / motion_.turn_rate_dps);
  };
  int served = 0;
  for (size_t k = 1; k + 1 < steps.size(); ++k) {
    if (steps[k].stop < 0) continue;
    const map::Station* station = nullptr;
    for (const map::Station& s : Map().stations()) {
      if (s.node == steps[k].node) station = &s;
    }
    ASSERT_NE(station, nullptr);
    if (!station->heading_deg) continue;
    // The stay: turn to the station, serve, turn out to the next arc.
    const map::Node& here = Map().node(steps[k].node);
    const Ticks served_from =
        steps[k].arrive +
        turn_ticks(map::HeadingDeg(Map().node(steps[k - 1].node), here), *station->heading_deg);
    const Ticks served_until =
        steps[k].depart -
        turn_ticks(*station->heading_deg, map::HeadingDeg(here, Map().node(steps[k + 1].node)));
    ASSERT_LT(served_from, served_until) << station->id;
    const Pose2D pose = PoseAt(run_->trace, (served_from + served_until) / 2);
    EXPECT_LE(std::abs(WrapAngle(pose.theta - DegToRad(*station->heading_deg))), DegToRad(1.0))
        << station->id;
    ++served;
  }
  EXPECT_EQ(served, 4);
}

TEST_F(PaperMissionTest, ReportsNoProblem) { EXPECT_THAT(ProblemsOf(*run_), ::testing::IsEmpty()); }

TEST_F(PaperMissionTest, EstimateStaysWithinEightCentimetresOfTheTruth) {
  EXPECT_LT(run_->max_estimate_error_m, 0.08);
  std::printf("[vehicle] paper mission: max estimate error %.3f m\n", run_->max_estimate_error_m);
}

TEST_F(PaperMissionTest, NeverExceedsThePhysicalLimits) {
  const ForkliftLimits limits = VehicleConfig{}.limits;
  const std::vector<TraceSample>& trace = run_->trace;
  double top_speed = 0.0;
  double top_turn_rate = 0.0;
  double top_accel = 0.0;
  double previous_speed = 0.0;
  for (size_t i = 1; i < trace.size(); ++i) {
    const double dt = TicksToSeconds(trace[i].time - trace[i - 1].time);
    const Pose2D& a = trace[i - 1].pose;
    const Pose2D& b = trace[i].pose;
    const double speed = std::hypot(b.x - a.x, b.y - a.y) / dt;  // mean over the step
    top_speed = std::max(top_speed, speed);
    top_turn_rate = std::max(top_turn_rate, std::abs(WrapAngle(b.theta - a.theta)) / dt);
    // Mean speeds over consecutive steps differ by at most accel * dt.
    if (i > 1) top_accel = std::max(top_accel, std::abs(speed - previous_speed) / dt);
    previous_speed = speed;
  }
  EXPECT_LE(top_speed, limits.max_speed_mps + 1e-9);
  EXPECT_LE(top_turn_rate, limits.max_turn_rate_rps + 1e-9);
  EXPECT_LE(top_accel, limits.max_accel_mps2 * 1.01);
  std::printf(
      "[vehicle] paper mission: top speed %.3f m/s, turn rate %.2f deg/s, accel %.3f m/s^2\n",
      top_speed, RadToDeg(top_turn_rate), top_accel);
}

TEST_F(PaperMissionTest, DrainsTheBatteryByTheDistanceDriven) {
  double metres = 0.0;
  for (size_t i = 1; i < run_->trace.size(); ++i) {
    const Pose2D& a = run_->trace[i - 1].pose;
    const Pose2D& b = run_->trace[i].pose;
    metres += std::hypot(b.x - a.x, b.y - a.y);
  }
  EXPECT_NEAR(battery_, 1.0 - VehicleConfig{}.battery_per_metre * metres, 1e-6);
}

// --- Obstacles and blocked arcs ----------------------------------------

TEST_F(VehicleTest, DetoursAroundAnObstacleWithRoomAndNeverTouchesIt) {
  // A pallet against the north rack of aisle 2 between B-01 and B-02, 0.6 m
  // into the 2.4 m lane: the body (1.2 m wide) must swerve south to pass.
  const BoxObstacle pallet{{10.7, 9.6}, {11.5, 10.4}};
  const routing::Route route = AlongAisleTwo("B-03");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  ASSERT_THAT(vehicle.AddObstacle("pallet", pallet), IsOk());
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, route.end_time() + 5 * kTicksPerSecond, run);

  EXPECT_TRUE(vehicle.route_done());
  ASSERT_FALSE(run.events.empty());
  EXPECT_EQ(run.events.back().node, N("B-03"));
  for (NavProblem p : ProblemsOf(run)) EXPECT_EQ(p, NavProblem::kObstacle);
  const Pose2D box{(pallet.min.x + pallet.max.x) / 2, (pallet.min.y + pallet.max.y) / 2, 0.0};
  const Footprint box_size{pallet.max.x - pallet.min.x, pallet.max.y - pallet.min.y};
  double clearance = 1e9;
  double south = 0.0;  // how far south of the lane's centre line it swerved
  for (const TraceSample& s : run.trace) {
    clearance = std::min(clearance, FootprintDistance(s.pose, Footprint{}, box, box_size));
    south = std::max(south, 9.0 - s.pose.y);
  }
  EXPECT_GT(clearance, 0.0);
  EXPECT_GT(south, 0.1);
  std::printf("[vehicle] detour: swerved %.3f m, clearance to the pallet %.3f m\n", south,
              clearance);
}

TEST_F(VehicleTest, ReportsABlockedNextArcFromTheNodeAndDoesNotMove) {
  const routing::Route route = AlongAisleTwo("B-03");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  const std::optional<map::ArcIndex> arc = Map().FindArc(N("B-01"), N("B-02"));
  ASSERT_TRUE(arc.has_value());
  ASSERT_THAT(vehicle.AddObstacle("fallen pallet", ArcBlockage(Map(), *arc)), IsOk());
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 20 * kTicksPerSecond, run);

  ASSERT_EQ(run.problems.size(), 1u);
  const ProblemReport& p = run.problems[0];
  EXPECT_EQ(p.problem, NavProblem::kBlockedArc);
  EXPECT_EQ(p.arc_from, N("B-01"));
  EXPECT_EQ(p.arc_to, N("B-02"));
  EXPECT_LE(Distance(p.position, {9.0, 9.0}), 0.05);
  for (const TraceSample& s : run.trace) EXPECT_LE(DistanceTo(s.pose, NodeAt("B-01")), 0.01);
  for (const NodeEvent& e : run.events) EXPECT_FALSE(e.departed);
}

TEST_F(VehicleTest, StopsBeforeABlockedArcAheadAndReportsItFromTheNode) {
  // B-02 is a pass-through node, but the arc after it is blocked.
  const routing::Route route = AlongAisleTwo("B-04");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  const std::optional<map::ArcIndex> arc = Map().FindArc(N("B-02"), N("B-03"));
  ASSERT_TRUE(arc.has_value());
  ASSERT_THAT(vehicle.AddObstacle("fallen pallet", ArcBlockage(Map(), *arc)), IsOk());
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 20 * kTicksPerSecond, run);

  ASSERT_EQ(run.problems.size(), 1u);
  EXPECT_EQ(run.problems[0].problem, NavProblem::kBlockedArc);
  EXPECT_EQ(run.problems[0].arc_from, N("B-02"));
  EXPECT_EQ(run.problems[0].arc_to, N("B-03"));
  ASSERT_FALSE(run.events.empty());
  EXPECT_EQ(run.events.back(), (NodeEvent{N("B-02"), false, run.events.back().time}));
  EXPECT_EQ(vehicle.reached_step(), 1);
  EXPECT_LE(DistanceTo(vehicle.true_pose(), NodeAt("B-02")), 0.15);
  EXPECT_LT(std::abs(vehicle.speed()), 1e-3);
}

TEST_F(VehicleTest, ArcBlockageLeavesNoWayThroughTheCorridorButFreesBothNodes) {
  absl::StatusOr<OccupancyGrid> grid = OccupancyGrid::Build(Map(), DefaultVehicleGrid());
  ASSERT_THAT(grid, IsOk());
  const Point from{NodeAt("M-09").x, NodeAt("M-09").y};
  const Point to{NodeAt("M-12").x, NodeAt("M-12").y};  // a cross-aisle arc, along y
  ASSERT_THAT(grid->AddObstacle("b", ArcBlockage(Map(), *Map().FindArc(N("M-09"), N("M-12")))),
              IsOk());
  SearchOptions options;
  options.corridor = grid->CorridorBetween(from, to);
  EXPECT_EQ(FindPath(*grid, from, to, options).status, PathStatus::kNoPath);
  EXPECT_FALSE(grid->Blocked(grid->WorldToCell(from)));
  EXPECT_FALSE(grid->Blocked(grid->WorldToCell(to)));
}

TEST_F(VehicleTest, ObstacleIdsFollowTheGridsRules) {
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  ASSERT_THAT(vehicle.AddObstacle("crate", CircleObstacle{{11.0, 9.0}, 0.3}), IsOk());
  EXPECT_THAT(vehicle.AddObstacle("crate", CircleObstacle{{12.0, 9.0}, 0.3}),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("'crate'")));
  EXPECT_THAT(vehicle.RemoveObstacle("box"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'box'")));
}

// --- Faults ----------------------------------------------------------------

TEST_F(VehicleTest, AStallMidArcReportsExceededTimeAndItResumesAfter) {
  const routing::Route route = AlongAisleTwo("M-09");  // 16 m straight, 16 s
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 6 * kTicksPerSecond, run);
  vehicle.Stall(26 * kTicksPerSecond);
  RunUntil(vehicle, 26 * kTicksPerSecond, run);
  const Pose2D stalled_at = vehicle.true_pose();
  EXPECT_LT(std::abs(vehicle.speed()), 1e-9);
  ASSERT_EQ(run.problems.size(), 1u);
  EXPECT_EQ(run.problems[0].problem, NavProblem::kExceededTime);
  EXPECT_GE(run.problems[0].time, 6 * kTicksPerSecond);
  EXPECT_EQ(run.problems[0].arc_to, N("B-03"));
  RunUntil(vehicle, 60 * kTicksPerSecond, run);
  EXPECT_GT(DistanceTo(stalled_at, NodeAt("M-09")), 5.0);
  EXPECT_TRUE(vehicle.route_done());
  EXPECT_LE(DistanceTo(vehicle.true_pose(), NodeAt("M-09")), 0.15);
  std::printf(
      "[vehicle] 20 s stall from 6 s: kExceededTime at %.1f s, at M-09 %.1f s (plan %.1f s)\n",
      TicksToSeconds(run.problems[0].time), TicksToSeconds(run.events.back().time),
      TicksToSeconds(route.steps.back().arrive));
}

// The protective field (sim/vehicle/protective_field.h). A forklift stands
// stalled in aisle 2 at (15, 9), facing east, while this one drives the aisle
// from B-01 (9, 9) to M-09 (25, 9) behind it: it stops short of it, never
// touching it, is late and says so; once the other has gone it drives on.
TEST_F(VehicleTest, ProtectiveFieldStopsItShortOfABodyAheadUntilItHasGone) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  const Pose2D other{15.0, 9.0, 0.0};
  Recording run;
  double closest = std::numeric_limits<double>::infinity();
  for (Ticks t = 0; t < 20 * kTicksPerSecond; t += kSlice) {
    vehicle.SenseBody({"F2", other, 0.0, t, Footprint{}});  // as the monitor relays it, at every report
    RunUntil(vehicle, t + kSlice, run);
    closest = std::min(closest, FootprintDistance(vehicle.true_pose(), Footprint{}, other, Footprint{}));
  }
  EXPECT_TRUE(vehicle.protective_field_active());
  EXPECT_EQ(vehicle.protective_field_activations(), 1);
  EXPECT_LT(std::abs(vehicle.speed()), 1e-6);
  EXPECT_GT(closest, 0.3);  // the 0.5 m clearance, less the estimate's error
  EXPECT_LT(closest, 1.0);  // and no farther than it needs
  EXPECT_THAT(ProblemsOf(run), ::testing::Contains(NavProblem::kExceededTime));
  // It has gone (sensed far off, then no more): the forklift drives on.
  vehicle.SenseBody({"F2", {60.0, 9.0, 0.0}, 0.0, 20 * kTicksPerSecond, Footprint{}});
  RunUntil(vehicle, 45 * kTicksPerSecond, run);
  EXPECT_FALSE(vehicle.protective_field_active());
  EXPECT_TRUE(vehicle.route_done());
  EXPECT_LE(DistanceTo(vehicle.true_pose(), NodeAt("M-09")), 0.15);
  std::printf("[vehicle] protective field: stopped %.2f m short of a stalled body ahead\n", closest);
}

// A body in the next aisle, or behind it, does not slow it: on time, no field.
TEST_F(VehicleTest, ProtectiveFieldIgnoresBodiesBesideAndBehind) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  Recording run;
  for (Ticks t = 0; t < route.end_time() + 2 * kTicksPerSecond; t += kSlice) {
    vehicle.SenseBody({"F2", {15.0, 13.0, 0.0}, 0.0, t, Footprint{}});  // aisle 3, 4 m aside
    vehicle.SenseBody({"F3", {5.0, 9.0, 0.0}, 0.0, t, Footprint{}});    // behind its start
    RunUntil(vehicle, t + kSlice, run);
  }
  EXPECT_EQ(vehicle.protective_field_activations(), 0);
  EXPECT_TRUE(vehicle.route_done());
  EXPECT_THAT(ProblemsOf(run), ::testing::IsEmpty());
}

TEST_F(VehicleTest, HalfSpeedMakesItLateAndReportsExceededTime) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  ASSERT_THAT(vehicle.SetSpeedFactor(0.5), IsOk());
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 60 * kTicksPerSecond, run);
  EXPECT_THAT(ProblemsOf(run), ::testing::ElementsAre(NavProblem::kExceededTime));
  ASSERT_FALSE(run.events.empty());
  EXPECT_EQ(run.events.back().node, N("M-09"));
  EXPECT_GT(run.events.back().time, route.steps.back().arrive + 5 * kTicksPerSecond);
  double top_speed = 0.0;
  for (size_t i = 1; i < run.trace.size(); ++i) {
    const Pose2D& a = run.trace[i - 1].pose;
    const Pose2D& b = run.trace[i].pose;
    top_speed = std::max(top_speed, std::hypot(b.x - a.x, b.y - a.y) /
                                        TicksToSeconds(run.trace[i].time - run.trace[i - 1].time));
  }
  EXPECT_LE(top_speed, 0.5 * kVehicleMaxSpeedMps + 1e-9);
  std::printf("[vehicle] half speed: kExceededTime at %.1f s, at M-09 %.1f s (plan %.1f s)\n",
              TicksToSeconds(run.problems[0].time), TicksToSeconds(run.events.back().time),
              TicksToSeconds(route.steps.back().arrive));
}

TEST_F(VehicleTest, RejectsASpeedFactorOutsideZeroToOne) {
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  EXPECT_THAT(vehicle.SetSpeedFactor(1.5),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("speed factor")));
  EXPECT_THAT(vehicle.SetSpeedFactor(0.0), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(VehicleTest, DrainBatteryLowersTheLevelLinearly) {
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  ASSERT_THAT(vehicle.DrainBattery(0.3, 10 * kTicksPerSecond), IsOk());
  vehicle.AdvanceTo(5 * kTicksPerSecond);
  EXPECT_NEAR(vehicle.battery(), 0.65, 1e-9);
  vehicle.AdvanceTo(20 * kTicksPerSecond);
  EXPECT_NEAR(vehicle.battery(), 0.3, 1e-9);
}

TEST_F(VehicleTest, RejectsADrainOutsideTheBatterysRange) {
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  EXPECT_THAT(vehicle.DrainBattery(-0.1, 1000),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("level")));
  EXPECT_THAT(vehicle.DrainBattery(0.5, -1),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duration")));
}

TEST_F(VehicleTest, ChargesWhileStandingAtTheCharger) {
  Vehicle vehicle = MakeVehicle("CH", 180.0);
  ASSERT_THAT(vehicle.DrainBattery(0.2, 0), IsOk());
  vehicle.AdvanceTo(10 * kTicksPerSecond);
  EXPECT_NEAR(vehicle.battery(), 0.2 + 10 * VehicleConfig{}.charge_per_second, 1e-9);
  vehicle.AdvanceTo(200 * kTicksPerSecond);
  EXPECT_EQ(vehicle.battery(), 1.0);
}

TEST_F(VehicleTest, DoesNotChargeAwayFromACharger) {
  Vehicle vehicle = MakeVehicle("E-27", 0.0);  // next to the charger
  ASSERT_THAT(vehicle.DrainBattery(0.2, 0), IsOk());
  vehicle.AdvanceTo(10 * kTicksPerSecond);
  EXPECT_EQ(vehicle.battery(), 0.2);
}

TEST_F(VehicleTest, AFlatBatteryStopsItAndReportsExceededTime) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 6 * kTicksPerSecond, run);
  ASSERT_THAT(vehicle.DrainBattery(0.0, 0), IsOk());
  RunUntil(vehicle, 30 * kTicksPerSecond, run);
  EXPECT_LT(std::abs(vehicle.speed()), 1e-9);
  EXPECT_THAT(ProblemsOf(run), ::testing::ElementsAre(NavProblem::kExceededTime));
  EXPECT_FALSE(vehicle.route_done());
}

TEST_F(VehicleTest, KilledItStopsWithinBrakingDistanceAndNeverMovesAgain) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  Recording run;
  RunUntil(vehicle, 8 * kTicksPerSecond, run);
  const Pose2D killed_at = vehicle.true_pose();
  const double speed = vehicle.speed();
  ASSERT_GT(speed, 0.5);
  vehicle.Kill();
  EXPECT_TRUE(vehicle.dead());
  Recording after;
  RunUntil(vehicle, 12 * kTicksPerSecond, after);
  const Pose2D stopped_at = vehicle.true_pose();
  const double braking_m = speed * speed / (2.0 * VehicleConfig{}.limits.max_accel_mps2);
  EXPECT_LE(std::hypot(stopped_at.x - killed_at.x, stopped_at.y - killed_at.y),
            braking_m + speed * 0.05 + 1e-9);
  vehicle.SetRoute(route, vehicle.now());
  RunUntil(vehicle, 60 * kTicksPerSecond, after);
  EXPECT_EQ(vehicle.true_pose().x, stopped_at.x);
  EXPECT_EQ(vehicle.true_pose().y, stopped_at.y);
  EXPECT_TRUE(after.events.empty());
  EXPECT_TRUE(after.problems.empty());
}

// --- New routes --------------------------------------------------------------

TEST_F(VehicleTest, ANewRouteFromTheNodeBehindMidArcDrivesBackAndFollowsIt) {
  const routing::Route first = AlongAisleTwo("B-03");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(first, 0);
  Recording run;
  RunUntil(vehicle, 2500, run);  // about 1.5 m east of B-01, driving east
  ASSERT_GT(vehicle.true_pose().x, 10.0);
  ASSERT_LT(vehicle.true_pose().x, 12.0);
  // The monitor replanned from the last node reached: back west to W-09.
  const routing::Route second = Plan("B-01", 0.0, {NodeStop("W-09")}, vehicle.now());
  vehicle.SetRoute(second, vehicle.now());
  run.events.clear();
  RunUntil(vehicle, second.end_time() + 30 * kTicksPerSecond, run);

  EXPECT_TRUE(vehicle.route_done());
  EXPECT_THAT(run.events, ::testing::ElementsAre(::testing::Field(&NodeEvent::node, N("B-01")),
                                                 ::testing::Field(&NodeEvent::departed, true),
                                                 ::testing::Field(&NodeEvent::node, N("W-09"))));
  EXPECT_GE(run.events[1].time, second.steps[0].depart);
  EXPECT_LE(DistanceTo(vehicle.true_pose(), NodeAt("W-09")), 0.15);
  EXPECT_THAT(ProblemsOf(run), ::testing::IsEmpty());
}

TEST_F(VehicleTest, ANewRouteAlongTheArcItIsOnGoesOnWithoutTurningBack) {
  const routing::Route first = AlongAisleTwo("B-03");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(first, 0);
  Recording run;
  RunUntil(vehicle, 2500, run);
  const double x = vehicle.true_pose().x;
  const routing::Route second = Plan("B-01", 0.0, {NodeStop("B-04")}, vehicle.now());
  ASSERT_EQ(second.steps[1].node, N("B-02"));
  vehicle.SetRoute(second, vehicle.now());
  run.events.clear();
  run.trace.clear();
  RunUntil(vehicle, second.end_time() + 5 * kTicksPerSecond, run);

  EXPECT_TRUE(vehicle.route_done());
  ASSERT_FALSE(run.events.empty());
  EXPECT_EQ(run.events.front(), (NodeEvent{N("B-02"), false, run.events.front().time}));
  EXPECT_GE(run.events.front().time, second.steps[1].arrive);
  for (const TraceSample& s : run.trace) EXPECT_GE(s.pose.x, x - 1e-6);  // never backwards
}

TEST_F(VehicleTest, StopHereBrakesAndDropsTheRoute) {
  const routing::Route route = AlongAisleTwo("M-09");
  Vehicle vehicle = MakeVehicle("B-01", 0.0);
  vehicle.SetRoute(route, 0);
  vehicle.AdvanceTo(8 * kTicksPerSecond);
  vehicle.StopHere(8 * kTicksPerSecond);
  EXPECT_TRUE(vehicle.route().empty());
  EXPECT_EQ(vehicle.reached_step(), -1);
  vehicle.AdvanceTo(12 * kTicksPerSecond);
  const Pose2D stopped = vehicle.true_pose();
  vehicle.AdvanceTo(30 * kTicksPerSecond);
  EXPECT_EQ(vehicle.true_pose().x, stopped.x);
  EXPECT_LT(stopped.x, NodeAt("M-09").x - 3.0);
}

// --- Determinism -----------------------------------------------------------

std::vector<TraceSample> DriveAisleTwo(Vehicle vehicle, const routing::Route& route) {
  vehicle.SetRoute(route, 0);
  vehicle.AdvanceTo(route.end_time() + 2 * kTicksPerSecond);
  return vehicle.TakeTrace();
}

bool SameTrace(const std::vector<TraceSample>& a, const std::vector<TraceSample>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].time != b[i].time || a[i].pose.x != b[i].pose.x || a[i].pose.y != b[i].pose.y ||
        a[i].pose.theta != b[i].pose.theta) {
      return false;
    }
  }
  return true;
}

TEST_F(VehicleTest, TheSameSeedGivesAnIdenticalTrace) {
  const routing::Route route = AlongAisleTwo("M-09");
  VehicleConfig config;
  config.seed = 7;
  const std::vector<TraceSample> a = DriveAisleTwo(MakeVehicle("B-01", 0.0, config), route);
  const std::vector<TraceSample> b = DriveAisleTwo(MakeVehicle("B-01", 0.0, config), route);
  ASSERT_GT(a.size(), 300u);
  EXPECT_TRUE(SameTrace(a, b));
}

TEST_F(VehicleTest, AnotherSeedGivesAnotherTrace) {
  const routing::Route route = AlongAisleTwo("M-09");
  VehicleConfig config;
  config.seed = 7;
  const std::vector<TraceSample> a = DriveAisleTwo(MakeVehicle("B-01", 0.0, config), route);
  config.seed = 8;
  const std::vector<TraceSample> b = DriveAisleTwo(MakeVehicle("B-01", 0.0, config), route);
  EXPECT_FALSE(SameTrace(a, b));
}

// --- Configuration ---------------------------------------------------------

TEST(VehicleConfigTest, TheDefaultsAreValid) { EXPECT_THAT(VehicleConfig{}.Validate(), IsOk()); }

TEST(VehicleConfigTest, TheDefaultBodyAndItsGridAreTheFleets) {
  const VehicleConfig config;
  EXPECT_EQ(config.footprint.length_m, map::Footprint{}.length_m);
  EXPECT_EQ(config.footprint.width_m, map::Footprint{}.width_m);
  EXPECT_EQ(config.grid.corridor_width_m, map::kCorridorWidthM);
  EXPECT_EQ(config.grid.robot_radius_m, 0.8);  // half the body's 1.2 m width + 0.2 m
  EXPECT_EQ(config.protective_field.range_m, map::kProtectiveFieldRangeM);
}

TEST(VehicleConfigTest, RejectsAControlPeriodOfNoWholeMilliseconds) {
  VehicleConfig config;
  config.control_period_s = 0.0505;
  EXPECT_THAT(config.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("control_period_s")));
}

TEST(VehicleConfigTest, RejectsAReplanPeriodShorterThanTheControlPeriod) {
  VehicleConfig config;
  config.replan_period_s = 0.01;
  EXPECT_THAT(config.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("replan_period_s")));
}

TEST(VehicleConfigTest, RejectsANonPositiveNodeTolerance) {
  VehicleConfig config;
  config.node_tolerance_m = 0.0;
  EXPECT_THAT(config.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("node_tolerance_m")));
}

TEST(VehicleConfigTest, RejectsAnUnlimitedTurnRate) {
  VehicleConfig config;
  config.limits.max_turn_rate_rps = std::numeric_limits<double>::infinity();
  EXPECT_THAT(config.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_turn_rate_rps")));
}

TEST_F(VehicleTest, CreateRejectsAStartNodeOutsideTheMap) {
  EXPECT_THAT(Vehicle::Create(Map(), motion_, {}, map::NodeIndex(Map().num_nodes()), 0.0, 0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("start node index 77")));
}

}  // namespace
}  // namespace forklane::sim
