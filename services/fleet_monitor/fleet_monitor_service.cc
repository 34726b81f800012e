#include "services/fleet_monitor/fleet_monitor_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/time.h"
#include "services/common/grpc_status.h"
#include "services/common/route_proto.h"
#include "spdlog/spdlog.h"

namespace forklane::services::fleet_monitor {
namespace {

namespace routing_v1 = ::forklane::routing::v1;
namespace allocation_v1 = ::forklane::allocation::v1;

// A forklift whose pose is this close to a node stands at it.
constexpr double kAtNodeM = 1.0;
// Forklifts this close (centre to centre) are told of each other's bodies
// (BodySeen): beyond the reach of their protective fields (12 m), with room
// for both to move between two reports.
constexpr double kBodyRelayRangeM = 20.0;

fleet_v1::ForkliftState StateToProto(fleet::ForkliftState state) {
  switch (state) {
    case fleet::ForkliftState::kIdle: return fleet_v1::FORKLIFT_STATE_IDLE;
    case fleet::ForkliftState::kMoving: return fleet_v1::FORKLIFT_STATE_MOVING;
    case fleet::ForkliftState::kRerouting: return fleet_v1::FORKLIFT_STATE_REROUTING;
    case fleet::ForkliftState::kOutOfService: return fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE;
  }
  return fleet_v1::FORKLIFT_STATE_UNSPECIFIED;
}

std::unique_ptr<grpc::ClientContext> CallContext() {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  return ctx;
}

// How a reroute went, in words: why, then what routing changed. Shifted
// sub-routes kept their paths and only wait longer; replanned ones were
// searched again (waiting or another way, whichever arrives first).
std::string RerouteNote(const std::string& reason, const routing_v1::ReplanResponse& r) {
  // What the new sub-route does about it: routing's search weighed waiting
  // against detours, and the cheaper one won.
  std::string how;
  const bool waits = r.wait_s() >= 0.05, detours = r.detour_s() >= 0.05;
  if (waits && detours) {
    how = absl::StrFormat("; it waits %.1f s and detours (+%.1f s of driving)", r.wait_s(), r.detour_s());
  } else if (waits) {
    how = absl::StrFormat("; it waits %.1f s rather than detour", r.wait_s());
  } else if (detours) {
    how = absl::StrFormat("; it detours (+%.1f s of driving) rather than wait", r.detour_s());
  }
  return absl::StrCat(reason, ": ", r.legs_replanned(), " sub-routes replanned, ", r.legs_shifted(),
                      " shifted, the mission ends ", absl::StrFormat("%+.1f", r.delay_s()), " s from before", how);
}

// The index of the last waypoint that unloads, -1 if none.
int LastUnloadStep(const common_v1::Route& route) {
  int step = -1;
  for (int k = 0; k < route.waypoints_size(); ++k) {
    if (route.waypoints(k).action() == common_v1::ACTION_UNLOAD) step = k;
  }
  return step;
}

}  // namespace

FleetMonitorService::FleetMonitorService(const map::WarehouseMap& map, const fleet::Clock& clock,
                                         fleet::MonitorConfig config, Metrics& metrics,
                                         std::shared_ptr<routing_v1::Routing::StubInterface> routing,
                                         std::shared_ptr<allocation_v1::TaskAllocation::StubInterface> allocation)
    : map_(map),
      clock_(clock),
      metrics_(metrics),
      routing_(std::move(routing)),
      allocation_(std::move(allocation)),
      monitor_(map, config) {
  prometheus::Registry& r = metrics.registry();
  forklifts_ = &prometheus::BuildGauge()
                    .Name("forklane_fleet_forklifts")
                    .Help("Forklifts known to the fleet monitor, by state.")
                    .Register(r);
  for (auto s : {fleet::ForkliftState::kIdle, fleet::ForkliftState::kMoving, fleet::ForkliftState::kRerouting,
                 fleet::ForkliftState::kOutOfService}) {
    forklifts_->Add({{"state", std::string(fleet::ForkliftStateName(s))}});
  }
  reroutes_ = &prometheus::BuildCounter()
                   .Name("forklane_fleet_reroutes_total")
                   .Help("Status 1 decisions: a forklift late, blocked or facing an obstacle was replanned.")
                   .Register(r)
                   .Add({});
  alerts_ = &prometheus::BuildCounter()
                 .Name("forklane_fleet_alerts_total")
                 .Help("Status 2 decisions: operator alerts, the forklift taken out of service.")
                 .Register(r)
                 .Add({});
  reports_ = &prometheus::BuildCounter()
                  .Name("forklane_fleet_progress_reports_total")
                  .Help("Progress reports received from forklifts.")
                  .Register(r)
                  .Add({});
  orders_done_ = &prometheus::BuildCounter()
                      .Name("forklane_fleet_orders_done_total")
                      .Help("Routes dispatched for an order that the forklift finished.")
                      .Register(r)
                      .Add({});
  faults_injected_ = &prometheus::BuildCounter()
                          .Name("forklane_fleet_faults_injected_total")
                          .Help("Faults injected into the simulated warehouse (wrecks included), by kind.")
                          .Register(r);
  for (int k = fleet_v1::FAULT_KIND_BLOCK_ARC; k <= fleet_v1::FAULT_KIND_DRAIN_BATTERY; ++k) {
    faults_injected_->Add({{"kind", fleet_v1::FaultKind_Name(static_cast<fleet_v1::FaultKind>(k))}});
  }
  faults_active_ = &prometheus::BuildGauge()
                        .Name("forklane_fleet_faults_active")
                        .Help("Faults not cleared yet (wrecks included).")
                        .Register(r)
                        .Add({});
  closed_arcs_gauge_ = &prometheus::BuildGauge()
                            .Name("forklane_fleet_closed_arcs")
                            .Help("Arcs closed in routing for a reported blockage or a wreck, until cleared.")
                            .Register(r)
                            .Add({});
}

FleetMonitorService::~FleetMonitorService() { Stop(); }

void FleetMonitorService::Stop() {
  stopping_ = true;
  events_.Stop();
  absl::MutexLock lock(&mu_);
  for (auto& [id, session] : sessions_) session->context->TryCancel();
}

void FleetMonitorService::UpdateGauges() {
  absl::flat_hash_map<std::string, int> counts;
  for (const fleet::ForkliftSnapshot& s : monitor_.Snapshot()) ++counts[std::string(fleet::ForkliftStateName(s.state))];
  for (auto s : {fleet::ForkliftState::kIdle, fleet::ForkliftState::kMoving, fleet::ForkliftState::kRerouting,
                 fleet::ForkliftState::kOutOfService}) {
    const std::string name(fleet::ForkliftStateName(s));
    forklifts_->Add({{"state", name}}).Set(counts[name]);
  }
}

fleet_v1::ForkliftStatus FleetMonitorService::StatusOf(const fleet::ForkliftSnapshot& s) const {
  fleet_v1::ForkliftStatus status;
  status.set_forklift_id(s.id);
  status.set_state(StateToProto(s.state));
  if (s.position) {
    status.mutable_pose()->set_x(s.position->x);
    status.mutable_pose()->set_y(s.position->y);
  }
  status.set_last_report_s(TicksToSeconds(s.last_seen));
  status.set_lateness_s(s.lateness_s);
  const auto session = sessions_.find(s.id);
  if (session != sessions_.end() && s.state != fleet::ForkliftState::kIdle) {
    *status.mutable_route() = session->second->route;
  }
  const auto record = records_.find(s.id);
  if (record != records_.end()) {
    status.set_last_node(record->second.last_node);
    status.set_home_node(record->second.home_node);
    status.set_order_id(record->second.order_id);
    status.set_last_done_order_id(record->second.last_done_order_id);
    status.set_battery(record->second.battery);
  }
  return status;
}

void FleetMonitorService::AddEvent(Record& r, const fleet_v1::NodeEvent& event) {
  const bool open = !r.trajectory.empty() && !r.trajectory.back().has_depart();
  if (!event.departed()) {
    if (open && r.trajectory.back().node() == event.node()) return;  // still there (a new route starts here)
    fleet_v1::Visit& v = r.trajectory.emplace_back();
    v.set_node(event.node());
    v.set_arrive_s(event.time_s());
    return;
  }
  if (open && r.trajectory.back().node() == event.node()) {
    r.trajectory.back().set_has_depart(true);
    r.trajectory.back().set_depart_s(event.time_s());
  }
}

bool FleetMonitorService::OrderFinished(const std::string& id, const Record& r,
                                        const fleet_v1::Progress& progress) const {
  if (r.order_done_step < 0) return false;  // done with the route
  const std::optional<fleet::ForkliftSnapshot> s = monitor_.SnapshotOf(id);
  if (!s || s->next_step < 0) return false;
  const int reached = s->next_step - 1;
  if (reached > r.order_done_step) return true;
  if (reached < r.order_done_step) return false;
  const auto session = sessions_.find(id);
  if (session == sessions_.end() || r.order_done_step >= session->second->route.waypoints_size()) return false;
  const std::string& dock = session->second->route.waypoints(r.order_done_step).node();
  for (const fleet_v1::NodeEvent& e : progress.node_events()) {
    if (e.departed() && e.node() == dock) return true;  // the unload is over: it leaves the dock
  }
  return false;
}

void FleetMonitorService::ReportDone(const std::string& id, const std::string& order_id) {
  if (allocation_ == nullptr || order_id.empty()) return;
  allocation_v1::ReportOrderStateRequest request;
  request.set_order_id(order_id);
  request.set_state(allocation_v1::ORDER_STATE_DONE);
  request.set_forklift_id(id);
  request.set_time_s(TicksToSeconds(clock_.Now()));
  grpc::Status s;
  for (int attempt = 0; attempt < 3; ++attempt) {
    allocation_v1::ReportOrderStateResponse response;
    s = allocation_->ReportOrderState(CallContext().get(), request, &response);
    // Only a lost call is worth repeating; a refusal would be refused again.
    if (s.error_code() != grpc::StatusCode::UNAVAILABLE && s.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100 << attempt));
  }
  if (s.ok()) {
    orders_done_->Increment();
    spdlog::info("order done order={} forklift={}", order_id, id);
  } else {
    spdlog::error("order done not recorded order={} forklift={} code={} message=\"{}\"", order_id, id,
                  static_cast<int>(s.error_code()), s.error_message());
  }
}

void FleetMonitorService::ReleaseInAllocation(const std::string& id) {
  if (allocation_ == nullptr) return;
  allocation_v1::ReleaseForkliftRequest request;
  request.set_forklift_id(id);
  request.set_time_s(TicksToSeconds(clock_.Now()));
  allocation_v1::ReleaseForkliftResponse response;
  const grpc::Status s = allocation_->ReleaseForklift(CallContext().get(), request, &response);
  if (!s.ok()) {
    spdlog::error("release in allocation failed forklift={} code={} message=\"{}\"", id,
                  static_cast<int>(s.error_code()), s.error_message());
    return;
  }
  for (const std::string& order : response.requeued_orders()) {
    spdlog::warn("order requeued order={} from_forklift={}", order, id);
  }
}

void FleetMonitorService::Publish(fleet_v1::FleetEvent event) {
  events_.Append([&event](int64_t) { return std::move(event); });
}

absl::Status FleetMonitorService::SendRoute(const std::string& id, const common_v1::Route& route) {
  std::shared_ptr<Session> session;
  {
    absl::MutexLock lock(&mu_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) return absl::NotFoundError(absl::StrCat("forklift '", id, "' is not connected"));
    session = it->second;
    session->route = route;
  }
  fleet_v1::MonitorMessage message;
  *message.mutable_route() = route;
  if (!Send(*session, message)) return absl::UnavailableError(absl::StrCat("forklift '", id, "': its stream is closed"));
  return absl::OkStatus();
}

bool FleetMonitorService::Send(Session& session, const fleet_v1::MonitorMessage& message) {
  absl::MutexLock lock(&session.write_mu);
  return session.stream->Write(message);
}

void FleetMonitorService::SendToAll(const fleet_v1::MonitorMessage& message, const std::string& except) {
  std::vector<std::shared_ptr<Session>> sessions;
  {
    absl::ReaderMutexLock lock(&mu_);
    for (const auto& [id, session] : sessions_) {
      if (id != except) sessions.push_back(session);
    }
  }
  for (const std::shared_ptr<Session>& session : sessions) (void)Send(*session, message);
}

void FleetMonitorService::UpdateFaultGauges() {
  faults_active_->Set(static_cast<double>(faults_.size()));
  closed_arcs_gauge_->Set(static_cast<double>(closed_arcs_.size()));
}

void FleetMonitorService::LeaveWreck(const std::string& id) {
  fleet_v1::Fault wreck;
  std::vector<map::ArcIndex> to_close;
  {
    absl::MutexLock lock(&mu_);
    const std::optional<fleet::ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
    if (!snap || !snap->position) return;
    fleet_v1::Fault* kill = faults_.KillOf(id);
    if (kill != nullptr && kill->has_position()) return;  // already there
    if (kill == nullptr) {  // it went silent or could not be moved: nobody injected its end
      fleet_v1::Fault f;
      f.set_kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
      f.set_forklift_id(id);
      faults_.Add(std::move(f), clock_.Now());
      faults_injected_->Add({{"kind", "FAULT_KIND_KILL_FORKLIFT"}}).Increment();
      kill = faults_.KillOf(id);
    }
    kill->mutable_position()->set_x(snap->position->x);
    kill->mutable_position()->set_y(snap->position->y);
    kill->set_radius_m(kWreckRadiusM);
    wreck = *kill;
    for (map::ArcIndex arc : ArcsTouchedBy(map_, wreck)) {
      if (closed_arcs_.insert(arc).second) to_close.push_back(arc);
    }
    UpdateFaultGauges();
  }
  spdlog::warn("wreck left forklift={} fault={} x={:.2f} y={:.2f} arcs_closed={}", id, wreck.id(),
               wreck.position().x(), wreck.position().y(), to_close.size());
  // Routing first: a forklift told of the wreck may report it at once, and
  // its replan must avoid it.
  SetArcsInRouting(to_close, /*open=*/false, wreck.id());
  fleet_v1::MonitorMessage message;
  *message.mutable_fault() = wreck;
  SendToAll(message, id);
}

void FleetMonitorService::RelayBody(const std::string& id, const fleet_v1::Progress& progress) {
  const fleet_v1::Pose& pose = progress.pose();
  if (!progress.has_pose() || !std::isfinite(pose.x()) || !std::isfinite(pose.y()) ||
      !std::isfinite(pose.heading_deg())) {
    return;
  }
  std::vector<std::shared_ptr<Session>> near;
  {
    absl::MutexLock lock(&mu_);
    Record& r = records_[id];
    r.position = {pose.x(), pose.y()};
    for (const auto& [other, session] : sessions_) {
      if (other == id) continue;
      const auto o = records_.find(other);
      if (o == records_.end() || !o->second.position) continue;
      if (std::hypot(o->second.position->first - pose.x(), o->second.position->second - pose.y()) <= kBodyRelayRangeM) {
        near.push_back(session);
      }
    }
  }
  if (near.empty()) return;
  fleet_v1::MonitorMessage message;
  fleet_v1::BodySeen* body = message.mutable_body_seen();
  body->set_forklift_id(id);
  *body->mutable_pose() = pose;
  body->set_speed_mps(progress.has_speed_mps() && std::isfinite(progress.speed_mps()) ? progress.speed_mps() : 0.0);
  body->set_time_s(progress.time_s() > 0 ? progress.time_s() : TicksToSeconds(clock_.Now()));
  for (const std::shared_ptr<Session>& session : near) (void)Send(*session, message);
}

void FleetMonitorService::EndSession(const std::string& id) {
  absl::ReaderMutexLock lock(&mu_);
  if (const auto it = sessions_.find(id); it != sessions_.end()) {
    spdlog::info("ending the link of forklift={}: it comes back through a new Hello", id);
    it->second->context->TryCancel();
  }
}

void FleetMonitorService::TowWreckOf(const std::string& id, absl::string_view why) {
  absl::StatusOr<fleet_v1::Fault> wreck;
  {
    absl::MutexLock lock(&mu_);
    const fleet_v1::Fault* kill = faults_.KillOf(id);
    if (kill == nullptr) return;
    wreck = faults_.Remove(kill->id());
    if (!wreck.ok()) return;
    UpdateFaultGauges();
  }
  spdlog::info("wreck towed forklift={} fault={} ({})", id, wreck->id(), std::string(why));
  fleet_v1::MonitorMessage message;
  message.set_fault_cleared(wreck->id());
  if (IsWorldFault(*wreck)) ReopenArcsOf(*wreck);
  SendToAll(message, id);
}

void FleetMonitorService::ReopenArcsOf(const fleet_v1::Fault& cleared) {
  std::vector<map::ArcIndex> to_open;
  {
    absl::MutexLock lock(&mu_);
    absl::flat_hash_set<map::ArcIndex> still_blocked;
    for (const fleet_v1::Fault& f : faults_.World()) {
      for (map::ArcIndex arc : ArcsTouchedBy(map_, f)) still_blocked.insert(arc);
    }
    for (map::ArcIndex arc : ArcsTouchedBy(map_, cleared)) {
      if (!still_blocked.contains(arc) && closed_arcs_.erase(arc) > 0) to_open.push_back(arc);
    }
    UpdateFaultGauges();
  }
  SetArcsInRouting(to_open, /*open=*/true, cleared.id());
}

void FleetMonitorService::SetArcsInRouting(const std::vector<map::ArcIndex>& arcs, bool open,
                                           const std::string& fault_id) {
  if (routing_ == nullptr) return;
  for (map::ArcIndex arc : arcs) {
    common_v1::ArcRef ref;
    ref.set_from(map_.node(map_.arc(arc).from).id);
    ref.set_to(map_.node(map_.arc(arc).to).id);
    grpc::Status s;
    if (open) {
      routing_v1::OpenArcRequest request;
      *request.mutable_arc() = ref;
      routing_v1::OpenArcResponse response;
      s = routing_->OpenArc(CallContext().get(), request, &response);
    } else {
      routing_v1::CloseArcRequest request;
      *request.mutable_arc() = ref;
      routing_v1::CloseArcResponse response;
      s = routing_->CloseArc(CallContext().get(), request, &response);
    }
    if (s.ok()) {
      spdlog::info("arc {} arc={}->{} fault={}", open ? "reopened" : "closed", ref.from(), ref.to(), fault_id);
    } else {
      spdlog::error("{} arc failed arc={}->{} fault={} message=\"{}\"", open ? "open" : "close", ref.from(),
                    ref.to(), fault_id, s.error_message());
    }
  }
}

grpc::Status FleetMonitorService::Replan(const std::string& id, const fleet::Decision& given,
                                         routing_v1::ReplanResponse* response) {
  fleet::Decision decision = given;
  std::optional<std::pair<map::NodeIndex, map::NodeIndex>> arriving_on;
  double remaining_m = 0.0;
  double stalled_until_s = 0.0;
  {
    // A forklift well on its way along an arc replans from the node ahead,
    // which it reaches anyway, rather than from the one behind it (turning
    // back on the arc, against its direction if it is one-way) - unless that
    // very arc is the faulty one.
    absl::ReaderMutexLock lock(&mu_);
    const std::optional<fleet::ForkliftSnapshot> snap = monitor_.SnapshotOf(id);
    const auto session = sessions_.find(id);
    if (snap && snap->position && snap->next_step > 0 && session != sessions_.end() &&
        snap->next_step < session->second->route.waypoints_size()) {
      const map::Node& behind = map_.node(decision.replan_from);
      const std::optional<map::NodeIndex> ahead =
          map_.FindNode(session->second->route.waypoints(snap->next_step).node());
      const std::optional<map::ArcIndex> arc =
          ahead ? map_.FindArc(decision.replan_from, *ahead) : std::optional<map::ArcIndex>();
      bool mid_arc = false;  // on the arc's segment (within 1.5 m), more than 1 m from the node behind
      double to_go = 0.0;    // metres to the node ahead
      if (ahead) {
        const map::Node& front = map_.node(*ahead);
        const double dx = front.x - behind.x, dy = front.y - behind.y;
        const double len2 = dx * dx + dy * dy;
        const double px = snap->position->x - behind.x, py = snap->position->y - behind.y;
        const double t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
        const double off = std::hypot(px - t * dx, py - t * dy);
        mid_arc = off < 1.5 && std::hypot(px, py) > 1.0;
        to_go = (1.0 - t) * std::sqrt(len2);
      }
      if (mid_arc && arc && decision.faulty_arc != arc) {
        decision.heading_deg = map::HeadingDeg(behind, map_.node(*ahead));
        // Routing holds the arc it is on until it gets to the node ahead.
        arriving_on = {decision.replan_from, *ahead};
        remaining_m = to_go;
        decision.replan_from = *ahead;
      }
    }
    if (const auto r = records_.find(id); r != records_.end()) {
      stalled_until_s = r->second.stalled_until_s;
      // Standing at the node it replans from, it turns from where it faces
      // (perhaps half-way through a turn), not from the arc it came in on:
      // a plan that underestimates its turn makes it late again at once.
      const map::Node& from = map_.node(decision.replan_from);
      if (!arriving_on && r->second.heading_deg && snap && snap->position &&
          std::hypot(snap->position->x - from.x, snap->position->y - from.y) <= kAtNodeM) {
        decision.heading_deg = *r->second.heading_deg;
      }
    }
  }
  routing_v1::ReplanRequest request;
  request.set_forklift_id(id);
  request.set_node(map_.node(decision.replan_from).id);
  request.set_time_s(TicksToSeconds(clock_.Now()));
  request.set_has_heading(decision.heading_deg.has_value());
  request.set_heading_deg(decision.heading_deg.value_or(0.0));
  request.set_next_stop(decision.next_stop);
  if (arriving_on) {
    request.mutable_arriving_on()->set_from(map_.node(arriving_on->first).id);
    request.mutable_arriving_on()->set_to(map_.node(arriving_on->second).id);
    request.set_remaining_m(remaining_m);
  }
  if (stalled_until_s > request.time_s()) request.set_ready_s(stalled_until_s);
  if (decision.faulty_arc) {
    const map::Arc& arc = map_.arc(*decision.faulty_arc);
    request.mutable_faulty_arc()->set_from(map_.node(arc.from).id);
    request.mutable_faulty_arc()->set_to(map_.node(arc.to).id);
    absl::MutexLock lock(&mu_);
    closed_arcs_.insert(*decision.faulty_arc);  // routing closes it with the replan
    UpdateFaultGauges();
  }
  return routing_->Replan(CallContext().get(), request, response);
}

void FleetMonitorService::RerouteCrossing(const std::string& id, const routing_v1::ReplanResponse& response,
                                          const std::string& reason) {
  for (const std::string& other : response.crossing_forklifts()) {
    if (other == id) continue;
    absl::StatusOr<fleet::Decision> d;
    {
      absl::MutexLock lock(&mu_);
      d = monitor_.RequestReroute(other, reason);
    }
    if (d.ok()) Act(other, *d, /*depth=*/1);
  }
}

void FleetMonitorService::Act(const std::string& id, const fleet::Decision& decision, int depth) {
  fleet_v1::FleetEvent event;
  event.set_time_s(TicksToSeconds(clock_.Now()));
  event.set_forklift_id(id);
  switch (decision.status) {
    case fleet::TaskStatus::kOk:
      return;
    case fleet::TaskStatus::kDone: {
      std::string order_id;
      {
        absl::MutexLock lock(&mu_);
        Record& r = records_[id];
        order_id = std::move(r.order_id);
        r.order_id.clear();
        if (!order_id.empty()) r.last_done_order_id = order_id;
      }
      ReportDone(id, order_id);
      absl::ReaderMutexLock lock(&mu_);
      if (const std::optional<fleet::ForkliftSnapshot> s = monitor_.SnapshotOf(id)) *event.mutable_status() = StatusOf(*s);
      break;
    }
    case fleet::TaskStatus::kReroute: {
      reroutes_->Increment();
      spdlog::info("reroute forklift={} reason=\"{}\"", id, decision.reason);
      if (routing_ == nullptr) {
        event.set_alert(absl::StrCat("forklift ", id, " needs a new route, but no routing service is configured: ",
                                     decision.reason));
        alerts_->Increment();
        break;
      }
      routing_v1::ReplanResponse response;
      grpc::Status s = Replan(id, decision, &response);
      if (depth == 0 && s.ok() && response.outcome() != routing_v1::PLAN_OUTCOME_FEASIBLE &&
          response.crossing_forklifts_size() > 0) {
        // Stuck behind forklifts whose windows close every way (a dead-end
        // aisle): routing now holds it where it stands, so those forklifts
        // are rerouted around it first, and then it is tried again.
        RerouteCrossing(id, response, absl::StrCat("its route crosses ", id, ", which is stuck"));
        spdlog::info("replan forklift={} after rerouting {} crossing forklifts", id,
                     response.crossing_forklifts_size());
        // Routing ended its mission where it stands: the rest is planned
        // afresh from there.
        common_v1::Route old;
        {
          absl::ReaderMutexLock lock(&mu_);
          const auto it = sessions_.find(id);
          if (it != sessions_.end()) old = it->second->route;
        }
        routing_v1::PlanMissionRequest rest;
        rest.set_forklift_id(id);
        rest.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
        // Not before it is at the node, and not while it is stalled.
        double start = std::max(TicksToSeconds(clock_.Now()), response.start_s());
        {
          absl::ReaderMutexLock lock(&mu_);
          if (const auto r = records_.find(id); r != records_.end()) start = std::max(start, r->second.stalled_until_s);
        }
        rest.set_start_time_s(start);
        for (int i = 0; i < old.leg_ends_size(); ++i) {
          if (old.first_stop() + i < decision.next_stop || old.leg_ends(i) >= old.waypoints_size()) continue;
          const common_v1::Waypoint& w = old.waypoints(old.leg_ends(i));
          routing_v1::Stop* stop = rest.add_stops();
          if (!w.station().empty()) {
            stop->set_station(w.station());
          } else {
            stop->set_node(w.node());
          }
        }
        routing_v1::PlanMissionResponse planned;
        s = routing_->PlanMission(CallContext().get(), rest, &planned);
        response.Clear();
        response.set_outcome(planned.outcome());
        response.set_reason(planned.reason());
        *response.mutable_route() = planned.route();
        response.set_legs_replanned(rest.stops_size());
        if (planned.route().waypoints_size() > 0 && old.waypoints_size() > 0) {
          response.set_delay_s(planned.route().waypoints().rbegin()->arrive_s() - old.waypoints().rbegin()->arrive_s());
        }
      }
      if (s.ok() && response.outcome() == routing_v1::PLAN_OUTCOME_FEASIBLE) {
        absl::StatusOr<routing::Route> route = RouteFromProto(map_, response.route());
        if (route.ok()) {
          absl::MutexLock lock(&mu_);
          (void)monitor_.AssignRoute(id, *route);
          records_[id].order_done_step = LastUnloadStep(response.route());
        }
        (void)SendRoute(id, response.route());
        event.set_note(RerouteNote(decision.reason, response));
        spdlog::info("rerouted forklift={} {}", id, event.note());
        // It now holds the arc it stands on longer than planned: those
        // planned through that arc meanwhile go round it.
        if (depth == 0) RerouteCrossing(id, response, absl::StrCat("its route uses the arc where ", id, " stands"));
        absl::ReaderMutexLock lock(&mu_);
        if (const std::optional<fleet::ForkliftSnapshot> snap = monitor_.SnapshotOf(id)) {
          *event.mutable_status() = StatusOf(*snap);
        }
        break;
      }
      // Routing could not move it: status 2, the operator must, and its
      // orders go to other forklifts.
      const std::string why = absl::StrCat("cannot be rerouted (", s.ok() ? response.reason() : s.error_message(),
                                           "): ", decision.reason);
      absl::StatusOr<fleet::Decision> out;
      {
        absl::MutexLock lock(&mu_);
        out = monitor_.TakeOutOfService(id, why);
        if (out.ok()) records_[id].stuck = true;  // sound, but hemmed in: back once a fault clears
      }
      if (out.ok()) {
        Act(id, *out);
        return;
      }
      event.set_alert(absl::StrCat("forklift ", id, " ", why));
      alerts_->Increment();
      break;
    }
    case fleet::TaskStatus::kOperator: {
      alerts_->Increment();
      spdlog::warn("operator alert forklift={} reason=\"{}\"", id, decision.reason);
      event.set_alert(absl::StrCat("forklift ", id, " out of service: ", decision.reason));
      // If it can still hear: it stands where it is, for its reservations
      // are released below.
      std::shared_ptr<Session> session;
      {
        absl::ReaderMutexLock lock(&mu_);
        if (const auto it = sessions_.find(id); it != sessions_.end()) session = it->second;
      }
      if (session != nullptr) {
        fleet_v1::MonitorMessage stop;
        stop.mutable_stop()->set_reason(absl::StrCat("out of service: ", decision.reason));
        (void)Send(*session, stop);
      }
      Release(id, event.time_s());
      LeaveWreck(id);
      break;
    }
  }
  {
    absl::MutexLock lock(&mu_);
    UpdateGauges();
  }
  Publish(std::move(event));
}

void FleetMonitorService::Release(const std::string& id, double time_s) {
  {
    absl::MutexLock lock(&mu_);
    Record& r = records_[id];
    r.out_of_service = true;
    r.order_id.clear();
    if (!r.trajectory.empty() && !r.trajectory.back().has_depart()) {
      r.trajectory.back().set_has_depart(true);
      r.trajectory.back().set_depart_s(time_s);
    }
  }
  ReleaseInAllocation(id);
  ReleaseInRouting(id);
}

void FleetMonitorService::ReleaseInRouting(const std::string& id) {
  if (routing_ == nullptr) return;
  routing_v1::ReleaseForkliftRequest release;
  release.set_forklift_id(id);
  routing_v1::ReleaseForkliftResponse released;
  const grpc::Status s = routing_->ReleaseForklift(CallContext().get(), release, &released);
  if (!s.ok() && s.error_code() != grpc::StatusCode::NOT_FOUND) {
    spdlog::error("release in routing failed forklift={} code={} message=\"{}\"", id, static_cast<int>(s.error_code()),
                  s.error_message());
  }
}

void FleetMonitorService::SignOff(const std::string& id, const std::string& reason) {
  fleet_v1::FleetEvent event;
  event.set_time_s(TicksToSeconds(clock_.Now()));
  event.set_forklift_id(id);
  {
    absl::MutexLock lock(&mu_);
    if (!monitor_.TakeOutOfService(id, absl::StrCat("signed off: ", reason)).ok()) return;
  }
  spdlog::info("forklift signed off forklift={} reason=\"{}\"", id, reason);
  Release(id, event.time_s());
  event.set_note(absl::StrCat("signed off (", reason, "): out of service until it connects again"));
  {
    absl::MutexLock lock(&mu_);
    if (const std::optional<fleet::ForkliftSnapshot> snap = monitor_.SnapshotOf(id)) *event.mutable_status() = StatusOf(*snap);
    UpdateGauges();
  }
  Publish(std::move(event));
}

absl::Status FleetMonitorService::Handle(const std::string& id, const fleet_v1::Progress& progress) {
  fleet::ProgressReport report;
  report.time = progress.time_s() > 0 ? SecondsToTicks(progress.time_s()) : clock_.Now();
  report.x = progress.pose().x();
  report.y = progress.pose().y();
  if (!progress.reached_node().empty()) {
    const std::optional<map::NodeIndex> node = map_.FindNode(progress.reached_node());
    if (!node) return absl::NotFoundError(absl::StrCat("reached_node '", progress.reached_node(), "' is not in the map"));
    report.reached_node = *node;
  }
  switch (progress.problem()) {
    case fleet_v1::PROBLEM_EXCEEDED_TIME: report.problem = fleet::Problem::kExceededTime; break;
    case fleet_v1::PROBLEM_BLOCKED_ARC: {
      report.problem = fleet::Problem::kBlockedArc;
      const std::optional<map::NodeIndex> a = map_.FindNode(progress.blocked_arc().from());
      const std::optional<map::NodeIndex> b = map_.FindNode(progress.blocked_arc().to());
      if (!a || !b) return absl::NotFoundError("blocked_arc: unknown node");
      report.arc_from = *a;
      report.arc_to = *b;
      break;
    }
    case fleet_v1::PROBLEM_OBSTACLE: report.problem = fleet::Problem::kObstacle; break;
    case fleet_v1::PROBLEM_FAULT: report.problem = fleet::Problem::kFault; break;
    default: break;
  }
  report.mission_done = progress.route_done();
  if (progress.has_speed_factor() && !(progress.speed_factor() > 0.0 && progress.speed_factor() <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("speed_factor must be in (0, 1], got ", progress.speed_factor()));
  }
  if (progress.has_stalled_until_s() && !(std::isfinite(progress.stalled_until_s()) && progress.stalled_until_s() >= 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("stalled_until_s must be a time >= 0, got ", progress.stalled_until_s()));
  }
  for (const fleet_v1::NodeEvent& e : progress.node_events()) {
    if (!map_.FindNode(e.node())) return absl::NotFoundError(absl::StrCat("node_events: node '", e.node(), "' is not in the map"));
  }
  reports_->Increment();
  RelayBody(id, progress);
  absl::StatusOr<fleet::Decision> decision;
  std::string finished_order;
  std::optional<double> new_speed;  // its speed factor changed to this
  {
    absl::MutexLock lock(&mu_);
    decision = monitor_.Report(id, report);
    if (decision.ok()) {
      Record& r = records_[id];
      if (progress.has_battery() && std::isfinite(progress.battery())) r.battery = std::clamp(progress.battery(), 0.0, 1.0);
      if (progress.has_speed_factor() && progress.speed_factor() != r.speed_factor) {
        r.speed_factor = progress.speed_factor();
        new_speed = r.speed_factor;
      }
      if (progress.has_stalled_until_s()) r.stalled_until_s = progress.stalled_until_s();
      if (progress.has_pose() && std::isfinite(progress.pose().heading_deg())) r.heading_deg = progress.pose().heading_deg();
      for (const fleet_v1::NodeEvent& e : progress.node_events()) AddEvent(r, e);
      if (!progress.reached_node().empty()) r.last_node = progress.reached_node();
      if (!r.order_id.empty() && decision->status != fleet::TaskStatus::kDone && OrderFinished(id, r, progress)) {
        finished_order = std::move(r.order_id);
        r.order_id.clear();
        r.last_done_order_id = finished_order;
      }
    }
  }
  ReportDone(id, finished_order);
  if (new_speed && routing_ != nullptr) {
    // Routing plans it at its speed from now on (before any replan below).
    routing_v1::SetSpeedFactorRequest request;
    request.set_forklift_id(id);
    request.set_speed_factor(*new_speed);
    routing_v1::SetSpeedFactorResponse response;
    const grpc::Status s = routing_->SetSpeedFactor(CallContext().get(), request, &response);
    if (s.ok()) {
      spdlog::info("speed factor forklift={} factor={}", id, *new_speed);
    } else {
      spdlog::error("set speed factor failed forklift={} message=\"{}\"", id, s.error_message());
    }
  }
  if (!decision.ok()) return decision.status();
  spdlog::debug("decision forklift={} status={} reason=\"{}\"", id,
                std::string(fleet::TaskStatusName(decision->status)), decision->reason);
  if (decision->status == fleet::TaskStatus::kOk) return absl::OkStatus();
  {
    absl::MutexLock lock(&mu_);
    acting_.insert(id);
  }
  Act(id, *decision);
  absl::MutexLock lock(&mu_);
  acting_.erase(id);
  return absl::OkStatus();
}

grpc::Status FleetMonitorService::Connect(grpc::ServerContext* context, Stream* stream) {
  RpcScope rpc(metrics_, "Connect");
  fleet_v1::ForkliftMessage first;
  if (!stream->Read(&first) || !first.has_hello() || first.hello().forklift_id().empty()) {
    return rpc.Done(ToGrpcStatus(
        absl::InvalidArgumentError("the first message of a stream must be a Hello naming the forklift")));
  }
  const std::string id = first.hello().forklift_id();
  const std::optional<map::NodeIndex> node = map_.FindNode(first.hello().node());
  if (!node) {
    return rpc.Done(ToGrpcStatus(absl::NotFoundError(
        absl::StrCat("hello.node: node '", first.hello().node(), "' is not in map '", map_.name(), "'"))));
  }
  {
    absl::ReaderMutexLock lock(&mu_);
    if (sessions_.contains(id)) {
      return rpc.Done(ToGrpcStatus(absl::AlreadyExistsError(absl::StrCat("forklift '", id, "' is already connected"))));
    }
  }
  // A forklift starts afresh where it stands, and one back after a lost
  // link too: it stopped when its link went (ForkliftAgent), so the route it
  // had is not followed any more. Its reservations go, its order goes back to the queue
  // (never lost), and a wreck it left while it was out is towed away: it is
  // there, and it speaks.
  std::string lost_order;
  {
    absl::ReaderMutexLock lock(&mu_);
    if (const auto r = records_.find(id); r != records_.end()) lost_order = r->second.order_id;
  }
  if (!lost_order.empty()) {
    spdlog::warn("forklift back mid-order forklift={} order={}: its order goes back to the queue", id, lost_order);
  }
  // Also when this monitor does not know it (it restarted): allocation and
  // routing may still hold an order and reservations of its earlier life.
  ReleaseInAllocation(id);
  ReleaseInRouting(id);
  TowWreckOf(id, "it is back");  // if it left one
  // Routing knows the forklift before the fleet listing shows it, so that a
  // dispatcher that sees it idle can plan for it at once.
  if (routing_ != nullptr) {
    routing_v1::RegisterForkliftRequest request;
    request.set_forklift_id(id);
    request.set_node(first.hello().node());
    request.set_time_s(TicksToSeconds(clock_.Now()));
    request.set_has_heading(true);
    request.set_heading_deg(first.hello().pose().heading_deg());
    routing_v1::RegisterForkliftResponse response;
    const grpc::Status s = routing_->RegisterForklift(CallContext().get(), request, &response);
    if (!s.ok()) {
      spdlog::warn("routing registration failed forklift={} code={} message=\"{}\"", id, s.error_code(),
                   s.error_message());
    }
  }
  auto session = std::make_shared<Session>();
  session->stream = stream;
  session->context = context;
  {
    absl::MutexLock lock(&mu_);
    if (sessions_.contains(id)) {
      return rpc.Done(ToGrpcStatus(absl::AlreadyExistsError(absl::StrCat("forklift '", id, "' is already connected"))));
    }
    absl::Status registered = monitor_.Register(id, clock_.Now());
    if (registered.code() == absl::StatusCode::kAlreadyExists) {  // back after a lost link
      (void)monitor_.Remove(id);
      registered = monitor_.Register(id, clock_.Now());
    }
    if (!registered.ok()) return rpc.Done(ToGrpcStatus(registered));
    sessions_[id] = session;
    Record& r = records_[id];
    if (r.home_node.empty()) r.home_node = first.hello().node();
    r.last_node = first.hello().node();
    r.order_id.clear();  // released above
    r.out_of_service = false;
    r.stuck = false;
    r.heading_deg = first.hello().pose().heading_deg();
    if (first.hello().has_battery() && std::isfinite(first.hello().battery())) r.battery = std::clamp(first.hello().battery(), 0.0, 1.0);
    fleet_v1::NodeEvent arrived;
    arrived.set_node(first.hello().node());
    arrived.set_time_s(TicksToSeconds(clock_.Now()));
    AddEvent(r, arrived);
    UpdateGauges();
  }
  spdlog::info("forklift connected forklift={} node={}", id, first.hello().node());
  std::vector<fleet_v1::Fault> world;
  {
    absl::ReaderMutexLock lock(&mu_);
    world = faults_.World();
  }
  for (const fleet_v1::Fault& f : world) {
    if (f.forklift_id() == id) continue;  // its own wreck
    fleet_v1::MonitorMessage m;
    *m.mutable_fault() = f;
    (void)Send(*session, m);
  }
  fleet_v1::ForkliftMessage message;
  std::optional<std::string> goodbye;  // it signed off, and why
  while (stream->Read(&message)) {
    if (message.has_goodbye()) {
      goodbye = message.goodbye().reason().empty() ? "no reason given" : message.goodbye().reason();
      continue;
    }
    if (!message.has_progress()) continue;
    if (absl::Status s = Handle(id, message.progress()); !s.ok()) {
      spdlog::debug("progress rejected forklift={} error=\"{}\"", id, std::string(s.message()));
    }
  }
  absl::StatusOr<fleet::Decision> lost = absl::CancelledError("the monitor stops");
  {
    absl::MutexLock lock(&mu_);
    const auto it = sessions_.find(id);
    if (it != sessions_.end() && it->second == session) {
      sessions_.erase(it);
      // Without its link it stands where it is (ForkliftAgent) and follows
      // no route: at once out of service, its reservations and its order
      // released, its body a wreck, until it connects again.
      if (!stopping_ && !goodbye) {
        lost = monitor_.TakeOutOfService(id, absl::StrCat("forklift '", id, "' lost its link to the fleet monitor"));
      }
    }
  }
  spdlog::info("forklift disconnected forklift={}", id);
  if (lost.ok()) Act(id, *lost);
  // Going off duty on purpose: out of service too, but no alert and no wreck.
  if (goodbye && !stopping_) SignOff(id, *goodbye);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::Dispatch(grpc::ServerContext*, const fleet_v1::DispatchRequest* request,
                                           fleet_v1::DispatchResponse*) {
  RpcScope rpc(metrics_, "Dispatch");
  const std::string& id = request->route().forklift_id();
  if (id.empty()) return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("route.forklift_id: required")));
  absl::StatusOr<routing::Route> route = RouteFromProto(map_, request->route());
  if (!route.ok()) return rpc.Done(ToGrpcStatus(route.status()));
  {
    absl::MutexLock lock(&mu_);
    if (!sessions_.contains(id)) {
      return rpc.Done(ToGrpcStatus(absl::NotFoundError(absl::StrCat("forklift '", id, "' is not connected"))));
    }
    if (absl::Status s = monitor_.AssignRoute(id, *route); !s.ok()) return rpc.Done(ToGrpcStatus(s));
    records_[id].order_id = request->order_id();
    records_[id].order_done_step = LastUnloadStep(request->route());
    UpdateGauges();
  }
  return rpc.Done(ToGrpcStatus(SendRoute(id, request->route())));
}

grpc::Status FleetMonitorService::ListForklifts(grpc::ServerContext*, const fleet_v1::ListForkliftsRequest*,
                                                fleet_v1::ListForkliftsResponse* response) {
  RpcScope rpc(metrics_, "ListForklifts");
  absl::ReaderMutexLock lock(&mu_);
  for (const fleet::ForkliftSnapshot& s : monitor_.Snapshot()) *response->add_forklifts() = StatusOf(s);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::WatchFleet(grpc::ServerContext* context, const fleet_v1::WatchFleetRequest*,
                                             grpc::ServerWriter<fleet_v1::FleetEvent>* writer) {
  RpcScope rpc(metrics_, "WatchFleet");
  int64_t seen = events_.last_seq();  // only new events
  while (!context->IsCancelled()) {
    EventLog<fleet_v1::FleetEvent>::Batch batch = events_.Wait(seen, absl::Milliseconds(200));
    if (batch.stopped) break;
    seen = batch.last_seq;
    for (const fleet_v1::FleetEvent& e : batch.events) {
      if (!writer->Write(e)) return rpc.Done(grpc::Status::OK);
    }
  }
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::GetTrajectories(grpc::ServerContext*, const fleet_v1::GetTrajectoriesRequest*,
                                                  fleet_v1::GetTrajectoriesResponse* response) {
  RpcScope rpc(metrics_, "GetTrajectories");
  absl::ReaderMutexLock lock(&mu_);
  std::vector<std::string> ids;
  for (const auto& [id, r] : records_) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  for (const std::string& id : ids) {
    const Record& r = records_.at(id);
    fleet_v1::Trajectory* t = response->add_trajectories();
    t->set_forklift_id(id);
    t->set_out_of_service(r.out_of_service);
    for (const fleet_v1::Visit& v : r.trajectory) *t->add_visits() = v;
  }
  return rpc.Done(grpc::Status::OK);
}

void FleetMonitorService::CheckSilence() {
  std::vector<fleet::ForkliftDecision> silent;
  std::vector<fleet_v1::Fault> stalls_over;
  {
    absl::MutexLock lock(&mu_);
    silent = monitor_.CheckSilence(clock_.Now(), acting_);
    stalls_over = faults_.ExpireStalls(clock_.Now());
    if (!stalls_over.empty()) UpdateFaultGauges();
  }
  for (const fleet::ForkliftDecision& d : silent) {
    Act(d.forklift, d.decision);
    // Its link is ended: if it was only slow, it comes back through a new
    // Hello, from where it stands, and starts afresh (Connect).
    EndSession(d.forklift);
  }
  for (const fleet_v1::Fault& f : stalls_over) {
    spdlog::info("fault over fault={} kind={} forklift={}", f.id(), fleet_v1::FaultKind_Name(f.kind()), f.forklift_id());
  }
}

grpc::Status FleetMonitorService::InjectFault(grpc::ServerContext*, const fleet_v1::Fault* request,
                                              fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "InjectFault");
  absl::StatusOr<fleet_v1::Fault> fault = NormalizeFault(map_, *request);
  if (!fault.ok()) return rpc.Done(ToGrpcStatus(fault.status()));
  std::shared_ptr<Session> target;
  {
    absl::MutexLock lock(&mu_);
    if (!fault->forklift_id().empty()) {
      const auto it = sessions_.find(fault->forklift_id());
      if (it == sessions_.end()) {
        return rpc.Done(ToGrpcStatus(
            absl::NotFoundError(absl::StrCat("fault: forklift '", fault->forklift_id(), "' is not connected"))));
      }
      const auto record = records_.find(fault->forklift_id());
      if (faults_.KillOf(fault->forklift_id()) != nullptr ||
          (record != records_.end() && record->second.out_of_service)) {
        return rpc.Done(ToGrpcStatus(absl::FailedPreconditionError(
            absl::StrCat("fault: forklift '", fault->forklift_id(), "' is out of service (killed or a wreck)"))));
      }
      target = it->second;
    }
    *response = faults_.Add(*std::move(fault), clock_.Now());
    faults_injected_->Add({{"kind", fleet_v1::FaultKind_Name(response->kind())}}).Increment();
    UpdateFaultGauges();
  }
  spdlog::warn("fault injected fault={} kind={} forklift={}", response->id(), fleet_v1::FaultKind_Name(response->kind()),
               response->forklift_id());
  fleet_v1::MonitorMessage message;
  *message.mutable_fault() = *response;
  if (target != nullptr) {
    if (!Send(*target, message)) {
      spdlog::error("fault not delivered fault={} forklift={}", response->id(), response->forklift_id());
    }
  } else {
    SendToAll(message);
  }
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::ListFaults(grpc::ServerContext*, const fleet_v1::ListFaultsRequest*,
                                             fleet_v1::ListFaultsResponse* response) {
  RpcScope rpc(metrics_, "ListFaults");
  absl::ReaderMutexLock lock(&mu_);
  for (fleet_v1::Fault& f : faults_.Active()) *response->add_faults() = std::move(f);
  return rpc.Done(grpc::Status::OK);
}

grpc::Status FleetMonitorService::ClearFault(grpc::ServerContext*, const fleet_v1::ClearFaultRequest* request,
                                             fleet_v1::Fault* response) {
  RpcScope rpc(metrics_, "ClearFault");
  std::shared_ptr<Session> target;
  {
    absl::MutexLock lock(&mu_);
    absl::StatusOr<fleet_v1::Fault> fault = faults_.Remove(request->id());
    if (!fault.ok()) return rpc.Done(ToGrpcStatus(fault.status()));
    *response = *std::move(fault);
    UpdateFaultGauges();
    if (!IsWorldFault(*response) && !response->forklift_id().empty()) {
      const auto it = sessions_.find(response->forklift_id());
      if (it != sessions_.end()) target = it->second;
    }
  }
  spdlog::info("fault cleared fault={} kind={}", response->id(), fleet_v1::FaultKind_Name(response->kind()));
  fleet_v1::MonitorMessage message;
  message.set_fault_cleared(response->id());
  std::vector<std::string> back;  // forklifts that come back into service now
  if (IsWorldFault(*response)) {
    ReopenArcsOf(*response);
    SendToAll(message);
    // Forklifts taken out only because no route was left (behind a wreck,
    // say) try again: the way may be clear now.
    absl::ReaderMutexLock lock(&mu_);
    for (const auto& [id, r] : records_) {
      if (r.out_of_service && r.stuck && id != response->forklift_id()) back.push_back(id);
    }
  } else if (target != nullptr) {
    (void)Send(*target, message);
  }
  if (response->kind() == fleet_v1::FAULT_KIND_KILL_FORKLIFT) {
    // The wreck of a forklift that still speaks is towed: it comes back too.
    absl::ReaderMutexLock lock(&mu_);
    const auto r = records_.find(response->forklift_id());
    if (r != records_.end() && r->second.out_of_service) back.push_back(response->forklift_id());
  }
  for (const std::string& id : back) {
    TowWreckOf(id, absl::StrCat("fault ", response->id(), " cleared"));
    // Its link is ended: if it still speaks, it comes back into service
    // through a new Hello from where it stands (Connect).
    EndSession(id);
  }
  return rpc.Done(grpc::Status::OK);
}

}  // namespace forklane::services::fleet_monitor
