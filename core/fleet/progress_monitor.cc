#include "core/fleet/progress_monitor.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace forklane::fleet {
namespace {

std::string Seconds(Ticks ticks) { return absl::StrFormat("%.3f s", TicksToSeconds(ticks)); }

Decision Simple(TaskStatus status, std::string reason) {
  Decision d;
  d.status = status;
  d.reason = std::move(reason);
  return d;
}

}  // namespace

int PaperStatusCode(TaskStatus status) {
  switch (status) {
    case TaskStatus::kOk:
    case TaskStatus::kDone:
      return 0;
    case TaskStatus::kReroute:
      return 1;
    case TaskStatus::kOperator:
      return 2;
  }
  return 2;
}

absl::string_view TaskStatusName(TaskStatus status) {
  switch (status) {
    case TaskStatus::kOk:
      return "ok";
    case TaskStatus::kDone:
      return "done";
    case TaskStatus::kReroute:
      return "reroute";
    case TaskStatus::kOperator:
      return "operator";
  }
  return "operator";
}

absl::string_view ForkliftStateName(ForkliftState state) {
  switch (state) {
    case ForkliftState::kIdle:
      return "idle";
    case ForkliftState::kMoving:
      return "moving";
    case ForkliftState::kRerouting:
      return "rerouting";
    case ForkliftState::kOutOfService:
      return "out_of_service";
  }
  return "out_of_service";
}

ProgressMonitor::ProgressMonitor(const map::WarehouseMap& map, MonitorConfig config)
    : map_(map), config_(config) {}

absl::Status ProgressMonitor::Register(absl::string_view forklift, Ticks now) {
  if (forklift.empty()) return absl::InvalidArgumentError("forklift id is empty");
  auto it = forklifts_.find(forklift);
  if (it != forklifts_.end() && it->second.state != ForkliftState::kOutOfService) {
    return absl::AlreadyExistsError(absl::StrCat("forklift '", forklift, "' is already registered"));
  }
  Forklift fresh;
  fresh.last_seen = now;
  fresh.heard = now;
  forklifts_.insert_or_assign(std::string(forklift), std::move(fresh));
  return absl::OkStatus();
}

absl::Status ProgressMonitor::AssignRoute(absl::string_view forklift, routing::Route route) {
  auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) {
    return absl::NotFoundError(absl::StrCat("unknown forklift '", forklift, "'"));
  }
  Forklift& f = it->second;
  if (f.state == ForkliftState::kOutOfService) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", forklift, "' is out of service"));
  }
  if (route.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("forklift '", forklift, "': route has no steps"));
  }
  for (size_t k = 0; k < route.steps.size(); ++k) {
    const map::NodeIndex node = route.steps[k].node;
    if (!map_.Contains(node)) {
      return absl::InvalidArgumentError(absl::StrCat("forklift '", forklift, "': route steps[", k,
                                                     "] names node index ", node.value(),
                                                     ", outside map '", map_.name(), "' (",
                                                     map_.num_nodes(), " nodes)"));
    }
  }
  f.route = std::move(route);
  f.reached = 0;
  f.state = ForkliftState::kMoving;
  return absl::OkStatus();
}

absl::Status ProgressMonitor::CheckReport(absl::string_view forklift, const Forklift& f,
                                          const ProgressReport& report) const {
  const std::string who = absl::StrCat("forklift '", forklift, "': report at ", Seconds(report.time));
  if (report.time < f.last_seen) {
    return absl::InvalidArgumentError(
        absl::StrCat(who, " is older than its last report or registration at ", Seconds(f.last_seen)));
  }
  if (!std::isfinite(report.x) || !std::isfinite(report.y)) {
    return absl::InvalidArgumentError(
        absl::StrCat(who, ": position (", report.x, ", ", report.y, ") is not finite"));
  }
  auto off_map = [&](map::NodeIndex n) { return !map_.Contains(n); };
  if (report.reached_node && off_map(*report.reached_node)) {
    return absl::InvalidArgumentError(absl::StrCat(who, ": reached node index ",
                                                   report.reached_node->value(),
                                                   " is outside map '", map_.name(), "' (",
                                                   map_.num_nodes(), " nodes)"));
  }
  if (report.problem == Problem::kBlockedArc) {
    if (off_map(report.arc_from) || off_map(report.arc_to) ||
        !map_.FindArc(report.arc_from, report.arc_to)) {
      return absl::InvalidArgumentError(absl::StrCat(who, ": blocked arc ", report.arc_from.value(),
                                                     " -> ", report.arc_to.value(),
                                                     " is not an arc of map '",
                                                     map_.name(), "'"));
    }
  }
  return absl::OkStatus();
}

void ProgressMonitor::Advance(Forklift& f, const ProgressReport& report) const {
  const std::vector<routing::RouteStep>& steps = f.route.steps;
  size_t target = f.reached;
  // Naming the node it already stands on is no progress (a route that comes
  // back to its start, as to a depot, must not jump to its end).
  if (report.reached_node && *report.reached_node != steps[f.reached].node) {
    for (size_t k = f.reached + 1; k < steps.size(); ++k) {
      if (steps[k].node == *report.reached_node) {
        target = k;
        break;
      }
    }
  } else if (f.reached + 1 < steps.size()) {
    const map::Node& next = map_.node(steps[f.reached + 1].node);
    if (std::hypot(report.x - next.x, report.y - next.y) <= config_.position_tolerance_m) {
      target = f.reached + 1;
    }
  }
  if (target == f.reached) return;
  f.heading_deg = map::HeadingDeg(map_.node(steps[target - 1].node), map_.node(steps[target].node));
  f.reached = target;
}

int ProgressMonitor::NextStop(const Forklift& f) const {
  const std::vector<size_t>& ends = f.route.leg_ends;
  for (size_t i = 0; i < ends.size(); ++i) {
    if (ends[i] > f.reached) return f.route.first_stop + static_cast<int>(i);
  }
  return f.route.first_stop + static_cast<int>(ends.size());
}

Decision ProgressMonitor::Reroute(const Forklift& f, std::string reason,
                                  std::optional<map::ArcIndex> faulty_arc) const {
  Decision d = Simple(TaskStatus::kReroute, std::move(reason));
  d.replan_from = f.route.steps[f.reached].node;
  d.next_stop = NextStop(f);
  d.heading_deg = f.heading_deg;
  d.faulty_arc = faulty_arc;
  return d;
}

double ProgressMonitor::LatenessSeconds(const Forklift& f) const {
  if (f.route.empty() || f.reached + 1 >= f.route.steps.size()) return 0.0;
  const Ticks late = f.last_seen - f.route.steps[f.reached + 1].arrive;
  return late > 0 ? TicksToSeconds(late) : 0.0;
}

absl::StatusOr<Decision> ProgressMonitor::Report(absl::string_view forklift,
                                                 const ProgressReport& report) {
  auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) {
    return absl::NotFoundError(absl::StrCat("unknown forklift '", forklift, "'"));
  }
  Forklift& f = it->second;
  if (f.state == ForkliftState::kOutOfService) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", forklift, "' is out of service"));
  }
  if (absl::Status s = CheckReport(forklift, f, report); !s.ok()) return s;
  f.last_seen = report.time;
  f.position = Position{report.x, report.y};

  if (report.problem == Problem::kFault) {
    f.state = ForkliftState::kOutOfService;
    f.route = {};
    return Simple(TaskStatus::kOperator,
                  absl::StrCat("forklift '", forklift, "' reported a fault at (", report.x, ", ",
                               report.y, ")"));
  }
  if (f.route.empty()) return Simple(TaskStatus::kOk, "idle");

  Advance(f, report);
  const bool at_last = f.reached + 1 == f.route.steps.size();
  // At the last step the task is done once its service (the unload) is over.
  if (report.mission_done || (at_last && report.time >= f.route.steps.back().depart)) {
    const std::string& last = map_.node(f.route.steps[f.reached].node).id;
    f.route = {};
    f.reached = 0;
    f.state = ForkliftState::kIdle;
    return Simple(TaskStatus::kDone, absl::StrCat("mission finished at node ", last));
  }
  if (at_last) return Simple(TaskStatus::kOk, "serving the last stop");
  if (f.state == ForkliftState::kRerouting) return Simple(TaskStatus::kOk, "reroute requested");

  const routing::RouteStep& from = f.route.steps[f.reached];
  const routing::RouteStep& next = f.route.steps[f.reached + 1];
  std::optional<Decision> reroute;
  switch (report.problem) {
    case Problem::kBlockedArc:
      reroute = Reroute(f,
                        absl::StrCat("arc ", map_.node(report.arc_from).id, " -> ",
                                     map_.node(report.arc_to).id, " blocked"),
                        map_.FindArc(report.arc_from, report.arc_to));
      break;
    case Problem::kObstacle:
      reroute = Reroute(f,
                        absl::StrCat("obstacle on arc ", map_.node(from.node).id, " -> ",
                                     map_.node(next.node).id),
                        map_.FindArc(from.node, next.node));
      break;
    case Problem::kExceededTime:
      reroute = Reroute(f, "the forklift exceeded its time", std::nullopt);
      break;
    case Problem::kNone:
    case Problem::kFault:
      break;
  }
  if (!reroute && report.time > next.arrive + config_.lateness_tolerance) {
    reroute = Reroute(f,
                      absl::StrFormat("late by %.3f s at node %s",
                                      TicksToSeconds(report.time - next.arrive),
                                      map_.node(next.node).id),
                      std::nullopt);
  }
  if (!reroute) return Simple(TaskStatus::kOk, "on time");
  f.state = ForkliftState::kRerouting;
  return *std::move(reroute);
}

void ProgressMonitor::Heard(absl::string_view forklift, Ticks now) {
  const auto it = forklifts_.find(forklift);
  if (it != forklifts_.end()) it->second.heard = std::max(it->second.heard, now);
}

std::vector<ForkliftDecision> ProgressMonitor::CheckSilence(Ticks now, const absl::flat_hash_set<std::string>& busy) {
  std::vector<ForkliftDecision> silent;
  for (auto& [id, f] : forklifts_) {
    if (f.state == ForkliftState::kOutOfService || busy.contains(id)) continue;
    const Ticks since = std::max(f.last_seen, f.heard);
    if (now - since <= config_.silence_timeout) continue;
    f.state = ForkliftState::kOutOfService;
    f.route = {};
    silent.push_back({id, Simple(TaskStatus::kOperator,
                                 absl::StrCat("forklift '", id, "' silent for ", Seconds(now - since)))});
  }
  std::sort(silent.begin(), silent.end(),
            [](const ForkliftDecision& a, const ForkliftDecision& b) { return a.forklift < b.forklift; });
  return silent;
}

absl::StatusOr<Decision> ProgressMonitor::RequestReroute(absl::string_view forklift, std::string reason) {
  const auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) return absl::NotFoundError(absl::StrCat("unknown forklift '", forklift, "'"));
  Forklift& f = it->second;
  if (f.state == ForkliftState::kOutOfService || f.route.empty()) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", forklift, "' has no route to reroute"));
  }
  f.state = ForkliftState::kRerouting;
  return Reroute(f, std::move(reason), std::nullopt);
}

absl::StatusOr<Decision> ProgressMonitor::TakeOutOfService(absl::string_view forklift, std::string reason) {
  const auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) return absl::NotFoundError(absl::StrCat("unknown forklift '", forklift, "'"));
  Forklift& f = it->second;
  if (f.state == ForkliftState::kOutOfService) {
    return absl::FailedPreconditionError(absl::StrCat("forklift '", forklift, "' is already out of service"));
  }
  f.state = ForkliftState::kOutOfService;
  f.route = {};
  f.reached = 0;
  return Simple(TaskStatus::kOperator, std::move(reason));
}

absl::Status ProgressMonitor::Remove(absl::string_view forklift) {
  if (forklifts_.erase(forklift) == 0) {
    return absl::NotFoundError(absl::StrCat("unknown forklift '", forklift, "'"));
  }
  return absl::OkStatus();
}

ForkliftSnapshot ProgressMonitor::SnapshotFor(const std::string& id, const Forklift& f) const {
  ForkliftSnapshot s;
  s.id = id;
  s.state = f.state;
  s.position = f.position;
  s.last_seen = f.last_seen;
  s.next_step = f.reached + 1 < f.route.steps.size() ? static_cast<int>(f.reached + 1) : -1;
  s.lateness_s = LatenessSeconds(f);
  return s;
}

std::vector<ForkliftSnapshot> ProgressMonitor::Snapshot() const {
  std::vector<ForkliftSnapshot> out;
  out.reserve(forklifts_.size());
  for (const auto& [id, f] : forklifts_) out.push_back(SnapshotFor(id, f));
  std::sort(out.begin(), out.end(),
            [](const ForkliftSnapshot& a, const ForkliftSnapshot& b) { return a.id < b.id; });
  return out;
}

std::array<int, 4> ProgressMonitor::CountByState() const {
  std::array<int, 4> counts{};
  for (const auto& [id, f] : forklifts_) ++counts[static_cast<size_t>(f.state)];
  return counts;
}

std::optional<ForkliftState> ProgressMonitor::StateOf(absl::string_view forklift) const {
  const auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) return std::nullopt;
  return it->second.state;
}

std::optional<ForkliftSnapshot> ProgressMonitor::SnapshotOf(absl::string_view forklift) const {
  const auto it = forklifts_.find(forklift);
  if (it == forklifts_.end()) return std::nullopt;
  return SnapshotFor(it->first, it->second);
}

}  // namespace forklane::fleet
