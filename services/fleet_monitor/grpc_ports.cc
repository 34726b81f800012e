#include "services/fleet_monitor/grpc_ports.h"

#include <chrono>
#include <thread>
#include <utility>

#include "services/common/client.h"
#include "services/common/grpc_status.h"
#include "services/fleet_monitor/convert.h"
#include "spdlog/spdlog.h"

namespace forklane::services::fleet_monitor {
namespace {

namespace allocation_v1 = ::forklane::allocation::v1;

// Every call to routing and allocation has 5 s.
std::unique_ptr<grpc::ClientContext> CallContext() { return DeadlineContext(absl::Seconds(5)); }

}  // namespace

GrpcRoutingPort::GrpcRoutingPort(const map::WarehouseMap& map, std::shared_ptr<routing_v1::Routing::StubInterface> stub)
    : map_(map), stub_(std::move(stub)) {}

absl::Status GrpcRoutingPort::RegisterForklift(const std::string& forklift, map::NodeIndex node, Ticks time,
                                               double heading_deg) {
  routing_v1::RegisterForkliftRequest request;
  request.set_forklift_id(forklift);
  request.set_node(map_.node(node).id);
  request.set_time_s(TicksToSeconds(time));
  request.set_has_heading(true);
  request.set_heading_deg(heading_deg);
  routing_v1::RegisterForkliftResponse response;
  const grpc::Status s = stub_->RegisterForklift(CallContext().get(), request, &response);
  if (!s.ok()) {
    spdlog::warn("routing registration failed forklift={} code={} message=\"{}\"", forklift,
                 static_cast<int>(s.error_code()), s.error_message());
  }
  return ToAbslStatus(s);
}

absl::StatusOr<fleet::ReplanResult> GrpcRoutingPort::Replan(const fleet::ReplanQuery& query) {
  routing_v1::ReplanResponse response;
  const grpc::Status s = stub_->Replan(CallContext().get(), ReplanToProto(map_, query), &response);
  if (!s.ok()) return ToAbslStatus(s);
  return ReplanFromProto(map_, response);
}

absl::StatusOr<fleet::MissionResult> GrpcRoutingPort::PlanMission(const fleet::MissionQuery& query) {
  routing_v1::PlanMissionResponse response;
  const grpc::Status s = stub_->PlanMission(CallContext().get(), MissionToProto(map_, query), &response);
  if (!s.ok()) return ToAbslStatus(s);
  return MissionFromProto(map_, response);
}

absl::Status GrpcRoutingPort::SetSpeedFactor(const std::string& forklift, double speed_factor) {
  routing_v1::SetSpeedFactorRequest request;
  request.set_forklift_id(forklift);
  request.set_speed_factor(speed_factor);
  routing_v1::SetSpeedFactorResponse response;
  const grpc::Status s = stub_->SetSpeedFactor(CallContext().get(), request, &response);
  if (s.ok()) {
    spdlog::info("speed factor forklift={} factor={}", forklift, speed_factor);
  } else {
    spdlog::error("set speed factor failed forklift={} message=\"{}\"", forklift, s.error_message());
  }
  return ToAbslStatus(s);
}

absl::Status GrpcRoutingPort::ReleaseForklift(const std::string& forklift) {
  routing_v1::ReleaseForkliftRequest request;
  request.set_forklift_id(forklift);
  routing_v1::ReleaseForkliftResponse response;
  const grpc::Status s = stub_->ReleaseForklift(CallContext().get(), request, &response);
  if (!s.ok() && s.error_code() != grpc::StatusCode::NOT_FOUND) {  // not known there: nothing to release
    spdlog::error("release in routing failed forklift={} code={} message=\"{}\"", forklift,
                  static_cast<int>(s.error_code()), s.error_message());
  }
  return ToAbslStatus(s);
}

absl::Status GrpcRoutingPort::ParkForklift(const std::string& forklift, map::NodeIndex node, Ticks time) {
  routing_v1::ReleaseForkliftRequest request;
  request.set_forklift_id(forklift);
  request.set_park_node(map_.node(node).id);
  request.set_park_time_s(TicksToSeconds(time));
  request.set_park_for_good(true);  // a body that signed off cannot move aside
  routing_v1::ReleaseForkliftResponse response;
  return ToAbslStatus(stub_->ReleaseForklift(CallContext().get(), request, &response));
}

absl::Status GrpcRoutingPort::SetArcOpen(map::ArcIndex arc, bool open, const std::string& fault_id) {
  const common_v1::ArcRef ref = ArcToProto(map_, arc);
  grpc::Status s;
  if (open) {
    routing_v1::OpenArcRequest request;
    *request.mutable_arc() = ref;
    routing_v1::OpenArcResponse response;
    s = stub_->OpenArc(CallContext().get(), request, &response);
  } else {
    routing_v1::CloseArcRequest request;
    *request.mutable_arc() = ref;
    routing_v1::CloseArcResponse response;
    s = stub_->CloseArc(CallContext().get(), request, &response);
  }
  if (s.ok()) {
    spdlog::info("arc {} arc={}->{} fault={}", open ? "reopened" : "closed", ref.from(), ref.to(), fault_id);
  } else {
    spdlog::error("{} arc failed arc={}->{} fault={} message=\"{}\"", open ? "open" : "close", ref.from(), ref.to(),
                  fault_id, s.error_message());
  }
  return ToAbslStatus(s);
}

GrpcAllocationPort::GrpcAllocationPort(std::shared_ptr<allocation_v1::TaskAllocation::StubInterface> stub)
    : stub_(std::move(stub)) {}

absl::Status GrpcAllocationPort::ReportOrderDone(const std::string& order_id, const std::string& forklift,
                                                 Ticks time) {
  allocation_v1::ReportOrderStateRequest request;
  request.set_order_id(order_id);
  request.set_state(allocation_v1::ORDER_STATE_DONE);
  request.set_forklift_id(forklift);
  request.set_time_s(TicksToSeconds(time));
  grpc::Status s;
  for (int attempt = 0; attempt < 3; ++attempt) {
    allocation_v1::ReportOrderStateResponse response;
    s = stub_->ReportOrderState(CallContext().get(), request, &response);
    // Only a lost call is worth repeating; a refusal would be refused again.
    if (s.error_code() != grpc::StatusCode::UNAVAILABLE && s.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED) {
      break;
    }
    if (attempt < 2) std::this_thread::sleep_for(std::chrono::milliseconds(100 << attempt));
  }
  if (s.ok()) {
    spdlog::info("order done order={} forklift={}", order_id, forklift);
  } else {
    spdlog::error("order done not recorded order={} forklift={} code={} message=\"{}\"", order_id, forklift,
                  static_cast<int>(s.error_code()), s.error_message());
  }
  return ToAbslStatus(s);
}

absl::StatusOr<std::vector<std::string>> GrpcAllocationPort::ReleaseForklift(const std::string& forklift,
                                                                             Ticks time) {
  allocation_v1::ReleaseForkliftRequest request;
  request.set_forklift_id(forklift);
  request.set_time_s(TicksToSeconds(time));
  allocation_v1::ReleaseForkliftResponse response;
  const grpc::Status s = stub_->ReleaseForklift(CallContext().get(), request, &response);
  if (!s.ok()) {
    spdlog::error("release in allocation failed forklift={} code={} message=\"{}\"", forklift,
                  static_cast<int>(s.error_code()), s.error_message());
    return ToAbslStatus(s);
  }
  for (const std::string& order : response.requeued_orders()) {
    spdlog::warn("order requeued order={} from_forklift={}", order, forklift);
  }
  return std::vector<std::string>(response.requeued_orders().begin(), response.requeued_orders().end());
}

}  // namespace forklane::services::fleet_monitor
