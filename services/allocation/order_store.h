// Durable storage of the task-allocation service's orders in SQLite (the C
// API of libsqlite3). Two tables:
//   orders        one row per order: its content (request_id is UNIQUE), its
//                 current state and forklift;
//   order_events  every state the orders went through, with the time and the
//                 forklift holding the order after the change.
// Every write returns only after the COMMIT that holds it, with
// journal_mode=WAL, synchronous=FULL (a committed change survives a power
// cut) and a busy_timeout. Writes are group-committed: one writer thread
// takes every write queued while the previous COMMIT was being synced and
// commits them together, in the order they were queued, in one transaction
// (one fsync), each inside its own SAVEPOINT so that one failing write
// (a duplicate) fails alone. A lone write waits for nothing; concurrent ones
// share the sync, so that intake scales with the number of callers
// (docs/benchmarks.md, "Order intake"). On start-up the service reads every order back
// (Load) and replays its events through the core's lifecycle rules, so a
// restart loses nothing. The path ":memory:" gives a private in-memory
// database (tests).
//
// This file does not depend on gRPC.
#ifndef FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_
#define FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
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
  // A write queued for the next group commit.
  class Ticket {
   public:
    // Blocks until the write's transaction has committed (OK) or the write
    // failed (nothing of it is stored then).
    absl::Status Wait() const {
      done_.WaitForNotification();
      return status_;
    }
    bool done() const { return done_.HasBeenNotified(); }

   private:
    friend class OrderStore;
    absl::Status status_;
    absl::Notification done_;
  };
  using TicketPtr = std::shared_ptr<Ticket>;

  // How many transactions were committed and how many writes they held.
  struct Stats {
    int64_t commits = 0;
    int64_t writes = 0;
  };

  // Opens (creating if needed) the database at `path` and its tables, and
  // starts the writer thread. kUnavailable when the file cannot be opened;
  // kInternal for other SQLite errors. Messages name the path.
  static absl::StatusOr<std::unique_ptr<OrderStore>> Open(absl::string_view path);
  // Commits what is queued, then stops the writer.
  ~OrderStore();
  OrderStore(const OrderStore&) = delete;
  OrderStore& operator=(const OrderStore&) = delete;

  // Every stored order, in insertion order. kDataLoss for a row that cannot
  // be decoded (an unknown state name), naming the order. For start-up:
  // writes still queued are not seen.
  absl::StatusOr<std::vector<StoredOrder>> Load() const;

  // Stores a new order as queued, with its first event (queued, created).
  // kAlreadyExists when its id or request_id is already stored; kInternal
  // for other SQLite errors. Nothing is written on error. Returns once
  // committed.
  absl::Status Insert(const ::forklane::allocation::Order& order) { return InsertAsync(order)->Wait(); }
  // The same, queued: returns at once; the ticket tells when it committed.
  // Writes commit in the order they were queued.
  TicketPtr InsertAsync(const ::forklane::allocation::Order& order);

  // Applies `changes` atomically: appends each event and sets the order's
  // state and forklift. kNotFound (nothing written) when an order is not
  // stored; kInternal for SQLite errors. Returns once committed.
  absl::Status Apply(const std::vector<StateChange>& changes) { return ApplyAsync(changes)->Wait(); }
  TicketPtr ApplyAsync(std::vector<StateChange> changes);

  Stats stats() const;
  const std::string& path() const { return path_; }

 private:
  struct Write {
    std::function<absl::Status()> run;  // on the writer thread, inside the transaction
    TicketPtr ticket;
  };

  OrderStore(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  absl::Status Exec(absl::string_view sql);
  absl::Status Error(absl::string_view what) const;
  TicketPtr Enqueue(std::function<absl::Status()> run);
  void WriterLoop();
  absl::Status RunInsert(const ::forklane::allocation::Order& order);
  absl::Status RunApply(const std::vector<StateChange>& changes);

  sqlite3* db_;
  std::string path_;
  mutable absl::Mutex mu_;
  std::deque<Write> queue_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  Stats stats_ ABSL_GUARDED_BY(mu_);
  std::thread writer_;
};

// The state named by OrderStateName ("ORDER_STATE_QUEUED", ...), if any.
std::optional<::forklane::allocation::OrderState> ParseOrderState(absl::string_view name);

}  // namespace forklane::services::allocation

#endif  // FORKLANE_SERVICES_ALLOCATION_ORDER_STORE_H_
