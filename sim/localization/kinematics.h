// -----------------------------------------------------------------------------
// File: kinematics.h
// -----------------------------------------------------------------------------
//
// The forklift's motion (Vivaldini et al. 2010, sections I and IV: each robotic
// forklift runs its own control and local navigation; at most 1 m/s and
// 5 deg/s): a unicycle whose speed v and turn rate w follow a commanded
// (v, w) within its limits, and the rectangular body it sweeps.
//
// Model (docs/localization.md):
//   * state (x, y, theta, v, w); theta counter-clockwise from +x, kept in
//     [-pi, pi]; the reference point is the centre of the body;
//   * each of v and w moves toward its command (clamped to +-max speed and
//     +-max turn rate) at most at the maximum linear / angular acceleration,
//     so both follow exact piecewise-linear profiles in time;
//   * the pose advances along circular arcs: over an interval with constant
//     v and w the step is exact for any length; while v or w is still
//     ramping, the interval is cut into substeps of at most 10 ms, each an
//     arc with the exact distance and rotation integrals of the profile.
//
// Units inside this library are metres, seconds and radians. Degrees appear
// only at the map/motion-model boundary (LimitsFromMotionModel).
#ifndef FORKLANE_SIM_LOCALIZATION_KINEMATICS_H_
#define FORKLANE_SIM_LOCALIZATION_KINEMATICS_H_

#include <array>
#include <numbers>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/map/dimensions.h"
#include "core/map/geometry.h"
#include "core/map/motion_model.h"

namespace forklane::sim {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
inline constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }
// The angle equivalent to `rad` in [-pi, pi].
double WrapAngle(double rad);

// A pose in the plane, in radians (route_follower.h's Pose is the ideal
// forklift's, in degrees).
struct Pose2D {
  double x = 0.0;      // metres
  double y = 0.0;      // metres
  double theta = 0.0;  // radians, counter-clockwise from +x
};

// A motion increment: distance driven along the path (negative in reverse)
// and heading change, what wheel odometry measures over one step.
struct Motion {
  double distance = 0.0;  // metres
  double rotation = 0.0;  // radians
};

// `pose` moved along the circular arc of `motion` (a straight line when the
// rotation is 0): exact for constant speed and turn rate.
Pose2D ApplyMotion(const Pose2D& pose, const Motion& motion);

struct ForkliftLimits {
  double max_speed_mps = 1.0;                      // paper, section IV
  double max_turn_rate_rps = DegToRad(5.0);        // paper, section IV; may be +infinity
  double max_accel_mps2 = 0.5;                     // ours: 0 -> 1 m/s in 2 s
  double max_angular_accel_rps2 = DegToRad(10.0);  // ours: 0 -> 5 deg/s in 0.5 s
  // kInvalidArgument naming the field: speed must be finite and > 0; turn
  // rate and accelerations > 0 (+infinity: no limit, the value jumps).
  absl::Status Validate() const;
};

// The paper's motion model as limits: its max speed, and its turn rate
// converted from deg/s (infinite stays infinite), with the default
// accelerations.
ForkliftLimits LimitsFromMotionModel(const map::MotionModel& motion);

struct ForkliftState {
  Pose2D pose;
  double v = 0.0;      // m/s
  double omega = 0.0;  // rad/s
};

// Target speed and turn rate.
struct VelocityCommand {
  double v = 0.0;      // m/s
  double omega = 0.0;  // rad/s
};

struct StepResult {
  ForkliftState state;
  Motion motion;  // the true increment over the step (integral of v and w)
};

class Kinematics {
 public:
  // kInvalidArgument when the limits do not validate.
  static absl::StatusOr<Kinematics> Create(const ForkliftLimits& limits);

  // Advances `state` by `dt` seconds (dt <= 0: no change) following
  // `command` (finite) within the limits. A state whose v or w is beyond the limits
  // (e.g. after the limits were lowered) is brought back at the maximum
  // acceleration.
  StepResult Step(const ForkliftState& state, const VelocityCommand& command, double dt) const;

  const ForkliftLimits& limits() const { return limits_; }

 private:
  explicit Kinematics(const ForkliftLimits& limits) : limits_(limits) {}
  ForkliftLimits limits_;
};

// The forklift's body: a rectangle centred on the pose, `length_m` along the
// heading. Defaults: 2.0 x 1.2 m, a counterbalanced pallet forklift
// (core/map/dimensions.h).
using Footprint = map::Footprint;

// The body's corners at `pose`, counter-clockwise from front-left:
// front-left, rear-left, rear-right, front-right.
std::array<map::Point, 4> FootprintCorners(const Pose2D& pose, const Footprint& footprint);

// The minimum distance between two bodies, 0 when they touch or overlap
// (separating-axis test, then the nearest vertex-edge pair).
double FootprintDistance(const Pose2D& a, const Footprint& footprint_a, const Pose2D& b,
                         const Footprint& footprint_b);

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_LOCALIZATION_KINEMATICS_H_
