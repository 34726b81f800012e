#include "tests/integration/warehouse.h"

#include <signal.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/map/map_json.h"
#include "tests/testing/free_port.h"
#include "tests/testing/wait_serving.h"

namespace forklane::testing {
namespace {

std::string Binary(const std::string& name) { return absl::StrCat(FL_BINARY_DIR, "/bin/", name); }

double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

Warehouse::Warehouse(WarehouseOptions options) : options_(std::move(options)) {}

Warehouse::~Warehouse() {
  // Forklifts first, so that the monitor does not see them fall silent.
  for (auto& [name, process] : processes_) {
    if (name.rfind("forklift-", 0) == 0) process->Stop(SIGTERM);
  }
  processes_.clear();
}

double Warehouse::Now() const { return (UnixNow() - epoch_) * options_.time_scale; }

void Warehouse::Spawn(const std::string& name, std::vector<std::string> args) {
  processes_[name] = std::make_unique<ChildProcess>(std::move(args), absl::StrCat(options_.log_dir, "/", name, ".log"));
}

bool Warehouse::Start(std::string* error) {
  mkdir(options_.log_dir.c_str(), 0755);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::remove(absl::StrCat(options_.log_dir, "/orders.db", suffix).c_str());  // every run starts empty
  }
  absl::StatusOr<map::WarehouseMap> m = map::LoadMapFile(options_.map_path);
  if (!m.ok()) {
    *error = std::string(m.status().message());
    return false;
  }
  map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
  absl::StatusOr<plan::TaskFile> s = plan::LoadTaskFile(options_.scenario_path, *map_);
  if (!s.ok()) {
    *error = std::string(s.status().message());
    return false;
  }
  scenario_ = std::make_unique<plan::TaskFile>(std::move(*s));
  for (const char* name : {"routing", "allocation", "fleet", "gateway", "gateway_http", "routing_metrics",
                           "allocation_metrics", "fleet_metrics", "gateway_metrics"}) {
    ports_[name] = FreePort();
  }
  epoch_ = UnixNow();
  const std::vector<std::string> clock = {"--time_scale", absl::StrCat(options_.time_scale), "--clock_epoch",
                                          absl::StrFormat("%.6f", epoch_)};
  auto with = [&](std::vector<std::string> args, const std::vector<std::string>& more) {
    args.insert(args.end(), more.begin(), more.end());
    return args;
  };
  const std::string metrics = "--metrics_listen";
  Spawn("routing", {Binary("forklane-routing"), "--listen", routing(), metrics,
                    Address(ports_["routing_metrics"]), "--map", options_.map_path, "--drain_seconds", "0.5",
                    "--margin", absl::StrCat(options_.margin_s)});
  Spawn("allocation", with({Binary("forklane-allocation"), "--listen", allocation(), metrics,
                            Address(ports_["allocation_metrics"]), "--map", options_.map_path, "--db",
                            absl::StrCat(options_.log_dir, "/orders.db"), "--routing", routing(), "--fleet",
                            fleet(), "--drain_seconds", "0.5"},
                           clock));
  Spawn("fleet", with({Binary("forklane-fleet-monitor"), "--listen", fleet(), metrics,
                       Address(ports_["fleet_metrics"]), "--map", options_.map_path, "--routing", routing(),
                       "--allocation", allocation(), "--drain_seconds", "0.5", "--silence_timeout",
                       absl::StrCat(options_.silence_timeout_s), "--trajectory_retention_s", "0"},
                      clock));
  Spawn("gateway", with({Binary("forklane-gateway"), "--listen", gateway_grpc(), "--http_listen",
                         Address(gateway_http_port()), metrics, Address(ports_["gateway_metrics"]),
                         "--allocation", allocation(), "--fleet", fleet(), "--routing", routing(),
                         "--drain_seconds", "0.5"},
                        clock));
  for (const auto& [name, address] : std::map<std::string, std::string>{
           {"routing", routing()}, {"allocation", allocation()}, {"fleet", fleet()}, {"gateway", gateway_grpc()}}) {
    if (!WaitServing(address, std::chrono::seconds(60))) {  // a loaded machine starts slowly
      *error = absl::StrCat(name, " is not SERVING on ", address, "\n", LogTails());
      return false;
    }
  }
  for (const plan::ForkliftTasks& f : scenario_->forklifts) {
    ports_["forklift-" + f.id + "_metrics"] = FreePort();
    Spawn("forklift-" + f.id,
          with({Binary("forklane-forklift"), "--id", f.id, "--node", f.start_node, "--heading",
                absl::StrCat(f.heading_deg.value_or(0.0)), "--map", options_.map_path, "--fleet", fleet(),
                "--report_hz", "20", "--log_level", "warn", "--metrics_listen",
                Address(ports_["forklift-" + f.id + "_metrics"])},
               with(clock, options_.physical ? std::vector<std::string>{"--motion", "physical", "--trace_file",
                                                                        TracePath(f.id)}
                                             : std::vector<std::string>{"--motion", "ideal"})));
  }
  return true;
}

std::string Warehouse::TracePath(const std::string& id) const {
  return absl::StrCat(options_.log_dir, "/trace-", id, ".csv");
}

std::vector<std::string> Warehouse::TracePaths() const {
  std::vector<std::string> paths;
  if (!options_.physical || scenario_ == nullptr) return paths;
  for (const plan::ForkliftTasks& f : scenario_->forklifts) paths.push_back(TracePath(f.id));
  return paths;
}

void Warehouse::KillForklift(const std::string& id) {
  const auto it = processes_.find("forklift-" + id);
  if (it != processes_.end()) it->second->Stop(SIGKILL);
  killed_.insert("forklift-" + id);
}

std::vector<std::string> Warehouse::Exited() {
  std::vector<std::string> names;
  for (auto& [name, process] : processes_) {
    if (!killed_.contains(name) && process->Exited()) names.push_back(name);
  }
  return names;
}

std::string Warehouse::Log(const std::string& name) const {
  std::ifstream in(absl::StrCat(options_.log_dir, "/", name, ".log"));
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string Warehouse::LogTails() const {
  std::string out;
  for (const auto& [name, process] : processes_) {
    std::ifstream in(absl::StrCat(options_.log_dir, "/", name, ".log"));
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    absl::StrAppend(&out, "--- ", name, " (last lines)\n");
    for (size_t i = lines.size() > 15 ? lines.size() - 15 : 0; i < lines.size(); ++i) {
      absl::StrAppend(&out, lines[i], "\n");
    }
  }
  return out;
}

}  // namespace forklane::testing
