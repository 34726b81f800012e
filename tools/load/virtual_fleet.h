// -----------------------------------------------------------------------------
// File: virtual_fleet.h
// -----------------------------------------------------------------------------
//
// The virtual forklifts of forklane-load: each one speaks exactly the
// protocol of forklane-forklift (forklift/forklift_agent.cc) on its own
// FleetMonitor.Connect stream over its own channel (its own TCP connection):
// a Hello where it stands, a Progress report every report period (pose,
// node events, the node reached, route done, its drive's speed factor and
// stall), routes and stops from the monitor, faults (a kill stops it dead:
// it reports PROBLEM_FAULT once and closes its stream for good), BodySeen of
// its neighbours, and a Goodbye when the run ends. It drives with the ideal
// motion on the warehouse clock (virtual_body.h), delays included.
//
// Every stream is a grpc::ClientBidiReactor (gRPC's callback API): the
// streams' reads and writes complete on gRPC's own few callback threads, and
// one ticker thread makes every forklift's reports on time; no thread per
// stream. A forklift whose stream drops reconnects (100 ms, then up to 2 s
// apart), as forklane-forklift does.
//
// What it measures (docs/load-test.md):
//   * report handling: from a report's write to the first BodySeen of that
//     report (forklift and report time) arriving at any other virtual
//     forklift, through the monitor's body relay;
//   * the routes each forklift received (wall and warehouse time), for route
//     delivery and fault-to-route;
//   * dropped streams: streams that ended without the forklift ending them
//     (no Goodbye of its own, not dead);
//   * its executed trajectory (its own node events, exact).
#ifndef FORKLANE_TOOLS_LOAD_VIRTUAL_FLEET_H_
#define FORKLANE_TOOLS_LOAD_VIRTUAL_FLEET_H_

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/fleet/clock.h"
#include "core/map/warehouse_map.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "tools/load/stats.h"
#include "tools/load/virtual_body.h"

namespace forklane::load {

struct FleetConfig {
  std::string fleet_address;  // the fleet monitor, host:port
  absl::Duration report_period = absl::Milliseconds(100);  // wall
  double time_scale = 1.0;
  // Local delays (not announced to the system: the forklift's own drive
  // misbehaves), per moving forklift per warehouse hour, and their size.
  double stalls_per_hour = 0.0;
  double stall_s = 20.0;  // warehouse seconds
  double slows_per_hour = 0.0;
  double slow_factor = 0.5;
  double slow_s = 60.0;  // warehouse seconds
  uint64_t seed = 1;
};

struct ForkliftInit {
  std::string id;
  map::NodeIndex node = map::kNoNode;
  double heading_deg = 0.0;
};

struct FleetCounters {
  std::atomic<int64_t> hellos{0};           // streams that said Hello (the first and reconnections)
  std::atomic<int64_t> reports{0};          // Progress reports written (completed writes)
  std::atomic<int64_t> reports_skipped{0};  // due while the previous write was still under way
  std::atomic<int64_t> routes{0};
  std::atomic<int64_t> stops{0};
  std::atomic<int64_t> faults{0};
  std::atomic<int64_t> bodies_seen{0};
  std::atomic<int64_t> dropped_streams{0};
  // Links the monitor ended on purpose (it cancels them: a forklift taken
  // for silent, or brought back after a fault cleared, comes back through a
  // new Hello). Not dropped streams: the transport did not fail.
  std::atomic<int64_t> links_ended_by_monitor{0};
  std::atomic<int64_t> bad_routes{0};
  std::atomic<int64_t> stalls{0};
  std::atomic<int64_t> slows{0};
  std::atomic<int64_t> killed{0};
  std::atomic<int64_t> blocked_reports{0};
  // The ticker (one thread that reports for every forklift): its longest pass
  // over the fleet and when it ended (wall ms since the run began), and the
  // longest time it spent on one forklift (waiting for its lock, making and
  // queueing its report) and on whom. A pass longer than the monitor's
  // silence window makes forklifts that did nothing wrong seem silent.
  std::atomic<int64_t> ticker_pass_max_us{0};
  std::atomic<int64_t> ticker_pass_max_at_ms{0};
  std::atomic<int64_t> ticker_one_max_us{0};
  std::atomic<int64_t> ticker_one_max_index{-1};  // into the fleet's forklifts, in their order
};

// A route received: when (wall seconds since the run began, and warehouse ticks).
struct RouteArrival {
  double wall_s = 0;
  Ticks time = 0;
  // The arcs watched when it came (VirtualFleet::WatchArc) that it drives
  // ahead of where the forklift then was: their watch numbers.
  std::vector<int> drives_watched;
};

// A blocked arc as the tool injected it (FaultRoutes).
struct BlockedArcRun {
  double blocked_s = 0;       // wall s when the tool blocked it
  double first_report_s = 0;  // when a forklift first reported it
  int watch = -1;             // VirtualFleet::WatchArc's number for it
  std::vector<std::string> drove_at_block;  // whose route ahead drove it then
};
struct FaultRouteFigures {
  std::vector<LatencySample> samples;  // the first report to each new route, wall ms
  int64_t missing = 0;                 // needed one, none within 30 s
  int64_t not_needed = 0;              // rerouted off it before the report
};
// Fault to route for one blocked arc: from its first report to the next route
// of every forklift whose route ahead drove it at that report: one that drove
// it when it was blocked and had no other route since, or whose last route
// before the report (given in between, routing not knowing yet) drove it.
// `ids`: every forklift; `routes`: the routes each received, in order.
FaultRouteFigures FaultRoutes(const BlockedArcRun& arc, const std::vector<std::string>& ids,
                              const std::function<std::vector<RouteArrival>(const std::string&)>& routes);

// `t` as it stood at `end_s`: visits that began after it are dropped, and a
// departure after it is taken back (the forklift was still there then). The
// trajectories of a fleet are compared at one instant; a forklift whose
// reporter had driven its body on after that instant would otherwise seem to
// arrive where another still stands.
void CutTrajectoryAt(::forklane::fleet::v1::Trajectory& t, double end_s);

class VirtualFleet {
 public:
  // `map` and `clock` must outlive the fleet. `run_start` is the wall instant
  // the run's times count from.
  VirtualFleet(const map::WarehouseMap& map, const fleet::Clock& clock, FleetConfig config,
               std::vector<ForkliftInit> forklifts, absl::Time run_start);
  ~VirtualFleet();
  VirtualFleet(const VirtualFleet&) = delete;
  VirtualFleet& operator=(const VirtualFleet&) = delete;

  // Opens every stream and starts the ticker.
  void Start();
  // Forklifts whose stream is up (its Hello written) now.
  int connected() const;
  int size() const { return static_cast<int>(forklifts_.size()); }
  // Every forklift says Goodbye and closes its stream; waits up to `grace`
  // for the streams to end, then cancels the rest. Idempotent.
  void Stop(absl::Duration grace);

  const FleetCounters& counters() const { return counters_; }
  // The id of the index-th forklift (FleetCounters::ticker_one_max_index).
  std::string IdAt(int64_t index) const;
  LatencySeries& report_handling() { return report_handling_; }

  // The forklifts (ids) whose route ahead drives arc a-b.
  std::vector<std::string> RoutesThrough(map::NodeIndex a, map::NodeIndex b);
  // A random forklift moving now that is not dead (empty if none).
  std::string RandomMovingForklift(std::mt19937_64& rng);
  // The arc (pair of nodes) most routes ahead drive now, if any.
  std::optional<std::pair<map::NodeIndex, map::NodeIndex>> BusiestArc();
  // From now on, each route received notes whether it drives arc a-b ahead
  // (RouteArrival::drives_watched, by the number returned): a route planned
  // through a blocked arc before routing knew it is one more that must change.
  int WatchArc(map::NodeIndex a, map::NodeIndex b);
  // When the first report of a blocked arc under `fault_id` was written
  // (wall seconds since the run began).
  std::optional<double> FirstBlockReport(const std::string& fault_id) const;
  std::vector<RouteArrival> Routes(const std::string& id) const;
  // Ids of the forklifts killed (that reported their fault).
  std::vector<std::string> Killed() const;
  // The executed trajectories (as FleetMonitor.GetTrajectories would have
  // them), from each forklift's own node events, every one up to the same
  // instant (CutTrajectoryAt): the clock when it is called.
  ::forklane::fleet::v1::GetTrajectoriesResponse Trajectories();

 private:
  struct Forklift;
  class Session;

  void Tick();
  void TickOne(Forklift& f, absl::Time now, double dt_s);
  // Adds a node event to the forklift's own trajectory; under f.mu.
  void Record(Forklift& f, const sim::NodeEvent& e);
  // The report of now (advances the body); under f.mu.
  ::forklane::fleet::v1::ForkliftMessage Report(Forklift& f, Ticks now, double wall_s);
  void OnMessage(Forklift& f, const ::forklane::fleet::v1::MonitorMessage& m);
  void Connect(Forklift& f);
  double WallS(absl::Time t) const { return absl::ToDoubleSeconds(t - run_start_); }

  const map::WarehouseMap& map_;
  const fleet::Clock& clock_;
  const FleetConfig config_;
  const absl::Time run_start_;
  std::vector<std::unique_ptr<Forklift>> forklifts_;
  absl::flat_hash_map<std::string, Forklift*> by_id_;
  FleetCounters counters_;
  LatencySeries report_handling_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> ticker_stop_{false};
  std::thread ticker_;
  mutable absl::Mutex faults_mu_;
  std::map<std::string, double> first_block_report_ ABSL_GUARDED_BY(faults_mu_);
  std::vector<std::pair<map::NodeIndex, map::NodeIndex>> watched_arcs_ ABSL_GUARDED_BY(faults_mu_);
  mutable absl::Mutex random_mu_;
  std::mt19937_64 rng_ ABSL_GUARDED_BY(random_mu_);
};

}  // namespace forklane::load

#endif  // FORKLANE_TOOLS_LOAD_VIRTUAL_FLEET_H_
