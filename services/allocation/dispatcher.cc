#include "services/allocation/dispatcher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/blocking_counter.h"
#include "core/allocation/depot.h"
#include "core/common/time.h"
#include "services/common/client.h"
#include "spdlog/spdlog.h"

namespace forklane::services::allocation {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;
namespace routing_v1 = ::forklane::routing::v1;
using ::forklane::allocation::DepotToReturnTo;
using ::forklane::allocation::MissionStops;
using ::forklane::allocation::OrderState;

bool OnStation(const map::WarehouseMap& map, map::NodeIndex node) {
  return std::any_of(map.stations().begin(), map.stations().end(),
                     [node](const map::Station& s) { return s.node == node; });
}

}  // namespace

Dispatcher::Dispatcher(const map::WarehouseMap& map, const fleet::Clock& clock, AllocationService& service,
                       std::shared_ptr<routing_v1::Routing::StubInterface> routing,
                       std::shared_ptr<fleet_v1::FleetMonitor::StubInterface> fleet, Metrics& metrics,
                       DispatcherConfig config)
    : map_(map),
      clock_(clock),
      service_(service),
      routing_(std::move(routing)),
      fleet_(std::move(fleet)),
      config_(config) {
  for (const map::Station& s : map_.stations()) {
    if (s.kind == map::StationKind::kCharger) chargers_.push_back(&s);
  }
  dispatches_ = &prometheus::BuildCounter()
                     .Name("forklane_allocation_dispatches_total")
                     .Help("Missions of assigned orders handed to routing and the fleet monitor, by outcome.")
                     .Register(metrics.registry());
  for (const char* outcome : {"dispatched", "no_route", "late", "failed"}) dispatches_->Add({{"outcome", outcome}});
  lead_seconds_ = &prometheus::BuildGauge()
                       .Name("forklane_allocation_dispatch_lead_seconds")
                       .Help("How far ahead of now (warehouse seconds) missions are planned to start: at least "
                             "--dispatch_lead, more when planning and sending take longer.")
                       .Register(metrics.registry())
                       .Add({});
  lead_seconds_->Set(config_.lead_s);
  depot_returns_ = &prometheus::BuildCounter()
                        .Name("forklane_allocation_depot_returns_total")
                        .Help("Idle forklifts sent back to their depot.")
                        .Register(metrics.registry())
                        .Add({});
  charger_trips_ = &prometheus::BuildCounter()
                        .Name("forklane_allocation_charger_trips_total")
                        .Help("Idle forklifts with a low battery sent to a charger.")
                        .Register(metrics.registry())
                        .Add({});
  round_seconds_ = &prometheus::BuildHistogram()
                        .Name("forklane_allocation_round_duration_seconds")
                        .Help("Dispatch rounds, from the fleet's listing to the last trip sent (wall time).")
                        .Register(metrics.registry())
                        .Add({}, prometheus::Histogram::BucketBoundaries{0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                                          0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30});
  if (config_.parallel > 1) pool_ = std::make_unique<WorkerPool>(config_.parallel);
}

Dispatcher::~Dispatcher() = default;

void Dispatcher::RunAtOnce(std::vector<absl::AnyInvocable<void() &&>> trips) {
  if (pool_ == nullptr || trips.size() <= 1) {
    for (auto& trip : trips) std::move(trip)();
    return;
  }
  absl::BlockingCounter done(static_cast<int>(trips.size()));
  for (auto& trip : trips) {
    pool_->Post([&done, trip = std::move(trip)]() mutable {
      std::move(trip)();
      done.DecrementCount();
    });
  }
  done.Wait();
}

std::unique_ptr<grpc::ClientContext> Dispatcher::Call() const { return DeadlineContext(config_.rpc_timeout); }

bool Dispatcher::HeldBack(const std::string& key) const {
  absl::MutexLock lock(&backoff_mu_);
  const auto it = backoff_.find(key);
  return it != backoff_.end() && it->second.next_try > absl::Now();
}

void Dispatcher::ClearBackOff(const std::string& key) {
  absl::MutexLock lock(&backoff_mu_);
  backoff_.erase(key);
}

void Dispatcher::BackOff(const std::string& key) {
  absl::MutexLock lock(&backoff_mu_);
  Backoff& b = backoff_[key];
  b.wait = b.wait == absl::ZeroDuration() ? config_.interval : std::min(2 * b.wait, config_.max_backoff);
  b.next_try = absl::Now() + b.wait;
}

Ticks Dispatcher::Lead() const {
  absl::MutexLock lock(&lead_mu_);
  const Ticks trip = planning_.Max() + SendGuardLocked();
  return std::max(SecondsToTicks(config_.lead_s), trip + trip / 2);
}

Ticks Dispatcher::SendGuard() const {
  absl::MutexLock lock(&lead_mu_);
  return SendGuardLocked();
}

Ticks Dispatcher::SendGuardLocked() const {
  // At least half the least lead: the first trips have no sending measured.
  return std::max(SecondsToTicks(config_.lead_s) / 2, sending_.Max());
}

void Dispatcher::Took(Ticks planning, std::optional<Ticks> sending) {
  {
    absl::MutexLock lock(&lead_mu_);
    planning_.Add(planning);
    if (sending) sending_.Add(*sending);
  }
  lead_seconds_->Set(TicksToSeconds(Lead()));
}

bool Dispatcher::AtCharger(map::NodeIndex node) const {
  return std::any_of(chargers_.begin(), chargers_.end(), [node](const map::Station* s) { return s->node == node; });
}

absl::flat_hash_set<map::NodeIndex> Dispatcher::TakenChargers(const fleet_v1::ListForkliftsResponse& fleet) const {
  absl::flat_hash_set<map::NodeIndex> taken;
  auto take = [&](const std::string& id) {
    const std::optional<map::NodeIndex> node = map_.FindNode(id);
    if (node && AtCharger(*node)) taken.insert(*node);
  };
  for (const fleet_v1::ForkliftStatus& f : fleet.forklifts()) {
    if (f.state() == fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE) continue;  // routing holds nothing for it
    take(f.last_node());
    if (f.state() != fleet_v1::FORKLIFT_STATE_IDLE) take(f.destination_node());
  }
  return taken;
}

void Dispatcher::Run() {
  while (!stopping_) {
    if (absl::Status s = Round(); !s.ok()) spdlog::debug("dispatch round skipped: {}", std::string(s.message()));
    std::this_thread::sleep_for(absl::ToChronoNanoseconds(config_.interval));
  }
}

absl::Status Dispatcher::Round() {
  const auto began = std::chrono::steady_clock::now();
  // Without the routes: a busy fleet's full listing outgrows gRPC's 4 MB
  // messages, and then no round would ever run.
  fleet_v1::ListForkliftsRequest list;
  list.set_view(fleet_v1::FORKLIFT_STATUS_VIEW_BASIC);
  fleet_v1::ListForkliftsResponse fleet;
  if (grpc::Status s = fleet_->ListForklifts(Call().get(), list, &fleet); !s.ok()) {
    if (!listing_failed_) {  // once until it works again: the monitor may be down a while
      spdlog::warn("dispatch rounds stopped: the fleet monitor's listing failed code={} message=\"{}\"",
                   static_cast<int>(s.error_code()), s.error_message());
    }
    listing_failed_ = true;
    return absl::UnavailableError(absl::StrCat("fleet monitor: ", s.error_message()));
  }
  if (listing_failed_) spdlog::info("dispatch rounds resumed: the fleet monitor lists the fleet again");
  listing_failed_ = false;
  struct Timed {
    const std::chrono::steady_clock::time_point began;
    prometheus::Histogram* seconds;
    ~Timed() { seconds->Observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count()); }
  } timed{began, round_seconds_};
  Reconcile(fleet);
  std::vector<Candidate> idle;
  std::vector<Candidate> low;  // battery below charge_below, not at a charger
  for (const fleet_v1::ForkliftStatus& f : fleet.forklifts()) {
    if (f.state() != fleet_v1::FORKLIFT_STATE_IDLE || f.last_node().empty()) continue;
    const std::optional<map::NodeIndex> node = map_.FindNode(f.last_node());
    if (!node) continue;
    if (AtCharger(*node) && f.battery() < config_.charged_above) continue;  // charging: it stays
    const map::NodeIndex home = map_.FindNode(f.home_node()).value_or(map::kNoNode);
    (f.battery() < config_.charge_below ? low : idle).push_back({f.forklift_id(), *node, home});
  }
  // Charger trips go first, so that a forklift leaves the station it parked
  // at before the missions are planned; one with no charger free waits at
  // home. The chargers are handed out here, the trips run at once.
  absl::flat_hash_set<map::NodeIndex> taken = TakenChargers(fleet);
  std::vector<absl::AnyInvocable<void() &&>> trips;
  for (const Candidate& c : low) {
    const map::Station* charger = NearestFreeCharger(c, taken);
    if (charger == nullptr) {
      trips.push_back([this, &c] { SendHome(c); });
      continue;
    }
    taken.insert(charger->node);
    trips.push_back([this, &c, charger] { SendToCharger(c, *charger); });
  }
  RunAtOnce(std::move(trips));
  if (idle.empty()) return absl::OkStatus();

  const absl::Time wall = absl::Now();
  absl::flat_hash_set<std::string> held_back;
  {
    absl::MutexLock lock(&backoff_mu_);
    for (const auto& [key, b] : backoff_) {
      // Order ids (and "home:" and "charge:" keys, never an order id).
      if (b.next_try > wall) held_back.insert(key);
    }
  }
  std::vector<::forklane::allocation::IdleForklift> forklifts;
  for (const Candidate& c : idle) forklifts.push_back({c.id, c.node});
  absl::StatusOr<std::vector<DispatchItem>> items = service_.AssignIdle(forklifts, clock_.Now(), held_back);
  if (!items.ok()) {
    spdlog::warn("assignment round failed: {}", std::string(items.status().message()));
    return absl::OkStatus();
  }
  absl::flat_hash_map<std::string, const Candidate*> by_id;
  for (const Candidate& c : idle) by_id[c.id] = &c;
  absl::flat_hash_set<std::string> assigned;
  for (const DispatchItem& item : *items) assigned.insert(item.forklift_id);
  // First the depot returns and the missions of forklifts parked on a
  // station, which leave it, so that the missions planned after theirs may
  // use that station; then the others.
  std::vector<absl::AnyInvocable<void() &&>> leaving, others;
  for (const Candidate& c : idle) {
    if (!assigned.contains(c.id)) leaving.push_back([this, &c] { SendHome(c); });
  }
  for (const DispatchItem& item : *items) {
    const Candidate& c = *by_id[item.forklift_id];
    (OnStation(map_, c.node) ? leaving : others).push_back([this, &item, &c] {
      if (Dispatch(item, c)) {
        ClearBackOff(item.order.id);
      } else {
        BackOff(item.order.id);
      }
    });
  }
  RunAtOnce(std::move(leaving));
  RunAtOnce(std::move(others));
  return absl::OkStatus();
}

std::vector<std::string> Dispatcher::Reconcile(const fleet_v1::ListForkliftsResponse& fleet) {
  std::vector<std::string> finished;
  for (const fleet_v1::ForkliftStatus& f : fleet.forklifts()) {
    if (f.state() != fleet_v1::FORKLIFT_STATE_IDLE || f.last_done_order_id().empty()) continue;
    const std::optional<std::string> held = service_.InProgressOrderOf(f.forklift_id());
    if (!held || *held != f.last_done_order_id()) continue;
    if (absl::Status s = service_.MoveOrder(*held, OrderState::kDone, clock_.Now()); !s.ok()) {
      spdlog::warn("order {} could not be caught up as done: {}", *held, std::string(s.message()));
      continue;
    }
    spdlog::warn("order done caught up order={} forklift={} (the monitor's report was lost)", *held,
                 f.forklift_id());
    finished.push_back(*held);
  }
  return finished;
}

std::string Dispatcher::PlanAndSend(const std::string& forklift, map::NodeIndex stands,
                                    const std::vector<std::string>& stations, const std::string& order_id) {
  const Ticks asked = clock_.Now();
  routing_v1::PlanMissionRequest plan;
  plan.set_forklift_id(forklift);
  for (const std::string& station : stations) plan.add_stops()->set_station(station);
  plan.set_start_time_s(TicksToSeconds(asked + Lead()));
  plan.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  routing_v1::PlanMissionResponse planned;
  if (grpc::Status s = routing_->PlanMission(Call().get(), plan, &planned); !s.ok()) {
    spdlog::warn("routing PlanMission failed forklift={} order={} code={} message=\"{}\"", forklift, order_id,
                 static_cast<int>(s.error_code()), s.error_message());
    return "failed";
  }
  if (planned.outcome() != routing_v1::PLAN_OUTCOME_FEASIBLE) {
    spdlog::info("no route now forklift={} order={} outcome={} reason=\"{}\"", forklift, order_id,
                 routing_v1::PlanOutcome_Name(planned.outcome()), planned.reason());
    return "no_route";
  }
  if (planned.route().waypoints().empty()) {
    spdlog::warn("routing planned no waypoints forklift={} order={}", forklift, order_id);
    return "failed";
  }
  const Ticks planned_at = clock_.Now();
  const ::forklane::common::v1::Waypoint& first = planned.route().waypoints(0);
  if (planned.route().waypoints_size() > 1 && planned_at + SendGuard() >= SecondsToTicks(first.depart_s())) {
    // Sent now, it would reach the forklift after it should have left.
    if (TakeBack(forklift, map_.node(stands).id)) {
      Took(planned_at - asked, std::nullopt);
      spdlog::info("planned too late to send forklift={} order={} departs_s={:.3f} now_s={:.3f} lead_s={:.3f}",
                   forklift, order_id, first.depart_s(), TicksToSeconds(planned_at), TicksToSeconds(Lead()));
      return "late";
    }
    spdlog::warn("route sent late forklift={} order={} departs_s={:.3f} now_s={:.3f}: routing could not take it back",
                 forklift, order_id, first.depart_s(), TicksToSeconds(planned_at));
  }
  if (!order_id.empty()) {
    if (absl::Status s = service_.MoveOrder(order_id, OrderState::kInProgress, clock_.Now()); !s.ok()) {
      spdlog::warn("order {} cannot start: {}", order_id, std::string(s.message()));
    }
  }
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = planned.route();
  dispatch.set_order_id(order_id);
  fleet_v1::DispatchResponse sent;
  const grpc::Status s = fleet_->Dispatch(Call().get(), dispatch, &sent);
  Took(planned_at - asked, clock_.Now() - planned_at);
  if (!s.ok()) {
    spdlog::warn("dispatch failed forklift={} order={} code={} message=\"{}\"", forklift, order_id,
                 static_cast<int>(s.error_code()), s.error_message());
    // Routing holds a mission that nobody drives: the forklift parks again
    // where it stands (as the fleet monitor knows it: routing may have
    // planned it from elsewhere, which the monitor refuses), so that its
    // windows do not block the others.
    (void)TakeBack(forklift, map_.node(stands).id);
    return "failed";
  }
  return "dispatched";
}

bool Dispatcher::TakeBack(const std::string& forklift, const std::string& node) {
  routing_v1::ReleaseForkliftRequest back;
  back.set_forklift_id(forklift);
  back.set_park_node(node);
  back.set_park_time_s(TicksToSeconds(clock_.Now()));
  routing_v1::ReleaseForkliftResponse parked;
  if (grpc::Status s = routing_->ReleaseForklift(Call().get(), back, &parked); !s.ok()) {
    spdlog::warn("routing could not take back the mission forklift={} node={} code={} message=\"{}\"", forklift,
                 node, static_cast<int>(s.error_code()), s.error_message());
    return false;
  }
  return true;
}

bool Dispatcher::Dispatch(const DispatchItem& item, const Candidate& forklift) {
  // The mission ends at the forklift's home depot (the depot rule,
  // core/allocation/depot.h). The order is done once the unload is.
  std::vector<std::string> stations;
  for (const ::forklane::allocation::Stop& stop : MissionStops(item.order, map_, forklift.home)) {
    stations.push_back(stop.station);
  }
  const std::string outcome = PlanAndSend(item.forklift_id, forklift.node, stations, item.order.id);
  dispatches_->Add({{"outcome", outcome}}).Increment();
  if (outcome == "dispatched") {
    spdlog::info("dispatched order={} forklift={} from={} stops={}", item.order.id, item.forklift_id,
                 map_.node(forklift.node).id, stations.size());
    return true;
  }
  if (absl::Status s = service_.MoveOrder(item.order.id, OrderState::kQueued, clock_.Now()); !s.ok()) {
    spdlog::error("order {} could not be queued again: {}", item.order.id, std::string(s.message()));
  }
  return false;
}

void Dispatcher::SendHome(const Candidate& forklift) {
  // Nowhere when it is home already or has no home depot: it parks where it is.
  const map::Station* station = DepotToReturnTo(map_, forklift.node, forklift.home);
  if (station == nullptr) return;
  const std::string key = absl::StrCat("home:", forklift.id);
  if (HeldBack(key)) return;
  const std::string outcome = PlanAndSend(forklift.id, forklift.node, {station->id}, "");
  if (outcome == "dispatched") {
    ClearBackOff(key);
    depot_returns_->Increment();
    spdlog::info("sent home forklift={} depot={}", forklift.id, station->id);
    return;
  }
  BackOff(key);
}

const map::Station* Dispatcher::NearestFreeCharger(const Candidate& forklift,
                                                   const absl::flat_hash_set<map::NodeIndex>& taken) const {
  const map::Node& from = map_.node(forklift.node);
  const map::Station* nearest = nullptr;
  double best = std::numeric_limits<double>::infinity();
  for (const map::Station* s : chargers_) {
    if (taken.contains(s->node)) continue;
    const map::Node& to = map_.node(s->node);
    if (const double d = std::hypot(to.x - from.x, to.y - from.y); d < best) {
      best = d;
      nearest = s;
    }
  }
  return nearest;
}

void Dispatcher::SendToCharger(const Candidate& forklift, const map::Station& charger) {
  const std::string key = absl::StrCat("charge:", forklift.id);
  if (HeldBack(key)) return;
  // A single stop with no action: the forklift parks at the charger (and
  // charges there) until the battery asks no more.
  const std::string outcome = PlanAndSend(forklift.id, forklift.node, {charger.id}, "");
  if (outcome == "dispatched") {
    ClearBackOff(key);
    charger_trips_->Increment();
    spdlog::info("sent to charge forklift={} charger={}", forklift.id, charger.id);
    return;
  }
  BackOff(key);
}

}  // namespace forklane::services::allocation
