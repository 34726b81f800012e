// forklane-plan: the offline planner. Reads a warehouse map (JSON, or a
// MovingAI .map grid) and either a task file or a MovingAI .scen file, plans
// every forklift with the routing core, verifies the plan with the
// independent conflict checker, writes the plan (JSON, optionally SVG) and
// prints a one-line summary. See docs/forklane-plan.md.
//
// Exit status: 0 complete and conflict-free; 1 bad input or flags;
// 2 some forklifts could not be planned; 3 the checker found problems.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "core/check/conflict_checker.h"
#include "core/common/cli.h"
#include "core/common/status_macros.h"
#include "core/map/map_json.h"
#include "core/map/movingai.h"
#include "core/plan/plan_json.h"
#include "core/plan/plan_svg.h"
#include "core/plan/task_file.h"
#include "core/routing/fleet_planner.h"

ABSL_FLAG(std::string, map, "", "Warehouse map: a JSON map (docs/map-format.md) or a MovingAI .map grid");
ABSL_FLAG(std::string, tasks, "", "Task file (docs/task-format.md); or use --scen");
ABSL_FLAG(std::string, scen, "", "MovingAI .scen file: one forklift per agent, start cell to goal cell");
ABSL_FLAG(int, agents, 0, "With --scen: plan the first N agents (0: all)");
ABSL_FLAG(std::string, mode, "time-windows+maneuvers",
          "Planner: shortest | time-windows | time-windows+maneuvers");
ABSL_FLAG(std::string, priority, "",
          "Planning order: given | longest-first | shortest-first (default: given for task "
          "files, shortest-first for scenarios)");
ABSL_FLAG(double, speed, 1.0, "Maximum speed, m/s");
ABSL_FLAG(std::string, turn_rate, "5", "Turn rate, deg/s, or inf (turning takes no time)");
ABSL_FLAG(double, load_time, 20.0, "Time to load a pallet, s");
ABSL_FLAG(double, unload_time, 20.0, "Time to unload a pallet, s");
ABSL_FLAG(double, margin, 0.0, "Safety margin: a node or arc stays held this long after use, s");
ABSL_FLAG(double, time_limit, 60.0, "Planning deadline, s of wall time");
ABSL_FLAG(int, max_restarts, 20, "Re-plannings with failed forklifts promoted to the front");
ABSL_FLAG(bool, local_repair, true,
          "Before giving a forklift up, re-plan it first with the forklifts in its way planned after it");
ABSL_FLAG(double, horizon, 86400.0, "No forklift may arrive later than this, s");
ABSL_FLAG(std::string, out, "", "Write the plan as JSON to this file");
ABSL_FLAG(std::string, svg, "", "Write a picture of the plan (SVG) to this file");
ABSL_FLAG(bool, progress, true, "Show progress on a terminal (stderr)");
ABSL_FLAG(bool, list_problems, true, "Print each problem the checker finds (at most 20)");

namespace {

using forklane::Ticks;
namespace map = forklane::map;
namespace plan = forklane::plan;
namespace routing = forklane::routing;

struct Loaded {
  std::vector<routing::BatchItem> items;
  std::vector<map::NodeIndex> starts;  // where each item's forklift starts
  routing::PriorityRule default_priority = routing::PriorityRule::kGivenOrder;
};

absl::StatusOr<Loaded> AddScenario(const map::WarehouseMap& warehouse, routing::FleetPlanner& fleet,
                                   const std::string& path, int agents) {
  if (!warehouse.grid()) {
    return absl::InvalidArgumentError("--scen needs a MovingAI grid map (--map FILE.map)");
  }
  FL_ASSIGN_OR_RETURN(std::vector<map::ScenarioAgent> scen, map::LoadMovingAiScen(path, warehouse));
  if (agents < 0) return absl::InvalidArgumentError("--agents must be >= 0");
  if (agents > static_cast<int>(scen.size())) {
    return absl::InvalidArgumentError(absl::StrCat("--agents ", agents, ": ", path, " has only ",
                                                   scen.size(), " agents"));
  }
  if (agents > 0) scen.resize(static_cast<size_t>(agents));
  Loaded loaded;
  loaded.default_priority = routing::PriorityRule::kShortestFirst;
  for (size_t i = 0; i < scen.size(); ++i) {
    const map::NodeIndex start = warehouse.grid()->NodeAt(scen[i].start_x, scen[i].start_y);
    const map::NodeIndex goal = warehouse.grid()->NodeAt(scen[i].goal_x, scen[i].goal_y);
    absl::StatusOr<routing::OwnerId> f =
        fleet.AddForklift(absl::StrCat("a", i), start, 0, std::nullopt, Ticks{0});
    if (!f.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": agent ", i, ": ", f.status().message()));
    }
    routing::Stop stop;
    stop.node = goal;
    loaded.items.push_back({*f, 0, {stop}});
    loaded.starts.push_back(start);
  }
  return loaded;
}

absl::StatusOr<Loaded> AddTasks(const map::WarehouseMap& warehouse, routing::FleetPlanner& fleet,
                                const std::string& path, const map::MotionModel& motion) {
  FL_ASSIGN_OR_RETURN(plan::TaskFile file, plan::LoadTaskFile(path, warehouse));
  Loaded loaded;
  for (const plan::ForkliftTasks& fl : file.forklifts) {
    const Ticks release = forklane::SecondsToTicks(fl.release);
    const map::NodeIndex start = *warehouse.FindNode(fl.start_node);
    FL_ASSIGN_OR_RETURN(routing::OwnerId f, fleet.AddForklift(fl.id, start, release, fl.heading_deg, release));
    loaded.starts.push_back(start);
    std::vector<routing::Stop> stops;
    auto station_stop = [&](const std::string& id, plan::Action action) {
      const map::Station* st = warehouse.FindStation(id);
      routing::Stop stop;
      stop.node = st->node;
      stop.action = action;
      stop.station = id;
      stop.heading_deg = action == plan::Action::kNone ? std::nullopt : st->heading_deg;
      stop.service = forklane::DurationToTicksCeil(action == plan::Action::kLoad     ? motion.load_seconds
                                                   : action == plan::Action::kUnload ? motion.unload_seconds
                                                                                     : 0.0);
      return stop;
    };
    for (const plan::TransportTask& task : fl.tasks) {
      stops.push_back(station_stop(task.pickup_station, plan::Action::kLoad));
      stops.push_back(station_stop(task.dropoff_station, plan::Action::kUnload));
    }
    if (fl.depot_station) stops.push_back(station_stop(*fl.depot_station, plan::Action::kNone));
    loaded.items.push_back({f, release, std::move(stops)});
  }
  return loaded;
}

absl::Status WriteFile(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
  out.close();
  if (!out) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot write file"));
  return absl::OkStatus();
}

int Run() {
  auto fail = [](const absl::Status& status) {
    std::cerr << "forklane-plan: " << status.message() << "\n";
    return 1;
  };
  const std::string map_path = absl::GetFlag(FLAGS_map);
  const std::string tasks_path = absl::GetFlag(FLAGS_tasks);
  const std::string scen_path = absl::GetFlag(FLAGS_scen);
  if (map_path.empty()) return fail(absl::InvalidArgumentError("--map is required (see --help)"));
  if (tasks_path.empty() == scen_path.empty()) {
    return fail(absl::InvalidArgumentError("give exactly one of --tasks and --scen (see --help)"));
  }
  const std::optional<routing::PlannerMode> mode = routing::ParsePlannerMode(absl::GetFlag(FLAGS_mode));
  if (!mode) {
    return fail(absl::InvalidArgumentError(absl::StrCat(
        "--mode: unknown planner '", absl::GetFlag(FLAGS_mode),
        "' (expected shortest, time-windows or time-windows+maneuvers)")));
  }
  map::MotionModel motion;
  motion.max_speed_mps = absl::GetFlag(FLAGS_speed);
  absl::StatusOr<double> turn_rate = map::ParseTurnRate(absl::GetFlag(FLAGS_turn_rate));
  if (!turn_rate.ok()) return fail(absl::InvalidArgumentError(absl::StrCat("--turn_rate: ", turn_rate.status().message())));
  motion.turn_rate_dps = *turn_rate;
  motion.load_seconds = absl::GetFlag(FLAGS_load_time);
  motion.unload_seconds = absl::GetFlag(FLAGS_unload_time);
  motion.safety_margin_seconds = absl::GetFlag(FLAGS_margin);
  if (absl::Status s = motion.Validate(); !s.ok()) return fail(s);
  const double time_limit = absl::GetFlag(FLAGS_time_limit);
  if (!(time_limit > 0.0)) return fail(absl::InvalidArgumentError("--time_limit must be > 0"));
  if (!(absl::GetFlag(FLAGS_horizon) > 0.0)) return fail(absl::InvalidArgumentError("--horizon must be > 0"));

  absl::StatusOr<map::WarehouseMap> warehouse = map::LoadMapFile(map_path);
  if (!warehouse.ok()) return fail(warehouse.status());
  routing::FleetPlanner fleet(*warehouse, motion);
  absl::StatusOr<Loaded> loaded = scen_path.empty()
                                      ? AddTasks(*warehouse, fleet, tasks_path, motion)
                                      : AddScenario(*warehouse, fleet, scen_path, absl::GetFlag(FLAGS_agents));
  if (!loaded.ok()) return fail(loaded.status());

  routing::BatchOptions options;
  options.mode = *mode;
  options.priority = loaded->default_priority;
  if (!absl::GetFlag(FLAGS_priority).empty()) {
    const std::optional<routing::PriorityRule> rule = routing::ParsePriorityRule(absl::GetFlag(FLAGS_priority));
    if (!rule) {
      return fail(absl::InvalidArgumentError(absl::StrCat(
          "--priority: unknown rule '", absl::GetFlag(FLAGS_priority),
          "' (expected given, longest-first or shortest-first)")));
    }
    options.priority = *rule;
  }
  options.max_restarts = absl::GetFlag(FLAGS_max_restarts);
  options.local_repair = absl::GetFlag(FLAGS_local_repair);
  const absl::Time started = absl::Now();
  options.deadline = started + absl::Seconds(time_limit);
  options.limits.horizon = forklane::DurationToTicksCeil(absl::GetFlag(FLAGS_horizon));
  const bool show_progress = absl::GetFlag(FLAGS_progress) && isatty(STDERR_FILENO) != 0 &&
                             loaded->items.size() >= 50;
  if (show_progress) {
    options.progress = [](int done, int total, int restarts) {
      if (done % 25 == 0 || done == total) {
        std::fprintf(stderr, "\rplanning %d/%d forklifts (restarts %d)   ", done, total, restarts);
        if (done == total) std::fprintf(stderr, "\n");
      }
    };
  }
  absl::StatusOr<routing::BatchResult> batch = fleet.PlanBatch(loaded->items, options);
  if (!batch.ok()) return fail(batch.status());
  const double seconds = absl::ToDoubleSeconds(absl::Now() - started);

  plan::Plan result = fleet.ExportPlan();
  result.metrics.planning_seconds = seconds;
  const forklane::check::CheckReport report = forklane::check::CheckPlan(*warehouse, motion, result);
  result.metrics.turns = report.turns;

  double lower_bound = 0.0;
  for (size_t i = 0; i < loaded->items.size(); ++i) {
    lower_bound += forklane::TicksToSeconds(fleet.MissionLowerBound(loaded->starts[i], loaded->items[i].stops));
  }
  if (!absl::GetFlag(FLAGS_out).empty()) {
    if (absl::Status s = WriteFile(absl::GetFlag(FLAGS_out), plan::PlanToJson(result)); !s.ok()) return fail(s);
  }
  if (!absl::GetFlag(FLAGS_svg).empty()) {
    std::vector<plan::SvgMark> marks;
    for (const auto& p : report.problems) marks.push_back({p.x, p.y, p.message});
    if (absl::Status s = WriteFile(absl::GetFlag(FLAGS_svg), plan::PlanToSvg(*warehouse, result, marks)); !s.ok()) {
      return fail(s);
    }
  }
  int unplanned = 0;
  for (size_t i = 0; i < loaded->items.size(); ++i) {
    if (batch->outcomes[i] != routing::PlanOutcome::kFeasible) {
      ++unplanned;
      if (unplanned <= 20) {
        std::cerr << "not planned: " << fleet.forklift_id(loaded->items[i].forklift) << ": "
                  << routing::PlanOutcomeName(batch->outcomes[i]) << ": " << batch->reasons[i] << "\n";
      }
    }
  }
  if (absl::GetFlag(FLAGS_list_problems)) {
    int shown = 0;
    for (const auto& p : report.problems) {
      if (++shown > 20) {
        std::cerr << "... and " << report.problems.size() - 20 << " more problems\n";
        break;
      }
      std::cerr << "checker: " << forklane::check::ProblemKindName(p.kind) << ": " << p.message << "\n";
    }
  }
  const int planned = static_cast<int>(loaded->items.size()) - unplanned;
  std::printf(
      "forklifts=%zu planned=%d mode=%s sum_of_costs=%s makespan=%s turns=%d conflicts=%d "
      "problems=%zu planning_seconds=%.3f lower_bound=%s ratio=%.4f restarts=%d\n",
      loaded->items.size(), planned, std::string(routing::PlannerModeName(*mode)).c_str(),
      absl::StrFormat("%.3f", result.metrics.sum_of_costs).c_str(),
      absl::StrFormat("%.3f", result.metrics.makespan).c_str(), report.turns, report.conflicts(),
      report.problems.size(), seconds, absl::StrFormat("%.3f", lower_bound).c_str(),
      lower_bound > 0 ? result.metrics.sum_of_costs / lower_bound : 1.0, batch->restarts);
  if (unplanned > 0) return 2;
  if (!report.ok()) return 3;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  forklane::cli::ParseFlags(
      argc, argv, "forklane-plan",
      "plans conflict-free timed routes for a fleet of forklifts.\n\n"
      "  forklane-plan --map MAP.json --tasks TASKS.json [--out plan.json] [--svg plan.svg]\n"
      "  forklane-plan --map GRID.map --scen GRID.scen --agents N --turn-rate inf\n\n"
      "Prints: forklifts planned sum_of_costs makespan turns conflicts planning_seconds ...\n"
      "Exit status: 0 complete and conflict-free, 1 bad input, 2 some forklifts not planned,\n"
      "3 the conflict checker found problems.",
      "tools/plan");
  return Run();
}
