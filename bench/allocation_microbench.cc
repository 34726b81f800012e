// Google Benchmark micro-benchmarks of the allocation service's order book
// per change (docs/benchmarks.md, "The order book"): one state change of an
// order in a book of N orders, as the service made it before issue 13 (copy
// the book, change the copy, adopt it, then count every order for the
// gauges, itself over a copy of the records) and as it makes it now (check,
// change in place, read the kept counts). The SQLite write is left out: it
// is the same in both, and measured under load (docs/benchmarks.md, "Order
// intake").
#include <array>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "bench/bench_main.h"
#include "benchmark/benchmark.h"
#include "core/allocation/order.h"

namespace {

using forklane::allocation::Order;
using forklane::allocation::OrderBook;
using forklane::allocation::OrderRecord;
using forklane::allocation::OrderState;

// A book of `n` orders, most of them done (a warehouse some hours in), the
// last 100 queued.
OrderBook MakeBook(int n) {
  OrderBook book;
  for (int i = 0; i < n; ++i) {
    Order o;
    o.id = absl::StrCat("o-", i + 1);
    o.request_id = absl::StrCat("r-", i + 1);
    o.pickup_station = "A-01";
    o.dropoff_station = "dock-1";
    o.created = i;
    (void)book.Submit(o);
    if (i < n - 100) {
      (void)book.Transition(o.id, OrderState::kAssigned, i, absl::StrCat("F", i % 1000));
      (void)book.Transition(o.id, OrderState::kInProgress, i);
      (void)book.Transition(o.id, OrderState::kDone, i);
    }
  }
  return book;
}

// Assigns and requeues one of the queued orders, in turn: two changes per
// iteration, each with its gauge update.
template <bool kCopy>
void BM_OrderChange(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  OrderBook book = MakeBook(n);
  std::array<int, 6> gauges{};
  int64_t t = n;
  int k = 0;
  for (auto _ : state) {
    const std::string id = absl::StrCat("o-", n - (k++ % 100));
    for (const OrderState to : {OrderState::kAssigned, OrderState::kQueued}) {
      std::optional<std::string> forklift;
      if (to == OrderState::kAssigned) forklift = "F1";
      ++t;
      if constexpr (kCopy) {
        // Before: ApplyMoves' copy, then UpdateGauges over List().
        OrderBook next = book;
        (void)next.Transition(id, to, t, forklift);
        book = std::move(next);
        absl::flat_hash_map<OrderState, int> counts;
        for (const OrderRecord& r : book.List()) ++counts[r.state];
        for (int s = 0; s < 6; ++s) gauges[static_cast<size_t>(s)] = counts[static_cast<OrderState>(s)];
      } else {
        // Now: check, change in place, kept counts.
        if (book.CheckMove(id, to, t, forklift).ok()) (void)book.Transition(id, to, t, forklift);
        for (int s = 0; s < 6; ++s) gauges[static_cast<size_t>(s)] = book.Count(static_cast<OrderState>(s));
      }
    }
    benchmark::DoNotOptimize(gauges);
  }
  state.SetItemsProcessed(2 * state.iterations());
}
BENCHMARK_TEMPLATE(BM_OrderChange, true)->Name("BM_OrderChange/copy_and_scan")->Arg(1000)->Arg(10000)->Arg(50000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_OrderChange, false)->Name("BM_OrderChange/incremental")->Arg(1000)->Arg(10000)->Arg(50000)
    ->Unit(benchmark::kMicrosecond);

// One page of the queued orders (ListOrders?state=QUEUED&page_size=100)
// in a book of N orders, most of them done: a scan of every order before,
// the state index now.
template <bool kScan>
void BM_ListQueuedPage(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const OrderBook book = MakeBook(n);
  for (auto _ : state) {
    std::vector<const OrderRecord*> page;
    if constexpr (kScan) {
      for (const OrderRecord& r : book.records()) {
        if (r.state == OrderState::kQueued && page.size() < 100) page.push_back(&r);
      }
    } else {
      page = book.Scan(0, 100, OrderState::kQueued, std::nullopt).records;
    }
    benchmark::DoNotOptimize(page);
  }
}
BENCHMARK_TEMPLATE(BM_ListQueuedPage, true)->Name("BM_ListQueuedPage/scan")->Arg(1000)->Arg(50000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_ListQueuedPage, false)->Name("BM_ListQueuedPage/index")->Arg(1000)->Arg(50000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

FL_BENCHMARK_MAIN("allocation_microbench", "the allocation service's order book per change")
