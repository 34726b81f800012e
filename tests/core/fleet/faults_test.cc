// Fault validation and the fault book (core/fleet/faults.h) on the paper
// warehouse.
#include "core/fleet/faults.h"

#include <algorithm>
#include <limits>
#include <string>

#include "core/map/dimensions.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::fleet {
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
  static Fault Kind(FaultKind kind) {
    Fault f;
    f.kind = kind;
    return f;
  }
  std::unique_ptr<map::WarehouseMap> map_;
};

TEST_F(FaultsTest, UnspecifiedKindIsRefused) {
  EXPECT_THAT(NormalizeFault(*map_, Fault()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kind must be one of")));
}

TEST_F(FaultsTest, CallerMayNotSetTheId) {
  Fault f = Kind(FaultKind::kKillForklift);
  f.forklift_id = "F1";
  f.id = "fault-9";
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'fault-9'")));
}

TEST_F(FaultsTest, BlockArcNeedsAnArcOfTheMap) {
  Fault f = Kind(FaultKind::kBlockArc);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs arc")));
  f.arc_from = "D1";
  f.arc_to = "nowhere";
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'nowhere'")));
  f.arc_to = "A-01";  // both nodes exist, no arc joins them
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'D1' -> 'A-01'")));
  f.arc_to = "W-06";
  EXPECT_THAT(NormalizeFault(*map_, f), IsOk());
}

TEST_F(FaultsTest, ObstacleGetsTheDefaultRadiusAndMustBeOnTheMap) {
  Fault f = Kind(FaultKind::kObstacle);
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs position")));
  f.position = FaultPosition{5.0, 21.0};
  absl::StatusOr<Fault> ok = NormalizeFault(*map_, f);
  ASSERT_THAT(ok.status(), IsOk());
  EXPECT_DOUBLE_EQ(ok->radius_m, kDefaultObstacleRadiusM);
  f.position->x = 500.0;
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("outside map")));
  f.position->x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("finite")));
}

TEST_F(FaultsTest, ForkliftFaultsNeedTheirFields) {
  for (FaultKind kind : {FaultKind::kStallForklift, FaultKind::kKillForklift,
                                   FaultKind::kSlowForklift, FaultKind::kDrainBattery}) {
    EXPECT_THAT(NormalizeFault(*map_, Kind(kind)),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("needs forklift_id")))
        << FaultKindName(kind);
  }
  Fault stall = Kind(FaultKind::kStallForklift);
  stall.forklift_id = "F1";
  EXPECT_THAT(NormalizeFault(*map_, stall), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duration_s > 0")));
  Fault slow = Kind(FaultKind::kSlowForklift);
  slow.forklift_id = "F1";
  slow.speed_factor = 1.5;
  EXPECT_THAT(NormalizeFault(*map_, slow), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("(0, 1)")));
  slow.speed_factor = 0.5;
  EXPECT_THAT(NormalizeFault(*map_, slow), IsOk());
}

TEST_F(FaultsTest, DrainGetsItsDefaults) {
  Fault f = Kind(FaultKind::kDrainBattery);
  f.forklift_id = "F1";
  absl::StatusOr<Fault> ok = NormalizeFault(*map_, f);
  ASSERT_THAT(ok.status(), IsOk());
  EXPECT_DOUBLE_EQ(ok->battery_level, kDefaultDrainLevel);
  EXPECT_DOUBLE_EQ(ok->drain_s, kDefaultDrainSeconds);
  f.battery_level = 1.0;
  EXPECT_THAT(NormalizeFault(*map_, f), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("battery_level")));
}

TEST_F(FaultsTest, ArcsTouchedByAnObstacleAreTheOnesWhoseCorridorItStandsIn) {
  const map::Node& a = map_->node(*map_->FindNode("A-01"));
  const map::Node& b = map_->node(*map_->FindNode("A-02"));
  Fault f = Kind(FaultKind::kObstacle);
  f.position = FaultPosition{(a.x + b.x) / 2, (a.y + b.y) / 2};
  f.radius_m = 0.3;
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
  EXPECT_TRUE(ArcsTouchedBy(*map_, Kind(FaultKind::kStallForklift)).empty());
}

TEST_F(FaultsTest, BookNumbersListsRemovesAndExpiresStalls) {
  FaultBook book;
  Fault stall = Kind(FaultKind::kStallForklift);
  stall.forklift_id = "F1";
  stall.duration_s = 10.0;
  Fault kill = Kind(FaultKind::kKillForklift);
  kill.forklift_id = "F2";
  const Fault first = book.Add(stall, 5 * kTicksPerSecond);
  const Fault second = book.Add(kill, 6 * kTicksPerSecond);
  EXPECT_EQ(first.id, "fault-1");
  EXPECT_EQ(second.id, "fault-2");
  EXPECT_EQ(first.injected, 5 * kTicksPerSecond);
  EXPECT_TRUE(book.World().empty());  // a kill is a wreck only once its position is known
  ASSERT_NE(book.KillOf("F2"), nullptr);
  book.KillOf("F2")->position = FaultPosition{1.0, 0.0};
  EXPECT_EQ(book.World().size(), 1u);
  EXPECT_TRUE(book.ExpireStalls(14 * kTicksPerSecond).empty());
  const std::vector<Fault> over = book.ExpireStalls(15 * kTicksPerSecond);
  ASSERT_EQ(over.size(), 1u);
  EXPECT_EQ(over[0].id, "fault-1");
  EXPECT_THAT(book.Remove("fault-1").status(), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'fault-1'")));
  EXPECT_THAT(book.Remove("bogus").status(), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(book.Remove("fault-2").status(), IsOk());
  EXPECT_TRUE(book.Active().empty());
}

// The distances derived from the fleet's dimensions (core/map/dimensions.h)
// are the ones the monitor always used.
TEST(FaultDistancesTest, WreckCoversTheBodyAndTheCorridorIsHalfItsWidth) {
  EXPECT_DOUBLE_EQ(WreckRadiusM(), 1.2);  // half the 2.0 x 1.2 m diagonal (1.17 m), rounded up
  EXPECT_GE(WreckRadiusM(), map::HalfDiagonal(map::Footprint{}));
  EXPECT_DOUBLE_EQ(CorridorHalfWidthM(), 1.2);
  EXPECT_DOUBLE_EQ(CorridorHalfWidthM(), map::kCorridorWidthM / 2);
}

}  // namespace
}  // namespace forklane::fleet
