// Task file -> forklifts and orders (see scenario.h).
#include "tools/warehouse/scenario.h"

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"
#include "google/protobuf/util/json_util.h"

namespace forklane::warehouse {

std::string FileStem(absl::string_view path) {
  const size_t slash = path.find_last_of('/');
  absl::string_view name = slash == absl::string_view::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  if (dot != absl::string_view::npos && dot > 0) name = name.substr(0, dot);
  return std::string(name);
}

Scenario ScenarioFromTaskFile(const plan::TaskFile& file, absl::string_view path) {
  const std::string stem = FileStem(path);
  Scenario scenario;
  for (const plan::ForkliftTasks& forklift : file.forklifts) {
    scenario.forklifts.push_back({forklift.id, forklift.start_node, forklift.heading_deg});
    for (const plan::TransportTask& task : forklift.tasks) {
      scenario.orders.push_back(
          {absl::StrCat(stem, "-", task.id), task.pickup_station, task.dropoff_station});
    }
  }
  scenario.faults = file.faults;
  return scenario;
}

absl::StatusOr<Scenario> LoadScenario(const std::string& path, const map::WarehouseMap& map) {
  FL_ASSIGN_OR_RETURN(plan::TaskFile file, plan::LoadTaskFile(path, map));
  for (size_t i = 0; i < file.faults.size(); ++i) {
    fleet::v1::Fault fault;
    const auto parsed = google::protobuf::util::JsonStringToMessage(file.faults[i].fault_json, &fault);
    if (!parsed.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": faults[", i, "].fault: ", std::string(parsed.message())));
    }
    if (fault.kind() == fleet::v1::FAULT_KIND_UNSPECIFIED) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": faults[", i, "].fault: kind is required"));
    }
  }
  return ScenarioFromTaskFile(file, path);
}

}  // namespace forklane::warehouse
