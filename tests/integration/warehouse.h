// A whole warehouse of real service binaries on loopback, for the integration
// tests: routing, task allocation (dispatching), the fleet monitor, the
// gateway and one forklift simulator per forklift of a scenario, all on one
// warehouse clock, on ports chosen free at run time. Every process is
// stopped (SIGTERM, then reaped) when the Warehouse is destroyed, also when a
// test fails; their logs are kept under the build tree and printed on demand.
#ifndef FORKLANE_TESTS_INTEGRATION_WAREHOUSE_H_
#define FORKLANE_TESTS_INTEGRATION_WAREHOUSE_H_

#include <chrono>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/map/warehouse_map.h"
#include "core/plan/task_file.h"
#include "tests/testing/process.h"

namespace forklane::testing {

struct WarehouseOptions {
  std::string map_path;       // the warehouse map
  std::string scenario_path;  // a task file: its forklifts (and their tasks as orders)
  double time_scale = 20.0;
  std::string log_dir;  // created if missing
  // Physical forklifts (forklane-forklift --motion physical), each writing
  // its true trace to <log_dir>/trace-<id>.csv; ideal ones otherwise.
  bool physical = false;
  double margin_s = 1.0;  // routing's --margin
  // The fleet monitor's --silence_timeout, warehouse seconds. At a high time
  // scale a loaded machine may starve a forklift process for a moment: 10 s
  // at 40x is a quarter of a wall second.
  double silence_timeout_s = 10.0;
};

class Warehouse {
 public:
  explicit Warehouse(WarehouseOptions options);
  ~Warehouse();

  // Starts every service and then every forklift, and waits until each
  // service is SERVING. False (with `error` set) when one does not come up.
  bool Start(std::string* error);

  // Endpoints, host:port on 127.0.0.1.
  std::string routing() const { return Address(ports_.at("routing")); }
  std::string allocation() const { return Address(ports_.at("allocation")); }
  std::string fleet() const { return Address(ports_.at("fleet")); }
  std::string gateway_grpc() const { return Address(ports_.at("gateway")); }
  int gateway_http_port() const { return ports_.at("gateway_http"); }
  // The /metrics port of "routing", "allocation", "fleet", "gateway" or
  // "forklift-<id>".
  int metrics_port(const std::string& service) const { return ports_.at(service + "_metrics"); }

  const map::WarehouseMap& map() const { return *map_; }
  const plan::TaskFile& scenario() const { return *scenario_; }
  // Warehouse seconds now.
  double Now() const;

  // The true-pose traces of the physical forklifts, in scenario order.
  std::vector<std::string> TracePaths() const;
  const WarehouseOptions& options() const { return options_; }

  // SIGKILLs one forklift simulator (it vanishes without a word).
  void KillForklift(const std::string& id);
  // Names of processes that exited on their own (not killed by the test),
  // and the tails of all logs.
  std::vector<std::string> Exited();
  std::string LogTails() const;
  // The whole log so far of process `name` ("fleet", "forklift-F1", ...).
  std::string Log(const std::string& name) const;

 private:
  static std::string Address(int port) { return "127.0.0.1:" + std::to_string(port); }
  void Spawn(const std::string& name, std::vector<std::string> args);
  std::string TracePath(const std::string& id) const;

  WarehouseOptions options_;
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<plan::TaskFile> scenario_;
  double epoch_ = 0.0;  // Unix seconds
  std::map<std::string, int> ports_;
  std::map<std::string, std::unique_ptr<ChildProcess>> processes_;  // by name
  std::set<std::string> killed_;  // by the test
};

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_INTEGRATION_WAREHOUSE_H_
