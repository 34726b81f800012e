// -----------------------------------------------------------------------------
// File: task_file.h
// -----------------------------------------------------------------------------
//
// The offline planner's input besides the map: the forklifts, where they
// stand, and the transport tasks each must carry out (docs/task-format.md).
// The allocation of tasks to forklifts is given here; choosing it is the
// task-allocation service's job.
//
// Invariants of a TaskFile returned by ParseTaskFile/LoadTaskFile (validated
// against the map; a bad file yields an error and no tasks):
//   * forklift ids and task ids are unique and non-empty;
//   * every start node is a node of the map, and no two forklifts start on the
//     same node;
//   * every pickup is a loading station, every dropoff an unloading station,
//     every depot a depot or charger station (all of the map);
//   * release times are finite and >= 0.
#ifndef FORKLANE_CORE_PLAN_TASK_FILE_H_
#define FORKLANE_CORE_PLAN_TASK_FILE_H_

#include <optional>
#include <string>
#include "absl/strings/string_view.h"
#include <vector>

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"

namespace forklane::plan {

struct TransportTask {
  std::string id;
  std::string pickup_station;   // a loading station id
  std::string dropoff_station;  // an unloading station id
};

struct ForkliftTasks {
  std::string id;
  std::string start_node;  // node id where the forklift stands at `release`
  std::optional<double> heading_deg;  // its orientation there; absent: free
  double release = 0.0;               // seconds: when it may start moving
  std::vector<TransportTask> tasks;   // carried out in this order
  // Station to return to after the last task (Fig. 3, sub-route 3); absent:
  // stay at the last dropoff.
  std::optional<std::string> depot_station;
};

// A fault to inject into a running warehouse (forklane-warehouse;
// docs/faults.md) when its clock reads `at_s`. The fault itself is the JSON
// object of POST /v1/faults, kept as text: the gateway's API defines it.
struct ScheduledFault {
  double at_s = 0.0;       // warehouse seconds from the start of the run, >= 0
  std::string fault_json;  // e.g. {"kind":"FAULT_KIND_BLOCK_ARC","arc":{...}}
};

struct TaskFile {
  std::vector<ForkliftTasks> forklifts;
  std::vector<ScheduledFault> faults;  // optional section, in file order
};

// Parses and validates `json_text` against `map`. `source_name` (a file name)
// prefixes every error message. Errors are kInvalidArgument, naming the item:
// malformed JSON (with line and column), missing or ill-typed fields, unknown
// fields, unknown nodes or stations, a station of the wrong kind, duplicate
// ids, two forklifts on one start node, a negative release time, a fault
// without a finite at_s >= 0 or without a "fault" object.
absl::StatusOr<TaskFile> ParseTaskFile(absl::string_view json_text, absl::string_view source_name,
                                       const map::WarehouseMap& map);

// Reads `path` and parses it as above; kNotFound when it cannot be read.
absl::StatusOr<TaskFile> LoadTaskFile(const std::string& path, const map::WarehouseMap& map);

}  // namespace forklane::plan

#endif  // FORKLANE_CORE_PLAN_TASK_FILE_H_
