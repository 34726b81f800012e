// Progress line, events, summary line and exit status of a warehouse run.
#include "tools/warehouse/run_report.h"

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane::warehouse {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using allocation::v1::OrderState;

// An order with the given history ((state, time) pairs); its state is the last one.
gateway::v1::Order MakeOrder(const std::string& id, const std::vector<std::pair<OrderState, double>>& history,
                             const std::string& forklift = "") {
  gateway::v1::Order order;
  order.set_id(id);
  order.set_request_id("req-" + id);
  order.set_forklift_id(forklift);
  if (!history.empty()) order.set_created_time(history.front().second);
  for (const auto& [state, time] : history) {
    gateway::v1::OrderEvent* event = order.add_history();
    event->set_state(state);
    event->set_time(time);
    order.set_state(state);
  }
  return order;
}

gateway::v1::Fleet MakeFleet(const std::vector<std::pair<std::string, fleet::v1::ForkliftState>>& forklifts) {
  gateway::v1::Fleet fleet;
  for (const auto& [id, state] : forklifts) {
    gateway::v1::Forklift* f = fleet.add_forklifts();
    f->set_id(id);
    f->set_state(state);
    f->set_last_node("n-" + id);
  }
  return fleet;
}

constexpr OrderState kQueued = allocation::v1::ORDER_STATE_QUEUED;
constexpr OrderState kAssigned = allocation::v1::ORDER_STATE_ASSIGNED;
constexpr OrderState kInProgress = allocation::v1::ORDER_STATE_IN_PROGRESS;
constexpr OrderState kDone = allocation::v1::ORDER_STATE_DONE;
constexpr OrderState kFailed = allocation::v1::ORDER_STATE_FAILED;
constexpr OrderState kCancelled = allocation::v1::ORDER_STATE_CANCELLED;

TEST(RunReportTest, CountsOrdersByState) {
  const OrderCounts counts = CountOrders({MakeOrder("o-1", {{kQueued, 0}}), MakeOrder("o-2", {{kAssigned, 0}}),
                                          MakeOrder("o-3", {{kInProgress, 0}}), MakeOrder("o-4", {{kDone, 0}}),
                                          MakeOrder("o-5", {{kDone, 0}}), MakeOrder("o-6", {{kFailed, 0}}),
                                          MakeOrder("o-7", {{kCancelled, 0}})});
  EXPECT_EQ(counts.total, 7);
  EXPECT_EQ(counts.queued, 1);
  EXPECT_EQ(counts.assigned, 1);
  EXPECT_EQ(counts.in_progress, 1);
  EXPECT_EQ(counts.done, 2);
  EXPECT_EQ(counts.failed, 1);
  EXPECT_EQ(counts.cancelled, 1);
  EXPECT_FALSE(counts.all_final());
}

TEST(RunReportTest, AllFinalWhenEveryOrderIsDoneFailedOrCancelled) {
  EXPECT_TRUE(CountOrders({MakeOrder("o-1", {{kDone, 0}}), MakeOrder("o-2", {{kFailed, 0}}),
                           MakeOrder("o-3", {{kCancelled, 0}})})
                  .all_final());
}

TEST(RunReportTest, MakespanRunsFromTheFirstSubmissionToTheLastDone) {
  const std::vector<gateway::v1::Order> orders = {
      MakeOrder("o-1", {{kQueued, 10}, {kAssigned, 11}, {kInProgress, 12}, {kDone, 300}}),
      MakeOrder("o-2", {{kQueued, 12}, {kAssigned, 50}, {kInProgress, 51}, {kDone, 410.5}}),
      MakeOrder("o-3", {{kQueued, 11}, {kCancelled, 20}})};
  EXPECT_EQ(OrdersMakespan(orders), 400.5);
}

TEST(RunReportTest, NoMakespanBeforeAnyOrderIsDone) {
  EXPECT_EQ(OrdersMakespan({MakeOrder("o-1", {{kQueued, 10}, {kInProgress, 12}})}), std::nullopt);
  EXPECT_EQ(OrdersMakespan({}), std::nullopt);
}

TEST(RunReportTest, ProgressLineCountsOrdersAndMovingForklifts) {
  const OrderCounts counts = CountOrders({MakeOrder("o-1", {{kDone, 0}}), MakeOrder("o-2", {{kAssigned, 0}}),
                                          MakeOrder("o-3", {{kInProgress, 0}}), MakeOrder("o-4", {{kQueued, 0}})});
  const gateway::v1::Fleet fleet = MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_MOVING},
                                              {"F2", fleet::v1::FORKLIFT_STATE_REROUTING},
                                              {"F3", fleet::v1::FORKLIFT_STATE_IDLE}});
  EXPECT_EQ(ProgressLine(123.4, counts, fleet), "t=123s  done 1/4  in progress 2  queued 1  forklifts moving 2/3");
}

TEST(RunReportTest, ProgressLineShowsFailedAndCancelledOrders) {
  const OrderCounts counts = CountOrders({MakeOrder("o-1", {{kFailed, 0}}), MakeOrder("o-2", {{kCancelled, 0}})});
  EXPECT_EQ(ProgressLine(0, counts, MakeFleet({})),
            "t=0s  done 0/2  in progress 0  queued 0  forklifts moving 0/0  failed 1  cancelled 1");
}

TEST(RunReportTest, NothingChangedIsNoEvent) {
  const Observation seen = Observe({MakeOrder("o-1", {{kQueued, 0}, {kAssigned, 1}}, "F1")},
                                   MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_MOVING}}), 2, 1);
  EXPECT_THAT(EventsBetween(seen, seen), IsEmpty());
}

TEST(RunReportTest, RerouteCounterNamesTheForkliftsRerouting) {
  const gateway::v1::Fleet fleet = MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_REROUTING},
                                              {"F2", fleet::v1::FORKLIFT_STATE_MOVING}});
  EXPECT_THAT(EventsBetween(Observe({}, fleet, 1, 0), Observe({}, fleet, 3, 0)),
              ElementsAre("reroute: 2 new (total 3); rerouting now: F1"));
}

TEST(RunReportTest, ForkliftTakenOutOfServiceIsAnAlertOnce) {
  const Observation before = Observe({}, MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_MOVING}}), 0, 0);
  const Observation after = Observe({}, MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_OUT_OF_SERVICE}}), 0, 0);
  EXPECT_THAT(EventsBetween(before, after), ElementsAre("alert: forklift F1 is out of service (last at node n-F1)"));
  EXPECT_THAT(EventsBetween(after, after), IsEmpty());
}

TEST(RunReportTest, OrdersOfAForkliftTakenOutAreAReassignment) {
  const Observation before = Observe({MakeOrder("o-1", {{kQueued, 0}, {kAssigned, 1}, {kInProgress, 2}}, "F1"),
                                      MakeOrder("o-2", {{kQueued, 0}, {kAssigned, 1}}, "F2")},
                                     MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_MOVING},
                                                {"F2", fleet::v1::FORKLIFT_STATE_IDLE}}),
                                     0, 0);
  const Observation after = Observe({MakeOrder("o-1", {{kQueued, 0}, {kAssigned, 1}, {kInProgress, 2}, {kQueued, 30}}),
                                     MakeOrder("o-2", {{kQueued, 0}, {kAssigned, 1}, {kQueued, 30}})},
                                    MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_OUT_OF_SERVICE},
                                               {"F2", fleet::v1::FORKLIFT_STATE_IDLE}}),
                                    0, 1);
  EXPECT_THAT(EventsBetween(before, after),
              ElementsAre("alert: forklift F1 is out of service (last at node n-F1)",
                          "reassignment: 1 order(s) queued again (total 1): o-1 (req-o-1) from F1"));
}

TEST(RunReportTest, OrderRequeuedForARetryIsNoEvent) {
  // Its mission could not be planned yet: back to the queue, no forklift lost.
  const Observation before =
      Observe({MakeOrder("o-1", {{kQueued, 0}, {kAssigned, 1}}, "F1")},
              MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_IDLE}}), 0, 0);
  const Observation after = Observe({MakeOrder("o-1", {{kQueued, 0}, {kAssigned, 1}, {kQueued, 2}})},
                                    MakeFleet({{"F1", fleet::v1::FORKLIFT_STATE_IDLE}}), 0, 0);
  EXPECT_THAT(EventsBetween(before, after), IsEmpty());
}

TEST(RunReportTest, FailedOrderIsAnEvent) {
  const Observation before =
      Observe({MakeOrder("o-2", {{kQueued, 0}, {kInProgress, 2}}, "F2")}, MakeFleet({}), 0, 0);
  const Observation after =
      Observe({MakeOrder("o-2", {{kQueued, 0}, {kInProgress, 2}, {kFailed, 9}}, "F2")}, MakeFleet({}), 0, 0);
  EXPECT_THAT(EventsBetween(before, after), ElementsAre("order o-2 (req-o-2) failed on forklift F2"));
}

RunSummary CompleteRun() {
  RunSummary summary;
  summary.forklifts = 6;
  summary.orders = 12;
  summary.submitted = 12;
  summary.counts.total = 12;
  summary.counts.done = 12;
  summary.makespan_s = 931.25;
  summary.maneuvers = 81;
  summary.reroutes = 1;
  summary.reassignments = 0;
  summary.conflicts = 0;
  return summary;
}

TEST(RunReportTest, SummaryLineListsEveryFigure) {
  EXPECT_EQ(SummaryLine(CompleteRun()),
            "forklifts=6 orders=12 submitted=12 done=12/12 failed=0 cancelled=0 makespan=931.250 "
            "maneuvers=81 reroutes=1 reassignments=0 conflicts=0");
}

TEST(RunReportTest, SummaryLineMarksWhatCouldNotBeRead) {
  RunSummary summary = CompleteRun();
  summary.makespan_s.reset();
  summary.reroutes.reset();
  summary.reassignments.reset();
  summary.conflicts.reset();
  summary.timed_out = true;
  EXPECT_EQ(SummaryLine(summary),
            "forklifts=6 orders=12 submitted=12 done=12/12 failed=0 cancelled=0 makespan=n/a "
            "maneuvers=81 reroutes=n/a reassignments=n/a conflicts=n/a timeout");
}

TEST(RunReportTest, SummaryLineGivesTheBodiesGapWhenKnown) {
  RunSummary summary = CompleteRun();
  summary.min_gap_m = 0.4125;
  EXPECT_EQ(SummaryLine(summary),
            "forklifts=6 orders=12 submitted=12 done=12/12 failed=0 cancelled=0 makespan=931.250 "
            "maneuvers=81 reroutes=1 reassignments=0 conflicts=0 min_gap=0.412");
}

TEST(RunReportTest, CompleteConflictFreeRunExitsZero) { EXPECT_EQ(ExitStatus(CompleteRun()), 0); }

TEST(RunReportTest, TouchingBodiesExitThree) {
  RunSummary summary = CompleteRun();
  summary.min_gap_m = 0.3;
  EXPECT_EQ(ExitStatus(summary), 0);
  summary.min_gap_m = 0.0;
  EXPECT_EQ(ExitStatus(summary), 3);
}

TEST(RunReportTest, OrderNotDoneExitsTwo) {
  RunSummary summary = CompleteRun();
  summary.counts.done = 11;
  summary.counts.failed = 1;
  EXPECT_EQ(ExitStatus(summary), 2);
}

TEST(RunReportTest, OrderNotSubmittedExitsTwo) {
  RunSummary summary = CompleteRun();
  summary.submitted = 11;
  summary.counts.total = 11;
  summary.counts.done = 11;
  EXPECT_EQ(ExitStatus(summary), 2);
}

TEST(RunReportTest, TimeoutExitsTwo) {
  RunSummary summary = CompleteRun();
  summary.timed_out = true;
  EXPECT_EQ(ExitStatus(summary), 2);
}

TEST(RunReportTest, ConflictsExitThree) {
  RunSummary summary = CompleteRun();
  summary.conflicts = 2;
  EXPECT_EQ(ExitStatus(summary), 3);
}

TEST(RunReportTest, UncheckedTrajectoriesExitThree) {
  RunSummary summary = CompleteRun();
  summary.conflicts.reset();
  EXPECT_EQ(ExitStatus(summary), 3);
}

TEST(RunReportTest, OrdersNotDoneOutrankConflicts) {
  RunSummary summary = CompleteRun();
  summary.counts.done = 10;
  summary.conflicts = 4;
  EXPECT_EQ(ExitStatus(summary), 2);
}

}  // namespace
}  // namespace forklane::warehouse
