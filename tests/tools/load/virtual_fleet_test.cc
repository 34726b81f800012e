// The trajectories forklane-load hands to the conflict checker: every one as
// it stood at one instant (CutTrajectoryAt).
#include "tools/load/virtual_fleet.h"

#include <optional>
#include <string>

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

}  // namespace
}  // namespace forklane::load
