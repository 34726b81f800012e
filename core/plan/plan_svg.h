// -----------------------------------------------------------------------------
// File: plan_svg.h
// -----------------------------------------------------------------------------
//
// A picture of a plan: the map's arcs and stations, each forklift's route in
// its own colour with start and end marked, and the conflicts (if any) as red
// rings. For people who would rather look than read.
#ifndef FORKLANE_CORE_PLAN_PLAN_SVG_H_
#define FORKLANE_CORE_PLAN_PLAN_SVG_H_

#include <string>
#include <vector>

#include "core/map/warehouse_map.h"
#include "core/plan/plan.h"

namespace forklane::plan {

struct SvgMark {
  double x = 0.0;
  double y = 0.0;
  std::string label;
};

// `marks` are drawn as red rings (the checker's conflict locations).
std::string PlanToSvg(const map::WarehouseMap& map, const Plan& plan,
                      const std::vector<SvgMark>& marks);

}  // namespace forklane::plan

#endif  // FORKLANE_CORE_PLAN_PLAN_SVG_H_
