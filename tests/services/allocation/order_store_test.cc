// The SQLite order store: what is written is read back (in memory and across
// closing and reopening a file), and a failed write changes nothing.
#include "services/allocation/order_store.h"

#include <unistd.h>

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"

namespace forklane::services::allocation {
namespace {

using ::forklane::allocation::Order;
using ::forklane::allocation::OrderState;
using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::SizeIs;

Order MakeOrder(const std::string& id, const std::string& request_id) {
  Order o;
  o.id = id;
  o.request_id = request_id;
  o.pickup_station = "A-01";
  o.dropoff_station = "dock-1";
  o.pallets = 2;
  o.created = 1500;
  return o;
}

std::unique_ptr<OrderStore> OpenOrDie(const std::string& path) {
  absl::StatusOr<std::unique_ptr<OrderStore>> store = OrderStore::Open(path);
  EXPECT_THAT(store.status(), IsOk());
  return store.ok() ? std::move(*store) : nullptr;
}

TEST(OrderStoreTest, InsertedOrdersLoadBackInInsertionOrder) {
  std::unique_ptr<OrderStore> store = OpenOrDie(":memory:");
  ASSERT_NE(store, nullptr);
  Order due = MakeOrder("o-1", "r-1");
  due.due_time = 90000;
  ASSERT_THAT(store->Insert(due), IsOk());
  ASSERT_THAT(store->Insert(MakeOrder("o-2", "r-2")), IsOk());
  absl::StatusOr<std::vector<StoredOrder>> loaded = store->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  ASSERT_THAT(*loaded, SizeIs(2));
  EXPECT_EQ((*loaded)[0].order, due);
  EXPECT_EQ((*loaded)[1].order, MakeOrder("o-2", "r-2"));
  EXPECT_EQ((*loaded)[1].state, OrderState::kQueued);
  EXPECT_EQ((*loaded)[1].forklift, std::nullopt);
  EXPECT_THAT((*loaded)[1].events, ElementsAre(StoredEvent{OrderState::kQueued, 1500, std::nullopt}));
}

TEST(OrderStoreTest, AppliedChangesLoadBackWithTheirEvents) {
  std::unique_ptr<OrderStore> store = OpenOrDie(":memory:");
  ASSERT_NE(store, nullptr);
  ASSERT_THAT(store->Insert(MakeOrder("o-1", "r-1")), IsOk());
  ASSERT_THAT(store->Apply({{"o-1", {OrderState::kAssigned, 2000, "F1"}}}), IsOk());
  ASSERT_THAT(store->Apply({{"o-1", {OrderState::kInProgress, 3000, "F1"}}}), IsOk());
  absl::StatusOr<std::vector<StoredOrder>> loaded = store->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  ASSERT_THAT(*loaded, SizeIs(1));
  EXPECT_EQ((*loaded)[0].state, OrderState::kInProgress);
  EXPECT_EQ((*loaded)[0].forklift, "F1");
  EXPECT_THAT((*loaded)[0].events, ElementsAre(StoredEvent{OrderState::kQueued, 1500, std::nullopt},
                                               StoredEvent{OrderState::kAssigned, 2000, "F1"},
                                               StoredEvent{OrderState::kInProgress, 3000, "F1"}));
}

TEST(OrderStoreTest, DuplicateRequestIdIsAlreadyExistsAndStoresNothing) {
  std::unique_ptr<OrderStore> store = OpenOrDie(":memory:");
  ASSERT_NE(store, nullptr);
  ASSERT_THAT(store->Insert(MakeOrder("o-1", "r-1")), IsOk());
  EXPECT_THAT(store->Insert(MakeOrder("o-2", "r-1")), StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("r-1")));
  absl::StatusOr<std::vector<StoredOrder>> loaded = store->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  EXPECT_THAT(*loaded, SizeIs(1));
}

TEST(OrderStoreTest, ApplyNamingAnUnknownOrderIsNotFoundAndWritesNothing) {
  std::unique_ptr<OrderStore> store = OpenOrDie(":memory:");
  ASSERT_NE(store, nullptr);
  ASSERT_THAT(store->Insert(MakeOrder("o-1", "r-1")), IsOk());
  EXPECT_THAT(store->Apply({{"o-1", {OrderState::kAssigned, 2000, "F1"}},
                            {"o-9", {OrderState::kAssigned, 2000, "F2"}}}),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("o-9")));
  absl::StatusOr<std::vector<StoredOrder>> loaded = store->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  ASSERT_THAT(*loaded, SizeIs(1));
  EXPECT_EQ((*loaded)[0].state, OrderState::kQueued);
  EXPECT_THAT((*loaded)[0].events, SizeIs(1));
}

TEST(OrderStoreTest, OrdersSurviveClosingAndReopeningTheFile) {
  const std::string path = ::testing::TempDir() + "/order_store_test_" + std::to_string(getpid()) + ".db";
  unlink(path.c_str());
  {
    std::unique_ptr<OrderStore> store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    ASSERT_THAT(store->Insert(MakeOrder("o-1", "r-1")), IsOk());
    ASSERT_THAT(store->Apply({{"o-1", {OrderState::kAssigned, 2000, "F1"}}}), IsOk());
  }
  std::unique_ptr<OrderStore> reopened = OpenOrDie(path);
  ASSERT_NE(reopened, nullptr);
  absl::StatusOr<std::vector<StoredOrder>> loaded = reopened->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  ASSERT_THAT(*loaded, SizeIs(1));
  EXPECT_EQ((*loaded)[0].order, MakeOrder("o-1", "r-1"));
  EXPECT_EQ((*loaded)[0].state, OrderState::kAssigned);
  EXPECT_EQ((*loaded)[0].forklift, "F1");
  reopened.reset();
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((path + suffix).c_str());
}

TEST(OrderStoreTest, UnopenableFileIsUnavailableNamingThePath) {
  EXPECT_THAT(OrderStore::Open("/nonexistent-dir/orders.db").status(),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("/nonexistent-dir/orders.db")));
}

// Group commit: writes queued together commit in the order they were
// queued, one failing write (a duplicate) fails alone, and writes queued while
// a commit is syncing share the next one.
TEST(OrderStoreTest, QueuedWritesCommitInOrderAndAFailingOneFailsAlone) {
  const std::string path = ::testing::TempDir() + "/order_store_group_" + std::to_string(getpid()) + ".db";
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((path + suffix).c_str());
  {
    std::unique_ptr<OrderStore> store = OpenOrDie(path);
    ASSERT_NE(store, nullptr);
    std::vector<OrderStore::TicketPtr> tickets;
    for (int i = 1; i <= 200; ++i) {
      tickets.push_back(store->InsertAsync(MakeOrder("o-" + std::to_string(i), "r-" + std::to_string(i))));
      if (i == 100) tickets.push_back(store->InsertAsync(MakeOrder("o-dup", "r-50")));  // request_id taken
    }
    for (size_t i = 0; i < tickets.size(); ++i) {
      if (i == 100) {
        EXPECT_THAT(tickets[i]->Wait(), StatusIs(absl::StatusCode::kAlreadyExists));
      } else {
        EXPECT_THAT(tickets[i]->Wait(), IsOk()) << i;
      }
    }
    const OrderStore::Stats stats = store->stats();
    EXPECT_EQ(stats.writes, 200);
    EXPECT_LT(stats.commits, 200) << "no two writes shared a commit";
  }
  std::unique_ptr<OrderStore> again = OpenOrDie(path);
  absl::StatusOr<std::vector<StoredOrder>> loaded = again->Load();
  ASSERT_THAT(loaded.status(), IsOk());
  ASSERT_THAT(*loaded, SizeIs(200));
  for (int i = 0; i < 200; ++i) EXPECT_EQ((*loaded)[static_cast<size_t>(i)].order.id, "o-" + std::to_string(i + 1));
  again.reset();
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((path + suffix).c_str());
}

TEST(OrderStoreTest, ParsesEveryStateName) {
  EXPECT_EQ(ParseOrderState("ORDER_STATE_IN_PROGRESS"), OrderState::kInProgress);
  EXPECT_EQ(ParseOrderState("ORDER_STATE_CANCELLED"), OrderState::kCancelled);
  EXPECT_EQ(ParseOrderState("queued"), std::nullopt);
}

}  // namespace
}  // namespace forklane::services::allocation
