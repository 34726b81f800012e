// The fleet supervisor's ports (core/fleet/ports.h) over gRPC: routing's and
// task allocation's stubs, with a deadline on every call, the retry policy
// (only a lost ReportOrderState is repeated: a refusal would be refused
// again) and the log line of each call's outcome.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_GRPC_PORTS_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_GRPC_PORTS_H_

#include <memory>
#include <string>
#include <vector>

#include "core/fleet/ports.h"
#include "core/map/warehouse_map.h"
#include "forklane/allocation/v1/allocation_service.grpc.pb.h"
#include "forklane/routing/v1/routing_service.grpc.pb.h"

namespace forklane::services::fleet_monitor {

class GrpcRoutingPort final : public fleet::RoutingPort {
 public:
  // `map` must outlive the port.
  GrpcRoutingPort(const map::WarehouseMap& map,
                  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> stub);

  absl::Status RegisterForklift(const std::string& forklift, map::NodeIndex node, Ticks time,
                                double heading_deg) override;
  absl::StatusOr<fleet::ReplanResult> Replan(const fleet::ReplanQuery& query) override;
  absl::StatusOr<fleet::MissionResult> PlanMission(const fleet::MissionQuery& query) override;
  absl::Status SetSpeedFactor(const std::string& forklift, double speed_factor) override;
  absl::Status ReleaseForklift(const std::string& forklift) override;
  absl::Status ParkForklift(const std::string& forklift, map::NodeIndex node, Ticks time) override;
  absl::Status SetArcOpen(map::ArcIndex arc, bool open, const std::string& fault_id) override;

 private:
  const map::WarehouseMap& map_;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> stub_;
};

class GrpcAllocationPort final : public fleet::AllocationPort {
 public:
  explicit GrpcAllocationPort(std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> stub);

  // Retried (three tries, 100 ms and 200 ms apart) while allocation cannot
  // be reached.
  absl::Status ReportOrderDone(const std::string& order_id, const std::string& forklift, Ticks time) override;
  absl::StatusOr<std::vector<std::string>> ReleaseForklift(const std::string& forklift, Ticks time) override;

 private:
  std::shared_ptr<::forklane::allocation::v1::TaskAllocation::StubInterface> stub_;
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_GRPC_PORTS_H_
