#include "core/fleet/progress_monitor.h"

#include <array>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/status_matchers.h"

namespace forklane::fleet {

// Statuses by name ("reroute") in failure messages.
void PrintTo(TaskStatus status, std::ostream* os) { *os << TaskStatusName(status); }
void PrintTo(ForkliftState state, std::ostream* os) { *os << ForkliftStateName(state); }

namespace {

using ::forklane::testing::FakeClock;
using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::Field;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Optional;

constexpr Ticks kS = kTicksPerSecond;

// An L of 10 m arcs: A(0,0) - B(10,0) - C(20,0) - D(20,10).
map::WarehouseMap LMap() {
  absl::StatusOr<map::WarehouseMap> m = map::WarehouseMap::Create(
      "l",
      {{"A", 0, 0, map::NodeKind::kAisle},
       {"B", 10, 0, map::NodeKind::kAisle},
       {"C", 20, 0, map::NodeKind::kShelf},
       {"D", 20, 10, map::NodeKind::kUnloading}},
      {{"A", "B", std::nullopt, true, std::nullopt},
       {"B", "C", std::nullopt, true, std::nullopt},
       {"C", "D", std::nullopt, true, std::nullopt}},
      {});
  if (!m.ok()) ADD_FAILURE() << m.status();
  return *std::move(m);
}

constexpr map::NodeIndex kA{0}, kB{1}, kC{2}, kD{3};

// A at 0 s, B at 10 s, C at 20-25 s (stop 0: load), D at 35 s (stop 1: unload).
routing::Route PlannedRoute() {
  routing::Route r;
  r.steps = {{kA, 0, 0, -1}, {kB, 10 * kS, 10 * kS, -1}, {kC, 20 * kS, 25 * kS, 0},
             {kD, 35 * kS, 35 * kS, 1}};
  r.leg_ends = {2, 3};
  return r;
}

ProgressReport At(Ticks time, double x, double y, std::optional<map::NodeIndex> node = {}) {
  ProgressReport r;
  r.time = time;
  r.x = x;
  r.y = y;
  r.reached_node = node;
  return r;
}

class ProgressMonitorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_THAT(monitor_.Register("F1", clock_.Now()), IsOk());
    ASSERT_THAT(monitor_.AssignRoute("F1", PlannedRoute()), IsOk());
  }

  // Reports from F1 at the clock's time, which must be accepted.
  Decision Send(ProgressReport r) {
    absl::StatusOr<Decision> d = monitor_.Report("F1", r);
    EXPECT_THAT(d, IsOk());
    return d.ok() ? *d : Decision{};
  }
  Decision SendAt(double seconds, double x, double y, std::optional<map::NodeIndex> node = {}) {
    clock_.Advance(SecondsToTicks(seconds) - clock_.Now());
    return Send(At(clock_.Now(), x, y, node));
  }

  ForkliftSnapshot SnapshotOf(absl::string_view id) {
    for (const ForkliftSnapshot& s : monitor_.Snapshot()) {
      if (s.id == id) return s;
    }
    ADD_FAILURE() << "no forklift " << id << " in the snapshot";
    return {};
  }

  map::WarehouseMap map_ = LMap();
  FakeClock clock_;
  ProgressMonitor monitor_{map_};
};

TEST_F(ProgressMonitorTest, OnTimeProgressIsOkThenDone) {
  EXPECT_EQ(SendAt(5, 5, 0).status, TaskStatus::kOk);
  EXPECT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  EXPECT_EQ(SendAt(22, 20, 0, kC).status, TaskStatus::kOk);
  const Decision done = SendAt(35, 20, 10, kD);
  EXPECT_EQ(done.status, TaskStatus::kDone);
  EXPECT_EQ(PaperStatusCode(done.status), 0);
  EXPECT_THAT(done.reason, HasSubstr("node D"));
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kIdle);
  EXPECT_EQ(SnapshotOf("F1").next_step, -1);
}

TEST_F(ProgressMonitorTest, ReachingTheLastStopIsDoneOnlyOnceItsServiceIsOver) {
  routing::Route unload;
  unload.steps = {{kA, 0, 0, -1}, {kB, 10 * kS, 30 * kS, 0}};  // a 20 s unload at B
  unload.leg_ends = {1};
  ASSERT_THAT(monitor_.AssignRoute("F1", unload), IsOk());
  EXPECT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  // Standing there while unloading is neither done nor late.
  EXPECT_EQ(SendAt(29, 10, 0).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kMoving);
  EXPECT_EQ(SendAt(30, 10, 0).status, TaskStatus::kDone);
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kIdle);
}

TEST_F(ProgressMonitorTest, TakenOutOfServiceOnTheFleetsDecision) {
  absl::StatusOr<Decision> out = monitor_.TakeOutOfService("F1", "cannot be rerouted");
  ASSERT_THAT(out, IsOk());
  EXPECT_EQ(out->status, TaskStatus::kOperator);
  EXPECT_EQ(out->reason, "cannot be rerouted");
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kOutOfService);
  EXPECT_THAT(monitor_.TakeOutOfService("F1", "again"), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(monitor_.TakeOutOfService("F9", "who"), StatusIs(absl::StatusCode::kNotFound, HasSubstr("F9")));
}

TEST_F(ProgressMonitorTest, SnapshotOfOneForkliftMatchesTheListing) {
  EXPECT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  const std::optional<ForkliftSnapshot> one = monitor_.SnapshotOf("F1");
  ASSERT_TRUE(one.has_value());
  const ForkliftSnapshot listed = SnapshotOf("F1");
  EXPECT_EQ(one->state, listed.state);
  EXPECT_EQ(one->next_step, listed.next_step);
  EXPECT_EQ(one->next_step, 2);
  EXPECT_EQ(one->last_seen, listed.last_seen);
  EXPECT_FALSE(monitor_.SnapshotOf("F9").has_value());
}

TEST_F(ProgressMonitorTest, CountByStateMatchesTheListing) {
  ASSERT_THAT(monitor_.Register("F2", clock_.Now()), IsOk());
  ASSERT_THAT(monitor_.Register("F3", clock_.Now()), IsOk());
  ASSERT_THAT(monitor_.TakeOutOfService("F3", "a fault"), IsOk());
  const std::array<int, 4> counts = monitor_.CountByState();
  std::array<int, 4> listed{};
  for (const ForkliftSnapshot& s : monitor_.Snapshot()) ++listed[static_cast<size_t>(s.state)];
  EXPECT_EQ(counts, listed);
  EXPECT_EQ(counts[static_cast<size_t>(ForkliftState::kMoving)], 1);  // F1, on its route
  EXPECT_EQ(counts[static_cast<size_t>(ForkliftState::kIdle)], 1);
  EXPECT_EQ(counts[static_cast<size_t>(ForkliftState::kOutOfService)], 1);
}

TEST_F(ProgressMonitorTest, MissionDoneFlagFinishesTheTask) {
  ProgressReport r = At(12 * kS, 12, 0);
  r.mission_done = true;
  EXPECT_EQ(Send(r).status, TaskStatus::kDone);
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kIdle);
}

TEST_F(ProgressMonitorTest, LateWithinToleranceIsOk) {
  // B is planned at 10 s; 15 s is exactly the 5 s tolerance.
  EXPECT_EQ(SendAt(15, 9, 0).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kMoving);
}

TEST_F(ProgressMonitorTest, LateBeyondToleranceReroutesOnce) {
  ASSERT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  // C is planned at 20 s: 25.001 s is 1 ms past the tolerance.
  const Decision late = SendAt(25.001, 18, 0);
  EXPECT_EQ(late.status, TaskStatus::kReroute);
  EXPECT_EQ(PaperStatusCode(late.status), 1);
  EXPECT_EQ(late.reason, "late by 5.001 s at node C");
  EXPECT_EQ(late.replan_from, kB);
  EXPECT_EQ(late.next_stop, 0);
  EXPECT_THAT(late.heading_deg, Optional(0.0));
  EXPECT_EQ(late.faulty_arc, std::nullopt);
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kRerouting);

  const Decision later = SendAt(30, 19, 0);
  EXPECT_EQ(later.status, TaskStatus::kOk);
  EXPECT_EQ(later.reason, "reroute requested");
}

TEST_F(ProgressMonitorTest, AssignRouteAfterRerouteResetsTheIncident) {
  ASSERT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  ASSERT_EQ(SendAt(26, 18, 0).status, TaskStatus::kReroute);

  routing::Route again;  // from B at 26 s: C at 36 s, D at 46 s
  again.steps = {{kB, 26 * kS, 26 * kS, -1}, {kC, 36 * kS, 41 * kS, 0}, {kD, 51 * kS, 51 * kS, 1}};
  again.leg_ends = {1, 2};
  ASSERT_THAT(monitor_.AssignRoute("F1", again), IsOk());
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kMoving);
  EXPECT_EQ(SendAt(40, 19, 0).status, TaskStatus::kOk);
  const Decision late = SendAt(41.5, 19, 0);
  EXPECT_EQ(late.status, TaskStatus::kReroute);
  EXPECT_EQ(late.reason, "late by 5.500 s at node C");
}

TEST_F(ProgressMonitorTest, BlockedArcReroutesWithThatArc) {
  ASSERT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  ProgressReport r = At(12 * kS, 11, 0);
  r.problem = Problem::kBlockedArc;
  r.arc_from = kB;
  r.arc_to = kC;
  const Decision d = Send(r);
  EXPECT_EQ(d.status, TaskStatus::kReroute);
  EXPECT_EQ(d.reason, "arc B -> C blocked");
  EXPECT_EQ(d.faulty_arc, map_.FindArc(kB, kC));
  EXPECT_EQ(d.replan_from, kB);
  EXPECT_EQ(d.next_stop, 0);
}

TEST_F(ProgressMonitorTest, ObstacleReroutesWithTheArcBeingDriven) {
  ASSERT_EQ(SendAt(22, 20, 0, kC).status, TaskStatus::kOk);
  ProgressReport r = At(27 * kS, 20, 2);
  r.problem = Problem::kObstacle;
  const Decision d = Send(r);
  EXPECT_EQ(d.status, TaskStatus::kReroute);
  EXPECT_EQ(d.reason, "obstacle on arc C -> D");
  EXPECT_EQ(d.faulty_arc, map_.FindArc(kC, kD));
  EXPECT_EQ(d.replan_from, kC);
  EXPECT_EQ(d.next_stop, 1);
}

TEST_F(ProgressMonitorTest, ExceededTimeReportedByTheForkliftReroutes) {
  ProgressReport r = At(3 * kS, 3, 0);
  r.problem = Problem::kExceededTime;
  const Decision d = Send(r);
  EXPECT_EQ(d.status, TaskStatus::kReroute);
  EXPECT_EQ(d.replan_from, kA);
  EXPECT_EQ(d.heading_deg, std::nullopt);
}

TEST_F(ProgressMonitorTest, FaultCallsTheOperator) {
  ProgressReport r = At(4 * kS, 4, 0);
  r.problem = Problem::kFault;
  const Decision d = Send(r);
  EXPECT_EQ(d.status, TaskStatus::kOperator);
  EXPECT_EQ(PaperStatusCode(d.status), 2);
  EXPECT_THAT(d.reason, HasSubstr("fault"));
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kOutOfService);
  EXPECT_THAT(monitor_.Report("F1", At(5 * kS, 4, 0)),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("'F1' is out of service")));
}

TEST_F(ProgressMonitorTest, SilenceTakesForkliftsOutOfServiceOnce) {
  ASSERT_THAT(monitor_.Register("F2", clock_.Now()), IsOk());
  clock_.Advance(8 * kS);
  ASSERT_THAT(monitor_.Report("F2", At(clock_.Now(), 0, 0)), IsOk());

  clock_.Advance(2 * kS);  // 10 s: F1 silent for exactly the timeout
  EXPECT_THAT(monitor_.CheckSilence(clock_.Now()), IsEmpty());
  clock_.Advance(1);
  const std::vector<ForkliftDecision> silent = monitor_.CheckSilence(clock_.Now());
  ASSERT_THAT(silent, ElementsAre(Field(&ForkliftDecision::forklift, "F1")));
  EXPECT_EQ(silent[0].decision.status, TaskStatus::kOperator);
  EXPECT_EQ(silent[0].decision.reason, "forklift 'F1' silent for 10.001 s");
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kOutOfService);

  clock_.Advance(8 * kS);  // 18.001 s: F2 silent for 10.001 s; F1 not again
  EXPECT_THAT(monitor_.CheckSilence(clock_.Now()),
              ElementsAre(Field(&ForkliftDecision::forklift, "F2")));
  EXPECT_THAT(monitor_.CheckSilence(clock_.Now() + 60 * kS), IsEmpty());
}

TEST_F(ProgressMonitorTest, BusyForkliftIsNotSilent) {
  clock_.Advance(11 * kS);  // F1 silent past the timeout, but its last report is still being acted on
  EXPECT_THAT(monitor_.CheckSilence(clock_.Now(), {"F1"}), IsEmpty());
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kMoving);
  EXPECT_THAT(monitor_.CheckSilence(clock_.Now()), ::testing::SizeIs(1));
}

TEST_F(ProgressMonitorTest, RequestedRerouteStartsFromTheLastNodeReached) {
  ASSERT_EQ(SendAt(10, 10, 0, kB).status, TaskStatus::kOk);
  absl::StatusOr<Decision> d = monitor_.RequestReroute("F1", "its route crosses F2, which is stuck");
  ASSERT_THAT(d.status(), IsOk());
  EXPECT_EQ(d->status, TaskStatus::kReroute);
  EXPECT_EQ(d->replan_from, kB);
  EXPECT_EQ(d->reason, "its route crosses F2, which is stuck");
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kRerouting);
  EXPECT_THAT(monitor_.RequestReroute("F9", "x").status(), StatusIs(absl::StatusCode::kNotFound));
  ASSERT_THAT(monitor_.TakeOutOfService("F1", "gone").status(), IsOk());
  EXPECT_THAT(monitor_.RequestReroute("F1", "x").status(), StatusIs(absl::StatusCode::kFailedPrecondition));
}

TEST_F(ProgressMonitorTest, OutOfServiceForkliftMayRegisterAgain) {
  ASSERT_THAT(monitor_.CheckSilence(11 * kS), ::testing::SizeIs(1));
  EXPECT_THAT(monitor_.Register("F1", 12 * kS), IsOk());
  EXPECT_EQ(SnapshotOf("F1").state, ForkliftState::kIdle);
}

TEST_F(ProgressMonitorTest, DuplicateRegistrationIsAlreadyExists) {
  EXPECT_THAT(monitor_.Register("F1", 1 * kS),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("'F1'")));
}

TEST_F(ProgressMonitorTest, ReportForUnknownForkliftIsNotFound) {
  EXPECT_THAT(monitor_.Report("F9", At(1 * kS, 0, 0)),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'F9'")));
}

TEST_F(ProgressMonitorTest, ReportAfterRemoveIsNotFound) {
  ASSERT_THAT(monitor_.Remove("F1"), IsOk());
  EXPECT_THAT(monitor_.Report("F1", At(1 * kS, 0, 0)),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'F1'")));
  EXPECT_THAT(monitor_.Snapshot(), IsEmpty());
}

TEST_F(ProgressMonitorTest, AssignRouteToUnknownForkliftIsNotFound) {
  EXPECT_THAT(monitor_.AssignRoute("F9", PlannedRoute()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'F9'")));
}

TEST_F(ProgressMonitorTest, AssignRouteRejectsStepOffTheMap) {
  routing::Route r = PlannedRoute();
  r.steps[2].node = map::NodeIndex(7);
  EXPECT_THAT(monitor_.AssignRoute("F1", r),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("steps[2] names node index 7")));
}

TEST_F(ProgressMonitorTest, BackwardNodeReportIsIgnored) {
  ASSERT_EQ(SendAt(20, 20, 0, kC).status, TaskStatus::kOk);
  ASSERT_EQ(SnapshotOf("F1").next_step, 3);
  EXPECT_EQ(SendAt(21, 10, 0, kB).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").next_step, 3);
}

TEST_F(ProgressMonitorTest, SkippingAheadIsAccepted) {
  // B was never reported: C is accepted, and a reroute starts from C heading
  // along B -> C, towards stop 1.
  ASSERT_EQ(SendAt(20, 20, 0, kC).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").next_step, 3);
  ProgressReport r = At(26 * kS, 20, 0.2);
  r.problem = Problem::kBlockedArc;
  r.arc_from = kC;
  r.arc_to = kD;
  const Decision d = Send(r);
  EXPECT_EQ(d.status, TaskStatus::kReroute);
  EXPECT_EQ(d.replan_from, kC);
  EXPECT_EQ(d.next_stop, 1);
  EXPECT_THAT(d.heading_deg, Optional(0.0));
}

// Regression (found with the forklift simulator): a route that comes back to
// its start, as a mission does to its depot, must not jump to its end when the
// forklift names the node it is standing on.
TEST_F(ProgressMonitorTest, NamingTheNodeItStandsOnIsNoProgress) {
  routing::Route round_trip;
  round_trip.steps = {{kA, 0, 2 * kS, -1}, {kB, 12 * kS, 12 * kS, 0}, {kA, 22 * kS, 22 * kS, 1}};
  round_trip.leg_ends = {1, 2};
  ASSERT_THAT(monitor_.AssignRoute("F1", round_trip), IsOk());
  EXPECT_EQ(SendAt(1, 0, 0, kA).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").next_step, 1);
  EXPECT_EQ(SendAt(12, 10, 0, kB).status, TaskStatus::kOk);
  EXPECT_EQ(SendAt(22, 0, 0, kA).status, TaskStatus::kDone);
}

TEST_F(ProgressMonitorTest, StandingWithinToleranceOfTheNextNodeReachesIt) {
  EXPECT_EQ(SendAt(10, 10.4, 0.2).status, TaskStatus::kOk);
  EXPECT_EQ(SnapshotOf("F1").next_step, 2);
  EXPECT_EQ(SendAt(11, 10.6, 0).status, TaskStatus::kOk);  // not C: still heading to it
  EXPECT_EQ(SnapshotOf("F1").next_step, 2);
}

TEST_F(ProgressMonitorTest, SnapshotShowsPositionAndLateness) {
  ASSERT_EQ(SendAt(13, 8, 0).status, TaskStatus::kOk);
  const ForkliftSnapshot s = SnapshotOf("F1");
  EXPECT_EQ(s.state, ForkliftState::kMoving);
  ASSERT_TRUE(s.position.has_value());
  EXPECT_EQ(s.position->x, 8.0);
  EXPECT_EQ(s.last_seen, 13 * kS);
  EXPECT_EQ(s.next_step, 1);
  EXPECT_DOUBLE_EQ(s.lateness_s, 3.0);
  EXPECT_EQ(ForkliftStateName(s.state), "moving");
}

TEST_F(ProgressMonitorTest, RejectsReportOlderThanThePreviousOne) {
  ASSERT_EQ(SendAt(5, 5, 0).status, TaskStatus::kOk);
  EXPECT_THAT(monitor_.Report("F1", At(4 * kS, 4, 0)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("older than")));
}

TEST_F(ProgressMonitorTest, RejectsBlockedArcThatIsNotInTheMap) {
  ProgressReport r = At(1 * kS, 1, 0);
  r.problem = Problem::kBlockedArc;
  r.arc_from = kA;
  r.arc_to = kD;
  EXPECT_THAT(monitor_.Report("F1", r),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("blocked arc 0 -> 3")));
}

}  // namespace
}  // namespace forklane::fleet
