// Unit tests of the depot rule (depot.h): which station is a forklift's home
// depot, the mission that ends there, and when an idle forklift goes home.
#include "core/allocation/depot.h"

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/allocation/test_map.h"

namespace forklane::allocation {
namespace {

using ::testing::ElementsAre;
using ::testing::IsNull;
using ::testing::NotNull;
using testing::kCh;
using testing::kDep;
using testing::kS1;
using testing::kU1;

Order TwoPallets() {
  Order order;
  order.id = "o1";
  order.request_id = "r1";
  order.pickup_station = "L1";
  order.dropoff_station = "U1";
  order.pallets = 2;
  return order;
}

// The station's id, or "" for none.
std::string IdOf(const map::Station* station) { return station == nullptr ? "" : station->id; }

class DepotTest : public ::testing::Test {
 protected:
  map::WarehouseMap map_ = testing::LineMap();
};

TEST_F(DepotTest, HomeDepotIsTheDepotOrChargerStationOnTheHomeNode) {
  EXPECT_EQ(IdOf(HomeDepot(map_, kDep)), "D1");
  EXPECT_EQ(IdOf(HomeDepot(map_, kCh)), "C1");  // a forklift that started at the charger
}

TEST_F(DepotTest, NoHomeDepotOnANodeWithoutOneOrAnUnknownNode) {
  EXPECT_THAT(HomeDepot(map_, kS1), IsNull());  // a loading station only
  EXPECT_THAT(HomeDepot(map_, kU1), IsNull());  // an unloading station only
  EXPECT_THAT(HomeDepot(map_, map::kNoNode), IsNull());
  EXPECT_THAT(HomeDepot(map_, map::NodeIndex(map_.num_nodes())), IsNull());
}

// With two candidates on one node, the first in the map's order wins.
TEST(HomeDepotTest, FirstDepotOrChargerStationInMapOrder) {
  using map::NodeKind;
  using map::StationKind;
  const std::vector<map::NodeSpec> nodes = {{"a", 0.0, 0.0, NodeKind::kAisle},
                                            {"ch", 5.0, 0.0, NodeKind::kCharger}};
  const std::vector<map::ArcSpec> arcs = {{"a", "ch", std::nullopt, true, std::nullopt}};
  for (const bool charger_first : {true, false}) {
    std::vector<map::StationSpec> stations = {{"C", "ch", StationKind::kCharger, std::nullopt},
                                              {"D", "ch", StationKind::kDepot, std::nullopt}};
    if (!charger_first) std::swap(stations[0], stations[1]);
    absl::StatusOr<map::WarehouseMap> m = map::WarehouseMap::Create("two", nodes, arcs, stations);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(IdOf(HomeDepot(*m, map::NodeIndex(1))), charger_first ? "C" : "D");
  }
}

TEST_F(DepotTest, MissionEndsAtTheHomeDepot) {
  EXPECT_THAT(MissionStops(TwoPallets(), map_, kDep),
              ElementsAre(Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload},
                          Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload},
                          Stop{"D1", StopKind::kDepot}));
  EXPECT_EQ(MissionStops(TwoPallets(), map_, kCh).back(), (Stop{"C1", StopKind::kDepot}));
}

TEST_F(DepotTest, MissionWithoutAHomeDepotEndsAtItsLastUnload) {
  for (const map::NodeIndex home : {kS1, map::kNoNode}) {
    EXPECT_THAT(MissionStops(TwoPallets(), map_, home),
                ElementsAre(Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload},
                            Stop{"L1", StopKind::kLoad}, Stop{"U1", StopKind::kUnload}))
        << home;
  }
}

TEST_F(DepotTest, IdleForkliftAwayFromHomeIsSentToItsHomeDepot) {
  EXPECT_EQ(IdOf(DepotToReturnTo(map_, kU1, kDep)), "D1");
  EXPECT_EQ(IdOf(DepotToReturnTo(map_, kDep, kCh)), "C1");
  EXPECT_THAT(DepotToReturnTo(map_, kCh, kDep), NotNull());  // from a charger too
}

TEST_F(DepotTest, IdleForkliftAtHomeStays) {
  EXPECT_THAT(DepotToReturnTo(map_, kDep, kDep), IsNull());
  EXPECT_THAT(DepotToReturnTo(map_, kCh, kCh), IsNull());
}

TEST_F(DepotTest, IdleForkliftWithoutAHomeDepotStays) {
  EXPECT_THAT(DepotToReturnTo(map_, kU1, kS1), IsNull());  // home on a loading station
  EXPECT_THAT(DepotToReturnTo(map_, kU1, map::kNoNode), IsNull());  // home unknown
}

}  // namespace
}  // namespace forklane::allocation
