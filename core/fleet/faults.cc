#include "core/fleet/faults.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/map/dimensions.h"
#include "core/map/geometry.h"

namespace forklane::fleet {
namespace {

absl::Status NeedsForklift(const Fault& fault) {
  if (fault.forklift_id.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("fault: ", FaultKindName(fault.kind), " needs forklift_id"));
  }
  return absl::OkStatus();
}

absl::Status CheckPosition(const map::WarehouseMap& map, const FaultPosition& p) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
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
  if (p.x < min_x - kPositionSlackM || p.x > max_x + kPositionSlackM || p.y < min_y - kPositionSlackM ||
      p.y > max_y + kPositionSlackM) {
    return absl::InvalidArgumentError(absl::StrCat("fault: position (", p.x, ", ", p.y, ") is outside map '",
                                                   map.name(), "' (x in [", min_x, ", ", max_x, "], y in [", min_y,
                                                   ", ", max_y, "] m, with ", kPositionSlackM, " m to spare)"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::string_view FaultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kUnspecified: return "FAULT_KIND_UNSPECIFIED";
    case FaultKind::kBlockArc: return "FAULT_KIND_BLOCK_ARC";
    case FaultKind::kObstacle: return "FAULT_KIND_OBSTACLE";
    case FaultKind::kStallForklift: return "FAULT_KIND_STALL_FORKLIFT";
    case FaultKind::kKillForklift: return "FAULT_KIND_KILL_FORKLIFT";
    case FaultKind::kSlowForklift: return "FAULT_KIND_SLOW_FORKLIFT";
    case FaultKind::kDrainBattery: return "FAULT_KIND_DRAIN_BATTERY";
  }
  return "FAULT_KIND_UNSPECIFIED";
}

double WreckRadiusM() { return std::ceil(map::HalfDiagonal(map::Footprint{}) * 10.0 - 1e-9) / 10.0; }

double CorridorHalfWidthM() { return map::kCorridorWidthM / 2.0; }

absl::StatusOr<Fault> NormalizeFault(const map::WarehouseMap& map, Fault fault) {
  if (!fault.id.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("fault: id '", fault.id, "' is set by the monitor, not the caller"));
  }
  switch (fault.kind) {
    case FaultKind::kBlockArc: {
      if (fault.arc_from.empty() || fault.arc_to.empty()) {
        return absl::InvalidArgumentError("fault: FAULT_KIND_BLOCK_ARC needs arc {from, to}");
      }
      const std::optional<map::NodeIndex> from = map.FindNode(fault.arc_from);
      const std::optional<map::NodeIndex> to = map.FindNode(fault.arc_to);
      if (!from || !to) {
        return absl::NotFoundError(absl::StrCat("fault: arc: node '", from ? fault.arc_to : fault.arc_from,
                                                "' is not in map '", map.name(), "'"));
      }
      if (!map.FindArc(*from, *to)) {
        return absl::NotFoundError(absl::StrCat("fault: arc '", fault.arc_from, "' -> '", fault.arc_to,
                                                "' is not in map '", map.name(), "'"));
      }
      return fault;
    }
    case FaultKind::kObstacle: {
      if (!fault.position) return absl::InvalidArgumentError("fault: FAULT_KIND_OBSTACLE needs position {x, y}");
      if (absl::Status s = CheckPosition(map, *fault.position); !s.ok()) return s;
      if (fault.radius_m == 0.0) fault.radius_m = kDefaultObstacleRadiusM;
      if (!(fault.radius_m > 0.0) || !(fault.radius_m <= 10.0)) {
        return absl::InvalidArgumentError(absl::StrCat("fault: radius_m must be in (0, 10] m, got ", fault.radius_m));
      }
      return fault;
    }
    case FaultKind::kStallForklift: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (!(fault.duration_s > 0.0) || !std::isfinite(fault.duration_s)) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: FAULT_KIND_STALL_FORKLIFT needs duration_s > 0, got ", fault.duration_s));
      }
      return fault;
    }
    case FaultKind::kKillForklift:
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      fault.position.reset();  // the wreck's position is where the forklift stops
      return fault;
    case FaultKind::kSlowForklift: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (!(fault.speed_factor > 0.0 && fault.speed_factor < 1.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: FAULT_KIND_SLOW_FORKLIFT needs speed_factor in (0, 1), got ", fault.speed_factor));
      }
      return fault;
    }
    case FaultKind::kDrainBattery: {
      if (absl::Status s = NeedsForklift(fault); !s.ok()) return s;
      if (fault.battery_level == 0.0) fault.battery_level = kDefaultDrainLevel;
      if (fault.drain_s == 0.0) fault.drain_s = kDefaultDrainSeconds;
      if (!(fault.battery_level >= 0.0 && fault.battery_level < 1.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("fault: battery_level must be in [0, 1), got ", fault.battery_level));
      }
      if (!(fault.drain_s > 0.0) || !std::isfinite(fault.drain_s)) {
        return absl::InvalidArgumentError(absl::StrCat("fault: drain_s must be > 0, got ", fault.drain_s));
      }
      return fault;
    }
    case FaultKind::kUnspecified:
      break;
  }
  return absl::InvalidArgumentError(
      "fault: kind must be one of FAULT_KIND_BLOCK_ARC, FAULT_KIND_OBSTACLE, FAULT_KIND_STALL_FORKLIFT, "
      "FAULT_KIND_KILL_FORKLIFT, FAULT_KIND_SLOW_FORKLIFT, FAULT_KIND_DRAIN_BATTERY; got FAULT_KIND_UNSPECIFIED");
}

bool IsWorldFault(const Fault& fault) {
  return fault.kind == FaultKind::kBlockArc || fault.kind == FaultKind::kObstacle ||
         (fault.kind == FaultKind::kKillForklift && fault.position.has_value());
}

std::vector<map::ArcIndex> ArcsTouchedBy(const map::WarehouseMap& map, const Fault& fault) {
  std::vector<map::ArcIndex> arcs;
  if (!IsWorldFault(fault)) return arcs;
  if (fault.kind == FaultKind::kBlockArc) {
    const std::optional<map::NodeIndex> from = map.FindNode(fault.arc_from);
    const std::optional<map::NodeIndex> to = map.FindNode(fault.arc_to);
    if (from && to) {
      if (const std::optional<map::ArcIndex> arc = map.FindArc(*from, *to)) arcs.push_back(*arc);
    }
    return arcs;
  }
  const double reach = fault.radius_m + CorridorHalfWidthM();
  const map::Point at{fault.position->x, fault.position->y};
  for (map::ArcIndex i : map.arc_indices()) {
    const map::Arc& arc = map.arc(i);
    const map::Node& a = map.node(arc.from);
    const map::Node& b = map.node(arc.to);
    if (map::DistanceToSegment(at, {a.x, a.y}, {b.x, b.y}) < reach) arcs.push_back(i);
  }
  return arcs;
}

Fault FaultBook::Add(Fault fault, Ticks now) {
  const int64_t n = next_++;
  fault.id = absl::StrCat("fault-", n);
  fault.injected = now;
  return faults_[n] = std::move(fault);
}

absl::StatusOr<Fault> FaultBook::Remove(absl::string_view id) {
  int64_t n = 0;
  absl::string_view digits = id;
  if (absl::ConsumePrefix(&digits, "fault-") && absl::SimpleAtoi(digits, &n)) {
    const auto it = faults_.find(n);
    if (it != faults_.end()) {
      Fault fault = std::move(it->second);
      faults_.erase(it);
      return fault;
    }
  }
  return absl::NotFoundError(absl::StrCat("fault '", id, "' is not active"));
}

Fault* FaultBook::KillOf(absl::string_view forklift_id) {
  for (auto& [n, fault] : faults_) {
    if (fault.kind == FaultKind::kKillForklift && fault.forklift_id == forklift_id) return &fault;
  }
  return nullptr;
}

std::vector<Fault> FaultBook::Active() const {
  std::vector<Fault> out;
  out.reserve(faults_.size());
  for (const auto& [n, fault] : faults_) out.push_back(fault);
  return out;
}

std::vector<Fault> FaultBook::World() const {
  std::vector<Fault> out;
  for (const auto& [n, fault] : faults_) {
    if (IsWorldFault(fault)) out.push_back(fault);
  }
  return out;
}

std::vector<Fault> FaultBook::ExpireStalls(Ticks now) {
  std::vector<Fault> out;
  for (auto it = faults_.begin(); it != faults_.end();) {
    const Fault& f = it->second;
    if (f.kind == FaultKind::kStallForklift && f.injected + SecondsToTicks(f.duration_s) <= now) {
      out.push_back(f);
      it = faults_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

}  // namespace forklane::fleet
