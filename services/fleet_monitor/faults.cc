#include "services/fleet_monitor/faults.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "sim/navigation/occupancy_grid.h"

namespace forklane::services::fleet_monitor {
namespace {

absl::Status NeedsForklift(const fleet_v1::Fault& fault) {
  if (fault.forklift_id().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("fault: ", fleet_v1::FaultKind_Name(fault.kind()), " needs forklift_id"));
  }
  return absl::OkStatus();
}

absl::Status CheckPosition(const map::WarehouseMap& map, const fleet_v1::Position& p) {
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
    return absl::InvalidArgumentError("fault: position must be finite");
  }
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  for (const map::Node& n : map.nodes()) {
    min_x = std::min(min_x, n.x);
    min_y = std::min(min_y, n.y);
    max_x = std::max(max_x, n.x);
    max_y = std::max(max_y, n.y);
  }
  if (p.x() < min_x - kPositionSlackM || p.x() > max_x + kPositionSlackM || p.y() < min_y - kPositionSlackM ||
      p.y() > max_y + kPositionSlackM) {
    return absl::InvalidArgumentError(absl::StrCat("fault: position (", p.x(), ", ", p.y(), ") is outside map '",
                                                   map.name(), "' (x in [", min_x, ", ", max_x, "], y in [", min_y,
                                                   ", ", max_y, "] m, with ", kPositionSlackM, " m to spare)"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<fleet_v1::Fault> NormalizeFault(const map::WarehouseMap& map, fleet_v1::Fault fault) {
  if (!fault.id().empty()) {
    return absl::InvalidArgumentError(absl::StrCat("fault: id '", fault.id(), "' is set by the monitor, not the caller"));
  }
  switch (fault.kind()) {
    case fleet_v1::FAULT_KIND_BLOCK_ARC: {
      if (!fault.has_arc() || fault.arc().from().empty() || fault.arc().to().empty()) {
        return absl::InvalidArgumentError("fault: FAULT_KIND_BLOCK_ARC needs arc {from, to}");
      }
      const std::optional<map::NodeIndex> from = map.FindNode(fault.arc().from());
      const std::optional<map::NodeIndex> to = map.FindNode(fault.arc().to());
      if (!from || !to) {
        return absl::NotFoundError(absl::StrCat("fault: arc: node '", from ? fault.arc().to() : fault.arc().from(),
                                                "' is not in map '", map.name(), "'"));
      }
      if (!map.FindArc(*from, *to)) {
        return absl::NotFoundError(absl::StrCat("fault: arc '", fault.arc().from(), "' -> '", fault.arc().to(),
                                                "' is not in map '", map.name(), "'"));
      }
      return fault;
    }
    case fleet_v1::FAULT_KIND_OBSTACLE: {
      if (!fault.has_position()) return absl::InvalidArgumentError("fault: FAULT_KIND_OBSTACLE needs position {x, y}");
      if (absl::Status s = CheckPosition(map, fault.position()); !s.ok()) return s;
      if (fault.radius_m() == 0.0) fault.set_radius_m(kDefaultObstacleRadiusM);
      if (!(fault.radius_m() > 0.0) || !(fault.radius_m() <= 10.0)) {
        return absl::InvalidArgumentError(absl::StrCat("fault: radius_m must be in (0, 10] m, got ", fault.radius_m()));
      }
      return fault;
    }
    case fleet_v1::FAULT_KIND_STALL_FORKLIFT: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (!(fault.duration_s() > 0.0) || !std::isfinite(fault.duration_s())) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: FAULT_KIND_STALL_FORKLIFT needs duration_s > 0, got ", fault.duration_s()));
      }
      return fault;
    }
    case fleet_v1::FAULT_KIND_KILL_FORKLIFT:
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      fault.clear_position();  // the wreck's position is where the forklift stops
      return fault;
    case fleet_v1::FAULT_KIND_SLOW_FORKLIFT: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (!(fault.speed_factor() > 0.0 && fault.speed_factor() < 1.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: FAULT_KIND_SLOW_FORKLIFT needs speed_factor in (0, 1), got ", fault.speed_factor()));
      }
      return fault;
    }
    case fleet_v1::FAULT_KIND_DRAIN_BATTERY: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (fault.battery_level() == 0.0) fault.set_battery_level(kDefaultDrainLevel);
      if (fault.drain_s() == 0.0) fault.set_drain_s(kDefaultDrainSeconds);
      if (!(fault.battery_level() >= 0.0 && fault.battery_level() < 1.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: battery_level must be in [0, 1), got ", fault.battery_level()));
      }
      if (!(fault.drain_s() > 0.0) || !std::isfinite(fault.drain_s())) {
        return absl::InvalidArgumentError(absl::StrCat("fault: drain_s must be > 0, got ", fault.drain_s()));
      }
      return fault;
    }
    default:
      return absl::InvalidArgumentError(absl::StrCat("fault: kind must be one of FAULT_KIND_BLOCK_ARC, ",
                                                     "FAULT_KIND_OBSTACLE, FAULT_KIND_STALL_FORKLIFT, ",
                                                     "FAULT_KIND_KILL_FORKLIFT, FAULT_KIND_SLOW_FORKLIFT, ",
                                                     "FAULT_KIND_DRAIN_BATTERY; got ", static_cast<int>(fault.kind())));
  }
}

bool IsWorldFault(const fleet_v1::Fault& fault) {
  return fault.kind() == fleet_v1::FAULT_KIND_BLOCK_ARC || fault.kind() == fleet_v1::FAULT_KIND_OBSTACLE ||
         (fault.kind() == fleet_v1::FAULT_KIND_KILL_FORKLIFT && fault.has_position());
}

std::vector<map::ArcIndex> ArcsTouchedBy(const map::WarehouseMap& map, const fleet_v1::Fault& fault) {
  std::vector<map::ArcIndex> arcs;
  if (!IsWorldFault(fault)) return arcs;
  if (fault.kind() == fleet_v1::FAULT_KIND_BLOCK_ARC) {
    const std::optional<map::NodeIndex> from = map.FindNode(fault.arc().from());
    const std::optional<map::NodeIndex> to = map.FindNode(fault.arc().to());
    if (from && to) {
      if (const std::optional<map::ArcIndex> arc = map.FindArc(*from, *to)) arcs.push_back(*arc);
    }
    return arcs;
  }
  const double reach = fault.radius_m() + kCorridorHalfWidthM;
  for (map::ArcIndex i = 0; i < map.num_arcs(); ++i) {
    const map::Arc& arc = map.arc(i);
    const sim::Point at{fault.position().x(), fault.position().y()};
    const map::Node& a = map.node(arc.from);
    const map::Node& b = map.node(arc.to);
    if (sim::DistanceToSegment(at, {a.x, a.y}, {b.x, b.y}) < reach) {
      arcs.push_back(i);
    }
  }
  return arcs;
}

fleet_v1::Fault FaultBook::Add(fleet_v1::Fault fault, Ticks now) {
  const int64_t n = next_++;
  fault.set_id(absl::StrCat("fault-", n));
  fault.set_injected_s(TicksToSeconds(now));
  return faults_[n] = std::move(fault);
}

absl::StatusOr<fleet_v1::Fault> FaultBook::Remove(absl::string_view id) {
  int64_t n = 0;
  absl::string_view digits = id;
  if (absl::ConsumePrefix(&digits, "fault-") && absl::SimpleAtoi(digits, &n)) {
    const auto it = faults_.find(n);
    if (it != faults_.end()) {
      fleet_v1::Fault fault = std::move(it->second);
      faults_.erase(it);
      return fault;
    }
  }
  return absl::NotFoundError(absl::StrCat("fault '", id, "' is not active"));
}

fleet_v1::Fault* FaultBook::KillOf(absl::string_view forklift_id) {
  for (auto& [n, fault] : faults_) {
    if (fault.kind() == fleet_v1::FAULT_KIND_KILL_FORKLIFT && fault.forklift_id() == forklift_id) return &fault;
  }
  return nullptr;
}

std::vector<fleet_v1::Fault> FaultBook::Active() const {
  std::vector<fleet_v1::Fault> out;
  for (const auto& [n, fault] : faults_) out.push_back(fault);
  return out;
}

std::vector<fleet_v1::Fault> FaultBook::World() const {
  std::vector<fleet_v1::Fault> out;
  for (const auto& [n, fault] : faults_) {
    if (IsWorldFault(fault)) out.push_back(fault);
  }
  return out;
}

std::vector<fleet_v1::Fault> FaultBook::ExpireStalls(Ticks now) {
  std::vector<fleet_v1::Fault> out;
  for (auto it = faults_.begin(); it != faults_.end();) {
    const fleet_v1::Fault& f = it->second;
    if (f.kind() == fleet_v1::FAULT_KIND_STALL_FORKLIFT &&
        SecondsToTicks(f.injected_s() + f.duration_s()) <= now) {
      out.push_back(f);
      it = faults_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

}  // namespace forklane::services::fleet_monitor
