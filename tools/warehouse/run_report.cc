// Progress, events, summary and exit status of a warehouse run (see
// run_report.h).
#include "tools/warehouse/run_report.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace forklane::warehouse {
namespace {

std::string Number(std::optional<double> value, int decimals) {
  if (!value) return "n/a";
  return absl::StrFormat("%.*f", decimals, *value);
}

}  // namespace

OrderCounts CountOrders(const std::vector<gateway::v1::Order>& orders) {
  OrderCounts counts;
  counts.total = static_cast<int>(orders.size());
  for (const gateway::v1::Order& order : orders) {
    switch (order.state()) {
      case allocation::v1::ORDER_STATE_QUEUED: ++counts.queued; break;
      case allocation::v1::ORDER_STATE_ASSIGNED: ++counts.assigned; break;
      case allocation::v1::ORDER_STATE_IN_PROGRESS: ++counts.in_progress; break;
      case allocation::v1::ORDER_STATE_DONE: ++counts.done; break;
      case allocation::v1::ORDER_STATE_FAILED: ++counts.failed; break;
      case allocation::v1::ORDER_STATE_CANCELLED: ++counts.cancelled; break;
      default: break;  // UNSPECIFIED: counted in total only
    }
  }
  return counts;
}

std::optional<double> OrdersMakespan(const std::vector<gateway::v1::Order>& orders) {
  std::optional<double> first_submission;
  std::optional<double> last_done;
  for (const gateway::v1::Order& order : orders) {
    first_submission = std::min(first_submission.value_or(order.created_time()), order.created_time());
    for (const gateway::v1::OrderEvent& event : order.history()) {
      if (event.state() == allocation::v1::ORDER_STATE_DONE) {
        last_done = std::max(last_done.value_or(event.time()), event.time());
      }
    }
  }
  if (!first_submission || !last_done) return std::nullopt;
  return *last_done - *first_submission;
}

std::string ProgressLine(double warehouse_time_s, const OrderCounts& counts,
                         const gateway::v1::Fleet& fleet) {
  int moving = 0;
  for (const gateway::v1::Forklift& forklift : fleet.forklifts()) {
    if (forklift.state() == fleet::v1::FORKLIFT_STATE_MOVING ||
        forklift.state() == fleet::v1::FORKLIFT_STATE_REROUTING) {
      ++moving;
    }
  }
  std::string line = absl::StrFormat(
      "t=%.0fs  done %d/%d  in progress %d  queued %d  forklifts moving %d/%d", warehouse_time_s,
      counts.done, counts.total, counts.assigned + counts.in_progress, counts.queued, moving,
      fleet.forklifts_size());
  if (counts.failed > 0) absl::StrAppend(&line, "  failed ", counts.failed);
  if (counts.cancelled > 0) absl::StrAppend(&line, "  cancelled ", counts.cancelled);
  return line;
}

Observation Observe(const std::vector<gateway::v1::Order>& orders, const gateway::v1::Fleet& fleet,
                    double reroutes, double reassignments) {
  Observation observation;
  for (const gateway::v1::Order& order : orders) observation.orders[order.id()] = order;
  for (const gateway::v1::Forklift& forklift : fleet.forklifts()) {
    observation.forklifts[forklift.id()] = forklift;
  }
  observation.reroutes = reroutes;
  observation.reassignments = reassignments;
  return observation;
}

std::vector<std::string> EventsBetween(const Observation& before, const Observation& after) {
  std::vector<std::string> events;
  if (after.reroutes > before.reroutes) {
    std::vector<std::string> rerouting;
    for (const auto& [id, forklift] : after.forklifts) {
      if (forklift.state() == fleet::v1::FORKLIFT_STATE_REROUTING) rerouting.push_back(id);
    }
    std::string line = absl::StrFormat("reroute: %.0f new (total %.0f)",
                                       after.reroutes - before.reroutes, after.reroutes);
    if (!rerouting.empty()) absl::StrAppend(&line, "; rerouting now: ", absl::StrJoin(rerouting, ", "));
    events.push_back(std::move(line));
  }
  for (const auto& [id, forklift] : after.forklifts) {
    if (forklift.state() != fleet::v1::FORKLIFT_STATE_OUT_OF_SERVICE) continue;
    const auto was = before.forklifts.find(id);
    if (was != before.forklifts.end() && was->second.state() == fleet::v1::FORKLIFT_STATE_OUT_OF_SERVICE) {
      continue;
    }
    std::string line = absl::StrCat("alert: forklift ", id, " is out of service");
    if (!forklift.last_node().empty()) absl::StrAppend(&line, " (last at node ", forklift.last_node(), ")");
    events.push_back(std::move(line));
  }
  if (after.reassignments > before.reassignments) {
    // The orders seen going back to the queue from a forklift now out of service.
    std::vector<std::string> taken;
    for (const auto& [id, order] : after.orders) {
      const auto was = before.orders.find(id);
      if (order.state() != allocation::v1::ORDER_STATE_QUEUED || was == before.orders.end() ||
          was->second.forklift_id().empty()) {
        continue;
      }
      const auto forklift = after.forklifts.find(was->second.forklift_id());
      if (forklift != after.forklifts.end() &&
          forklift->second.state() == fleet::v1::FORKLIFT_STATE_OUT_OF_SERVICE) {
        taken.push_back(absl::StrCat(id, " (", order.request_id(), ") from ", forklift->first));
      }
    }
    std::string line = absl::StrFormat("reassignment: %.0f order(s) queued again (total %.0f)",
                                       after.reassignments - before.reassignments, after.reassignments);
    if (!taken.empty()) absl::StrAppend(&line, ": ", absl::StrJoin(taken, ", "));
    events.push_back(std::move(line));
  }
  for (const auto& [id, order] : after.orders) {
    const bool failed = order.state() == allocation::v1::ORDER_STATE_FAILED;
    const bool cancelled = order.state() == allocation::v1::ORDER_STATE_CANCELLED;
    if (!failed && !cancelled) continue;
    const auto was = before.orders.find(id);
    if (was != before.orders.end() && was->second.state() == order.state()) continue;
    std::string line = absl::StrCat("order ", id, " (", order.request_id(), ") ",
                                    failed ? "failed" : "was cancelled");
    if (!order.forklift_id().empty()) absl::StrAppend(&line, " on forklift ", order.forklift_id());
    events.push_back(std::move(line));
  }
  return events;
}

std::string SummaryLine(const RunSummary& summary) {
  std::string line = absl::StrCat(
      "forklifts=", summary.forklifts, " orders=", summary.orders, " submitted=", summary.submitted,
      " done=", summary.counts.done, "/", summary.counts.total, " failed=", summary.counts.failed,
      " cancelled=", summary.counts.cancelled, " makespan=", Number(summary.makespan_s, 3),
      " maneuvers=", summary.maneuvers, " reroutes=", Number(summary.reroutes, 0),
      " reassignments=", Number(summary.reassignments, 0), " conflicts=",
      summary.conflicts ? absl::StrCat(*summary.conflicts) : "n/a");
  if (summary.min_gap_m) absl::StrAppend(&line, " min_gap=", Number(*summary.min_gap_m, 3));
  if (summary.timed_out) absl::StrAppend(&line, " timeout");
  return line;
}

int ExitStatus(const RunSummary& summary) {
  const bool all_done = !summary.timed_out && summary.submitted == summary.orders &&
                        summary.counts.total >= summary.orders &&
                        summary.counts.done == summary.counts.total;
  if (!all_done) return 2;
  if (!summary.conflicts || *summary.conflicts > 0) return 3;
  if (summary.min_gap_m && !(*summary.min_gap_m > 0.0)) return 3;  // two bodies touched
  return 0;
}

}  // namespace forklane::warehouse
