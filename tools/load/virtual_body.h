// -----------------------------------------------------------------------------
// File: virtual_body.h
// -----------------------------------------------------------------------------
//
// The body of one virtual forklift of forklane-load: the ideal motion of
// forklane-forklift --motion ideal (sim::RouteFollower: each route followed
// at its planned times), plus what the load test does to it:
//   * delays: a stall (the drive stands still until a time) and a slow-down
//     (the route is driven at a fraction of its planned pace until a time).
//     A delayed body runs on a "route clock" that lags the warehouse clock:
//     its pose is the follower's pose at the route clock, and its node
//     events are stamped with the warehouse times at which they really
//     happen (the lag added). A new route resets the lag (it is planned from
//     now), unless it came after its first departure: then it is driven that
//     much late (sim::RouteFollower), never jumped ahead;
//   * blocked arcs (a world fault it was told of): it stops at the node
//     before a blocked arc of its route, as the physical forklift's local
//     planner does, and reports PROBLEM_BLOCKED_ARC once for that arc and
//     route;
//   * a kill: it stops dead where it is, for good.
// Pure logic on warehouse ticks (no gRPC, no clock of its own); not
// thread-safe.
#ifndef FORKLANE_TOOLS_LOAD_VIRTUAL_BODY_H_
#define FORKLANE_TOOLS_LOAD_VIRTUAL_BODY_H_

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "sim/route_follower.h"

namespace forklane::load {

// An arc the body found blocked ahead (to report once).
struct BlockedAhead {
  map::NodeIndex from = map::kNoNode;
  map::NodeIndex to = map::kNoNode;
  std::string fault_id;
};

class VirtualBody {
 public:
  // Stands at `start` from `now`. `map` must outlive the body.
  VirtualBody(const map::WarehouseMap& map, map::NodeIndex start, double heading_deg, Ticks now);

  // Follows `route` from `now` (replacing any earlier one; the lag is reset).
  // Ignored once dead.
  void SetRoute(routing::Route route, Ticks now);
  // Stands still where it is (a Stop from the monitor).
  void Stop(Ticks now);
  // Simulates up to `now` (not going backwards).
  void Advance(Ticks now);

  // Delays: its drive stands still until `until` / runs at `factor` (0, 1]
  // of its planned pace until `until`. A later call replaces an earlier one.
  void Stall(Ticks until, Ticks now);
  void Slow(double factor, Ticks until, Ticks now);
  void EndDelays(Ticks now);
  void Kill(Ticks now);
  // A blocked arc of the world (both directions) under fault `id`, and its end.
  void BlockArc(const std::string& id, map::NodeIndex a, map::NodeIndex b);
  void ClearBlock(const std::string& id);

  const routing::Route& route() const { return follower_.route(); }
  sim::Pose pose() const;
  // The step of the route last reached (-1: none yet).
  int reached_step() const;
  // The node it last reached, on this route or before it (its start at
  // first): what its Hello names, also after a Stop, which drops the route.
  map::NodeIndex node() const;
  bool route_done() const;
  bool dead() const { return dead_; }
  // The drive as its software knows it (Progress.speed_factor, stalled_until_s).
  double speed_factor() const;
  Ticks stalled_until() const { return stalled_until_ > now_ ? stalled_until_ : 0; }
  // How late it runs now: warehouse time minus route time, plus how late
  // its route came.
  Ticks lag() const { return now_ - tau_ + follower_.lag(); }
  // The node events since the last call, at their warehouse times.
  std::vector<sim::NodeEvent> TakeEvents();
  // A blocked arc it stopped in front of, once per arc and route.
  std::optional<BlockedAhead> TakeBlockedAhead();
  // Whether the rest of its route (from the route clock on) drives arc a-b
  // in either direction.
  bool RouteAhead(map::NodeIndex a, map::NodeIndex b) const;

 private:
  // Advances the route clock by `span` warehouse ticks at `rate`, from
  // warehouse time now_ (which the caller then moves on).
  void Drive(Ticks span, double rate);
  bool Blocked(map::NodeIndex a, map::NodeIndex b, std::string* id) const;

  const map::WarehouseMap& map_;
  sim::RouteFollower follower_;
  Ticks now_ = 0;
  Ticks tau_ = 0;  // the route clock
  map::NodeIndex last_node_;  // reached before the current route
  Ticks stalled_until_ = 0;
  Ticks slow_until_ = 0;
  double slow_factor_ = 1.0;
  bool dead_ = false;
  std::optional<sim::Pose> frozen_;
  std::vector<sim::NodeEvent> events_;
  std::map<std::string, std::pair<map::NodeIndex, map::NodeIndex>> blocks_;
  std::optional<BlockedAhead> blocked_ahead_;
  int reported_block_step_ = -1;  // the step it last reported a block at (this route)
};

}  // namespace forklane::load

#endif  // FORKLANE_TOOLS_LOAD_VIRTUAL_BODY_H_
