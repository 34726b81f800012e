// forklane-warehouse: the whole warehouse on one machine. Reads a map and a
// scenario (a task file), starts the services (routing, task allocation,
// fleet monitor, gateway) and one simulated forklift per forklift of the
// scenario on loopback ports, all on one warehouse clock; submits every task
// as an order through the gateway's REST API; shows the progress live;
// verifies the executed trajectories with the independent conflict checker;
// prints a summary and writes the executed plan (JSON and SVG). Then, unless
// --exit_when_done, keeps the warehouse running for orders by hand until
// SIGINT/SIGTERM. See docs/warehouse-run.md.
//
// Exit status: 0 every order done and no conflict; 1 bad usage or a failed
// start; 2 orders not all done (or the timeout); 3 the executed trajectories
// conflict (or could not be checked).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/check/conflict_checker.h"
#include "core/common/cli.h"
#include "core/map/map_json.h"
#include "core/map/motion_model.h"
#include "core/plan/plan_json.h"
#include "core/plan/plan_svg.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "services/common/client.h"
#include "tools/warehouse/executed_plan.h"
#include "tools/warehouse/gateway_client.h"
#include "tools/warehouse/metrics_text.h"
#include "tools/warehouse/order_submitter.h"
#include "tools/warehouse/ports.h"
#include "tools/warehouse/process_supervisor.h"
#include "tools/warehouse/run_report.h"
#include "tools/warehouse/scenario.h"
#include "tools/warehouse/startup_wait.h"

ABSL_FLAG(std::string, map, "", "Warehouse map (docs/map-format.md)");
ABSL_FLAG(std::string, scenario, "",
          "Scenario: a task file (docs/task-format.md); its forklifts are simulated and each of "
          "its tasks becomes one order (the file's assignment is ignored)");
ABSL_FLAG(double, time_scale, 20.0, "Warehouse seconds per wall-clock second, for every process");
ABSL_FLAG(int, http_port, 8080, "The gateway's REST port on 127.0.0.1");
ABSL_FLAG(int, grpc_port, 50051, "The gateway's gRPC port on 127.0.0.1");
ABSL_FLAG(std::string, bin_dir, "",
          "Directory of the service binaries (default: the directory of this executable)");
ABSL_FLAG(std::string, out_dir, "build/run",
          "Logs (logs/<name>.log), the order database and the executed plan go here");
ABSL_FLAG(bool, exit_when_done, false,
          "Stop everything and exit after the summary, instead of running on until SIGINT/SIGTERM");
ABSL_FLAG(double, timeout, 600.0, "Wall seconds the orders may take, from the first submission");
ABSL_FLAG(double, startup_timeout, 30.0,
          "Wall seconds each service may take to start serving; the forklifts may take as long as they keep "
          "connecting, until this long passes without one more connecting");
ABSL_FLAG(int, submit_connections, 4,
          "Connections that post the scenario's orders at once (1..16; 1 posts them one at a time, in file order)");
ABSL_FLAG(std::string, log_level, "info", "Log level of every process (trace ... off)");
ABSL_FLAG(double, margin, 5.0,
          "Routing's safety margin after each node and arc hold, s: 5 s keeps the 2.0 x 1.2 m bodies of two "
          "forklifts crossing at a node apart (docs/vehicle.md, \"Known limits\")");
ABSL_FLAG(std::string, motion, "physical",
          "The forklifts' motion: physical (the on-board stack, docs/vehicle.md; their true traces give the "
          "closest distance between two bodies) or ideal (exactly on plan)");
ABSL_FLAG(bool, external_forklifts, false,
          "Start the services only: no forklift processes and no orders of the launcher's own (a load "
          "generator such as forklane-load plays the scenario's forklifts and submits orders). Writes "
          "<out_dir>/warehouse.json (clock and addresses) once every service serves, then runs until "
          "SIGINT/SIGTERM (docs/load-test.md)");

namespace {

// The motion model the executed run is checked with: the services' defaults
// (1 m/s, 5 deg/s, 20 s load and unload) and forklane-routing's default
// safety margin of 1 s, which every plan keeps.
// Routing's motion model (the services' defaults, and --margin), held
// to what the forklifts' motion allows (executed_plan.h).
forklane::map::MotionModel CheckMotion(bool physical) {
  forklane::map::MotionModel motion;
  motion.safety_margin_seconds = absl::GetFlag(FLAGS_margin);
  return forklane::warehouse::ExecutedCheckMotion(motion, physical);
}

bool Physical() { return absl::GetFlag(FLAGS_motion) == "physical"; }

namespace wh = forklane::warehouse;
namespace svc = forklane::services;
namespace fleet_v1 = forklane::fleet::v1;

constexpr char kProgram[] = "forklane-warehouse";
constexpr char kHost[] = "127.0.0.1";
constexpr absl::Duration kPollPeriod = absl::Milliseconds(500);
constexpr absl::Duration kPlainProgressPeriod = absl::Seconds(5);
constexpr absl::Duration kSubmitRetryFor = absl::Seconds(30);
constexpr int kLogTailLines = 15;
constexpr int kMaxListedProblems = 20;

std::string Address(int port) { return absl::StrCat(kHost, ":", port); }

// One service process of the run.
struct Service {
  std::string name;    // "routing": its log is logs/routing.log
  std::string binary;  // "forklane-routing"
  int grpc_port = 0;
  int metrics_port = 0;
  std::vector<std::string> args = {};  // besides the common ones
};

struct Services {
  Service routing{.name = "routing", .binary = "forklane-routing"};
  Service allocation{.name = "allocation", .binary = "forklane-allocation"};
  Service fleet{.name = "fleet-monitor", .binary = "forklane-fleet-monitor"};
  Service gateway{.name = "gateway", .binary = "forklane-gateway"};
  std::vector<Service*> all() { return {&routing, &allocation, &fleet, &gateway}; }
};
constexpr char kForkliftBinary[] = "forklane-forklift";

void Say(const std::string& line) { std::cout << line << std::endl; }
void Complain(const std::string& line) { std::cerr << kProgram << ": " << line << std::endl; }
// Complain, then exit status 1 (bad usage or a failed start).
int SetupError(const std::string& line) {
  Complain(line);
  return 1;
}

// "<name> exited with status 1; the end of <log>:" and the log's last lines.
void ReportExit(const wh::ChildExit& exit, absl::string_view when) {
  std::string text = absl::StrCat(exit.name, " ", exit.how, when);
  const std::string tail = wh::LogTail(exit.log_path, kLogTailLines);
  if (tail.empty()) {
    absl::StrAppend(&text, " (", exit.log_path, " is empty)");
  } else {
    absl::StrAppend(&text, "; the end of ", exit.log_path, ":\n  ", absl::StrReplaceAll(tail, {{"\n", "\n  "}}));
  }
  Complain(text);
}

std::string SelfDirectory() {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? "." : self.parent_path().string();
}

absl::Status WriteFile(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
  out.close();
  if (!out) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot write file"));
  return absl::OkStatus();
}

// Channels to the local services reconnect quickly while they start (gRPC's
// default backoff after a refused connection is a second or more).
std::shared_ptr<grpc::Channel> LocalChannel(int port) {
  return svc::MakeChannel(Address(port), svc::LocalStartupChannelOptions());
}

class Launcher {
 public:
  int Run();

 private:
  // Each step returns an exit status to stop with, or nothing to go on.
  std::optional<int> Setup();
  std::optional<int> StartServices();
  std::optional<int> StartForklifts();
  std::optional<int> SubmitOrders();
  std::optional<int> FollowProgress();
  // POSTs the scenario's faults whose time has come (each once).
  void InjectDueFaults();
  // Waits until every forklift is parked (idle or out of service): only then
  // is an open last visit of the trajectories a forklift standing there,
  // not one whose departure is not reported yet.
  std::optional<int> WaitForParkedFleet();
  int Summarize();
  int HoldUntilStopped();
  // --external_forklifts: <out_dir>/warehouse.json, what a load generator
  // needs to join this warehouse (its clock, the services' addresses).
  std::optional<int> WriteWarehouseFile();

  // Waits up to `timeout` for a signal; on a stop request or the death of a
  // service, says so, stops everything and returns `status`. A forklift's
  // death is only reported (the fleet monitor takes it out of service).
  std::optional<int> Pause(absl::Duration timeout, int status, absl::string_view when);
  double WarehouseNow() const;
  std::optional<double> ScrapeMetric(const Service& service, absl::string_view name) const;
  std::vector<std::string> CommonArgs() const;
  std::string LogPath(absl::string_view name) const;
  // The true-pose trace of a physical forklift (sim/vehicle/trace.h).
  std::string TracePath(absl::string_view id) const;

  // Flags and inputs.
  std::string map_path_;
  std::string scenario_path_;
  std::string bin_dir_;
  std::filesystem::path out_dir_;
  double time_scale_ = 1.0;
  double epoch_ = 0.0;
  int http_port_ = 0;
  std::vector<int> forklift_metrics_ports_;  // one per forklift, in scenario order
  int grpc_port_ = 0;
  bool tty_ = false;
  std::optional<forklane::map::WarehouseMap> map_;
  wh::Scenario scenario_;

  Services services_;
  wh::ProcessSupervisor children_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> fleet_stub_;
  std::unique_ptr<wh::GatewayClient> gateway_;

  // The run.
  absl::Time give_up_;  // the --timeout, from the first submission
  std::vector<std::string> trace_paths_;  // of the physical forklifts
  std::vector<bool> injected_;            // per scenario fault
  int submitted_ = 0;
  bool timed_out_ = false;
  std::vector<forklane::gateway::v1::Order> orders_;  // as last polled
};

std::string Launcher::LogPath(absl::string_view name) const {
  return (out_dir_ / "logs" / absl::StrCat(name, ".log")).string();
}

std::string Launcher::TracePath(absl::string_view id) const {
  return (out_dir_ / "traces" / absl::StrCat(id, ".csv")).string();
}

double Launcher::WarehouseNow() const {
  return (absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch()) - epoch_) * time_scale_;
}

std::vector<std::string> Launcher::CommonArgs() const {
  return {"--time_scale", absl::StrCat(time_scale_), "--clock_epoch", absl::StrFormat("%.3f", epoch_),
          "--log_level", absl::GetFlag(FLAGS_log_level)};
}

std::optional<double> Launcher::ScrapeMetric(const Service& service, absl::string_view name) const {
  const absl::StatusOr<std::string> text = wh::HttpGetText(kHost, service.metrics_port, "/metrics");
  if (!text.ok()) return std::nullopt;
  return wh::SumMetric(*text, name);
}

std::optional<int> Launcher::Pause(absl::Duration timeout, int status, absl::string_view when) {
  const int signal = wh::WaitForSignal(timeout);
  if (signal == SIGINT || signal == SIGTERM) {
    if (tty_) std::cout << "\n";
    Complain(absl::StrCat("stopping on signal ", signal, " (", strsignal(signal), ")", when));
    children_.StopAll();
    return status;
  }
  bool service_died = false;
  for (const wh::ChildExit& exit : children_.ReapExited()) {
    if (tty_) std::cout << "\n";
    const bool forklift = absl::StartsWith(exit.name, "forklift-");
    ReportExit(exit, forklift ? absl::StrCat(when, " (the fleet monitor will take it out of service)")
                              : std::string(when));
    service_died = service_died || !forklift;
  }
  if (service_died) {
    children_.StopAll();
    return status;
  }
  return std::nullopt;
}

std::optional<int> Launcher::Setup() {
  map_path_ = absl::GetFlag(FLAGS_map);
  scenario_path_ = absl::GetFlag(FLAGS_scenario);
  time_scale_ = absl::GetFlag(FLAGS_time_scale);
  http_port_ = absl::GetFlag(FLAGS_http_port);
  grpc_port_ = absl::GetFlag(FLAGS_grpc_port);
  if (map_path_.empty()) return SetupError("--map is required (see --help)");
  if (scenario_path_.empty()) return SetupError("--scenario is required (see --help)");
  if (!std::isfinite(time_scale_) || time_scale_ <= 0.0) {
    return SetupError(absl::StrCat("--time_scale must be a finite number > 0, got ", time_scale_));
  }
  if (!(absl::GetFlag(FLAGS_timeout) > 0.0) || !(absl::GetFlag(FLAGS_startup_timeout) > 0.0)) {
    return SetupError("--timeout and --startup_timeout must be > 0");
  }
  if (absl::GetFlag(FLAGS_submit_connections) < 1 || absl::GetFlag(FLAGS_submit_connections) > 16) {
    return SetupError(absl::StrCat("--submit_connections must be in 1..16, got ", absl::GetFlag(FLAGS_submit_connections)));
  }
  if (http_port_ == grpc_port_) {
    return SetupError(absl::StrCat("--http_port and --grpc_port are both ", http_port_));
  }
  if (!(absl::GetFlag(FLAGS_margin) >= 0.0) || !std::isfinite(absl::GetFlag(FLAGS_margin))) {
    return SetupError(absl::StrCat("--margin must be a finite number >= 0, got ", absl::GetFlag(FLAGS_margin)));
  }
  if (absl::GetFlag(FLAGS_motion) != "physical" && absl::GetFlag(FLAGS_motion) != "ideal") {
    return SetupError(absl::StrCat("--motion must be physical or ideal, got '", absl::GetFlag(FLAGS_motion), "'"));
  }

  absl::StatusOr<forklane::map::WarehouseMap> map = forklane::map::LoadMapFile(map_path_);
  if (!map.ok()) return SetupError(std::string(map.status().message()));
  map_.emplace(*std::move(map));
  absl::StatusOr<wh::Scenario> scenario = wh::LoadScenario(scenario_path_, *map_);
  if (!scenario.ok()) return SetupError(std::string(scenario.status().message()));
  scenario_ = *std::move(scenario);

  bin_dir_ = absl::GetFlag(FLAGS_bin_dir).empty() ? SelfDirectory() : absl::GetFlag(FLAGS_bin_dir);
  std::vector<std::string> binaries = {kForkliftBinary};
  for (Service* service : services_.all()) binaries.push_back(service->binary);
  for (const std::string& binary : binaries) {
    const std::string path = (std::filesystem::path(bin_dir_) / binary).string();
    if (access(path.c_str(), X_OK) != 0) {
      return SetupError(absl::StrCat(path, ": no such executable (build it, or give --bin_dir)"));
    }
  }

  // Each probed the way its server binds (ports.h).
  for (const auto& [port, flag, server] : {std::tuple{http_port_, "--http_port", wh::PortServer::kHttplib},
                                           std::tuple{grpc_port_, "--grpc_port", wh::PortServer::kGrpc}}) {
    if (absl::Status s = wh::CheckPortFree(port, flag, server); !s.ok()) return SetupError(std::string(s.message()));
  }
  // Routing, allocation and the fleet monitor: gRPC and metrics; the gateway: metrics.
  absl::StatusOr<std::vector<int>> ports = wh::PickFreePorts(7, {http_port_, grpc_port_});
  if (!ports.ok()) return SetupError(std::string(ports.status().message()));
  services_.routing.grpc_port = (*ports)[0];
  services_.routing.metrics_port = (*ports)[1];
  services_.allocation.grpc_port = (*ports)[2];
  services_.allocation.metrics_port = (*ports)[3];
  services_.fleet.grpc_port = (*ports)[4];
  services_.fleet.metrics_port = (*ports)[5];
  services_.gateway.grpc_port = grpc_port_;
  services_.gateway.metrics_port = (*ports)[6];

  out_dir_ = absl::GetFlag(FLAGS_out_dir);
  std::error_code error;
  std::filesystem::create_directories(out_dir_ / "traces", error);
  std::filesystem::create_directories(out_dir_ / "logs", error);
  if (error) {
    return SetupError(absl::StrCat((out_dir_ / "logs").string(), ": cannot create directory: ", error.message()));
  }
  // Each run starts with an empty order database.
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::filesystem::remove(out_dir_ / absl::StrCat("orders.db", suffix), error);
    if (error) {
      return SetupError(absl::StrCat((out_dir_ / "orders.db").string(), ": cannot delete: ", error.message()));
    }
  }
  std::filesystem::remove(out_dir_ / "warehouse.json", error);  // a waiting load generator reads only this run's
  // One warehouse clock for all: epoch now (whole milliseconds, never in the future).
  epoch_ = std::floor(absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch()) * 1000.0) / 1000.0;
  tty_ = isatty(STDOUT_FILENO) != 0;
  Say(absl::StrFormat(
      "%s: map %s (%d nodes), scenario %s: %d forklifts, %d orders; time scale %g; logs in %s",
      kProgram, map_->name(), map_->num_nodes(), scenario_path_, scenario_.forklifts.size(),
      scenario_.orders.size(), time_scale_, (out_dir_ / "logs").string()));
  return std::nullopt;
}

std::optional<int> Launcher::StartServices() {
  const std::string db = (out_dir_ / "orders.db").string();
  services_.routing.args = {"--map", map_path_, "--margin", absl::StrCat(absl::GetFlag(FLAGS_margin))};
  services_.allocation.args = {"--map", map_path_, "--db", db, "--routing", Address(services_.routing.grpc_port),
                               "--fleet", Address(services_.fleet.grpc_port)};
  services_.fleet.args = {"--map", map_path_, "--routing", Address(services_.routing.grpc_port),
                          "--allocation", Address(services_.allocation.grpc_port)};
  // The run is checked whole at its end (Summarize): the monitor keeps every
  // visit. A load generator's forklifts check their own trajectories, and the
  // monitor keeps its default window, as it would at a site.
  if (!absl::GetFlag(FLAGS_external_forklifts)) {
    services_.fleet.args.insert(services_.fleet.args.end(), {"--trajectory_retention_s", "0"});
  }
  services_.gateway.args = {"--http_listen", Address(http_port_),
                            "--allocation", Address(services_.allocation.grpc_port),
                            "--fleet", Address(services_.fleet.grpc_port),
                            "--routing", Address(services_.routing.grpc_port)};
  struct Pending {
    Service* service;
    svc::HealthClient health;
  };
  std::vector<Pending> pending;
  for (Service* service : services_.all()) {
    wh::ChildSpec spec{service->name, (std::filesystem::path(bin_dir_) / service->binary).string(),
                       {"--listen", Address(service->grpc_port), "--metrics_listen",
                        Address(service->metrics_port), "--drain_seconds", "1"},
                       LogPath(service->name)};
    spec.args.insert(spec.args.end(), service->args.begin(), service->args.end());
    std::vector<std::string> common = CommonArgs();
    // Routing keeps no clock: every request carries its warehouse time.
    if (service == &services_.routing) common.erase(common.begin(), common.begin() + 4);
    spec.args.insert(spec.args.end(), common.begin(), common.end());
    if (absl::Status s = children_.Start(spec); !s.ok()) {
      Complain(std::string(s.message()));
      children_.StopAll();
      return 1;
    }
    pending.push_back({service, svc::HealthClient(Address(service->grpc_port), svc::LocalStartupChannelOptions())});
  }
  const absl::Duration limit = absl::Seconds(absl::GetFlag(FLAGS_startup_timeout));
  const absl::Time deadline = absl::Now() + limit;
  while (!pending.empty()) {
    std::erase_if(pending, [this](Pending& p) {
      if (!p.health.Probe("", absl::Milliseconds(300)).ok()) return false;  // the whole server
      Service& s = *p.service;
      Say(absl::StrFormat("  %-13s serving on %s (metrics %s)%s", s.name, Address(s.grpc_port),
                          Address(s.metrics_port),
                          &s == &services_.gateway ? absl::StrCat(", REST on ", Address(http_port_)) : ""));
      return true;
    });
    if (pending.empty()) break;
    if (absl::Now() >= deadline) {
      for (const Pending& p : pending) {
        ReportExit({p.service->name, LogPath(p.service->name),
                    absl::StrCat("did not report SERVING within ", absl::FormatDuration(limit))},
                   "");
      }
      children_.StopAll();
      return 1;
    }
    if (std::optional<int> stop = Pause(absl::Milliseconds(100), 1, " before every service served")) return stop;
  }
  fleet_stub_ = fleet_v1::FleetMonitor::NewStub(LocalChannel(services_.fleet.grpc_port));
  gateway_ = std::make_unique<wh::GatewayClient>(kHost, http_port_);
  return std::nullopt;
}

std::optional<int> Launcher::StartForklifts() {
  // Reports often enough for the monitor's silence timeout at any time scale:
  // at least one every 2 warehouse seconds.
  const double report_hz = std::max(10.0, time_scale_ / 2.0);
  std::vector<int> taken = {http_port_, grpc_port_};
  for (Service* service : services_.all()) taken.insert(taken.end(), {service->grpc_port, service->metrics_port});
  absl::StatusOr<std::vector<int>> ports = wh::PickFreePorts(static_cast<int>(scenario_.forklifts.size()), taken);
  if (!ports.ok()) {
    Complain(std::string(ports.status().message()));
    children_.StopAll();
    return 1;
  }
  forklift_metrics_ports_ = *ports;
  for (size_t i = 0; i < scenario_.forklifts.size(); ++i) {
    const wh::ForkliftSpec& forklift = scenario_.forklifts[i];
    wh::ChildSpec spec{absl::StrCat("forklift-", forklift.id),
                       (std::filesystem::path(bin_dir_) / kForkliftBinary).string(),
                       {"--id", forklift.id, "--node", forklift.node, "--map", map_path_, "--fleet",
                        Address(services_.fleet.grpc_port), "--report_hz", absl::StrCat(report_hz),
                        "--metrics_listen", Address(forklift_metrics_ports_[i]), "--motion",
                        absl::GetFlag(FLAGS_motion)},
                       LogPath(absl::StrCat("forklift-", forklift.id))};
    if (Physical()) {
      const std::string trace = TracePath(forklift.id);
      spec.args.insert(spec.args.end(), {"--trace_file", trace});
      trace_paths_.push_back(trace);
    }
    if (forklift.heading_deg) {
      spec.args.insert(spec.args.end(), {"--heading", absl::StrCat(*forklift.heading_deg)});
    }
    const std::vector<std::string> common = CommonArgs();
    spec.args.insert(spec.args.end(), common.begin(), common.end());
    if (absl::Status s = children_.Start(spec); !s.ok()) {
      Complain(std::string(s.message()));
      children_.StopAll();
      return 1;
    }
  }
  // A forklift is up when the fleet monitor lists it (it said Hello). The
  // wait runs while forklifts keep connecting: it fails only when
  // --startup_timeout passes without one more (startup_wait.h).
  const absl::Duration limit = absl::Seconds(absl::GetFlag(FLAGS_startup_timeout));
  wh::FleetConnectWait wait(static_cast<int>(scenario_.forklifts.size()), limit, absl::Now());
  std::vector<std::string> missing;
  while (true) {
    const std::unique_ptr<grpc::ClientContext> context = svc::DeadlineContext(absl::Seconds(5));
    fleet_v1::ListForkliftsResponse listed;
    const bool ok = fleet_stub_->ListForklifts(context.get(), fleet_v1::ListForkliftsRequest(), &listed).ok();
    absl::flat_hash_set<std::string> listed_ids;
    if (ok) {
      for (const fleet_v1::ForkliftStatus& status : listed.forklifts()) listed_ids.insert(status.forklift_id());
    }
    missing.clear();
    for (const wh::ForkliftSpec& forklift : scenario_.forklifts) {
      if (!listed_ids.contains(forklift.id)) missing.push_back(forklift.id);
    }
    wait.Observe(static_cast<int>(scenario_.forklifts.size() - missing.size()), absl::Now());
    if (missing.empty()) break;
    if (wait.Expired(absl::Now())) {
      const size_t shown = std::min<size_t>(missing.size(), kMaxListedProblems);
      Complain(absl::StrCat(
          "forklifts ", absl::StrJoin(missing.begin(), missing.begin() + static_cast<std::ptrdiff_t>(shown), ", "),
          missing.size() > shown ? absl::StrCat(" and ", missing.size() - shown, " more") : "",
          " not connected to the fleet monitor: none more connected within ", absl::FormatDuration(limit), " (",
          wait.most(), " of ", scenario_.forklifts.size(), " did); see ", LogPath("forklift-<id>"), " and ",
          LogPath(services_.fleet.name)));
      children_.StopAll();
      return 1;
    }
    // Before the orders, a dead forklift is a failed start too.
    const int signal = wh::WaitForSignal(absl::Milliseconds(100));
    if (signal == SIGINT || signal == SIGTERM) {
      Complain(absl::StrCat("stopping on signal ", signal, " before every forklift connected"));
      children_.StopAll();
      return 1;
    }
    const std::vector<wh::ChildExit> exits = children_.ReapExited();
    for (const wh::ChildExit& exit : exits) ReportExit(exit, " before every forklift connected");
    if (!exits.empty()) {
      children_.StopAll();
      return 1;
    }
  }
  Say(absl::StrFormat("  %d forklifts connected to the fleet monitor", scenario_.forklifts.size()));
  return std::nullopt;
}

std::optional<int> Launcher::SubmitOrders() {
  give_up_ = absl::Now() + absl::Seconds(absl::GetFlag(FLAGS_timeout));
  // A few keep-alive connections at once, in a window over the file order
  // (order_submitter.h); each order retried while the gateway answers 503.
  wh::SubmitOptions options;
  options.connections = absl::GetFlag(FLAGS_submit_connections);
  options.retry_for = kSubmitRetryFor;
  const absl::Time start = absl::Now();
  wh::OrderSubmitter submitter(scenario_.orders, [this] { return wh::KeepAliveSubmitter(kHost, http_port_); },
                               options);
  while (!submitter.Wait(absl::ZeroDuration())) {
    if (std::optional<int> stop = Pause(absl::Milliseconds(20), 2, " while submitting orders")) {
      submitter.Cancel();
      return stop;
    }
  }
  const double seconds = absl::ToDoubleSeconds(absl::Now() - start);
  const std::vector<absl::Status> statuses = submitter.statuses();
  for (const absl::Status& status : statuses) {
    if (!status.ok()) Complain(absl::StrCat("order not submitted: ", status.message()));
  }
  submitted_ = submitter.submitted();
  Say(absl::StrFormat("  %d of %d orders submitted to the gateway (POST %s/v1/orders) in %.2f s: %.0f orders/s "
                      "over %d connections",
                      submitted_, scenario_.orders.size(), Address(http_port_), seconds,
                      seconds > 0.0 ? submitted_ / seconds : 0.0, options.connections));
  return std::nullopt;
}

void Launcher::InjectDueFaults() {
  injected_.resize(scenario_.faults.size(), false);
  for (size_t i = 0; i < scenario_.faults.size(); ++i) {
    if (injected_[i] || WarehouseNow() < scenario_.faults[i].at_s) continue;
    injected_[i] = true;
    absl::StatusOr<forklane::fleet::v1::Fault> fault = gateway_->InjectFault(scenario_.faults[i].fault_json);
    if (tty_) std::cout << "\r\033[K";
    if (fault.ok()) {
      Say(absl::StrCat("fault ", fault->id(), " injected at t=", absl::StrFormat("%.0f", fault->injected_s()),
                       "s: ", forklane::fleet::v1::FaultKind_Name(fault->kind()),
                       fault->forklift_id().empty() ? "" : absl::StrCat(" ", fault->forklift_id())));
    } else {
      Complain(absl::StrCat("faults[", i, "] not injected: ", fault.status().message()));
    }
  }
}

// Polls the counts of the orders (GET /v1/orders:count, O(1) at the
// gateway), not their list: the list is read, page by page, only when an
// event may need it (an order failed or was cancelled, the reassignment
// counter went up) and once at the end, for the summary.
std::optional<int> Launcher::FollowProgress() {
  absl::Time next_plain_line = absl::Now();
  wh::Observation last;
  std::optional<forklane::gateway::v1::OrderCounts> last_counts;
  std::string last_error;
  auto to_counts = [](const forklane::gateway::v1::OrderCounts& c) {
    wh::OrderCounts counts;
    counts.total = c.total();
    counts.queued = c.queued();
    counts.assigned = c.assigned();
    counts.in_progress = c.in_progress();
    counts.done = c.done();
    counts.failed = c.failed();
    counts.cancelled = c.cancelled();
    return counts;
  };
  while (submitted_ > 0) {
    InjectDueFaults();
    absl::StatusOr<forklane::gateway::v1::OrderCounts> counted = gateway_->CountOrders();
    absl::StatusOr<forklane::gateway::v1::Fleet> fleet = gateway_->GetFleet();
    absl::Status listed = absl::OkStatus();
    if (counted.ok() && fleet.ok()) {
      const wh::OrderCounts counts = to_counts(*counted);
      const double reassignments =
          ScrapeMetric(services_.allocation, "forklane_allocation_reassignments_total").value_or(last.reassignments);
      const bool final_now = counts.all_final() && counts.total >= submitted_;
      const bool need_list = final_now || reassignments > last.reassignments ||
                             (last_counts && (counted->failed() != last_counts->failed() ||
                                              counted->cancelled() != last_counts->cancelled()));
      if (need_list) {
        absl::StatusOr<std::vector<forklane::gateway::v1::Order>> orders = gateway_->ListOrders();
        if (orders.ok()) {
          orders_ = *std::move(orders);
        } else {
          listed = orders.status();
        }
      }
      if (listed.ok()) {
        const wh::Observation now = wh::Observe(
            orders_, *fleet,
            ScrapeMetric(services_.fleet, "forklane_fleet_reroutes_total").value_or(last.reroutes), reassignments);
        const std::vector<std::string> events = wh::EventsBetween(last, now);
        last = now;
        last_counts = *counted;
        const std::string line = wh::ProgressLine(WarehouseNow(), counts, *fleet);
        if (tty_) {
          for (const std::string& event : events) std::cout << "\r\033[K" << event << "\n";
          std::cout << "\r\033[K" << line << std::flush;
        } else {
          for (const std::string& event : events) Say(event);
          if (absl::Now() >= next_plain_line || counts.all_final()) {
            Say(line);
            next_plain_line = absl::Now() + kPlainProgressPeriod;
          }
        }
        last_error.clear();
        if (final_now) break;
      }
    }
    if (!counted.ok() || !fleet.ok() || !listed.ok()) {
      const std::string error(!counted.ok() ? counted.status().message()
                              : !fleet.ok() ? fleet.status().message()
                                            : listed.message());
      if (error != last_error) {
        if (tty_) std::cout << "\n";
        Complain(error);
      }
      last_error = error;
    }
    if (absl::Now() >= give_up_) {
      timed_out_ = true;
      if (tty_) std::cout << "\n";
      Complain(absl::StrCat("timeout: the orders are not all final after ",
                            absl::FormatDuration(absl::Seconds(absl::GetFlag(FLAGS_timeout)))));
      // The summary's counts and makespan come from the list.
      if (absl::StatusOr<std::vector<forklane::gateway::v1::Order>> orders = gateway_->ListOrders(); orders.ok()) {
        orders_ = *std::move(orders);
      }
      return std::nullopt;
    }
    if (std::optional<int> stop = Pause(kPollPeriod, 2, " before every order was final")) return stop;
  }
  if (tty_) std::cout << "\n";
  return std::nullopt;
}

std::optional<int> Launcher::WaitForParkedFleet() {
  const absl::Time give_up = std::min(give_up_, absl::Now() + absl::Seconds(60));
  while (absl::Now() < give_up) {
    absl::StatusOr<forklane::gateway::v1::Fleet> fleet = gateway_->GetFleet();
    if (fleet.ok()) {
      const bool parked = std::all_of(fleet->forklifts().begin(), fleet->forklifts().end(), [](const auto& f) {
        return f.state() == fleet_v1::FORKLIFT_STATE_IDLE || f.state() == fleet_v1::FORKLIFT_STATE_OUT_OF_SERVICE;
      });
      if (parked) return std::nullopt;
    }
    if (std::optional<int> stop = Pause(kPollPeriod, 2, " before every forklift was parked")) return stop;
  }
  Complain("the forklifts are not all parked yet: moving forklifts' last visits are checked as they stand");
  return std::nullopt;
}

int Launcher::Summarize() {
  wh::RunSummary summary;
  summary.forklifts = static_cast<int>(scenario_.forklifts.size());
  summary.orders = static_cast<int>(scenario_.orders.size());
  summary.submitted = submitted_;
  summary.counts = wh::CountOrders(orders_);
  summary.makespan_s = wh::OrdersMakespan(orders_);
  summary.timed_out = timed_out_;
  summary.reroutes = ScrapeMetric(services_.fleet, "forklane_fleet_reroutes_total");
  summary.reassignments = ScrapeMetric(services_.allocation, "forklane_allocation_reassignments_total");

  const std::unique_ptr<grpc::ClientContext> context = svc::DeadlineContext(absl::Seconds(10));
  fleet_v1::GetTrajectoriesResponse trajectories;
  const grpc::Status got =
      fleet_stub_->GetTrajectories(context.get(), fleet_v1::GetTrajectoriesRequest(), &trajectories);
  std::string files;
  if (!got.ok()) {
    Complain(absl::StrCat("cannot check the run: GetTrajectories of the fleet monitor failed: ",
                          got.error_message(), " (code ", got.error_code(), ")"));
  } else {
    std::map<std::string, std::optional<double>> headings;
    for (const wh::ForkliftSpec& forklift : scenario_.forklifts) headings[forklift.id] = forklift.heading_deg;
    const wh::ExecutedPlan executed = wh::PlanFromTrajectories(trajectories, *map_, headings);
    // The services' motion model (their defaults) and no safety margin: a
    // conflict here is two forklifts on one node or arc at the same time.
    const forklane::check::CheckReport report =
        wh::CheckExecutedPlan(*map_, CheckMotion(Physical()), executed);
    summary.conflicts = report.conflicts();
    summary.maneuvers = executed.plan.metrics.turns;
    int listed = 0;
    std::vector<forklane::plan::SvgMark> marks;
    for (const forklane::check::Problem& problem : report.problems) {
      const bool conflict = problem.kind == forklane::check::ProblemKind::kNodeOverlap ||
                            problem.kind == forklane::check::ProblemKind::kArcOverlap;
      if (!conflict) continue;
      marks.push_back({problem.x, problem.y, problem.message});
      if (++listed <= kMaxListedProblems) Say(absl::StrCat("conflict: ", problem.message));
    }
    if (listed > kMaxListedProblems) Say(absl::StrCat("... and ", listed - kMaxListedProblems, " more conflicts"));
    const size_t others = report.problems.size() - static_cast<size_t>(report.conflicts());
    if (others > 0) {
      // Not conflicts: the trajectories as reported disagree with the motion model.
      for (const forklane::check::Problem& problem : report.problems) {
        if (problem.kind != forklane::check::ProblemKind::kNodeOverlap &&
            problem.kind != forklane::check::ProblemKind::kArcOverlap) {
          Say(absl::StrCat("checker: ", others, " other problems in the executed trajectories, the first: ",
                           forklane::check::ProblemKindName(problem.kind), ": ", problem.message));
          break;
        }
      }
    }
    const std::string json_path = (out_dir_ / "executed-plan.json").string();
    const std::string svg_path = (out_dir_ / "executed-plan.svg").string();
    for (const absl::Status& s : {WriteFile(json_path, forklane::plan::PlanToJson(executed.plan)),
                                  WriteFile(svg_path, forklane::plan::PlanToSvg(*map_, executed.plan, marks))}) {
      if (!s.ok()) Complain(std::string(s.message()));
    }
    files = absl::StrCat("executed plan: ", json_path, "  picture: ", svg_path, "  ");
  }
  if (!trace_paths_.empty()) {
    absl::StatusOr<forklane::sim::BodyDistance> gap =
        wh::MinGapOfTraces(trace_paths_, forklane::SecondsToTicks(WarehouseNow()));
    if (gap.ok()) {
      summary.min_gap_m = gap->distance_m;
      Say(absl::StrCat("closest two forklift bodies came: ", absl::StrFormat("%.3f", gap->distance_m), " m (",
                       scenario_.forklifts[gap->a].id, " and ", scenario_.forklifts[gap->b].id, " at t=",
                       absl::StrFormat("%.1f", forklane::TicksToSeconds(gap->time)), " s)"));
    } else {
      Complain(absl::StrCat("cannot measure the bodies' distance: ", gap.status().message()));
    }
  }
  Say(wh::SummaryLine(summary));
  Say(absl::StrCat(files, "logs: ", (out_dir_ / "logs").string(), "/"));
  return wh::ExitStatus(summary);
}

int Launcher::HoldUntilStopped() {
  const forklane::map::Station* pickup = nullptr;
  const forklane::map::Station* dropoff = nullptr;
  for (const forklane::map::Station& station : map_->stations()) {
    if (pickup == nullptr && station.kind == forklane::map::StationKind::kLoading) pickup = &station;
    if (dropoff == nullptr && station.kind == forklane::map::StationKind::kUnloading) dropoff = &station;
  }
  Say("\nThe warehouse keeps running; Ctrl-C (SIGINT) or SIGTERM stops it.");
  if (pickup != nullptr && dropoff != nullptr) {
    Say(absl::StrFormat(
        "Submit an order by hand:\n  curl -s -X POST http://%s/v1/orders -H 'Content-Type: application/json' "
        "-d '{\"pickup_station\": \"%s\", \"dropoff_station\": \"%s\", \"pallets\": 1, \"request_id\": \"by-hand-1\"}'",
        Address(http_port_), pickup->id, dropoff->id));
  }
  Say(absl::StrFormat("Follow it: curl -s http://%s/v1/orders ; curl -s http://%s/v1/fleet ; curl -sN http://%s/v1/events",
                      Address(http_port_), Address(http_port_), Address(http_port_)));
  std::vector<std::string> metrics;
  for (Service* service : services_.all()) {
    metrics.push_back(absl::StrCat(service->name, " http://", Address(service->metrics_port), "/metrics"));
  }
  Say(absl::StrCat("Metrics: ", absl::StrJoin(metrics, ", ")));
  std::vector<std::string> forklift_metrics;
  for (size_t i = 0; i < forklift_metrics_ports_.size(); ++i) {
    forklift_metrics.push_back(absl::StrCat(scenario_.forklifts[i].id, " http://",
                                            Address(forklift_metrics_ports_[i]), "/metrics"));
  }
  Say(absl::StrCat("Forklift metrics: ", absl::StrJoin(forklift_metrics, ", ")));
  while (true) {
    const int signal = wh::WaitForSignal(absl::Seconds(1));
    if (signal == SIGINT || signal == SIGTERM) {
      Say(absl::StrCat("stopping on signal ", signal, " (", strsignal(signal), ")"));
      break;
    }
    for (const wh::ChildExit& exit : children_.ReapExited()) {
      ReportExit(exit, " while the warehouse was running");
    }
  }
  children_.StopAll();
  return 0;
}

std::optional<int> Launcher::WriteWarehouseFile() {
  std::string services;
  for (Service* service : services_.all()) {
    absl::StrAppend(&services, services.empty() ? "" : ",\n", absl::StrFormat(
        "    \"%s\": {\"grpc\": \"%s\", \"metrics\": \"%s\"}", service->name, Address(service->grpc_port),
        Address(service->metrics_port)));
  }
  const std::string json = absl::StrFormat(
      "{\n  \"time_scale\": %.17g,\n  \"clock_epoch\": %.3f,\n  \"map\": \"%s\",\n  \"scenario\": \"%s\",\n"
      "  \"http\": \"%s\",\n  \"launcher_pid\": %d,\n  \"services\": {\n%s\n  }\n}\n",
      time_scale_, epoch_, absl::StrReplaceAll(map_path_, {{"\\", "\\\\"}, {"\"", "\\\""}}),
      absl::StrReplaceAll(scenario_path_, {{"\\", "\\\\"}, {"\"", "\\\""}}), Address(http_port_),
      static_cast<int>(getpid()), services);
  // Written whole, then renamed: a reader never sees half of it.
  const std::string path = (out_dir_ / "warehouse.json").string();
  if (absl::Status s = WriteFile(path + ".tmp", json); !s.ok()) return SetupError(std::string(s.message()));
  std::error_code error;
  std::filesystem::rename(path + ".tmp", path, error);
  if (error) return SetupError(absl::StrCat(path, ": cannot write: ", error.message()));
  Say(absl::StrCat("  external forklifts: no forklift processes; clock and addresses in ", path));
  return std::nullopt;
}

int Launcher::Run() {
  if (std::optional<int> stop = Setup()) return *stop;
  if (std::optional<int> stop = StartServices()) return *stop;
  if (absl::GetFlag(FLAGS_external_forklifts)) {
    if (std::optional<int> stop = WriteWarehouseFile()) {
      children_.StopAll();
      return *stop;
    }
    return HoldUntilStopped();
  }
  if (std::optional<int> stop = StartForklifts()) return *stop;
  if (std::optional<int> stop = SubmitOrders()) return *stop;
  if (std::optional<int> stop = FollowProgress()) return *stop;
  if (std::optional<int> stop = WaitForParkedFleet()) return *stop;
  const int status = Summarize();
  if (absl::GetFlag(FLAGS_exit_when_done)) {
    children_.StopAll();
    return status;
  }
  return HoldUntilStopped();
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread exists (gRPC starts some): every thread inherits the mask.
  wh::BlockSignals();
  forklane::cli::ParseFlags(
      argc, argv, kProgram,
      "runs the whole warehouse on this machine: services, simulated forklifts, a scenario's orders.\n\n"
      "  forklane-warehouse --map sim/scenarios/paper-warehouse.json --scenario sim/scenarios/paper-orders.json\n"
      "      [--time_scale 20] [--http_port 8080] [--grpc_port 50051] [--out_dir build/run]\n"
      "      [--exit_when_done] [--timeout 600] [--motion physical|ideal] [--margin 5] [--external_forklifts]\n\n"
      "Prints progress, then: forklifts orders submitted done failed cancelled makespan maneuvers\n"
      "reroutes reassignments conflicts. Exit status: 0 every order done and no conflict, 1 bad usage\n"
      "or a failed start, 2 orders not all done or the timeout, 3 conflicts (docs/warehouse-run.md).",
      "tools/warehouse");
  Launcher launcher;
  return launcher.Run();
}
