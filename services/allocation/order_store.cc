#include "services/allocation/order_store.h"

#include <sqlite3.h>

#include <cstdint>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace forklane::services::allocation {
namespace {

using ::forklane::allocation::Order;
using ::forklane::allocation::OrderState;
using ::forklane::allocation::OrderStateName;

constexpr int kBusyTimeoutMs = 5000;

constexpr char kSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS orders (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  request_id TEXT NOT NULL UNIQUE,
  pickup_station TEXT NOT NULL,
  dropoff_station TEXT NOT NULL,
  pallets INTEGER NOT NULL,
  due_ticks INTEGER,
  created_ticks INTEGER NOT NULL,
  state TEXT NOT NULL,
  forklift TEXT
);
CREATE TABLE IF NOT EXISTS order_events (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  order_id TEXT NOT NULL REFERENCES orders(id),
  state TEXT NOT NULL,
  time_ticks INTEGER NOT NULL,
  forklift TEXT
);
)sql";

// A prepared statement, finalized on destruction.
class Statement {
 public:
  Statement(sqlite3* db, absl::string_view sql) {
    rc_ = sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  bool ok() const { return rc_ == SQLITE_OK; }
  void Bind(int i, absl::string_view text) {
    sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  void Bind(int i, int64_t value) { sqlite3_bind_int64(stmt_, i, value); }
  void Bind(int i, const std::optional<std::string>& text) {
    if (text) {
      Bind(i, absl::string_view(*text));
    } else {
      sqlite3_bind_null(stmt_, i);
    }
  }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return sqlite3_step(stmt_); }
  std::string Text(int col) const {
    const unsigned char* t = sqlite3_column_text(stmt_, col);
    return t == nullptr ? "" : reinterpret_cast<const char*>(t);
  }
  std::optional<std::string> OptionalText(int col) const {
    if (sqlite3_column_type(stmt_, col) == SQLITE_NULL) return std::nullopt;
    return Text(col);
  }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_ERROR;
};

}  // namespace

std::optional<OrderState> ParseOrderState(absl::string_view name) {
  for (OrderState s : {OrderState::kQueued, OrderState::kAssigned, OrderState::kInProgress, OrderState::kDone,
                       OrderState::kFailed, OrderState::kCancelled}) {
    if (OrderStateName(s) == name) return s;
  }
  return std::nullopt;
}

absl::StatusOr<std::unique_ptr<OrderStore>> OrderStore::Open(absl::string_view path) {
  sqlite3* db = nullptr;
  const std::string p(path);
  if (sqlite3_open_v2(p.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK) {
    const std::string message = db != nullptr ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return absl::UnavailableError(absl::StrCat(path, ": cannot open the order database: ", message));
  }
  std::unique_ptr<OrderStore> store(new OrderStore(db, p));
  sqlite3_busy_timeout(db, kBusyTimeoutMs);
  // An in-memory database has no WAL (SQLite answers "memory"), which is fine.
  FL_RETURN_IF_ERROR(store->Exec("PRAGMA journal_mode=WAL"));
  FL_RETURN_IF_ERROR(store->Exec("PRAGMA synchronous=FULL"));
  FL_RETURN_IF_ERROR(store->Exec("PRAGMA foreign_keys=ON"));
  FL_RETURN_IF_ERROR(store->Exec(kSchema));
  OrderStore* raw = store.get();
  store->writer_ = std::thread([raw] { raw->WriterLoop(); });
  return store;
}

OrderStore::~OrderStore() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  if (writer_.joinable()) writer_.join();
  sqlite3_close(db_);
}

OrderStore::TicketPtr OrderStore::Enqueue(std::function<absl::Status()> run) {
  auto ticket = std::make_shared<Ticket>();
  absl::MutexLock lock(&mu_);
  queue_.push_back({std::move(run), ticket});
  return ticket;
}

OrderStore::TicketPtr OrderStore::InsertAsync(const Order& order) {
  return Enqueue([this, order] { return RunInsert(order); });
}

OrderStore::TicketPtr OrderStore::ApplyAsync(std::vector<StateChange> changes) {
  return Enqueue([this, changes = std::move(changes)] { return RunApply(changes); });
}

OrderStore::Stats OrderStore::stats() const {
  absl::MutexLock lock(&mu_);
  return stats_;
}

void OrderStore::WriterLoop() {
  // Enough to share one sync among every caller of a busy service, small
  // enough to keep a transaction short.
  constexpr size_t kMaxGroup = 1024;
  for (;;) {
    std::vector<Write> group;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](OrderStore* s) ABSL_EXCLUSIVE_LOCKS_REQUIRED(s->mu_) { return s->stopping_ || !s->queue_.empty(); },
          this));
      if (queue_.empty()) return;  // stopping, and everything is committed
      while (!queue_.empty() && group.size() < kMaxGroup) {
        group.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    std::vector<absl::Status> results(group.size());
    absl::Status transaction = Exec("BEGIN IMMEDIATE");
    if (transaction.ok()) {
      for (size_t i = 0; i < group.size(); ++i) {
        // Each write inside its own savepoint: one that fails leaves no trace
        // and does not fail the others.
        results[i] = Exec("SAVEPOINT w");
        if (!results[i].ok()) continue;
        results[i] = group[i].run();
        if (!results[i].ok()) Exec("ROLLBACK TO w").IgnoreError();
        Exec("RELEASE w").IgnoreError();
      }
      transaction = Exec("COMMIT");
      if (!transaction.ok()) Exec("ROLLBACK").IgnoreError();
    }
    int64_t written = 0;
    for (size_t i = 0; i < group.size(); ++i) {
      Ticket& t = *group[i].ticket;
      t.status_ = !transaction.ok() ? transaction : results[i];
      written += t.status_.ok() ? 1 : 0;
    }
    {
      absl::MutexLock lock(&mu_);
      stats_.commits += transaction.ok() ? 1 : 0;
      stats_.writes += written;
    }
    for (Write& w : group) w.ticket->done_.Notify();
  }
}

absl::Status OrderStore::Error(absl::string_view what) const {
  return absl::InternalError(absl::StrCat(path_, ": ", what, ": ", sqlite3_errmsg(db_)));
}

absl::Status OrderStore::Exec(absl::string_view sql) {
  const std::string s(sql);
  if (sqlite3_exec(db_, s.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) {
    return Error(absl::StrCat("'", sql.substr(0, 40), "' failed"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<StoredOrder>> OrderStore::Load() const {
  std::vector<StoredOrder> out;
  absl::flat_hash_map<std::string, size_t> index;
  Statement orders(db_,
                   "SELECT id, request_id, pickup_station, dropoff_station, pallets, due_ticks, "
                   "created_ticks, state, forklift FROM orders ORDER BY seq");
  if (!orders.ok()) return Error("reading orders");
  int rc;
  while ((rc = orders.Step()) == SQLITE_ROW) {
    StoredOrder s;
    s.order.id = orders.Text(0);
    s.order.request_id = orders.Text(1);
    s.order.pickup_station = orders.Text(2);
    s.order.dropoff_station = orders.Text(3);
    s.order.pallets = static_cast<int>(orders.Int(4));
    if (!orders.IsNull(5)) s.order.due_time = orders.Int(5);
    s.order.created = orders.Int(6);
    const std::string state = orders.Text(7);
    const std::optional<OrderState> parsed = ParseOrderState(state);
    if (!parsed) {
      return absl::DataLossError(absl::StrCat(path_, ": order '", s.order.id, "': unknown state '", state, "'"));
    }
    s.state = *parsed;
    s.forklift = orders.OptionalText(8);
    index[s.order.id] = out.size();
    out.push_back(std::move(s));
  }
  if (rc != SQLITE_DONE) return Error("reading orders");
  Statement events(db_, "SELECT order_id, state, time_ticks, forklift FROM order_events ORDER BY seq");
  if (!events.ok()) return Error("reading order events");
  while ((rc = events.Step()) == SQLITE_ROW) {
    const std::string id = events.Text(0);
    const std::string state = events.Text(1);
    const std::optional<OrderState> parsed = ParseOrderState(state);
    auto it = index.find(id);
    if (!parsed || it == index.end()) {
      return absl::DataLossError(
          absl::StrCat(path_, ": event of order '", id, "' in state '", state, "': unknown order or state"));
    }
    out[it->second].events.push_back({*parsed, events.Int(2), events.OptionalText(3)});
  }
  if (rc != SQLITE_DONE) return Error("reading order events");
  return out;
}

absl::Status OrderStore::RunInsert(const Order& order) {
  Statement insert(db_,
                   "INSERT INTO orders (id, request_id, pickup_station, dropoff_station, pallets, "
                   "due_ticks, created_ticks, state, forklift) VALUES (?, ?, ?, ?, ?, ?, ?, ?, NULL)");
  Statement event(db_, "INSERT INTO order_events (order_id, state, time_ticks, forklift) VALUES (?, ?, ?, NULL)");
  absl::Status status;
  if (!insert.ok() || !event.ok()) {
    status = Error("preparing the insert");
  } else {
    insert.Bind(1, absl::string_view(order.id));
    insert.Bind(2, absl::string_view(order.request_id));
    insert.Bind(3, absl::string_view(order.pickup_station));
    insert.Bind(4, absl::string_view(order.dropoff_station));
    insert.Bind(5, static_cast<int64_t>(order.pallets));
    if (order.due_time) insert.Bind(6, *order.due_time);
    insert.Bind(7, order.created);
    insert.Bind(8, OrderStateName(OrderState::kQueued));
    const int rc = insert.Step();
    if (rc == SQLITE_CONSTRAINT) {
      status = absl::AlreadyExistsError(absl::StrCat(path_, ": order '", order.id, "' (request_id '",
                                                     order.request_id, "') is already stored"));
    } else if (rc != SQLITE_DONE) {
      status = Error(absl::StrCat("inserting order '", order.id, "'"));
    } else {
      event.Bind(1, absl::string_view(order.id));
      event.Bind(2, OrderStateName(OrderState::kQueued));
      event.Bind(3, order.created);
      if (event.Step() != SQLITE_DONE) status = Error(absl::StrCat("inserting the event of order '", order.id, "'"));
    }
  }
  return status;
}

absl::Status OrderStore::RunApply(const std::vector<StateChange>& changes) {
  absl::Status status;
  for (const StateChange& c : changes) {
    Statement update(db_, "UPDATE orders SET state = ?, forklift = ? WHERE id = ?");
    Statement event(db_, "INSERT INTO order_events (order_id, state, time_ticks, forklift) VALUES (?, ?, ?, ?)");
    if (!update.ok() || !event.ok()) {
      status = Error("preparing the update");
      break;
    }
    update.Bind(1, OrderStateName(c.event.state));
    update.Bind(2, c.event.forklift);
    update.Bind(3, absl::string_view(c.order_id));
    if (update.Step() != SQLITE_DONE) {
      status = Error(absl::StrCat("updating order '", c.order_id, "'"));
      break;
    }
    if (sqlite3_changes(db_) != 1) {
      status = absl::NotFoundError(absl::StrCat(path_, ": order '", c.order_id, "' is not stored"));
      break;
    }
    event.Bind(1, absl::string_view(c.order_id));
    event.Bind(2, OrderStateName(c.event.state));
    event.Bind(3, c.event.time);
    event.Bind(4, c.event.forklift);
    if (event.Step() != SQLITE_DONE) {
      status = Error(absl::StrCat("inserting an event of order '", c.order_id, "'"));
      break;
    }
  }
  return status;
}

}  // namespace forklane::services::allocation
