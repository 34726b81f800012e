// Unit tests of the order lifecycle (CheckTransition), the order rules
// (CheckOrderIds, CheckPallets, CheckDueTime, CheckStations, ValidateOrder)
// and the OrderBook (idempotency, transitions, history).
#include "core/allocation/order.h"

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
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
using ::forklane::testing::IsOkAndHolds;
using ::forklane::testing::StatusIs;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::SizeIs;

using S = OrderState;
constexpr S kAllStates[] = {S::kQueued, S::kDone,   S::kAssigned,
                            S::kFailed, S::kInProgress, S::kCancelled};

Order MakeOrder(std::string id = "o1", std::string request_id = "r1") {
  Order order;
  order.id = std::move(id);
  order.request_id = std::move(request_id);
  order.pickup_station = "L1";
  order.dropoff_station = "U1";
  order.pallets = 1;
  order.due_time = 60'000;
  order.created = 1'000;
  return order;
}

TEST(OrderStateTest, NamesEveryState) {
  EXPECT_EQ(OrderStateName(S::kQueued), "ORDER_STATE_QUEUED");
  EXPECT_EQ(OrderStateName(S::kAssigned), "ORDER_STATE_ASSIGNED");
  EXPECT_EQ(OrderStateName(S::kInProgress), "ORDER_STATE_IN_PROGRESS");
  EXPECT_EQ(OrderStateName(S::kDone), "ORDER_STATE_DONE");
  EXPECT_EQ(OrderStateName(S::kFailed), "ORDER_STATE_FAILED");
  EXPECT_EQ(OrderStateName(S::kCancelled), "ORDER_STATE_CANCELLED");
}

// The complete table: exactly these eight transitions are legal.
TEST(CheckTransitionTest, AllowsExactlyTheLifecycleTable) {
  const std::vector<std::pair<S, S>> legal = {
      {S::kQueued, S::kAssigned},     {S::kQueued, S::kCancelled},
      {S::kAssigned, S::kInProgress}, {S::kAssigned, S::kQueued},
      {S::kAssigned, S::kCancelled},  {S::kInProgress, S::kDone},
      {S::kInProgress, S::kFailed},   {S::kInProgress, S::kQueued}};
  int checked = 0;
  for (S from : kAllStates) {
    for (S to : kAllStates) {
      SCOPED_TRACE(absl::StrCat(OrderStateName(from), " -> ", OrderStateName(to)));
      const bool is_legal =
          std::find(legal.begin(), legal.end(), std::make_pair(from, to)) != legal.end();
      if (is_legal) {
        EXPECT_THAT(CheckTransition(from, to), IsOk());
      } else {
        EXPECT_THAT(CheckTransition(from, to),
                    StatusIs(absl::StatusCode::kFailedPrecondition,
                             AllOf(HasSubstr(OrderStateName(from)),
                                   HasSubstr(OrderStateName(to)))));
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 36);
}

TEST(CheckTransitionTest, RefusesLeavingFinalStates) {
  for (S final_state : {S::kDone, S::kFailed, S::kCancelled}) {
    EXPECT_THAT(CheckTransition(final_state, S::kQueued),
                StatusIs(absl::StatusCode::kFailedPrecondition,
                         HasSubstr(absl::StrCat("from ", OrderStateName(final_state),
                                                " to ORDER_STATE_QUEUED"))));
  }
}

class ValidateOrderTest : public ::testing::Test {
 protected:
  map::WarehouseMap map_ = testing::LineMap();
};

TEST_F(ValidateOrderTest, AcceptsAValidOrder) {
  EXPECT_THAT(ValidateOrder(MakeOrder(), map_), IsOk());
}

TEST_F(ValidateOrderTest, AcceptsOrderWithoutDueTimeAndMaximumPallets) {
  Order order = MakeOrder();
  order.due_time.reset();
  order.pallets = kMaxPalletsPerOrder;
  EXPECT_THAT(ValidateOrder(order, map_), IsOk());
}

TEST_F(ValidateOrderTest, RejectsEmptyId) {
  EXPECT_THAT(ValidateOrder(MakeOrder("", "r7"), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("'r7'"), HasSubstr("empty id"))));
}

TEST_F(ValidateOrderTest, RejectsEmptyRequestId) {
  EXPECT_THAT(ValidateOrder(MakeOrder("o7", ""), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("order 'o7'"), HasSubstr("empty request_id"))));
}

TEST_F(ValidateOrderTest, RejectsUnknownPickupStation) {
  Order order = MakeOrder();
  order.pickup_station = "L9";
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kNotFound,
                       AllOf(HasSubstr("order 'o1'"), HasSubstr("pickup station 'L9'"))));
}

TEST_F(ValidateOrderTest, RejectsPickupThatIsNotALoadingStation) {
  Order order = MakeOrder();
  order.pickup_station = "D1";
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pickup station 'D1' is of kind depot, not loading")));
}

TEST_F(ValidateOrderTest, RejectsUnknownDropoffStation) {
  Order order = MakeOrder();
  order.dropoff_station = "U9";
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("dropoff station 'U9'")));
}

TEST_F(ValidateOrderTest, RejectsDropoffThatIsNotAnUnloadingStation) {
  Order order = MakeOrder();
  order.dropoff_station = "L2";
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("dropoff station 'L2' is of kind loading, not unloading")));
}

TEST_F(ValidateOrderTest, RejectsSamePickupAndDropoff) {
  Order order = MakeOrder();
  order.dropoff_station = "L1";
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pickup and dropoff are both station 'L1'")));
}

TEST_F(ValidateOrderTest, RejectsZeroPallets) {
  Order order = MakeOrder();
  order.pallets = 0;
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pallets 0 outside [1, 100]")));
}

TEST_F(ValidateOrderTest, RejectsTooManyPallets) {
  Order order = MakeOrder();
  order.pallets = 101;
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("pallets 101")));
}

TEST_F(ValidateOrderTest, RejectsNegativeDueTime) {
  Order order = MakeOrder();
  order.due_time = -5;
  EXPECT_THAT(ValidateOrder(order, map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': due_time -5 ms is negative")));
}

// The order rules one by one (order.h), at their boundaries.

TEST(CheckOrderIdsTest, NeedsBothIds) {
  EXPECT_THAT(CheckOrderIds(MakeOrder("o1", "r1")), IsOk());
  EXPECT_THAT(CheckOrderIds(MakeOrder("", "r1")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order with request_id 'r1': empty id")));
  EXPECT_THAT(CheckOrderIds(MakeOrder("o1", "")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': empty request_id")));
  // Both missing: the id is named first.
  EXPECT_THAT(CheckOrderIds(MakeOrder("", "")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty id")));
}

TEST(CheckPalletsTest, AcceptsOneToTheMaximum) {
  for (int pallets : {1, 2, kMaxPalletsPerOrder - 1, kMaxPalletsPerOrder}) {
    Order order = MakeOrder();
    order.pallets = pallets;
    EXPECT_THAT(CheckPallets(order), IsOk()) << pallets;
  }
}

TEST(CheckPalletsTest, RefusesBelowOneAndAboveTheMaximum) {
  for (int pallets : {0, -1, kMaxPalletsPerOrder + 1, 1'000'000}) {
    Order order = MakeOrder();
    order.pallets = pallets;
    EXPECT_THAT(CheckPallets(order),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("order 'o1': pallets ", pallets,
                                                " outside [1, 100]"))))
        << pallets;
  }
}

TEST(CheckDueTimeTest, AcceptsNoneZeroAndAnyTimeFromZeroOn) {
  Order order = MakeOrder();
  order.due_time.reset();
  EXPECT_THAT(CheckDueTime(order), IsOk());
  order.due_time = 0;
  EXPECT_THAT(CheckDueTime(order), IsOk());
  // Before its creation (1 s): late from the start, but a valid order.
  order.due_time = 500;
  EXPECT_THAT(CheckDueTime(order), IsOk());
}

TEST(CheckDueTimeTest, RefusesANegativeDueTime) {
  Order order = MakeOrder();
  order.due_time = -1;
  EXPECT_THAT(CheckDueTime(order), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("order 'o1': due_time -1 ms is negative")));
}

class CheckStationsTest : public ::testing::Test {
 protected:
  Order Between(std::string pickup, std::string dropoff) {
    Order order = MakeOrder();
    order.pickup_station = std::move(pickup);
    order.dropoff_station = std::move(dropoff);
    return order;
  }
  map::WarehouseMap map_ = testing::LineMap();
};

TEST_F(CheckStationsTest, AcceptsALoadingToAnUnloadingStation) {
  for (const char* pickup : {"L1", "L2"}) {
    for (const char* dropoff : {"U1", "U2"}) {
      EXPECT_THAT(CheckStations(Between(pickup, dropoff), map_), IsOk()) << pickup << dropoff;
    }
  }
}

// The unknown-station message names the station, the map and the role.
TEST_F(CheckStationsTest, UnknownStationIsNotFoundNamingStationMapAndRole) {
  EXPECT_THAT(CheckStations(Between("L9", "U1"), map_),
              StatusIs(absl::StatusCode::kNotFound,
                       HasSubstr("order 'o1': station 'L9' is not a station of map 'line' "
                                 "(pickup station 'L9')")));
  EXPECT_THAT(CheckStations(Between("L1", "U9"), map_),
              StatusIs(absl::StatusCode::kNotFound,
                       HasSubstr("order 'o1': station 'U9' is not a station of map 'line' "
                                 "(dropoff station 'U9')")));
}

// A station id missing altogether is a malformed order, not an unknown station.
TEST_F(CheckStationsTest, EmptyStationIsInvalid) {
  EXPECT_THAT(CheckStations(Between("", "U1"), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': empty pickup_station")));
  EXPECT_THAT(CheckStations(Between("L1", ""), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': empty dropoff_station")));
  EXPECT_THAT(CheckStations(Between("", ""), map_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty pickup_station")));
}

TEST_F(CheckStationsTest, RefusesEveryOtherKindAtEachEnd) {
  for (const char* pickup : {"U1", "D1", "C1"}) {
    EXPECT_THAT(CheckStations(Between(pickup, "U2"), map_),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("pickup station '", pickup, "' is of kind"))))
        << pickup;
  }
  for (const char* dropoff : {"L2", "D1", "C1"}) {
    EXPECT_THAT(CheckStations(Between("L1", dropoff), map_),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("dropoff station '", dropoff, "' is of kind"))))
        << dropoff;
  }
  EXPECT_THAT(CheckStations(Between("L1", "C1"), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("dropoff station 'C1' is of kind charger, not unloading")));
}

// pickup == dropoff is reported as itself, before the kinds, and before the
// map is asked (an unknown station twice is the same mistake).
TEST_F(CheckStationsTest, SameStationTwiceIsReportedFirst) {
  EXPECT_THAT(CheckStations(Between("U1", "U1"), map_),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': pickup and dropoff are both station 'U1'")));
  EXPECT_THAT(CheckStations(Between("X", "X"), map_),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("both station 'X'")));
}

// ValidateOrder reports the first broken rule in the documented order: ids,
// stations, pallets, due time.
TEST_F(ValidateOrderTest, ReportsTheFirstBrokenRuleInOrder) {
  Order order = MakeOrder("", "r1");
  order.pickup_station = "D1";
  order.pallets = 0;
  order.due_time = -1;
  EXPECT_THAT(ValidateOrder(order, map_), StatusIs(absl::StatusCode::kInvalidArgument,
                                                   HasSubstr("empty id")));
  order.id = "o1";
  EXPECT_THAT(ValidateOrder(order, map_), StatusIs(absl::StatusCode::kInvalidArgument,
                                                   HasSubstr("pickup station 'D1'")));
  order.pickup_station = "L1";
  EXPECT_THAT(ValidateOrder(order, map_), StatusIs(absl::StatusCode::kInvalidArgument,
                                                   HasSubstr("pallets 0")));
  order.pallets = 1;
  EXPECT_THAT(ValidateOrder(order, map_), StatusIs(absl::StatusCode::kInvalidArgument,
                                                   HasSubstr("due_time -1 ms")));
  order.due_time = 0;
  EXPECT_THAT(ValidateOrder(order, map_), IsOk());
}

TEST(OrderBookTest, RejectsEmptyIdWithTheRuleOfCheckOrderIds) {
  OrderBook book;
  EXPECT_THAT(book.Submit(MakeOrder("", "r1")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order with request_id 'r1': empty id")));
  EXPECT_THAT(book.List(), SizeIs(0));
}

TEST(OrderBookTest, SubmitQueuesTheOrderWithItsFirstEvent) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOkAndHolds(std::string("o1")));
  absl::StatusOr<OrderRecord> record = book.Get("o1");
  ASSERT_THAT(record, IsOk());
  EXPECT_EQ(record->order, MakeOrder());
  EXPECT_EQ(record->state, S::kQueued);
  EXPECT_EQ(record->forklift, std::nullopt);
  EXPECT_THAT(record->history, ElementsAre(OrderEvent{S::kQueued, 1'000}));
}

TEST(OrderBookTest, ResubmittingTheSameRequestReturnsTheExistingOrder) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder("o1", "r1")), IsOk());
  // A client retry: fresh id and creation time, same request and content.
  Order retry = MakeOrder("o2", "r1");
  retry.created = 5'000;
  EXPECT_THAT(book.Submit(retry), IsOkAndHolds(std::string("o1")));
  EXPECT_THAT(book.List(), SizeIs(1));
  EXPECT_THAT(book.Get("o2"), StatusIs(absl::StatusCode::kNotFound));
}

TEST(OrderBookTest, RejectsReusedRequestIdWithDifferentContent) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder("o1", "r1")), IsOk());
  Order other = MakeOrder("o2", "r1");
  other.pallets = 3;
  EXPECT_THAT(book.Submit(other),
              StatusIs(absl::StatusCode::kAlreadyExists,
                       AllOf(HasSubstr("request_id 'r1'"), HasSubstr("order 'o1'"))));
  EXPECT_THAT(book.List(), SizeIs(1));
}

TEST(OrderBookTest, RejectsReusedRequestIdWithDifferentDueTime) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder("o1", "r1")), IsOk());
  Order other = MakeOrder("o1", "r1");
  other.due_time.reset();
  EXPECT_THAT(book.Submit(other), StatusIs(absl::StatusCode::kAlreadyExists,
                                           HasSubstr("request_id 'r1'")));
}

TEST(OrderBookTest, RejectsDuplicateOrderId) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder("o1", "r1")), IsOk());
  EXPECT_THAT(book.Submit(MakeOrder("o1", "r2")),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("order 'o1' already exists")));
  EXPECT_THAT(book.List(), SizeIs(1));
  // The refused request id stays free.
  EXPECT_THAT(book.Submit(MakeOrder("o2", "r2")), IsOkAndHolds(std::string("o2")));
}

TEST(OrderBookTest, RejectsEmptyRequestId) {
  OrderBook book;
  EXPECT_THAT(book.Submit(MakeOrder("o1", "")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("order 'o1'")));
  EXPECT_THAT(book.List(), SizeIs(0));
}

TEST(OrderBookTest, ListsInSubmissionOrder) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder("b", "r1")), IsOk());
  ASSERT_THAT(book.Submit(MakeOrder("a", "r2")), IsOk());
  const std::vector<OrderRecord> records = book.List();
  ASSERT_THAT(records, SizeIs(2));
  EXPECT_EQ(records[0].order.id, "b");
  EXPECT_EQ(records[1].order.id, "a");
}

TEST(OrderBookTest, GetUnknownOrderIsNotFound) {
  OrderBook book;
  EXPECT_THAT(book.Get("nope"), StatusIs(absl::StatusCode::kNotFound, HasSubstr("'nope'")));
}

TEST(OrderBookTest, RecordsForkliftAndHistoryThroughTheLifecycle) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kAssigned, 2'000, "f1"), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kInProgress, 3'000), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kDone, 9'000), IsOk());
  absl::StatusOr<OrderRecord> record = book.Get("o1");
  ASSERT_THAT(record, IsOk());
  EXPECT_EQ(record->state, S::kDone);
  EXPECT_EQ(record->forklift, "f1");
  EXPECT_THAT(record->history,
              ElementsAre(OrderEvent{S::kQueued, 1'000}, OrderEvent{S::kAssigned, 2'000},
                          OrderEvent{S::kInProgress, 3'000}, OrderEvent{S::kDone, 9'000}));
}

TEST(OrderBookTest, ReassignmentReleasesTheForklift) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kAssigned, 2'000, "f1"), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kInProgress, 3'000), IsOk());
  ASSERT_THAT(book.Transition("o1", S::kQueued, 4'000), IsOk());
  EXPECT_EQ(book.Get("o1")->forklift, std::nullopt);
  ASSERT_THAT(book.Transition("o1", S::kAssigned, 5'000, "f2"), IsOk());
  EXPECT_EQ(book.Get("o1")->forklift, "f2");
  EXPECT_THAT(book.Get("o1")->history, SizeIs(5));
}

TEST(OrderBookTest, IllegalTransitionChangesNothing) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  EXPECT_THAT(book.Transition("o1", S::kDone, 2'000),
              StatusIs(absl::StatusCode::kFailedPrecondition,
                       HasSubstr("order 'o1': an order cannot go from ORDER_STATE_QUEUED to "
                                 "ORDER_STATE_DONE")));
  EXPECT_EQ(book.Get("o1")->state, S::kQueued);
  EXPECT_THAT(book.Get("o1")->history, SizeIs(1));
}

TEST(OrderBookTest, AssigningNeedsAForklift) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  EXPECT_THAT(book.Transition("o1", S::kAssigned, 2'000),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': assigning needs a forklift id")));
  EXPECT_EQ(book.Get("o1")->state, S::kQueued);
}

TEST(OrderBookTest, RejectsForkliftForOtherTransitions) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  EXPECT_THAT(book.Transition("o1", S::kCancelled, 2'000, "f1"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("forklift 'f1'"), HasSubstr("ORDER_STATE_CANCELLED"))));
  EXPECT_EQ(book.Get("o1")->state, S::kQueued);
}

TEST(OrderBookTest, RejectsTimeBeforeLastEvent) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  EXPECT_THAT(book.Transition("o1", S::kAssigned, 999, "f1"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("order 'o1': time 999 ms is before its last event at 1000 ms")));
  EXPECT_EQ(book.Get("o1")->forklift, std::nullopt);
  EXPECT_THAT(book.Get("o1")->history, SizeIs(1));
}

TEST(OrderBookTest, TransitionOfUnknownOrderIsNotFound) {
  OrderBook book;
  EXPECT_THAT(book.Transition("ghost", S::kCancelled, 0),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("'ghost'")));
}

TEST(OrderBookTest, CountsAndIndexesFollowEveryTransition) {
  OrderBook book;
  for (int i = 1; i <= 4; ++i) {
    ASSERT_THAT(book.Submit(MakeOrder(absl::StrCat("o", i), absl::StrCat("r", i))), IsOk());
  }
  ASSERT_THAT(book.Transition("o2", S::kAssigned, 2'000, "f1"), IsOk());
  ASSERT_THAT(book.Transition("o3", S::kAssigned, 2'000, "f1"), IsOk());
  ASSERT_THAT(book.Transition("o3", S::kInProgress, 3'000), IsOk());
  ASSERT_THAT(book.Transition("o3", S::kDone, 4'000), IsOk());
  ASSERT_THAT(book.Transition("o4", S::kCancelled, 2'000), IsOk());
  EXPECT_EQ(book.Count(S::kQueued), 1);
  EXPECT_EQ(book.Count(S::kAssigned), 1);
  EXPECT_EQ(book.Count(S::kDone), 1);
  EXPECT_EQ(book.Count(S::kCancelled), 1);
  EXPECT_THAT(book.InState(S::kQueued), ElementsAre(0u));
  ASSERT_NE(book.OfForklift("f1"), nullptr);
  EXPECT_THAT(*book.OfForklift("f1"), ElementsAre(1u, 2u));  // the final one keeps its forklift
  ASSERT_NE(book.HeldBy("f1"), nullptr);
  EXPECT_THAT(*book.HeldBy("f1"), ElementsAre(1u));  // but f1 holds only the assigned one
  // Back to the queue: the forklift lets go.
  ASSERT_THAT(book.Transition("o2", S::kQueued, 5'000), IsOk());
  EXPECT_THAT(*book.OfForklift("f1"), ElementsAre(2u));
  EXPECT_EQ(book.HeldBy("f1"), nullptr);
  EXPECT_THAT(book.InState(S::kQueued), ElementsAre(0u, 1u));
  EXPECT_EQ(book.OfForklift("f9"), nullptr);
  // A refused transition changes no count.
  EXPECT_THAT(book.Transition("o3", S::kQueued, 6'000), StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_EQ(book.Count(S::kDone), 1);
}

TEST(OrderBookTest, CheckMoveAndCheckSubmitChangeNothing) {
  OrderBook book;
  ASSERT_THAT(book.Submit(MakeOrder()), IsOk());
  EXPECT_THAT(book.CheckMove("o1", S::kAssigned, 2'000, "f1"), IsOk());
  EXPECT_THAT(book.CheckMove("o1", S::kAssigned, 999, "f1"), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(book.CheckMove("o9", S::kAssigned, 2'000, "f1"), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_EQ(book.Get("o1")->state, S::kQueued);
  EXPECT_THAT(book.CheckSubmit(MakeOrder("o2", "r2")), IsOkAndHolds(std::string("o2")));
  EXPECT_THAT(book.CheckSubmit(MakeOrder("o2", "r1")), IsOkAndHolds("o1"));  // a retry
  EXPECT_EQ(book.size(), 1u);
}

TEST(OrderBookTest, ScanPagesWithAndWithoutFilters) {
  OrderBook book;
  for (int i = 1; i <= 5; ++i) {
    ASSERT_THAT(book.Submit(MakeOrder(absl::StrCat("o", i), absl::StrCat("r", i))), IsOk());
  }
  ASSERT_THAT(book.Transition("o2", S::kAssigned, 2'000, "f1"), IsOk());
  ASSERT_THAT(book.Transition("o4", S::kAssigned, 2'000, "f2"), IsOk());
  auto ids = [](const OrderBook::Page& page) {
    std::vector<std::string> out;
    for (const OrderRecord* r : page.records) out.push_back(r->order.id);
    return out;
  };
  OrderBook::Page page = book.Scan(0, 2, std::nullopt, std::nullopt);
  EXPECT_THAT(ids(page), ElementsAre("o1", "o2"));
  EXPECT_EQ(page.next, 2u);
  page = book.Scan(4, 2, std::nullopt, std::nullopt);
  EXPECT_THAT(ids(page), ElementsAre("o5"));
  EXPECT_EQ(page.next, std::nullopt);
  page = book.Scan(0, 2, S::kQueued, std::nullopt);
  EXPECT_THAT(ids(page), ElementsAre("o1", "o3"));
  EXPECT_EQ(page.next, 4u);
  page = book.Scan(*page.next, 2, S::kQueued, std::nullopt);
  EXPECT_THAT(ids(page), ElementsAre("o5"));
  EXPECT_EQ(page.next, std::nullopt);
  page = book.Scan(0, 10, S::kAssigned, std::string("f2"));
  EXPECT_THAT(ids(page), ElementsAre("o4"));
  page = book.Scan(0, 10, S::kQueued, std::string("f2"));
  EXPECT_THAT(ids(page), ::testing::IsEmpty());
  page = book.Scan(99, 10, std::nullopt, std::nullopt);
  EXPECT_THAT(ids(page), ::testing::IsEmpty());
}

}  // namespace
}  // namespace forklane::allocation
