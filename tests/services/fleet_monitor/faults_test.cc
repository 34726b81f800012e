// Fault validation and the fault book (services/fleet_monitor/faults.h) on
// the paper warehouse.
#include "services/fleet_monitor/faults.h"

#include <algorithm>
#include <limits>
#include <string>

#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::services::fleet_monitor {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

class FaultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
  }
  static fleet_v1::Fault Kind(fleet_v1::FaultKind kind) {
    fleet_v1::Fault f;
    f.set_kind(kind);
    return f;
  }
  std::unique_ptr<map::WarehouseMap> map_;
};

TEST_F(FaultsTest, UnspecifiedKindIsRefused) {
  EXPECT_THAT(NormalizeFault(*map_, fleet_v1::Fault()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kind must be one of")));
}

TEST_F(FaultsTest, CallerMayNotSetTheId) {
  fleet_v1::Fault f = Kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  f.set_forklift_id("F1");
  f.set_id("fault-9");
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'fault-9'")));
}

TEST_F(FaultsTest, BlockArcNeedsAnArcOfTheMap) {
  fleet_v1::Fault f = Kind(fleet_v1::FAULT_KIND_BLOCK_ARC);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs arc")));
  f.mutable_arc()->set_from("D1");
  f.mutable_arc()->set_to("nowhere");
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'nowhere'")));
  f.mutable_arc()->set_to("A-01");  // both nodes exist, no arc joins them
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'D1' -> 'A-01'")));
  f.mutable_arc()->set_to("W-06");
  EXPECT_THAT(NormalizeFault(*map_, f), IsOk());
}

TEST_F(FaultsTest, ObstacleGetsTheDefaultRadiusAndMustBeOnTheMap) {
  fleet_v1::Fault f = Kind(fleet_v1::FAULT_KIND_OBSTACLE);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs position")));
  f.mutable_position()->set_x(5.0);
  f.mutable_position()->set_y(21.0);
  absl::StatusOr<fleet_v1::Fault> ok = NormalizeFault(*map_, f);
  ASSERT_THAT(ok.status(), IsOk());
  EXPECT_DOUBLE_EQ(ok->radius_m(), kDefaultObstacleRadiusM);
  f.mutable_position()->set_x(500.0);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("outside map")));
  f.mutable_position()->set_x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("finite")));
}

TEST_F(FaultsTest, ForkliftFaultsNeedTheirFields) {
  for (fleet_v1::FaultKind kind : {fleet_v1::FAULT_KIND_STALL_FORKLIFT, fleet_v1::FAULT_KIND_KILL_FORKLIFT,
                                   fleet_v1::FAULT_KIND_SLOW_FORKLIFT, fleet_v1::FAULT_KIND_DRAIN_BATTERY}) {
    EXPECT_THAT(NormalizeFault(*map_, Kind(kind)),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs forklift_id")))
        << fleet_v1::FaultKind_Name(kind);
  }
  fleet_v1::Fault stall = Kind(fleet_v1::FAULT_KIND_STALL_FORKLIFT);
  stall.set_forklift_id("F1");
  EXPECT_THAT(NormalizeFault(*map_, stall), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duration_s > 0")));
  fleet_v1::Fault slow = Kind(fleet_v1::FAULT_KIND_SLOW_FORKLIFT);
  slow.set_forklift_id("F1");
  slow.set_speed_factor(1.5);
  EXPECT_THAT(NormalizeFault(*map_, slow), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("(0, 1)")));
  slow.set_speed_factor(0.5);
  EXPECT_THAT(NormalizeFault(*map_, slow), IsOk());
}

TEST_F(FaultsTest, DrainGetsItsDefaults) {
  fleet_v1::Fault f = Kind(fleet_v1::FAULT_KIND_DRAIN_BATTERY);
  f.set_forklift_id("F1");
  absl::StatusOr<fleet_v1::Fault> ok = NormalizeFault(*map_, f);
  ASSERT_THAT(ok.status(), IsOk());
  EXPECT_DOUBLE_EQ(ok->battery_level(), kDefaultDrainLevel);
  EXPECT_DOUBLE_EQ(ok->drain_s(), kDefaultDrainSeconds);
  f.set_battery_level(1.0);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("battery_level")));
}

TEST_F(FaultsTest, ArcsTouchedByAnObstacleAreTheOnesWhoseCorridorItStandsIn) {
  const map::Node& a = map_->node(*map_->FindNode("A-01"));
  const map::Node& b = map_->node(*map_->FindNode("A-02"));
  fleet_v1::Fault f = Kind(fleet_v1::FAULT_KIND_OBSTACLE);
  f.mutable_position()->set_x((a.x + b.x) / 2);
  f.mutable_position()->set_y((a.y + b.y) / 2);
  f.set_radius_m(0.3);
  const std::vector<map::ArcIndex> arcs = ArcsTouchedBy(*map_, f);
  const map::ArcIndex between = *map_->FindArc(*map_->FindNode("A-01"), *map_->FindNode("A-02"));
  EXPECT_THAT(arcs, ::testing::Contains(between));
  const map::NodeIndex ends[] = {*map_->FindNode("A-01"), *map_->FindNode("A-02")};
  for (map::ArcIndex arc : arcs) {  // only arcs that meet A-01 -> A-02 come that close
    const map::Arc& x = map_->arc(arc);
    EXPECT_TRUE(std::find(std::begin(ends), std::end(ends), x.from) != std::end(ends) ||
                std::find(std::begin(ends), std::end(ends), x.to) != std::end(ends))
        << map_->node(x.from).id << " -> " << map_->node(x.to).id;
  }
  EXPECT_TRUE(ArcsTouchedBy(*map_, Kind(fleet_v1::FAULT_KIND_STALL_FORKLIFT)).empty());
}

TEST_F(FaultsTest, BookNumbersListsRemovesAndExpiresStalls) {
  FaultBook book;
  fleet_v1::Fault stall = Kind(fleet_v1::FAULT_KIND_STALL_FORKLIFT);
  stall.set_forklift_id("F1");
  stall.set_duration_s(10.0);
  fleet_v1::Fault kill = Kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  kill.set_forklift_id("F2");
  const fleet_v1::Fault first = book.Add(stall, 5 * kTicksPerSecond);
  const fleet_v1::Fault second = book.Add(kill, 6 * kTicksPerSecond);
  EXPECT_EQ(first.id(), "fault-1");
  EXPECT_EQ(second.id(), "fault-2");
  EXPECT_DOUBLE_EQ(first.injected_s(), 5.0);
  EXPECT_TRUE(book.World().empty());  // a kill is a wreck only once its position is known
  ASSERT_NE(book.KillOf("F2"), nullptr);
  book.KillOf("F2")->mutable_position()->set_x(1.0);
  EXPECT_EQ(book.World().size(), 1u);
  EXPECT_TRUE(book.ExpireStalls(14 * kTicksPerSecond).empty());
  const std::vector<fleet_v1::Fault> over = book.ExpireStalls(15 * kTicksPerSecond);
  ASSERT_EQ(over.size(), 1u);
  EXPECT_EQ(over[0].id(), "fault-1");
  EXPECT_THAT(book.Remove("fault-1").status(), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'fault-1'")));
  EXPECT_THAT(book.Remove("bogus").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(book.Remove("fault-2").status(), IsOk());
  EXPECT_TRUE(book.Active().empty());
}

}  // namespace
}  // namespace forklane::services::fleet_monitor
