#include "core/fleet/supervisor.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <utility>
#include <vector>

#include "absl/cleanup/cleanup.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "core/map/dimensions.h"
#include "core/map/geometry.h"

namespace forklane::fleet {
namespace {

// A forklift whose pose is this close to a node stands at it.
constexpr double kAtNodeM = 1.0;
// Forklifts rerouted because another one's new route (or its standing still)
// crosses theirs, and so on: at most this deep on the stack; the crossing
// forklifts of one told to wait at the last level are queued and rerouted in
// rounds by the caller's thread for them (RerouteDeferred) or at the next
// Tick: a chain through the one-way aisles of a large warehouse can be long,
// and each of its forklifts is sound: none is taken out for it (nor is one
// report's handling held up by the whole chain).
constexpr int kMaxRerouteDepth = 3;
// A forklift is on its way along an arc when its pose is within this of the
// arc's segment and farther than kLeftNodeM from the node behind it.
constexpr double kOnArcM = 1.5;
constexpr double kLeftNodeM = 1.0;
// Forklifts within the protective field's reach plus this are told of each
// other's bodies: room for both to move between two reports (8 m: two
// forklifts at 2 m/s for 2 s).
constexpr double kBodyRelaySlackM = 8.0;
// A body moved from the pose last relayed when it is this far from it or
// turned this much, or reports at least this speed.
constexpr double kBodyMovedM = 0.01;
constexpr double kBodyTurnedDeg = 0.5;
constexpr double kBodyMovingMps = 0.01;

bool Moved(const Pose& from, const Pose& to) {
  const double turned = std::abs(std::remainder(to.heading_deg - from.heading_deg, 360.0));
  return std::hypot(to.x - from.x, to.y - from.y) >= kBodyMovedM || turned >= kBodyTurnedDeg;
}

LogLine Log(LogLevel level, std::string text) { return LogLine{level, std::move(text)}; }

// How a reroute went, in words: why, then what routing changed. Shifted
// sub-routes kept their paths and only wait longer; replanned ones were
// searched again (waiting or another way, whichever arrives first).
std::string RerouteNote(const std::string& reason, const ReplanResult& r) {
  // What the new sub-route does about it: routing's search weighed waiting
  // against detours, and the cheaper one won.
  std::string how;
  const bool waits = r.wait_s >= 0.05, detours = r.detour_s >= 0.05;
  if (waits && detours) {
    how = absl::StrFormat("; it waits %.1f s and detours (+%.1f s of driving)", r.wait_s, r.detour_s);
  } else if (waits) {
    how = absl::StrFormat("; it waits %.1f s rather than detour", r.wait_s);
  } else if (detours) {
    how = absl::StrFormat("; it detours (+%.1f s of driving) rather than wait", r.detour_s);
  }
  return absl::StrCat(reason, ": ", r.legs_replanned, " sub-routes replanned, ", r.legs_shifted,
                      " shifted, the mission ends ", absl::StrFormat("%+.1f", r.delay_s), " s from before", how);
}

}  // namespace

double BodyRelayRangeM() { return map::kProtectiveFieldRangeM + kBodyRelaySlackM; }

absl::string_view LogLevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarn: return "warn";
    case LogLevel::kError: return "error";
  }
  return "info";
}

const StepAction* DispatchedRoute::ServedAt(size_t k) const {
  const auto it = std::lower_bound(served.begin(), served.end(), k,
                                   [](const StepAction& a, size_t step) { return a.step < step; });
  return it != served.end() && it->step == k ? &*it : nullptr;
}

int DispatchedRoute::LastUnloadStep() const {
  for (auto it = served.rbegin(); it != served.rend(); ++it) {
    if (it->action == plan::Action::kUnload) return static_cast<int>(it->step);
  }
  return -1;
}

Supervisor::Supervisor(const map::WarehouseMap& map, const Clock& clock, MonitorConfig config, RoutingPort* routing,
                       AllocationPort* allocation, StatsObserver* observer)
    : map_(map),
      clock_(clock),
      config_(config),
      routing_(routing),
      allocation_(allocation),
      observer_(observer),
      monitor_(map, config) {}

void Supervisor::Stop() {
  absl::MutexLock lock(&mu_);
  stopping_ = true;
}

SupervisorStats Supervisor::stats() const {
  absl::ReaderMutexLock lock(&mu_);
  return stats_;
}

void Supervisor::UpdateGauges() {
  stats_.forklifts = monitor_.CountByState();  // once per change: a pass, not a sorted copy of the fleet
  StatsChanged();
}

void Supervisor::UpdateFaultGauges() {
  stats_.faults_active = static_cast<int>(faults_.size());
  stats_.closed_arcs = static_cast<int>(closed_arcs_.size());
  StatsChanged();
}

void Supervisor::Count(int64_t& counter) {
  ++counter;
  StatsChanged();
}

void Supervisor::StatsChanged() {
  if (observer_ != nullptr) observer_->StatsChanged(stats_);
}

ForkliftView Supervisor::ViewOf(const ForkliftSnapshot& s, bool with_route) const {
  ForkliftView view;
  view.id = s.id;
  view.state = s.state;
  view.position = s.position;
  view.last_report = s.last_seen;
  view.lateness_s = s.lateness_s;
  if (const auto r = records_.find(s.id); r != records_.end()) {
    if (r->second.connected && s.state != ForkliftState::kIdle) {
      const DispatchedRoute& route = r->second.route;
      if (!route.empty()) view.destination_node = route.route.steps.back().node;
      if (with_route) view.route = route;
    }
    view.last_node = r->second.last_node;
    view.home_node = r->second.home_node;
    view.order_id = r->second.order_id;
    view.last_done_order_id = r->second.last_done_order_id;
    view.battery = r->second.battery;
  }
  return view;
}

std::optional<ForkliftView> Supervisor::ViewOf(const std::string& id) const {
  const std::optional<ForkliftSnapshot> s = monitor_.SnapshotOf(id);
  if (!s) return std::nullopt;
  return ViewOf(*s);
}

std::vector<ForkliftView> Supervisor::Fleet(bool with_routes) const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<ForkliftView> out;
  for (const ForkliftSnapshot& s : monitor_.Snapshot()) out.push_back(ViewOf(s, with_routes));
  return out;
}

std::vector<Trajectory> Supervisor::Trajectories() const {
  absl::ReaderMutexLock lock(&mu_);
  std::vector<Trajectory> out;
  out.reserve(records_.size());
  for (const auto& [id, r] : records_) {
    out.push_back({id, {r.trajectory.begin(), r.trajectory.end()}, r.out_of_service});
  }
  std::sort(out.begin(), out.end(), [](const Trajectory& a, const Trajectory& b) { return a.forklift < b.forklift; });
  return out;
}

Ticks Supervisor::TrajectoriesKeptSince() const {
  if (config_.trajectory_retention <= 0) return 0;
  return std::max<Ticks>(0, Now() - config_.trajectory_retention);
}

std::vector<Fault> Supervisor::ActiveFaults() const {
  absl::ReaderMutexLock lock(&mu_);
  return faults_.Active();
}

std::vector<std::string> Supervisor::ConnectedBut(absl::string_view except) const {
  std::vector<std::string> ids;
  for (const auto& [id, r] : records_) {
    if (r.connected && id != except) ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

void Supervisor::SendRouteTo(const std::string& id, DispatchedRoute route, Out& out) {
  const auto it = records_.find(id);
  if (it == records_.end() || !it->second.connected) return;
  it->second.route = route;
  const bool drives = !route.route.empty();
  out.push_back(SendRoute{id, std::move(route), ++it->second.directives});
  if (drives) SendBodiesNear(id, it->second, out);
}

void Supervisor::AddEvent(Record& r, const NodeEvent& event) const {
  const bool open = !r.trajectory.empty() && !r.trajectory.back().depart;
  if (!event.departed) {
    if (open && r.trajectory.back().node == event.node) return;  // still there (a new route starts here)
    r.trajectory.push_back({event.node, event.time, std::nullopt});
    // Visits that ended before the retention window go (the open one never).
    if (config_.trajectory_retention > 0) {
      const Ticks keep_from = event.time - config_.trajectory_retention;
      while (r.trajectory.size() > 1 && r.trajectory.front().depart && *r.trajectory.front().depart < keep_from) {
        r.trajectory.pop_front();
      }
    }
    return;
  }
  if (open && r.trajectory.back().node == event.node) r.trajectory.back().depart = event.time;
}

bool Supervisor::OrderFinished(const std::string& id, const Record& r, const ForkliftReport& report) const {
  if (r.order_done_step < 0) return false;  // done with the route
  const std::optional<ForkliftSnapshot> s = monitor_.SnapshotOf(id);
  if (!s || s->next_step < 0) return false;
  const int reached = s->next_step - 1;
  if (reached > r.order_done_step) return true;
  if (reached < r.order_done_step) return false;
  if (!r.connected || static_cast<size_t>(r.order_done_step) >= r.route.route.steps.size()) return false;
  const map::NodeIndex dock = r.route.route.steps[static_cast<size_t>(r.order_done_step)].node;
  for (const NodeEvent& e : report.node_events) {
    if (e.departed && e.node == dock) return true;  // the unload is over: it leaves the dock
  }
  return false;
}

// --- Ports, with what they change here --------------------------------------

void Supervisor::ReportDone(const std::string& id, const std::string& order_id, Out& out) {
  if (allocation_ == nullptr || order_id.empty()) return;
  out.Flush();
  if (allocation_->ReportOrderDone(order_id, id, Now()).ok()) {
    absl::MutexLock lock(&mu_);
    Count(stats_.orders_done);
  }
}

void Supervisor::ReleaseInAllocation(const std::string& id, Out& out) {
  if (allocation_ == nullptr) return;
  out.Flush();
  (void)allocation_->ReleaseForklift(id, Now());
}

void Supervisor::ReleaseInRouting(const std::string& id, Out& out) {
  if (routing_ == nullptr) return;
  out.Flush();
  (void)routing_->ReleaseForklift(id);
}

void Supervisor::SetArcsInRouting(const std::vector<map::ArcIndex>& arcs, bool open, const std::string& fault_id,
                                  Out& out) {
  if (routing_ == nullptr || arcs.empty()) return;
  out.Flush();
  for (map::ArcIndex arc : arcs) (void)routing_->SetArcOpen(arc, open, fault_id);
}

bool Supervisor::Release(const std::string& id, Ticks time, Out& out, map::NodeIndex stays_at) {
  {
    absl::MutexLock lock(&mu_);
    Record& r = records_[id];
    r.out_of_service = true;
    r.order_id.clear();
    if (!r.trajectory.empty() && !r.trajectory.back().depart) r.trajectory.back().depart = time;
  }
  ReleaseInAllocation(id, out);
  if (stays_at != map::kNoNode && routing_ != nullptr) {
    out.Flush();
    const absl::Status parked = routing_->ParkForklift(id, stays_at, time);
    if (parked.ok()) return true;
    out.push_back(Log(LogLevel::kWarn, absl::StrCat("forklift ", id, " not held at node ", map_.node(stays_at).id,
                                                    " in routing: ", parked.message())));
  }
  ReleaseInRouting(id, out);
  return false;
}

// --- Wrecks -----------------------------------------------------------------

void Supervisor::LeaveWreck(const std::string& id, Out& out) {
  Fault wreck;
  std::vector<map::ArcIndex> to_close;
  std::vector<std::string> others;
  {
    absl::MutexLock lock(&mu_);
    const std::optional<ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
    if (!snap || !snap->position) return;
    Fault* kill = faults_.KillOf(id);
    if (kill != nullptr && kill->position) return;  // already there
    if (kill == nullptr) {  // it went silent or could not be moved: nobody injected its end
      Fault f;
      f.kind = FaultKind::kKillForklift;
      f.forklift_id = id;
      faults_.Add(std::move(f), Now());
      Count(stats_.faults_injected[static_cast<size_t>(FaultKind::kKillForklift)]);
      kill = faults_.KillOf(id);
    }
    kill->position = FaultPosition{snap->position->x, snap->position->y};
    kill->radius_m = WreckRadiusM();
    wreck = *kill;
    for (map::ArcIndex arc : ArcsTouchedBy(map_, wreck)) {
      if (closed_arcs_.insert(arc).second) to_close.push_back(arc);
    }
    UpdateFaultGauges();
    others = ConnectedBut(id);
  }
  out.push_back(Log(LogLevel::kWarn, absl::StrFormat("wreck left forklift=%s fault=%s x=%.2f y=%.2f arcs_closed=%d", id,
                                                     wreck.id, wreck.position->x, wreck.position->y,
                                                     to_close.size())));
  // Routing first: a forklift told of the wreck may report it at once, and
  // its replan must avoid it.
  SetArcsInRouting(to_close, /*open=*/false, wreck.id, out);
  {
    // Those whose route ahead drives a closed arc go round the wreck (from
    // the queue, RerouteDeferred), not when they get there.
    absl::MutexLock lock(&mu_);
    for (std::string& other : RoutesAhead(to_close, id)) {
      deferred_reroutes_.push_back({std::move(other), absl::StrCat("its route passes the wreck of ", id)});
    }
  }
  out.push_back(SendFault{std::move(others), std::move(wreck), /*targeted=*/false});
}

std::vector<std::string> Supervisor::RoutesAhead(const std::vector<map::ArcIndex>& arcs,
                                                 absl::string_view except) const {
  std::vector<std::pair<Ticks, std::string>> found;  // when it leaves onto the first of them, who
  if (arcs.empty()) return {};
  const absl::flat_hash_set<map::ArcIndex> wanted(arcs.begin(), arcs.end());
  for (const auto& [id, r] : records_) {
    const std::vector<routing::RouteStep>& steps = r.route.route.steps;
    if (id == except || !r.connected || r.out_of_service || steps.size() < 2) continue;
    const std::optional<ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
    if (!snap || snap->next_step < 1) continue;
    // From the arc it is on (or leaves on next) to its route's end.
    for (size_t k = static_cast<size_t>(snap->next_step) - 1; k + 1 < steps.size(); ++k) {
      const std::optional<map::ArcIndex> arc = map_.FindArc(steps[k].node, steps[k + 1].node);
      if (arc && wanted.contains(*arc)) {
        found.emplace_back(steps[k].depart, id);
        break;
      }
    }
  }
  // The one that gets there first is rerouted first.
  std::sort(found.begin(), found.end());
  std::vector<std::string> ids;
  ids.reserve(found.size());
  for (auto& [when, id] : found) ids.push_back(std::move(id));
  return ids;
}

void Supervisor::TowWreckOf(const std::string& id, absl::string_view why, Out& out) {
  absl::StatusOr<Fault> wreck;
  std::vector<std::string> others;
  {
    absl::MutexLock lock(&mu_);
    const Fault* kill = faults_.KillOf(id);
    if (kill == nullptr) return;
    wreck = faults_.Remove(kill->id);
    if (!wreck.ok()) return;
    UpdateFaultGauges();
    others = ConnectedBut(id);
  }
  out.push_back(Log(LogLevel::kInfo, absl::StrCat("wreck towed forklift=", id, " fault=", wreck->id, " (", why, ")")));
  if (IsWorldFault(*wreck)) ReopenArcsOf(*wreck, out);
  out.push_back(SendFaultCleared{std::move(others), wreck->id});
}

void Supervisor::ReopenArcsOf(const Fault& cleared, Out& out) {
  std::vector<map::ArcIndex> to_open;
  {
    absl::MutexLock lock(&mu_);
    absl::flat_hash_set<map::ArcIndex> still_blocked;
    for (const Fault& f : faults_.World()) {
      for (map::ArcIndex arc : ArcsTouchedBy(map_, f)) still_blocked.insert(arc);
    }
    for (map::ArcIndex arc : ArcsTouchedBy(map_, cleared)) {
      if (!still_blocked.contains(arc) && closed_arcs_.erase(arc) > 0) to_open.push_back(arc);
    }
    UpdateFaultGauges();
  }
  SetArcsInRouting(to_open, /*open=*/true, cleared.id, out);
}

// --- Bodies -----------------------------------------------------------------

void Supervisor::PlaceBody(const std::string& id, Record& r) {
  std::optional<BodyGrid<std::string>::Cell> cell;
  if (r.connected && r.position) cell = bodies_.CellOf(r.position->x, r.position->y);
  if (cell == r.cell) return;
  if (r.cell) bodies_.Remove(*r.cell, id);
  if (cell) bodies_.Insert(*cell, id);
  r.cell = cell;
}

bool Supervisor::WantsBodies(const std::string& id, const Record& r) const {
  if (!r.connected || !r.position) return false;
  const std::optional<ForkliftState> state = monitor_.StateOf(id);
  return state == ForkliftState::kMoving || state == ForkliftState::kRerouting;
}

void Supervisor::SendBodiesNear(const std::string& id, Record& r, Out& out) {
  if (!r.connected || !r.position) return;
  const Position at = *r.position;
  const double range = BodyRelayRangeM();
  bodies_.ForEachNear(at.x, at.y, [&](const std::string& other) {
    if (other == id) return;
    const auto o = records_.find(other);
    if (o == records_.end() || !o->second.relayed || !o->second.position) return;
    Record& sender = o->second;
    if (std::hypot(sender.position->x - at.x, sender.position->y - at.y) > range) return;
    out.push_back(BodySeen{{id}, other, *sender.relayed, sender.relayed_speed, sender.relayed_at});
    sender.relayed_to[id] = r.link;
  });
}

// A report's pose goes to the forklifts on a route within range (found in
// bodies_, 3 x 3 cells around it; WantsBodies). A moving body goes to all of them; one
// standing still at the pose last relayed only to those that do not have it
// yet (they came within range, or connected again, since), and to all once
// every kBodyRefresh.
void Supervisor::RelayBody(const std::string& id, const ForkliftReport& report, Out& out) {
  if (!report.pose || !std::isfinite(report.pose->x) || !std::isfinite(report.pose->y) ||
      !std::isfinite(report.pose->heading_deg)) {
    return;
  }
  const Pose& pose = *report.pose;
  const Ticks time = report.time.value_or(Now());
  const double speed = report.speed_mps && std::isfinite(*report.speed_mps) ? *report.speed_mps : 0.0;
  BodySeen body;
  {
    absl::MutexLock lock(&mu_);
    Record& r = records_[id];
    r.position = Position{pose.x, pose.y};
    PlaceBody(id, r);
    const double range = BodyRelayRangeM();
    const bool all = std::abs(speed) >= kBodyMovingMps || !r.relayed || Moved(*r.relayed, pose) ||
                     time - r.relayed_at >= kBodyRefresh || time < r.relayed_at;
    absl::flat_hash_map<std::string, int64_t> has;
    bodies_.ForEachNear(pose.x, pose.y, [&](const std::string& other) {
      if (other == id) return;
      const auto o = records_.find(other);
      if (o == records_.end() || !WantsBodies(other, o->second)) return;
      const Position& p = *o->second.position;
      if (std::hypot(p.x - pose.x, p.y - pose.y) > range) return;
      const int64_t link = o->second.link;
      if (!all) {
        const auto had = r.relayed_to.find(other);
        if (had == r.relayed_to.end() || had->second != link) body.to.push_back(other);
      } else {
        body.to.push_back(other);
      }
      has.emplace(other, link);
    });
    if (all) {
      r.relayed = pose;
      r.relayed_speed = speed;
      r.relayed_at = time;
    }
    r.relayed_to = std::move(has);
  }
  if (body.to.empty()) return;
  std::sort(body.to.begin(), body.to.end());
  body.forklift = id;
  body.pose = pose;
  body.speed_mps = speed;
  body.time = time;
  out.push_back(std::move(body));
}

// --- Status 1 ---------------------------------------------------------------

Ticks Supervisor::RoutingLead() const {
  absl::MutexLock lock(&lead_mu_);
  const Ticks longest = routing_took_.Max();
  return std::max(config_.min_routing_lead, longest + longest / 2);
}

void Supervisor::RoutingTook(Ticks took) {
  absl::MutexLock lock(&lead_mu_);
  routing_took_.Add(std::max<Ticks>(0, took));
}

absl::StatusOr<ReplanResult> Supervisor::Replan(const std::string& id, const Decision& given, Out& out) {
  ReplanQuery query;
  query.forklift = id;
  query.heading_deg = given.heading_deg;
  query.node = given.replan_from;
  query.next_stop = given.next_stop;
  query.faulty_arc = given.faulty_arc;
  query.time = Now();
  {
    // A forklift well on its way along an arc replans from the node ahead,
    // which it reaches anyway, rather than from the one behind it (turning
    // back on the arc, against its direction if it is one-way) - unless that
    // very arc is the faulty one.
    absl::MutexLock lock(&mu_);
    const std::optional<ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
    const auto r = records_.find(id);
    const bool connected = r != records_.end() && r->second.connected;
    if (snap && snap->position && snap->next_step > 0 && connected &&
        static_cast<size_t>(snap->next_step) < r->second.route.route.steps.size()) {
      const map::Node& behind = map_.node(given.replan_from);
      const map::NodeIndex ahead = r->second.route.route.steps[static_cast<size_t>(snap->next_step)].node;
      const std::optional<map::ArcIndex> arc = map_.FindArc(given.replan_from, ahead);
      const map::Node& front = map_.node(ahead);
      const map::SegmentProjection on = map::ProjectOntoSegment({snap->position->x, snap->position->y},
                                                                {behind.x, behind.y}, {front.x, front.y});
      const bool mid_arc =
          on.distance < kOnArcM && std::hypot(snap->position->x - behind.x, snap->position->y - behind.y) > kLeftNodeM;
      if (mid_arc && arc && given.faulty_arc != arc) {
        query.heading_deg = map::HeadingDeg(behind, front);
        // Routing holds the arc it is on until it gets to the node ahead.
        query.arriving_on = {given.replan_from, ahead};
        query.remaining_m = (1.0 - on.t_clamped) * std::hypot(front.x - behind.x, front.y - behind.y);
        query.node = ahead;
      }
    }
    if (r != records_.end()) {
      // Standing at the node it replans from, it turns from where it faces
      // (perhaps half-way through a turn), not from the arc it came in on:
      // a plan that underestimates its turn makes it late again at once.
      const map::Node& from = map_.node(query.node);
      if (!query.arriving_on && r->second.heading_deg && snap && snap->position &&
          std::hypot(snap->position->x - from.x, snap->position->y - from.y) <= kAtNodeM) {
        query.heading_deg = *r->second.heading_deg;
      }
      if (r->second.stalled_until_s > TicksToSeconds(query.time)) {
        query.ready = SecondsToTicks(r->second.stalled_until_s);
      }
    }
    // It leaves on its new route no sooner than the route can reach it.
    if (const Ticks lead = RoutingLead(); lead > 0 && query.ready.value_or(0) < query.time + lead) {
      query.ready = query.time + lead;
    }
    if (given.faulty_arc) {
      closed_arcs_.insert(*given.faulty_arc);  // routing closes it with the replan
      UpdateFaultGauges();
    }
  }
  out.Flush();
  const Ticks asked = Now();
  absl::StatusOr<ReplanResult> result = routing_->Replan(query);
  RoutingTook(Now() - asked);
  if (result.ok()) result->node = query.node;
  return result;
}

Ticks Supervisor::LeaveAfterStuck(const Record* r, const ReplanResult& stuck) const {
  // Not before it is at the node, not while it is stalled, and not before
  // the route can reach it.
  const Ticks stalled = r == nullptr ? 0 : SecondsToTicks(r->stalled_until_s);
  return std::max({Now() + RoutingLead(), stuck.start, stalled});
}

absl::StatusOr<ReplanResult> Supervisor::PlanRest(const std::string& id, const Decision& decision,
                                                  const ReplanResult& stuck, Out& out) {
  MissionQuery rest;
  rest.forklift = id;
  DispatchedRoute old;
  {
    absl::ReaderMutexLock lock(&mu_);
    const auto r = records_.find(id);
    if (r != records_.end() && r->second.connected) old = r->second.route;
    rest.start = LeaveAfterStuck(r == records_.end() ? nullptr : &r->second, stuck);
  }
  const routing::Route& was = old.route;
  for (size_t i = 0; i < was.leg_ends.size(); ++i) {
    const size_t end = was.leg_ends[i];
    if (was.first_stop + static_cast<int>(i) < decision.next_stop || end >= was.steps.size()) continue;
    MissionStop stop;
    if (const StepAction* served = old.ServedAt(end); served != nullptr && !served->station.empty()) {
      stop.station = served->station;
    } else {
      stop.node = was.steps[end].node;
    }
    rest.stops.push_back(std::move(stop));
  }
  out.Flush();
  const Ticks asked = Now();
  absl::StatusOr<MissionResult> planned = routing_->PlanMission(rest);
  RoutingTook(Now() - asked);
  if (!planned.ok()) return planned.status();
  ReplanResult result;
  result.node = stuck.node;  // where it stays when nothing was found
  result.start = rest.start;
  result.outcome = planned->outcome;
  result.reason = planned->reason;
  result.route = std::move(planned->route);
  result.legs_replanned = static_cast<int>(rest.stops.size());
  if (!result.route.empty() && !was.empty()) {
    result.delay_s = TicksToSeconds(result.route.route.steps.back().arrive - was.steps.back().arrive);
  }
  return result;
}

void Supervisor::RerouteCrossing(const std::string& id, const std::vector<std::string>& crossing,
                                 const std::string& reason, int depth, Out& out) {
  if (depth >= kMaxRerouteDepth) {
    absl::MutexLock lock(&mu_);
    for (const std::string& other : crossing) {
      if (other != id) deferred_reroutes_.push_back({other, reason});
    }
    return;
  }
  for (const std::string& other : crossing) {
    if (other == id) continue;
    absl::StatusOr<Decision> d;
    {
      absl::MutexLock lock(&mu_);
      if (rerouting_.contains(other)) {
        // Another thread is rerouting it now (the queue's, say, for another
        // chain): a second replan from what the monitor knew before that one's
        // answer would ask routing for stops it no longer has. Again later.
        deferred_reroutes_.push_back({other, reason});
        continue;
      }
      // One without a mission (waiting where it stands, or done) has nothing
      // to replan: routing keeps it parked.
      const auto r = records_.find(other);
      if (r == records_.end() || r->second.route.route.leg_ends.empty()) continue;
      const std::optional<ForkliftSnapshot> snap = monitor_.SnapshotOf(other);
      if (!snap || snap->next_step < 0 ||
          static_cast<size_t>(snap->next_step) > r->second.route.route.leg_ends.back()) {
        continue;  // every stop reached: it stands at its last one
      }
      d = monitor_.RequestReroute(other, reason);
    }
    if (d.ok()) Act(other, *d, depth, out);
  }
}

void Supervisor::FanOut(const std::string& id, const std::vector<std::string>& through, const std::string& reason,
                        int depth, Out& out) {
  const size_t threads = std::min(through.size(), static_cast<size_t>(std::max(1, config_.fan_out_parallel)));
  if (threads <= 1) {
    RerouteCrossing(id, through, reason, depth, out);
    return;
  }
  // The sink of one call is not made for several threads (the service's
  // keeps the first route it could not write): one batch at a time.
  class OneAtATime final : public CommandSink {
   public:
    explicit OneAtATime(CommandSink& sink) : sink_(sink) {}
    void Execute(const Commands& commands) override {
      absl::MutexLock lock(&mu_);
      sink_.Execute(commands);
    }

   private:
    CommandSink& sink_;
    absl::Mutex mu_;
  };
  out.Flush();
  OneAtATime sink(out.sink());
  std::atomic<size_t> next{0};
  auto work = [&] {
    Out mine(sink);
    for (size_t i = next.fetch_add(1); i < through.size(); i = next.fetch_add(1)) {
      RerouteCrossing(id, {through[i]}, reason, depth, mine);
      mine.Flush();
    }
  };
  std::vector<std::thread> helpers;
  helpers.reserve(threads - 1);
  for (size_t t = 1; t < threads; ++t) helpers.emplace_back(work);
  work();
  for (std::thread& h : helpers) h.join();
}

void Supervisor::Reroute(const std::string& id, const Decision& decision, int depth, FleetEvent& event, Out& out) {
  {
    absl::MutexLock lock(&mu_);
    ++rerouting_[id];
  }
  absl::Cleanup done = [this, &id] {
    absl::MutexLock lock(&mu_);
    if (--rerouting_[id] == 0) rerouting_.erase(id);
  };
  absl::StatusOr<ReplanResult> result = Replan(id, decision, out);
  if (depth == 0 && result.ok() && result->outcome != routing::PlanOutcome::kFeasible && result->route.empty() &&
      !result->crossing_forklifts.empty()) {
    // Stuck behind forklifts whose windows close every way (a dead-end
    // aisle): routing now holds it where it stands, so those forklifts are
    // rerouted around it first, and then it is tried again: routing ended
    // its mission where it stands, so the rest is planned afresh from there.
    RerouteCrossing(id, result->crossing_forklifts, absl::StrCat("its route crosses ", id, ", which is stuck"),
                    depth + 1, out);
    out.push_back(Log(LogLevel::kInfo, absl::StrCat("replan forklift=", id, " after rerouting ",
                                                    result->crossing_forklifts.size(), " crossing forklifts")));
    result = PlanRest(id, decision, *result, out);
  }
  // A route, also one that ends the mission early (a later stop cannot be
  // reached now): routing has reserved it, so the forklift drives it.
  if (result.ok() && (result->outcome == routing::PlanOutcome::kFeasible || !result->route.empty())) {
    const bool cut_short = result->outcome != routing::PlanOutcome::kFeasible;
    bool order_back = false;
    {
      absl::MutexLock lock(&mu_);
      (void)monitor_.AssignRoute(id, result->route.route);
      Record& r = records_[id];
      r.order_done_step = result->route.LastUnloadStep();
      // Cut short before its unload: the order cannot be done on this
      // route, and goes back to the queue.
      order_back = cut_short && r.order_done_step < 0 && !r.order_id.empty();
      if (order_back) r.order_id.clear();
      SendRouteTo(id, result->route, out);
    }
    if (order_back) ReleaseInAllocation(id, out);
    event.note = RerouteNote(decision.reason, *result);
    if (cut_short) {
      absl::StrAppend(&event.note, "; the mission ends early (", result->reason, ")",
                      order_back ? ", its order back in the queue" : "");
    }
    out.push_back(Log(LogLevel::kInfo, absl::StrCat("rerouted forklift=", id, " ", event.note)));
    // It now holds the arc it stands on longer than planned: those planned
    // through that arc meanwhile go round it.
    if (depth == 0) {
      RerouteCrossing(id, result->crossing_forklifts, absl::StrCat("its route uses the arc where ", id, " stands"),
                      depth + 1, out);
    }
    absl::ReaderMutexLock lock(&mu_);
    event.status = ViewOf(id);
    return;
  }
  const std::string why = absl::StrCat("cannot be rerouted (",
                                       result.ok() ? result->reason : std::string(result.status().message()),
                                       "): ", decision.reason);
  // Routing could not move it, but it is sound and routing parks it where it
  // stands: it waits there in service, and its orders go to other forklifts
  // (the dispatcher gives it work again as soon as a way is open). Only
  // without an answer from routing is it status 2: the operator must.
  if (result.ok() && result->node != map::kNoNode) {
    // Away from home, it goes home if it can: standing for good where its
    // goal became unreachable (a lane every mission drives, say) would hem
    // in every forklift planned through there, and those behind them.
    if (GoHome(id, *result, why, event, out)) return;
    WaitInPlace(id, *result, why, depth, event, out);
    return;
  }
  absl::StatusOr<Decision> taken_out;
  {
    absl::MutexLock lock(&mu_);
    taken_out = monitor_.TakeOutOfService(id, why);
    if (taken_out.ok()) records_[id].stuck = true;  // sound, but hemmed in: back once a fault clears
  }
  if (taken_out.ok()) {
    TakeOut(id, *taken_out, event, out);
    return;
  }
  event.alert = absl::StrCat("forklift ", id, " ", why);
  absl::MutexLock lock(&mu_);
  Count(stats_.alerts);
}

bool Supervisor::GoHome(const std::string& id, const ReplanResult& stuck, const std::string& why, FleetEvent& event,
                        Out& out) {
  MissionQuery home;
  home.forklift = id;
  {
    absl::ReaderMutexLock lock(&mu_);
    const auto r = records_.find(id);
    if (r == records_.end() || !r->second.connected || r->second.home_node == map::kNoNode ||
        r->second.home_node == stuck.node) {
      return false;
    }
    home.stops.push_back({"", r->second.home_node});
    home.start = LeaveAfterStuck(&r->second, stuck);
  }
  out.Flush();
  const Ticks asked = Now();
  absl::StatusOr<MissionResult> planned = routing_->PlanMission(home);
  RoutingTook(Now() - asked);
  if (!planned.ok() || planned->outcome != routing::PlanOutcome::kFeasible || planned->route.empty()) return false;
  const std::string home_id = map_.node(home.stops[0].node).id;
  {
    absl::MutexLock lock(&mu_);
    Count(stats_.sent_home);
    Record& r = records_[id];
    r.order_id.clear();
    r.order_done_step = -1;
    (void)monitor_.AssignRoute(id, planned->route.route);
    SendRouteTo(id, std::move(planned->route), out);
  }
  ReleaseInAllocation(id, out);
  event.note = absl::StrCat("goes home to ", home_id, ", its order back in the queue: ", why);
  out.push_back(Log(LogLevel::kInfo, absl::StrCat("forklift goes home forklift=", id, " node=", home_id, " reason=\"",
                                                  why, "\"")));
  absl::ReaderMutexLock lock(&mu_);
  event.status = ViewOf(id);
  return true;
}

void Supervisor::WaitInPlace(const std::string& id, const ReplanResult& stuck, const std::string& why, int depth,
                             FleetEvent& event, Out& out) {
  // Its route is the node where it stands (or that it is driving to): it
  // stops there, and the monitor finds it done and idle once it is.
  DispatchedRoute hold;
  const Ticks from = std::max(stuck.start, Now());
  hold.route.steps.push_back({stuck.node, from, from, -1});
  {
    absl::MutexLock lock(&mu_);
    Count(stats_.waits);
    Record& r = records_[id];
    r.order_id.clear();
    r.order_done_step = -1;
    (void)monitor_.AssignRoute(id, hold.route);
    SendRouteTo(id, std::move(hold), out);
  }
  ReleaseInAllocation(id, out);
  event.note = absl::StrCat("waits at node ", map_.node(stuck.node).id, " in service, its order back in the queue: ",
                            why);
  out.push_back(Log(LogLevel::kInfo, absl::StrCat("forklift waits forklift=", id, " node=", map_.node(stuck.node).id,
                                                  " reason=\"", why, "\"")));
  // Routing holds the node for it only until the first forklift planned
  // through it: those go round it.
  RerouteCrossing(id, stuck.crossing_forklifts, absl::StrCat("its route crosses ", id, ", which waits"), depth + 1,
                  out);
  absl::ReaderMutexLock lock(&mu_);
  event.status = ViewOf(id);
}

// --- Status 2 ---------------------------------------------------------------

void Supervisor::TakeOut(const std::string& id, const Decision& decision, FleetEvent& event, Out& out) {
  out.push_back(Log(LogLevel::kWarn, absl::StrCat("operator alert forklift=", id, " reason=\"", decision.reason, "\"")));
  event.alert = absl::StrCat("forklift ", id, " out of service: ", decision.reason);
  {
    // If it can still hear: it stands where it is, for its reservations
    // are released below.
    absl::MutexLock lock(&mu_);
    Count(stats_.alerts);
    const auto r = records_.find(id);
    if (r != records_.end() && r->second.connected) {
      out.push_back(StopForklift{id, absl::StrCat("out of service: ", decision.reason), ++r->second.directives});
    }
  }
  Release(id, event.time, out);
  LeaveWreck(id, out);
}

void Supervisor::Act(const std::string& id, const Decision& decision, int depth, Out& out) {
  FleetEvent event;
  event.time = Now();
  event.forklift = id;
  switch (decision.status) {
    case TaskStatus::kOk:
      return;
    case TaskStatus::kDone: {
      std::string order_id;
      {
        absl::MutexLock lock(&mu_);
        Record& r = records_[id];
        order_id = std::move(r.order_id);
        r.order_id.clear();
        if (!order_id.empty()) r.last_done_order_id = order_id;
        // Idle now: nothing reads its route any more (ViewOf shows none).
        // Kept, the routes of every forklift that ever drove would grow
        // the monitor with the fleet's warm-up (7 to 12 KB each, heaptrack).
        r.route = DispatchedRoute();
      }
      ReportDone(id, order_id, out);
      absl::ReaderMutexLock lock(&mu_);
      event.status = ViewOf(id);
      break;
    }
    case TaskStatus::kReroute: {
      {
        absl::MutexLock lock(&mu_);
        Count(stats_.reroutes);
      }
      out.push_back(Log(LogLevel::kInfo, absl::StrCat("reroute forklift=", id, " reason=\"", decision.reason, "\"")));
      if (routing_ == nullptr) {
        event.alert = absl::StrCat("forklift ", id, " needs a new route, but no routing service is configured: ",
                                   decision.reason);
        absl::MutexLock lock(&mu_);
        Count(stats_.alerts);
        break;
      }
      // The first report of a blocked arc: every other forklift whose route
      // ahead drives it goes round it now, not when it gets there.
      std::vector<std::string> through;
      if (decision.faulty_arc) {
        absl::MutexLock lock(&mu_);
        if (closed_arcs_.insert(*decision.faulty_arc).second) {
          UpdateFaultGauges();
          through = RoutesAhead({*decision.faulty_arc}, id);
          if (!through.empty()) {
            ++fan_outs_;
            // Its own reroute, from this decision, comes after the fan-out:
            // until then another chain that crosses it queues it, rather
            // than replan it first (its mission would then not be the one
            // this decision names: "has no stop #2 left").
            ++rerouting_[id];
          }
        }
      }
      absl::Cleanup reporter_done = [this, &id, fanned = !through.empty()] {
        if (!fanned) return;
        absl::MutexLock lock(&mu_);
        if (--rerouting_[id] == 0) rerouting_.erase(id);
      };
      if (!through.empty()) {
        // Closed in routing first, and then those through it are rerouted,
        // soonest there first, before the reporter: it stands at the arc,
        // they drive on towards it. The chains their replans start (forklifts
        // crossing one told to wait) come after them all, from the queue,
        // which waits for the fan-out to end.
        SetArcsInRouting({*decision.faulty_arc}, /*open=*/false, "", out);
        {
          absl::Cleanup fanned_out = [this] {
            absl::MutexLock lock(&mu_);
            --fan_outs_;
          };
          const map::Arc& arc = map_.arc(*decision.faulty_arc);
          FanOut(id, through,
                 absl::StrCat("its route drives arc ", map_.node(arc.from).id, " - ", map_.node(arc.to).id,
                              ", which ", id, " found blocked"),
                 std::max(depth + 1, kMaxRerouteDepth - 1), out);
        }
      }
      Reroute(id, decision, depth, event, out);
      break;
    }
    case TaskStatus::kOperator:
      TakeOut(id, decision, event, out);
      break;
  }
  {
    absl::MutexLock lock(&mu_);
    UpdateGauges();
  }
  out.push_back(PublishEvent{std::move(event)});
}

void Supervisor::SignOff(const std::string& id, const std::string& reason, Out& out) {
  FleetEvent event;
  event.time = Now();
  event.forklift = id;
  {
    absl::MutexLock lock(&mu_);
    if (!monitor_.TakeOutOfService(id, absl::StrCat("signed off: ", reason)).ok()) return;
  }
  out.push_back(Log(LogLevel::kInfo, absl::StrCat("forklift signed off forklift=", id, " reason=\"", reason, "\"")));
  // Its body stays where it stopped: routing keeps its node for it (until it
  // connects again), or others would be planned into it.
  map::NodeIndex stands = map::kNoNode;
  {
    absl::MutexLock lock(&mu_);
    const auto r = records_.find(id);
    if (r != records_.end()) stands = r->second.last_node;
  }
  if (Release(id, event.time, out, stands)) {
    event.note = absl::StrCat("signed off (", reason, "): out of service until it connects again");
  } else {
    // Stopped where routing cannot keep it (on an arc, or at a node others
    // are planned through): its body is an obstacle there, a wreck until it
    // connects again.
    LeaveWreck(id, out);
    event.note = absl::StrCat("signed off (", reason,
                              ") where it cannot be parked: out of service, a wreck where it stopped until it "
                              "connects again");
  }
  {
    absl::MutexLock lock(&mu_);
    event.status = ViewOf(id);
    UpdateGauges();
  }
  out.push_back(PublishEvent{std::move(event)});
}

// --- Events -----------------------------------------------------------------

absl::Status Supervisor::Connect(const Hello& hello, CommandSink& sink) {
  const std::string& id = hello.forklift;
  if (id.empty()) return absl::InvalidArgumentError("hello: forklift_id is required");
  if (!map_.Contains(hello.node)) {
    return absl::InvalidArgumentError(absl::StrCat("hello: node index ", hello.node.value(),
                                                   " is not in map '", map_.name(), "'"));
  }
  Out out(sink);
  std::string lost_order;
  {
    absl::ReaderMutexLock lock(&mu_);
    if (const auto r = records_.find(id); r != records_.end()) {
      if (r->second.connected) return absl::AlreadyExistsError(absl::StrCat("forklift '", id, "' is already connected"));
      lost_order = r->second.order_id;
    }
  }
  // A forklift starts afresh where it stands, and one back after a lost
  // link too: it stopped when its link went, so the route it had is not
  // followed any more. Its reservations go, its order goes back to the
  // queue (never lost), and a wreck it left while it was out is towed away:
  // it is there, and it speaks. Also when this monitor does not know it (it
  // restarted): allocation and routing may still hold an order and
  // reservations of its earlier life.
  if (!lost_order.empty()) {
    out.push_back(Log(LogLevel::kWarn, absl::StrCat("forklift back mid-order forklift=", id, " order=", lost_order,
                                                    ": its order goes back to the queue")));
  }
  ReleaseInAllocation(id, out);
  ReleaseInRouting(id, out);
  TowWreckOf(id, "it is back", out);
  // Routing knows the forklift before the fleet listing shows it, so that a
  // dispatcher that sees it idle can plan for it at once.
  if (routing_ != nullptr) {
    out.Flush();
    (void)routing_->RegisterForklift(id, hello.node, Now(), hello.heading_deg);
  }
  absl::MutexLock lock(&mu_);
  Record& r = records_[id];
  if (r.connected) return absl::AlreadyExistsError(absl::StrCat("forklift '", id, "' is already connected"));
  absl::Status registered = monitor_.Register(id, Now());
  if (registered.code() == absl::StatusCode::kAlreadyExists) {  // back after a lost link
    (void)monitor_.Remove(id);
    registered = monitor_.Register(id, Now());
  }
  if (!registered.ok()) return registered;
  r.connected = true;
  ++r.link;
  r.relayed.reset();  // its body goes to all in range with its next report
  r.relayed_to.clear();
  PlaceBody(id, r);
  if (r.home_node == map::kNoNode) r.home_node = hello.node;
  r.last_node = hello.node;
  r.order_id.clear();  // released above
  r.out_of_service = false;
  r.stuck = false;
  r.heading_deg = hello.heading_deg;
  if (hello.battery && std::isfinite(*hello.battery)) r.battery = std::clamp(*hello.battery, 0.0, 1.0);
  AddEvent(r, {hello.node, /*departed=*/false, Now()});
  UpdateGauges();
  for (Fault& f : faults_.World()) {
    if (f.forklift_id == id) continue;  // its own wreck
    out.push_back(SendFault{{id}, std::move(f), /*targeted=*/false});
  }
  return absl::OkStatus();
}

void Supervisor::Disconnect(const std::string& id, const std::optional<std::string>& goodbye, CommandSink& sink) {
  Out out(sink);
  absl::StatusOr<Decision> lost = absl::CancelledError("the monitor stops");
  bool sign_off = false;
  {
    absl::MutexLock lock(&mu_);
    const auto r = records_.find(id);
    if (r == records_.end() || !r->second.connected) return;
    r->second.connected = false;
    PlaceBody(id, r->second);
    if (stopping_) return;
    // Without its link it stands where it is and follows no route: at once
    // out of service, its reservations and its order released, its body a
    // wreck, until it connects again.
    if (!goodbye) {
      lost = monitor_.TakeOutOfService(id, absl::StrCat("forklift '", id, "' lost its link to the fleet monitor"));
    } else {
      sign_off = true;
    }
  }
  if (lost.ok()) Act(id, *lost, /*depth=*/0, out);
  // Going off duty on purpose: out of service too, but no alert and no wreck.
  if (sign_off) SignOff(id, *goodbye, out);
}

// The link spoke now: the forklift is not silent while its report is handled
// (its commands carried out included: the Outbox is flushed before the
// forklift's link is read again), and its silence counts from when that ends.
absl::Status Supervisor::Report(const std::string& id, const ForkliftReport& report, CommandSink& sink) {
  {
    absl::MutexLock lock(&mu_);
    monitor_.Heard(id, Now());
    acting_.insert(id);
  }
  absl::Status status;
  {
    Out out(sink);
    status = ReportHeard(id, report, out);
  }
  absl::MutexLock lock(&mu_);
  acting_.erase(id);
  monitor_.Heard(id, Now());
  return status;
}

absl::Status Supervisor::ReportHeard(const std::string& id, const ForkliftReport& report, Out& out) {
  if (report.speed_factor && !(*report.speed_factor > 0.0 && *report.speed_factor <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("speed_factor must be in (0, 1], got ", *report.speed_factor));
  }
  if (report.stalled_until_s && !(std::isfinite(*report.stalled_until_s) && *report.stalled_until_s >= 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat("stalled_until_s must be a time >= 0, got ", *report.stalled_until_s));
  }
  ProgressReport progress;
  progress.time = report.time.value_or(Now());
  if (report.pose) {
    progress.x = report.pose->x;
    progress.y = report.pose->y;
  }
  progress.reached_node = report.reached_node;
  progress.problem = report.problem;
  progress.arc_from = report.arc_from;
  progress.arc_to = report.arc_to;
  progress.mission_done = report.route_done;
  {
    absl::MutexLock lock(&mu_);
    Count(stats_.reports);
  }
  RelayBody(id, report, out);
  absl::StatusOr<Decision> decision;
  std::string finished_order;
  std::optional<double> new_speed;  // its speed factor changed to this
  {
    absl::MutexLock lock(&mu_);
    decision = monitor_.Report(id, progress);
    if (decision.ok()) {
      Record& r = records_[id];
      if (report.battery && std::isfinite(*report.battery)) r.battery = std::clamp(*report.battery, 0.0, 1.0);
      if (report.speed_factor && *report.speed_factor != r.speed_factor) {
        r.speed_factor = *report.speed_factor;
        new_speed = r.speed_factor;
      }
      if (report.stalled_until_s) r.stalled_until_s = *report.stalled_until_s;
      if (report.pose && std::isfinite(report.pose->heading_deg)) r.heading_deg = report.pose->heading_deg;
      for (const NodeEvent& e : report.node_events) AddEvent(r, e);
      if (report.reached_node) r.last_node = *report.reached_node;
      if (!r.order_id.empty() && decision->status != TaskStatus::kDone && OrderFinished(id, r, report)) {
        finished_order = std::move(r.order_id);
        r.order_id.clear();
        r.last_done_order_id = finished_order;
      }
    }
  }
  ReportDone(id, finished_order, out);
  // Routing plans it at its speed from now on (before any replan below).
  if (new_speed && routing_ != nullptr) {
    out.Flush();
    (void)routing_->SetSpeedFactor(id, *new_speed);
  }
  if (!decision.ok()) return decision.status();
  if (decision->status == TaskStatus::kOk) return absl::OkStatus();
  out.push_back(Log(LogLevel::kDebug, absl::StrCat("decision forklift=", id, " status=", TaskStatusName(decision->status),
                                                   " reason=\"", decision->reason, "\"")));
  Act(id, *decision, /*depth=*/0, out);
  return absl::OkStatus();
}

absl::Status Supervisor::Dispatch(const std::string& id, DispatchedRoute route, std::string order_id,
                                  CommandSink& sink, absl::Time deadline) {
  Out out(sink);
  absl::MutexLock lock(&mu_);
  // The lock may have been long in coming under load: a dispatcher that gave
  // up meanwhile has released this route in routing and may plan the
  // forklift afresh from where the route starts (a route it got anyway would
  // be driven without reservations, and the next one from a node it left).
  if (absl::Now() > deadline) {
    return absl::DeadlineExceededError(
        absl::StrCat("route of forklift '", id, "' not sent: the caller's deadline passed before it could be"));
  }
  const auto r = records_.find(id);
  if (r == records_.end() || !r->second.connected) {
    return absl::NotFoundError(absl::StrCat("forklift '", id, "' is not connected"));
  }
  for (size_t i = 0; i < route.served.size(); ++i) {
    const StepAction& a = route.served[i];
    if (a.step >= route.route.steps.size() || (i > 0 && a.step <= route.served[i - 1].step) ||
        a.action == plan::Action::kNone) {
      return absl::InvalidArgumentError(absl::StrCat("route of forklift '", id, "': its served step #", i, " (step ",
                                                     a.step, " of ", route.route.steps.size(),
                                                     ") is out of order, past the end or serves nothing"));
    }
  }
  // A forklift standing somewhere else would have to jump to the route's
  // start: routing planned it from where it thinks the forklift is.
  const std::optional<ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
  if (snap && snap->state == ForkliftState::kIdle && !route.route.steps.empty() &&
      r->second.last_node != map::kNoNode && route.route.steps.front().node != r->second.last_node) {
    return absl::FailedPreconditionError(absl::StrCat("route of forklift '", id, "' starts at node '",
                                                      map_.node(route.route.steps.front().node).id,
                                                      "', but it stands at '", map_.node(r->second.last_node).id,
                                                      "'"));
  }
  if (absl::Status s = monitor_.AssignRoute(id, route.route); !s.ok()) return s;
  r->second.order_id = std::move(order_id);
  r->second.order_done_step = route.LastUnloadStep();
  UpdateGauges();
  SendRouteTo(id, std::move(route), out);
  return absl::OkStatus();
}

void Supervisor::Tick(CommandSink& sink, absl::flat_hash_set<std::string> waiting) {
  Out out(sink);
  std::vector<ForkliftDecision> silent;
  std::vector<Fault> stalls_over;
  {
    absl::MutexLock lock(&mu_);
    waiting.insert(acting_.begin(), acting_.end());  // and those whose report is being handled
    silent = monitor_.CheckSilence(Now(), waiting);
    stalls_over = faults_.ExpireStalls(Now());
    if (!stalls_over.empty()) UpdateFaultGauges();
  }
  for (const ForkliftDecision& d : silent) {
    Act(d.forklift, d.decision, /*depth=*/0, out);
    // Its link is ended: if it was only slow, it comes back through a new
    // Hello, from where it stands, and starts afresh (Connect).
    out.push_back(EndLink{d.forklift});
  }
  for (const Fault& f : stalls_over) {
    out.push_back(Log(LogLevel::kInfo, absl::StrCat("fault over fault=", f.id, " kind=", FaultKindName(f.kind),
                                                    " forklift=", f.forklift_id)));
  }
  RerouteDeferred(out);  // those a wreck left above crosses
}

bool Supervisor::RerouteDeferred(CommandSink& sink, absl::Duration wait) {
  {
    absl::MutexLock lock(&mu_);
    auto queued = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      return (!deferred_reroutes_.empty() && fan_outs_ == 0) || stopping_;
    };
    if (!mu_.AwaitWithTimeout(absl::Condition(&queued), wait) || stopping_) return false;
  }
  Out out(sink);
  RerouteDeferred(out);
  return true;
}

void Supervisor::RerouteDeferred(Out& out) {
  // Each round's reroutes may leave more for the next (a chain through
  // one-way aisles); it ends, for every forklift told to wait has no mission
  // left and is never rerouted as a crossing one.
  for (;;) {
    std::vector<DeferredReroute> deferred;
    {
      absl::MutexLock lock(&mu_);
      if (fan_outs_ > 0) return;  // after it (RerouteDeferred's wait, the next Tick)
      deferred.swap(deferred_reroutes_);
    }
    if (deferred.empty()) return;
    absl::flat_hash_set<std::string> rerouted;
    for (const DeferredReroute& d : deferred) {
      if (rerouted.insert(d.forklift).second) RerouteCrossing(/*id=*/"", {d.forklift}, d.reason, /*depth=*/1, out);
    }
    bool busy_only;  // all queued again, being rerouted by others: let those finish
    {
      absl::MutexLock lock(&mu_);
      busy_only = deferred_reroutes_.size() >= rerouted.size() &&
                  std::all_of(deferred_reroutes_.begin(), deferred_reroutes_.end(),
                              [this](const DeferredReroute& d) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
                                return rerouting_.contains(d.forklift);
                              });
    }
    if (busy_only) absl::SleepFor(absl::Milliseconds(5));
  }
}

absl::StatusOr<Fault> Supervisor::InjectFault(Fault request, CommandSink& sink) {
  absl::StatusOr<Fault> fault = NormalizeFault(map_, std::move(request));
  if (!fault.ok()) return fault.status();
  Out out(sink);
  Fault stored;
  std::vector<std::string> to;
  const bool targeted = !fault->forklift_id.empty();
  {
    absl::MutexLock lock(&mu_);
    if (targeted) {
      const auto r = records_.find(fault->forklift_id);
      if (r == records_.end() || !r->second.connected) {
        return absl::NotFoundError(absl::StrCat("fault: forklift '", fault->forklift_id, "' is not connected"));
      }
      if (faults_.KillOf(fault->forklift_id) != nullptr || r->second.out_of_service) {
        return absl::FailedPreconditionError(
            absl::StrCat("fault: forklift '", fault->forklift_id, "' is out of service (killed or a wreck)"));
      }
      to.push_back(fault->forklift_id);
    } else {
      to = ConnectedBut("");
    }
    stored = faults_.Add(*std::move(fault), Now());
    Count(stats_.faults_injected[static_cast<size_t>(stored.kind)]);
    UpdateFaultGauges();
  }
  out.push_back(Log(LogLevel::kWarn, absl::StrCat("fault injected fault=", stored.id, " kind=",
                                                  FaultKindName(stored.kind), " forklift=", stored.forklift_id)));
  out.push_back(SendFault{std::move(to), stored, targeted});
  return stored;
}

absl::StatusOr<Fault> Supervisor::ClearFault(const std::string& id, CommandSink& sink) {
  Out out(sink);
  Fault cleared;
  std::vector<std::string> target;
  {
    absl::MutexLock lock(&mu_);
    absl::StatusOr<Fault> fault = faults_.Remove(id);
    if (!fault.ok()) return fault.status();
    cleared = *std::move(fault);
    UpdateFaultGauges();
    if (!IsWorldFault(cleared) && !cleared.forklift_id.empty()) {
      const auto r = records_.find(cleared.forklift_id);
      if (r != records_.end() && r->second.connected) target.push_back(cleared.forklift_id);
    }
  }
  out.push_back(Log(LogLevel::kInfo, absl::StrCat("fault cleared fault=", cleared.id, " kind=", FaultKindName(cleared.kind))));
  std::vector<std::string> back;  // forklifts that come back into service now
  if (IsWorldFault(cleared)) {
    ReopenArcsOf(cleared, out);
    absl::ReaderMutexLock lock(&mu_);
    out.push_back(SendFaultCleared{ConnectedBut(""), cleared.id});
    // Forklifts taken out only because no route was left (behind a wreck,
    // say) try again: the way may be clear now.
    for (const auto& [fid, r] : records_) {
      if (r.out_of_service && r.stuck && fid != cleared.forklift_id) back.push_back(fid);
    }
    std::sort(back.begin(), back.end());
  } else if (!target.empty()) {
    out.push_back(SendFaultCleared{std::move(target), cleared.id});
  }
  if (cleared.kind == FaultKind::kKillForklift) {
    // The wreck of a forklift that still speaks is towed: it comes back too.
    absl::ReaderMutexLock lock(&mu_);
    const auto r = records_.find(cleared.forklift_id);
    if (r != records_.end() && r->second.out_of_service) back.push_back(cleared.forklift_id);
  }
  for (const std::string& fid : back) {
    TowWreckOf(fid, absl::StrCat("fault ", cleared.id, " cleared"), out);
    // Its link is ended: if it still speaks, it comes back into service
    // through a new Hello from where it stands (Connect).
    out.push_back(EndLink{fid});
  }
  return cleared;
}

}  // namespace forklane::fleet
