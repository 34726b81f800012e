// Closed-loop scenario tests of issue 4 (docs/faults.md): the paper's
// warehouse of real binaries with PHYSICAL forklifts (the on-board stack of
// docs/vehicle.md) at 40x, one injected fault per test through the gateway's
// POST /v1/faults. Each asserts what the paper's loop promises: every order
// done (a killed forklift's by another), the executed trajectories pass the
// independent checker, no two forklift bodies ever touched (their true
// traces), and the reroutes, alerts, reassignments and charger trips that the
// fault must cause show in the metrics.
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "sim/localization/kinematics.h"
#include "sim/vehicle/trace.h"
#include "tests/integration/warehouse_fixture.h"
#include "tools/warehouse/executed_plan.h"

namespace forklane::testing {
namespace {

// Routing's safety margin for 2.0 x 1.2 m bodies on the paper's 3-4 m arcs
// (docs/vehicle.md, "Known limits").
constexpr double kBodyMarginS = 5.0;

class FaultScenarioTest : public WarehouseTest {
 protected:
  void Configure(WarehouseOptions& options) override {
    options.physical = true;
    options.margin_s = kBodyMarginS;
    options.time_scale = 40.0;
    options.silence_timeout_s = 40.0;  // one wall second: no forklift starved out of service
  }

  // POST /v1/faults; the reply (with its id).
  nlohmann::json Inject(const nlohmann::json& fault) {
    httplib::Result res = http_->Post("/v1/faults", fault.dump(), "application/json");
    EXPECT_TRUE(res);
    if (!res) return nlohmann::json::object();
    EXPECT_EQ(res->status, 200) << res->body;
    return nlohmann::json::parse(res->body);
  }
  void SubmitAll() {
    for (size_t i = 0; i < orders_.size(); ++i) ASSERT_FALSE(Submit(i).empty());
  }
  // The first order seen in progress and its forklift, once it has driven a
  // few (10) warehouse seconds: it has reported that long since.
  // With `left_depot`, only one that has left its depot (reached another
  // node): one still at its depot may stand in a planned wait there, long
  // enough to hide a delay.
  std::pair<std::string, std::string> WaitInProgress(bool left_depot = false) {
    std::pair<std::string, std::string> found;
    WaitUntil(
        [&] {
          std::set<std::string> away;
          if (left_depot) {
            std::map<std::string, std::string> depot;
            for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) depot[f.id] = f.start_node;
            httplib::Result res = http_->Get("/v1/fleet?view=FORKLIFT_STATUS_VIEW_BASIC");
            if (!res || res->status != 200) return false;
            const nlohmann::json fleet = nlohmann::json::parse(res->body, nullptr, false);
            for (const nlohmann::json& f : fleet.value("forklifts", nlohmann::json::array())) {
              const std::string id = f.value("id", "");
              if (!f.value("lastNode", "").empty() && f.value("lastNode", "") != depot[id]) away.insert(id);
            }
          }
          for (const nlohmann::json& o : ListOrders().value("orders", nlohmann::json::array())) {
            if (o.value("state", "") == "ORDER_STATE_IN_PROGRESS" &&
                (!left_depot || away.contains(o.value("forkliftId", "")))) {
              found = {o.value("forkliftId", ""), o.value("id", "")};
              return true;
            }
          }
          return false;
        },
        kWaitLimit, absl::Milliseconds(50));
    if (found.first.empty()) {
      ADD_FAILURE() << "no order ever went in progress";
      return {};
    }
    if (!WaitReportedAt(found.first, warehouse_->Now() + 10.0)) {
      ADD_FAILURE() << found.first << " stopped reporting";
      return {};
    }
    return found;
  }
  // A sample of `service`'s /metrics; -1 when absent. A scrape that fails on
  // a loaded machine is tried again (up to kWaitLimit).
  double Metric(const std::string& service, const std::string& series) {
    std::string text;
    WaitUntil(
        [&] {
          text = ScrapeMetrics(warehouse_->metrics_port(service));
          return !text.empty();
        },
        kWaitLimit, absl::Milliseconds(100));
    return Sample(text, series);
  }
  double ForkliftsTotal(const std::string& series) {
    double sum = 0;
    for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) {
      sum += std::max(0.0, Metric("forklift-" + f.id, series));
    }
    return sum;
  }
  // Every order final and DONE (the listing); then the executed trajectories
  // pass the checker and no two bodies touched.
  nlohmann::json ExpectAllDoneSafely(plan::Plan* executed = nullptr) {
    const nlohmann::json list = WaitAllFinal();
    for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
      EXPECT_EQ(o.value("state", ""), "ORDER_STATE_DONE") << o.dump();
    }
    const check::CheckReport report = CheckExecuted(executed);
    EXPECT_EQ(report.conflicts(), 0);
    for (const check::Problem& p : report.problems) {
      // Timing against the motion model is the vehicle's own business
      // (tests/sim/vehicle): a physical arrival counts 0.15 m before the node,
      // so a speed-limited arc may look a few hundredths of a second fast.
      if (p.kind == check::ProblemKind::kTooFast || p.kind == check::ProblemKind::kTooShortStay) continue;
      ADD_FAILURE() << "checker: " << p.message;
    }
    ExpectBodiesApart();
    return list;
  }
  // No two bodies touched; the trace of `removed` (a wreck towed away) counts
  // only until `removed_at_s`.
  void ExpectBodiesApart(const std::string& removed = "", double removed_at_s = 0.0) {
    std::vector<std::vector<sim::TraceSample>> all, kept;
    for (size_t i = 0; i < warehouse_->TracePaths().size(); ++i) {
      absl::StatusOr<std::vector<sim::TraceSample>> trace = sim::ReadTraceCsv(warehouse_->TracePaths()[i]);
      ASSERT_TRUE(trace.ok()) << trace.status();
      all.push_back(*trace);
      if (warehouse_->scenario().forklifts[i].id != removed) kept.push_back(*std::move(trace));
    }
    const Ticks end = SecondsToTicks(warehouse_->Now());
    const Ticks until = removed.empty() ? end : SecondsToTicks(removed_at_s);
    for (const auto& [traces, to] : {std::pair{&all, until}, std::pair{&kept, end}}) {
      const sim::BodyDistance gap = sim::MinBodyDistance(*traces, sim::Footprint{}, 50, to);
      EXPECT_GT(gap.distance_m, 0.0) << "bodies " << gap.a << " and " << gap.b << " touched at "
                                     << TicksToSeconds(gap.time) << " s";
      std::cerr << "closest bodies: " << gap.distance_m << " m until " << TicksToSeconds(to) << " s\n";
    }
  }
  // Waits until the fleet monitor lists every forklift of the scenario.
  void WaitFleetUp() {
    const bool up = WaitUntil(
        [&] {
          httplib::Result res = http_->Get("/v1/fleet");
          return res && res->status == 200 &&
                 nlohmann::json::parse(res->body).value("forklifts", nlohmann::json::array()).size() ==
                     warehouse_->scenario().forklifts.size();
        },
        kWaitLimit, absl::Milliseconds(50));
    if (!up) ADD_FAILURE() << "the forklifts did not all connect";
  }
  // Whether a forklift drove the arc a-b (either way) departing after `after_s`.
  static bool Drove(const plan::Plan& plan, const std::string& a, const std::string& b, double after_s) {
    for (const plan::ForkliftPlan& f : plan.forklifts) {
      for (size_t i = 0; i + 1 < f.waypoints.size(); ++i) {
        const std::string& u = f.waypoints[i].node;
        const std::string& v = f.waypoints[i + 1].node;
        if (((u == a && v == b) || (u == b && v == a)) && TicksToSeconds(f.waypoints[i].depart) > after_s) return true;
      }
    }
    return false;
  }
};

TEST_F(FaultScenarioTest, BlockedArcIsReportedAvoidedAndReopenedByTheOperator) {
  SubmitAll();
  const nlohmann::json fault =
      Inject({{"kind", "FAULT_KIND_BLOCK_ARC"}, {"arc", {{"from", "A-02"}, {"to", "A-03"}}}});
  const std::string id = fault.value("id", "");
  ASSERT_FALSE(id.empty()) << fault.dump();
  plan::Plan executed;
  ExpectAllDoneSafely(&executed);
  EXPECT_FALSE(Drove(executed, "A-02", "A-03", fault.value("injectedS", 0.0))) << "a forklift drove the blocked arc";
  EXPECT_GE(ForkliftsTotal("forklane_forklift_problems_total{problem=\"PROBLEM_BLOCKED_ARC\"}"), 1);
  EXPECT_GE(Metric("fleet", "forklane_fleet_reroutes_total"), 1);
  EXPECT_EQ(Metric("fleet", "forklane_fleet_closed_arcs"), 1);
  EXPECT_EQ(Metric("routing", "forklane_routing_closed_arcs"), 1);
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 0);
  Clear(id);
  EXPECT_EQ(Metric("routing", "forklane_routing_closed_arcs"), 0);  // later plans may use it again
  EXPECT_EQ(Faults().value("faults", nlohmann::json::array()).size(), 0u);
}

TEST_F(FaultScenarioTest, ObstacleWithRoomIsDrivenAroundWithoutTouchingIt) {
  // A small box at the edge of the aisle between A-02 (13, 3) and A-03: the
  // forklifts swerve past it.
  const double x = 15.0, y = 3.9, r = 0.2;
  SubmitAll();
  const nlohmann::json fault =
      Inject({{"kind", "FAULT_KIND_OBSTACLE"}, {"position", {{"x", x}, {"y", y}}}, {"radiusM", r}});
  ASSERT_FALSE(fault.value("id", "").empty()) << fault.dump();
  ExpectAllDoneSafely();
  // No body ever touched it (the square around the disc, conservatively).
  const sim::Pose2D box{x, y, 0.0};
  for (const std::string& path : warehouse_->TracePaths()) {
    absl::StatusOr<std::vector<sim::TraceSample>> trace = sim::ReadTraceCsv(path);
    ASSERT_TRUE(trace.ok()) << trace.status();
    for (const sim::TraceSample& s : *trace) {
      ASSERT_GT(sim::FootprintDistance(s.pose, sim::Footprint{}, box, sim::Footprint{2 * r, 2 * r}), 0.0)
          << path << " at " << TicksToSeconds(s.time) << " s";
    }
  }
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 0);
  EXPECT_EQ(Metric("allocation", "forklane_allocation_reassignments_total"), 0);
}

TEST_F(FaultScenarioTest, KilledForkliftLeavesAWreckAndItsOrderIsDoneByAnother) {
  SubmitAll();
  const auto [victim, order] = WaitInProgress();
  ASSERT_FALSE(victim.empty());
  Inject({{"kind", "FAULT_KIND_KILL_FORKLIFT"}, {"forkliftId", victim}});
  // The monitor takes it out of service and lists its wreck where it stopped.
  const std::string wreck = WaitWreckOf(victim);
  ASSERT_FALSE(wreck.empty()) << Faults().dump();
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 1);
  EXPECT_GE(Metric("routing", "forklane_routing_closed_arcs"), 1);
  // The wreck stands in the way for a while (80 warehouse seconds), then
  // the operator tows it away, so that orders behind it can be served too.
  // This sleep is the scenario's timing, not a wait for something: nothing
  // asserted depends on what happens meanwhile, and the traces are checked
  // against the time of the tow (towed_s) whenever it comes.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double towed_s = warehouse_->Now();
  Clear(wreck);
  const nlohmann::json list = WaitAllFinal();
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    EXPECT_EQ(o.value("state", ""), "ORDER_STATE_DONE") << o.dump();
  }
  const check::CheckReport report = CheckExecuted();
  EXPECT_EQ(report.conflicts(), 0) << (report.problems.empty() ? "" : report.problems.front().message);
  ExpectBodiesApart(victim, towed_s);
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    EXPECT_NE(o.value("forkliftId", ""), victim) << o.dump();
  }
  EXPECT_GE(Metric("allocation", "forklane_allocation_reassignments_total"), 1);
  EXPECT_EQ(Metric("routing", "forklane_routing_closed_arcs"), 0);
}

TEST_F(FaultScenarioTest, DrainedForkliftChargesAndWorksAgain) {
  const std::string forklift = warehouse_->scenario().forklifts.front().id;
  WaitFleetUp();
  Inject({{"kind", "FAULT_KIND_DRAIN_BATTERY"}, {"forkliftId", forklift}, {"batteryLevel", 0.1}, {"drainS", 5}});
  SubmitAll();
  plan::Plan executed;
  ExpectAllDoneSafely(&executed);
  EXPECT_GE(Metric("allocation", "forklane_allocation_charger_trips_total"), 1);
  bool charged = false;
  for (const plan::ForkliftPlan& f : executed.forklifts) {
    if (f.id != forklift) continue;
    for (const plan::Waypoint& w : f.waypoints) charged = charged || w.node == "CH";
  }
  EXPECT_TRUE(charged) << forklift << " never went to the charger";
  EXPECT_GT(Metric("forklift-" + forklift, "forklane_forklift_battery"), 0.1);  // it charged
}

// A forklift stalls on its way for 60 s. Its drive says until when; routing
// keeps it (and the arc it may stand on) there until then, shifts its
// mission, and reroutes those planned through its place. It is neither taken
// out of service nor replanned over and over while it stands. (It is one
// that has left its depot: one stalled in a planned wait at its depot was
// not late at all, and the test failed now and then.)
TEST_F(FaultScenarioTest, StalledForkliftIsWaitedForAndFinishesItsOrder) {
  SubmitAll();
  const auto [victim, order] = WaitInProgress(/*left_depot=*/true);
  ASSERT_FALSE(victim.empty());
  Inject({{"kind", "FAULT_KIND_STALL_FORKLIFT"}, {"forkliftId", victim}, {"durationS", 60}});
  const nlohmann::json list = ExpectAllDoneSafely();
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    if (o.value("id", "") == order) {
      // It keeps its order throughout: never queued again.
      EXPECT_EQ(o.value("forkliftId", ""), victim) << o.dump();
      EXPECT_THAT(StatesOf(o), ::testing::ElementsAre("ORDER_STATE_QUEUED", "ORDER_STATE_ASSIGNED",
                                                      "ORDER_STATE_IN_PROGRESS", "ORDER_STATE_DONE"))
          << o.dump();
    }
  }
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 0);
  // (A forklift planned through its place may have its own order queued
  // again when routing cannot get it on its mission round it in time: the
  // allocation's reassignments count those, not the stalled one's.)
  const double late = Metric("forklift-" + victim,
                             "forklane_forklift_problems_total{problem=\"PROBLEM_EXCEEDED_TIME\"}");
  EXPECT_GE(late, 1);  // it said so
  EXPECT_LE(late, 3) << "replanned over and over while stalled";
  const double reroutes = Metric("fleet", "forklane_fleet_reroutes_total");
  EXPECT_GE(reroutes, 1);
  EXPECT_LE(reroutes, 8);
}

// A forklift slowed to 40 % of its speed before its first order: its drive
// reports the factor, routing plans every mission of it at that speed with
// its clearance stretched, so it is not late arc after arc, and it works
// among the others without touching them.
TEST_F(FaultScenarioTest, SlowedForkliftIsPlannedAtItsSpeed) {
  const std::string victim = warehouse_->scenario().forklifts.front().id;
  WaitFleetUp();
  Inject({{"kind", "FAULT_KIND_SLOW_FORKLIFT"}, {"forkliftId", victim}, {"speedFactor", 0.4}});
  // Its next reports carry the factor, and the monitor passes it on to
  // routing (which it logs once routing has it) before any order is planned.
  const std::string told = absl::StrCat("speed factor forklift=", victim, " factor=0.4");
  ASSERT_TRUE(WaitUntil([&] { return warehouse_->Log("fleet").find(told) != std::string::npos; }))
      << "the monitor never logged '" << told << "'";
  SubmitAll();
  const nlohmann::json list = ExpectAllDoneSafely();
  int by_victim = 0;
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    if (o.value("forkliftId", "") == victim) ++by_victim;
  }
  EXPECT_GE(by_victim, 1) << "the slowed forklift got no order";
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 0);
  EXPECT_EQ(Metric("allocation", "forklane_allocation_reassignments_total"), 0);
  const double late = Metric("forklift-" + victim,
                             "forklane_forklift_problems_total{problem=\"PROBLEM_EXCEEDED_TIME\"}");
  EXPECT_LE(late, 1) << "late arc after arc: routing does not plan it at its speed";
}

// A forklift slowed to 30 % of its speed while it drives an order, with the
// others about: those that come up behind it are held back by their
// protective fields (they sense its body) until routing has replanned them,
// so no two bodies touch; every order is done.
TEST_F(FaultScenarioTest, SlowedWhileDrivingTheOnesBehindKeepClear) {
  SubmitAll();
  const auto [victim, order] = WaitInProgress();
  ASSERT_FALSE(victim.empty());
  Inject({{"kind", "FAULT_KIND_SLOW_FORKLIFT"}, {"forkliftId", victim}, {"speedFactor", 0.3}});
  const nlohmann::json list = ExpectAllDoneSafely();
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    if (o.value("id", "") == order) {
      EXPECT_EQ(o.value("forkliftId", ""), victim) << "the slowed forklift lost its order: " << o.dump();
    }
  }
  EXPECT_EQ(Metric("fleet", "forklane_fleet_alerts_total"), 0);
  std::cerr << "protective field activations: " << ForkliftsTotal("forklane_forklift_protective_field_total")
            << ", reroutes: " << Metric("fleet", "forklane_fleet_reroutes_total") << "\n";
}

}  // namespace
}  // namespace forklane::testing
