// The conflict checker: per-forklift physics and structure checks, then a
// sweep over node and arc holds grouped by resource. It re-derives every rule
// from the plan format (core/plan/plan.h), the map and the motion model and
// shares no code with the planner. The rules are spelled out in
// docs/conflict-checker.md; the node/arc exclusion is Vivaldini et al. 2010,
// section II.B ("the forklift cannot use the same arc or node at the same
// time") with the closed/open interval semantics of the plan format.
#include "core/check/conflict_checker.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/string_view.h"

#include "core/common/time.h"

namespace forklane::check {
namespace {

// Rounding slack of the physics checks: a plan file has 1 ms resolution.
constexpr Ticks kToleranceTicks = 1;
// Headings closer than this count as "no turn" for CheckReport::turns.
constexpr double kTurnThresholdDeg = 1.0;

// One forklift holding one resource (a node or an arc: `Index` is
// map::NodeIndex or map::ArcIndex) from `lo` to `hi`, in ticks. Whether the
// interval is closed or open depends on the resource kind (see FindOverlaps).
template <typename Index>
struct Hold {
  Index resource{};  // the node or the arc
  int forklift = 0;  // index into plan.forklifts
  Ticks lo = 0;
  Ticks hi = 0;
};
using NodeHold = Hold<map::NodeIndex>;
using ArcHold = Hold<map::ArcIndex>;
// Arc holds are open intervals, node holds closed ones.
template <typename Index>
inline constexpr bool kOpenHolds = std::is_same_v<Index, map::ArcIndex>;

// "36", "36.5", "1234.567": exact, since ticks are whole milliseconds.
std::string FormatSeconds(Ticks ticks) {
  const Ticks whole = ticks / kTicksPerSecond;
  const Ticks millis = std::llabs(ticks % kTicksPerSecond);
  std::string text = absl::StrCat(ticks < 0 && whole == 0 ? "-" : "", whole);
  if (millis == 0) return text;
  std::string fraction = absl::StrCat(millis + 1000).substr(1);  // zero-padded
  while (fraction.back() == '0') fraction.pop_back();
  return absl::StrCat(text, ".", fraction);
}

// Seconds (a duration derived from physics) as shown in messages.
std::string FormatDuration(double seconds) {
  return FormatSeconds(std::llround(seconds * kTicksPerSecond));
}

std::string ArcName(const map::WarehouseMap& map, map::ArcIndex arc) {
  const map::Arc& a = map.arc(arc);
  return absl::StrCat(map.node(a.from).id, "--", map.node(a.to).id);
}

// Checks one forklift's waypoints (rules 1-4 of docs/conflict-checker.md) and
// appends its node and arc holds.
class ForkliftChecker {
 public:
  ForkliftChecker(const map::WarehouseMap& map, const map::MotionModel& motion,
                  const plan::ForkliftPlan& forklift, int forklift_index, CheckReport* report)
      : map_(map),
        motion_(motion),
        forklift_(forklift),
        forklift_index_(forklift_index),
        report_(report),
        margin_(SecondsToTicks(motion.safety_margin_seconds)) {}

  void Run(std::vector<NodeHold>* node_holds, std::vector<ArcHold>* arc_holds) {
    ReadWaypoints();
    const size_t n = forklift_.waypoints.size();
    for (size_t k = 0; k + 1 < n; ++k) CheckLeg(k, arc_holds);
    for (size_t k = 0; k < n; ++k) {
      if (!nodes_[k]) continue;
      const bool last = k + 1 == n;
      const Ticks parked_until =
          forklift_.removed_at ? std::max(arrive_[k], SecondsToTicks(*forklift_.removed_at)) : kForever;
      node_holds->push_back(NodeHold{*nodes_[k], forklift_index_, arrive_[k],
                                     last ? parked_until : depart_[k] + margin_});
      CheckStay(k);
    }
  }

 private:
  const plan::Waypoint& waypoint(size_t k) const { return forklift_.waypoints[k]; }

  void Report(ProblemKind kind, std::string resource, Ticks start, Ticks end, double x, double y,
              std::string message) {
    report_->problems.push_back(Problem{kind, forklift_.id, "", std::move(resource),
                                        TicksToSeconds(start), TicksToSeconds(end), x, y,
                                        std::move(message)});
  }

  // "forklift F1 waypoints[3] (node 'n7')"
  std::string Where(size_t k) const {
    return absl::StrCat("forklift ", forklift_.id, " waypoints[", k, "] (node '",
                        waypoint(k).node, "')");
  }

  // "forklift F1 waypoints[3] -> [4]"
  std::string Legs(size_t k) const {
    return absl::StrCat("forklift ", forklift_.id, " waypoints[", k, "] -> [", k + 1, "]");
  }

  // Rule 1: nodes exist, times go forward.
  void ReadWaypoints() {
    const size_t n = forklift_.waypoints.size();
    nodes_.resize(n);
    arrive_.resize(n);
    depart_.resize(n);
    for (size_t k = 0; k < n; ++k) {
      const plan::Waypoint& wp = waypoint(k);
      arrive_[k] = SecondsToTicks(wp.arrive);
      depart_[k] = SecondsToTicks(wp.depart);
      nodes_[k] = map_.FindNode(wp.node);
      if (!nodes_[k]) {
        Report(ProblemKind::kUnknownNode, wp.node, arrive_[k], depart_[k], wp.x, wp.y,
               absl::StrCat("forklift ", forklift_.id, " waypoints[", k, "] names unknown node '",
                            wp.node, "'"));
      }
      if (depart_[k] < arrive_[k]) {
        Report(ProblemKind::kBadTimes, wp.node, depart_[k], arrive_[k], wp.x, wp.y,
               absl::StrCat(Where(k), " departs at ", FormatSeconds(depart_[k]),
                            " s, before it arrives at ", FormatSeconds(arrive_[k]), " s"));
      }
      if (k > 0 && arrive_[k] < depart_[k - 1]) {
        Report(ProblemKind::kBadTimes, wp.node, arrive_[k], depart_[k - 1], wp.x, wp.y,
               absl::StrCat(Where(k), " arrives at ", FormatSeconds(arrive_[k]),
                            " s, before waypoints[", k - 1, "] departs at ",
                            FormatSeconds(depart_[k - 1]), " s"));
      }
    }
  }

  // Heading of travel from waypoint k to k+1, when both nodes are known and
  // distinct.
  std::optional<double> LegHeading(size_t k) const {
    if (!nodes_[k] || !nodes_[k + 1] || *nodes_[k] == *nodes_[k + 1]) return std::nullopt;
    return map::HeadingDeg(map_.node(*nodes_[k]), map_.node(*nodes_[k + 1]));
  }

  // Rule 2: the leg k -> k+1 follows an arc, the right way, not too fast.
  void CheckLeg(size_t k, std::vector<ArcHold>* arc_holds) {
    if (!nodes_[k] || !nodes_[k + 1]) return;
    const map::NodeIndex a = *nodes_[k];
    const map::NodeIndex b = *nodes_[k + 1];
    const map::Node& node_a = map_.node(a);
    const map::Node& node_b = map_.node(b);
    if (a == b) {
      Report(ProblemKind::kNoSuchArc, node_a.id, depart_[k], arrive_[k + 1], node_a.x, node_a.y,
             absl::StrCat(Legs(k), ": waypoint repeats node '", node_a.id, "'"));
      return;
    }
    const double mid_x = (node_a.x + node_b.x) / 2.0;
    const double mid_y = (node_a.y + node_b.y) / 2.0;
    const std::optional<map::ArcIndex> arc_index = map_.FindArc(a, b);
    if (!arc_index) {
      Report(ProblemKind::kNoSuchArc, absl::StrCat(node_a.id, "--", node_b.id), depart_[k],
             arrive_[k + 1], mid_x, mid_y,
             absl::StrCat(Legs(k), ": no arc joins '", node_a.id, "' and '", node_b.id, "'"));
      return;
    }
    const map::Arc& arc = map_.arc(*arc_index);
    arc_holds->push_back(
        ArcHold{*arc_index, forklift_index_, depart_[k], arrive_[k + 1] + margin_});
    if (!map_.CanTraverse(*arc_index, a)) {
      const std::string name = ArcName(map_, *arc_index);
      Report(ProblemKind::kWrongWay, name, depart_[k], arrive_[k + 1], mid_x, mid_y,
             absl::StrCat(Legs(k), " drives one-way arc ", name, " from '", node_a.id, "' to '",
                          node_b.id, "', against its direction"));
    }
    if (arrive_[k + 1] < depart_[k]) return;  // already a kBadTimes
    double speed = motion_.max_speed_mps;
    if (arc.speed_limit) speed = std::min(speed, *arc.speed_limit);
    const double min_seconds = arc.length / speed;
    const Ticks travel = arrive_[k + 1] - depart_[k];
    if (static_cast<double>(travel + kToleranceTicks) < min_seconds * kTicksPerSecond - 1e-6) {
      const std::string name = ArcName(map_, *arc_index);
      Report(ProblemKind::kTooFast, name, depart_[k], arrive_[k + 1], mid_x, mid_y,
             absl::StrCat(Legs(k), " drives arc ", name, " (", arc.length, " m, at most ", speed,
                          " m/s) in ", FormatSeconds(travel), " s; it needs at least ",
                          FormatDuration(min_seconds), " s"));
    }
  }

  // Rules 3 and 4: the stay at waypoint k covers its turns and its service;
  // counts the turns.
  void CheckStay(size_t k) {
    const plan::Waypoint& wp = waypoint(k);
    const map::Node& node = map_.node(*nodes_[k]);
    const size_t n = forklift_.waypoints.size();

    // The headings the forklift must face here, in order. An absent incoming
    // heading (the first waypoint without initial_heading_deg, or a previous
    // leg that is not a real move) is free: the first turn costs nothing.
    std::vector<double> headings;
    const std::optional<double> incoming =
        k == 0 ? forklift_.initial_heading_deg : LegHeading(k - 1);
    if (incoming) headings.push_back(*incoming);

    double service_seconds = 0.0;
    absl::string_view service_name;
    if (wp.action == plan::Action::kLoad || wp.action == plan::Action::kUnload) {
      const bool load = wp.action == plan::Action::kLoad;
      service_seconds = load ? motion_.load_seconds : motion_.unload_seconds;
      service_name = load ? "loading" : "unloading";
      const map::Station* station = map_.FindStation(wp.station);
      if (station == nullptr) {
        Report(ProblemKind::kUnknownNode, node.id, arrive_[k], depart_[k], node.x, node.y,
               absl::StrCat(Where(k), " is ", service_name, " at unknown station '", wp.station,
                            "'"));
      } else if (station->node != *nodes_[k]) {
        Report(ProblemKind::kUnknownNode, node.id, arrive_[k], depart_[k], node.x, node.y,
               absl::StrCat(Where(k), " is ", service_name, " at station '", wp.station,
                            "', which is on node '", map_.node(station->node).id, "'"));
      } else if (station->heading_deg) {
        headings.push_back(*station->heading_deg);
      }
    }

    if (k + 1 < n) {
      if (const std::optional<double> outgoing = LegHeading(k)) headings.push_back(*outgoing);
    }

    double turn_degrees = 0.0;
    for (size_t i = 1; i < headings.size(); ++i) {
      const double delta = map::HeadingDeltaDeg(headings[i - 1], headings[i]);
      if (delta > kTurnThresholdDeg) ++report_->turns;
      turn_degrees += delta;
    }
    if (depart_[k] < arrive_[k]) return;  // already a kBadTimes
    const double turn_seconds =
        motion_.turns_are_free() ? 0.0 : turn_degrees / motion_.turn_rate_dps;
    const double required = turn_seconds + service_seconds;
    const Ticks stay = depart_[k] - arrive_[k];
    if (static_cast<double>(stay + kToleranceTicks) < required * kTicksPerSecond - 1e-6) {
      std::vector<std::string> needs;
      if (turn_degrees > 0.0) needs.push_back(absl::StrCat("turning ", turn_degrees, " deg"));
      if (!service_name.empty()) {
        needs.push_back(absl::StrCat(FormatDuration(service_seconds), " s of ", service_name));
      }
      const std::string why = absl::StrJoin(needs, " and ");
      Report(ProblemKind::kTooShortStay, node.id, arrive_[k], depart_[k], node.x, node.y,
             absl::StrCat(Where(k), " stays ", FormatSeconds(stay), " s, but ", why, " take ",
                          FormatDuration(required), " s"));
    }
  }

  const map::WarehouseMap& map_;
  const map::MotionModel& motion_;
  const plan::ForkliftPlan& forklift_;
  const int forklift_index_;
  CheckReport* report_;
  const Ticks margin_;
  std::vector<std::optional<map::NodeIndex>> nodes_;
  std::vector<Ticks> arrive_;
  std::vector<Ticks> depart_;
};

// Reports that `first` and `second` (which started no earlier) overlap.
template <typename Index>
Problem Overlap(const map::WarehouseMap& map, const plan::Plan& plan, const Hold<Index>& first,
                const Hold<Index>& second) {
  constexpr bool open = kOpenHolds<Index>;
  const Ticks end = std::min(first.hi, second.hi);
  Problem problem;
  problem.kind = open ? ProblemKind::kArcOverlap : ProblemKind::kNodeOverlap;
  problem.forklift = plan.forklifts[static_cast<size_t>(first.forklift)].id;
  problem.other_forklift = plan.forklifts[static_cast<size_t>(second.forklift)].id;
  problem.start = TicksToSeconds(second.lo);
  problem.end = TicksToSeconds(end);
  std::string what;
  if constexpr (open) {
    const map::Arc& arc = map.arc(second.resource);
    problem.resource = ArcName(map, second.resource);
    problem.x = (map.node(arc.from).x + map.node(arc.to).x) / 2.0;
    problem.y = (map.node(arc.from).y + map.node(arc.to).y) / 2.0;
    what = absl::StrCat("arc ", problem.resource);
  } else {
    const map::Node& node = map.node(second.resource);
    problem.resource = node.id;
    problem.x = node.x;
    problem.y = node.y;
    what = absl::StrCat("node ", node.id);
  }
  const std::string when =
      end >= kForever ? absl::StrCat("from ", FormatSeconds(second.lo), " s on")
                      : absl::StrCat("during ", open ? "(" : "[", FormatSeconds(second.lo), ", ",
                                     FormatSeconds(end), open ? ")" : "]", " s");
  problem.message = absl::StrCat("forklifts ", problem.forklift, " and ", problem.other_forklift,
                                 " both hold ", what, " ", when);
  return problem;
}

// Rule 5: reports every pair of holds of different forklifts on one resource
// whose intervals intersect. Node holds are closed intervals [lo, hi], arc
// holds open intervals (lo, hi); `num_resources` is the number of nodes or
// arcs.
//
// The holds are bucketed by resource (a counting sort). In each bucket, each
// forklift's own holds are first merged into maximal runs (a forklift never
// conflicts with itself, and this gives one problem per overlapping run).
// Then the runs are swept in order of start, keeping the runs still active at
// the current start: a run overlaps exactly the active runs, because they
// started no later and end no earlier than it starts. Runs of one forklift
// never overlap, so every active run belongs to another forklift.
// O(h log b + p) for h holds, buckets of at most b holds and p overlaps.
template <typename Index>
void FindOverlaps(const map::WarehouseMap& map, const plan::Plan& plan, int num_resources,
                  const std::vector<Hold<Index>>& holds, CheckReport* report) {
  constexpr bool open = kOpenHolds<Index>;
  // Before `next` starts, `held` has ended (for good: later runs start later).
  const auto ended_before = [](const Hold<Index>& held, const Hold<Index>& next) {
    return open ? held.hi <= next.lo : held.hi < next.lo;
  };
  // Empty intervals (from bad times, already reported) hold nothing.
  const auto empty = [](const Hold<Index>& h) { return open ? h.lo >= h.hi : h.lo > h.hi; };

  std::vector<size_t> bucket_start(static_cast<size_t>(num_resources) + 1, 0);
  for (const Hold<Index>& h : holds) {
    if (!empty(h)) ++bucket_start[h.resource.index() + 1];
  }
  for (size_t r = 0; r < static_cast<size_t>(num_resources); ++r) {
    bucket_start[r + 1] += bucket_start[r];
  }
  std::vector<Hold<Index>> bucketed(bucket_start.back());
  std::vector<size_t> fill(bucket_start.begin(), bucket_start.end() - 1);
  for (const Hold<Index>& h : holds) {
    if (!empty(h)) bucketed[fill[h.resource.index()]++] = h;
  }

  std::vector<Hold<Index>> active;
  for (size_t r = 0; r < static_cast<size_t>(num_resources); ++r) {
    const auto begin = bucketed.begin() + static_cast<std::ptrdiff_t>(bucket_start[r]);
    auto end = bucketed.begin() + static_cast<std::ptrdiff_t>(bucket_start[r + 1]);
    if (end - begin < 2) continue;
    std::sort(begin, end, [](const Hold<Index>& a, const Hold<Index>& b) {
      return std::tie(a.forklift, a.lo, a.hi) < std::tie(b.forklift, b.lo, b.hi);
    });
    auto last = begin;  // merge in place: the runs are [begin, last]
    for (auto it = begin + 1; it != end; ++it) {
      if (it->forklift == last->forklift && !ended_before(*last, *it)) {
        last->hi = std::max(last->hi, it->hi);
      } else {
        *++last = *it;
      }
    }
    end = last + 1;
    std::sort(begin, end, [](const Hold<Index>& a, const Hold<Index>& b) {
      return std::tie(a.lo, a.forklift) < std::tie(b.lo, b.forklift);
    });
    active.clear();
    for (auto run = begin; run != end; ++run) {
      std::erase_if(active, [&](const Hold<Index>& held) { return ended_before(held, *run); });
      for (const Hold<Index>& held : active) {
        report->problems.push_back(Overlap(map, plan, held, *run));
      }
      active.push_back(*run);
    }
  }
}

}  // namespace

absl::string_view ProblemKindName(ProblemKind kind) {
  switch (kind) {
    case ProblemKind::kNodeOverlap: return "node_overlap";
    case ProblemKind::kArcOverlap: return "arc_overlap";
    case ProblemKind::kUnknownNode: return "unknown_node";
    case ProblemKind::kNoSuchArc: return "no_such_arc";
    case ProblemKind::kWrongWay: return "wrong_way";
    case ProblemKind::kTooFast: return "too_fast";
    case ProblemKind::kTooShortStay: return "too_short_stay";
    case ProblemKind::kBadTimes: return "bad_times";
  }
  return "unknown";
}

int CheckReport::conflicts() const {
  return static_cast<int>(std::count_if(problems.begin(), problems.end(), [](const Problem& p) {
    return p.kind == ProblemKind::kNodeOverlap || p.kind == ProblemKind::kArcOverlap;
  }));
}

CheckReport CheckPlan(const map::WarehouseMap& map, const map::MotionModel& motion,
                      const plan::Plan& plan) {
  CheckReport report;
  size_t waypoints = 0;
  for (const plan::ForkliftPlan& forklift : plan.forklifts) waypoints += forklift.waypoints.size();
  std::vector<NodeHold> node_holds;
  std::vector<ArcHold> arc_holds;
  node_holds.reserve(waypoints);
  arc_holds.reserve(waypoints);
  for (size_t i = 0; i < plan.forklifts.size(); ++i) {
    const plan::ForkliftPlan& forklift = plan.forklifts[i];
    if (forklift.failure) continue;
    ForkliftChecker(map, motion, forklift, static_cast<int>(i), &report)
        .Run(&node_holds, &arc_holds);
  }
  FindOverlaps(map, plan, map.num_nodes(), node_holds, &report);  // closed intervals
  FindOverlaps(map, plan, map.num_arcs(), arc_holds, &report);    // open intervals
  // Generation order is deterministic, so a stable sort makes the result so.
  std::stable_sort(report.problems.begin(), report.problems.end(),
                   [](const Problem& a, const Problem& b) {
                     return std::tie(a.start, a.kind, a.forklift, a.other_forklift, a.resource) <
                            std::tie(b.start, b.kind, b.forklift, b.other_forklift, b.resource);
                   });
  return report;
}

}  // namespace forklane::check
