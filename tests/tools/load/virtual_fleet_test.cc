// The trajectories forklane-load hands to the conflict checker: every one as
// it stood at one instant (CutTrajectoryAt); and who counts for fault to
// route (FaultRoutes).
#include "tools/load/virtual_fleet.h"

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane::load {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;

fleet_v1::Visit* AddVisit(fleet_v1::Trajectory& t, const std::string& node, double arrive_s,
                          std::optional<double> depart_s) {
  fleet_v1::Visit* v = t.add_visits();
  v->set_node(node);
  v->set_arrive_s(arrive_s);
  if (depart_s) {
    v->set_has_depart(true);
    v->set_depart_s(*depart_s);
  }
  return v;
}

// The run of 2026-12-25 that found it: F332 planned to leave dl-125 at
// 3069.3 s; the trajectories were taken at about 3066 s, but F858's reporter
// had driven its body on to 3074.3 s, where it arrived at dl-125 behind it:
// a conflict that no forklift drove.
TEST(CutTrajectoryAtTest, AVisitBegunAfterTheInstantIsDropped) {
  fleet_v1::Trajectory t;
  AddVisit(t, "a1-125", 3032.336, 3050.336);
  AddVisit(t, "x25-0", 3053.336, 3071.336);
  AddVisit(t, "dl-125", 3074.336, std::nullopt);
  CutTrajectoryAt(t, 3066.0);
  ASSERT_EQ(t.visits_size(), 2);
  EXPECT_EQ(t.visits(0).node(), "a1-125");
  EXPECT_TRUE(t.visits(0).has_depart());
  EXPECT_DOUBLE_EQ(t.visits(0).depart_s(), 3050.336);
  EXPECT_EQ(t.visits(1).node(), "x25-0");
  EXPECT_FALSE(t.visits(1).has_depart()) << "it was still on x25-0 at 3066 s";
}

TEST(CutTrajectoryAtTest, ATrajectoryWithinTheInstantIsKeptWhole) {
  fleet_v1::Trajectory t;
  AddVisit(t, "A", 1.0, 2.0);
  AddVisit(t, "B", 3.0, std::nullopt);
  CutTrajectoryAt(t, 3.0);  // arriving at the instant itself counts
  ASSERT_EQ(t.visits_size(), 2);
  EXPECT_DOUBLE_EQ(t.visits(0).depart_s(), 2.0);
  EXPECT_FALSE(t.visits(1).has_depart());
  CutTrajectoryAt(t, 0.5);
  EXPECT_EQ(t.visits_size(), 0);
}

// Blocked at 10 s (watch 0), first reported at 20 s. F1 drove it then and
// got no route since: its next route counts. F2 drove it then, but was
// rerouted off it at 15 s: it needs none (before 2026-12-25 its next route,
// at 40 s for another reason, counted as 20 s). F3 did not drive it then but
// was given a route through it at 12 s (routing did not know yet): it counts.
// F4 drove it and got nothing within 30 s: missing. F5 never drove it.
TEST(FaultRoutesTest, CountsThoseWhoseRouteDroveTheArcAtItsFirstReport) {
  std::map<std::string, std::vector<RouteArrival>> routes;
  routes["F1"] = {{5, 0, {}}, {20.1, 0, {}}};
  routes["F2"] = {{5, 0, {}}, {15, 0, {}}, {40, 0, {}}};
  routes["F3"] = {{12, 0, {0}}, {20.3, 0, {}}};
  routes["F4"] = {{5, 0, {}}, {55, 0, {}}};
  routes["F5"] = {{12, 0, {1}}, {21, 0, {}}};
  BlockedArcRun arc;
  arc.blocked_s = 10;
  arc.first_report_s = 20;
  arc.watch = 0;
  arc.drove_at_block = {"F1", "F2", "F4"};
  const FaultRouteFigures got = FaultRoutes(arc, {"F1", "F2", "F3", "F4", "F5"},
                                            [&](const std::string& id) { return routes[id]; });
  std::vector<float> ms;
  for (const LatencySample& s : got.samples) ms.push_back(s.ms);
  EXPECT_THAT(ms, ::testing::ElementsAre(::testing::FloatNear(100, 0.01), ::testing::FloatNear(300, 0.01)));
  EXPECT_EQ(got.not_needed, 1);
  EXPECT_EQ(got.missing, 1);
}

}  // namespace
}  // namespace forklane::load
