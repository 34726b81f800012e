// -----------------------------------------------------------------------------
// File: run_report.h
// -----------------------------------------------------------------------------
//
// What forklane-warehouse tells its user, computed from what the gateway
// returns (GET /v1/orders, GET /v1/fleet; proto/forklane/gateway/v1): the
// live progress line, the events of note between two polls, the final
// summary line and the exit status (docs/warehouse-run.md). Pure functions of
// their inputs, so that all of it is unit-tested without a warehouse.
#ifndef FORKLANE_TOOLS_WAREHOUSE_RUN_REPORT_H_
#define FORKLANE_TOOLS_WAREHOUSE_RUN_REPORT_H_

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "forklane/gateway/v1/gateway_service.pb.h"

namespace forklane::warehouse {

// The orders by state.
struct OrderCounts {
  int total = 0;
  int queued = 0;
  int assigned = 0;
  int in_progress = 0;
  int done = 0;
  int failed = 0;
  int cancelled = 0;

  int final() const { return done + failed + cancelled; }
  bool all_final() const { return final() == total; }
};
OrderCounts CountOrders(const std::vector<gateway::v1::Order>& orders);

// Warehouse seconds from the first submission (the earliest created_time) to
// the last DONE in the orders' histories; absent when no order is done.
std::optional<double> OrdersMakespan(const std::vector<gateway::v1::Order>& orders);

// "t=123s  done 4/12  in progress 5  queued 3  forklifts moving 5/6", with
// "  failed N" / "  cancelled N" when there are any. In progress counts the
// assigned orders too; moving counts MOVING and REROUTING forklifts.
std::string ProgressLine(double warehouse_time_s, const OrderCounts& counts,
                         const gateway::v1::Fleet& fleet);

// What was last seen of the warehouse, to tell what changed since.
struct Observation {
  std::map<std::string, gateway::v1::Order> orders;  // by order id
  std::map<std::string, gateway::v1::Forklift> forklifts;  // by forklift id
  double reroutes = 0.0;       // forklane_fleet_reroutes_total
  double reassignments = 0.0;  // forklane_allocation_reassignments_total
};
Observation Observe(const std::vector<gateway::v1::Order>& orders, const gateway::v1::Fleet& fleet,
                    double reroutes, double reassignments);

// The events of note from `before` to `after`, one line each, in this order:
// reroutes (the fleet monitor's counter went up; the forklifts seen
// rerouting are named), forklifts taken out of service (alerts),
// reassignments (task allocation's counter went up: orders of a forklift
// taken out queued again; those seen are named with the forklift), orders
// that failed or were cancelled. An order that goes back to the queue
// because its mission could not be planned yet is no event: it is retried.
std::vector<std::string> EventsBetween(const Observation& before, const Observation& after);

// The end of a run.
struct RunSummary {
  int forklifts = 0;
  int orders = 0;     // orders of the scenario
  int submitted = 0;  // accepted by the gateway
  OrderCounts counts;  // every order the gateway lists
  std::optional<double> makespan_s;
  int maneuvers = 0;
  std::optional<double> reroutes;       // absent: the metric could not be read
  std::optional<double> reassignments;  // absent: the metric could not be read
  std::optional<int> conflicts;         // absent: the trajectories could not be checked
  // The least distance between two forklift bodies over the run, from the
  // physical forklifts' true traces (absent: ideal forklifts, no traces).
  std::optional<double> min_gap_m;
  bool timed_out = false;
};

// One line of key=value fields:
// "forklifts=6 orders=12 submitted=12 done=12/12 failed=0 cancelled=0
//  makespan=931.200 maneuvers=81 reroutes=0 reassignments=0 conflicts=0"
// (one line; done is out of every order listed; "n/a" for what could not be
// read; " min_gap=0.412" appended when known, then " timeout" on a timeout).
std::string SummaryLine(const RunSummary& summary);

// 2 when the run timed out, an order of the scenario was not accepted, or
// not every order listed is done;
// otherwise 3 when the executed trajectories conflict (or could not be
// checked) or two forklift bodies touched (min_gap 0); otherwise 0. (1, bad usage or a failed start, is decided before.)
int ExitStatus(const RunSummary& summary);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_RUN_REPORT_H_
