// -----------------------------------------------------------------------------
// File: supervisor.h
// -----------------------------------------------------------------------------
//
// Fleet supervision: the decisions of the fleet monitor (Vivaldini et al.
// 2010, Steps 4-6), free of any middleware. The Supervisor follows every
// forklift through its life (a Hello, progress reports, a Goodbye or a lost
// link, the ticks of the clock) and the operator's faults, and answers each
// event with commands for the forklifts and the operator: send this route,
// stop, a body seen nearby, a fault notice, a fleet event (a state change,
// an alert), a link to end, a log line. It never writes to a stream: each
// call hands its commands, in order, to the CommandSink the caller gives it,
// and the service (services/fleet_monitor/) carries them out. They are
// handed over as soon as they are decided, before the call's next port
// call: a forklift rerouted in the middle of a flow (one crossing a stuck
// forklift, say) gets its route at once, not after the rest of the flow's
// calls to routing and allocation, during which it would drive the old one.
//
// It owns the core's ProgressMonitor (status 0/1/2 from the time windows),
// the record of each forklift beyond its link (home, last node, order,
// battery, drive, executed trajectory, the last route sent), the book of
// faults and wrecks, the arcs closed in routing for them, order completion
// and the policy (docs/fleet-monitor.md):
//   * status 1 (late, a blocked arc, an obstacle): routing's Replan from
//     where the forklift really is (mid-arc: from the node ahead), and the
//     forklifts crossing it rerouted in turn; a forklift stuck behind others
//     has those rerouted first and its remaining stops planned afresh. The
//     new route leaves no sooner than routing's answers take to come (1.5
//     times the longest of the last 64 calls, warehouse time): a forklift
//     cannot leave on a route before it has it;
//   * status 2 (a fault, silence, a lost link, no route left): stop it,
//     release it in routing and task allocation (its orders are queued
//     again), leave its wreck (a fault the others are told of, its arcs
//     closed in routing), alert the operator;
//   * a Goodbye signs off (out of service, no alert, no wreck); a new Hello
//     starts a forklift afresh where it stands (its order requeued, its old
//     reservations dropped, its wreck towed);
//   * clearing a world fault reopens its arcs and brings back the forklifts
//     it had hemmed in; clearing a wreck brings back its forklift.
// It reaches routing and task allocation only through the ports (ports.h).
//
// Thread-safe: calls for different forklifts may run at once (a forklift's
// own events come one at a time, from its stream). The state is guarded by
// one mutex, which is never held across a port call: a slow replan of one
// forklift does not hold up the reports of the others. Times are warehouse
// ticks (ms) of `clock`.
#ifndef FORKLANE_CORE_FLEET_SUPERVISOR_H_
#define FORKLANE_CORE_FLEET_SUPERVISOR_H_

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <utility>
#include <string>
#include <variant>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/common/recent_max.h"
#include "core/common/time.h"
#include "core/fleet/body_grid.h"
#include "core/fleet/clock.h"
#include "core/fleet/faults.h"
#include "core/fleet/ports.h"
#include "core/fleet/progress_monitor.h"
#include "core/map/warehouse_map.h"

namespace forklane::fleet {

// --- Events in -------------------------------------------------------------

struct Pose {
  double x = 0.0;  // metres
  double y = 0.0;
  double heading_deg = 0.0;  // counter-clockwise from +x
};

// The first message of a forklift's link.
struct Hello {
  std::string forklift;
  map::NodeIndex node = map::kNoNode;  // where it stands
  double heading_deg = 0.0;
  std::optional<double> battery;  // 0..1; absent: unknown (taken as full)
};

// The forklift arrived at (or departed from) a node, at its own clock.
struct NodeEvent {
  map::NodeIndex node = map::kNoNode;
  bool departed = false;
  Ticks time = 0;
};

// One progress report, its node ids resolved (services/fleet_monitor/convert.h).
struct ForkliftReport {
  std::optional<Ticks> time;  // warehouse time of the observation; absent: now
  std::optional<Pose> pose;
  std::optional<map::NodeIndex> reached_node;
  Problem problem = Problem::kNone;
  map::NodeIndex arc_from = map::kNoNode;  // kBlockedArc
  map::NodeIndex arc_to = map::kNoNode;
  bool route_done = false;
  std::optional<double> battery;            // absent: unchanged
  std::vector<NodeEvent> node_events;       // since the last report, oldest first
  std::optional<double> speed_factor;       // its drive's top speed now, in (0, 1]
  std::optional<double> stalled_until_s;    // its drive is stopped until then
  std::optional<double> speed_mps;          // along its heading
};

// --- What the supervisor knows ----------------------------------------------

// A forklift as the fleet listing shows it.
struct ForkliftView {
  std::string id;
  ForkliftState state = ForkliftState::kIdle;
  std::optional<Position> position;  // of its last report (not followed out of service)
  Ticks last_report = 0;
  double lateness_s = 0.0;
  std::optional<DispatchedRoute> route;  // the last sent, while connected and not idle
  // Where that route ends (kNoNode without one), also in a view without it.
  map::NodeIndex destination_node = map::kNoNode;
  map::NodeIndex last_node = map::kNoNode;
  map::NodeIndex home_node = map::kNoNode;  // of its first Hello
  std::string order_id;                     // the order its route serves, until done
  std::string last_done_order_id;
  double battery = 1.0;
};

// A state change, an alert or both, for the operator (WatchFleet).
struct FleetEvent {
  Ticks time = 0;
  std::string forklift;
  std::optional<ForkliftView> status;  // the state it changed to
  std::string alert;                   // status 2: an operator alert, in words
  std::string note;                    // why and what routing did
};

// The executed trajectory of a forklift, from its NodeEvents: each visit
// holds its node during [arrive, depart]; the last one of a forklift in
// service has no depart yet.
struct Visit {
  map::NodeIndex node = map::kNoNode;
  Ticks arrive = 0;
  std::optional<Ticks> depart;
};
struct Trajectory {
  std::string forklift;
  std::vector<Visit> visits;
  bool out_of_service = false;
};

// Counts since the start (counters) and the state now (gauges).
struct SupervisorStats {
  int64_t reports = 0;       // progress reports accepted for checking
  int64_t reroutes = 0;      // status 1 decisions acted on
  int64_t alerts = 0;        // operator alerts raised
  int64_t waits = 0;         // forklifts routing could not move, told to wait in service
  int64_t sent_home = 0;     // forklifts routing could not move on their mission, sent home instead
  int64_t orders_done = 0;   // orders task allocation recorded as done
  std::array<int64_t, kNumFaultKinds> faults_injected{};  // by FaultKind, wrecks included
  std::array<int, 4> forklifts{};  // by ForkliftState
  int faults_active = 0;
  int closed_arcs = 0;  // closed in routing for a fault or a wreck
};

// Told of every change of the supervisor's stats, as it happens, while the
// supervisor holds its lock: so that whoever sees the state changed (the
// fleet listing, an event) also sees the stats changed (the service's
// metrics). It must be quick and must not call the supervisor.
class StatsObserver {
 public:
  virtual ~StatsObserver() = default;
  virtual void StatsChanged(const SupervisorStats& stats) = 0;
};

// --- The body relay ----------------------------------------------------------

// Forklifts this close (centre to centre, metres) are told of each other's
// bodies (BodySeen): the protective field's reach and room for both to move
// between two reports.
double BodyRelayRangeM();
// A body standing still is relayed again to a forklift that already has that
// pose only this often (its receivers keep a body 10 s:
// ProtectiveFieldConfig::forget_after); a moving one goes with every report.
inline constexpr Ticks kBodyRefresh = 5 * kTicksPerSecond;

// --- Commands out -----------------------------------------------------------
//
// Directives to one forklift (a route, a stop) carry a sequence number that
// grows with every directive to it: one older than the last delivered is
// stale (two threads may carry out their commands in either order) and must
// be dropped.

struct SendRoute {
  std::string forklift;
  DispatchedRoute route;
  int64_t seq = 0;
};
struct StopForklift {  // stand still where you are
  std::string forklift;
  std::string reason;
  int64_t seq = 0;
};
// Another forklift's body near `to` (the simulator's stand-in for their
// safety scanners).
struct BodySeen {
  std::vector<std::string> to;
  std::string forklift;
  Pose pose;
  double speed_mps = 0.0;
  Ticks time = 0;
};
struct SendFault {
  std::vector<std::string> to;
  Fault fault;
  bool targeted = false;  // the fault of the forklift `to` names alone (its loss is an error)
};
struct SendFaultCleared {
  std::vector<std::string> to;
  std::string fault_id;
};
// Ends the forklift's link: if it still speaks, it comes back through a new
// Hello.
struct EndLink {
  std::string forklift;
};
struct PublishEvent {
  FleetEvent event;
};
enum class LogLevel { kDebug, kInfo, kWarn, kError };
struct LogLine {
  LogLevel level = LogLevel::kInfo;
  std::string text;  // "event phrase key=value ..."
};

using Command =
    std::variant<SendRoute, StopForklift, BodySeen, SendFault, SendFaultCleared, EndLink, PublishEvent, LogLine>;
using Commands = std::vector<Command>;

// Where a call's commands go: Execute is called with each batch, in order,
// never while the supervisor holds its lock.
class CommandSink {
 public:
  virtual ~CommandSink() = default;
  virtual void Execute(const Commands& commands) = 0;
};

// The commands of one call: kept until Flush (before each port call) or the
// end of the call (the destructor) hands them to the sink.
class Outbox {
 public:
  explicit Outbox(CommandSink& sink) : sink_(sink) {}
  ~Outbox() { Flush(); }
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  void push_back(Command command) { pending_.push_back(std::move(command)); }
  CommandSink& sink() const { return sink_; }
  void Flush() {
    if (pending_.empty()) return;
    Commands batch;
    batch.swap(pending_);
    sink_.Execute(batch);
  }

 private:
  CommandSink& sink_;
  Commands pending_;
};

class Supervisor {
 public:
  // `routing` may be null (status 1 is then an alert: nothing can be
  // replanned), `allocation` too (no order states reported), `observer`
  // too. `map`, `clock`, the ports and the observer must outlive the
  // supervisor.
  Supervisor(const map::WarehouseMap& map, const Clock& clock, MonitorConfig config, RoutingPort* routing,
             AllocationPort* allocation, StatsObserver* observer = nullptr);

  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  const MonitorConfig& config() const { return config_; }

  // A forklift's link opens with `hello`: it starts afresh where it stands
  // (an order it still had is requeued, its reservations of any earlier
  // life dropped, its wreck towed), registered in routing there, idle; the
  // world's faults are sent to it. Errors: kInvalidArgument for an empty id
  // or a node off the map, kAlreadyExists while it is connected.
  absl::Status Connect(const Hello& hello, CommandSink& sink);

  // Its link ended: after a Goodbye (`goodbye` says why) it signs off; else
  // it lost its link (status 2). Nothing is decided after Stop().
  void Disconnect(const std::string& forklift, const std::optional<std::string>& goodbye, CommandSink& sink);

  // A progress report of a connected forklift. Refused (commands may still
  // come: a body seen) with kInvalidArgument
  // for a speed factor outside (0, 1], a stalled-until time that is not a
  // time >= 0, and the ProgressMonitor's errors (out of service: kFailed-
  // Precondition; older than the last report: kInvalidArgument).
  absl::Status Report(const std::string& forklift, const ForkliftReport& report, CommandSink& sink);

  // Sends a route to a connected forklift, for `order_id` ("" for none):
  // the order is done once its last unload is. Errors: kNotFound when not
  // connected, and ProgressMonitor::AssignRoute's; kDeadlineExceeded, with
  // nothing sent, when `deadline` (the caller's, in wall time) passed before
  // the supervisor could act: a caller that gave up takes the route for not
  // sent and releases it in routing, so it must not reach the forklift.
  absl::Status Dispatch(const std::string& forklift, DispatchedRoute route, std::string order_id, CommandSink& sink,
                        absl::Time deadline = absl::InfiniteFuture());

  // The clock ticked: silent forklifts are taken out (status 2, their links
  // ended) and stalls whose time is over end. Call it periodically.
  // `waiting`: forklifts whose link has delivered a message the caller has
  // not handed over yet (it waits for a thread): they are not silent.
  void Tick(CommandSink& sink, absl::flat_hash_set<std::string> waiting = {});

  // Waits up to `wait` for forklifts queued for a reroute (those crossing one
  // told to wait at the end of a chain of reroutes, those whose route passes
  // a new wreck) and reroutes them, round after round, until none is left;
  // false when none came (or the supervisor stops). Tick does it too; a
  // service calls this in a loop on a thread of its own, so that they are
  // rerouted at once without holding up the report that queued them.
  bool RerouteDeferred(CommandSink& sink, absl::Duration wait);

  // Injects a fault into the simulated world (NormalizeFault first): a world
  // fault goes to every connected forklift, a forklift's fault to it alone.
  // Errors: NormalizeFault's; kNotFound for a forklift that is not
  // connected; kFailedPrecondition for one out of service. Returns the fault
  // as stored.
  absl::StatusOr<Fault> InjectFault(Fault fault, CommandSink& sink);
  // Ends a fault and returns it as it was; kNotFound for an unknown or
  // cleared id.
  absl::StatusOr<Fault> ClearFault(const std::string& id, CommandSink& sink);

  // The monitor stops: links that end now are its own shutdown, not lost.
  void Stop();

  // Every forklift known, in id order.
  // Without `with_routes`, the views leave the routes out (their
  // destination_node stays): a fleet of long routes is not copied for a
  // listing that drops them.
  std::vector<ForkliftView> Fleet(bool with_routes = true) const;
  // In id order: the visits kept (MonitorConfig::trajectory_retention).
  std::vector<Trajectory> Trajectories() const;
  // Every visit that ended at or after this time is among them: 0 when all
  // are kept, else now less the retention.
  Ticks TrajectoriesKeptSince() const;
  std::vector<Fault> ActiveFaults() const;       // oldest first
  SupervisorStats stats() const;

 private:
  // What the supervisor keeps of a forklift beyond the ProgressMonitor.
  struct Record {
    bool connected = false;
    map::NodeIndex home_node = map::kNoNode;  // of its first Hello
    map::NodeIndex last_node = map::kNoNode;  // the last node reached (or of the last Hello)
    std::string order_id;      // the order its current route serves, until done
    int order_done_step = -1;  // the route step whose service (the last unload) finishes it
    std::string last_done_order_id;
    std::deque<Visit> trajectory;  // the visits kept (MonitorConfig::trajectory_retention)
    bool out_of_service = false;
    double battery = 1.0;
    double speed_factor = 1.0;     // as last reported
    double stalled_until_s = 0.0;  // as last reported
    std::optional<double> heading_deg;
    bool stuck = false;  // out of service only because routing found no way for it
    // x, y as last reported, also out of service (its body still counts for
    // the others: BodySeen).
    std::optional<Position> position;
    DispatchedRoute route;  // the last route sent
    int64_t directives = 0;  // routes and stops sent so far (their sequence)
    int64_t link = 0;        // its links so far (Hellos): one relay per link
    // In bodies_ while connected with a position: its cell there.
    std::optional<BodyGrid<std::string>::Cell> cell;
    // The body relay (RelayBody): the pose last relayed to all in range, its
    // time, and who has it (at which of their links).
    std::optional<Pose> relayed;
    double relayed_speed = 0.0;
    Ticks relayed_at = 0;
    absl::flat_hash_map<std::string, int64_t> relayed_to;
  };
  using Out = Outbox;

  void AddEvent(Record& r, const NodeEvent& event) const;
  bool OrderFinished(const std::string& id, const Record& r, const ForkliftReport& report) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void Act(const std::string& id, const Decision& decision, int depth, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void Reroute(const std::string& id, const Decision& decision, int depth, FleetEvent& event, Out& out)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Reroutes the forklifts `crossing` (routing's answer for `id`) at `depth`;
  // at kMaxRerouteDepth, queues them for RerouteDeferred instead.
  void RerouteCrossing(const std::string& id, const std::vector<std::string>& crossing, const std::string& reason,
                       int depth, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // RerouteCrossing of `through` (in that order, soonest at the arc first)
  // on MonitorConfig::fan_out_parallel threads, this one among them, each
  // taking the next forklift; their commands go to `out`'s sink, one batch
  // at a time.
  void FanOut(const std::string& id, const std::vector<std::string>& through, const std::string& reason, int depth,
              Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // Routing could not move `id`, a sound forklift: it waits where routing
  // now parks it (`stuck`'s node, from its start), in service, its orders
  // back in the queue, and those planned through that node go round it
  // (at `depth` + 1).
  void WaitInPlace(const std::string& id, const ReplanResult& stuck, const std::string& why, int depth,
                   FleetEvent& event, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // Reroutes the queued forklifts (deferred_reroutes_), round after round,
  // until none is left.
  void RerouteDeferred(Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // Before it waits: routing could not move `id` on its mission; when it is
  // away from home and routing finds a way there, it drives home (its orders
  // back in the queue). Returns whether it does.
  bool GoHome(const std::string& id, const ReplanResult& stuck, const std::string& why, FleetEvent& event, Out& out)
      ABSL_LOCKS_EXCLUDED(mu_);
  absl::StatusOr<ReplanResult> Replan(const std::string& id, const Decision& decision, Out& out)
      ABSL_LOCKS_EXCLUDED(mu_);
  // When a forklift routing could not move (`stuck`) may leave on a new
  // mission: at its node, not stalled (`r`, if known), and its route there.
  Ticks LeaveAfterStuck(const Record* r, const ReplanResult& stuck) const ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // The stuck forklift's remaining stops planned afresh from where it stands.
  absl::StatusOr<ReplanResult> PlanRest(const std::string& id, const Decision& decision,
                                        const ReplanResult& stuck, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void TakeOut(const std::string& id, const Decision& decision, FleetEvent& event, Out& out)
      ABSL_LOCKS_EXCLUDED(mu_);
  void SignOff(const std::string& id, const std::string& reason, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // Out of service (its trajectory closed at `time`) and released in task
  // allocation (its orders queued again) and routing; with `stays_at`, its
  // body stays there: routing parks it at that node for good instead, if it
  // can (not when another forklift holds the node then or later). Returns
  // whether routing parked it.
  bool Release(const std::string& id, Ticks time, Out& out, map::NodeIndex stays_at = map::kNoNode)
      ABSL_LOCKS_EXCLUDED(mu_);
  void ReleaseInAllocation(const std::string& id, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void ReleaseInRouting(const std::string& id, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void ReportDone(const std::string& id, const std::string& order_id, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void LeaveWreck(const std::string& id, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void TowWreckOf(const std::string& id, absl::string_view why, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void ReopenArcsOf(const Fault& cleared, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  void SetArcsInRouting(const std::vector<map::ArcIndex>& arcs, bool open, const std::string& fault_id, Out& out)
      ABSL_LOCKS_EXCLUDED(mu_);
  // The route as the last one sent to `id` (and a command), if connected.
  void SendRouteTo(const std::string& id, DispatchedRoute route, Out& out) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::vector<std::string> ConnectedBut(absl::string_view except) const ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // The connected forklifts in service but `except` whose last route sent
  // drives one of `arcs` (in either direction) from the arc it is on now to
  // its end, the one planned onto the first of them soonest first (then by id).
  std::vector<std::string> RoutesAhead(const std::vector<map::ArcIndex>& arcs, absl::string_view except) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void RelayBody(const std::string& id, const ForkliftReport& report, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  // Puts `id` in bodies_ where it is now, or takes it out (not connected, no position).
  void PlaceBody(const std::string& id, Record& r) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Whether `id` is told of the bodies near it: connected, with a position,
  // and on a route (moving or rerouting). A forklift standing idle or out of
  // service does not drive, so its protective field needs none.
  bool WantsBodies(const std::string& id, const Record& r) const ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // The bodies within range of `id` as last relayed, to it alone: a
  // forklift whose route starts learns at once of those standing still.
  void SendBodiesNear(const std::string& id, Record& r, Out& out) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status ReportHeard(const std::string& id, const ForkliftReport& report, Out& out) ABSL_LOCKS_EXCLUDED(mu_);
  std::optional<ForkliftView> ViewOf(const std::string& id) const ABSL_SHARED_LOCKS_REQUIRED(mu_);
  ForkliftView ViewOf(const ForkliftSnapshot& snapshot, bool with_route = true) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void UpdateGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void UpdateFaultGauges() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Count(int64_t& counter) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void StatsChanged() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  Ticks Now() const { return clock_.Now(); }

  const map::WarehouseMap& map_;
  const Clock& clock_;
  const MonitorConfig config_;
  RoutingPort* const routing_;
  AllocationPort* const allocation_;
  StatsObserver* const observer_;

  // How long routing's Replan and PlanMission took (warehouse ticks): the
  // lead of a replanned route's departure.
  Ticks RoutingLead() const ABSL_LOCKS_EXCLUDED(lead_mu_);
  void RoutingTook(Ticks took) ABSL_LOCKS_EXCLUDED(lead_mu_);
  mutable absl::Mutex lead_mu_;
  RecentMax routing_took_ ABSL_GUARDED_BY(lead_mu_){64};

  mutable absl::Mutex mu_;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  ProgressMonitor monitor_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, Record> records_ ABSL_GUARDED_BY(mu_);
  FaultBook faults_ ABSL_GUARDED_BY(mu_);
  // Forklifts whose report is being handled, its commands carried out
  // included (a replan may take a while, a write to a slow stream may
  // block): their next report waits on the link, so they are not silent.
  absl::flat_hash_set<std::string> acting_ ABSL_GUARDED_BY(mu_);
  // The connected forklifts with a position, by cell of BodyRelayRangeM().
  BodyGrid<std::string> bodies_ ABSL_GUARDED_BY(mu_){BodyRelayRangeM()};
  // Arcs closed in routing because a forklift reported them blocked or a
  // wreck stands in them; reopened when the fault behind them is cleared.
  absl::flat_hash_set<map::ArcIndex> closed_arcs_ ABSL_GUARDED_BY(mu_);
  SupervisorStats stats_ ABSL_GUARDED_BY(mu_);
  // Forklifts to reroute from a queue (RerouteDeferred, Tick):
  // they cross one told to wait at the last level of a chain
  // (kMaxRerouteDepth in supervisor.cc), or their route passes a new wreck.
  struct DeferredReroute {
    std::string forklift;
    std::string reason;
  };
  std::vector<DeferredReroute> deferred_reroutes_ ABSL_GUARDED_BY(mu_);
  // Fan-outs under way: the forklifts whose route drives a newly blocked arc
  // being rerouted (Act); the queue waits for them.
  int fan_outs_ ABSL_GUARDED_BY(mu_) = 0;
  // Forklifts being rerouted now (Reroute, on some thread): how many times.
  absl::flat_hash_map<std::string, int> rerouting_ ABSL_GUARDED_BY(mu_);
};

// "debug", "info", "warn", "error".
absl::string_view LogLevelName(LogLevel level);

}  // namespace forklane::fleet

#endif  // FORKLANE_CORE_FLEET_SUPERVISOR_H_
