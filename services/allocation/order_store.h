// Durable storage of the task-allocation service's orders in SQLite (the C
// API of libsqlite3). Two tables:
//   orders        one row per order: its content (request_id is UNIQUE), its
//                 current state and forklift;
//   order_events  every state the orders went through, with the time and the
//                 forklift holding the order after the change.
// Every write is one transaction and returns only after COMMIT, with
// journal_mode=WAL, synchronous=FULL (a committed change survives a power
// cut) and a busy_timeout. On start-up the service reads every order back
// (Load) and replays its events through the core's lifecycle rules, so a
// restart loses nothing. The path ":memory:" gives a private in-memory
// database (tests).
//
// This file does not depend on gRPC.
#ifndef FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_
#define FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/allocation/order.h"
#include "core/common/time.h"

struct sqlite3;

namespace forklane::services::allocation {

// One state change of one order, as stored in order_events.
struct StoredEvent {
  ::forklane::allocation::OrderState state = ::forklane::allocation::OrderState::kQueued;
  Ticks time = 0;
  // The forklift holding the order after the change (none when queued).
  std::optional<std::string> forklift;

  friend bool operator==(const StoredEvent&, const StoredEvent&) = default;
};

// An order as stored: its content, its current state and forklift (the
// orders row) and its events, oldest first (the first is queued at creation).
struct StoredOrder {
  ::forklane::allocation::Order order;
  ::forklane::allocation::OrderState state = ::forklane::allocation::OrderState::kQueued;
  std::optional<std::string> forklift;
  std::vector<StoredEvent> events;
};

// A change to write: order `order_id` enters `event.state`.
struct StateChange {
  std::string order_id;
  StoredEvent event;
};

class OrderStore {
 public:
  // Opens (creating if needed) the database at `path` and its tables.
  // kUnavailable when the file cannot be opened; kInternal for other SQLite
  // errors. Messages name the path.
  static absl::StatusOr<std::unique_ptr<OrderStore>> Open(absl::string_view path);
  ~OrderStore();
  OrderStore(const OrderStore&) = delete;
  OrderStore& operator=(const OrderStore&) = delete;

  // Every stored order, in insertion order. kDataLoss for a row that cannot
  // be decoded (an unknown state name), naming the order.
  absl::StatusOr<std::vector<StoredOrder>> Load() const;

  // Stores a new order as queued, with its first event (queued, created).
  // kAlreadyExists when its id or request_id is already stored; kInternal
  // for other SQLite errors. Nothing is written on error.
  absl::Status Insert(const ::forklane::allocation::Order& order);

  // Applies `changes` in one transaction: appends each event and sets the
  // order's state and forklift. kNotFound (nothing written) when an order is
  // not stored; kInternal for SQLite errors.
  absl::Status Apply(const std::vector<StateChange>& changes);

  const std::string& path() const { return path_; }

 private:
  OrderStore(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  absl::Status Exec(absl::string_view sql);
  absl::Status Error(absl::string_view what) const;

  sqlite3* db_;
  std::string path_;
};

// The state named by OrderStateName ("ORDER_STATE_QUEUED", ...), if any.
std::optional<::forklane::allocation::OrderState> ParseOrderState(absl::string_view name);

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_
