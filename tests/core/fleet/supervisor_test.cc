// The fleet supervisor (core/fleet/supervisor.h) with a fake clock and
// in-memory ports: every status-1 and status-2 case of the fleet monitor,
// each asserting the commands the supervisor returns and what it asked of
// routing and task allocation.
#include "core/fleet/supervisor.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <memory>
#include <optional>
#include <string>
#include <set>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/fleet_ports.h"
#include "tests/testing/map_fixtures.h"
#include "tests/testing/status_matchers.h"

namespace forklane::fleet {
namespace {

using ::forklane::testing::FakeAllocationPort;
using ::forklane::testing::FakeClock;
using ::forklane::testing::FakeRoutingPort;
using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;
using ::testing::Optional;
using ::testing::SizeIs;

constexpr Ticks kS = kTicksPerSecond;

// Two depots and a loop of 10 m arcs:
//
//   D2(0,10) --- F(10,10) --- E(20,10) dock-E (unloading)
//                              |
//   D1(0,0) ---- A(10,0) ---- B(20,0) ---- C(30,0) load-C (loading)
//
// and, far off, a third depot D3(60,0) - G(50,0) - C.
map::WarehouseMap TestMap() {
  return testing::MapOrDie(
      "loop",
      {{"D1", 0, 0, map::NodeKind::kDepot},
       {"A", 10, 0, map::NodeKind::kAisle},
       {"B", 20, 0, map::NodeKind::kIntersection},
       {"C", 30, 0, map::NodeKind::kShelf},
       {"E", 20, 10, map::NodeKind::kUnloading},
       {"F", 10, 10, map::NodeKind::kAisle},
       {"D2", 0, 10, map::NodeKind::kDepot},
       {"G", 50, 0, map::NodeKind::kAisle},
       {"D3", 60, 0, map::NodeKind::kDepot}},
      {{"D1", "A", std::nullopt, true, std::nullopt}, {"A", "B", std::nullopt, true, std::nullopt}, {"B", "C", std::nullopt, true, std::nullopt}, {"B", "E", std::nullopt, true, std::nullopt}, {"E", "F", std::nullopt, true, std::nullopt}, {"F", "D2", std::nullopt, true, std::nullopt}, {"C", "G", std::nullopt, true, std::nullopt}, {"G", "D3", std::nullopt, true, std::nullopt}},
      {{"load-C", "C", map::StationKind::kLoading, std::nullopt},
       {"dock-E", "E", map::StationKind::kUnloading, std::nullopt},
       {"depot-1", "D1", map::StationKind::kDepot, std::nullopt},
       {"depot-2", "D2", map::StationKind::kDepot, std::nullopt},
       {"depot-3", "D3", map::StationKind::kDepot, std::nullopt}});
}

// One waypoint of a test route: node, arrival and departure (seconds), the
// stop served there (-1: none) and its action.
struct Wp {
  const char* node;
  double arrive_s;
  double depart_s;
  int stop = -1;
  plan::Action action = plan::Action::kNone;
  const char* station = "";
};

// Pulls out the commands of one kind, in order.
template <typename T>
std::vector<T> All(const Commands& commands) {
  std::vector<T> out;
  for (const Command& c : commands) {
    if (const T* t = std::get_if<T>(&c)) out.push_back(*t);
  }
  return out;
}

// The commands a call handed over, in order, as it handed them.
class Recorder final : public CommandSink {
 public:
  void Execute(const Commands& commands) override {
    got.insert(got.end(), commands.begin(), commands.end());
    ++batches;
  }
  Commands got;
  int batches = 0;
};

struct Outcome {
  absl::Status status;
  Commands commands;
};
struct FaultOutcome {
  Fault fault;
  Commands commands;
};

std::vector<std::string> Alerts(const Commands& commands) {
  std::vector<std::string> out;
  for (const PublishEvent& p : All<PublishEvent>(commands)) {
    if (!p.event.alert.empty()) out.push_back(p.event.alert);
  }
  return out;
}

// The texts of the log lines of `level` among `commands`.
std::vector<std::string> LogsOf(const Commands& commands, LogLevel level) {
  std::vector<std::string> out;
  for (const LogLine& l : All<LogLine>(commands)) {
    if (l.level == level) out.push_back(l.text);
  }
  return out;
}

class SupervisorTest : public ::testing::Test {
 protected:
  SupervisorTest() : map_(TestMap()), routing_(map_) { Reset(&routing_); }

  static MonitorConfig Config() {
    MonitorConfig config;
    config.lateness_tolerance = 5 * kS;
    config.silence_timeout = 10 * kS;
    return config;
  }
  // A fresh supervisor (with `routing`, null for none).
  void Reset(RoutingPort* routing, MonitorConfig config = Config()) {
    supervisor_ = std::make_unique<Supervisor>(map_, clock_, config, routing, &allocation_);
  }

  // A fresh supervisor whose forklifts are never silent: for tests where
  // only some of them report and a Tick must not take the others out.
  void ResetQuiet() {
    MonitorConfig quiet = Config();
    quiet.silence_timeout = 1000 * kS;
    Reset(&routing_, quiet);
  }
  // Routing's answer for a forklift it cannot move: kNoRouteInWindow,
  // standing from `start_s`, with the forklifts planned through its node.
  static ReplanResult Stuck(std::string reason, double start_s, std::vector<std::string> crossing = {}) {
    ReplanResult stuck;
    stuck.outcome = routing::PlanOutcome::kNoRouteInWindow;
    stuck.reason = std::move(reason);
    stuck.start = SecondsToTicks(start_s);
    stuck.crossing_forklifts = std::move(crossing);
    return stuck;
  }
  // Routing's answer to a mission it finds no route for.
  static MissionResult NoMission(routing::PlanOutcome outcome, std::string reason) {
    MissionResult m;
    m.outcome = outcome;
    m.reason = std::move(reason);
    return m;
  }

  map::NodeIndex N(absl::string_view id) const { return testing::NodeOf(map_, id); }
  std::string Name(map::NodeIndex n) const { return map_.node(n).id; }

  // Each call with the commands it handed over.
  absl::StatusOr<Commands> ConnectCall(const Hello& hello) {
    recorder_ = Recorder();
    if (absl::Status s = supervisor_->Connect(hello, recorder_); !s.ok()) return s;
    return recorder_.got;
  }
  Commands Connect(const std::string& id, absl::string_view node) {
    absl::StatusOr<Commands> c = ConnectCall({id, N(node), 0.0, std::nullopt});
    EXPECT_THAT(c.status(), IsOk()) << id;
    return c.ok() ? *c : Commands();
  }
  absl::StatusOr<Commands> DispatchCall(const std::string& id, DispatchedRoute route, std::string order) {
    recorder_ = Recorder();
    if (absl::Status s = supervisor_->Dispatch(id, std::move(route), std::move(order), recorder_); !s.ok()) return s;
    return recorder_.got;
  }
  Commands Tick() {
    recorder_ = Recorder();
    supervisor_->Tick(recorder_);
    return recorder_.got;
  }
  Commands Disconnect(const std::string& id, std::optional<std::string> goodbye) {
    recorder_ = Recorder();
    supervisor_->Disconnect(id, goodbye, recorder_);
    return recorder_.got;
  }
  absl::StatusOr<FaultOutcome> Inject(Fault fault) {
    recorder_ = Recorder();
    absl::StatusOr<Fault> f = supervisor_->InjectFault(std::move(fault), recorder_);
    if (!f.ok()) return f.status();
    return FaultOutcome{*f, recorder_.got};
  }
  absl::StatusOr<FaultOutcome> Clear(const std::string& id) {
    recorder_ = Recorder();
    absl::StatusOr<Fault> f = supervisor_->ClearFault(id, recorder_);
    if (!f.ok()) return f.status();
    return FaultOutcome{*f, recorder_.got};
  }

  DispatchedRoute Route(const std::vector<Wp>& wps) const {
    DispatchedRoute r;
    for (size_t k = 0; k < wps.size(); ++k) {
      const Wp& w = wps[k];
      r.route.steps.push_back({N(w.node), SecondsToTicks(w.arrive_s), SecondsToTicks(w.depart_s), w.stop});
      if (w.action != plan::Action::kNone) r.served.push_back({k, w.action, w.station});
      if (w.stop >= 0) r.route.leg_ends.push_back(k);
    }
    return r;
  }
  // F1's order from D1: load at C (stop 0), unload at E (stop 1), home to D1 (stop 2).
  DispatchedRoute Mission() const {
    return Route({{"D1", 0, 0},
                  {"A", 10, 10},
                  {"B", 20, 20},
                  {"C", 30, 35, 0, plan::Action::kLoad, "load-C"},
                  {"B", 45, 45},
                  {"E", 55, 60, 1, plan::Action::kUnload, "dock-E"},
                  {"B", 70, 70},
                  {"A", 80, 80},
                  {"D1", 90, 90, 2}});
  }
  // F2's way home from D2 through F and E to C.
  DispatchedRoute Errand() const {
    return Route({{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 30, 30}, {"C", 40, 40, 0}});
  }
  // A feasible replan answer: a route from `from` at `at_s` to D1.
  ReplanResult Replanned(const char* from, double at_s, double wait_s = 0, double detour_s = 0) const {
    ReplanResult r;
    r.route = Route({{from, at_s, at_s}, {"D1", at_s + 10, at_s + 10, 0}});
    r.legs_replanned = 1;
    r.legs_shifted = 2;
    r.delay_s = 8.0;
    r.wait_s = wait_s;
    r.detour_s = detour_s;
    return r;
  }

  void Dispatch(const std::string& id, DispatchedRoute route, std::string order = "") {
    ASSERT_THAT(DispatchCall(id, std::move(route), std::move(order)).status(), IsOk());
  }
  // A route that holds `id` at `node` for a long time: it is on a route
  // (told of the bodies near it) without going anywhere.
  void Hold(const std::string& id, const char* node) {
    Dispatch(id, Route({{node, 0, 100000, 0}}));
  }

  // A report at `t_s` standing at node `at` (its position), naming it as
  // reached when `reached`.
  ForkliftReport At(double t_s, absl::string_view at, bool reached = true, double heading_deg = 0.0) const {
    ForkliftReport r;
    r.time = SecondsToTicks(t_s);
    const map::Node& n = map_.node(N(at));
    r.pose = Pose{n.x, n.y, heading_deg};
    if (reached) r.reached_node = N(at);
    return r;
  }
  // At `at` at t_s, reporting arc from -> to blocked.
  ForkliftReport BlockedAt(double t_s, absl::string_view at, absl::string_view from, absl::string_view to) const {
    ForkliftReport r = At(t_s, at);
    r.problem = Problem::kBlockedArc;
    r.arc_from = N(from);
    r.arc_to = N(to);
    return r;
  }
  ForkliftReport AtXY(double t_s, double x, double y, double heading_deg = 0.0) const {
    ForkliftReport r;
    r.time = SecondsToTicks(t_s);
    r.pose = Pose{x, y, heading_deg};
    return r;
  }
  Outcome Report(const std::string& id, const ForkliftReport& report, double now_s) {
    clock_.Advance(SecondsToTicks(now_s) - clock_.Now());
    recorder_ = Recorder();
    const absl::Status s = supervisor_->Report(id, report, recorder_);
    return {s, recorder_.got};
  }
  // Sets the clock to `now_s`.
  void Now(double now_s) { clock_.Advance(SecondsToTicks(now_s) - clock_.Now()); }

  std::optional<ForkliftView> View(const std::string& id) const {
    for (ForkliftView& v : supervisor_->Fleet()) {
      if (v.id == id) return v;
    }
    return std::nullopt;
  }
  std::vector<std::string> Arcs(const std::vector<std::string>& calls, absl::string_view verb) const {
    std::vector<std::string> out;
    for (const std::string& c : calls) {
      if (absl::StartsWith(c, verb)) out.push_back(c);
    }
    return out;
  }

  FakeClock clock_;
  map::WarehouseMap map_;
  FakeRoutingPort routing_;
  FakeAllocationPort allocation_;
  std::unique_ptr<Supervisor> supervisor_;
  Recorder recorder_;  // of the call running
  std::vector<Pose> last_;  // BodiesGoToExactlyThoseInRangeInABigFleet: last round's poses
};

// --- Links ------------------------------------------------------------------

TEST_F(SupervisorTest, HelloStartsTheForkliftInRoutingAndAConnectedOneIsRefused) {
  EXPECT_THAT(ConnectCall({"", N("D1"), 0.0, std::nullopt}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(ConnectCall({"F1", map::kNoNode, 0.0, std::nullopt}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
  Now(2);
  const Commands c = Connect("F1", "D1");
  EXPECT_THAT(All<SendFault>(c), IsEmpty());
  // Reservations and orders of an earlier life go first, then it is parked.
  EXPECT_THAT(routing_.calls, ElementsAre("release F1", "register F1 at D1 t=2000 heading=0"));
  EXPECT_THAT(allocation_.calls, ElementsAre("release F1"));
  EXPECT_THAT(ConnectCall({"F1", N("D1"), 0.0, std::nullopt}).status(),
              StatusIs(absl::StatusCode::kAlreadyExists));
  const std::optional<ForkliftView> v = View("F1");
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(v->state, ForkliftState::kIdle);
  EXPECT_EQ(Name(v->home_node), "D1");
  EXPECT_EQ(Name(v->last_node), "D1");
  EXPECT_EQ(supervisor_->stats().forklifts[static_cast<size_t>(ForkliftState::kIdle)], 1);
}

TEST_F(SupervisorTest, ALaterForkliftIsToldOfTheWorldFaultsButNotOfOnesOwn) {
  Connect("F1", "D1");
  Fault obstacle;
  obstacle.kind = FaultKind::kObstacle;
  obstacle.position = FaultPosition{25, 0};
  ASSERT_THAT(Inject(obstacle).status(), IsOk());
  Fault stall;
  stall.kind = FaultKind::kStallForklift;
  stall.forklift_id = "F1";
  stall.duration_s = 5;
  ASSERT_THAT(Inject(stall).status(), IsOk());
  const std::vector<SendFault> told = All<SendFault>(Connect("F2", "D2"));
  ASSERT_EQ(told.size(), 1u);
  EXPECT_THAT(told[0].to, ElementsAre("F2"));
  EXPECT_EQ(told[0].fault.kind, FaultKind::kObstacle);
}

TEST_F(SupervisorTest, DispatchSendsTheRouteToAConnectedForkliftOnly) {
  EXPECT_THAT(DispatchCall("F1", Mission(), "o-1").status(), StatusIs(absl::StatusCode::kNotFound));
  Connect("F1", "D1");
  EXPECT_THAT(DispatchCall("F1", DispatchedRoute(), "o-1").status(),
              StatusIs(absl::StatusCode::kInvalidArgument));
  // What a step serves must be a step of the route, in order.
  DispatchedRoute past_the_end = Mission();
  past_the_end.served.push_back({past_the_end.route.steps.size(), plan::Action::kUnload, "E"});
  EXPECT_THAT(DispatchCall("F1", past_the_end, "o-1").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("past the end")));
  DispatchedRoute out_of_order = Mission();
  ASSERT_GE(out_of_order.served.size(), 2u);
  std::swap(out_of_order.served[0], out_of_order.served[1]);
  EXPECT_THAT(DispatchCall("F1", out_of_order, "o-1").status(), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(View("F1")->state, ForkliftState::kIdle);  // nothing applied
  absl::StatusOr<Commands> sent = DispatchCall("F1", Mission(), "o-1");
  ASSERT_THAT(sent.status(), IsOk());
  const std::vector<SendRoute> routes = All<SendRoute>(*sent);
  ASSERT_EQ(routes.size(), 1u);
  EXPECT_EQ(routes[0].forklift, "F1");
  EXPECT_EQ(routes[0].route.route.steps.size(), 9u);
  EXPECT_EQ(routes[0].seq, 1);
  const std::optional<ForkliftView> v = View("F1");
  EXPECT_EQ(v->state, ForkliftState::kMoving);
  EXPECT_EQ(v->order_id, "o-1");
  ASSERT_TRUE(v->route.has_value());
  EXPECT_EQ(v->route->route.steps.size(), 9u);
}

// A dispatcher whose call timed out takes the route for not sent and
// releases it in routing: one whose deadline passed before the supervisor
// could act is not sent (sent anyway, it would be driven unreserved, and the
// forklift's next mission planned from a node it has left).
TEST_F(SupervisorTest, DispatchAfterTheCallersDeadlineSendsNothing) {
  Connect("F1", "D1");
  recorder_ = Recorder();
  EXPECT_THAT(supervisor_->Dispatch("F1", Mission(), "o-1", recorder_, absl::Now() - absl::Milliseconds(1)),
              StatusIs(absl::StatusCode::kDeadlineExceeded));
  EXPECT_THAT(All<SendRoute>(recorder_.got), IsEmpty());
  const std::optional<ForkliftView> v = View("F1");
  EXPECT_EQ(v->state, ForkliftState::kIdle);
  EXPECT_EQ(v->order_id, "");
  recorder_ = Recorder();
  EXPECT_THAT(supervisor_->Dispatch("F1", Mission(), "o-1", recorder_, absl::Now() + absl::Seconds(30)), IsOk());
  EXPECT_EQ(All<SendRoute>(recorder_.got).size(), 1u);
}

// --- Status 1 ---------------------------------------------------------------

TEST_F(SupervisorTest, LateForkliftIsReplannedAndWaitsRatherThanDetours) {
  Connect("F1", "D1");
  Dispatch("F1", Mission(), "o-1");
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("D1", TicksToSeconds(q.time), /*wait_s=*/4.0);
  };
  // Still at D1 at 30 s: A was due at 10 s, 5 s of tolerance.
  const Outcome out = Report("F1", At(30, "D1", /*reached=*/false), 30);
  ASSERT_THAT(out.status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  const ReplanQuery& q = routing_.replans[0];
  EXPECT_EQ(Name(q.node), "D1");
  EXPECT_EQ(q.time, 30 * kS);
  EXPECT_EQ(q.next_stop, 0);
  EXPECT_THAT(q.heading_deg, Optional(0.0));  // standing at D1: from where it faces
  EXPECT_FALSE(q.faulty_arc.has_value());
  EXPECT_FALSE(q.arriving_on.has_value());
  const std::vector<SendRoute> routes = All<SendRoute>(out.commands);
  ASSERT_EQ(routes.size(), 1u);
  EXPECT_EQ(routes[0].forklift, "F1");
  EXPECT_EQ(routes[0].seq, 2);
  EXPECT_EQ(routes[0].route.route.steps[0].arrive, 30 * kS);
  const std::vector<PublishEvent> events = All<PublishEvent>(out.commands);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note, HasSubstr("late by 20.000 s at node A: 1 sub-routes replanned, 2 shifted"));
  EXPECT_THAT(events[0].event.note, HasSubstr("it waits 4.0 s rather than detour"));
  ASSERT_TRUE(events[0].event.status.has_value());
  EXPECT_EQ(events[0].event.status->state, ForkliftState::kMoving);
  EXPECT_EQ(supervisor_->stats().reroutes, 1);
  EXPECT_EQ(supervisor_->stats().alerts, 0);
  // The new route is the one followed: on time there, no second reroute.
  EXPECT_THAT(All<SendRoute>(Report("F1", At(40, "D1"), 40).commands), IsEmpty());
}

// Issue 13: under the load of 1,000 forklifts routing took 2 to 3 s of wall
// time (20 to 30 warehouse s) to answer, and a rerouted forklift's new route
// left at the moment of asking: it came late, the forklift drove it late.
// Once routing is seen to take a while, a replanned route leaves no sooner
// than 1.5 times that after the question.
// Routing plans from where it thinks a forklift is; a route from anywhere
// else would have it jump there.
TEST_F(SupervisorTest, ARouteThatDoesNotStartWhereTheIdleForkliftStandsIsRefused) {
  Connect("F1", "D2");
  EXPECT_THAT(DispatchCall("F1", Mission(), "o-1").status(),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("route of forklift 'F1' starts at node 'D1', but it stands at 'D2'")));
  EXPECT_EQ(View("F1")->state, ForkliftState::kIdle);
  Connect("F2", "D1");
  EXPECT_THAT(DispatchCall("F2", Mission(), "o-2").status(), IsOk());
}

TEST_F(SupervisorTest, AReplannedRouteLeavesNoSoonerThanRoutingTakesToAnswer) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  Dispatch("F2", Errand());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    Now(TicksToSeconds(clock_.Now()) + 4);  // routing under load
    return Replanned(q.forklift == "F1" ? "D1" : "D2", TicksToSeconds(q.time));
  };
  ASSERT_THAT(Report("F1", At(30, "D1", /*reached=*/false), 30).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_FALSE(routing_.replans[0].ready.has_value());  // nothing measured yet
  ASSERT_THAT(Report("F2", At(40, "D2", /*reached=*/false), 40).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 2u);
  EXPECT_EQ(routing_.replans[1].time, 40 * kS);
  EXPECT_THAT(routing_.replans[1].ready, Optional(46 * kS));
}

// Before routing was ever seen to take long, a replanned route still leaves
// no sooner than the least lead: it has to reach the forklift first (a
// fresh-clone run: a reroute sent at once drove 23 ms late at 20x, into the
// margin of the forklift planned to come next).
TEST_F(SupervisorTest, AReplannedRouteLeavesNoSoonerThanTheLeastLead) {
  MonitorConfig config = Config();
  config.min_routing_lead = 2 * kS;
  Reset(&routing_, config);
  Connect("F1", "D1");
  Dispatch("F1", Mission(), "o-1");
  ASSERT_THAT(Report("F1", At(30, "D1", /*reached=*/false), 30).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_EQ(routing_.replans[0].time, 30 * kS);
  EXPECT_THAT(routing_.replans[0].ready, Optional(32 * kS));
}

TEST_F(SupervisorTest, LateForkliftThatDetoursIsToldSo) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("D1", TicksToSeconds(q.time), 0.0, /*detour_s=*/12.5);
  };
  const std::vector<PublishEvent> events = All<PublishEvent>(Report("F1", At(30, "D1", false), 30).commands);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note, HasSubstr("it detours (+12.5 s of driving) rather than wait"));
}

TEST_F(SupervisorTest, BlockedArcIsClosedWithTheReplan) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("A", TicksToSeconds(q.time));
  };
  const ForkliftReport r = BlockedAt(10, "A", "A", "B");
  const Commands c = Report("F1", r, 10).commands;
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_EQ(Name(routing_.replans[0].node), "A");
  ASSERT_TRUE(routing_.replans[0].faulty_arc.has_value());
  EXPECT_EQ(routing_.ArcName(*routing_.replans[0].faulty_arc), "A-B");
  EXPECT_EQ(supervisor_->stats().closed_arcs, 1);
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note, HasSubstr("arc A -> B blocked"));
  EXPECT_EQ(All<SendRoute>(c).size(), 1u);
}

// Before 2026-12-25 the others planned through a blocked arc were rerouted
// only when each got there and found it blocked in turn (fault to new route
// p99 27 s at 300 forklifts).
TEST_F(SupervisorTest, TheFirstReportOfABlockedArcReroutesEveryForkliftWhoseRouteAheadDrivesIt) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Dispatch("F1", Mission());
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 30, 30}, {"A", 40, 40}, {"D1", 50, 50, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 10, 10}, {"C", 20, 20, 0}}));  // not through A-B
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
  };
  const ForkliftReport r = BlockedAt(10, "A", "A", "B");
  const Commands c = Report("F1", r, 10).commands;
  // The arc closed in routing, F2 rerouted round it, and then F1, which
  // stands at it.
  ASSERT_EQ(routing_.replans.size(), 2u);
  EXPECT_EQ(routing_.replans[0].forklift, "F2");
  EXPECT_FALSE(routing_.replans[0].faulty_arc.has_value());
  EXPECT_EQ(routing_.replans[1].forklift, "F1");
  EXPECT_THAT(routing_.calls, Contains("close A-B "));
  EXPECT_EQ(supervisor_->stats().closed_arcs, 1);
  std::vector<std::string> routed;
  for (const SendRoute& s : All<SendRoute>(c)) routed.push_back(s.forklift);
  EXPECT_THAT(routed, ::testing::UnorderedElementsAre("F1", "F2"));
  std::vector<std::string> notes;
  for (const PublishEvent& e : All<PublishEvent>(c)) notes.push_back(e.event.forklift + ": " + e.event.note);
  EXPECT_THAT(notes, Contains(HasSubstr("F2: its route drives arc A - B, which F1 found blocked")));
  // F2 reports the same arc later (it drove its old route meanwhile, say):
  // only it is replanned.
  const ForkliftReport again = BlockedAt(30, "B", "B", "A");
  Dispatch("F2", Route({{"B", 30, 30}, {"A", 40, 40}, {"D1", 50, 50, 0}}));
  routing_.replans.clear();
  ASSERT_THAT(Report("F2", again, 30).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_EQ(routing_.replans[0].forklift, "F2");
}

// The fan-out of a blocked arc goes soonest-there first, before the
// reporter's own reroute, and the chains its replans start (the forklifts
// crossing one told to wait) go to the queue, after all of it. Before, it
// went in id order with each chain inside it, after the reporter's (and the
// chain of a reporter routing could not move): the last of 35 forklifts
// through the arc had its route 1.6 s after the first report at 300
// forklifts, up to 3.4 s (the target: 200 ms).
TEST_F(SupervisorTest, ABlockedArcReroutesThoseThroughItSoonestThereFirstAndTheirChainsAfterThem) {
  ResetQuiet();
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Connect("F4", "G");
  Dispatch("F1", Mission());
  // Both drive B - A: F2 from 60 s, F3 from 30 s.
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 60, 60}, {"A", 70, 70}, {"D1", 80, 80, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 10, 10}, {"C", 20, 20}, {"B", 30, 30}, {"A", 40, 40}, {"D1", 50, 50, 0}}));
  Dispatch("F4", Route({{"G", 0, 0}, {"C", 1000, 1000, 0}}));
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    if (q.forklift == "F3") return Stuck("boxed in", 10, {"F4"});  // it waits, and F4 is planned through it
    return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
  };
  routing_.on_mission = [&](const MissionQuery&) -> absl::StatusOr<MissionResult> {
    return NoMission(routing::PlanOutcome::kUnreachable, "no way home");
  };
  auto replanned = [&] {
    std::vector<std::string> ids;
    for (const ReplanQuery& q : routing_.replans) ids.push_back(q.forklift);
    return ids;
  };
  const ForkliftReport r = BlockedAt(10, "A", "A", "B");
  const Commands c = Report("F1", r, 10).commands;
  // F1 stands at the arc it found blocked: it is rerouted after them.
  EXPECT_THAT(replanned(), ElementsAre("F3", "F2", "F1"));
  EXPECT_EQ(supervisor_->stats().waits, 1);
  std::vector<std::string> routed;
  for (const SendRoute& s : All<SendRoute>(c)) routed.push_back(s.forklift);
  EXPECT_THAT(routed, ElementsAre("F3", "F2", "F1"));  // F3's is where it waits

  recorder_ = Recorder();
  EXPECT_TRUE(supervisor_->RerouteDeferred(recorder_, absl::Seconds(10)));
  EXPECT_THAT(replanned(), ElementsAre("F3", "F2", "F1", "F4"));
  std::vector<std::string> notes;
  for (const PublishEvent& e : All<PublishEvent>(recorder_.got)) notes.push_back(e.event.forklift + ": " + e.event.note);
  EXPECT_THAT(notes, ElementsAre(HasSubstr("F4: its route crosses F3, which waits")));
}

// With fan_out_parallel, the forklifts through a newly blocked arc are
// rerouted on that many threads at once (routing is asked again before its
// last answer is back), every one of them once, each route sent; the
// reporter after them all.
TEST_F(SupervisorTest, ABlockedArcsFanOutAsksRoutingForSeveralAtOnce) {
  MonitorConfig config = Config();
  config.silence_timeout = 1000 * kS;
  config.fan_out_parallel = 3;
  Reset(&routing_, config);
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  const std::vector<std::pair<std::string, std::vector<Wp>>> through = {
      {"F2", {{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 30, 30}, {"A", 40, 40}, {"D1", 50, 50, 0}}},
      {"F3", {{"D3", 0, 0}, {"G", 10, 10}, {"C", 20, 20}, {"B", 40, 40}, {"A", 50, 50}, {"D1", 60, 60, 0}}},
      {"F4", {{"G", 0, 0}, {"C", 10, 10}, {"B", 50, 50}, {"A", 60, 60}, {"D1", 70, 70, 0}}},
      {"F5", {{"F", 0, 0}, {"E", 10, 10}, {"B", 60, 60}, {"A", 70, 70}, {"D1", 80, 80, 0}}},
      {"F6", {{"E", 0, 0}, {"B", 70, 70}, {"A", 80, 80}, {"D1", 90, 90, 0}}},
  };
  for (const auto& [id, wps] : through) {
    Connect(id, wps.front().node);
    Dispatch(id, Route(wps));
  }
  absl::Mutex mu;
  struct Asked {
    int in_flight = 0;
    int through = 0;  // of the five
  } asked;
  int most = 0;
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    absl::MutexLock lock(&mu);
    ++asked.in_flight;
    most = std::max(most, asked.in_flight);
    // Answer once another question came meanwhile, or the last was asked
    // (one after the other, none ever comes: then after a long while).
    if (q.forklift != "F1") {
      ++asked.through;
      mu.AwaitWithTimeout(
          absl::Condition(+[](Asked* a) { return a->in_flight >= 2 || a->through == 5; }, &asked), absl::Seconds(5));
    }
    --asked.in_flight;
    return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
  };
  const Commands c = Report("F1", BlockedAt(10, "A", "A", "B"), 10).commands;
  EXPECT_GE(most, 2);
  EXPECT_LE(most, 3);
  std::multiset<std::string> replanned;
  for (const ReplanQuery& q : routing_.replans) replanned.insert(q.forklift);
  EXPECT_THAT(replanned, ElementsAre("F1", "F2", "F3", "F4", "F5", "F6"));
  EXPECT_EQ(routing_.replans.back().forklift, "F1");  // the reporter last
  std::multiset<std::string> routed;
  for (const SendRoute& s : All<SendRoute>(c)) routed.insert(s.forklift);
  EXPECT_THAT(routed, ElementsAre("F1", "F2", "F3", "F4", "F5", "F6"));
  EXPECT_THAT(Alerts(c), IsEmpty());
}

// While the fan-out runs, the reporter is being rerouted: another chain that
// crosses it (here F3's, late on a thread of its own) queues it. Before, that
// chain replanned it first, and its own reroute after the fan-out asked
// routing for a stop its new mission no longer had: taken out ("has no stop
// #2 left in its mission", a false alert at 300 forklifts).
TEST_F(SupervisorTest, TheReporterOfABlockedArcIsNotReplannedByAnotherChainDuringItsFanOut) {
  ResetQuiet();
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Dispatch("F1", Mission());
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 60, 60}, {"A", 70, 70}, {"D1", 80, 80, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 2, 2}, {"C", 1000, 1000, 0}}));
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    if (q.forklift == "F2") {
      std::thread late([&] {
        Recorder other;
        EXPECT_THAT(supervisor_->Report("F3", At(10, "D3", /*reached=*/false), other), IsOk());
      });
      late.join();
    }
    if (q.forklift == "F3") return Stuck("boxed in", 10, {"F1"});
    return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
  };
  routing_.on_mission = [&](const MissionQuery&) -> absl::StatusOr<MissionResult> {
    return NoMission(routing::PlanOutcome::kUnreachable, "no way home");
  };
  const ForkliftReport r = BlockedAt(10, "A", "A", "B");
  ASSERT_THAT(Report("F1", r, 10).status, IsOk());
  std::vector<const ReplanQuery*> f1;
  for (const ReplanQuery& q : routing_.replans) {
    if (q.forklift == "F1") f1.push_back(&q);
  }
  ASSERT_EQ(f1.size(), 1u);  // its own, from its report
  EXPECT_TRUE(f1[0]->faulty_arc.has_value());
  EXPECT_THAT(Alerts(recorder_.got), IsEmpty());

  recorder_ = Recorder();
  EXPECT_TRUE(supervisor_->RerouteDeferred(recorder_, absl::Seconds(10)));
  std::vector<std::string> notes;
  for (const PublishEvent& e : All<PublishEvent>(recorder_.got)) notes.push_back(e.event.forklift + ": " + e.event.note);
  EXPECT_THAT(notes, ElementsAre(HasSubstr("F1: its route crosses F3, which is stuck")));
}

// A wreck closes the arcs round it: the forklifts whose route ahead drives
// one of them are queued for a reroute (RerouteDeferred, which the service
// calls on a thread of its own), not rerouted only when they meet the wreck.
TEST_F(SupervisorTest, AWreckQueuesForARerouteTheForkliftsWhoseRouteAheadPassesIt) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Dispatch("F1", Mission());
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 10, 10}, {"E", 20, 20}, {"B", 30, 30}, {"A", 40, 40}, {"D1", 50, 50, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 10, 10}, {"C", 20, 20, 0}}));
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
  };
  ASSERT_THAT(Report("F1", At(10, "A"), 10).status, IsOk());
  ForkliftReport dead = At(11, "A", false);
  dead.problem = Problem::kFault;
  ASSERT_THAT(Report("F1", dead, 11).status, IsOk());
  ASSERT_GE(supervisor_->stats().closed_arcs, 1);
  EXPECT_THAT(routing_.replans, IsEmpty());
  recorder_ = Recorder();
  EXPECT_TRUE(supervisor_->RerouteDeferred(recorder_, absl::Seconds(10)));
  const Commands c = recorder_.got;
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_EQ(routing_.replans[0].forklift, "F2");
  std::vector<std::string> notes;
  for (const PublishEvent& e : All<PublishEvent>(c)) notes.push_back(e.event.forklift + ": " + e.event.note);
  EXPECT_THAT(notes, ElementsAre(HasSubstr("F2: its route passes the wreck of F1")));
  ASSERT_EQ(All<SendRoute>(c).size(), 1u);
  EXPECT_EQ(All<SendRoute>(c)[0].forklift, "F2");
  // Nothing queued now: it waits, and says so.
  recorder_ = Recorder();
  EXPECT_FALSE(supervisor_->RerouteDeferred(recorder_, absl::Milliseconds(20)));
  EXPECT_THAT(recorder_.got, IsEmpty());
}

TEST_F(SupervisorTest, ObstacleClosesTheArcBeingDrivenAndReplansFromTheNodeBehind) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  ASSERT_THAT(Report("F1", At(10, "A"), 10).status, IsOk());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("A", TicksToSeconds(q.time));
  };
  ForkliftReport r = AtXY(12, 12, 0);  // 2 m along A-B, which is the faulty arc: it turns back
  r.problem = Problem::kObstacle;
  ASSERT_THAT(Report("F1", r, 12).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_EQ(Name(routing_.replans[0].node), "A");
  EXPECT_FALSE(routing_.replans[0].arriving_on.has_value());
  ASSERT_TRUE(routing_.replans[0].faulty_arc.has_value());
  EXPECT_EQ(routing_.ArcName(*routing_.replans[0].faulty_arc), "A-B");
}

TEST_F(SupervisorTest, ForkliftOnItsWayAlongAnArcIsReplannedFromTheNodeAhead) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  ASSERT_THAT(Report("F1", At(10, "A"), 10).status, IsOk());
  routing_.on_replan = [&](const ReplanQuery&) -> absl::StatusOr<ReplanResult> {
    return Replanned("B", 31);
  };
  // 5 m along A-B at 26 s: B was due at 20 s.
  ASSERT_THAT(Report("F1", AtXY(26, 15, 0.3), 26).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  const ReplanQuery& q = routing_.replans[0];
  EXPECT_EQ(Name(q.node), "B");
  ASSERT_TRUE(q.arriving_on.has_value());
  EXPECT_EQ(Name(q.arriving_on->first), "A");
  EXPECT_EQ(Name(q.arriving_on->second), "B");
  EXPECT_NEAR(q.remaining_m, 5.0, 1e-9);
  EXPECT_THAT(q.heading_deg, Optional(0.0));  // along A -> B
  EXPECT_EQ(q.next_stop, 0);
}

TEST_F(SupervisorTest, ForkliftStandingAtTheNodeTurnsFromItsReportedHeading) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("D1", TicksToSeconds(q.time));
  };
  ASSERT_THAT(Report("F1", AtXY(30, 0.3, 0.2, /*heading_deg=*/45), 30).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_THAT(routing_.replans[0].heading_deg, Optional(45.0));
}

TEST_F(SupervisorTest, StalledForkliftIsReplannedFromWhenItCanMoveAndASlowOneAtItsSpeedFirst) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    return Replanned("D1", TicksToSeconds(q.time));
  };
  ForkliftReport r = At(30, "D1", false);
  r.stalled_until_s = 42.5;
  r.speed_factor = 0.5;
  ASSERT_THAT(Report("F1", r, 30).status, IsOk());
  ASSERT_EQ(routing_.replans.size(), 1u);
  EXPECT_THAT(routing_.replans[0].ready, Optional(42500));
  // Routing plans it at its speed before the replan.
  EXPECT_THAT(Arcs(routing_.calls, "speed"), ElementsAre("speed F1 0.5"));
  const auto speed = std::find(routing_.calls.begin(), routing_.calls.end(), "speed F1 0.5");
  const auto replan = std::find(routing_.calls.begin(), routing_.calls.end(), "replan F1 from D1");
  EXPECT_LT(speed, replan);
  // An unchanged factor is not sent again.
  ForkliftReport again = At(40, "D1", false);
  again.speed_factor = 0.5;
  (void)Report("F1", again, 40);
  EXPECT_EQ(Arcs(routing_.calls, "speed").size(), 1u);
}

TEST_F(SupervisorTest, ForkliftsPlannedThroughTheArcARerouteHoldsAreReroutedInTurn) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission());
  Dispatch("F2", Errand());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    ReplanResult r = q.forklift == "F1" ? Replanned("D1", 30) : Replanned("D2", 30);
    if (q.forklift == "F1") r.crossing_forklifts = {"F2"};
    return r;
  };
  const Commands c = Report("F1", At(30, "D1", false), 30).commands;
  EXPECT_THAT(routing_.calls, Contains("replan F2 from D2"));
  const std::vector<SendRoute> routes = All<SendRoute>(c);
  ASSERT_EQ(routes.size(), 2u);
  EXPECT_EQ(routes[0].forklift, "F1");
  EXPECT_EQ(routes[1].forklift, "F2");
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].event.forklift, "F2");
  EXPECT_THAT(events[0].event.note, HasSubstr("its route uses the arc where F1 stands"));
  EXPECT_EQ(supervisor_->stats().reroutes, 2);
}

TEST_F(SupervisorTest, StuckForkliftHasTheCrossingOnesReroutedFirstThenItsRestPlannedAfresh) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  Dispatch("F2", Errand());
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    if (q.forklift == "F2") return Replanned("D2", 30);
    ReplanResult stuck;
    stuck.outcome = routing::PlanOutcome::kNoRouteInWindow;
    stuck.reason = "the windows of others close every way";
    stuck.crossing_forklifts = {"F2"};
    stuck.start = 31 * kS;
    return stuck;
  };
  bool crossing_routed_first = false;  // F2 drives its new route while F1's is planned
  routing_.on_mission = [&](const MissionQuery&) -> absl::StatusOr<MissionResult> {
    for (const SendRoute& r : All<SendRoute>(recorder_.got)) crossing_routed_first |= r.forklift == "F2";
    MissionResult m;
    m.route = Route({{"D1", 31, 31},
                     {"A", 41, 41},
                     {"B", 51, 51},
                     {"C", 61, 66, 0, plan::Action::kLoad, "load-C"},
                     {"B", 76, 76},
                     {"E", 86, 91, 1, plan::Action::kUnload, "dock-E"},
                     {"B", 101, 101},
                     {"A", 111, 111},
                     {"D1", 121, 121, 2}});
    return m;
  };
  const Commands c = Report("F1", At(30, "D1", false), 30).commands;
  EXPECT_TRUE(crossing_routed_first) << "F2's new route was held back until F1's mission was planned";
  // F2 first, then F1's remaining stops from where it stands, not before it can start.
  EXPECT_THAT(routing_.calls, ::testing::IsSupersetOf({"replan F1 from D1", "replan F2 from D2", "mission F1"}));
  ASSERT_EQ(routing_.missions.size(), 1u);
  const MissionQuery& m = routing_.missions[0];
  EXPECT_EQ(m.start, 31 * kS);
  ASSERT_EQ(m.stops.size(), 3u);
  EXPECT_EQ(m.stops[0].station, "load-C");
  EXPECT_EQ(m.stops[1].station, "dock-E");
  EXPECT_EQ(m.stops[2].station, "");  // the depot: a node, no service
  EXPECT_EQ(Name(m.stops[2].node), "D1");
  const std::vector<SendRoute> routes = All<SendRoute>(c);
  ASSERT_EQ(routes.size(), 2u);
  EXPECT_EQ(routes[0].forklift, "F2");
  EXPECT_EQ(routes[1].forklift, "F1");
  EXPECT_EQ(routes[1].route.route.steps.back().arrive, 121 * kS);
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_THAT(events[0].event.note, HasSubstr("its route crosses F1, which is stuck"));
  EXPECT_THAT(events[1].event.note, HasSubstr("3 sub-routes replanned, 0 shifted, the mission ends +31.0 s"));
  EXPECT_EQ(View("F1")->order_id, "o-1");  // it still serves its order
  EXPECT_THAT(Alerts(c), IsEmpty());
}

// Routing may end a mission early (a later stop cannot be reached now): it
// reserved that route, so the forklift drives it; the order stays when the
// route still serves its unload, and goes back to the queue when it does not.
// (In a 300-forklift run with faults, such forklifts were told to wait while
// routing held them busy on that route: no mission could be planned for them.)
TEST_F(SupervisorTest, ARouteThatEndsTheMissionEarlyIsDrivenAndAnOrderItCannotFinishGoesBack) {
  Connect("F1", "D1");
  Connect("F2", "D1");  // both missions start there (one after the other, in this test's story)
  Dispatch("F1", Mission(), "o-1");
  Dispatch("F2", Mission(), "o-2");
  allocation_.held["F1"] = {"o-1"};
  allocation_.held["F2"] = {"o-2"};
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    ReplanResult r;
    r.outcome = routing::PlanOutcome::kUnreachable;
    r.reason = "sub-route to stop #2: node 'D1' cannot be reached";
    if (q.forklift == "F1") {  // to its load, and no further
      r.route = Route({{"D1", 30, 30}, {"A", 40, 40}, {"B", 50, 50}, {"C", 60, 65, 0, plan::Action::kLoad, "load-C"}});
    } else {  // to its unload, and no further
      r.route = Route({{"D1", 30, 30}, {"A", 40, 40}, {"B", 50, 50}, {"C", 60, 65, 0, plan::Action::kLoad, "load-C"},
                       {"B", 75, 75}, {"E", 85, 90, 1, plan::Action::kUnload, "dock-E"}});
    }
    return r;
  };
  for (const char* id : {"F1", "F2"}) {
    allocation_.calls.clear();
    const Commands c = Report(id, At(30, "D1", false), 30).commands;
    EXPECT_THAT(Alerts(c), IsEmpty()) << id;
    const std::vector<SendRoute> routes = All<SendRoute>(c);
    ASSERT_EQ(routes.size(), 1u) << id;
    EXPECT_EQ(routes[0].route.route.steps.size(), id == std::string("F1") ? 4u : 6u) << id;
    const std::vector<PublishEvent> events = All<PublishEvent>(c);
    ASSERT_EQ(events.size(), 1u) << id;
    EXPECT_THAT(events[0].event.note, HasSubstr("the mission ends early (sub-route to stop #2")) << id;
    if (id == std::string("F1")) {
      EXPECT_THAT(allocation_.calls, ElementsAre("release F1"));
    } else {
      EXPECT_THAT(allocation_.calls, IsEmpty());  // F2's order stays with it
    }
  }
  EXPECT_EQ(View("F1")->order_id, "");  // it cannot finish it: back in the queue
  EXPECT_EQ(View("F2")->order_id, "o-2");
  EXPECT_EQ(supervisor_->stats().waits, 0);
  EXPECT_EQ(supervisor_->stats().alerts, 0);
}

// A sound forklift that routing cannot move is not a wreck: it waits where
// it stands, in service, and its order goes to another forklift.
TEST_F(SupervisorTest, StuckForkliftWithNoWayLeftWaitsInServiceWhereItStandsAndItsOrderGoesBack) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());
  Dispatch("F1", Mission(), "o-1");
  allocation_.held["F1"] = {"o-1"};
  routing_.on_replan = [&](const ReplanQuery&) -> absl::StatusOr<ReplanResult> {
    ReplanResult stuck;
    stuck.outcome = routing::PlanOutcome::kNoRouteInWindow;
    stuck.reason = "boxed in";
    stuck.start = 31 * kS;
    return stuck;
  };
  routing_.calls.clear();
  const Commands c = Report("F1", At(30, "D1", false), 30).commands;
  EXPECT_THAT(Alerts(c), IsEmpty());
  EXPECT_THAT(All<StopForklift>(c), IsEmpty());
  EXPECT_THAT(All<SendFault>(c), IsEmpty());  // no wreck, no arc closed
  EXPECT_THAT(Arcs(routing_.calls, "close"), IsEmpty());
  EXPECT_THAT(Arcs(routing_.calls, "release"), IsEmpty());  // routing keeps it parked where it stands
  // Its route is where it stands, from when it can be there.
  const std::vector<SendRoute> routes = All<SendRoute>(c);
  ASSERT_EQ(routes.size(), 1u);
  EXPECT_EQ(routes[0].forklift, "F1");
  ASSERT_EQ(routes[0].route.route.steps.size(), 1u);
  EXPECT_EQ(Name(routes[0].route.route.steps[0].node), "D1");
  EXPECT_EQ(routes[0].route.route.steps[0].arrive, 31 * kS);
  EXPECT_THAT(allocation_.calls, Contains("release F1").Times(2));  // at its Hello, and now
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note,
              HasSubstr("waits at node D1 in service, its order back in the queue: cannot be rerouted (boxed in)"));
  EXPECT_NE(View("F1")->state, ForkliftState::kOutOfService);
  EXPECT_EQ(View("F1")->order_id, "");
  EXPECT_EQ(supervisor_->stats().waits, 1);
  EXPECT_EQ(supervisor_->stats().alerts, 0);
  // Once there, it is idle: the dispatcher's to give work again.
  const Outcome there = Report("F1", At(32, "D1"), 32);
  ASSERT_THAT(there.status, IsOk());
  EXPECT_EQ(View("F1")->state, ForkliftState::kIdle);
  EXPECT_THAT(allocation_.calls, Not(Contains(HasSubstr("done"))));
}

// Away from home, a forklift that routing cannot move on its mission drives
// home when there is a way: standing for good on a lane that every mission
// drives (the dock lane of a generated warehouse) hemmed in the forklifts
// planned through it, and those behind them (300 forklifts, 2026-12-25).
TEST_F(SupervisorTest, StuckForkliftAwayFromHomeGoesHomeWhenItCanAndItsOrderGoesBack) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  Dispatch("F2", Errand(), "o-2");
  allocation_.held["F1"] = {"o-1"};
  ASSERT_THAT(Report("F2", At(10, "F"), 10).status, IsOk());
  ASSERT_THAT(Report("F1", At(20, "B"), 20).status, IsOk());
  routing_.on_replan = [&](const ReplanQuery&) -> absl::StatusOr<ReplanResult> {
    ReplanResult stuck;
    stuck.outcome = routing::PlanOutcome::kUnreachable;
    stuck.reason = "node 'C' cannot be reached";
    stuck.start = 31 * kS;
    return stuck;
  };
  std::vector<MissionQuery> asked;
  routing_.on_mission = [&](const MissionQuery& q) -> absl::StatusOr<MissionResult> {
    asked.push_back(q);
    MissionResult m;
    m.route = Route({{"B", 32, 32}, {"A", 42, 42}, {"D1", 52, 52, 0}});
    return m;
  };
  const Commands c = Report("F1", At(40, "B", false), 40).commands;
  ASSERT_EQ(asked.size(), 1u);
  ASSERT_EQ(asked[0].stops.size(), 1u);
  EXPECT_EQ(Name(asked[0].stops[0].node), "D1");
  EXPECT_GE(asked[0].start, 31 * kS);
  const std::vector<SendRoute> routes = All<SendRoute>(c);
  ASSERT_EQ(routes.size(), 1u);
  EXPECT_EQ(Name(routes[0].route.route.steps.back().node), "D1");
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note, HasSubstr("goes home to D1, its order back in the queue: cannot be rerouted"));
  EXPECT_THAT(Alerts(c), IsEmpty());
  EXPECT_THAT(allocation_.calls, Contains("release F1").Times(2));  // at its Hello, and now
  EXPECT_EQ(View("F1")->order_id, "");
  EXPECT_EQ(supervisor_->stats().sent_home, 1);
  EXPECT_EQ(supervisor_->stats().waits, 0);
  // No way home either: it waits where it stands.
  asked.clear();
  routing_.on_mission = [&](const MissionQuery& q) -> absl::StatusOr<MissionResult> {
    asked.push_back(q);
    return NoMission(routing::PlanOutcome::kUnreachable, "no way home");
  };
  const Commands c2 = Report("F2", At(45, "F", false), 45).commands;
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_EQ(Name(asked[0].stops[0].node), "D2");
  const std::vector<SendRoute> waits = All<SendRoute>(c2);
  ASSERT_EQ(waits.size(), 1u);
  ASSERT_EQ(waits[0].route.route.steps.size(), 1u);
  EXPECT_EQ(Name(waits[0].route.route.steps[0].node), "F");
  EXPECT_EQ(supervisor_->stats().waits, 1);
  EXPECT_EQ(supervisor_->stats().sent_home, 1);
}

// The CI failure of 2026-12-24: F2 stuck at a dead end behind a blocked arc,
// F1 driving in to where F2 stands. Routing can move neither; before, F1 was
// taken out as a wreck that closed the only way out for F2, which was then
// taken out too, and F1's order (at F2's node) was never served again.
TEST_F(SupervisorTest, TwoForkliftsInEachOthersWayBothWaitInServiceAndNoArcIsClosed) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  Dispatch("F2", Errand(), "o-2");
  allocation_.held["F1"] = {"o-1"};
  allocation_.held["F2"] = {"o-2"};
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    ReplanResult stuck;
    stuck.outcome = routing::PlanOutcome::kNoRouteInWindow;
    stuck.reason = absl::StrCat(q.forklift, " is boxed in");
    stuck.start = 31 * kS;
    if (q.forklift == "F2") stuck.crossing_forklifts = {"F1"};
    return stuck;
  };
  routing_.on_mission = [&](const MissionQuery& q) -> absl::StatusOr<MissionResult> {
    MissionResult m;
    m.outcome = routing::PlanOutcome::kUnreachable;
    m.reason = absl::StrCat(q.forklift, " cannot get out");
    return m;
  };
  ForkliftReport blocked = At(30, "D2", false);
  blocked.problem = Problem::kBlockedArc;
  blocked.arc_from = N("D2");
  blocked.arc_to = N("F");
  const Commands c = Report("F2", blocked, 30).commands;
  EXPECT_THAT(Alerts(c), IsEmpty());
  EXPECT_THAT(All<SendFault>(c), IsEmpty());
  EXPECT_THAT(Arcs(routing_.calls, "close"), IsEmpty());  // the blocked arc alone, with the replan
  // F1 waits first (where it stands), then F2, each on a one-step route.
  const std::vector<SendRoute> routes = All<SendRoute>(c);
  ASSERT_EQ(routes.size(), 2u);
  EXPECT_EQ(routes[0].forklift, "F1");
  EXPECT_EQ(routes[1].forklift, "F2");
  for (const SendRoute& r : routes) EXPECT_EQ(r.route.route.steps.size(), 1u) << r.forklift;
  EXPECT_EQ(Name(routes[1].route.route.steps[0].node), "D2");
  for (const char* id : {"F1", "F2"}) {
    EXPECT_NE(View(id)->state, ForkliftState::kOutOfService) << id;
    EXPECT_EQ(View(id)->order_id, "") << id;
    EXPECT_THAT(allocation_.calls, Contains(absl::StrCat("release ", id)).Times(2)) << id;
  }
  EXPECT_EQ(supervisor_->stats().waits, 2);
  EXPECT_EQ(supervisor_->stats().closed_arcs, 1);  // the one reported
}

// Each forklift that waits has those planned through its node rerouted in
// turn, three deep on the stack and deeper from a queue (the service's thread
// for it, or the next Tick): every sound forklift of the chain waits in service. Until
// 2026-12-25 the one still stuck at the third level was taken out, and its
// wreck closed the arcs round it (at 300 forklifts with blocked arcs, 85 taken
// out in 150 s). Only a forklift routing gives no answer for is taken out,
// and it comes back when a fault clears.
TEST_F(SupervisorTest, AChainOfForkliftsInTheWayAllWaitInServiceHoweverLong) {
  ResetQuiet();
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Connect("F4", "G");
  Connect("F5", "E");
  Dispatch("F1", Mission());
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 1000, 1000, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 1000, 1000, 0}}));
  Dispatch("F4", Route({{"G", 0, 0}, {"C", 1000, 1000, 0}}));
  Dispatch("F5", Route({{"E", 0, 0}, {"F", 1000, 1000, 0}}));
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    if (q.forklift == "F5") return absl::UnavailableError("routing is down");
    return Stuck("boxed in", 30, {absl::StrCat("F", q.forklift[1] - '0' + 1)});
  };
  routing_.on_mission = [&](const MissionQuery&) -> absl::StatusOr<MissionResult> {
    return NoMission(routing::PlanOutcome::kNoRouteInWindow, "still boxed in");
  };
  const Commands c = Report("F1", At(30, "D1", false), 30).commands;
  EXPECT_THAT(routing_.calls, ::testing::IsSupersetOf({"replan F1 from D1", "replan F2 from D2", "replan F3 from D3"}));
  EXPECT_THAT(routing_.calls, Not(Contains("replan F4 from G")));  // the fourth level: queued
  EXPECT_THAT(Alerts(c), IsEmpty());
  EXPECT_EQ(supervisor_->stats().waits, 3);

  const Commands tick = Tick();
  EXPECT_THAT(routing_.calls, Contains("replan F4 from G").Times(1));
  EXPECT_THAT(routing_.calls, Contains("replan F5 from E").Times(1));
  // F4 waits like the others; F5, with no answer from routing, is taken out.
  ASSERT_THAT(Alerts(tick), ElementsAre(HasSubstr("forklift F5 out of service: cannot be rerouted (routing is down)")));
  for (const char* id : {"F1", "F2", "F3", "F4"}) EXPECT_NE(View(id)->state, ForkliftState::kOutOfService) << id;
  EXPECT_EQ(View("F5")->state, ForkliftState::kOutOfService);
  EXPECT_EQ(supervisor_->stats().waits, 4);
  EXPECT_EQ(supervisor_->stats().alerts, 1);
  EXPECT_THAT(Alerts(Tick()), IsEmpty());  // nothing left in the queue

  // An operator clears a fault: the one taken out is tried again.
  Fault block;
  block.kind = FaultKind::kBlockArc;
  block.arc_from = "A";
  block.arc_to = "B";
  absl::StatusOr<FaultOutcome> injected = Inject(block);
  ASSERT_THAT(injected.status(), IsOk());
  absl::StatusOr<FaultOutcome> cleared = Clear(injected->fault.id);
  ASSERT_THAT(cleared.status(), IsOk());
  const std::vector<EndLink> ended = All<EndLink>(cleared->commands);
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].forklift, "F5");  // it comes back through a new Hello
}

// Two chains cross the same forklift at once (the queue's thread and a
// report): F2 is replanned one at a time, the second after the first's answer.
// Before, the second replan asked routing from what the monitor knew before
// the first's answer, for stops routing no longer had ("has no stop #1 left
// in its mission"), and F2 was taken out (14 alerts at 300 forklifts).
TEST_F(SupervisorTest, AForkliftBeingReroutedIsQueuedNotReplannedTwiceAtOnce) {
  ResetQuiet();
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Dispatch("F1", Mission());
  Dispatch("F2", Route({{"D2", 0, 0}, {"F", 1000, 1000, 0}}));
  Dispatch("F3", Route({{"D3", 0, 0}, {"G", 10, 10, 0}}));  // late at 30 s
  int inside = 0, most_inside = 0, f2_replans = 0;
  routing_.on_replan = [&](const ReplanQuery& q) -> absl::StatusOr<ReplanResult> {
    if (q.forklift == "F2") {
      ++inside;
      most_inside = std::max(most_inside, inside);
      if (++f2_replans == 1) {
        // Meanwhile F3 reports: it is stuck too, and F2 crosses it.
        Recorder meanwhile;
        EXPECT_THAT(supervisor_->Report("F3", At(30, "D3", false), meanwhile), IsOk());
      }
      --inside;
      return Replanned(Name(q.node).c_str(), TicksToSeconds(q.time));
    }
    return Stuck("boxed in", 31, {"F2"});
  };
  routing_.on_mission = [&](const MissionQuery&) -> absl::StatusOr<MissionResult> {
    return NoMission(routing::PlanOutcome::kNoRouteInWindow, "still boxed in");
  };
  ASSERT_THAT(Report("F1", At(30, "D1", false), 30).status, IsOk());
  EXPECT_EQ(f2_replans, 1);  // F3's reroute of F2 is queued
  recorder_ = Recorder();
  EXPECT_TRUE(supervisor_->RerouteDeferred(recorder_, absl::Seconds(10)));
  EXPECT_EQ(f2_replans, 2);
  EXPECT_EQ(most_inside, 1);
  EXPECT_THAT(Alerts(recorder_.got), IsEmpty());
  EXPECT_EQ(supervisor_->stats().alerts, 0);
}

TEST_F(SupervisorTest, WithoutRoutingALateForkliftIsAnAlert) {
  Reset(nullptr);
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  const Commands c = Report("F1", At(30, "D1", false), 30).commands;
  EXPECT_THAT(Alerts(c), ElementsAre(HasSubstr("needs a new route, but no routing service is configured")));
  EXPECT_THAT(All<SendRoute>(c), IsEmpty());
  EXPECT_EQ(supervisor_->stats().alerts, 1);
}

// --- Status 2 ---------------------------------------------------------------

TEST_F(SupervisorTest, FaultyForkliftIsStoppedReleasedAndLeavesAWreck) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  allocation_.held["F1"] = {"o-1"};
  ASSERT_THAT(Report("F1", At(10, "A"), 10).status, IsOk());
  ForkliftReport r = At(11, "A", false);
  r.problem = Problem::kFault;
  const Commands c = Report("F1", r, 11).commands;
  ASSERT_THAT(Alerts(c), ElementsAre("forklift F1 out of service: forklift 'F1' reported a fault at (10, 0)"));
  const std::vector<StopForklift> stops = All<StopForklift>(c);
  ASSERT_EQ(stops.size(), 1u);
  EXPECT_THAT(stops[0].reason, HasSubstr("out of service"));
  EXPECT_GT(stops[0].seq, 1);  // after its route
  EXPECT_THAT(routing_.calls, Contains("release F1").Times(2));
  EXPECT_THAT(allocation_.calls, Contains("release F1").Times(2));
  const std::vector<SendFault> wreck = All<SendFault>(c);
  ASSERT_EQ(wreck.size(), 1u);
  EXPECT_THAT(wreck[0].to, ElementsAre("F2"));
  EXPECT_EQ(wreck[0].fault.forklift_id, "F1");
  ASSERT_TRUE(wreck[0].fault.position.has_value());
  EXPECT_DOUBLE_EQ(wreck[0].fault.position->x, 10.0);
  EXPECT_DOUBLE_EQ(wreck[0].fault.radius_m, WreckRadiusM());
  EXPECT_THAT(Arcs(routing_.calls, "close"), ElementsAre("close D1-A fault-1", "close A-B fault-1"));
  const SupervisorStats stats = supervisor_->stats();
  EXPECT_EQ(stats.alerts, 1);
  EXPECT_EQ(stats.closed_arcs, 2);
  EXPECT_EQ(stats.faults_active, 1);
  EXPECT_EQ(stats.faults_injected[static_cast<size_t>(FaultKind::kKillForklift)], 1);
  EXPECT_EQ(stats.forklifts[static_cast<size_t>(ForkliftState::kOutOfService)], 1);
  const std::optional<ForkliftView> v = View("F1");
  EXPECT_EQ(v->order_id, "");
  // Out of service, its reports are refused; its trajectory ends when it was taken out.
  EXPECT_THAT(Report("F1", At(12, "A"), 12).status, StatusIs(absl::StatusCode::kFailedPrecondition));
  const std::vector<Trajectory> t = supervisor_->Trajectories();
  ASSERT_EQ(t.size(), 2u);
  EXPECT_TRUE(t[0].out_of_service);
  ASSERT_FALSE(t[0].visits.empty());
  EXPECT_THAT(t[0].visits.back().depart, Optional(11 * kS));
}

TEST_F(SupervisorTest, SilentForkliftIsTakenOutOnceItsLinkEndedAndItsWreckLeft) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F1", At(1, "D1"), 1).status, IsOk());
  ASSERT_THAT(Report("F2", At(7, "D2"), 7).status, IsOk());
  Now(11);  // F1 silent for 10 s exactly: not yet
  EXPECT_THAT(Tick(), IsEmpty());
  Now(12);
  const Commands c = Tick();
  ASSERT_THAT(Alerts(c), ElementsAre("forklift F1 out of service: forklift 'F1' silent for 11.000 s"));
  EXPECT_EQ(All<StopForklift>(c).size(), 1u);
  const std::vector<EndLink> ended = All<EndLink>(c);
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].forklift, "F1");
  EXPECT_EQ(All<SendFault>(c).size(), 1u);  // its wreck, to F2
  Now(13);
  EXPECT_THAT(Alerts(Tick()), IsEmpty());  // once
  EXPECT_EQ(supervisor_->stats().alerts, 1);
}

TEST_F(SupervisorTest, ForkliftWhoseReportIsBeingActedOnIsNotSilent) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  Commands during;
  routing_.on_replan = [&](const ReplanQuery&) -> absl::StatusOr<ReplanResult> {
    Now(60);  // the replan takes long; its next report waits on the link meanwhile
    Recorder inner;
    supervisor_->Tick(inner);
    during = inner.got;
    return Replanned("D1", 60);
  };
  ASSERT_THAT(Report("F1", At(30, "D1", false), 30).status, IsOk());
  EXPECT_THAT(during, IsEmpty());
  EXPECT_EQ(View("F1")->state, ForkliftState::kMoving);
  // Done acting at 60 s: the monitor listens to its link again from then on
  // (its next report was waiting there), so its silence counts from 60 s.
  Now(70);
  EXPECT_THAT(Alerts(Tick()), IsEmpty());
  Now(71);
  EXPECT_THAT(Alerts(Tick()), ElementsAre(HasSubstr("silent for 11.000 s")));
}

// Issue 13: under load, forklifts that kept reporting were taken for silent.
// Silence is what the link says, measured when a report arrives, not from the
// time the forklift stamped on it: a report that waited on a backlogged link
// (or in a busy monitor) still says the forklift is alive.
TEST_F(SupervisorTest, AReportThatWaitedOnTheLinkIsNoSilence) {
  Connect("F1", "D1");
  ASSERT_THAT(Report("F1", At(1, "D1"), 1).status, IsOk());
  // Observed at 2 s, received at 14 s: it waited 12 s on the link.
  ASSERT_THAT(Report("F1", At(2, "D1"), 14).status, IsOk());
  EXPECT_THAT(Alerts(Tick()), IsEmpty());
  EXPECT_EQ(View("F1")->last_report, 2 * kS);  // the listing keeps its own time
  Now(24);
  EXPECT_THAT(Alerts(Tick()), IsEmpty());
  Now(25);  // nothing heard for 11 s now
  EXPECT_THAT(Alerts(Tick()), ElementsAre(HasSubstr("silent for 11.000 s")));
}

// Its report is being handled for as long as its commands are carried out
// (the body relay's writes may block on slow streams): the link is not read
// meanwhile, so the forklift cannot be judged silent then, nor right after.
TEST_F(SupervisorTest, ForkliftIsNotSilentWhileItsCommandsAreCarriedOut) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Hold("F2", "D2");  // on a route: told of F1's body
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());
  class SlowSink final : public CommandSink {
   public:
    explicit SlowSink(std::function<void()> slow) : slow_(std::move(slow)) {}
    void Execute(const Commands& commands) override {
      if (!All<BodySeen>(commands).empty()) slow_();
    }

   private:
    std::function<void()> slow_;
  };
  Commands during;
  SlowSink slow([&] {
    Now(16);  // the writes of F1's body to F2 take 15 s
    Recorder inner;
    supervisor_->Tick(inner);
    during = inner.got;
  });
  clock_.Advance(SecondsToTicks(1) - clock_.Now());
  ASSERT_THAT(supervisor_->Report("F1", At(1, "D1"), slow), IsOk());
  EXPECT_THAT(Alerts(during), Not(Contains(HasSubstr("F1"))));
  EXPECT_THAT(Alerts(during), ElementsAre(HasSubstr("'F2' silent for 15.000 s")));  // F2 said nothing
  EXPECT_THAT(Alerts(Tick()), IsEmpty());  // at 16 s, just after
  EXPECT_EQ(View("F1")->state, ForkliftState::kIdle);
}

TEST_F(SupervisorTest, LostLinkIsStatusTwoAtOnce) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  ASSERT_THAT(Report("F1", At(1, "D1", false), 1).status, IsOk());
  Now(2);
  const Commands c = Disconnect("F1", std::nullopt);
  EXPECT_THAT(Alerts(c), ElementsAre(HasSubstr("'F1' lost its link to the fleet monitor")));
  EXPECT_THAT(All<StopForklift>(c), IsEmpty());  // it cannot hear
  const std::vector<SendFault> wreck = All<SendFault>(c);
  ASSERT_EQ(wreck.size(), 1u);
  EXPECT_THAT(wreck[0].to, ElementsAre("F2"));
  EXPECT_EQ(View("F1")->state, ForkliftState::kOutOfService);
  EXPECT_THAT(allocation_.calls, Contains("release F1").Times(2));
  // A second end of the same link changes nothing.
  EXPECT_THAT(Disconnect("F1", std::nullopt), IsEmpty());
}

TEST_F(SupervisorTest, GoodbyeSignsOffWithoutAnAlertOrAWreck) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F1", At(1, "D1"), 1).status, IsOk());
  const Commands c = Disconnect("F1", std::string("shift over"));
  EXPECT_THAT(Alerts(c), IsEmpty());
  EXPECT_THAT(All<SendFault>(c), IsEmpty());
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].event.note, "signed off (shift over): out of service until it connects again");
  ASSERT_TRUE(events[0].event.status.has_value());
  EXPECT_EQ(events[0].event.status->state, ForkliftState::kOutOfService);
  EXPECT_EQ(supervisor_->stats().alerts, 0);
  EXPECT_TRUE(supervisor_->ActiveFaults().empty());
}

// Issue 13: at the end of a 1,000-forklift run, forklifts that had signed off
// were released in routing while their bodies stood on, and forklifts still
// at work were planned into their nodes (three conflicts in the last seconds
// of a run). A forklift that signs off stays parked in routing where it
// stands, until it connects again.
TEST_F(SupervisorTest, AForkliftThatSignsOffKeepsItsNodeInRouting) {
  Connect("F1", "D1");
  ASSERT_THAT(Report("F1", At(1, "D1"), 1).status, IsOk());
  Now(3);
  (void)Disconnect("F1", std::string("shift over"));
  EXPECT_THAT(routing_.calls, Contains("release F1").Times(1));  // only the one of its Hello
  EXPECT_THAT(routing_.calls, Contains("park F1 D1 3000"));
}

// One that stops where routing cannot keep it (on an arc, or at a node that
// others are planned through) is an obstacle there: a wreck, told to the
// others, until it connects again.
TEST_F(SupervisorTest, AForkliftThatSignsOffWhereItCannotBeParkedLeavesAWreck) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F1", At(1, "D1"), 1).status, IsOk());
  routing_.park_status = absl::AlreadyExistsError("node 'D1' is held by forklift 'F2' from 4 s");
  const Commands c = Disconnect("F1", std::string("shift over"));
  EXPECT_THAT(routing_.calls, Contains("release F1").Times(2));
  EXPECT_THAT(LogsOf(c, LogLevel::kWarn), Contains(HasSubstr("forklift F1 not held at node D1 in routing")));
  const std::vector<SendFault> wreck = All<SendFault>(c);
  ASSERT_EQ(wreck.size(), 1u);
  EXPECT_THAT(wreck[0].to, ElementsAre("F2"));
  EXPECT_THAT(Alerts(c), IsEmpty());
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_THAT(events[0].event.note, HasSubstr("where it cannot be parked"));
}

TEST_F(SupervisorTest, LinksThatEndWhileTheMonitorStopsAreNotLost) {
  Connect("F1", "D1");
  supervisor_->Stop();
  EXPECT_THAT(Disconnect("F1", std::nullopt), IsEmpty());
  EXPECT_EQ(View("F1")->state, ForkliftState::kIdle);
}

TEST_F(SupervisorTest, ForkliftBackAfterALostLinkStartsAfreshAndItsWreckIsTowed) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission(), "o-1");
  ASSERT_THAT(Report("F1", At(1, "D1", false), 1).status, IsOk());
  (void)Disconnect("F1", std::nullopt);
  ASSERT_EQ(supervisor_->ActiveFaults().size(), 1u);
  routing_.calls.clear();
  allocation_.calls.clear();
  Now(20);
  const Commands back = Connect("F1", "D1");
  EXPECT_THAT(allocation_.calls, ElementsAre("release F1"));
  EXPECT_THAT(routing_.calls, ElementsAre("release F1", "open D1-A fault-1", "register F1 at D1 t=20000 heading=0"));
  const std::vector<SendFaultCleared> towed = All<SendFaultCleared>(back);
  ASSERT_EQ(towed.size(), 1u);
  EXPECT_EQ(towed[0].fault_id, "fault-1");
  EXPECT_THAT(towed[0].to, ElementsAre("F2"));
  EXPECT_TRUE(supervisor_->ActiveFaults().empty());
  EXPECT_EQ(supervisor_->stats().closed_arcs, 0);
  const std::optional<ForkliftView> v = View("F1");
  EXPECT_EQ(v->state, ForkliftState::kIdle);
  EXPECT_EQ(v->order_id, "");
  EXPECT_FALSE(v->route.has_value());
  const std::vector<Trajectory> t = supervisor_->Trajectories();
  ASSERT_FALSE(t[0].out_of_service);
  EXPECT_EQ(t[0].visits.back().arrive, 20 * kS);  // where it says it stands, from now
}

TEST_F(SupervisorTest, ClearingTheWreckOfAKilledForkliftBringsItBack) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Fault kill;
  kill.kind = FaultKind::kKillForklift;
  kill.forklift_id = "F1";
  absl::StatusOr<FaultOutcome> injected = Inject(kill);
  ASSERT_THAT(injected.status(), IsOk());
  const std::vector<SendFault> to_it = All<SendFault>(injected->commands);
  ASSERT_EQ(to_it.size(), 1u);
  EXPECT_THAT(to_it[0].to, ElementsAre("F1"));
  EXPECT_TRUE(to_it[0].targeted);
  ForkliftReport dead = At(3, "D1", false);
  dead.problem = Problem::kFault;
  const Commands c = Report("F1", dead, 3).commands;
  const std::vector<SendFault> wreck = All<SendFault>(c);
  ASSERT_EQ(wreck.size(), 1u);
  EXPECT_EQ(wreck[0].fault.id, injected->fault.id);  // the same fault, now with its position
  EXPECT_TRUE(wreck[0].fault.position.has_value());
  EXPECT_EQ(supervisor_->stats().faults_injected[static_cast<size_t>(FaultKind::kKillForklift)], 1);

  absl::StatusOr<FaultOutcome> cleared = Clear(injected->fault.id);
  ASSERT_THAT(cleared.status(), IsOk());
  EXPECT_THAT(Arcs(routing_.calls, "open"), ElementsAre(absl::StrCat("open D1-A ", injected->fault.id)));
  const std::vector<SendFaultCleared> notices = All<SendFaultCleared>(cleared->commands);
  ASSERT_EQ(notices.size(), 1u);
  EXPECT_THAT(notices[0].to, ElementsAre("F1", "F2"));
  const std::vector<EndLink> ended = All<EndLink>(cleared->commands);
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].forklift, "F1");
  EXPECT_THAT(Clear(injected->fault.id).status(), StatusIs(absl::StatusCode::kNotFound));
}

// --- Orders -----------------------------------------------------------------

TEST_F(SupervisorTest, OrderIsDoneWhenTheForkliftLeavesItsLastUnload) {
  Connect("F1", "D1");
  Dispatch("F1", Mission(), "o-1");
  for (auto [t, node] : std::vector<std::pair<double, const char*>>{{10, "A"}, {20, "B"}, {30, "C"}, {45, "B"}}) {
    ASSERT_THAT(Report("F1", At(t, node), t).status, IsOk());
  }
  ASSERT_THAT(Report("F1", At(55, "E"), 55).status, IsOk());
  EXPECT_THAT(allocation_.calls, Not(Contains(HasSubstr("done"))));  // still unloading
  ForkliftReport leaving = At(61, "E", false);
  leaving.node_events = {{N("E"), /*departed=*/true, 60 * kS}};
  ASSERT_THAT(Report("F1", leaving, 61).status, IsOk());
  EXPECT_THAT(allocation_.calls, Contains("done o-1 by F1 t=61000"));
  EXPECT_EQ(supervisor_->stats().orders_done, 1);
  const std::optional<ForkliftView> v = View("F1");
  EXPECT_EQ(v->order_id, "");
  EXPECT_EQ(v->last_done_order_id, "o-1");
  EXPECT_EQ(v->state, ForkliftState::kMoving);  // on its way home
}

TEST_F(SupervisorTest, RouteDoneFinishesTheOrderAndTheForkliftIsIdle) {
  Connect("F1", "D1");
  Dispatch("F1", Route({{"D1", 0, 0}, {"A", 10, 10, 0, plan::Action::kUnload, "dock-E"}}), "o-2");
  allocation_.done_status = absl::UnavailableError("allocation is down");
  ForkliftReport done = At(12, "A");
  done.route_done = true;
  const Commands c = Report("F1", done, 12).commands;
  EXPECT_THAT(allocation_.calls, Contains("done o-2 by F1 t=12000"));
  EXPECT_EQ(supervisor_->stats().orders_done, 0);  // not recorded there
  const std::vector<PublishEvent> events = All<PublishEvent>(c);
  ASSERT_EQ(events.size(), 1u);
  ASSERT_TRUE(events[0].event.status.has_value());
  EXPECT_EQ(events[0].event.status->state, ForkliftState::kIdle);
  EXPECT_EQ(events[0].event.status->last_done_order_id, "o-2");
}

// A listing without routes (the dispatcher's, every round) copies none, but
// still says where each route ends.
TEST_F(SupervisorTest, FleetWithoutRoutesKeepsWhereEachRouteEnds) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Dispatch("F1", Mission());
  std::map<std::string, ForkliftView> full, basic;
  for (ForkliftView& v : supervisor_->Fleet()) full[v.id] = std::move(v);
  for (ForkliftView& v : supervisor_->Fleet(/*with_routes=*/false)) basic[v.id] = std::move(v);
  ASSERT_EQ(full.size(), 2u);
  ASSERT_EQ(basic.size(), 2u);
  ASSERT_TRUE(full["F1"].route.has_value());
  EXPECT_EQ(full["F1"].destination_node, full["F1"].route->route.steps.back().node);
  EXPECT_FALSE(basic["F1"].route.has_value());
  EXPECT_EQ(basic["F1"].destination_node, full["F1"].destination_node);
  EXPECT_NE(basic["F1"].destination_node, map::kNoNode);
  EXPECT_EQ(basic["F2"].destination_node, map::kNoNode);  // idle: no route
  EXPECT_EQ(basic["F1"].state, full["F1"].state);
  EXPECT_EQ(basic["F1"].home_node, full["F1"].home_node);
}

TEST_F(SupervisorTest, TrajectoryFollowsTheNodeEvents) {
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  ForkliftReport r = At(10, "A");
  r.node_events = {{N("D1"), true, 1 * kS}, {N("A"), false, 10 * kS}};
  ASSERT_THAT(Report("F1", r, 10).status, IsOk());
  const std::vector<Trajectory> t = supervisor_->Trajectories();
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].visits.size(), 2u);
  EXPECT_EQ(Name(t[0].visits[0].node), "D1");
  EXPECT_THAT(t[0].visits[0].depart, Optional(1 * kS));
  EXPECT_EQ(Name(t[0].visits[1].node), "A");
  EXPECT_EQ(t[0].visits[1].arrive, 10 * kS);
  EXPECT_FALSE(t[0].visits[1].depart.has_value());
  EXPECT_EQ(supervisor_->TrajectoriesKeptSince(), 0);  // every visit kept
}

// With a retention window, what a forklift's trajectory holds stops growing
// with the warehouse's time: a visit that ended before the window goes when
// a new one comes, the open one stays.
TEST_F(SupervisorTest, TrajectoryKeepsTheVisitsOfItsRetentionWindow) {
  MonitorConfig config = Config();
  config.trajectory_retention = 30 * kS;
  Reset(&routing_, config);
  Connect("F1", "D1");
  Dispatch("F1", Mission());
  const auto report = [&](int t, absl::string_view at, NodeEvent left, NodeEvent came) {
    ForkliftReport r = At(t, at);
    r.node_events = {left, came};
    ASSERT_THAT(Report("F1", r, t).status, IsOk()) << t;
  };
  report(10, "A", {N("D1"), true, 1 * kS}, {N("A"), false, 10 * kS});
  report(20, "B", {N("A"), true, 11 * kS}, {N("B"), false, 20 * kS});
  report(35, "C", {N("B"), true, 21 * kS}, {N("C"), false, 30 * kS});
  ASSERT_EQ(supervisor_->Trajectories()[0].visits.size(), 4u);  // D1 left at 1 s: still in the window at 30 s
  report(46, "B", {N("C"), true, 36 * kS}, {N("B"), false, 45 * kS});
  const std::vector<Trajectory> t = supervisor_->Trajectories();
  ASSERT_EQ(t.size(), 1u);
  // At 45 s the window starts at 15 s: D1 (left at 1 s) and A (at 11 s) went.
  ASSERT_EQ(t[0].visits.size(), 3u);
  EXPECT_EQ(Name(t[0].visits[0].node), "B");
  EXPECT_EQ(t[0].visits[0].arrive, 20 * kS);
  EXPECT_EQ(Name(t[0].visits[1].node), "C");
  EXPECT_EQ(Name(t[0].visits[2].node), "B");
  EXPECT_FALSE(t[0].visits[2].depart.has_value());
  EXPECT_EQ(supervisor_->TrajectoriesKeptSince(), clock_.Now() - 30 * kS);
}

// --- Reports, bodies, faults --------------------------------------------------

TEST_F(SupervisorTest, BadReportsAreRefusedWithoutEffect) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());
  ForkliftReport fast = At(2, "D1");
  fast.speed_factor = 1.5;
  Outcome out = Report("F1", fast, 2);
  EXPECT_THAT(out.status, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("speed_factor")));
  EXPECT_THAT(out.commands, IsEmpty());  // not even its body is relayed
  ForkliftReport stalled = At(2, "D1");
  stalled.stalled_until_s = -1;
  EXPECT_THAT(Report("F1", stalled, 2).status, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("stalled")));
  EXPECT_EQ(supervisor_->stats().reports, 1);
  EXPECT_THAT(routing_.calls, Not(Contains(HasSubstr("speed"))));
  // Older than the last report: refused by the progress monitor.
  EXPECT_THAT(Report("F2", At(0.5, "D2"), 2).status, StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST_F(SupervisorTest, BodiesAreRelayedToTheForkliftsInRange) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Hold("F2", "D2");
  Hold("F3", "D3");
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());  // 10 m from D1
  ASSERT_THAT(Report("F3", At(1, "D3"), 1).status, IsOk());  // 60 m from D1
  ForkliftReport r = AtXY(2, 1.0, 0.5, 90.0);
  r.speed_mps = 0.8;
  const std::vector<BodySeen> seen = All<BodySeen>(Report("F1", r, 2).commands);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_THAT(seen[0].to, ElementsAre("F2"));
  EXPECT_EQ(seen[0].forklift, "F1");
  EXPECT_DOUBLE_EQ(seen[0].pose.x, 1.0);
  EXPECT_DOUBLE_EQ(seen[0].pose.heading_deg, 90.0);
  EXPECT_DOUBLE_EQ(seen[0].speed_mps, 0.8);
  EXPECT_EQ(seen[0].time, 2 * kS);
}

// A body standing still is relayed again only every kBodyRefresh (its
// receivers keep it that long and more), a moving one with every report, and
// a forklift that comes within range gets it at the next report.
TEST_F(SupervisorTest, StillBodiesAreRelayedOncePerRefresh) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Connect("F3", "D3");
  Hold("F2", "D2");
  Hold("F3", "D3");
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());  // 10 m from D1
  ASSERT_THAT(Report("F3", At(1, "D3"), 1).status, IsOk());  // 60 m from D1
  auto to = [&](const Commands& c) {
    std::vector<std::string> out;
    for (const BodySeen& b : All<BodySeen>(c)) out.insert(out.end(), b.to.begin(), b.to.end());
    return out;
  };
  EXPECT_THAT(to(Report("F1", At(2, "D1"), 2).commands), ElementsAre("F2"));
  EXPECT_THAT(to(Report("F1", At(3, "D1"), 3).commands), IsEmpty());  // still, and F2 has it
  const double refresh_s = TicksToSeconds(kBodyRefresh);
  EXPECT_THAT(to(Report("F1", At(2 + refresh_s - 0.5, "D1"), 2 + refresh_s - 0.5).commands), IsEmpty());
  EXPECT_THAT(to(Report("F1", At(2 + refresh_s, "D1"), 2 + refresh_s).commands), ElementsAre("F2"));
  // F3 drives up to 15 m from D1: F1, still, is relayed to it at once.
  ASSERT_THAT(Report("F3", AtXY(8, 15, 0), 8).status, IsOk());
  EXPECT_THAT(to(Report("F1", At(8.5, "D1"), 8.5).commands), ElementsAre("F3"));
  // Moving (a speed), F1 goes to both with every report.
  ForkliftReport moving = AtXY(9, 0.5, 0, 0);
  moving.speed_mps = 0.5;
  EXPECT_THAT(to(Report("F1", moving, 9).commands), ElementsAre("F2", "F3"));
  moving.time = 10 * kS;
  moving.pose->x = 1.0;
  EXPECT_THAT(to(Report("F1", moving, 10).commands), ElementsAre("F2", "F3"));
  // A forklift whose link ended gets nothing.
  (void)Disconnect("F2", std::string("off duty"));
  moving.time = 11 * kS;
  moving.pose->x = 1.5;
  EXPECT_THAT(to(Report("F1", moving, 11).commands), ElementsAre("F3"));
}

// Issue 13: most of a big fleet stands idle, and each body relayed to it was
// one more stream write. Only forklifts on a route are told of bodies (an
// idle or out-of-service one does not drive); one whose route starts gets the
// bodies near it at once, with the route, and then those that move.
TEST_F(SupervisorTest, OnlyForkliftsOnARouteAreToldOfBodiesAndARouteBringsTheStillOnes) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  ASSERT_THAT(Report("F2", At(1, "D2"), 1).status, IsOk());  // idle, 10 m from D1
  ForkliftReport moving = AtXY(2, 0.5, 0, 0);
  moving.speed_mps = 0.5;
  EXPECT_THAT(All<BodySeen>(Report("F1", moving, 2).commands), IsEmpty());  // F2 stands idle
  ASSERT_THAT(Report("F1", At(3, "D1"), 3).status, IsOk());                 // F1 stops at D1
  absl::StatusOr<Commands> sent = DispatchCall("F2", Errand(), "");
  ASSERT_THAT(sent, IsOk());
  ASSERT_EQ(All<SendRoute>(*sent).size(), 1u);
  const std::vector<BodySeen> with_route = All<BodySeen>(*sent);
  ASSERT_EQ(with_route.size(), 1u);
  EXPECT_THAT(with_route[0].to, ElementsAre("F2"));
  EXPECT_EQ(with_route[0].forklift, "F1");
  EXPECT_DOUBLE_EQ(with_route[0].pose.x, map_.node(N("D1")).x);
  EXPECT_EQ(with_route[0].time, 3 * kS);
  // F1 still at D1: F2 has it already, nothing until the refresh.
  EXPECT_THAT(All<BodySeen>(Report("F1", At(4, "D1"), 4).commands), IsEmpty());
  moving.time = 5 * kS;
  EXPECT_THAT(All<BodySeen>(Report("F1", moving, 5).commands), SizeIs(1));  // moving again: to F2
}

// The grid finds exactly the forklifts within range (against a scan of all).
TEST_F(SupervisorTest, BodiesGoToExactlyThoseInRangeInABigFleet) {
  std::vector<std::string> ids;
  std::vector<Pose> poses;
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> coord(-150.0, 150.0);
  for (int i = 0; i < 300; ++i) {
    ids.push_back(absl::StrCat("K", i));
    ASSERT_THAT(supervisor_->Connect({ids.back(), N("D1"), 0.0, std::nullopt}, recorder_), IsOk());
    Hold(ids.back(), "D1");
  }
  for (int round = 0; round < 3; ++round) {
    poses.clear();
    for (size_t i = 0; i < ids.size(); ++i) poses.push_back({coord(rng), coord(rng), 0.0});
    for (size_t i = 0; i < ids.size(); ++i) {
      ForkliftReport r = AtXY(1 + round, poses[i].x, poses[i].y);
      r.speed_mps = 1.0;
      const std::vector<BodySeen> seen = All<BodySeen>(Report(ids[i], r, 1 + round).commands);
      std::vector<std::string> want;
      for (size_t j = 0; j < ids.size(); ++j) {
        // Those that reported this round stand at their new pose, the others at the last one.
        if (j == i || (round == 0 && j > i)) continue;
        if (std::hypot(poses[j].x - poses[i].x, poses[j].y - poses[i].y) <= BodyRelayRangeM()) want.push_back(ids[j]);
      }
      if (round > 0) {
        want.clear();
        for (size_t j = 0; j < ids.size(); ++j) {
          if (j == i) continue;
          const Pose& pj = j < i ? poses[j] : last_[j];
          if (std::hypot(pj.x - poses[i].x, pj.y - poses[i].y) <= BodyRelayRangeM()) want.push_back(ids[j]);
        }
      }
      std::sort(want.begin(), want.end());
      std::vector<std::string> got = seen.empty() ? std::vector<std::string>() : seen[0].to;
      ASSERT_EQ(got, want) << ids[i] << " round " << round;
    }
    last_ = poses;
  }
}

TEST_F(SupervisorTest, ForkliftFaultsGoToThatForkliftAndWorldFaultsToAll) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Fault stall;
  stall.kind = FaultKind::kStallForklift;
  stall.forklift_id = "F9";
  stall.duration_s = 20;
  EXPECT_THAT(Inject(stall).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'F9' is not connected")));
  EXPECT_THAT(Inject(Fault()).status(), StatusIs(absl::StatusCode::kInvalidArgument));
  stall.forklift_id = "F1";
  absl::StatusOr<FaultOutcome> mine = Inject(stall);
  ASSERT_THAT(mine.status(), IsOk());
  EXPECT_EQ(mine->fault.id, "fault-1");
  ASSERT_EQ(All<SendFault>(mine->commands).size(), 1u);
  EXPECT_THAT(All<SendFault>(mine->commands)[0].to, ElementsAre("F1"));
  Fault obstacle;
  obstacle.kind = FaultKind::kObstacle;
  obstacle.position = FaultPosition{15, 0};
  absl::StatusOr<FaultOutcome> world = Inject(obstacle);
  ASSERT_THAT(world.status(), IsOk());
  EXPECT_DOUBLE_EQ(world->fault.radius_m, kDefaultObstacleRadiusM);
  EXPECT_THAT(All<SendFault>(world->commands)[0].to, ElementsAre("F1", "F2"));
  EXPECT_EQ(supervisor_->stats().faults_active, 2);
  // The stall ends by itself once its time is over.
  ASSERT_THAT(Report("F1", At(10, "D1"), 10).status, IsOk());
  ASSERT_THAT(Report("F2", At(10, "D2"), 10).status, IsOk());
  Now(20);
  (void)Tick();
  ASSERT_EQ(supervisor_->ActiveFaults().size(), 1u);
  EXPECT_EQ(supervisor_->ActiveFaults()[0].kind, FaultKind::kObstacle);
  EXPECT_EQ(supervisor_->stats().faults_active, 1);
  // A forklift out of service takes no fault of its own.
  ForkliftReport dead = At(21, "D1");
  dead.problem = Problem::kFault;
  (void)Report("F1", dead, 21);
  EXPECT_THAT(Inject(stall).status(), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST_F(SupervisorTest, ClearingAWorldFaultTellsEveryoneAndAForkliftFaultItsForklift) {
  Connect("F1", "D1");
  Connect("F2", "D2");
  Fault slow;
  slow.kind = FaultKind::kSlowForklift;
  slow.forklift_id = "F2";
  slow.speed_factor = 0.5;
  absl::StatusOr<FaultOutcome> injected = Inject(slow);
  ASSERT_THAT(injected.status(), IsOk());
  absl::StatusOr<FaultOutcome> cleared = Clear(injected->fault.id);
  ASSERT_THAT(cleared.status(), IsOk());
  EXPECT_EQ(cleared->fault.kind, FaultKind::kSlowForklift);
  const std::vector<SendFaultCleared> notices = All<SendFaultCleared>(cleared->commands);
  ASSERT_EQ(notices.size(), 1u);
  EXPECT_THAT(notices[0].to, ElementsAre("F2"));
  EXPECT_THAT(All<EndLink>(cleared->commands), IsEmpty());
}

}  // namespace
}  // namespace forklane::fleet
