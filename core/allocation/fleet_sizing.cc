#include "core/allocation/fleet_sizing.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"

namespace forklane::allocation {
namespace {

// Slack for comparing sums of seconds against due dates.
constexpr double kEpsilonS = 1e-9;
constexpr double kNoDue = std::numeric_limits<double>::infinity();

// An order reduced to what the schedule needs.
struct Job {
  std::string id;
  map::NodeIndex pickup = map::kNoNode;
  double service_s = 0.0;
  double due_s = kNoDue;  // relative to `now`
};

struct Schedule {
  std::vector<std::string> late;  // in scheduling order
  double makespan_s = 0.0;
};

// The earliest-due-date list schedule on forklifts starting at `starts`;
// `jobs` is already in EDD order.
Schedule ListSchedule(const std::vector<Job>& jobs, const std::vector<map::NodeIndex>& starts,
                      const std::vector<map::NodeIndex>& dropoffs, const TravelTimeFn& travel) {
  std::vector<map::NodeIndex> position = starts;
  std::vector<double> free_at(starts.size(), 0.0);
  Schedule schedule;
  for (size_t j = 0; j < jobs.size(); ++j) {
    const Job& job = jobs[j];
    std::optional<size_t> best;
    double best_finish = 0.0;
    for (size_t f = 0; f < position.size(); ++f) {
      const double approach = travel(position[f], job.pickup);
      if (!Reachable(approach)) continue;
      const double finish = free_at[f] + approach + job.service_s;
      if (!best.has_value() || finish < best_finish) {
        best = f;
        best_finish = finish;
      }
    }
    if (!best.has_value()) {
      schedule.late.push_back(job.id);
      continue;
    }
    position[*best] = dropoffs[j];
    free_at[*best] = best_finish;
    schedule.makespan_s = std::max(schedule.makespan_s, best_finish);
    if (best_finish > job.due_s + kEpsilonS) schedule.late.push_back(job.id);
  }
  return schedule;
}

}  // namespace

bool Reachable(double seconds) { return std::isfinite(seconds) && seconds >= 0.0; }

double ServiceSeconds(map::NodeIndex pickup, map::NodeIndex dropoff, int pallets,
                      const TravelTimeFn& travel, const ServiceTimes& times) {
  const double loaded = travel(pickup, dropoff);
  if (!Reachable(loaded)) return -1.0;
  double back = 0.0;
  if (pallets > 1) {
    back = travel(dropoff, pickup);
    if (!Reachable(back)) return -1.0;
  }
  return pallets * (loaded + times.load_s + times.unload_s) + (pallets - 1) * back;
}

absl::StatusOr<ServableOrder> CheckServable(const Order& order, const map::WarehouseMap& map,
                                            const TravelTimeFn& travel, const ServiceTimes& times) {
  FL_RETURN_IF_ERROR(ValidateOrder(order, map));
  ServableOrder servable;
  servable.pickup = map.FindStation(order.pickup_station)->node;
  servable.dropoff = map.FindStation(order.dropoff_station)->node;
  const std::string no_route =
      absl::StrCat("order '", order.id, "': no route between pickup '", order.pickup_station,
                   "' and dropoff '", order.dropoff_station, "': ");
  if (!Reachable(travel(servable.pickup, servable.dropoff))) {
    return absl::InvalidArgumentError(
        absl::StrCat(no_route, "dropoff station '", order.dropoff_station,
                     "' cannot be reached from pickup station '", order.pickup_station,
                     "' on map '", map.name(), "'"));
  }
  if (order.pallets > 1 && !Reachable(travel(servable.dropoff, servable.pickup))) {
    return absl::InvalidArgumentError(
        absl::StrCat(no_route, "pickup station '", order.pickup_station,
                     "' cannot be reached from dropoff station '", order.dropoff_station,
                     "' on map '", map.name(), "' (the way back between its ", order.pallets,
                     " pallet trips)"));
  }
  servable.service_s =
      ServiceSeconds(servable.pickup, servable.dropoff, order.pallets, travel, times);
  return servable;
}

absl::StatusOr<FleetSizing> SizeFleet(const std::vector<Order>& orders,
                                      const map::WarehouseMap& map,
                                      const std::vector<map::NodeIndex>& forklift_starts,
                                      const TravelTimeFn& travel, const ServiceTimes& times,
                                      Ticks now) {
  if (forklift_starts.empty()) {
    return absl::InvalidArgumentError("fleet sizing: no forklifts available");
  }
  for (size_t f = 0; f < forklift_starts.size(); ++f) {
    if (!map.Contains(forklift_starts[f])) {
      return absl::InvalidArgumentError(absl::StrCat("fleet sizing: forklift_starts[", f, "] = ",
                                                     forklift_starts[f].value(),
                                                     " is not a node of map '", map.name(), "'"));
    }
  }
  if (!Reachable(times.load_s) || !Reachable(times.unload_s)) {
    return absl::InvalidArgumentError(absl::StrCat("fleet sizing: service times load ",
                                                   times.load_s, " s, unload ", times.unload_s,
                                                   " s must be finite and >= 0"));
  }

  // Reduce the orders to jobs, then sort them by due date.
  std::vector<Job> jobs;
  std::vector<map::NodeIndex> dropoffs;
  double due_work_s = 0.0;
  double latest_due_s = -kNoDue;
  for (const Order& order : orders) {
    FL_ASSIGN_OR_RETURN(const ServableOrder servable, CheckServable(order, map, travel, times));
    Job job;
    job.id = order.id;
    job.pickup = servable.pickup;
    job.service_s = servable.service_s;
    if (order.due_time.has_value()) {
      job.due_s = TicksToSeconds(*order.due_time - now);
      due_work_s += job.service_s;
      latest_due_s = std::max(latest_due_s, job.due_s);
    }
    jobs.push_back(std::move(job));
    dropoffs.push_back(servable.dropoff);
  }
  std::vector<size_t> order_of(jobs.size());
  for (size_t i = 0; i < order_of.size(); ++i) order_of[i] = i;
  std::stable_sort(order_of.begin(), order_of.end(),
                   [&](size_t a, size_t b) { return jobs[a].due_s < jobs[b].due_s; });
  std::vector<Job> sorted_jobs;
  std::vector<map::NodeIndex> sorted_dropoffs;
  for (size_t i : order_of) {
    sorted_jobs.push_back(jobs[i]);
    sorted_dropoffs.push_back(dropoffs[i]);
  }

  // 1. The lower bound L = ceil(W / H).
  const int fleet = static_cast<int>(forklift_starts.size());
  int lower_bound = 1;
  if (due_work_s > 0.0) {
    if (latest_due_s <= 0.0) {
      lower_bound = fleet;  // every due date is already here: nothing smaller can help
    } else {
      const double ratio = std::ceil(due_work_s / latest_due_s - kEpsilonS);
      lower_bound = static_cast<int>(std::min<double>(ratio, fleet));
    }
  }
  lower_bound = std::max(1, lower_bound);

  // 2. The smallest k >= L whose list schedule is on time; 3. else all of them.
  FleetSizing result;
  for (int k = lower_bound; k <= fleet; ++k) {
    const std::vector<map::NodeIndex> starts(forklift_starts.begin(),
                                             forklift_starts.begin() + k);
    Schedule schedule = ListSchedule(sorted_jobs, starts, sorted_dropoffs, travel);
    result.forklifts_needed = k;
    result.makespan_s = schedule.makespan_s;
    result.feasible = schedule.late.empty();
    result.late_orders = std::move(schedule.late);
    if (result.feasible) break;
  }
  result.method = absl::StrCat(
      "lower bound ceil(W/H) = ", lower_bound, " (W = ", due_work_s,
      " s of work due within H = ", std::max(0.0, latest_due_s),
      " s); earliest-due-date list schedule checked from k = ", lower_bound, " to k = ",
      result.forklifts_needed, " of ", fleet, " forklifts");
  return result;
}

}  // namespace forklane::allocation
