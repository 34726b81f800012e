#include "sim/vehicle/vehicle.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/map/geometry.h"

namespace forklane::sim {
namespace {

// The arrival is aimed this long after the planned one, so that estimate
// noise and the control step never make it early.
constexpr double kArrivalMarginS = 0.1;
// A smaller heading change at a node is no turn (the router's rule).
constexpr double kTurnThresholdDeg = 1.0;
// Facing a heading to within this is facing it (to depart, to serve).
constexpr double kAlignedRad = DegToRad(1.0);
// Below this heading error a turn in place stops commanding.
constexpr double kTurnDeadbandRad = DegToRad(0.1);
// A point ahead on the path further off the heading than this: the forklift
// stops and turns toward it in place before driving on.
constexpr double kTurnInPlaceRad = DegToRad(30.0);
// Slower than this (m/s) counts as standing still.
constexpr double kStandingSpeedMps = 1e-3;
// Pure pursuit looks this far ahead on the path, plus half a second of travel.
constexpr double kLookaheadM = 1.0;
// A turn that must end by a departure starts this much earlier than the
// physical limits need.
constexpr double kTurnSpareS = 0.5;
// Initial estimate: (2 cm, 2 cm, 0.5 deg), 1 sigma.
constexpr double kStartSigmaM = 0.02;
constexpr double kStartSigmaRad = DegToRad(0.5);
// An arrival this close to the plan ends a lateness incident.
constexpr Ticks kBackOnTime = kTicksPerSecond;
// Depth along the arc of ArcBlockage's box.
constexpr double kBlockageDepthM = 0.6;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// SplitMix64 (Steele, Lea and Flood 2014): independent seeds for the
// odometry and the sensor from the one configured seed.
uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}
uint64_t SubSeed(uint64_t seed, uint64_t stream) { return SplitMix64(seed ^ SplitMix64(stream)); }

absl::Status InvalidConfig(absl::string_view field, absl::string_view requirement, double value) {
  return absl::InvalidArgumentError(
      absl::StrCat("vehicle config: ", field, " must be ", requirement, ", got ", value));
}

// The speed profile toward a point `s` metres ahead along the path: from
// `v0` the speed changes at `a` toward `cruise` and holds it, capped by the
// braking envelope sqrt(v_end^2 + 2 a (s - x)) that passes the point at no
// more than `v_end` (infinite: no cap). The seconds until the forklift is
// `tol` short of the point (0 when it already is; infinite when it stops
// before). Never increases with `cruise`.
double SecondsToReach(double s, double tol, double v0, double cruise, double v_end, double a) {
  const double d = s - tol;
  if (d <= 0.0) return 0.0;
  const bool capped = std::isfinite(v_end);
  const auto envelope_sq = [&](double x) { return v_end * v_end + 2.0 * a * (s - x); };
  if (capped && v0 * v0 > envelope_sq(0.0)) {  // too fast for the cap: it brakes at once
    return (v0 - std::sqrt(std::max(0.0, v0 * v0 - 2.0 * a * d))) / a;
  }
  // Phases, each over [p, q] of the path, clipped to [0, d].
  double seconds = 0.0;
  const auto speed_up = [&](double p, double q) {
    seconds += (std::sqrt(v0 * v0 + 2.0 * a * q) - std::sqrt(v0 * v0 + 2.0 * a * p)) / a;
  };
  const auto slow_down = [&](double p, double q) {
    seconds += (std::sqrt(std::max(0.0, v0 * v0 - 2.0 * a * p)) -
                std::sqrt(std::max(0.0, v0 * v0 - 2.0 * a * q))) /
               a;
  };
  const auto hold = [&](double p, double q) {
    seconds += cruise > 0.0 ? (q - p) / cruise : kInfinity;
  };
  const auto brake = [&](double p, double q) {
    seconds += (std::sqrt(envelope_sq(p)) - std::sqrt(envelope_sq(q))) / a;
  };
  const auto phase = [&](const auto& add, double p, double q) {
    if (p < d && q > p) add(p, std::min(q, d));
  };
  // Where braking for the cap starts at the cruise speed.
  const double braking =
      capped && cruise > v_end ? s - (cruise * cruise - v_end * v_end) / (2.0 * a) : kInfinity;
  if (cruise >= v0) {
    const double ramp_end = (cruise * cruise - v0 * v0) / (2.0 * a);
    if (ramp_end <= braking) {
      phase(speed_up, 0.0, ramp_end);
      phase(hold, ramp_end, braking);
      phase(brake, braking, s);
    } else {  // the cap cuts the ramp short
      const double peak = (envelope_sq(0.0) - v0 * v0) / (4.0 * a);
      phase(speed_up, 0.0, peak);
      phase(brake, peak, s);
    }
  } else {  // slowing to the cruise speed, which stays below the cap
    const double ramp_end = (v0 * v0 - cruise * cruise) / (2.0 * a);
    phase(slow_down, 0.0, ramp_end);
    phase(hold, ramp_end, braking);
    phase(brake, braking, s);
  }
  return seconds;
}

// The cruise speed in [0, vmax] that reaches the point `seconds` from now,
// never sooner: vmax when even vmax is not sooner, 0 (brake) when even
// braking at once is sooner. Bisection, as PlanLocal's.
double CruiseFor(double s, double tol, double v0, double vmax, double v_end, double a,
                 double seconds) {
  if (SecondsToReach(s, tol, v0, vmax, v_end, a) >= seconds) return vmax;
  double lo = 0.0;
  double hi = vmax;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (SecondsToReach(s, tol, v0, mid, v_end, a) >= seconds ? lo : hi) = mid;
  }
  return lo;
}

Ticks AddSeconds(Ticks t, double seconds) {
  const Ticks d = DurationToTicksCeil(seconds);
  return d >= kForever - t ? kForever : t + d;
}

}  // namespace

GridConfig DefaultVehicleGrid() {
  GridConfig grid;
  // Half the default body's width plus 0.2 m for swerving errors: 0.8 m.
  grid.robot_radius_m = Footprint{}.width_m / 2.0 + 0.2;
  return grid;
}

absl::Status VehicleConfig::Validate() const {
  FL_RETURN_IF_ERROR(limits.Validate());
  if (!std::isfinite(limits.max_turn_rate_rps)) {
    return InvalidConfig("limits.max_turn_rate_rps", "finite", limits.max_turn_rate_rps);
  }
  if (!std::isfinite(limits.max_accel_mps2)) {
    return InvalidConfig("limits.max_accel_mps2", "finite", limits.max_accel_mps2);
  }
  if (!std::isfinite(limits.max_angular_accel_rps2)) {
    return InvalidConfig("limits.max_angular_accel_rps2", "finite", limits.max_angular_accel_rps2);
  }
  if (!(footprint.length_m > 0.0) || !std::isfinite(footprint.length_m)) {
    return InvalidConfig("footprint.length_m", "finite and > 0 m", footprint.length_m);
  }
  if (!(footprint.width_m > 0.0) || !std::isfinite(footprint.width_m)) {
    return InvalidConfig("footprint.width_m", "finite and > 0 m", footprint.width_m);
  }
  FL_RETURN_IF_ERROR(odometry.Validate());
  FL_RETURN_IF_ERROR(sensor.Validate());
  FL_RETURN_IF_ERROR(grid.Validate());
  FL_RETURN_IF_ERROR(protective_field.Validate());
  const double period_ms = control_period_s * kTicksPerSecond;
  if (!(control_period_s >= 0.001 && control_period_s <= 1.0) ||
      std::abs(period_ms - std::round(period_ms)) > 1e-6) {
    return InvalidConfig("control_period_s", "a whole number of ms in [0.001, 1] s",
                         control_period_s);
  }
  if (!std::isfinite(replan_period_s) || !(replan_period_s >= control_period_s)) {
    return InvalidConfig("replan_period_s", "finite and >= control_period_s", replan_period_s);
  }
  if (!std::isfinite(node_tolerance_m) || !(node_tolerance_m > 0.0)) {
    return InvalidConfig("node_tolerance_m", "finite and > 0 m", node_tolerance_m);
  }
  if (safety_time < 0) {
    return InvalidConfig("safety_time", ">= 0 ms", static_cast<double>(safety_time));
  }
  if (!std::isfinite(battery_per_metre) || !(battery_per_metre >= 0.0)) {
    return InvalidConfig("battery_per_metre", "finite and >= 0", battery_per_metre);
  }
  if (!std::isfinite(charge_per_second) || !(charge_per_second >= 0.0)) {
    return InvalidConfig("charge_per_second", "finite and >= 0", charge_per_second);
  }
  return absl::OkStatus();
}

ObstacleShape ArcBlockage(const map::WarehouseMap& map, map::ArcIndex arc, const GridConfig& grid) {
  const map::Node& from = map.node(map.arc(arc).from);
  const map::Node& to = map.node(map.arc(arc).to);
  const double length = std::hypot(to.x - from.x, to.y - from.y);
  const double ux = (to.x - from.x) / length;
  const double uy = (to.y - from.y) / length;
  const double depth = kBlockageDepthM / 2.0;
  const double across = grid.corridor_width_m / 2.0 + grid.resolution_m;
  // Half extents of the rectangle (depth along u, across along its normal)
  // projected onto x and y.
  const double hx = std::abs(ux) * depth + std::abs(uy) * across;
  const double hy = std::abs(uy) * depth + std::abs(ux) * across;
  const Point mid{(from.x + to.x) / 2.0, (from.y + to.y) / 2.0};
  return BoxObstacle{{mid.x - hx, mid.y - hy}, {mid.x + hx, mid.y + hy}};
}

absl::StatusOr<Vehicle> Vehicle::Create(const map::WarehouseMap& map,
                                        const map::MotionModel& plan_motion, VehicleConfig config,
                                        map::NodeIndex start, double heading_deg, Ticks now) {
  FL_RETURN_IF_ERROR(plan_motion.Validate());
  FL_RETURN_IF_ERROR(config.Validate());
  if (!map.Contains(start)) {
    return absl::InvalidArgumentError(absl::StrCat("vehicle: start node index ", start.value(),
                                                   " is not in map '", map.name(), "' (",
                                                   map.num_nodes(), " nodes)"));
  }
  if (!std::isfinite(heading_deg)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle: start heading must be finite, got ", heading_deg));
  }
  FL_ASSIGN_OR_RETURN(OccupancyGrid grid, OccupancyGrid::Build(map, config.grid));
  FL_ASSIGN_OR_RETURN(Kinematics kinematics, Kinematics::Create(config.limits));
  FL_ASSIGN_OR_RETURN(Odometry odometry,
                      Odometry::Create(config.odometry, SubSeed(config.seed, 1)));
  FL_ASSIGN_OR_RETURN(
      LandmarkSensor sensor,
      LandmarkSensor::Create(DefaultReflectors(map), config.sensor, SubSeed(config.seed, 2)));
  ForkliftState state;
  state.pose = {map.node(start).x, map.node(start).y, WrapAngle(DegToRad(heading_deg))};
  const Eigen::Matrix3d covariance =
      Eigen::Vector3d(kStartSigmaM * kStartSigmaM, kStartSigmaM * kStartSigmaM,
                      kStartSigmaRad * kStartSigmaRad)
          .asDiagonal();
  FL_ASSIGN_OR_RETURN(Ekf ekf, Ekf::Create(state.pose, covariance));
  return Vehicle(map, plan_motion, config, std::move(grid), std::move(kinematics),
                 std::move(odometry), std::move(sensor), std::move(ekf), state, start, now);
}

Vehicle::Vehicle(const map::WarehouseMap& map, const map::MotionModel& plan_motion,
                 const VehicleConfig& config, OccupancyGrid grid, Kinematics kinematics,
                 Odometry odometry, LandmarkSensor sensor, Ekf ekf, const ForkliftState& start,
                 map::NodeIndex start_node, Ticks now)
    : map_(&map),
      plan_motion_(plan_motion),
      config_(config),
      period_(std::llround(config.control_period_s * kTicksPerSecond)),
      replan_period_(std::llround(config.replan_period_s * kTicksPerSecond)),
      grid_(std::move(grid)),
      kinematics_(std::move(kinematics)),
      odometry_(std::move(odometry)),
      sensor_(std::move(sensor)),
      ekf_(std::move(ekf)),
      measurement_covariance_(MeasurementCovariance(config.sensor)),
      station_heading_(static_cast<size_t>(map.num_nodes())),
      truth_(start),
      now_(now),
      at_node_(start_node),
      last_from_(start_node),
      last_to_(start_node) {
  for (const map::Station& station : map.stations()) {
    std::optional<double>& heading = station_heading_[station.node];
    if (station.heading_deg && !heading) heading = DegToRad(*station.heading_deg);
  }
  trace_.push_back({now_, truth_.pose});
}

// --- Route ---------------------------------------------------------------

void Vehicle::SetRoute(routing::Route route, Ticks now) {
  AdvanceTo(now);
  route_ = std::move(route);
  problems_.clear();
  reported_.clear();
  late_ = false;
  reached_step_ = -1;
  approach_ = false;
  arrival_pending_ = false;
  blocked_ = false;
  next_blocked_ = false;
  next_replan_ = now_;
  if (route_.empty() || dead_) {
    mode_ = Mode::kIdle;
    step_ = -1;
    return;
  }
  const std::vector<routing::RouteStep>& steps = route_.steps;
  const map::NodeIndex first = steps[0].node;
  if (at_node_ == first) {  // standing where the route starts
    mode_ = Mode::kStanding;
    step_ = 0;
    settled_ = false;
    if (steps[0].arrive <= now_) {
      events_.push_back({first, false, now_});
      reached_step_ = 0;
    } else {
      arrival_pending_ = true;
    }
    return;
  }
  mode_ = Mode::kDriving;
  if (at_node_ == map::kNoNode && last_from_ == first && steps.size() > 1 &&
      steps[1].node == last_to_) {
    // On the arc from step 0 to step 1 already: go on to step 1.
    step_ = 1;
    from_node_ = first;
    reached_step_ = 0;
    return;
  }
  // Drive (back) to step 0 inside the corridor it is in.
  approach_ = true;
  step_ = 0;
  from_node_ = at_node_ != map::kNoNode ? at_node_ : (first == last_from_ ? last_to_ : last_from_);
  at_node_ = map::kNoNode;
  last_from_ = from_node_;
  last_to_ = first;
}

void Vehicle::StopHere(Ticks now) {
  AdvanceTo(now);
  route_ = {};
  mode_ = Mode::kIdle;
  step_ = -1;
  reached_step_ = -1;
  approach_ = false;
  arrival_pending_ = false;
  blocked_ = false;
  next_blocked_ = false;
  problems_.clear();
  reported_.clear();
  late_ = false;
  path_.clear();
}

bool Vehicle::route_done() const {
  return !route_.empty() && reached_step_ + 1 == static_cast<int>(route_.steps.size()) &&
         now_ >= route_.steps.back().depart;
}

std::vector<NodeEvent> Vehicle::TakeEvents() { return std::exchange(events_, {}); }

std::optional<ProblemReport> Vehicle::TakeProblem() {
  if (problems_.empty()) return std::nullopt;
  ProblemReport report = problems_.front();
  problems_.pop_front();
  return report;
}

std::vector<TraceSample> Vehicle::TakeTrace() { return std::exchange(trace_, {}); }

// --- Faults --------------------------------------------------------------

absl::Status Vehicle::AddObstacle(absl::string_view id, const ObstacleShape& shape) {
  FL_RETURN_IF_ERROR(grid_.AddObstacle(id, shape));
  next_replan_ = now_;
  return absl::OkStatus();
}

absl::Status Vehicle::RemoveObstacle(absl::string_view id) {
  FL_RETURN_IF_ERROR(grid_.RemoveObstacle(id));
  next_replan_ = now_;
  return absl::OkStatus();
}

void Vehicle::Stall(Ticks until) { stall_until_ = until; }

absl::Status Vehicle::SetSpeedFactor(double factor) {
  if (!(factor > 0.0 && factor <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle: speed factor must be in (0, 1], got ", factor));
  }
  ForkliftLimits limits = config_.limits;
  limits.max_speed_mps *= factor;
  limits.max_turn_rate_rps *= factor;
  FL_ASSIGN_OR_RETURN(kinematics_, Kinematics::Create(limits));
  speed_factor_ = factor;
  next_replan_ = now_;
  return absl::OkStatus();
}

absl::Status Vehicle::DrainBattery(double to_level, Ticks over) {
  if (!(to_level >= 0.0 && to_level <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle: battery level to drain to must be in [0, 1], got ", to_level));
  }
  if (over < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("vehicle: battery drain duration must be >= 0 ms, got ", over));
  }
  drain_to_.reset();
  if (to_level >= battery_) return absl::OkStatus();
  if (over == 0) {
    battery_ = to_level;
    return absl::OkStatus();
  }
  drain_to_ = to_level;
  drain_per_tick_ = (battery_ - to_level) / static_cast<double>(over);
  return absl::OkStatus();
}

void Vehicle::Kill() { dead_ = true; }

void Vehicle::SenseBody(OtherBody body) {
  for (OtherBody& known : others_) {
    if (known.id == body.id) {
      if (body.time >= known.time) known = std::move(body);
      return;
    }
  }
  others_.push_back(std::move(body));
}

// --- Simulation ----------------------------------------------------------

void Vehicle::AdvanceTo(Ticks t) {
  while (t - now_ >= period_) Tick();
}

void Vehicle::Tick() {
  const Ticks t = now_;
  const bool can_drive = !dead_ && t >= stall_until_ && battery_ > 0.0;
  VelocityCommand command;
  if (!dead_) {
    if (mode_ == Mode::kStanding) command = StandControl(t, can_drive);
    if (mode_ == Mode::kDriving) command = DriveControl(t, can_drive);
  }
  if (!can_drive) command = {};  // brake
  const double dt = TicksToSeconds(period_);
  if (command.v > 0.0) {
    // The protective field: no faster than lets it stop short of a body ahead.
    std::erase_if(others_, [&](const OtherBody& b) { return t - b.time > config_.protective_field.forget_after; });
    const double limit = ProtectiveSpeedLimit(ekf_.mean(), config_.footprint, others_, t,
                                              kinematics_.limits().max_accel_mps2, dt, config_.protective_field);
    if (limit < command.v) {
      command.omega *= limit / command.v;  // the same curve, slower
      command.v = limit;
      if (!field_active_) ++field_activations_;
      field_active_ = true;
    } else {
      field_active_ = false;
    }
  } else if (mode_ != Mode::kDriving) {
    field_active_ = false;
  }
  const StepResult moved = kinematics_.Step(truth_, command, dt);
  truth_ = moved.state;
  if (!dead_) {
    const Motion reading = odometry_.Measure(moved.motion);
    ekf_.Predict(reading, MotionCovariance(reading, config_.odometry));
    for (const RangeBearing& z : sensor_.Measure(truth_.pose)) {
      // Refused only for a reflector at the estimated position (reflectors
      // stand off the lanes); the estimate is then left as it was.
      ekf_.Update(z, sensor_.landmarks()[static_cast<size_t>(z.landmark)], measurement_covariance_)
          .IgnoreError();
    }
  }

  // Battery.
  battery_ -= config_.battery_per_metre * std::abs(moved.motion.distance);
  if (drain_to_) {
    battery_ = std::max(*drain_to_, battery_ - drain_per_tick_ * static_cast<double>(period_));
    if (battery_ <= *drain_to_) drain_to_.reset();
  } else if (!dead_ && std::abs(truth_.v) < kStandingSpeedMps) {
    for (const map::Node& node : map_->nodes()) {
      if (node.kind == map::NodeKind::kCharger &&
          std::hypot(node.x - truth_.pose.x, node.y - truth_.pose.y) <= config_.node_tolerance_m) {
        battery_ += config_.charge_per_second * dt;
        break;
      }
    }
  }
  battery_ = std::clamp(battery_, 0.0, 1.0);

  now_ = t + period_;
  trace_.push_back({now_, truth_.pose});
  if (!dead_) CheckArrival();
}

VelocityCommand Vehicle::StandControl(Ticks t, bool can_drive) {
  const Pose2D est = ekf_.mean();
  if (!settled_) {
    // Rolling onto the node after the arrival: brake along the path to it.
    if (std::abs(truth_.v) > kStandingSpeedMps && path_.size() >= 2) {
      const double ahead = Remaining({est.x, est.y}) - truth_.v * TicksToSeconds(period_);
      const double a = kinematics_.limits().max_accel_mps2;
      return {std::min(truth_.v, std::sqrt(2.0 * a * std::max(0.0, ahead))), 0.0};
    }
    settled_ = true;
  }
  if (arrival_pending_) return {};
  const std::vector<routing::RouteStep>& steps = route_.steps;
  const size_t k = static_cast<size_t>(step_);
  const std::optional<double>& station =
      steps[k].stop >= 0 ? station_heading_[steps[k].node] : std::nullopt;
  if (k + 1 == steps.size()) return station ? TurnToward(*station) : VelocityCommand{};

  if (t >= next_replan_) CheckNextArc(t);
  const double out = OutHeading(step_);
  double heading = out;
  if (station) {
    // Face the station, and turn out again in time to depart.
    const double delta = std::abs(WrapAngle(out - *station));
    const double plan_turn =
        plan_motion_.turns_are_free() ? 0.0 : RadToDeg(delta) / plan_motion_.turn_rate_dps;
    const double budget = std::max(plan_turn, TurnSeconds(delta) + kTurnSpareS);
    if (t < steps[k].depart - DurationToTicksCeil(budget)) heading = *station;
  }
  if (blocked_ || !can_drive || t < steps[k].depart ||
      std::abs(WrapAngle(out - est.theta)) > kAlignedRad) {
    return TurnToward(heading);
  }
  // Depart.
  events_.push_back({steps[k].node, true, t});
  last_event_time_ = t;
  mode_ = Mode::kDriving;
  from_node_ = steps[k].node;
  ++step_;
  at_node_ = map::kNoNode;
  last_from_ = from_node_;
  last_to_ = steps[k + 1].node;
  next_replan_ = t;
  return DriveControl(t, can_drive);
}

VelocityCommand Vehicle::DriveControl(Ticks t, bool can_drive) {
  if (t >= next_replan_) ReplanDrive(t);
  if (blocked_ || path_.empty() || !can_drive) return {};
  const Pose2D est = ekf_.mean();
  const double s = Remaining({est.x, est.y});
  const routing::RouteStep& target = route_.steps[static_cast<size_t>(step_)];
  const double a = kinematics_.limits().max_accel_mps2;
  const double v0 = std::max(0.0, truth_.v);
  const double v_end = EndSpeed(step_);
  const double seconds = approach_ ? 0.0 : TicksToSeconds(target.arrive - t) + kArrivalMarginS;
  double v = CruiseFor(s, config_.node_tolerance_m, v0, TopSpeed(from_node_, target.node), v_end, a,
                       seconds);
  if (std::isfinite(v_end)) {
    // No faster than lets it keep the cap from where this period ends.
    const double ahead = std::max(0.0, s - v0 * TicksToSeconds(period_));
    v = std::min(v, std::sqrt(v_end * v_end + 2.0 * a * ahead));
  }
  // Steering: pure pursuit of a point ahead on the path.
  const Point goal = LookaheadPoint(kLookaheadM + 0.5 * v0);
  const double dx = goal.x - est.x;
  const double dy = goal.y - est.y;
  const double bearing = WrapAngle(std::atan2(dy, dx) - est.theta);
  if (std::abs(bearing) > kTurnInPlaceRad) return {0.0, TurnToward(std::atan2(dy, dx)).omega};
  const double curvature = 2.0 * std::sin(bearing) / std::max(std::hypot(dx, dy), 1e-6);
  const double w_max = kinematics_.limits().max_turn_rate_rps;
  if (curvature != 0.0) v = std::min(v, w_max / std::abs(curvature));
  return {v, std::clamp(curvature * std::max(v0, 0.0), -w_max, w_max)};
}

VelocityCommand Vehicle::TurnToward(double heading) const {
  const double error = WrapAngle(heading - ekf_.mean().theta);
  if (std::abs(error) < kTurnDeadbandRad) return {};
  const ForkliftLimits& limits = kinematics_.limits();
  // The turn still to make once this period has run at the present rate.
  const double left =
      std::max(0.0, std::abs(error) - std::abs(truth_.omega) * TicksToSeconds(period_));
  const double rate =
      std::min(limits.max_turn_rate_rps, std::sqrt(2.0 * limits.max_angular_accel_rps2 * left));
  return {0.0, std::copysign(rate, error)};
}

void Vehicle::CheckArrival() {
  if (mode_ == Mode::kStanding && arrival_pending_ && now_ >= route_.steps[0].arrive) {
    events_.push_back({route_.steps[0].node, false, now_});
    last_event_time_ = now_;
    reached_step_ = 0;
    arrival_pending_ = false;
  }
  if (mode_ != Mode::kDriving || now_ <= last_event_time_) return;
  const Pose2D est = ekf_.mean();
  const map::NodeIndex node = route_.steps[static_cast<size_t>(step_)].node;
  const Point at = NodePoint(node);
  bool arrived = map::Distance({est.x, est.y}, at) <= config_.node_tolerance_m;
  // Abreast of the node but further off it than the tolerance: arrived too.
  if (!arrived && !blocked_ && path_.size() >= 2) arrived = Remaining({est.x, est.y}) <= 0.0;
  if (!arrived) return;
  events_.push_back({node, false, now_});
  last_event_time_ = now_;
  reached_step_ = step_;
  if (!approach_ && now_ <= route_.steps[static_cast<size_t>(step_)].arrive + kBackOnTime) {
    late_ = false;  // the lateness is over
  }
  if (!approach_ && !IsStop(step_)) {  // pass through at speed
    events_.push_back({node, true, now_});
    from_node_ = node;
    ++step_;
    last_from_ = node;
    last_to_ = route_.steps[static_cast<size_t>(step_)].node;
    next_replan_ = now_;
    return;
  }
  mode_ = Mode::kStanding;
  at_node_ = node;
  last_from_ = node;
  last_to_ = node;
  settled_ = false;
  approach_ = false;
  blocked_ = false;
  next_blocked_ = false;
  next_replan_ = now_;
}

void Vehicle::ReplanDrive(Ticks t) {
  next_replan_ = t + replan_period_;
  const Pose2D est = ekf_.mean();
  const map::NodeIndex to = route_.steps[static_cast<size_t>(step_)].node;
  const double a = kinematics_.limits().max_accel_mps2;
  LocalPlanRequest request;
  request.now = t;
  request.position =
      PlanStart({est.x, est.y}, grid_.CorridorBetween(NodePoint(from_node_), NodePoint(to)));
  request.speed_mps = std::max(0.0, truth_.v);
  request.arc_start = NodePoint(from_node_);
  const Waypoint waypoint = WaypointFor(step_);
  request.max_speed_mps = TopSpeed(from_node_, to);
  request.next = ForPlanLocal(waypoint, request.max_speed_mps);
  request.max_accel_mps2 = a;
  // PlanLocal refuses only a non-finite estimate: no way to plan, so stop.
  const absl::StatusOr<LocalPlan> plan = PlanLocal(grid_, request);
  if (!plan.ok() || plan->problem == NavProblem::kBlockedArc) {
    blocked_ = true;
    path_.clear();
    Report(NavProblem::kBlockedArc, step_, from_node_, to, t);
    return;
  }
  blocked_ = false;
  SetPath(plan->path);
  if (approach_) return;  // untimed
  // Look one arc ahead past a node it would pass through, so that it stops
  // there when that arc is blocked.
  next_blocked_ = false;
  if (!IsStop(step_)) {
    const routing::RouteStep& after = route_.steps[static_cast<size_t>(step_) + 1];
    LocalPlanRequest ahead = request;
    ahead.position = NodePoint(to);
    ahead.arc_start = NodePoint(to);
    ahead.max_speed_mps = TopSpeed(to, after.node);
    ahead.next = ForPlanLocal(WaypointFor(step_ + 1), ahead.max_speed_mps);
    const absl::StatusOr<LocalPlan> next = PlanLocal(grid_, ahead);
    next_blocked_ = !next.ok() || next->problem == NavProblem::kBlockedArc;
  }
  if (plan->problem != NavProblem::kNone) {
    Report(plan->problem, step_, from_node_, to, t);
    return;
  }
  const double seconds =
      SecondsToReach(plan->path_length_m, config_.node_tolerance_m, request.speed_mps,
                     request.max_speed_mps, EndSpeed(step_), a);
  // A stalled drive moves again only at stall_until_.
  if (AddSeconds(std::max(t, stall_until_), seconds) > waypoint.latest) {
    Report(NavProblem::kExceededTime, step_, from_node_, to, t);
  }
}

void Vehicle::CheckNextArc(Ticks t) {
  next_replan_ = t + replan_period_;
  const Pose2D est = ekf_.mean();
  const routing::RouteStep& here = route_.steps[static_cast<size_t>(step_)];
  const routing::RouteStep& next = route_.steps[static_cast<size_t>(step_) + 1];
  LocalPlanRequest request;
  request.now = t;
  request.position =
      PlanStart({est.x, est.y}, grid_.CorridorBetween(NodePoint(here.node), NodePoint(next.node)));
  request.arc_start = NodePoint(here.node);
  const Waypoint waypoint = WaypointOf(*map_, next, config_.safety_time);
  request.max_speed_mps = TopSpeed(here.node, next.node);
  request.next = ForPlanLocal(waypoint, request.max_speed_mps);
  request.max_accel_mps2 = kinematics_.limits().max_accel_mps2;
  const absl::StatusOr<LocalPlan> plan = PlanLocal(grid_, request);
  blocked_ = !plan.ok() || plan->problem == NavProblem::kBlockedArc;
  if (blocked_) {
    Report(NavProblem::kBlockedArc, step_ + 1, here.node, next.node, t);
    return;
  }
  if (plan->problem != NavProblem::kNone) {
    Report(plan->problem, step_ + 1, here.node, next.node, t);
    return;
  }
  // Its earliest arrival: turn out, depart when planned (not before), drive.
  const double turn = TurnSeconds(std::abs(WrapAngle(OutHeading(step_) - est.theta)));
  const Ticks departure = std::max(AddSeconds(std::max(t, stall_until_), turn), here.depart);
  const Ticks arrival =
      AddSeconds(departure, SecondsToReach(plan->path_length_m, config_.node_tolerance_m, 0.0,
                                           request.max_speed_mps, EndSpeed(step_ + 1),
                                           request.max_accel_mps2));
  if (arrival > waypoint.latest) {
    Report(NavProblem::kExceededTime, step_ + 1, here.node, next.node, t);
  }
}

void Vehicle::Report(NavProblem problem, int leg, map::NodeIndex from, map::NodeIndex to, Ticks t) {
  if (problem == NavProblem::kExceededTime) {
    if (late_) return;  // the same incident: still late since it was reported
    late_ = true;
  } else if (!reported_.insert({static_cast<int>(problem), leg}).second) {
    return;
  }
  const Pose2D est = ekf_.mean();
  problems_.push_back({problem, {est.x, est.y}, t, from, to});
}

// --- Route geometry ------------------------------------------------------

Point Vehicle::NodePoint(map::NodeIndex n) const { return {map_->node(n).x, map_->node(n).y}; }

bool Vehicle::IsStop(int k) const {
  const std::vector<routing::RouteStep>& steps = route_.steps;
  const size_t i = static_cast<size_t>(k);
  if (k == 0 || i + 1 == steps.size() || steps[i].depart > steps[i].arrive) return true;
  if (k == step_ && next_blocked_) return true;
  const map::Node& prev = map_->node(steps[i - 1].node);
  const map::Node& here = map_->node(steps[i].node);
  const map::Node& next = map_->node(steps[i + 1].node);
  return map::HeadingDeltaDeg(map::HeadingDeg(prev, here), map::HeadingDeg(here, next)) >
         kTurnThresholdDeg;
}

double Vehicle::TopSpeed(map::NodeIndex from, map::NodeIndex to) const {
  const double top = kinematics_.limits().max_speed_mps;
  const std::optional<map::ArcIndex> arc = map_->FindArc(from, to);
  if (!arc || !map_->arc(*arc).speed_limit) return top;
  return std::min(top, *map_->arc(*arc).speed_limit);
}

double Vehicle::EndSpeed(int k) const {
  if ((approach_ && k == 0) || IsStop(k)) return 0.0;
  const size_t i = static_cast<size_t>(k);
  const double next = TopSpeed(route_.steps[i].node, route_.steps[i + 1].node);
  return next >= TopSpeed(route_.steps[i - 1].node, route_.steps[i].node) ? kInfinity : next;
}

Waypoint Vehicle::WaypointFor(int k) const {
  const routing::RouteStep& step = route_.steps[static_cast<size_t>(k)];
  if (approach_ && k == 0) return {NodePoint(step.node), 0, kForever};  // untimed
  return WaypointOf(*map_, step, config_.safety_time);
}

Waypoint Vehicle::ForPlanLocal(Waypoint waypoint, double top_speed) const {
  if (waypoint.latest < kForever) {
    waypoint.latest += static_cast<Ticks>(config_.node_tolerance_m / top_speed * kTicksPerSecond);
  }
  return waypoint;
}

double Vehicle::OutHeading(int k) const {
  const Point here = NodePoint(route_.steps[static_cast<size_t>(k)].node);
  const Point next = NodePoint(route_.steps[static_cast<size_t>(k) + 1].node);
  return std::atan2(next.y - here.y, next.x - here.x);
}

double Vehicle::TurnSeconds(double delta) const {
  const double w = kinematics_.limits().max_turn_rate_rps;
  const double alpha = kinematics_.limits().max_angular_accel_rps2;
  if (delta >= w * w / alpha) return delta / w + w / alpha;
  return 2.0 * std::sqrt(delta / alpha);
}

// --- The local path ------------------------------------------------------

void Vehicle::SetPath(std::vector<Point> path) {
  path_ = std::move(path);
  if (path_.size() == 1) path_.push_back(path_.front());
  path_prefix_.assign(path_.size(), 0.0);
  for (size_t i = 1; i < path_.size(); ++i) {
    path_prefix_[i] = path_prefix_[i - 1] + map::Distance(path_[i - 1], path_[i]);
  }
  path_segment_ = 0;
  path_along_ = 0.0;
}

double Vehicle::Remaining(Point p) {
  // Projection parameter of p on segment i (unclamped) and p's distance to
  // it. A segment of length 0 counts as passed (1, not the map's 0), so the
  // walk below always moves on from it.
  const auto project = [&](size_t i, double* distance) {
    const map::SegmentProjection on = map::ProjectOntoSegment(p, path_[i], path_[i + 1]);
    *distance = on.distance;
    return path_[i] == path_[i + 1] ? 1.0 : on.t_unclamped;
  };
  const size_t last = path_.size() - 2;  // the last segment
  double distance = 0.0;
  double u = project(path_segment_, &distance);
  while (path_segment_ < last) {
    double next_distance = 0.0;
    const double next_u = project(path_segment_ + 1, &next_distance);
    if (u < 1.0 && next_distance >= distance) break;
    ++path_segment_;
    u = next_u;
    distance = next_distance;
  }
  const double length = path_prefix_[path_segment_ + 1] - path_prefix_[path_segment_];
  // Past the end of the last segment the remaining length goes negative.
  const double along = path_segment_ == last ? std::max(u, 0.0) : std::clamp(u, 0.0, 1.0);
  path_along_ = path_prefix_[path_segment_] + along * length;
  return path_prefix_.back() - path_along_;
}

Point Vehicle::LookaheadPoint(double lookahead) const {
  const double at = path_along_ + lookahead;
  size_t i = path_segment_;
  while (i + 2 < path_.size() && path_prefix_[i + 1] < at) ++i;
  const Point a = path_[i];
  const Point b = path_[i + 1];
  const double length = path_prefix_[i + 1] - path_prefix_[i];
  if (length <= 0.0) return b;
  const double f = (at - path_prefix_[i]) / length;  // beyond 1: the end's extension
  return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)};
}

Point Vehicle::PlanStart(Point estimate, const Corridor& corridor) const {
  const Cell cell = grid_.WorldToCell(estimate);
  if (!grid_.Blocked(cell) && corridor.Contains(grid_.CellToWorld(cell))) return estimate;
  if (path_.size() < 2) return estimate;
  // The projection on the path, whose cells were passable.
  const size_t i = path_segment_;
  const double length = path_prefix_[i + 1] - path_prefix_[i];
  const double f =
      length > 0.0 ? std::clamp((path_along_ - path_prefix_[i]) / length, 0.0, 1.0) : 1.0;
  return {path_[i].x + f * (path_[i + 1].x - path_[i].x),
          path_[i].y + f * (path_[i + 1].y - path_[i].y)};
}

}  // namespace forklane::sim
