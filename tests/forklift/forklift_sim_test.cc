// The simulated forklift binary against a real fleet monitor and a real
// routing service on loopback, all on one warehouse clock at 20x: it follows a
// dispatched mission to the end (status 0, done, never rerouted), and when it
// is killed the monitor notices the silence and raises the alert (status 2).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "prometheus/text_serializer.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/common/warehouse_clock.h"
#include "services/fleet_monitor/fleet_monitor_service.h"
#include "services/routing/routing_service.h"
#include "sim/vehicle/trace.h"
#include "tests/testing/process.h"
#include "tests/testing/wait.h"

namespace forklane::services {
namespace {

namespace fleet_v1 = ::forklane::fleet::v1;
namespace routing_v1 = ::forklane::routing::v1;
using ::forklane::testing::kWaitLimit;
using ::forklane::testing::WaitUntil;
constexpr double kScale = 20.0;

std::unique_ptr<grpc::ClientContext> Ctx(int seconds = 60) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  return ctx;
}

class ForkliftSimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    epoch_ = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() - 1.0;
    absl::StatusOr<fleet::ScaledSystemClock> clock = MakeWarehouseClock(kScale, epoch_);
    ASSERT_TRUE(clock.ok()) << clock.status();
    clock_ = std::make_unique<fleet::ScaledSystemClock>(*clock);
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok());
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
    routing_metrics_ = std::make_unique<Metrics>("routing");
    routing_service_ = std::make_unique<routing::RoutingService>(*map_, map::MotionModel{}, *routing_metrics_);
    auto rs = ServerRunner::Start({"127.0.0.1:0", {}}, {routing_service_.get()});
    ASSERT_TRUE(rs.ok());
    routing_server_ = std::move(*rs);
    routing_ = routing_v1::Routing::NewStub(grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials()));
    fleet_metrics_ = std::make_unique<Metrics>("fleet_monitor");
    fleet::MonitorConfig config;  // 5 s lateness tolerance, 10 s silence (warehouse time)
    std::shared_ptr<routing_v1::Routing::StubInterface> peer =
        routing_v1::Routing::NewStub(grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials()));
    fleet_service_ = std::make_unique<fleet_monitor::FleetMonitorService>(*map_, *clock_, config, *fleet_metrics_, peer);
    auto fs = ServerRunner::Start({"127.0.0.1:0", {}}, {fleet_service_.get()});
    ASSERT_TRUE(fs.ok());
    fleet_server_ = std::move(*fs);
    fleet_ = fleet_v1::FleetMonitor::NewStub(grpc::CreateChannel(fleet_server_->target(), grpc::InsecureChannelCredentials()));
  }
  void TearDown() override {
    if (forklift_ && forklift_->started()) kill(forklift_->pid(), SIGCONT);  // a paused one hears SIGTERM
    StopForklift(SIGTERM);
    if (fleet_service_) fleet_service_->Stop();
    if (fleet_server_) fleet_server_->Shutdown(absl::Seconds(1));
    if (routing_server_) routing_server_->Shutdown(absl::Seconds(1));
  }

  void StartForklift(const std::string& id, const std::string& node, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {FL_FORKLIFT_BINARY, "--id", id, "--node", node, "--map",
                                     std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json",
                                     "--fleet", fleet_server_->target(), "--time_scale", absl::StrCat(kScale),
                                     "--clock_epoch", absl::StrFormat("%.6f", epoch_), "--report_hz", "20",
                                     "--log_level", "warn"};
    args.insert(args.end(), extra.begin(), extra.end());
    forklift_ = std::make_unique<forklane::testing::ChildProcess>(args);
    ASSERT_TRUE(forklift_->started());
  }
  int StopForklift(int sig) { return forklift_ ? forklift_->Stop(sig) : -1; }
  // Waits (wall time, up to `limit`) until the monitor lists `id` in `state`.
  bool WaitState(const std::string& id, fleet_v1::ForkliftState state, absl::Duration limit = kWaitLimit) {
    return WaitUntil(
        [&] {
          const std::optional<fleet_v1::ForkliftStatus> f = StatusOf(id);
          return f.has_value() && f->state() == state;
        },
        limit, absl::Milliseconds(25));
  }
  // Waits until the monitor has a report from `id` at or after warehouse
  // time `time_s` (its last_report_s): the forklift has run that far on the
  // warehouse clock, however slowly the machine let it. Its status then
  // (nullopt if that report never came).
  std::optional<fleet_v1::ForkliftStatus> WaitReportedAt(const std::string& id, double time_s) {
    std::optional<fleet_v1::ForkliftStatus> status;
    const bool reported = WaitUntil([&] {
      status = StatusOf(id);
      return status.has_value() && status->last_report_s() >= time_s;
    });
    return reported ? status : std::nullopt;
  }

  std::optional<fleet_v1::ForkliftStatus> StatusOf(const std::string& id) {
    fleet_v1::ListForkliftsResponse list;
    if (!fleet_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok()) return std::nullopt;
    for (const auto& f : list.forklifts()) {
      if (f.forklift_id() == id) return f;
    }
    return std::nullopt;
  }

  double epoch_ = 0;
  std::unique_ptr<forklane::testing::ChildProcess> forklift_;
  std::unique_ptr<fleet::ScaledSystemClock> clock_;
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<Metrics> routing_metrics_;
  std::unique_ptr<routing::RoutingService> routing_service_;
  std::unique_ptr<ServerRunner> routing_server_;
  std::unique_ptr<routing_v1::Routing::Stub> routing_;
  std::unique_ptr<Metrics> fleet_metrics_;
  std::unique_ptr<fleet_monitor::FleetMonitorService> fleet_service_;
  std::unique_ptr<ServerRunner> fleet_server_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> fleet_;
};

TEST_F(ForkliftSimTest, FollowsADispatchedMissionToTheEndOnTime) {
  StartForklift("F1", "D1");
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  routing_v1::PlanMissionRequest req;
  req.set_forklift_id("F1");
  req.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  req.set_start_time_s(TicksToSeconds(clock_->Now()) + 2.0);
  req.add_stops()->set_station("A-01");
  req.add_stops()->set_station("depot-1");
  routing_v1::PlanMissionResponse plan;
  ASSERT_TRUE(routing_->PlanMission(Ctx().get(), req, &plan).ok());
  ASSERT_EQ(plan.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << plan.reason();
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = plan.route();
  fleet_v1::DispatchResponse dispatched;
  ASSERT_TRUE(fleet_->Dispatch(Ctx().get(), dispatch, &dispatched).ok());
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_MOVING));
  // The mission takes this long in warehouse time; at 20x, a twentieth.
  const double mission_s = plan.route().waypoints(plan.route().waypoints_size() - 1).arrive_s() - req.start_time_s();
  EXPECT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE, absl::Seconds(mission_s / kScale) + kWaitLimit))
      << "the mission did not finish";
  const std::string metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_reroutes_total 0"));
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_alerts_total 0"));
  const int status = StopForklift(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

// The closed loop with the physical forklift (docs/vehicle.md, docs/faults.md):
// it senses a blocked arc on its route before it drives it, reports it, and
// routing replans it around; the mission still ends.
TEST_F(ForkliftSimTest, PhysicalForkliftReportsABlockedArcAndIsReroutedAroundIt) {
  // A name of this process alone: other test runs on the machine share /tmp.
  const std::string trace = absl::StrCat(::testing::TempDir(), "/forklift_sim_test_", getpid(), "_F1-trace.csv");
  StartForklift("F1", "D1", {"--motion", "physical", "--trace_file", trace});
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  routing_v1::PlanMissionRequest req;
  req.set_forklift_id("F1");
  req.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  req.set_start_time_s(TicksToSeconds(clock_->Now()) + 2.0);
  req.add_stops()->set_station("B-04");
  req.add_stops()->set_station("depot-1");
  routing_v1::PlanMissionResponse plan;
  ASSERT_TRUE(routing_->PlanMission(Ctx().get(), req, &plan).ok());
  ASSERT_EQ(plan.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << plan.reason();
  ASSERT_GT(plan.route().waypoints_size(), 5);
  // Block the arc it will drive third, before it gets there.
  fleet_v1::Fault block;
  block.set_kind(fleet_v1::FAULT_KIND_BLOCK_ARC);
  block.mutable_arc()->set_from(plan.route().waypoints(2).node());
  block.mutable_arc()->set_to(plan.route().waypoints(3).node());
  fleet_v1::Fault injected;
  ASSERT_TRUE(fleet_->InjectFault(Ctx().get(), block, &injected).ok());
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = plan.route();
  fleet_v1::DispatchResponse dispatched;
  ASSERT_TRUE(fleet_->Dispatch(Ctx().get(), dispatch, &dispatched).ok());
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_MOVING));
  const double mission_s = plan.route().waypoints(plan.route().waypoints_size() - 1).arrive_s() - req.start_time_s();
  EXPECT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE, absl::Seconds(2 * mission_s / kScale) + kWaitLimit))
      << "the mission did not finish";
  std::string metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_reroutes_total 1"));
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_closed_arcs 1"));
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_alerts_total 0"));
  // The executed trajectory never used the blocked arc. (The monitor may
  // call it idle at D1 from its position a report before the forklift's own
  // arrival event there, which counts 0.15 m from the node.)
  fleet_v1::GetTrajectoriesResponse trajectories;
  WaitUntil([&] {
    trajectories.Clear();
    if (!fleet_->GetTrajectories(Ctx().get(), fleet_v1::GetTrajectoriesRequest(), &trajectories).ok() ||
        trajectories.trajectories_size() != 1) {
      return false;
    }
    const auto& v = trajectories.trajectories(0).visits();
    return !v.empty() && v[v.size() - 1].node() == "D1";
  });
  ASSERT_EQ(trajectories.trajectories_size(), 1);
  const auto& visits = trajectories.trajectories(0).visits();
  for (int i = 0; i + 1 < visits.size(); ++i) {
    const bool on_blocked = (visits[i].node() == block.arc().from() && visits[i + 1].node() == block.arc().to()) ||
                            (visits[i].node() == block.arc().to() && visits[i + 1].node() == block.arc().from());
    EXPECT_FALSE(on_blocked) << "drove " << visits[i].node() << " -> " << visits[i + 1].node();
  }
  ASSERT_GT(visits.size(), 0);
  EXPECT_EQ(visits[visits.size() - 1].node(), "D1");
  // The operator clears the blockage: the arc is open to routing again.
  fleet_v1::ClearFaultRequest clear;
  clear.set_id(injected.id());
  fleet_v1::Fault cleared;
  ASSERT_TRUE(fleet_->ClearFault(Ctx().get(), clear, &cleared).ok());
  metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_closed_arcs 0"));
  const int status = StopForklift(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  absl::StatusOr<std::vector<sim::TraceSample>> samples = sim::ReadTraceCsv(trace);
  std::remove(trace.c_str());
  ASSERT_TRUE(samples.ok()) << samples.status();
  EXPECT_GT(samples->size(), 100u);  // its true pose, every control step
}

// A killed physical forklift stops, reports its fault once and goes silent;
// the monitor takes it out of service and leaves its wreck where it stopped.
TEST_F(ForkliftSimTest, KilledPhysicalForkliftLeavesAWreck) {
  StartForklift("F1", "D1", {"--motion", "physical"});
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  fleet_v1::Fault kill;
  kill.set_kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  kill.set_forklift_id("F1");
  fleet_v1::Fault injected;
  ASSERT_TRUE(fleet_->InjectFault(Ctx().get(), kill, &injected).ok());
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE));
  // Out of service first, then released, then its wreck is placed: wait for
  // the wreck's position rather than race it.
  fleet_v1::ListFaultsResponse faults;
  ASSERT_TRUE(forklane::testing::WaitUntil([&] {
    faults.Clear();
    return fleet_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok() &&
           faults.faults_size() == 1 && faults.faults(0).has_position();
  })) << faults.DebugString();
  EXPECT_EQ(faults.faults(0).id(), injected.id());
  ASSERT_TRUE(faults.faults(0).has_position());  // the wreck, at its depot
  EXPECT_NEAR(faults.faults(0).position().x(), map_->node(*map_->FindNode("D1")).x, 0.2);
  EXPECT_NEAR(faults.faults(0).position().y(), map_->node(*map_->FindNode("D1")).y, 0.2);
  const std::string metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_alerts_total 1"));
  const int status = StopForklift(SIGTERM);  // dead but its process still answers a stop
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

TEST_F(ForkliftSimTest, KilledForkliftIsTakenOutOfServiceWithAnAlert) {
  auto watch_ctx = Ctx(30);
  auto watch = fleet_->WatchFleet(watch_ctx.get(), fleet_v1::WatchFleetRequest());
  StartForklift("F1", "D1");
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  StopForklift(SIGKILL);
  // 10 s of warehouse silence is half a second at 20x; the check runs on demand here.
  ASSERT_TRUE(WaitUntil([&] {
    fleet_service_->CheckSilence();
    return WaitState("F1", fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE, absl::Milliseconds(100));
  }));
  fleet_v1::FleetEvent event;
  bool alerted = false;
  while (!alerted && watch->Read(&event)) alerted = !event.alert().empty();
  EXPECT_TRUE(alerted);
  EXPECT_THAT(event.alert(), ::testing::HasSubstr("F1"));
  watch_ctx->TryCancel();
}


// Stopped on purpose (SIGTERM), a forklift says Goodbye: the monitor takes
// it out of service without an alert and without a wreck.
TEST_F(ForkliftSimTest, ShutDownForkliftSignsOffWithoutAnAlert) {
  StartForklift("F1", "D1", {"--motion", "physical"});
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  const int status = StopForklift(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE));
  fleet_v1::ListFaultsResponse faults;
  ASSERT_TRUE(fleet_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok());
  EXPECT_EQ(faults.faults_size(), 0);
  const std::string metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_alerts_total 0"));
}

// A forklift that goes silent mid-route (its process paused) is taken out of
// service, leaves a wreck and has its link ended; once it runs again it
// reconnects, stands where it is (it drives no further without a link), its
// wreck is towed and it is back in service, idle, known to routing there.
TEST_F(ForkliftSimTest, SilentForkliftComesBackIntoServiceAndStandsUntilPlannedAgain) {
  StartForklift("F1", "D1", {"--motion", "physical"});
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  routing_v1::PlanMissionRequest plan;
  plan.set_forklift_id("F1");
  plan.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  plan.set_start_time_s(TicksToSeconds(clock_->Now()) + 1.0);
  plan.add_stops()->set_station("D-06");
  routing_v1::PlanMissionResponse planned;
  ASSERT_TRUE(routing_->PlanMission(Ctx().get(), plan, &planned).ok());
  ASSERT_EQ(planned.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << planned.reason();
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = planned.route();
  dispatch.set_order_id("o-1");
  fleet_v1::DispatchResponse dispatched;
  ASSERT_TRUE(fleet_->Dispatch(Ctx().get(), dispatch, &dispatched).ok());
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_MOVING));
  // Well on its way: it has reported 6 warehouse seconds after it set off.
  ASSERT_TRUE(WaitReportedAt("F1", TicksToSeconds(clock_->Now()) + 6.0).has_value()) << "no report 6 s on";

  ASSERT_EQ(kill(forklift_->pid(), SIGSTOP), 0);
  // Silent past the 10 s (warehouse) timeout: the check, run on demand here,
  // takes it out of service once the warehouse clock is far enough on.
  ASSERT_TRUE(WaitUntil([&] {
    fleet_service_->CheckSilence();
    return WaitState("F1", fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE, absl::Milliseconds(100));
  }));
  fleet_v1::ListFaultsResponse faults;
  ASSERT_TRUE(fleet_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok());
  ASSERT_EQ(faults.faults_size(), 1);
  EXPECT_EQ(faults.faults(0).kind(), fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  EXPECT_TRUE(faults.faults(0).has_position());  // its wreck, where it was last seen

  ASSERT_EQ(kill(forklift_->pid(), SIGCONT), 0);
  ASSERT_TRUE(WaitState("F1", fleet_v1::FORKLIFT_STATE_IDLE));
  // A few reports since its Hello (6 warehouse seconds of them).
  std::optional<fleet_v1::ForkliftStatus> back = WaitReportedAt("F1", TicksToSeconds(clock_->Now()) + 6.0);
  ASSERT_TRUE(back.has_value());
  EXPECT_TRUE(back->order_id().empty());  // the order is not its any more
  EXPECT_NE(back->last_node(), "D-06");   // it did not drive on to the end
  ASSERT_TRUE(fleet_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &faults).ok());
  EXPECT_EQ(faults.faults_size(), 0);  // the wreck is towed: it is back
  routing_v1::GetRouteRequest get;
  get.set_forklift_id("F1");
  routing_v1::GetRouteResponse route;
  EXPECT_TRUE(routing_->GetRoute(Ctx().get(), get, &route).ok());  // routing knows it again (not retired)

  // It stands: 20 warehouse seconds of its own reports later it has not
  // moved. (What is under test is that nothing happens, so this waits for
  // time to pass, but on the forklift's reports rather than on the wall
  // clock: a starved process has then had those 20 s to drive, too.)
  std::optional<fleet_v1::ForkliftStatus> later = WaitReportedAt("F1", back->last_report_s() + 20.0);
  ASSERT_TRUE(later.has_value()) << "no report 20 warehouse seconds on";
  EXPECT_EQ(later->state(), fleet_v1::FORKLIFT_STATE_IDLE);
  EXPECT_NEAR(later->pose().x(), back->pose().x(), 0.05);
  EXPECT_NEAR(later->pose().y(), back->pose().y(), 0.05);
  const std::string metrics = prometheus::TextSerializer().Serialize(fleet_metrics_->registry().Collect());
  EXPECT_THAT(metrics, ::testing::HasSubstr("forklane_fleet_alerts_total 1"));
}

}  // namespace
}  // namespace forklane::services
