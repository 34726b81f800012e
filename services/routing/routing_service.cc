#include "services/routing/routing_service.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/common/time.h"
#include "services/common/grpc_status.h"

namespace forklane::services::routing {
namespace {

using ::forklane::routing::OwnerId;

absl::string_view OutcomeLabel(::forklane::routing::PlanOutcome outcome) {
  return ::forklane::routing::PlanOutcomeName(outcome);
}

// Seconds of the warehouse clock from a request; negative or non-finite
// times are INVALID_ARGUMENT.
absl::StatusOr<Ticks> TimeFromProto(double seconds, absl::string_view field) {
  if (!(seconds >= 0.0) || !std::isfinite(seconds)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": expected a time >= 0 s, got ", seconds));
  }
  return SecondsToTicks(seconds);
}

}  // namespace

RoutingService::RoutingService(const map::WarehouseMap& map, const map::MotionModel& motion,
                               Metrics& metrics, PlanningOptions options)
    : map_(map),
      motion_(motion),
      options_(options),
      metrics_(metrics),
      fleet_(map, motion),
      planner_(fleet_.planner()) {
  prometheus::Registry& r = metrics.registry();
  plans_ = &prometheus::BuildCounter()
                .Name("forklane_routing_plans_total")
                .Help("Missions planned, by outcome.")
                .Register(r);
  replans_ = &prometheus::BuildCounter()
                  .Name("forklane_routing_replans_total")
                  .Help("Replannings of broken sub-routes (paper Steps 5-6), by outcome.")
                  .Register(r);
  plan_seconds_ = &prometheus::BuildHistogram()
                       .Name("forklane_routing_plan_duration_seconds")
                       .Help("Time spent planning one mission or replanning one forklift.")
                       .Register(r)
                       .Add({}, prometheus::Histogram::BucketBoundaries{0.0001, 0.00025, 0.0005, 0.001, 0.0025,
                                                                       0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
                                                                       0.5, 1, 2.5});
  forklifts_ = &prometheus::BuildGauge()
                    .Name("forklane_routing_forklifts")
                    .Help("Forklifts in service known to routing.")
                    .Register(r)
                    .Add({});
  reservations_ = &prometheus::BuildGauge()
                       .Name("forklane_routing_reservations")
                       .Help("Time windows held in the reservation table.")
                       .Register(r)
                       .Add({});
  closed_arcs_ = &prometheus::BuildGauge()
                      .Name("forklane_routing_closed_arcs")
                      .Help("Arcs closed by operators or faults.")
                      .Register(r)
                      .Add({});
  for (auto outcome : {::forklane::routing::PlanOutcome::kFeasible, ::forklane::routing::PlanOutcome::kUnreachable,
                       ::forklane::routing::PlanOutcome::kNoRouteInWindow, ::forklane::routing::PlanOutcome::kGaveUp}) {
    plans_->Add({{"outcome", std::string(OutcomeLabel(outcome))}});
    replans_->Add({{"outcome", std::string(OutcomeLabel(outcome))}});
  }
}

absl::StatusOr<OwnerId> RoutingService::Forklift(const std::string& id) const {
  if (id.empty()) return absl::InvalidArgumentError("forklift_id: required");
  const std::optional<OwnerId> f = fleet_.FindForklift(id);
  if (!f || fleet_.retired(*f)) return absl::NotFoundError(absl::StrCat("unknown forklift '", id, "'"));
  return *f;
}

void RoutingService::UpdateGauges() {
  int in_service = 0;
  for (OwnerId f : fleet_.forklift_indices()) in_service += fleet_.retired(f) ? 0 : 1;
  forklifts_->Set(in_service);
  reservations_->Set(static_cast<double>(fleet_.table().total_holds()));
  closed_arcs_->Set(static_cast<double>(fleet_.blockages().arcs.size()));
}

grpc::Status RoutingService::GetMap(Ctx*, const routing_v1::GetMapRequest*,
                                    routing_v1::GetMapResponse* response) {
  RpcScope rpc(metrics_, "GetMap");
  MapToProto(map_, response->mutable_map());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::RegisterForklift(Ctx*, const routing_v1::RegisterForkliftRequest* request,
                                              routing_v1::RegisterForkliftResponse*) {
  RpcScope rpc(metrics_, "RegisterForklift");
  if (request->forklift_id().empty()) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("forklift_id: required")));
  }
  absl::StatusOr<map::NodeIndex> node = NodeFromProto(map_, request->node(), "node");
  if (!node.ok()) return rpc.Done(ToGrpcStatus(node.status()));
  absl::StatusOr<Ticks> t = TimeFromProto(request->time_s(), "time_s");
  if (!t.ok()) return rpc.Done(ToGrpcStatus(t.status()));
  const std::optional<double> heading =
      request->has_heading() ? std::optional<double>(request->heading_deg()) : std::nullopt;
  absl::MutexLock lock(&mu_);
  (void)fleet_.AdvanceClock(*t);  // the present: past holds are pruned as it moves on
  absl::StatusOr<OwnerId> f = fleet_.AddForklift(request->forklift_id(), *node, *t, heading);
  UpdateGauges();
  return rpc.Done(ToGrpcStatus(f.status()));
}

::forklane::routing::SearchLimits RoutingService::Limits() const {
  ::forklane::routing::SearchLimits limits;
  limits.legs_in_turn = options_.legs_in_turn;
  limits.heuristic_weight = options_.heuristic_weight;
  return limits;
}

grpc::Status RoutingService::PlanMission(Ctx*, const routing_v1::PlanMissionRequest* request,
                                         routing_v1::PlanMissionResponse* response) {
  RpcScope rpc(metrics_, "PlanMission");
  absl::StatusOr<::forklane::routing::PlannerMode> mode = ModeFromProto(request->mode());
  if (!mode.ok()) return rpc.Done(ToGrpcStatus(mode.status()));
  absl::StatusOr<std::vector<::forklane::routing::Stop>> stops =
      StopsFromProto(map_, motion_, request->stops());
  if (!stops.ok()) return rpc.Done(ToGrpcStatus(stops.status()));
  absl::StatusOr<Ticks> start = TimeFromProto(request->start_time_s(), "start_time_s");
  if (!start.ok()) return rpc.Done(ToGrpcStatus(start.status()));
  // The travel-time tables to the stops (the search's potential) do not
  // depend on the reservations: those of goals new to the cache are made
  // here, beside the mission being planned, not under the lock.
  for (const ::forklane::routing::Stop& stop : *stops) {
    (void)planner_.TimeToGoal(stop.node);
    if (!motion_.turns_are_free()) (void)planner_.TurnTimeToGoal(stop.node);
  }
  absl::MutexLock lock(&mu_);
  absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
  if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
  (void)fleet_.NoteMissionStart(*start);
  const auto began = std::chrono::steady_clock::now();
  absl::StatusOr<::forklane::routing::PlanResult> result = fleet_.PlanMission(*f, *stops, *start, *mode, Limits());
  plan_seconds_->Observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count());
  if (!result.ok()) {
    // The core says kInvalidArgument when the forklift is busy past the start.
    const absl::Status status = result.status().code() == absl::StatusCode::kInvalidArgument
                                    ? absl::FailedPreconditionError(result.status().message())
                                    : result.status();
    return rpc.Done(ToGrpcStatus(status));
  }
  plans_->Add({{"outcome", std::string(OutcomeLabel(result->outcome))}}).Increment();
  response->set_outcome(OutcomeToProto(result->outcome));
  response->set_reason(result->reason);
  response->set_expansions(result->stats.expansions);
  if (result->outcome == ::forklane::routing::PlanOutcome::kFeasible) {
    RouteToProto(map_, fleet_.route(*f), fleet_.stops(*f), request->forklift_id(), response->mutable_route());
  }
  UpdateGauges();
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::Replan(Ctx*, const routing_v1::ReplanRequest* request,
                                    routing_v1::ReplanResponse* response) {
  RpcScope rpc(metrics_, "Replan");
  absl::StatusOr<map::NodeIndex> node = NodeFromProto(map_, request->node(), "node");
  if (!node.ok()) return rpc.Done(ToGrpcStatus(node.status()));
  absl::StatusOr<Ticks> now = TimeFromProto(request->time_s(), "time_s");
  if (!now.ok()) return rpc.Done(ToGrpcStatus(now.status()));
  std::optional<map::ArcIndex> faulty;
  if (request->has_faulty_arc()) {
    absl::StatusOr<map::ArcIndex> arc = ArcFromProto(map_, request->faulty_arc());
    if (!arc.ok()) return rpc.Done(ToGrpcStatus(arc.status()));
    faulty = *arc;
  }
  ::forklane::routing::ReplanStart start;
  if (request->has_arriving_on()) {
    absl::StatusOr<map::ArcIndex> arc = ArcFromProto(map_, request->arriving_on());
    if (!arc.ok()) return rpc.Done(ToGrpcStatus(arc.status()));
    start.arriving_on = *arc;
    start.remaining_m = request->remaining_m();
  }
  if (request->ready_s() != 0.0) {
    absl::StatusOr<Ticks> ready = TimeFromProto(request->ready_s(), "ready_s");
    if (!ready.ok()) return rpc.Done(ToGrpcStatus(ready.status()));
    start.ready = *ready;
  }
  const std::optional<double> heading =
      request->has_heading() ? std::optional<double>(request->heading_deg()) : std::nullopt;
  absl::MutexLock lock(&mu_);
  absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
  if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
  (void)fleet_.AdvanceClock(*now);  // a replan's time is the present (a mission's start may be later)
  const auto began = std::chrono::steady_clock::now();
  absl::StatusOr<::forklane::routing::ReplanReport> report =
      fleet_.Replan(*f, *node, *now, heading, request->next_stop(), faulty, start, Limits());
  plan_seconds_->Observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count());
  if (!report.ok()) return rpc.Done(ToGrpcStatus(report.status()));
  replans_->Add({{"outcome", std::string(OutcomeLabel(report->outcome))}}).Increment();
  response->set_outcome(OutcomeToProto(report->outcome));
  response->set_reason(report->reason);
  response->set_legs_shifted(report->legs_shifted);
  response->set_legs_replanned(report->legs_replanned);
  response->set_delay_s(TicksToSeconds(report->delay));
  for (const std::string& id : report->crossing_forklifts) response->add_crossing_forklifts(id);
  response->set_start_s(TicksToSeconds(report->start));
  response->set_wait_s(TicksToSeconds(report->waited));
  response->set_detour_s(TicksToSeconds(report->detour));
  RouteToProto(map_, fleet_.route(*f), fleet_.stops(*f), request->forklift_id(), response->mutable_route());
  UpdateGauges();
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::SetSpeedFactor(Ctx*, const routing_v1::SetSpeedFactorRequest* request,
                                            routing_v1::SetSpeedFactorResponse*) {
  RpcScope rpc(metrics_, "SetSpeedFactor");
  absl::MutexLock lock(&mu_);
  absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
  if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
  return rpc.Done(ToGrpcStatus(fleet_.SetSpeedFactor(*f, request->speed_factor())));
}

grpc::Status RoutingService::ReleaseForklift(Ctx*, const routing_v1::ReleaseForkliftRequest* request,
                                             routing_v1::ReleaseForkliftResponse*) {
  RpcScope rpc(metrics_, "ReleaseForklift");
  std::optional<map::NodeIndex> park;
  Ticks park_time = 0;
  if (!request->park_node().empty()) {
    absl::StatusOr<map::NodeIndex> node = NodeFromProto(map_, request->park_node(), "park_node");
    if (!node.ok()) return rpc.Done(ToGrpcStatus(node.status()));
    absl::StatusOr<Ticks> t = TimeFromProto(request->park_time_s(), "park_time_s");
    if (!t.ok()) return rpc.Done(ToGrpcStatus(t.status()));
    park = *node;
    park_time = *t;
  }
  absl::MutexLock lock(&mu_);
  absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
  if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
  const absl::Status status =
      park ? fleet_.TakeBackMission(*f, *park, park_time, request->park_for_good()) : fleet_.Retire(*f);
  UpdateGauges();
  return rpc.Done(ToGrpcStatus(status));
}

grpc::Status RoutingService::GetRoute(Ctx*, const routing_v1::GetRouteRequest* request,
                                      routing_v1::GetRouteResponse* response) {
  RpcScope rpc(metrics_, "GetRoute");
  absl::ReaderMutexLock lock(&mu_);
  absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
  if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
  RouteToProto(map_, fleet_.route(*f), fleet_.stops(*f), request->forklift_id(), response->mutable_route());
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::ListReservations(Ctx*, const routing_v1::ListReservationsRequest* request,
                                              routing_v1::ListReservationsResponse* response) {
  RpcScope rpc(metrics_, "ListReservations");
  absl::StatusOr<Ticks> from = TimeFromProto(request->from_s(), "from_s");
  if (!from.ok()) return rpc.Done(ToGrpcStatus(from.status()));
  absl::StatusOr<Ticks> to = TimeFromProto(request->to_s(), "to_s");
  if (!to.ok()) return rpc.Done(ToGrpcStatus(to.status()));
  const Ticks upper = request->to_s() == 0.0 ? kForever : *to;
  if (upper < *from) {
    return rpc.Done(ToGrpcStatus(absl::InvalidArgumentError("to_s must be >= from_s (or 0 for no bound)")));
  }
  absl::ReaderMutexLock lock(&mu_);
  std::optional<OwnerId> only;
  if (!request->forklift_id().empty()) {
    absl::StatusOr<OwnerId> f = Forklift(request->forklift_id());
    if (!f.ok()) return rpc.Done(ToGrpcStatus(f.status()));
    only = *f;
  }
  const ::forklane::routing::ReservationTable& table = fleet_.table();
  for (const ::forklane::routing::ResourceId r : table.resources()) {
    for (const ::forklane::routing::Hold& h : table.Conflicts(r, *from, upper)) {
      if (only && h.owner != *only) continue;
      common_v1::Reservation* out = response->add_reservations();
      if (table.IsNode(r)) {
        out->set_kind(common_v1::RESOURCE_KIND_NODE);
        out->set_node(map_.node(table.NodeOf(r)).id);
      } else {
        const map::Arc& arc = map_.arc(table.ArcOf(r));
        out->set_kind(common_v1::RESOURCE_KIND_ARC);
        out->mutable_arc()->set_from(map_.node(arc.from).id);
        out->mutable_arc()->set_to(map_.node(arc.to).id);
      }
      out->set_forklift_id(fleet_.forklift_id(h.owner));
      out->set_from_s(TicksToSeconds(h.lo));
      out->set_has_end(h.hi < kForever);
      if (h.hi < kForever) out->set_to_s(TicksToSeconds(h.hi));
    }
  }
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::CloseArc(Ctx*, const routing_v1::CloseArcRequest* request,
                                      routing_v1::CloseArcResponse*) {
  RpcScope rpc(metrics_, "CloseArc");
  absl::StatusOr<map::ArcIndex> arc = ArcFromProto(map_, request->arc());
  if (!arc.ok()) return rpc.Done(ToGrpcStatus(arc.status()));
  absl::MutexLock lock(&mu_);
  fleet_.BlockArc(*arc);
  UpdateGauges();
  return rpc.Done(grpc::Status::OK);
}

grpc::Status RoutingService::OpenArc(Ctx*, const routing_v1::OpenArcRequest* request,
                                     routing_v1::OpenArcResponse*) {
  RpcScope rpc(metrics_, "OpenArc");
  absl::StatusOr<map::ArcIndex> arc = ArcFromProto(map_, request->arc());
  if (!arc.ok()) return rpc.Done(ToGrpcStatus(arc.status()));
  absl::MutexLock lock(&mu_);
  fleet_.UnblockArc(*arc);
  UpdateGauges();
  return rpc.Done(grpc::Status::OK);
}

int RoutingService::WarmStationTables(const std::function<bool()>& stop) { return planner_.WarmStations(stop); }

grpc::Status RoutingService::TravelTimes(Ctx*, const routing_v1::TravelTimesRequest* request,
                                         routing_v1::TravelTimesResponse* response) {
  RpcScope rpc(metrics_, "TravelTimes");
  std::vector<map::NodeIndex> from, to;
  for (int i = 0; i < request->from_size(); ++i) {
    absl::StatusOr<map::NodeIndex> n = NodeFromProto(map_, request->from(i), absl::StrCat("from[", i, "]"));
    if (!n.ok()) return rpc.Done(ToGrpcStatus(n.status()));
    from.push_back(*n);
  }
  for (int i = 0; i < request->to_size(); ++i) {
    absl::StatusOr<map::NodeIndex> n = NodeFromProto(map_, request->to(i), absl::StrCat("to[", i, "]"));
    if (!n.ok()) return rpc.Done(ToGrpcStatus(n.status()));
    to.push_back(*n);
  }
  absl::ReaderMutexLock lock(&mu_);
  for (map::NodeIndex a : from) {
    for (map::NodeIndex b : to) {
      const uint32_t t = (*fleet_.planner().TimeToGoal(b))[a];
      response->add_seconds(t == ::forklane::routing::SippPlanner::kUnreachableTime ? -1.0
                                                                                    : TicksToSeconds(t));
    }
  }
  return rpc.Done(grpc::Status::OK);
}

}  // namespace forklane::services::routing
