// mission_stream_bench: routing's planning time per mission as the routing
// service meets it, without the services around it. A generated warehouse's
// forklifts stand at their depots; its orders arrive at a steady rate of
// warehouse time; each goes to the idle forklift nearest its pickup, and
// FleetPlanner::PlanMission plans the mission the dispatcher would ask for
// (pickup, unload, back to the depot) against the reservations of every
// forklift already on its way. Per plan: its wall time, its search's
// expansions, and the mission's warehouse duration (the plan's quality).
// Figures: docs/benchmarks.md ("Planning a mission in a busy warehouse").
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "core/common/cli.h"
#include "core/map/map_json.h"
#include "core/plan/task_file.h"
#include "core/routing/fleet_planner.h"
#include "nlohmann/json.hpp"

ABSL_FLAG(std::string, map, "", "Generated warehouse map (sim/scenarios/generate_warehouse.py)");
ABSL_FLAG(std::string, tasks, "", "Its orders file: forklifts at their depots and their tasks");
ABSL_FLAG(int, missions, 400, "Plan this many missions, then stop");
ABSL_FLAG(double, orders_per_s, 0.6, "Orders arriving per warehouse second");
ABSL_FLAG(double, lead, 30.0, "A mission starts this long after it is asked for, warehouse s");
ABSL_FLAG(double, speed, 1.0, "Maximum speed, m/s");
ABSL_FLAG(std::string, turn_rate, "5", "Turn rate, deg/s, or inf");
ABSL_FLAG(double, margin, 5.0, "Safety margin after each node and arc hold, s (make load's)");
ABSL_FLAG(std::string, mode, "time-windows+maneuvers", "Planner: time-windows | time-windows+maneuvers");
ABSL_FLAG(bool, legs_in_turn, true,
          "Plan the legs in turn, as routing does (SearchLimits::legs_in_turn); false: the whole mission at once");
ABSL_FLAG(double, heuristic_weight, 1.0,
          "Weighted A* (SearchLimits::heuristic_weight), 1 to 1000; 1: exact");
ABSL_FLAG(std::string, out, "", "Write the figures as JSON to this file");
ABSL_FLAG(bool, progress, true, "Show progress on a terminal (stderr)");

namespace {

using forklane::Ticks;
namespace map = forklane::map;
namespace routing = forklane::routing;

struct Order {
  map::NodeIndex pickup;
  map::NodeIndex dropoff;
  std::string pickup_id;
  std::string dropoff_id;
};

struct Sample {
  double warehouse_s;
  double wall_ms;
  int64_t expansions;
  int64_t labels;
  int busy;             // forklifts on a route when it was planned
  double mission_s;     // the planned mission's duration (-1: not planned)
  double lower_bound_s;  // its turn-free travel time on an empty floor
  double first_wait_s;   // of which standing at the start before leaving
  double wait_by_kind[6];  // standing elsewhere, by map::NodeKind (turns and service included)
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * static_cast<double>(v.size())) - 1));
  return v[i];
}

int Fail(const absl::Status& s) {
  std::cerr << "mission_stream_bench: " << s.message() << "\n";
  return 1;
}

int Run() {
  if (absl::GetFlag(FLAGS_map).empty() || absl::GetFlag(FLAGS_tasks).empty()) {
    return Fail(absl::InvalidArgumentError("--map and --tasks are required (see --help)"));
  }
  const int missions = absl::GetFlag(FLAGS_missions);
  const double rate = absl::GetFlag(FLAGS_orders_per_s);
  if (missions <= 0) return Fail(absl::InvalidArgumentError("--missions must be > 0"));
  if (!(rate > 0.0)) return Fail(absl::InvalidArgumentError("--orders_per_s must be > 0"));
  if (!(absl::GetFlag(FLAGS_lead) >= 0.0)) return Fail(absl::InvalidArgumentError("--lead must be >= 0"));
  const std::optional<routing::PlannerMode> mode = routing::ParsePlannerMode(absl::GetFlag(FLAGS_mode));
  if (!mode || *mode == routing::PlannerMode::kShortest) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--mode: '", absl::GetFlag(FLAGS_mode), "' (expected time-windows or time-windows+maneuvers)")));
  }
  map::MotionModel motion;
  motion.max_speed_mps = absl::GetFlag(FLAGS_speed);
  absl::StatusOr<double> turn_rate = map::ParseTurnRate(absl::GetFlag(FLAGS_turn_rate));
  if (!turn_rate.ok()) return Fail(turn_rate.status());
  motion.turn_rate_dps = *turn_rate;
  motion.safety_margin_seconds = absl::GetFlag(FLAGS_margin);
  if (absl::Status s = motion.Validate(); !s.ok()) return Fail(s);

  absl::StatusOr<map::WarehouseMap> warehouse = map::LoadMapFile(absl::GetFlag(FLAGS_map));
  if (!warehouse.ok()) return Fail(warehouse.status());
  absl::StatusOr<forklane::plan::TaskFile> file = forklane::plan::LoadTaskFile(absl::GetFlag(FLAGS_tasks), *warehouse);
  if (!file.ok()) return Fail(file.status());

  routing::FleetPlanner fleet(*warehouse, motion);
  std::vector<routing::OwnerId> forklifts;
  std::vector<routing::Stop> depots;
  std::vector<map::NodeIndex> starts;  // where each forklift stood at the start
  size_t most_tasks = 0;
  for (const auto& fl : file->forklifts) {
    const map::NodeIndex start = *warehouse->FindNode(fl.start_node);
    absl::StatusOr<routing::OwnerId> f = fleet.AddForklift(fl.id, start, 0, fl.heading_deg);
    if (!f.ok()) return Fail(f.status());
    forklifts.push_back(*f);
    starts.push_back(start);
    routing::Stop depot;
    depot.node = fl.depot_station ? warehouse->FindStation(*fl.depot_station)->node : start;
    depot.station = fl.depot_station.value_or("");
    depots.push_back(depot);
    most_tasks = std::max(most_tasks, fl.tasks.size());
  }
  // The orders, the first task of every forklift first: pickups spread over the floor.
  std::vector<Order> orders;
  for (size_t k = 0; k < most_tasks; ++k) {
    for (const auto& fl : file->forklifts) {
      if (k >= fl.tasks.size()) continue;
      const auto& task = fl.tasks[k];
      orders.push_back({warehouse->FindStation(task.pickup_station)->node,
                        warehouse->FindStation(task.dropoff_station)->node, task.pickup_station,
                        task.dropoff_station});
    }
  }
  if (orders.empty()) return Fail(absl::InvalidArgumentError("the tasks file has no task"));
  auto station_stop = [&](map::NodeIndex node, const std::string& id, forklane::plan::Action action) {
    routing::Stop stop;
    stop.node = node;
    stop.station = id;
    stop.action = action;
    stop.heading_deg = warehouse->FindStation(id)->heading_deg;
    stop.service = forklane::DurationToTicksCeil(action == forklane::plan::Action::kLoad ? motion.load_seconds
                                                                                      : motion.unload_seconds);
    return stop;
  };

  const Ticks lead = forklane::DurationToTicksCeil(absl::GetFlag(FLAGS_lead));
  routing::SearchLimits limits;
  limits.legs_in_turn = absl::GetFlag(FLAGS_legs_in_turn);
  limits.heuristic_weight = absl::GetFlag(FLAGS_heuristic_weight);
  const Ticks step = forklane::kTicksPerSecond;
  std::vector<Sample> samples;
  std::deque<size_t> queue;  // orders waiting for a forklift
  size_t next_order = 0;
  int failures = 0;
  const bool show = absl::GetFlag(FLAGS_progress) && isatty(STDERR_FILENO) != 0;
  const absl::Time started = absl::Now();
  for (Ticks now = 0; static_cast<int>(samples.size()) < missions; now += step) {
    fleet.AdvanceClock(now);
    while (static_cast<double>(next_order) < forklane::TicksToSeconds(now) * rate) {
      queue.push_back(next_order % orders.size());
      ++next_order;
    }
    std::vector<size_t> idle;
    int busy = 0;
    for (size_t i = 0; i < forklifts.size(); ++i) {
      const routing::Route& r = fleet.route(forklifts[i]);
      if (r.empty() || r.end_time() <= now) {
        idle.push_back(i);
      } else {
        ++busy;
      }
    }
    // Where forklift i stands (idle: where its last route ended).
    auto at = [&](size_t i) {
      const routing::Route& r = fleet.route(forklifts[i]);
      return r.empty() ? starts[i] : r.steps.back().node;
    };
    size_t tries = queue.size();
    while (!queue.empty() && !idle.empty() && tries-- > 0 && static_cast<int>(samples.size()) < missions) {
      const Order& order = orders[queue.front()];
      queue.pop_front();
      // The idle forklift nearest the pickup (turn-free travel time).
      const auto to_pickup = fleet.planner().TimeToGoal(order.pickup);
      size_t best = 0;
      for (size_t k = 1; k < idle.size(); ++k) {
        if ((*to_pickup)[at(idle[k])] < (*to_pickup)[at(idle[best])]) best = k;
      }
      const size_t i = idle[best];
      const map::NodeIndex from = at(i);
      std::vector<routing::Stop> stops = {
          station_stop(order.pickup, order.pickup_id, forklane::plan::Action::kLoad),
          station_stop(order.dropoff, order.dropoff_id, forklane::plan::Action::kUnload), depots[i]};
      const absl::Time t0 = absl::Now();
      absl::StatusOr<routing::PlanResult> result = fleet.PlanMission(forklifts[i], stops, now + lead, *mode, limits);
      const double wall_ms = absl::ToDoubleMilliseconds(absl::Now() - t0);
      if (!result.ok()) return Fail(result.status());
      const bool planned = result->outcome == routing::PlanOutcome::kFeasible;
      Sample sample{forklane::TicksToSeconds(now), wall_ms, result->stats.expansions, result->stats.labels,
                    busy, planned ? forklane::TicksToSeconds(result->route.end_time() - (now + lead)) : -1.0,
                    forklane::TicksToSeconds(fleet.MissionLowerBound(from, stops)), 0.0, {}};
      if (planned) {
        const auto& st = result->route.steps;
        sample.first_wait_s = forklane::TicksToSeconds(st.front().depart - (now + lead));
        for (size_t k = 1; k + 1 < st.size(); ++k) {
          sample.wait_by_kind[static_cast<int>(warehouse->node(st[k].node).kind)] +=
              forklane::TicksToSeconds(st[k].depart - st[k].arrive);
        }
      }
      samples.push_back(sample);
      if (planned) {
        idle.erase(idle.begin() + static_cast<std::ptrdiff_t>(best));
        ++busy;
      } else {
        ++failures;
        queue.push_back(static_cast<size_t>(&order - orders.data()));
      }
      if (show && samples.size() % 10 == 0) {
        std::fprintf(stderr, "\rplanned %zu/%d missions, warehouse %.0f s, %d busy   ", samples.size(), missions,
                     forklane::TicksToSeconds(now), busy);
      }
    }
  }
  if (show) std::fprintf(stderr, "\n");
  const double wall_s = absl::ToDoubleSeconds(absl::Now() - started);

  std::vector<double> ms, exp, dur, ms_busy;
  int max_busy = 0;
  for (const Sample& s : samples) {
    max_busy = std::max(max_busy, s.busy);
  }
  for (const Sample& s : samples) {
    ms.push_back(s.wall_ms);
    exp.push_back(static_cast<double>(s.expansions));
    if (s.mission_s >= 0) dur.push_back(s.mission_s);
    if (2 * s.busy >= max_busy) ms_busy.push_back(s.wall_ms);
  }
  double sum = 0, dsum = 0;
  for (double v : ms) sum += v;
  for (double v : dur) dsum += v;
  nlohmann::json j = {
      {"forklifts", forklifts.size()},
      {"nodes", warehouse->num_nodes()},
      {"missions", samples.size()},
      {"not_planned", failures},
      {"mode", std::string(routing::PlannerModeName(*mode))},
      {"orders_per_s", rate},
      {"legs_in_turn", limits.legs_in_turn},
      {"heuristic_weight", limits.heuristic_weight},
      {"warehouse_s", samples.empty() ? 0.0 : samples.back().warehouse_s},
      {"busy_max", max_busy},
      {"plan_ms_p50", Percentile(ms, 0.5)},
      {"plan_ms_p90", Percentile(ms, 0.9)},
      {"plan_ms_p99", Percentile(ms, 0.99)},
      {"plan_ms_max", Percentile(ms, 1.0)},
      {"plan_ms_mean", ms.empty() ? 0.0 : sum / static_cast<double>(ms.size())},
      {"plan_ms_p99_busy_half", Percentile(ms_busy, 0.99)},
      {"expansions_p50", Percentile(exp, 0.5)},
      {"expansions_p99", Percentile(exp, 0.99)},
      {"mission_s_mean", dur.empty() ? 0.0 : dsum / static_cast<double>(dur.size())},
      {"mission_s_p99", Percentile(dur, 0.99)},
      {"wall_s", wall_s},
  };
  if (!absl::GetFlag(FLAGS_out).empty()) {
    nlohmann::json all = j;
    for (const Sample& s : samples) {
      all["samples"].push_back({s.warehouse_s, s.wall_ms, s.expansions, s.labels, s.busy, s.mission_s,
                                s.lower_bound_s, s.first_wait_s,
                                std::vector<double>(std::begin(s.wait_by_kind), std::end(s.wait_by_kind))});
    }
    std::ofstream out(absl::GetFlag(FLAGS_out));
    out << all.dump() << "\n";
    if (!out) return Fail(absl::PermissionDeniedError(absl::StrCat(absl::GetFlag(FLAGS_out), ": cannot write")));
  }
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  forklane::cli::ParseFlags(argc, argv, "mission_stream_bench",
                            "routing's planning time per mission in a busy generated warehouse.\n\n"
                            "  mission_stream_bench --map warehouse-n1000-s1.json --tasks orders-n1000-s1.json\n\n"
                            "Prints one JSON line: plan_ms_p50/p99/max, expansions, mission_s (see --help).",
                            "bench/mission_stream");
  return Run();
}
