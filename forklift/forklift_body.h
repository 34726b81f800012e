// The body a simulated forklift drives (forklane-forklift --motion): what the
// agent asks of it each report period, over two models.
//   * PhysicalBody (the default): sim::Vehicle, the on-board stack of
//     docs/vehicle.md (kinematics within limits, odometry and reflectors into
//     an EKF, the local planner), which senses obstacles, blocked arcs and
//     wrecks, and takes its own faults.
//   * IdealBody: sim::RouteFollower, exactly on its planned times. It senses
//     nothing; of the faults only a kill means something to it (it stops
//     where it is and goes silent).
// Both turn a fault from the monitor (fleet.v1.Fault) into what it does to
// the body. Not thread-safe: the agent serializes calls.
#ifndef FORKLANE_FORKLIFT_FORKLIFT_BODY_H_
#define FORKLANE_FORKLIFT_FORKLIFT_BODY_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"
#include "sim/route_follower.h"
#include "sim/vehicle/trace.h"
#include "sim/vehicle/vehicle.h"

namespace forklane::forklift {

enum class MotionKind { kPhysical, kIdeal };

// A problem the body found, for the progress report.
struct BodyProblem {
  ::forklane::fleet::v1::Problem problem = ::forklane::fleet::v1::PROBLEM_NONE;
  map::NodeIndex arc_from = map::kNoNode;  // with PROBLEM_BLOCKED_ARC
  map::NodeIndex arc_to = map::kNoNode;
};

class ForkliftBody {
 public:
  virtual ~ForkliftBody() = default;

  // Simulates up to `now` (warehouse ticks, not going backwards).
  virtual void Advance(Ticks now) = 0;
  virtual void SetRoute(routing::Route route, Ticks now) = 0;
  virtual const routing::Route& route() const = 0;
  // Its pose as it believes it (the physical body's estimate).
  virtual sim::Pose pose() const = 0;
  // The node it stands at or last reached (its start before any route).
  virtual map::NodeIndex node() const = 0;
  virtual int reached_step() const = 0;
  virtual bool route_done() const = 0;
  virtual std::vector<sim::NodeEvent> TakeEvents() = 0;
  virtual std::optional<BodyProblem> TakeProblem() = 0;
  virtual double battery() const = 0;
  // Its drive as its own software knows it: the top speed it can reach now
  // as a fraction of its nominal one, and until when it is stalled (at or
  // before now: it is not).
  virtual double speed_factor() const = 0;
  virtual Ticks stalled_until() const = 0;
  // Its speed along its heading now, m/s.
  virtual double speed_mps() const = 0;
  // Another forklift's body, sensed (BodySeen from the monitor): the
  // physical body's protective field keeps it from running into it; the
  // ideal one senses nothing.
  virtual void SenseBody(const sim::OtherBody& body, Ticks now) = 0;
  // How many times its protective field began to hold its speed down.
  virtual int64_t protective_field_activations() const = 0;
  // Dead (killed) and come to rest: it reports PROBLEM_FAULT once, then
  // nothing more.
  virtual bool dead_and_still() const = 0;
  // The true pose at every simulated step since the last call (empty for
  // the ideal body, whose pose is its plan).
  virtual std::vector<sim::TraceSample> TakeTrace() = 0;

  // A fault from the monitor, for forklift `self`, at `now`. kInvalidArgument
  // for a fault it cannot apply (the monitor validated it already).
  virtual absl::Status ApplyFault(const ::forklane::fleet::v1::Fault& fault, absl::string_view self, Ticks now) = 0;
  virtual void ClearFault(absl::string_view id, Ticks now) = 0;
};

absl::StatusOr<std::unique_ptr<ForkliftBody>> MakeBody(MotionKind kind, const map::WarehouseMap& map,
                                                       const map::MotionModel& motion, map::NodeIndex start,
                                                       double heading_deg, uint64_t seed, Ticks now);

}  // namespace forklane::forklift

#endif  // FORKLANE_FORKLIFT_FORKLIFT_BODY_H_
