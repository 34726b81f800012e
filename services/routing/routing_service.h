// The routing service (forklane.routing.v1.Routing, proto/forklane/routing/
// v1/routing_service.proto): a thin gRPC shell over the routing core's
// FleetPlanner. Calls are serialized on one mutex, so concurrent requests can
// never produce overlapping reservations.
//
// Domain metrics (besides the RPC metrics of services/common/metrics.h):
//   forklane_routing_plans_total{outcome}          counter, PlanMission results
//   forklane_routing_replans_total{outcome}        counter, Replan results
//   forklane_routing_plan_duration_seconds         histogram, search time
//   forklane_routing_forklifts                     gauge, forklifts in service
//   forklane_routing_reservations                  gauge, holds in the table
//   forklane_routing_closed_arcs                   gauge
#ifndef FORKLANE_SERVICES_ROUTING_ROUTING_SERVICE_H_
#define FORKLANE_SERVICES_ROUTING_ROUTING_SERVICE_H_

#include <functional>

#include "absl/synchronization/mutex.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/fleet_planner.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"
#include "services/common/metrics.h"
#include "services/routing/convert.h"

namespace forklane::services::routing {

// How the service searches (the flags of forklane-routing).
struct PlanningOptions {
  // PlanMission and Replan (the rest of a mission) plan a mission's legs in
  // turn (SearchLimits::legs_in_turn):
  // each stop served at its earliest; in a busy warehouse a fraction of the
  // search time of the joint search (docs/benchmarks.md, "Planning a mission
  // in a busy warehouse").
  bool legs_in_turn = true;
  // SearchLimits::heuristic_weight of PlanMission and Replan (forklane-routing: 8 unless told).
  double heuristic_weight = 1.0;
};

class RoutingService final : public ::forklane::routing::v1::Routing::Service {
 public:
  // `map` and `metrics` must outlive the service; `motion` must be valid.
  RoutingService(const map::WarehouseMap& map, const map::MotionModel& motion, Metrics& metrics,
                 PlanningOptions options = {});

  using Ctx = grpc::ServerContext;

  grpc::Status GetMap(Ctx*, const routing_v1::GetMapRequest*, routing_v1::GetMapResponse*) override;
  grpc::Status RegisterForklift(Ctx*, const routing_v1::RegisterForkliftRequest*,
                                routing_v1::RegisterForkliftResponse*) override;
  grpc::Status PlanMission(Ctx*, const routing_v1::PlanMissionRequest*,
                           routing_v1::PlanMissionResponse*) override;
  grpc::Status Replan(Ctx*, const routing_v1::ReplanRequest*, routing_v1::ReplanResponse*) override;
  grpc::Status SetSpeedFactor(Ctx*, const routing_v1::SetSpeedFactorRequest*,
                              routing_v1::SetSpeedFactorResponse*) override;
  grpc::Status ReleaseForklift(Ctx*, const routing_v1::ReleaseForkliftRequest*,
                               routing_v1::ReleaseForkliftResponse*) override;
  grpc::Status GetRoute(Ctx*, const routing_v1::GetRouteRequest*, routing_v1::GetRouteResponse*) override;
  grpc::Status ListReservations(Ctx*, const routing_v1::ListReservationsRequest*,
                                routing_v1::ListReservationsResponse*) override;
  grpc::Status CloseArc(Ctx*, const routing_v1::CloseArcRequest*, routing_v1::CloseArcResponse*) override;
  grpc::Status OpenArc(Ctx*, const routing_v1::OpenArcRequest*, routing_v1::OpenArcResponse*) override;
  grpc::Status TravelTimes(Ctx*, const routing_v1::TravelTimesRequest*,
                           routing_v1::TravelTimesResponse*) override;

  // Makes the travel-time tables of every station ahead (SippPlanner::Warm)
  // until `stop`; returns how many. Safe beside the calls above.
  int WarmStationTables(const std::function<bool()>& stop);

 private:
  absl::StatusOr<::forklane::routing::OwnerId> Forklift(const std::string& id) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void UpdateGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The search limits of every plan (PlanningOptions).
  ::forklane::routing::SearchLimits Limits() const;

  const map::WarehouseMap& map_;
  map::MotionModel motion_;
  PlanningOptions options_;
  Metrics& metrics_;
  mutable absl::Mutex mu_;
  ::forklane::routing::FleetPlanner fleet_ ABSL_GUARDED_BY(mu_);
  // fleet_'s planner, whose travel-time tables are safe to ask for without
  // mu_: a mission's are computed before the lock, while others plan.
  const ::forklane::routing::SippPlanner& planner_;
  prometheus::Family<prometheus::Counter>* plans_;
  prometheus::Family<prometheus::Counter>* replans_;
  prometheus::Histogram* plan_seconds_;
  prometheus::Gauge* forklifts_;
  prometheus::Gauge* reservations_;
  prometheus::Gauge* closed_arcs_;
};

}  // namespace forklane::services::routing

#endif  // FORKLANE_SERVICES_ROUTING_ROUTING_SERVICE_H_
