#include "sim/localization/kinematics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace forklane::sim {
namespace {

// Longest substep while v or w is still ramping toward its command.
constexpr double kRampSubstepS = 0.01;

// sin(u) / u, with its Taylor series near 0.
double Sinc(double u) {
  if (std::abs(u) < 1e-4) return 1.0 - u * u / 6.0;
  return std::sin(u) / u;
}

// A value moving toward `target` at most at `max_rate` per second for `h`
// seconds: where it ends and the exact integral of its piecewise-linear
// profile over the interval.
struct Ramp {
  double end = 0.0;
  double integral = 0.0;
};

Ramp RampToward(double current, double target, double max_rate, double h) {
  const double gap = target - current;
  if (std::isinf(max_rate) || std::abs(gap) <= max_rate * h) {
    // Reaches the target within the interval (at once when unlimited).
    const double tau = std::isinf(max_rate) ? 0.0 : std::abs(gap) / max_rate;
    return {target, current * tau + 0.5 * gap * tau + target * (h - tau)};
  }
  const double rate = gap > 0.0 ? max_rate : -max_rate;
  return {current + rate * h, current * h + 0.5 * rate * h * h};
}

absl::Status CheckPositive(absl::string_view field, double value, bool infinity_allowed) {
  if (value > 0.0 && (infinity_allowed || std::isfinite(value))) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("forklift limits: ", field, " must be ",
                   infinity_allowed ? "> 0 (or inf)" : "finite and > 0", ", got ", value));
}

// Points as vectors: the difference a - b and the dot product.
map::Point Sub(const map::Point& a, const map::Point& b) { return {a.x - b.x, a.y - b.y}; }
double Dot(const map::Point& a, const map::Point& b) { return a.x * b.x + a.y * b.y; }

// True when the projections of the two convex polygons onto the normals of
// `edges_of`'s edges all overlap (touching counts as overlapping).
bool ProjectionsOverlap(const std::array<map::Point, 4>& edges_of,
                        const std::array<map::Point, 4>& a, const std::array<map::Point, 4>& b) {
  for (size_t i = 0; i < 4; ++i) {
    const map::Point edge = Sub(edges_of[(i + 1) % 4], edges_of[i]);
    const map::Point axis{-edge.y, edge.x};
    double min_a = std::numeric_limits<double>::infinity();
    double max_a = -min_a;
    double min_b = min_a;
    double max_b = -min_a;
    for (size_t k = 0; k < 4; ++k) {
      const double pa = Dot(a[k], axis);
      const double pb = Dot(b[k], axis);
      min_a = std::min(min_a, pa);
      max_a = std::max(max_a, pa);
      min_b = std::min(min_b, pb);
      max_b = std::max(max_b, pb);
    }
    if (max_a < min_b || max_b < min_a) return false;  // a separating axis
  }
  return true;
}

}  // namespace

double WrapAngle(double rad) { return std::remainder(rad, 2.0 * kPi); }

Pose2D ApplyMotion(const Pose2D& pose, const Motion& motion) {
  // The chord of an arc of length s turning by r has length s * sinc(r / 2)
  // and points along the mean heading theta + r / 2.
  const double chord = motion.distance * Sinc(0.5 * motion.rotation);
  const double mid = pose.theta + 0.5 * motion.rotation;
  return {pose.x + chord * std::cos(mid), pose.y + chord * std::sin(mid),
          WrapAngle(pose.theta + motion.rotation)};
}

absl::Status ForkliftLimits::Validate() const {
  if (absl::Status s = CheckPositive("max speed (m/s)", max_speed_mps, false); !s.ok()) return s;
  if (absl::Status s = CheckPositive("max turn rate (rad/s)", max_turn_rate_rps, true); !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckPositive("max acceleration (m/s^2)", max_accel_mps2, true); !s.ok()) {
    return s;
  }
  return CheckPositive("max angular acceleration (rad/s^2)", max_angular_accel_rps2, true);
}

ForkliftLimits LimitsFromMotionModel(const map::MotionModel& motion) {
  ForkliftLimits limits;
  limits.max_speed_mps = motion.max_speed_mps;
  limits.max_turn_rate_rps = motion.turns_are_free() ? std::numeric_limits<double>::infinity()
                                                     : DegToRad(motion.turn_rate_dps);
  return limits;
}

absl::StatusOr<Kinematics> Kinematics::Create(const ForkliftLimits& limits) {
  if (absl::Status s = limits.Validate(); !s.ok()) return s;
  return Kinematics(limits);
}

StepResult Kinematics::Step(const ForkliftState& state, const VelocityCommand& command,
                            double dt) const {
  const double target_v = std::clamp(command.v, -limits_.max_speed_mps, limits_.max_speed_mps);
  const double target_w =
      std::clamp(command.omega, -limits_.max_turn_rate_rps, limits_.max_turn_rate_rps);
  StepResult result{state, {}};
  ForkliftState& s = result.state;
  double remaining = dt;
  while (remaining > 0.0) {
    const bool ramping = s.v != target_v || s.omega != target_w;
    const double h = ramping ? std::min(remaining, kRampSubstepS) : remaining;
    const Ramp v = RampToward(s.v, target_v, limits_.max_accel_mps2, h);
    const Ramp w = RampToward(s.omega, target_w, limits_.max_angular_accel_rps2, h);
    const Motion piece{v.integral, w.integral};
    s.pose = ApplyMotion(s.pose, piece);
    s.v = v.end;
    s.omega = w.end;
    result.motion.distance += piece.distance;
    result.motion.rotation += piece.rotation;
    remaining -= h;
  }
  return result;
}

std::array<map::Point, 4> FootprintCorners(const Pose2D& pose, const Footprint& footprint) {
  const double c = std::cos(pose.theta);
  const double s = std::sin(pose.theta);
  const double hl = 0.5 * footprint.length_m;
  const double hw = 0.5 * footprint.width_m;
  const auto corner = [&](double along, double left) {
    return map::Point{pose.x + along * c - left * s, pose.y + along * s + left * c};
  };
  return {corner(hl, hw), corner(-hl, hw), corner(-hl, -hw), corner(hl, -hw)};
}

double FootprintDistance(const Pose2D& a, const Footprint& footprint_a, const Pose2D& b,
                         const Footprint& footprint_b) {
  const std::array<map::Point, 4> pa = FootprintCorners(a, footprint_a);
  const std::array<map::Point, 4> pb = FootprintCorners(b, footprint_b);
  if (ProjectionsOverlap(pa, pa, pb) && ProjectionsOverlap(pb, pa, pb)) return 0.0;
  // Disjoint convex polygons: the nearest points include a vertex of one.
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < 4; ++i) {
    for (size_t k = 0; k < 4; ++k) {
      best = std::min(best, map::DistanceToSegment(pa[i], pb[k], pb[(k + 1) % 4]));
      best = std::min(best, map::DistanceToSegment(pb[i], pa[k], pa[(k + 1) % 4]));
    }
  }
  return best;
}

}  // namespace forklane::sim
