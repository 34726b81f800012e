// -----------------------------------------------------------------------------
// File: faults.h
// -----------------------------------------------------------------------------
//
// Injected faults (docs/faults.md) as domain values: their validation, the
// arcs a fault in the world stands in, and the book of the active ones.
//
// Faults are the simulator's fault injection, not knowledge of the system:
// the fleet monitor passes a fault on to the simulated world (every forklift
// senses an obstacle or a blocked arc; a forklift's own fault goes to it
// alone) and the system learns of it only the way it would on a real floor,
// from the forklifts' reports. The one exception is a wreck: a forklift that
// died (killed, or gone silent) stays where it last reported, so the monitor
// makes it a fault of kind kKillForklift with that position, which every
// forklift then treats as an obstacle and routing avoids, until an operator
// clears it.
#ifndef FORKLANE_CORE_FLEET_FAULTS_H_
#define FORKLANE_CORE_FLEET_FAULTS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"

namespace forklane::fleet {

enum class FaultKind {
  kUnspecified,     // refused by NormalizeFault
  kBlockArc,        // `arc_from` - `arc_to` cannot be driven (both directions)
  kObstacle,        // a disc of `radius_m` at `position`
  kStallForklift,   // `forklift_id` cannot move for `duration_s`
  kKillForklift,    // `forklift_id` dies where it is (its wreck: `position`)
  kSlowForklift,    // `forklift_id` at `speed_factor` of its speed
  kDrainBattery,    // `forklift_id`'s battery falls to `battery_level` over `drain_s`
};
inline constexpr int kNumFaultKinds = 7;  // kUnspecified included
// The API's name: "FAULT_KIND_BLOCK_ARC", ... ("FAULT_KIND_UNSPECIFIED"); also
// the metrics' kind label.
absl::string_view FaultKindName(FaultKind kind);

struct FaultPosition {
  double x = 0.0;  // metres
  double y = 0.0;
};

struct Fault {
  std::string id;  // "fault-<n>", given by the FaultBook; empty before
  FaultKind kind = FaultKind::kUnspecified;
  std::string arc_from;  // kBlockArc: node ids, as the caller named them
  std::string arc_to;
  std::optional<FaultPosition> position;  // kObstacle; a wreck's, once known
  double radius_m = 0.0;                  // kObstacle (0: the default) and wrecks
  std::string forklift_id;                // the forklift faults
  double duration_s = 0.0;                // kStallForklift, > 0
  double speed_factor = 0.0;              // kSlowForklift, in (0, 1)
  double battery_level = 0.0;             // kDrainBattery, in [0, 1); 0: the default
  double drain_s = 0.0;                   // kDrainBattery; 0: the default
  Ticks injected = 0;                     // when it began (set by the FaultBook)
};

inline constexpr double kDefaultObstacleRadiusM = 0.5;
inline constexpr double kDefaultDrainLevel = 0.1;
inline constexpr double kDefaultDrainSeconds = 30.0;
// Positions more than this far outside the map's nodes are refused.
inline constexpr double kPositionSlackM = 5.0;

// The disc a wreck covers around the dead forklift's reference point: its
// body (core/map/dimensions.h) in any heading, half the diagonal rounded up
// to 0.1 m (1.2 m for the 2.0 x 1.2 m forklift).
double WreckRadiusM();
// An obstacle or wreck this far (metres, beyond its radius) from an arc's
// segment stands in that arc's corridor: half the corridor's width
// (core/map/dimensions.h), which the forklift's local planner keeps free.
double CorridorHalfWidthM();

// Checks `fault` as the API receives it (the FleetMonitor.InjectFault
// contract) against `map` and fills the defaults of its kind (radius,
// drain level and time). kInvalidArgument naming the field for an
// unspecified kind, a caller-set id, a missing field the kind needs or a
// value out of range; kNotFound for an arc or node the map lacks. Whether a
// named forklift exists is the caller's to check.
absl::StatusOr<Fault> NormalizeFault(const map::WarehouseMap& map, Fault fault);

// Whether the fault changes what every forklift senses: a blocked arc, an
// obstacle, or a wreck (a kKillForklift with its position known).
bool IsWorldFault(const Fault& fault);

// The arcs a world fault blocks or may block: a kBlockArc's arc; for an
// obstacle or a wreck, every arc whose segment passes within its radius plus
// CorridorHalfWidthM() of its position. Empty for other faults.
std::vector<map::ArcIndex> ArcsTouchedBy(const map::WarehouseMap& map, const Fault& fault);

// The active faults, by id, in the order they were added. Not thread-safe.
class FaultBook {
 public:
  // Adds a normalized fault, giving it the id "fault-<n>" and `now` as its
  // injected time; returns it as stored.
  Fault Add(Fault fault, Ticks now);
  // Removes and returns a fault; kNotFound for an unknown id.
  absl::StatusOr<Fault> Remove(absl::string_view id);
  // The active kKillForklift fault of a forklift, if any.
  Fault* KillOf(absl::string_view forklift_id);
  // Oldest first.
  std::vector<Fault> Active() const;
  size_t size() const { return faults_.size(); }
  std::vector<Fault> World() const;
  // Removes the stalls whose duration is over at `now` and returns them.
  std::vector<Fault> ExpireStalls(Ticks now);

 private:
  int64_t next_ = 1;
  std::map<int64_t, Fault> faults_;  // by number: oldest first
};

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_FAULTS_H_
