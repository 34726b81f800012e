// The task file format (docs/task-format.md): which forklifts there are, where
// they stand, and the transport tasks each carries out, in order. A task is
// the paper's pair of sub-routes (Vivaldini et al. 2010, section II.B, Fig. 3):
// to the loading station, then to the unloading station; the optional depot is
// the closing sub-route 3.
#include "core/plan/task_file.h"

#include <cstddef>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"

namespace forklane::plan {
namespace {

// "a " or "an ", whichever goes before the kind's name.
absl::string_view Article(map::StationKind kind) {
  return kind == map::StationKind::kUnloading ? "an " : "a ";
}

// Checks that `key` of `reader` names a station of `map` whose kind is one of
// `allowed`; `role` ("a pickup") words the error.
absl::StatusOr<std::string> ReadStation(const json::ObjectReader& reader, absl::string_view key,
                                        const map::WarehouseMap& map,
                                        std::initializer_list<map::StationKind> allowed,
                                        absl::string_view role) {
  FL_ASSIGN_OR_RETURN(std::string id, reader.String(key));
  const map::Station* station = map.FindStation(id);
  if (station == nullptr) {
    return reader.Error(
        key, absl::StrCat("station '", id, "' is not a station of map '", map.name(), "'"));
  }
  bool ok = false;
  std::string wanted;  // "a loading", "a depot or charger"
  for (map::StationKind kind : allowed) {
    ok = ok || station->kind == kind;
    absl::StrAppend(&wanted, wanted.empty() ? Article(kind) : " or ", map::StationKindName(kind));
  }
  if (!ok) {
    return reader.Error(key, absl::StrCat("station '", id, "' is ", Article(station->kind),
                                          map::StationKindName(station->kind), " station, ", role,
                                          " must be ", wanted, " station"));
  }
  return id;
}

// Where an id was first seen, for "duplicate ... (also forklifts[0])".
using SeenAt = absl::flat_hash_map<std::string, std::string>;

absl::StatusOr<TransportTask> ReadTask(const nlohmann::json& value, const std::string& source,
                                       const std::string& path, const map::WarehouseMap& map,
                                       SeenAt& task_ids) {
  FL_ASSIGN_OR_RETURN(json::ObjectReader reader, json::ObjectReader::Make(value, source, path));
  FL_RETURN_IF_ERROR(reader.CheckKeys({"id", "pickup", "dropoff"}));
  TransportTask task;
  FL_ASSIGN_OR_RETURN(task.id, reader.String("id"));
  if (const auto [it, inserted] = task_ids.emplace(task.id, path); !inserted) {
    return reader.Error("id", absl::StrCat("duplicate task id '", task.id, "' (also ",
                                           it->second, ")"));
  }
  FL_ASSIGN_OR_RETURN(task.pickup_station,
                      ReadStation(reader, "pickup", map, {map::StationKind::kLoading}, "a pickup"));
  FL_ASSIGN_OR_RETURN(
      task.dropoff_station,
      ReadStation(reader, "dropoff", map, {map::StationKind::kUnloading}, "a dropoff"));
  return task;
}

absl::StatusOr<ForkliftTasks> ReadForklift(const nlohmann::json& value, const std::string& source,
                                           const std::string& path, const map::WarehouseMap& map,
                                           SeenAt& forklift_ids, SeenAt& start_nodes,
                                           SeenAt& task_ids) {
  FL_ASSIGN_OR_RETURN(json::ObjectReader reader, json::ObjectReader::Make(value, source, path));
  FL_RETURN_IF_ERROR(
      reader.CheckKeys({"id", "start", "heading_deg", "release", "depot", "tasks"}));
  ForkliftTasks forklift;
  FL_ASSIGN_OR_RETURN(forklift.id, reader.String("id"));
  if (const auto [it, inserted] = forklift_ids.emplace(forklift.id, path); !inserted) {
    return reader.Error("id", absl::StrCat("duplicate forklift id '", forklift.id, "' (also ",
                                           it->second, ")"));
  }

  FL_ASSIGN_OR_RETURN(forklift.start_node, reader.String("start"));
  if (!map.FindNode(forklift.start_node).has_value()) {
    return reader.Error("start", absl::StrCat("node '", forklift.start_node,
                                              "' is not a node of map '", map.name(), "'"));
  }
  const std::string who = absl::StrCat(path, " '", forklift.id, "'");
  if (const auto [it, inserted] = start_nodes.emplace(forklift.start_node, who); !inserted) {
    return reader.Error("start",
                        absl::StrCat("node '", forklift.start_node, "' is already the start of ",
                                     it->second, "; no two forklifts may start on the same node"));
  }

  FL_ASSIGN_OR_RETURN(forklift.heading_deg, reader.OptionalNumber("heading_deg"));
  FL_ASSIGN_OR_RETURN(const std::optional<double> release, reader.OptionalNumber("release"));
  forklift.release = release.value_or(0.0);
  if (forklift.release < 0.0) {
    return reader.Error("release",
                        absl::StrCat("must be >= 0 seconds, got ", forklift.release));
  }

  if (reader.Has("depot")) {
    FL_ASSIGN_OR_RETURN(forklift.depot_station,
                        ReadStation(reader, "depot", map,
                                    {map::StationKind::kDepot, map::StationKind::kCharger},
                                    "a depot"));
  }

  FL_ASSIGN_OR_RETURN(const nlohmann::json* tasks, reader.OptionalArray("tasks"));
  if (tasks != nullptr) {
    forklift.tasks.reserve(tasks->size());
    for (size_t j = 0; j < tasks->size(); ++j) {
      FL_ASSIGN_OR_RETURN(TransportTask task, ReadTask((*tasks)[j], source,
                                                       absl::StrCat(path, ".tasks[", j, "]"), map,
                                                       task_ids));
      forklift.tasks.push_back(std::move(task));
    }
  }
  return forklift;
}

}  // namespace

absl::StatusOr<TaskFile> ParseTaskFile(absl::string_view json_text, absl::string_view source_name,
                                       const map::WarehouseMap& map) {
  FL_ASSIGN_OR_RETURN(const nlohmann::json document, json::Parse(json_text, source_name));
  const std::string source(source_name);
  FL_ASSIGN_OR_RETURN(json::ObjectReader top, json::ObjectReader::Make(document, source, ""));
  FL_RETURN_IF_ERROR(top.CheckKeys({"forklifts", "faults"}));
  FL_ASSIGN_OR_RETURN(const nlohmann::json* forklifts, top.Array("forklifts"));

  TaskFile file;
  file.forklifts.reserve(forklifts->size());
  SeenAt forklift_ids;
  SeenAt start_nodes;
  SeenAt task_ids;
  for (size_t i = 0; i < forklifts->size(); ++i) {
    FL_ASSIGN_OR_RETURN(ForkliftTasks forklift,
                        ReadForklift((*forklifts)[i], source, absl::StrCat("forklifts[", i, "]"),
                                     map, forklift_ids, start_nodes, task_ids));
    file.forklifts.push_back(std::move(forklift));
  }
  FL_ASSIGN_OR_RETURN(const nlohmann::json* faults, top.OptionalArray("faults"));
  for (size_t i = 0; faults != nullptr && i < faults->size(); ++i) {
    FL_ASSIGN_OR_RETURN(json::ObjectReader reader,
                        json::ObjectReader::Make((*faults)[i], source, absl::StrCat("faults[", i, "]")));
    FL_RETURN_IF_ERROR(reader.CheckKeys({"at_s", "fault"}));
    ScheduledFault fault;
    FL_ASSIGN_OR_RETURN(fault.at_s, reader.Number("at_s"));
    if (fault.at_s < 0.0) return reader.Error("at_s", "must be >= 0");
    const auto body = (*faults)[i].find("fault");
    if (body == (*faults)[i].end() || !body->is_object()) return reader.Error("fault", "must be an object");
    // The replacing error handler makes dump() unable to throw.
    fault.fault_json = body->dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    file.faults.push_back(std::move(fault));
  }
  return file;
}

absl::StatusOr<TaskFile> LoadTaskFile(const std::string& path, const map::WarehouseMap& map) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(path));
  return ParseTaskFile(text, path, map);
}

}  // namespace forklane::plan
