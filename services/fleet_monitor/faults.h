// Injected faults (docs/faults.md): their validation, and the fleet
// monitor's book of the active ones.
//
// Faults are the simulator's fault injection, not knowledge of the system:
// the monitor passes a fault on to the simulated world (every forklift senses
// an obstacle or a blocked arc; a forklift's own fault goes to it alone) and
// the system learns of it only the way it would on a real floor, from the
// forklifts' reports. The one exception is a wreck: a forklift that died
// (killed, or gone silent) stays where it last reported, so the monitor makes
// it a fault of kind KILL_FORKLIFT with that position, which every forklift
// then treats as an obstacle and routing avoids, until an operator clears it.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_FAULTS_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_FAULTS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/warehouse_map.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"

namespace forklane::services::fleet_monitor {

namespace fleet_v1 = ::forklane::fleet::v1;

inline constexpr double kDefaultObstacleRadiusM = 0.5;
inline constexpr double kDefaultDrainLevel = 0.1;
inline constexpr double kDefaultDrainSeconds = 30.0;
// A wreck is a disc around the dead forklift's reference point that covers
// its 2.0 x 1.2 m body in any heading (half the diagonal, 1.17 m).
inline constexpr double kWreckRadiusM = 1.2;
// An obstacle or wreck this far (metres, beyond its radius) from an arc's
// segment stands in that arc's corridor (sim/navigation: 2.4 m wide).
inline constexpr double kCorridorHalfWidthM = 1.2;
// Positions more than this far outside the map's nodes are refused.
inline constexpr double kPositionSlackM = 5.0;

// Checks `fault` as the API receives it (the FleetMonitor.InjectFault
// contract) against `map` and fills the defaults of its kind (radius,
// drain level and time). kInvalidArgument naming the field for a missing or
// unspecified kind, a caller-set id, a missing field the kind needs or a
// value out of range; kNotFound for an arc or node the map lacks. Whether a
// named forklift exists is the caller's to check.
absl::StatusOr<fleet_v1::Fault> NormalizeFault(const map::WarehouseMap& map, fleet_v1::Fault fault);

// Whether the fault changes what every forklift senses: a blocked arc, an
// obstacle, or a wreck (a KILL_FORKLIFT with its position known).
bool IsWorldFault(const fleet_v1::Fault& fault);

// The arcs a world fault blocks or may block: a BLOCK_ARC's arc; for an
// obstacle or a wreck, every arc whose segment passes within its radius plus
// kCorridorHalfWidthM of its position. Empty for other faults.
std::vector<map::ArcIndex> ArcsTouchedBy(const map::WarehouseMap& map, const fleet_v1::Fault& fault);

// The active faults, by id, in the order they were added. Not thread-safe.
class FaultBook {
 public:
  // Adds a normalized fault, giving it the id "fault-<n>" and `now` as its
  // injected time; returns it as stored.
  fleet_v1::Fault Add(fleet_v1::Fault fault, Ticks now);
  // Removes and returns a fault; kNotFound for an unknown id.
  absl::StatusOr<fleet_v1::Fault> Remove(absl::string_view id);
  // The active KILL_FORKLIFT fault of a forklift, if any.
  fleet_v1::Fault* KillOf(absl::string_view forklift_id);
  // Oldest first.
  std::vector<fleet_v1::Fault> Active() const;
  size_t size() const { return faults_.size(); }
  std::vector<fleet_v1::Fault> World() const;
  // Removes the stalls whose duration is over at `now` and returns them.
  std::vector<fleet_v1::Fault> ExpireStalls(Ticks now);

 private:
  int64_t next_ = 1;
  std::map<int64_t, fleet_v1::Fault> faults_;  // by number: oldest first
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_FAULTS_H_
