// -----------------------------------------------------------------------------
// File: vehicle.h
// -----------------------------------------------------------------------------
//
// One physical simulated forklift that follows a timed route (routing::Route)
// the way a real one would: the on-board stack of Vivaldini et al. 2010
// (sections I, II.D and IV, Fig. 4 and Fig. 11) put together from
// sim/localization (kinematics, odometry, reflector sensor, EKF) and
// sim/navigation (occupancy grid, A*, PlanLocal). docs/vehicle.md.
//
// Every control period (config.control_period_s) the forklift
//   1. decides a velocity command from its EKF ESTIMATE (it never sees the
//      truth): turn in place, wait, or follow the local planner's path;
//   2. moves its true state by Kinematics::Step within the physical limits;
//   3. reads wheel odometry of that true motion (Odometry::Measure) into
//      Ekf::Predict and every reflector in view (LandmarkSensor) into
//      Ekf::Update;
//   4. checks whether it reached the node it drives to.
//
// Route semantics (core/routing/route.h, as sim/route_follower.h):
//   * it stands at step k's node during [arrive_k, depart_k], turning in
//     place during the stay to the heading of the arc to step k + 1; at a
//     stop whose station fixes a heading (the map's station on that node) it
//     first turns to the station and turns out again just in time to depart;
//   * it departs at depart_k, never before;
//   * on the arc it drives the path of PlanLocal (A* in the arc's corridor,
//     with detours round obstacles), re-run every replan_period_s and
//     whenever the waypoint, the obstacles or the route change, followed in
//     between by pure pursuit. Its speed comes from the same rule as
//     PlanLocal's (reach the waypoint at its planned arrival, never earlier,
//     at most at the physical maximum) applied to the remaining path at every
//     control step, with two additions PlanLocal does not make: the arrival
//     counts at node_tolerance_m from the node, and where the forklift stops
//     the profile ends with braking at the acceleration limit;
//   * it stops only at a node where the route turns or stays
//     (depart > arrive), at the last node, and before an arc it found
//     blocked; through any other node it passes at speed.
// A new route whose first step is not the node the forklift stands at first
// drives (back) to step 0's node inside the corridor it is in, untimed; when
// it was driving from step 0's node to step 1's it simply goes on to step 1.
//
// Events: the arrival at step k when the estimate comes within
// node_tolerance_m of its node (at a pass-through node, the departure at the
// same control step); the departure from a stop when it starts to move.
// Never a departure from the last step. Times are control-step times, so
// arrive_k <= depart_k < arrive_{k+1}.
//
// Problems (TakeProblem, each incident once: a blocked arc or an obstacle
// once per leg, lateness once until an arrival within 1 s of the plan; a
// new route starts afresh):
//   kBlockedArc   no way along the arc being driven, or along the next one
//                 (checked while standing at a node before departing, and
//                 while driving to a node it would pass through): it stops,
//                 at that node when it can, and stands until the way opens or
//                 a new route comes;
//   kObstacle / kExceededTime as PlanLocal classifies them (it keeps driving
//                 at the maximum speed); also kExceededTime when its own
//                 braking-aware prediction (a stall, a slowed drive, an empty
//                 battery, a late departure) passes the waypoint's latest time.
//
// Battery: 1 at start; falls by battery_per_metre per metre driven and by
// DrainBattery; charges at charge_per_second while standing still at a node
// of kind kCharger (not while a DrainBattery is in progress). At 0 it cannot
// move. Faults: Stall, SetSpeedFactor, DrainBattery, Kill; a stalled, flat or
// killed forklift brakes at the acceleration limit (no teleporting).
//
// Deterministic: the odometry and the sensor draw from generators seeded from
// config.seed alone, so the same seed and the same calls give the same run.
// Time: warehouse ticks (ms); the forklift advances in whole control periods
// from its creation time. Not thread-safe.
#ifndef FORKLANE_SIM_VEHICLE_VEHICLE_H_
#define FORKLANE_SIM_VEHICLE_VEHICLE_H_

#include <cstdint>
#include <deque>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "core/map/motion_model.h"
#include "core/map/warehouse_map.h"
#include "core/routing/route.h"
#include "sim/localization/ekf.h"
#include "sim/localization/kinematics.h"
#include "sim/localization/landmark_sensor.h"
#include "sim/localization/odometry.h"
#include "sim/navigation/local_planner.h"
#include "sim/navigation/occupancy_grid.h"
#include "sim/route_follower.h"
#include "sim/vehicle/protective_field.h"
#include "sim/vehicle/trace.h"

namespace forklane::sim {

// The physical forklift's default limits: 25 % headroom over the paper's
// motion model (1 m/s and 5 deg/s, section IV) so that it can make up the
// time that accelerating and braking cost (the router assumes neither), and
// 1 m/s^2, the least round figure with which a stop-to-stop stretch of 3 m
// (the shortest on the paper warehouse) still ends within ~0.5 s of the plan
// (0.5 m/s^2 leaves it about 1.1 s late; docs/vehicle.md).
inline constexpr double kVehicleMaxSpeedMps = 1.25;
inline constexpr double kVehicleMaxTurnRateDps = 6.25;
inline constexpr double kVehicleMaxAccelMps2 = 1.0;
inline constexpr double kVehicleMaxAngularAccelDps2 = 10.0;

// The grid for the default 2.0 x 1.2 m body: the grid's defaults with a
// configuration-space radius of 0.8 m (half the body's width, 0.6 m, plus
// 0.2 m for the heading and position errors while it swerves), so a detour
// keeps the whole body clear of an obstacle.
GridConfig DefaultVehicleGrid();

struct VehicleConfig {
  ForkliftLimits limits{kVehicleMaxSpeedMps, DegToRad(kVehicleMaxTurnRateDps), kVehicleMaxAccelMps2,
                        DegToRad(kVehicleMaxAngularAccelDps2)};
  Footprint footprint;
  OdometryNoise odometry;
  SensorConfig sensor;
  GridConfig grid = DefaultVehicleGrid();
  ProtectiveFieldConfig protective_field;
  uint64_t seed = 1;                  // everything random derives from it
  double control_period_s = 0.05;     // a whole number of ms in [1 ms, 1 s]
  double replan_period_s = 0.5;       // PlanLocal (A*) re-run; >= control_period_s
  double node_tolerance_m = 0.15;     // estimate this close to a node = arrived; > 0
  Ticks safety_time = 5000;           // Waypoint::latest = arrive + safety_time (Fig. 11); >= 0
  double battery_per_metre = 0.0002;  // drained per metre driven; >= 0
  double charge_per_second = 0.01;    // charged per second at a charger; >= 0

  // kInvalidArgument naming the field: the limits must validate and be
  // finite (a physical forklift), the grid, odometry and sensor configs must
  // validate, and the fields above must meet their ranges.
  absl::Status Validate() const;
};

// A problem the local navigation found (Table II: "inform position and list
// of the problems found").
struct ProblemReport {
  NavProblem problem = NavProblem::kNone;
  Point position;  // the estimate when it was found
  Ticks time = 0;
  map::NodeIndex arc_from = map::kNoNode;  // the arc driven, or about to be
  map::NodeIndex arc_to = map::kNoNode;

  friend bool operator==(const ProblemReport&, const ProblemReport&) = default;
};

// An axis-aligned box across the middle of `arc` that leaves no way through
// its corridor in a grid built with `grid` (a pallet fallen across the
// aisle): 0.6 m deep along the arc, the corridor's width plus a cell on each
// side across it (for an arc that is not axis-aligned, the bounding box of
// that rectangle).
ObstacleShape ArcBlockage(const map::WarehouseMap& map, map::ArcIndex arc,
                          const GridConfig& grid = DefaultVehicleGrid());

class Vehicle {
 public:
  // A forklift standing still at `start` facing `heading_deg` at time `now`,
  // its estimate there too (covariance (2 cm, 2 cm, 0.5 deg)^2). Builds the
  // grid, the reflectors (DefaultReflectors), the kinematics, odometry,
  // sensor and EKF. kInvalidArgument for an invalid config or motion model,
  // a start node outside the map or a non-finite heading. `map` must outlive
  // the vehicle.
  static absl::StatusOr<Vehicle> Create(const map::WarehouseMap& map,
                                        const map::MotionModel& plan_motion, VehicleConfig config,
                                        map::NodeIndex start, double heading_deg, Ticks now);

  // Simulates up to `now` first, then follows `route` (replacing any earlier
  // one). An empty route: it brakes and stands where it is.
  void SetRoute(routing::Route route, Ticks now);
  // Simulates up to `now`, drops the route and brakes to a stop where it is.
  void StopHere(Ticks now);
  // Simulates whole control periods up to `t` (a `t` in the past does nothing).
  void AdvanceTo(Ticks t);

  Ticks now() const { return now_; }
  Pose2D true_pose() const { return truth_.pose; }
  Pose2D estimate() const { return ekf_.mean(); }
  double speed() const { return truth_.v; }  // m/s, true
  const routing::Route& route() const { return route_; }
  // The last route step whose node it reached (-1 before the first arrival).
  int reached_step() const { return reached_step_; }
  // At the last step's node, after its planned departure (its service is over).
  bool route_done() const;
  // Arrivals and departures since the last call, in order.
  std::vector<NodeEvent> TakeEvents();
  // The oldest problem not yet taken.
  std::optional<ProblemReport> TakeProblem();
  double battery() const { return battery_; }  // 0..1

  // Faults (the simulator's fault injection). An obstacle is what the
  // forklift's sensors see: its grid has it from now on (kInvalidArgument,
  // kAlreadyExists as OccupancyGrid::AddObstacle); the truth does not collide.
  absl::Status AddObstacle(absl::string_view id, const ObstacleShape& shape);
  absl::Status RemoveObstacle(absl::string_view id);  // kNotFound for an unknown id
  // The drive brakes and does not move until `until`.
  void Stall(Ticks until);
  Ticks stalled_until() const { return stall_until_; }
  // Physical max speed and turn rate scaled by `factor`; kInvalidArgument
  // unless factor is in (0, 1].
  absl::Status SetSpeedFactor(double factor);
  double speed_factor() const { return speed_factor_; }
  // The battery falls linearly from its level now to `to_level` over `over`
  // ticks (at once when `over` is 0). kInvalidArgument unless `to_level` is
  // in [0, 1] and `over` >= 0.
  absl::Status DrainBattery(double to_level, Ticks over);
  // Dead: brakes to a stop, never moves again, no events, no problems.
  void Kill();
  bool dead() const { return dead_; }

  // Another forklift's body as its safety scanner senses it (newer than the
  // last sensing of the same id, else ignored): while driving, the forklift
  // never goes faster than lets it stop config.protective_field.clearance_m
  // short of a body ahead (protective_field.h). A body not sensed again for
  // forget_after is dropped.
  void SenseBody(OtherBody body);
  // Whether the field holds its speed down now, and how many times it began to.
  bool protective_field_active() const { return field_active_; }
  int64_t protective_field_activations() const { return field_activations_; }

  // The true pose at its creation and at every control step since, not yet
  // taken (call it regularly: it grows by one sample per control period).
  std::vector<TraceSample> TakeTrace();

 private:
  enum class Mode { kIdle, kStanding, kDriving };

  Vehicle(const map::WarehouseMap& map, const map::MotionModel& plan_motion,
          const VehicleConfig& config, OccupancyGrid grid, Kinematics kinematics, Odometry odometry,
          LandmarkSensor sensor, Ekf ekf, const ForkliftState& start, map::NodeIndex start_node,
          Ticks now);

  // One control period.
  void Tick();
  VelocityCommand StandControl(Ticks t, bool can_drive);
  VelocityCommand DriveControl(Ticks t, bool can_drive);
  // Turns in place toward `heading` (radians), braking in time.
  VelocityCommand TurnToward(double heading) const;
  // Arrival at the node driven to, after a step.
  void CheckArrival();
  // PlanLocal for the leg being driven (and the arc after a pass-through).
  void ReplanDrive(Ticks t);
  // PlanLocal for the arc out of the node it stands at.
  void CheckNextArc(Ticks t);
  // Queues `problem` on the leg to step `leg`, unless already reported.
  void Report(NavProblem problem, int leg, map::NodeIndex from, map::NodeIndex to, Ticks t);

  // Route geometry.
  Point NodePoint(map::NodeIndex n) const;
  bool IsStop(int k) const;                                       // it must stop at step k's node
  double TopSpeed(map::NodeIndex from, map::NodeIndex to) const;  // now, on that arc
  double EndSpeed(int k) const;  // the most it may pass step k's node at
  Waypoint WaypointFor(int k) const;
  // The waypoint for PlanLocal, which times the arrival at the node itself:
  // its latest time moved on by the time the tolerance takes at top speed.
  Waypoint ForPlanLocal(Waypoint waypoint, double top_speed) const;
  double OutHeading(int k) const;  // radians, of the arc from step k to k + 1
  // Seconds to turn by `delta` radians at the current physical limits.
  double TurnSeconds(double delta) const;

  // The local path.
  void SetPath(std::vector<Point> path);
  // Moves the projection on the path on to `p`'s; the length left from it
  // (< 0 past the end).
  double Remaining(Point p);
  // The point `lookahead` metres on from the projection (past the end: on
  // the extension of the last segment).
  Point LookaheadPoint(double lookahead) const;
  // Where PlanLocal starts: the estimate, or its projection on the path when
  // the estimate's cell is not passable for the arc's corridor.
  Point PlanStart(Point estimate, const Corridor& corridor) const;

  const map::WarehouseMap* map_;
  map::MotionModel plan_motion_;
  VehicleConfig config_;
  Ticks period_;
  Ticks replan_period_;
  OccupancyGrid grid_;
  Kinematics kinematics_;
  Odometry odometry_;
  LandmarkSensor sensor_;
  Ekf ekf_;
  Eigen::Matrix2d measurement_covariance_;
  map::NodeVector<std::optional<double>> station_heading_;  // per node, radians
  ForkliftState truth_;
  Ticks now_;

  routing::Route route_;
  Mode mode_ = Mode::kIdle;
  int step_ = -1;                            // standing: at its node; driving: heading to it
  map::NodeIndex from_node_ = map::kNoNode;  // driving: the node it left (corridor end)
  map::NodeIndex at_node_ = map::kNoNode;    // the node it stands at, if any
  // The arc it is on or last drove (both the node when it stands at one).
  map::NodeIndex last_from_ = map::kNoNode;
  map::NodeIndex last_to_ = map::kNoNode;
  bool approach_ = false;         // driving, untimed, to step 0
  bool settled_ = true;           // standing: stopped on the node
  bool arrival_pending_ = false;  // standing at step 0 before its arrival time
  int reached_step_ = -1;
  Ticks last_event_time_ = -1;

  std::vector<Point> path_;
  std::vector<double> path_prefix_;  // path length from the start to point i
  size_t path_segment_ = 0;          // the segment of the last projection
  double path_along_ = 0.0;          // path length to the last projection
  Ticks next_replan_ = 0;
  bool blocked_ = false;       // no way along the arc driven / out of the node
  bool next_blocked_ = false;  // driving: no way along the arc after the node

  Ticks stall_until_ = 0;
  double speed_factor_ = 1.0;
  bool dead_ = false;
  double battery_ = 1.0;
  std::optional<double> drain_to_;  // a DrainBattery in progress: its target
  double drain_per_tick_ = 0.0;

  std::vector<OtherBody> others_;  // sensed, by id
  bool field_active_ = false;
  int64_t field_activations_ = 0;

  std::vector<NodeEvent> events_;
  std::deque<ProblemReport> problems_;
  std::set<std::pair<int, int>> reported_;  // (problem, step of the leg)
  bool late_ = false;                       // kExceededTime reported, and no arrival in time since
  std::vector<TraceSample> trace_;
};

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_VEHICLE_VEHICLE_H_
