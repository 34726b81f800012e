// Unit tests of the service model and SizeFleet on hand-made instances whose
// answers are worked out in the comments.
#include "core/allocation/fleet_sizing.h"

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/allocation/test_map.h"
#include "tests/testing/status_matchers.h"

namespace forklane::allocation {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::kDep;
using testing::kS1;
using testing::kU1;

Order MakeOrder(std::string id, std::optional<double> due_s, int pallets = 1) {
  Order order;
  order.id = id;
  order.request_id = "req-" + id;
  order.pickup_station = "L1";
  order.dropoff_station = "U1";
  order.pallets = pallets;
  if (due_s.has_value()) order.due_time = SecondsToTicks(*due_s);
  return order;
}

std::vector<Order> FourOrders(std::optional<double> due_s) {
  return {MakeOrder("o1", due_s), MakeOrder("o2", due_s), MakeOrder("o3", due_s),
          MakeOrder("o4", due_s)};
}

class FleetSizingTest : public ::testing::Test {
 protected:
  map::WarehouseMap map_ = testing::LineMap();
  // No driving at all: each order is exactly load + unload = 100 s of work.
  TravelTimeFn no_travel_ = [](map::NodeIndex, map::NodeIndex) { return 0.0; };
  ServiceTimes hundred_ = {60.0, 40.0};
  TravelTimeFn line_travel_ = [this](map::NodeIndex a, map::NodeIndex b) {
    return testing::LineTravel(map_, a, b);
  };
  std::vector<map::NodeIndex> six_depots_ = std::vector<map::NodeIndex>(6, kDep);
};

TEST_F(FleetSizingTest, ServiceCountsOneTripPerPalletAndTheDrivesBack) {
  // L1 (x=10) -> U1 (x=30): 20 s each way; 2 * (20 + 5 + 5) + 1 * 20 = 80 s.
  EXPECT_DOUBLE_EQ(ServiceSeconds(kS1, kU1, 2, line_travel_, {5.0, 5.0}), 80.0);
  EXPECT_DOUBLE_EQ(ServiceSeconds(kS1, kU1, 1, line_travel_, {5.0, 5.0}), 30.0);
}

TEST_F(FleetSizingTest, ServiceIsNegativeWhenDropoffIsUnreachable) {
  TravelTimeFn blocked = [](map::NodeIndex, map::NodeIndex) { return -1.0; };
  EXPECT_LT(ServiceSeconds(kS1, kU1, 1, blocked, {}), 0.0);
}

TEST_F(FleetSizingTest, TightDeadlinesNeedOneForkliftPerOrder) {
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(FourOrders(100.0), map_, six_depots_, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 4);
  EXPECT_TRUE(sizing->feasible);
  EXPECT_THAT(sizing->late_orders, ElementsAre());
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 100.0);
  EXPECT_THAT(sizing->method, HasSubstr("ceil(W/H) = 4"));
}

TEST_F(FleetSizingTest, LooserDeadlinesNeedHalfAsMany) {
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(FourOrders(200.0), map_, six_depots_, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 2);
  EXPECT_TRUE(sizing->feasible);
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 200.0);
}

TEST_F(FleetSizingTest, OrdersWithoutDueTimeNeedOneForklift) {
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(FourOrders(std::nullopt), map_, six_depots_, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 1);
  EXPECT_TRUE(sizing->feasible);
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 400.0);
}

TEST_F(FleetSizingTest, DueTimesAreRelativeToNow) {
  // now = 1000 s, due at 1200 s: the same instance as due at 200 s.
  absl::StatusOr<FleetSizing> sizing = SizeFleet(FourOrders(1200.0), map_, six_depots_,
                                                 no_travel_, hundred_, SecondsToTicks(1000.0));
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 2);
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 200.0);
}

TEST_F(FleetSizingTest, ReportsLateOrdersWhenTheFleetIsTooSmall) {
  // Two forklifts, four orders of 100 s due at 100 s: o3 and o4 finish at 200 s.
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(FourOrders(100.0), map_, {kDep, kDep}, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 2);
  EXPECT_FALSE(sizing->feasible);
  EXPECT_THAT(sizing->late_orders, ElementsAre("o3", "o4"));
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 200.0);
}

TEST_F(FleetSizingTest, ImpossibleDeadlineIsInfeasibleWithTheWholeFleet) {
  std::vector<Order> orders = {MakeOrder("easy", 500.0), MakeOrder("rush", 50.0)};
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(orders, map_, six_depots_, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 6);
  EXPECT_FALSE(sizing->feasible);
  EXPECT_THAT(sizing->late_orders, ElementsAre("rush"));
}

TEST_F(FleetSizingTest, EarliestDueDateGoesFirst) {
  // One forklift: scheduled in input order "late" would make "early" late.
  std::vector<Order> orders = {MakeOrder("late", 200.0), MakeOrder("early", 100.0)};
  absl::StatusOr<FleetSizing> sizing =
      SizeFleet(orders, map_, {kDep}, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 1);
  EXPECT_TRUE(sizing->feasible);
}

TEST_F(FleetSizingTest, CountsTheApproachToThePickup) {
  // From the depot (x=0): 10 s to L1, 20 s to U1, no service: done at 30 s.
  absl::StatusOr<FleetSizing> on_time =
      SizeFleet({MakeOrder("o1", 30.0)}, map_, {kDep}, line_travel_, {}, 0);
  ASSERT_THAT(on_time, IsOk());
  EXPECT_TRUE(on_time->feasible);
  EXPECT_DOUBLE_EQ(on_time->makespan_s, 30.0);
  absl::StatusOr<FleetSizing> late =
      SizeFleet({MakeOrder("o1", 29.0)}, map_, {kDep}, line_travel_, {}, 0);
  ASSERT_THAT(late, IsOk());
  EXPECT_FALSE(late->feasible);
  EXPECT_THAT(late->late_orders, ElementsAre("o1"));
}

TEST_F(FleetSizingTest, NextOrderStartsFromThePreviousDropoff) {
  // One forklift, two orders L1 -> U1 without due time: 10 + 20, then 20 back
  // to L1 and 20 to U1 again: makespan 70 s.
  absl::StatusOr<FleetSizing> sizing = SizeFleet(
      {MakeOrder("o1", std::nullopt), MakeOrder("o2", std::nullopt)}, map_, {kDep},
      line_travel_, {}, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 70.0);
}

TEST_F(FleetSizingTest, OrderNoForkliftCanReachIsLate) {
  TravelTimeFn from_depot_blocked = [](map::NodeIndex a, map::NodeIndex) {
    return a == kDep ? -1.0 : 0.0;
  };
  absl::StatusOr<FleetSizing> sizing = SizeFleet({MakeOrder("o1", std::nullopt)}, map_,
                                                 {kDep}, from_depot_blocked, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_FALSE(sizing->feasible);
  EXPECT_THAT(sizing->late_orders, ElementsAre("o1"));
}

TEST_F(FleetSizingTest, NoOrdersNeedOneForklift) {
  absl::StatusOr<FleetSizing> sizing = SizeFleet({}, map_, {kDep}, no_travel_, hundred_, 0);
  ASSERT_THAT(sizing, IsOk());
  EXPECT_EQ(sizing->forklifts_needed, 1);
  EXPECT_TRUE(sizing->feasible);
  EXPECT_DOUBLE_EQ(sizing->makespan_s, 0.0);
}

TEST_F(FleetSizingTest, RejectsNoForklifts) {
  EXPECT_THAT(SizeFleet(FourOrders(100.0), map_, {}, no_travel_, hundred_, 0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no forklifts")));
}

TEST_F(FleetSizingTest, RejectsNegativeServiceTime) {
  EXPECT_THAT(SizeFleet(FourOrders(100.0), map_, {kDep}, no_travel_, {-1.0, 0.0}, 0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("load -1 s")));
}

TEST_F(FleetSizingTest, RejectsStartOutsideTheMap) {
  EXPECT_THAT(SizeFleet(FourOrders(100.0), map_, {kDep, map::NodeIndex(99)}, no_travel_, hundred_,
                        0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("forklift_starts[1] = 99")));
}

TEST_F(FleetSizingTest, RejectsUnknownStation) {
  Order order = MakeOrder("o1", 100.0);
  order.dropoff_station = "U9";
  EXPECT_THAT(SizeFleet({order}, map_, {kDep}, no_travel_, hundred_, 0),
              StatusIs(absl::StatusCode::kNotFound,
                       HasSubstr("order 'o1': station 'U9' is not a station")));
}

TEST_F(FleetSizingTest, RejectsOrderWithUnreachableDropoff) {
  TravelTimeFn blocked = [](map::NodeIndex, map::NodeIndex) { return -1.0; };
  EXPECT_THAT(SizeFleet({MakeOrder("o1", 100.0)}, map_, {kDep}, blocked, hundred_, 0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': no route between pickup 'L1' and dropoff 'U1'")));
}

// CheckServable: ValidateOrder plus the reachability of every leg.

TEST_F(FleetSizingTest, ServableOrderHasItsNodesAndServiceTime) {
  absl::StatusOr<ServableOrder> servable =
      CheckServable(MakeOrder("o1", 100.0, 2), map_, line_travel_, {5.0, 5.0});
  ASSERT_THAT(servable, IsOk());
  EXPECT_EQ(servable->pickup, kS1);
  EXPECT_EQ(servable->dropoff, kU1);
  EXPECT_DOUBLE_EQ(servable->service_s, 80.0);  // as ServiceSeconds above
}

TEST_F(FleetSizingTest, ServableAppliesEveryOrderRule) {
  Order no_id = MakeOrder("", 100.0);
  EXPECT_THAT(CheckServable(no_id, map_, line_travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty id")));
  Order depot_pickup = MakeOrder("o1", 100.0);
  depot_pickup.pickup_station = "D1";
  EXPECT_THAT(CheckServable(depot_pickup, map_, line_travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("pickup station 'D1' is of kind depot, not loading")));
  EXPECT_THAT(CheckServable(MakeOrder("o1", 100.0, 101), map_, line_travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pallets 101")));
  EXPECT_THAT(CheckServable(MakeOrder("o1", -1.0), map_, line_travel_, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("due_time -1000 ms")));
}

TEST_F(FleetSizingTest, UnreachableDropoffIsNotServable) {
  TravelTimeFn no_way_there = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kS1 && b == kU1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  EXPECT_THAT(CheckServable(MakeOrder("o1", std::nullopt), map_, no_way_there, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': no route between pickup 'L1' and dropoff 'U1': "
                                 "dropoff station 'U1' cannot be reached from pickup station "
                                 "'L1' on map 'line'")));
}

// One pallet never drives back; two or more need dropoff -> pickup.
TEST_F(FleetSizingTest, NoWayBackIsServableForOnePalletOnly) {
  TravelTimeFn no_way_back = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kU1 && b == kS1 ? std::numeric_limits<double>::infinity()
                                : testing::LineTravel(map_, a, b);
  };
  EXPECT_THAT(CheckServable(MakeOrder("o1", std::nullopt, 1), map_, no_way_back, {}), IsOk());
  EXPECT_THAT(CheckServable(MakeOrder("o1", std::nullopt, 2), map_, no_way_back, {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("pickup station 'L1' cannot be reached from dropoff station "
                                 "'U1' on map 'line' (the way back between its 2 pallet trips)")));
}

// SizeFleet takes only orders that CheckServable accepts, with its errors.
TEST_F(FleetSizingTest, SizesOrdersAtThePalletBoundaries) {
  for (int pallets : {1, kMaxPalletsPerOrder}) {
    EXPECT_THAT(SizeFleet({MakeOrder("o1", std::nullopt, pallets)}, map_, {kDep}, no_travel_,
                          hundred_, 0),
                IsOk())
        << pallets;
  }
  for (int pallets : {0, kMaxPalletsPerOrder + 1}) {
    EXPECT_THAT(SizeFleet({MakeOrder("o1", std::nullopt, pallets)}, map_, {kDep}, no_travel_,
                          hundred_, 0),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("order 'o1': pallets ", pallets,
                                                " outside [1, 100]"))))
        << pallets;
  }
}

TEST_F(FleetSizingTest, RejectsOrdersThatBreakAnOrderRule) {
  Order same = MakeOrder("o1", 100.0);
  same.dropoff_station = "L1";
  EXPECT_THAT(SizeFleet({MakeOrder("o0", 100.0), same}, map_, {kDep}, no_travel_, hundred_, 0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pickup and dropoff are both station 'L1'")));
  Order charger_dropoff = MakeOrder("o1", 100.0);
  charger_dropoff.dropoff_station = "C1";
  EXPECT_THAT(SizeFleet({charger_dropoff}, map_, {kDep}, no_travel_, hundred_, 0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("dropoff station 'C1' is of kind charger, not unloading")));
  EXPECT_THAT(SizeFleet({MakeOrder("o1", -1.0)}, map_, {kDep}, no_travel_, hundred_, 0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("is negative")));
  EXPECT_THAT(SizeFleet({MakeOrder("o1", 100.0)}, map_, {kDep}, no_travel_, hundred_, 0), IsOk());
}

TEST_F(FleetSizingTest, RejectsAMultiPalletOrderWithNoWayBack) {
  TravelTimeFn no_way_back = [this](map::NodeIndex a, map::NodeIndex b) {
    return a == kU1 && b == kS1 ? -1.0 : testing::LineTravel(map_, a, b);
  };
  EXPECT_THAT(SizeFleet({MakeOrder("o1", std::nullopt, 3)}, map_, {kDep}, no_way_back, {}, 0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': no route between pickup 'L1' and dropoff 'U1'")));
}

}  // namespace
}  // namespace forklane::allocation
