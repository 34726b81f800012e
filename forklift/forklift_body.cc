#include "forklift/forklift_body.h"

#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"

namespace forklane::forklift {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;

map::NodeIndex NearestNode(const map::WarehouseMap& map, double x, double y) {
  map::NodeIndex best(0);
  double best_d = std::numeric_limits<double>::infinity();
  for (map::NodeIndex i : map.node_indices()) {
    const double d = std::hypot(map.node(i).x - x, map.node(i).y - y);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

class PhysicalBody final : public ForkliftBody {
 public:
  PhysicalBody(const map::WarehouseMap& map, sim::Vehicle vehicle) : map_(map), vehicle_(std::move(vehicle)) {}

  void Advance(Ticks now) override { vehicle_.AdvanceTo(now); }
  void SetRoute(routing::Route route, Ticks now) override { vehicle_.SetRoute(std::move(route), now); }
  const routing::Route& route() const override { return vehicle_.route(); }
  sim::Pose pose() const override {
    const sim::Pose2D p = vehicle_.estimate();
    return {p.x, p.y, sim::RadToDeg(p.theta)};
  }
  map::NodeIndex node() const override {
    const int step = vehicle_.reached_step();
    if (step >= 0 && static_cast<size_t>(step) < vehicle_.route().steps.size()) {
      return vehicle_.route().steps[static_cast<size_t>(step)].node;
    }
    const sim::Pose2D p = vehicle_.estimate();
    return NearestNode(map_, p.x, p.y);
  }
  int reached_step() const override { return vehicle_.reached_step(); }
  bool route_done() const override { return vehicle_.route_done(); }
  std::vector<sim::NodeEvent> TakeEvents() override { return vehicle_.TakeEvents(); }
  std::optional<BodyProblem> TakeProblem() override {
    const std::optional<sim::ProblemReport> p = vehicle_.TakeProblem();
    if (!p) return std::nullopt;
    BodyProblem out;
    switch (p->problem) {
      case sim::NavProblem::kNone: return std::nullopt;
      case sim::NavProblem::kExceededTime: out.problem = fleet_v1::PROBLEM_EXCEEDED_TIME; break;
      case sim::NavProblem::kObstacle: out.problem = fleet_v1::PROBLEM_OBSTACLE; break;
      case sim::NavProblem::kBlockedArc:
        out.problem = fleet_v1::PROBLEM_BLOCKED_ARC;
        out.arc_from = p->arc_from;
        out.arc_to = p->arc_to;
        break;
    }
    return out;
  }
  double battery() const override { return vehicle_.battery(); }
  double speed_factor() const override { return vehicle_.speed_factor(); }
  Ticks stalled_until() const override { return vehicle_.stalled_until(); }
  double speed_mps() const override { return vehicle_.speed(); }
  void SenseBody(const sim::OtherBody& body, Ticks now) override {
    vehicle_.AdvanceTo(now);
    vehicle_.SenseBody(body);
  }
  int64_t protective_field_activations() const override { return vehicle_.protective_field_activations(); }
  bool dead_and_still() const override { return vehicle_.dead() && vehicle_.speed() == 0.0; }
  std::vector<sim::TraceSample> TakeTrace() override { return vehicle_.TakeTrace(); }

  absl::Status ApplyFault(const fleet_v1::Fault& f, absl::string_view self, Ticks now) override {
    vehicle_.AdvanceTo(now);
    switch (f.kind()) {
      case fleet_v1::FAULT_KIND_BLOCK_ARC: {
        const std::optional<map::NodeIndex> a = map_.FindNode(f.arc().from());
        const std::optional<map::NodeIndex> b = map_.FindNode(f.arc().to());
        const std::optional<map::ArcIndex> arc = a && b ? map_.FindArc(*a, *b) : std::nullopt;
        if (!arc) return absl::InvalidArgumentError(absl::StrCat(f.id(), ": no arc ", f.arc().from(), " -> ", f.arc().to()));
        return vehicle_.AddObstacle(f.id(), sim::ArcBlockage(map_, *arc));
      }
      case fleet_v1::FAULT_KIND_OBSTACLE:
        return vehicle_.AddObstacle(f.id(), sim::CircleObstacle{{f.position().x(), f.position().y()}, f.radius_m()});
      case fleet_v1::FAULT_KIND_KILL_FORKLIFT:
        if (f.forklift_id() != self) {  // another forklift's wreck
          if (!f.has_position()) return absl::OkStatus();
          return vehicle_.AddObstacle(f.id(),
                                      sim::CircleObstacle{{f.position().x(), f.position().y()}, f.radius_m()});
        }
        if (!f.has_position()) vehicle_.Kill();  // (with a position: its own wreck, news to nobody)
        return absl::OkStatus();
      case fleet_v1::FAULT_KIND_STALL_FORKLIFT:
        own_[f.id()] = f.kind();
        vehicle_.Stall(now + SecondsToTicks(f.duration_s()));
        return absl::OkStatus();
      case fleet_v1::FAULT_KIND_SLOW_FORKLIFT:
        own_[f.id()] = f.kind();
        return vehicle_.SetSpeedFactor(f.speed_factor());
      case fleet_v1::FAULT_KIND_DRAIN_BATTERY:
        own_[f.id()] = f.kind();
        return vehicle_.DrainBattery(std::min(f.battery_level(), vehicle_.battery()), SecondsToTicks(f.drain_s()));
      default:
        return absl::InvalidArgumentError(absl::StrCat(f.id(), ": unknown kind ", static_cast<int>(f.kind())));
    }
  }

  void ClearFault(absl::string_view id, Ticks now) override {
    vehicle_.AdvanceTo(now);
    const auto own = own_.find(std::string(id));
    if (own == own_.end()) {
      (void)vehicle_.RemoveObstacle(id);  // not one it was told of: nothing to take away
      return;
    }
    switch (own->second) {
      case fleet_v1::FAULT_KIND_STALL_FORKLIFT: vehicle_.Stall(now); break;
      case fleet_v1::FAULT_KIND_SLOW_FORKLIFT: (void)vehicle_.SetSpeedFactor(1.0); break;
      case fleet_v1::FAULT_KIND_DRAIN_BATTERY: (void)vehicle_.DrainBattery(vehicle_.battery(), 0); break;
      default: break;
    }
    own_.erase(own);
  }

 private:
  const map::WarehouseMap& map_;
  sim::Vehicle vehicle_;
  std::map<std::string, fleet_v1::FaultKind> own_;  // its own faults still on
};

class IdealBody final : public ForkliftBody {
 public:
  IdealBody(const map::WarehouseMap& map, map::NodeIndex start, double heading_deg)
      : start_(start), follower_(map, start, heading_deg) {}

  void Advance(Ticks now) override { now_ = std::max(now_, now); }
  void SetRoute(routing::Route route, Ticks now) override {
    if (frozen_) return;
    Advance(now);
    follower_.SetRoute(std::move(route), now);
  }
  const routing::Route& route() const override { return follower_.route(); }
  sim::Pose pose() const override { return frozen_ ? *frozen_ : follower_.At(now_).pose; }
  map::NodeIndex node() const override {
    const int step = follower_.At(now_).reached_step;
    return step >= 0 ? follower_.route().steps[static_cast<size_t>(step)].node : start_;
  }
  int reached_step() const override { return follower_.At(now_).reached_step; }
  bool route_done() const override { return !frozen_ && follower_.At(now_).done; }
  std::vector<sim::NodeEvent> TakeEvents() override {
    if (frozen_) return {};
    return follower_.TakeEvents(now_);
  }
  std::optional<BodyProblem> TakeProblem() override { return std::nullopt; }
  double battery() const override { return 1.0; }
  double speed_factor() const override { return 1.0; }
  Ticks stalled_until() const override { return 0; }
  double speed_mps() const override { return 0.0; }  // not modelled: its relayed poses are not carried forward
  void SenseBody(const sim::OtherBody&, Ticks now) override { Advance(now); }
  int64_t protective_field_activations() const override { return 0; }
  bool dead_and_still() const override { return frozen_.has_value(); }
  std::vector<sim::TraceSample> TakeTrace() override { return {}; }

  absl::Status ApplyFault(const fleet_v1::Fault& f, absl::string_view self, Ticks now) override {
    Advance(now);
    if (f.kind() == fleet_v1::FAULT_KIND_KILL_FORKLIFT && f.forklift_id() == self && !f.has_position()) {
      frozen_ = follower_.At(now_).pose;  // an ideal forklift stops dead
      return absl::OkStatus();
    }
    // What the world holds (an obstacle, a closed arc, another's wreck) is
    // the services' to route around; only a fault meant for this forklift
    // is worth a warning when it does nothing.
    if (f.forklift_id() == self) {
      spdlog::warn("fault {} ({}) has no effect on an ideal forklift (--motion ideal)", f.id(),
                   fleet_v1::FaultKind_Name(f.kind()));
    } else {
      spdlog::debug("fault {} ({}) of the world: an ideal forklift does not sense it", f.id(),
                    fleet_v1::FaultKind_Name(f.kind()));
    }
    return absl::OkStatus();
  }
  void ClearFault(absl::string_view, Ticks now) override { Advance(now); }

 private:
  map::NodeIndex start_;
  sim::RouteFollower follower_;
  Ticks now_ = 0;
  std::optional<sim::Pose> frozen_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<ForkliftBody>> MakeBody(MotionKind kind, const map::WarehouseMap& map,
                                                       const map::MotionModel& motion, map::NodeIndex start,
                                                       double heading_deg, uint64_t seed, Ticks now) {
  if (kind == MotionKind::kIdeal) {
    auto body = std::make_unique<IdealBody>(map, start, heading_deg);
    body->Advance(now);
    return body;
  }
  sim::VehicleConfig config;
  config.seed = seed;
  absl::StatusOr<sim::Vehicle> vehicle = sim::Vehicle::Create(map, motion, config, start, heading_deg, now);
  if (!vehicle.ok()) return vehicle.status();
  return std::make_unique<PhysicalBody>(map, *std::move(vehicle));
}

}  // namespace forklane::forklift
