// -----------------------------------------------------------------------------
// File: protective_field.h
// -----------------------------------------------------------------------------
//
// The protective field of a forklift's safety scanner: the stretch of aisle
// ahead of its body in which another forklift's body makes it brake. Routing
// keeps forklifts apart in time; the field is what keeps two bodies apart when
// the plan and the floor disagree (a forklift ahead that stalls or slows down
// while another one follows it). docs/vehicle.md, "Protective field".
//
// The forklift senses other bodies as poses stamped with the time they were
// taken and the speed they then had (in the simulator, the poses the other
// forklifts report, relayed by the fleet monitor). A pose is carried forward
// along its heading at that speed for at most `max_extrapolation_s`, so that
// a stale one neither lags far behind a moving body nor runs away from a
// stopped one.
#ifndef FORKLANE_SIM_VEHICLE_PROTECTIVE_FIELD_H_
#define FORKLANE_SIM_VEHICLE_PROTECTIVE_FIELD_H_

#include <string>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/common/time.h"
#include "core/map/dimensions.h"
#include "sim/localization/kinematics.h"

namespace forklane::sim {

// Another forklift's body as last sensed.
struct OtherBody {
  std::string id;
  Pose2D pose;
  double speed_mps = 0.0;  // along its heading, >= 0 forward
  Ticks time = 0;          // when the pose was taken
  Footprint footprint;
};

struct ProtectiveFieldConfig {
  bool enabled = true;
  double clearance_m = 0.5;    // it stops this far short of a body ahead; >= 0
  double side_margin_m = 0.3;  // a body this far beside its lane still counts; >= 0
  // Bodies farther than this (centre to centre) are not seen; > 0 (core/map/dimensions.h).
  double range_m = map::kProtectiveFieldRangeM;
  double max_extrapolation_s = 1.0;  // a sensed pose is carried forward at most this long; >= 0
  Ticks forget_after = 10000;  // a body not sensed again for this long is dropped; > 0

  // kInvalidArgument naming the field out of range.
  absl::Status Validate() const;
};

// The fastest the forklift at `pose` (footprint `footprint`, moving forward)
// may drive now so that, braking at `decel_mps2` (> 0) after `reaction_s`
// more seconds at that speed, it stops `clearance_m` short of every body in
// its field: ahead of its centre, within its width plus the other's extent
// across its heading plus `side_margin_m`. Infinity when no body is in the
// field; 0 when one is within the clearance (or overlaps it).
double ProtectiveSpeedLimit(const Pose2D& pose, const Footprint& footprint, absl::Span<const OtherBody> others,
                            Ticks now, double decel_mps2, double reaction_s, const ProtectiveFieldConfig& config);

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_VEHICLE_PROTECTIVE_FIELD_H_
