// -----------------------------------------------------------------------------
// File: scenario.h
// -----------------------------------------------------------------------------
//
// What forklane-warehouse runs: a task file (docs/task-format.md) read as a
// live scenario. Its forklifts become simulators, standing where the file
// says; every task of every forklift becomes one transport order for the
// gateway, in file order. The file's pre-assignment of tasks to forklifts is
// deliberately dropped: in the running warehouse, task allocation decides
// (Vivaldini et al. 2010, section III, Step 1).
#ifndef FORKLANE_TOOLS_WAREHOUSE_SCENARIO_H_
#define FORKLANE_TOOLS_WAREHOUSE_SCENARIO_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/map/warehouse_map.h"
#include "core/plan/task_file.h"

namespace forklane::warehouse {

// One simulated forklift (forklane-forklift --id --node --heading).
struct ForkliftSpec {
  std::string id;
  std::string node;                   // start node id
  std::optional<double> heading_deg;  // absent: the simulator's default
};

// One order for POST /v1/orders.
struct OrderSpec {
  std::string request_id;  // "<scenario file stem>-<task id>": resubmission is idempotent
  std::string pickup_station;
  std::string dropoff_station;
};

struct Scenario {
  std::vector<ForkliftSpec> forklifts;  // in file order
  std::vector<OrderSpec> orders;        // every task of every forklift, in file order
  // The file's "faults" section (docs/task-format.md): each is POSTed to
  // /v1/faults once the warehouse clock reaches its at_s.
  std::vector<plan::ScheduledFault> faults;
};

// The file name without directories and its last extension:
// "sim/scenarios/paper-orders.json" -> "paper-orders".
std::string FileStem(absl::string_view path);

// The scenario of a validated task file read from `path` (whose stem prefixes
// every request id).
Scenario ScenarioFromTaskFile(const plan::TaskFile& file, absl::string_view path);

// LoadTaskFile (validated against `map`; errors name the file) and the above;
// each fault must also read as a forklane.fleet.v1.Fault (protobuf JSON):
// kInvalidArgument naming the file and "faults[i].fault" otherwise.
absl::StatusOr<Scenario> LoadScenario(const std::string& path, const map::WarehouseMap& map);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_SCENARIO_H_
