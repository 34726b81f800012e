// -----------------------------------------------------------------------------
// File: dimensions.h
// -----------------------------------------------------------------------------
//
// The physical sizes of the fleet and of the floor it drives on, defined once
// for the core, the simulator and the services: the forklift's body, the
// corridor of free floor along every arc, and the reach of a forklift's
// protective field. The simulator takes its defaults from here; the fleet
// monitor derives its distances from them. Everything is in metres.
#ifndef FORKLANE_CORE_MAP_DIMENSIONS_H_
#define FORKLANE_CORE_MAP_DIMENSIONS_H_

#include <cmath>

namespace forklane::map {

// A forklift's body: a rectangle centred on its pose (the reference point),
// `length_m` along its heading. The defaults are a counterbalanced pallet
// forklift, the body of every forklift today (sim/localization's kinematics
// and trace checks, sim/vehicle's VehicleConfig::footprint and protective
// field, the fleet monitor's wreck).
struct Footprint {
  double length_m = 2.0;  // along the heading, > 0
  double width_m = 1.2;   // across the heading, > 0
};

// Half the body's diagonal: the radius of the circle the body sweeps turning
// on the spot, so the smallest disc around its pose that covers it in any
// heading (1.17 m for the default body). The fleet monitor's wreck is such a
// disc.
inline double HalfDiagonal(const Footprint& footprint) {
  return 0.5 * std::hypot(footprint.length_m, footprint.width_m);
}

// The width of the free floor centred on every arc, the corridor in which a
// forklift drives between two nodes. On the paper warehouse (3 m aisles
// between 3 m racks) it leaves 0.3 m on each side to the racks. The default
// of sim/navigation's GridConfig::corridor_width_m (whose node discs have
// half this radius); the fleet monitor takes an obstacle within half of it
// of an arc's segment to stand in that arc.
inline constexpr double kCorridorWidthM = 2.4;

// How far, centre to centre, a forklift's protective field (its safety
// scanner) sees another forklift's body: the default of sim/vehicle's
// ProtectiveFieldConfig::range_m. The fleet monitor relays each forklift's
// body to the forklifts somewhat farther away than this.
inline constexpr double kProtectiveFieldRangeM = 12.0;

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_DIMENSIONS_H_
