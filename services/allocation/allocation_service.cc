#include "services/allocation/allocation_service.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/container/btree_set.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/allocation/allocator.h"
#include "core/common/status_macros.h"
#include "services/common/client.h"
#include "services/common/grpc_status.h"
#include "spdlog/spdlog.h"

namespace forklane::services::allocation {
namespace {

using ::forklane::allocation::Order;
using ::forklane::allocation::OrderBook;
using ::forklane::allocation::OrderRecord;
using ::forklane::allocation::OrderState;
using ::forklane::allocation::OrderStateName;

constexpr OrderState kAllStates[] = {OrderState::kQueued, OrderState::kAssigned, OrderState::kInProgress,
                                     OrderState::kDone,   OrderState::kFailed,   OrderState::kCancelled};

// "queued", "assigned", "in_progress", ...: the state label of the gauge.
std::string StateLabel(OrderState state) {
  return absl::AsciiStrToLower(absl::StripPrefix(OrderStateName(state), "ORDER_STATE_"));
}

absl::StatusOr<map::NodeIndex> NodeFromProto(const map::WarehouseMap& map, const std::string& id,
                                             absl::string_view field) {
  if (id.empty()) return absl::InvalidArgumentError(absl::StrCat(field, ": required"));
  const std::optional<map::NodeIndex> n = map.FindNode(id);
  if (!n) return absl::NotFoundError(absl::StrCat(field, ": unknown node '", id, "'"));
  return *n;
}

}  // namespace

AllocationService::AllocationService(const map::WarehouseMap& map, const map::MotionModel& motion,
                                     OrderStore& store, Metrics& metrics)
    : map_(map),
      times_{motion.load_seconds, motion.unload_seconds},
      planner_(map, motion),
      store_(store),
      metrics_(metrics) {
  prometheus::Registry& r = metrics.registry();
  submitted_ = &prometheus::BuildCounter()
                    .Name("forklane_allocation_orders_submitted_total")
                    .Help("Orders created by SubmitOrder (idempotent retries are not counted).")
                    .Register(r)
                    .Add({});
  orders_ = &prometheus::BuildGauge()
                 .Name("forklane_allocation_orders")
                 .Help("Orders known to the allocator, by state.")
                 .Register(r);
  assignments_ = &prometheus::BuildCounter()
                      .Name("forklane_allocation_assignments_total")
                      .Help("Orders assigned to a forklift by AssignOrders.")
                      .Register(r)
                      .Add({});
  completed_ = &prometheus::BuildCounter()
                    .Name("forklane_allocation_orders_completed_total")
                    .Help("Orders that reached the done state.")
                    .Register(r)
                    .Add({});
  reassignments_ = &prometheus::BuildCounter()
                        .Name("forklane_allocation_reassignments_total")
                        .Help("Orders queued again because their forklift was released (taken out of service).")
                        .Register(r)
                        .Add({});
  for (size_t i = 0; i < std::size(kAllStates); ++i) {
    state_gauges_[i] = &orders_->Add({{"state", StateLabel(kAllStates[i])}});
  }
}

absl::StatusOr<std::unique_ptr<AllocationService>> AllocationService::Create(const map::WarehouseMap& map,
                                                                            const map::MotionModel& motion,
                                                                            OrderStore& store,
                                                                            Metrics& metrics) {
  std::unique_ptr<AllocationService> service(new AllocationService(map, motion, store, metrics));
  FL_RETURN_IF_ERROR(service->Restore());
  return service;
}

absl::Status AllocationService::Restore() {
  FL_ASSIGN_OR_RETURN(std::vector<StoredOrder> stored, store_.Load());
  absl::MutexLock lock(&mu_);
  for (const StoredOrder& s : stored) {
    const std::string where = absl::StrCat(store_.path(), ": order '", s.order.id, "'");
    absl::StatusOr<std::string> id = book_.Submit(s.order);
    if (!id.ok() || *id != s.order.id) {
      return absl::DataLossError(absl::StrCat(where, ": cannot be restored: ",
                                              id.ok() ? "duplicate content" : id.status().message()));
    }
    for (size_t i = 1; i < s.events.size(); ++i) {
      const StoredEvent& e = s.events[i];
      const absl::Status moved = book_.Transition(
          s.order.id, e.state, e.time, e.state == OrderState::kAssigned ? e.forklift : std::nullopt);
      if (!moved.ok()) return absl::DataLossError(absl::StrCat(where, ": event ", i, ": ", moved.message()));
    }
    const OrderRecord r = *book_.Get(s.order.id);
    if (r.state != s.state || r.forklift != s.forklift) {
      return absl::DataLossError(absl::StrCat(where, ": stored state ", OrderStateName(s.state),
                                              " disagrees with its events (", OrderStateName(r.state), ")"));
    }
  }
  // After the highest id given out: a submission whose commit failed used
  // its number up, so the count of stored orders may be lower.
  next_number_ = static_cast<int>(stored.size()) + 1;
  for (const StoredOrder& s : stored) {
    int n = 0;
    absl::string_view digits = s.order.id;
    if (absl::ConsumePrefix(&digits, "o-") && absl::SimpleAtoi(digits, &n)) next_number_ = std::max(next_number_, n + 1);
  }
  UpdateGauges();
  return absl::OkStatus();
}

int AllocationService::WarmStationTables(const std::function<bool()>& stop) const {
  return planner_.WarmStations(stop, /*with_turns=*/false);
}

double AllocationService::Travel(map::NodeIndex from, map::NodeIndex to) const {
  const uint32_t t = (*planner_.TimeToGoal(to))[from];
  return t == ::forklane::routing::SippPlanner::kUnreachableTime ? -1.0 : TicksToSeconds(t);
}

AllocationService::TravelTable AllocationService::FetchTravel(const std::vector<map::NodeIndex>& from,
                                                             const std::vector<map::NodeIndex>& to) const {
  TravelTable table;
  if (routing_ == nullptr || from.empty() || to.empty()) return table;
  // The reply (8 bytes a time) must fit in gRPC's 4 MB messages: a larger
  // matrix (1,000 idle forklifts by the orders queued) is made here, as
  // routing would make it, without a call that cannot succeed.
  constexpr size_t kMostTimesAsked = 400'000;
  if (from.size() * to.size() > kMostTimesAsked) return table;
  ::forklane::routing::v1::TravelTimesRequest request;
  for (map::NodeIndex n : from) request.add_from(map_.node(n).id);
  for (map::NodeIndex n : to) request.add_to(map_.node(n).id);
  ::forklane::routing::v1::TravelTimesResponse response;
  const grpc::Status s = routing_->TravelTimes(DeadlineContext(absl::Seconds(5)).get(), request, &response);
  if (!s.ok() || response.seconds_size() != static_cast<int>(from.size() * to.size())) {
    spdlog::warn("routing TravelTimes failed, using in-process travel times: code={} message=\"{}\"",
                 static_cast<int>(s.error_code()), s.error_message());
    return table;
  }
  for (size_t i = 0; i < from.size(); ++i) {
    for (size_t j = 0; j < to.size(); ++j) table[{from[i], to[j]}] = response.seconds(static_cast<int>(i * to.size() + j));
  }
  return table;
}

::forklane::allocation::TravelTimeFn AllocationService::TravelFn(const TravelTable& table) const {
  return [this, &table](map::NodeIndex a, map::NodeIndex b) {
    const auto it = table.find({a, b});
    return it != table.end() ? it->second : Travel(a, b);
  };
}

AllocationService::TravelTable AllocationService::FetchFor(const std::vector<Order>& orders,
                                                           const std::vector<map::NodeIndex>& starts) const {
  // Every leg sizing and assignment can ask for: a start or the end of one
  // order to a pickup, and a pickup to its dropoff and back (more pallets).
  absl::flat_hash_set<map::NodeIndex> from(starts.begin(), starts.end());
  absl::flat_hash_set<map::NodeIndex> to;
  for (const Order& o : orders) {
    const map::Station* pickup = map_.FindStation(o.pickup_station);
    const map::Station* dropoff = map_.FindStation(o.dropoff_station);
    if (pickup == nullptr || dropoff == nullptr) continue;
    from.insert(pickup->node);
    from.insert(dropoff->node);
    to.insert(pickup->node);
    to.insert(dropoff->node);
  }
  return FetchTravel({from.begin(), from.end()}, {to.begin(), to.end()});
}

std::vector<Order> AllocationService::QueuedOrders() const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<Order> queued;
  for (size_t pos : book_.InState(OrderState::kQueued)) queued.push_back(book_.records()[pos].order);
  return queued;
}

absl::Status AllocationService::ApplyMoves(const std::vector<Move>& moves, Ticks time) {
  if (moves.empty()) return absl::OkStatus();
  std::vector<StateChange> changes;
  absl::flat_hash_set<std::string> seen;
  int done = 0;
  for (const Move& m : moves) {
    if (!seen.insert(m.order_id).second) {
      return absl::InternalError(absl::StrCat("order '", m.order_id, "' moved twice in one change"));
    }
    FL_RETURN_IF_ERROR(book_.CheckMove(m.order_id, m.to, time, m.forklift));
    const OrderRecord& r = *book_.Find(m.order_id);
    std::optional<std::string> holder = r.forklift;  // kept once final
    if (m.to == OrderState::kAssigned) holder = m.forklift;
    if (m.to == OrderState::kQueued) holder.reset();
    changes.push_back({m.order_id, {m.to, time, std::move(holder)}});
    done += m.to == OrderState::kDone ? 1 : 0;
  }
  FL_RETURN_IF_ERROR(store_.Apply(changes));
  for (const Move& m : moves) {
    // Checked above, under the same lock: cannot fail.
    if (absl::Status s = book_.Transition(m.order_id, m.to, time, m.forklift); !s.ok()) {
      spdlog::critical("order book and store disagree: {}", std::string(s.message()));
      std::abort();
    }
  }
  completed_->Increment(done);
  UpdateGauges();
  for (const Move& m : moves) Publish(m.order_id);
  return absl::OkStatus();
}

void AllocationService::DrainPending() {
  while (!pending_.empty() && pending_.begin()->second.ticket->done()) {
    PendingSubmit p = std::move(pending_.begin()->second);
    pending_.erase(pending_.begin());
    pending_requests_.erase(p.order.request_id);
    if (!p.ticket->Wait().ok()) continue;  // not stored: the submitter reports the error
    if (absl::StatusOr<std::string> id = book_.Submit(p.order); !id.ok() || *id != p.order.id) {
      spdlog::critical("order book and store disagree on order {}", p.order.id);
      std::abort();
    }
    submitted_->Increment();
    Publish(p.order.id);
  }
  UpdateGauges();
}

std::optional<std::string> AllocationService::UnfinishedOrderOf(const std::string& forklift) const {
  const absl::btree_set<size_t>* held = book_.HeldBy(forklift);
  if (held == nullptr) return std::nullopt;
  return book_.records()[*held->begin()].order.id;
}

void AllocationService::Publish(const std::string& order_id) {
  allocation_v1::OrderUpdate update;
  OrderToProto(*book_.Find(order_id), update.mutable_order());
  updates_.Append([&update](int64_t seq) {
    update.set_seq(seq);
    return std::move(update);
  });
}

void AllocationService::Stop() { updates_.Stop(); }

void AllocationService::UpdateGauges() {
  for (size_t i = 0; i < std::size(kAllStates); ++i) state_gauges_[i]->Set(book_.Count(kAllStates[i]));
}

grpc::Status AllocationService::SubmitOrder(Ctx*, const allocation_v1::SubmitOrderRequest* request,
                                            allocation_v1::SubmitOrderResponse* response) {
  RpcScope rpc(metrics_, "SubmitOrder");
  if (request->request_id().empty()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("request_id: required")));
  }
  absl::StatusOr<Ticks> now = TimeFromProto(request->time_s(), "time_s");
  if (!now.ok()) return rpc.Done(ToGrpcStatus(now.status()));
  absl::StatusOr<Order> order = OrderFromFields(
      "", request->request_id(), request->pickup_station(), request->dropoff_station(), request->pallets(),
      request->has_due_time_s() ? std::optional<double>(request->due_time_s()) : std::nullopt, *now, "");
  if (!order.ok()) return rpc.Done(ToGrpcStatus(order.status()));
  OrderStore::TicketPtr ticket;
  {
    absl::MutexLock lock(&mu_);
    order->id = absl::StrCat("o-", next_number_);
    // Checked under the client's request_id, so that the messages name what
    // the client sent rather than an id that was never given out; an order no
    // forklift could ever carry out is refused now, not failed later (in-process
    // travel times: no call to routing under the lock).
    Order named = *order;
    named.id = request->request_id();
    const auto travel = [this](map::NodeIndex a, map::NodeIndex b) { return Travel(a, b); };
    if (absl::StatusOr<::forklane::allocation::ServableOrder> servable =
            ::forklane::allocation::CheckServable(named, map_, travel, times_);
        !servable.ok()) {
      return rpc.Done(ToGrpcStatus(servable.status()));
    }
    if (auto p = pending_requests_.find(order->request_id); p != pending_requests_.end()) {
      // A retry of a submission still being committed: its answer.
      const PendingSubmit& first = pending_.at(p->second);
      OrderBook probe;  // the idempotency rule, applied to the pending order
      (void)probe.Submit(first.order);
      absl::StatusOr<std::string> same = probe.CheckSubmit(*order);
      if (!same.ok()) return rpc.Done(ToGrpcStatus(same.status()));
      order->id = first.order.id;
      ticket = first.ticket;
    } else {
      absl::StatusOr<std::string> id = book_.CheckSubmit(*order);
      if (!id.ok()) return rpc.Done(ToGrpcStatus(id.status()));
      if (*id != order->id) {  // a retry of a committed order
        OrderToProto(*book_.Find(*id), response->mutable_order());
        return rpc.Done(grpc::Status::OK);
      }
      ticket = store_.InsertAsync(*order);  // queued in id order, under the lock
      pending_requests_[order->request_id] = next_number_;
      pending_[next_number_] = {*order, ticket};
      ++next_number_;
    }
  }
  const absl::Status stored = ticket->Wait();  // the group commit, without the lock
  absl::MutexLock lock(&mu_);
  DrainPending();
  if (!stored.ok()) return rpc.Done(ToGrpcStatus(stored));
  const OrderRecord* record = book_.Find(order->id);
  if (record == nullptr) {  // cannot happen: committed in id order, drained above
    return rpc.Done(ToGrpcStatus(absl::InternalError(absl::StrCat("order '", order->id, "' committed but not booked"))));
  }
  OrderToProto(*record, response->mutable_order());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::GetOrder(Ctx*, const allocation_v1::GetOrderRequest* request,
                                         allocation_v1::GetOrderResponse* response) {
  RpcScope rpc(metrics_, "GetOrder");
  if (request->id().empty()) return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("id: required")));
  absl::ReaderMutexLock lock(&mu_);
  const OrderRecord* r = book_.Find(request->id());
  if (r == nullptr) {
    return rpc.Done(ToGrpcStatus(absl::NotFoundError(absl::StrCat("order '", request->id(), "' not found"))));
  }
  OrderToProto(*r, response->mutable_order());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::ListOrders(Ctx*, const allocation_v1::ListOrdersRequest* request,
                                           allocation_v1::ListOrdersResponse* response) {
  RpcScope rpc(metrics_, "ListOrders");
  absl::StatusOr<ListQuery> query = ListQueryFromProto(*request);
  if (!query.ok()) return rpc.Done(ToGrpcStatus(query.status()));
  absl::ReaderMutexLock lock(&mu_);
  if (query->from > book_.size()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("page_token: not a token of this service")));
  }
  const OrderBook::Page page = book_.Scan(query->from, query->page_size, query->state, query->forklift);
  for (const OrderRecord* r : page.records) OrderToProto(*r, response->add_orders());
  if (page.next) response->set_next_page_token(PageToken(*query, *page.next));
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::CountOrders(Ctx*, const allocation_v1::CountOrdersRequest*,
                                            allocation_v1::CountOrdersResponse* response) {
  RpcScope rpc(metrics_, "CountOrders");
  absl::ReaderMutexLock lock(&mu_);
  allocation_v1::OrderCounts* c = response->mutable_counts();
  c->set_total(static_cast<int32_t>(book_.size()));
  c->set_queued(book_.Count(OrderState::kQueued));
  c->set_assigned(book_.Count(OrderState::kAssigned));
  c->set_in_progress(book_.Count(OrderState::kInProgress));
  c->set_done(book_.Count(OrderState::kDone));
  c->set_failed(book_.Count(OrderState::kFailed));
  c->set_cancelled(book_.Count(OrderState::kCancelled));
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::CancelOrder(Ctx*, const allocation_v1::CancelOrderRequest* request,
                                            allocation_v1::CancelOrderResponse* response) {
  RpcScope rpc(metrics_, "CancelOrder");
  if (request->id().empty()) return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("id: required")));
  absl::StatusOr<Ticks> t = TimeFromProto(request->time_s(), "time_s");
  if (!t.ok()) return rpc.Done(ToGrpcStatus(t.status()));
  absl::MutexLock lock(&mu_);
  if (absl::Status s = ApplyMoves({{request->id(), OrderState::kCancelled, std::nullopt}}, *t); !s.ok()) {
    return rpc.Done(ToGrpcStatus(s));
  }
  OrderToProto(*book_.Find(request->id()), response->mutable_order());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::SizeFleet(Ctx*, const allocation_v1::SizeFleetRequest* request,
                                          allocation_v1::SizeFleetResponse* response) {
  RpcScope rpc(metrics_, "SizeFleet");
  absl::StatusOr<Ticks> now = TimeFromProto(request->now_s(), "now_s");
  if (!now.ok()) return rpc.Done(ToGrpcStatus(now.status()));
  std::vector<map::NodeIndex> starts;
  for (int i = 0; i < request->forklift_nodes_size(); ++i) {
    absl::StatusOr<map::NodeIndex> n =
        NodeFromProto(map_, request->forklift_nodes(i), absl::StrCat("forklift_nodes[", i, "]"));
    if (!n.ok()) return rpc.Done(ToGrpcStatus(n.status()));
    starts.push_back(*n);
  }
  std::vector<Order> orders;
  for (int i = 0; i < request->items_size(); ++i) {
    const allocation_v1::OrderItem& item = request->items(i);
    const std::string name = absl::StrCat("items[", i, "]");
    absl::StatusOr<Order> order = OrderFromFields(
        name, name, item.pickup_station(), item.dropoff_station(), item.pallets(),
        item.has_due_time_s() ? std::optional<double>(item.due_time_s()) : std::nullopt, *now,
        absl::StrCat(name, "."));
    if (!order.ok()) return rpc.Done(ToGrpcStatus(order.status()));
    orders.push_back(std::move(*order));  // checked by the core's SizeFleet
  }
  if (orders.empty()) orders = QueuedOrders();
  const TravelTable travel = FetchFor(orders, starts);
  absl::StatusOr<::forklane::allocation::FleetSizing> sizing =
      ::forklane::allocation::SizeFleet(orders, map_, starts, TravelFn(travel), times_, *now);
  if (!sizing.ok()) return rpc.Done(ToGrpcStatus(sizing.status()));
  response->set_forklifts_needed(sizing->forklifts_needed);
  response->set_feasible(sizing->feasible);
  for (const std::string& id : sizing->late_orders) response->add_late_orders(id);
  response->set_makespan_s(sizing->makespan_s);
  response->set_method(sizing->method);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::AssignOrders(Ctx*, const allocation_v1::AssignOrdersRequest* request,
                                             allocation_v1::AssignOrdersResponse* response) {
  RpcScope rpc(metrics_, "AssignOrders");
  absl::StatusOr<Ticks> now = TimeFromProto(request->now_s(), "now_s");
  if (!now.ok()) return rpc.Done(ToGrpcStatus(now.status()));
  std::vector<::forklane::allocation::IdleForklift> forklifts;
  absl::flat_hash_set<std::string> ids;
  for (int i = 0; i < request->forklifts_size(); ++i) {
    const allocation_v1::IdleForklift& f = request->forklifts(i);
    const std::string field = absl::StrCat("forklifts[", i, "]");
    if (f.forklift_id().empty()) {
      return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError(absl::StrCat(field, ".forklift_id: required"))));
    }
    absl::StatusOr<map::NodeIndex> n = NodeFromProto(map_, f.node(), absl::StrCat(field, ".node"));
    if (!n.ok()) return rpc.Done(ToGrpcStatus(n.status()));
    forklifts.push_back({f.forklift_id(), *n});
    ids.insert(f.forklift_id());
  }
  std::vector<map::NodeIndex> starts;
  for (const auto& f : forklifts) starts.push_back(f.node);
  const TravelTable travel = FetchFor(QueuedOrders(), starts);  // before the lock: a call to routing
  absl::MutexLock lock(&mu_);
  for (const auto& f : forklifts) {
    if (std::optional<std::string> held = UnfinishedOrderOf(f.id)) {
      return rpc.Done(ToGrpcStatus(absl::FailedPreconditionError(
          absl::StrCat("forklift '", f.id, "' is not idle: it holds order '", *held, "' (",
                       OrderStateName(book_.Find(*held)->state), ")"))));
    }
  }
  absl::StatusOr<::forklane::allocation::Allocation> allocation = AssignLocked(forklifts, *now, {}, travel);
  if (!allocation.ok()) return rpc.Done(ToGrpcStatus(allocation.status()));
  for (const ::forklane::allocation::Assignment& a : allocation->assignments) {
    allocation_v1::Assignment* out = response->add_assignments();
    out->set_order_id(a.order_id);
    out->set_forklift_id(a.forklift_id);
    out->set_cost_s(a.cost_s);
    for (const ::forklane::allocation::Stop& stop : StopsOf(a.order_id)) {
      allocation_v1::Stop* st = out->add_stops();
      st->set_station(stop.station);
      st->set_kind(StopKindToProto(stop.kind));
    }
  }
  for (const std::string& id : allocation->unassigned_orders) response->add_unassigned_orders(id);
  return rpc.Done(grpc::Status::OK);
}

absl::StatusOr<::forklane::allocation::Allocation> AllocationService::AssignLocked(
    const std::vector<::forklane::allocation::IdleForklift>& forklifts, Ticks now,
    const absl::flat_hash_set<std::string>& held_back, const TravelTable& travel) {
  // The queued orders that existed at the round's time: one submitted while
  // the round was on its way (stamped after `now`) waits for the next round.
  std::vector<Order> queued;
  for (size_t pos : book_.InState(OrderState::kQueued)) {
    const OrderRecord& r = book_.records()[pos];
    if (r.history.back().time <= now && !held_back.contains(r.order.id)) queued.push_back(r.order);
  }
  ::forklane::allocation::AllocationParams params;
  params.service = times_;
  params.now = now;
  FL_ASSIGN_OR_RETURN(::forklane::allocation::Allocation allocation,
                      ::forklane::allocation::Allocate(queued, forklifts, map_, TravelFn(travel), params));
  // An assignment the lifecycle refuses leaves that order queued, alone.
  std::vector<Move> moves;
  std::vector<::forklane::allocation::Assignment> kept;
  for (::forklane::allocation::Assignment& a : allocation.assignments) {
    if (absl::Status s = book_.CheckMove(a.order_id, OrderState::kAssigned, now, a.forklift_id); !s.ok()) {
      spdlog::warn("order left queued this round order={} forklift={}: {}", a.order_id, a.forklift_id,
                   std::string(s.message()));
      allocation.unassigned_orders.push_back(a.order_id);
      continue;
    }
    moves.push_back({a.order_id, OrderState::kAssigned, a.forklift_id});
    kept.push_back(std::move(a));
  }
  allocation.assignments = std::move(kept);
  FL_RETURN_IF_ERROR(ApplyMoves(moves, now));
  assignments_->Increment(static_cast<double>(moves.size()));
  return allocation;
}

std::vector<::forklane::allocation::Stop> AllocationService::StopsOf(const std::string& order_id) const {
  // The order's own stops, without a depot (the API's Assignment.stops): a
  // caller of AssignOrders names no home node. The dispatcher's missions add
  // the home depot (MissionStops, core/allocation/depot.h).
  return ::forklane::allocation::SplitIntoStops(book_.Find(order_id)->order, "", false);
}

absl::StatusOr<std::vector<DispatchItem>> AllocationService::AssignIdle(
    const std::vector<::forklane::allocation::IdleForklift>& forklifts, Ticks now,
    const absl::flat_hash_set<std::string>& held_back) {
  std::vector<map::NodeIndex> starts;
  for (const auto& f : forklifts) starts.push_back(f.node);
  const TravelTable travel = FetchFor(QueuedOrders(), starts);  // before the lock: a call to routing
  absl::MutexLock lock(&mu_);
  std::vector<::forklane::allocation::IdleForklift> free;
  for (const auto& f : forklifts) {
    if (!UnfinishedOrderOf(f.id)) free.push_back(f);
  }
  std::vector<DispatchItem> items;
  if (free.empty()) return items;
  FL_ASSIGN_OR_RETURN(::forklane::allocation::Allocation allocation, AssignLocked(free, now, held_back, travel));
  for (const ::forklane::allocation::Assignment& a : allocation.assignments) {
    items.push_back({a.forklift_id, book_.Find(a.order_id)->order});
  }
  return items;
}

absl::Status AllocationService::MoveOrder(const std::string& order_id, OrderState to, Ticks time) {
  absl::MutexLock lock(&mu_);
  return ApplyMoves({{order_id, to, std::nullopt}}, time);
}

std::optional<std::string> AllocationService::InProgressOrderOf(const std::string& forklift) const {
  absl::ReaderMutexLock lock(&mu_);
  if (const absl::btree_set<size_t>* held = book_.HeldBy(forklift)) {
    for (size_t pos : *held) {
      if (book_.records()[pos].state == OrderState::kInProgress) return book_.records()[pos].order.id;
    }
  }
  return std::nullopt;
}

grpc::Status AllocationService::ReportOrderState(Ctx*, const allocation_v1::ReportOrderStateRequest* request,
                                                 allocation_v1::ReportOrderStateResponse* response) {
  RpcScope rpc(metrics_, "ReportOrderState");
  if (request->order_id().empty()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("order_id: required")));
  }
  if (request->forklift_id().empty()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("forklift_id: required")));
  }
  absl::StatusOr<OrderState> to = StateFromProto(request->state());
  if (!to.ok()) return rpc.Done(ToGrpcStatus(to.status()));
  if (*to == OrderState::kAssigned || *to == OrderState::kCancelled) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError(
        absl::StrCat("state: ", OrderStateName(*to), " cannot be reported (use AssignOrders / CancelOrder)"))));
  }
  absl::StatusOr<Ticks> t = TimeFromProto(request->time_s(), "time_s");
  if (!t.ok()) return rpc.Done(ToGrpcStatus(t.status()));
  absl::MutexLock lock(&mu_);
  const OrderRecord* r = book_.Find(request->order_id());
  if (r == nullptr) {
    return rpc.Done(ToGrpcStatus(absl::NotFoundError(absl::StrCat("order '", request->order_id(), "' not found"))));
  }
  if (r->forklift != request->forklift_id()) {
    return rpc.Done(ToGrpcStatus(absl::FailedPreconditionError(
        absl::StrCat("order '", request->order_id(), "' (", OrderStateName(r->state), ") is not held by forklift '",
                     request->forklift_id(), "'", r->forklift ? absl::StrCat(" but by '", *r->forklift, "'") : ""))));
  }
  if (absl::Status s = ApplyMoves({{request->order_id(), *to, std::nullopt}}, *t); !s.ok()) {
    return rpc.Done(ToGrpcStatus(s));
  }
  OrderToProto(*book_.Find(request->order_id()), response->mutable_order());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::ReleaseForklift(Ctx*, const allocation_v1::ReleaseForkliftRequest* request,
                                                allocation_v1::ReleaseForkliftResponse* response) {
  RpcScope rpc(metrics_, "ReleaseForklift");
  if (request->forklift_id().empty()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("forklift_id: required")));
  }
  absl::StatusOr<Ticks> t = TimeFromProto(request->time_s(), "time_s");
  if (!t.ok()) return rpc.Done(ToGrpcStatus(t.status()));
  absl::MutexLock lock(&mu_);
  std::vector<Move> moves;
  // A release must not fail on a caller's clock a little behind ours (the
  // order went in progress "later"): it then counts at its orders' last event.
  Ticks at = *t;
  if (const absl::btree_set<size_t>* held = book_.HeldBy(request->forklift_id())) {
    for (size_t pos : *held) {
      const OrderRecord& r = book_.records()[pos];
      moves.push_back({r.order.id, OrderState::kQueued, std::nullopt});
      at = std::max(at, r.history.back().time);
    }
  }
  if (absl::Status s = ApplyMoves(moves, at); !s.ok()) return rpc.Done(ToGrpcStatus(s));
  reassignments_->Increment(static_cast<double>(moves.size()));
  for (const Move& m : moves) response->add_requeued_orders(m.order_id);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status AllocationService::WatchOrders(Ctx* context, const allocation_v1::WatchOrdersRequest* request,
                                            grpc::ServerWriter<allocation_v1::OrderUpdate>* writer) {
  RpcScope rpc(metrics_, "WatchOrders");
  if (request->after_seq() < 0) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("after_seq: must be >= 0")));
  }
  int64_t seen = updates_.ResumePoint(request->after_seq());
  writer->SendInitialMetadata();  // the contract: from here on, every change is streamed
  while (!context->IsCancelled()) {
    EventLog<allocation_v1::OrderUpdate>::Batch batch = updates_.Wait(seen, absl::Milliseconds(200));
    if (batch.stopped) break;
    seen = batch.last_seq;
    for (const allocation_v1::OrderUpdate& u : batch.events) {
      if (!writer->Write(u)) return rpc.Done(grpc::Status::OK);
    }
  }
  return rpc.Done(grpc::Status::OK);
}

}  // namespace forklane::services::allocation
