// forklane-load: a load test of a running warehouse. Plays N virtual
// forklifts against its fleet monitor (one Connect stream each, exactly the
// protocol of forklane-forklift, ideal motion on the warehouse clock, delays
// at a rate), submits orders through the gateway's REST API at a rate (with
// bursts), injects faults at a rate (blocked arcs, killed forklifts), shows
// its progress live, and ends with a report (JSON and SVG) of what it
// measured: docs/load-test.md. Loopback only; bounded in time and counts;
// stops by itself.
//
// Exit status: 0 the run is complete and nothing failed; 1 bad usage or a
// failed start (the warehouse not found, forklifts not connected in time);
// 2 something failed (dropped streams, false alerts, conflicts between the
// executed trajectories, orders refused).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/statusor.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/check/conflict_checker.h"
#include "core/common/cli.h"
#include "core/map/map_json.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "services/common/client.h"
#include "services/common/logging.h"
#include "services/common/warehouse_clock.h"
#include "tools/load/report.h"
#include "tools/load/stats.h"
#include "tools/load/virtual_fleet.h"
#include "tools/warehouse/executed_plan.h"
#include "tools/warehouse/gateway_client.h"
#include "tools/warehouse/scenario.h"

ABSL_FLAG(std::string, warehouse, "",
          "The warehouse.json that `forklane-warehouse --external_forklifts` writes in its --out_dir: the clock, the "
          "map, the scenario and every address (the flags below override it)");
ABSL_FLAG(double, wait_s, 0.0, "Wall seconds to wait for --warehouse to appear (the launcher writes it once it serves)");
ABSL_FLAG(std::string, fleet, "", "The fleet monitor's gRPC address, host:port (loopback)");
ABSL_FLAG(std::string, gateway, "", "The gateway's REST address, host:port (loopback)");
ABSL_FLAG(std::string, metrics, "",
          "The services' /metrics addresses: name=host:port,... (routing, allocation, fleet-monitor, gateway)");
ABSL_FLAG(double, time_scale, 0.0, "Warehouse seconds per wall second (0: from --warehouse)");
ABSL_FLAG(double, clock_epoch, 0.0, "Unix time at which the warehouse clock read 0 (0: from --warehouse)");
ABSL_FLAG(std::string, map, "", "The warehouse map (default: from --warehouse)");
ABSL_FLAG(std::string, scenario, "",
          "The scenario (sim/scenarios/generate_warehouse.py's orders file): forklift ids, start nodes and headings, "
          "and the order stream (default: from --warehouse)");
ABSL_FLAG(int, forklifts, 0, "Virtual forklifts: the first N of the scenario (0: all of them)");
ABSL_FLAG(double, duration_s, 60.0, "Wall seconds of load (orders, faults, delays), 1..7200");
ABSL_FLAG(double, drain_s, 0.0,
          "Then up to this many wall seconds more, driving on without new orders, until every submitted order is final");
ABSL_FLAG(double, memory_mark_s, 600.0,
          "Warehouse time (s) from which each process's memory growth is measured: services.<name>."
          "rss_growth_after_mark_pct, the peak RSS after it over the RSS then (the first ten minutes are the warm-up)");
ABSL_FLAG(double, connect_timeout_s, 120.0, "Wall seconds every forklift may take to connect");
ABSL_FLAG(double, report_hz, 0.0,
          "Progress reports per wall second of each forklift (0: as forklane-warehouse gives its forklifts, "
          "max(10, time_scale / 2))");
ABSL_FLAG(double, orders_per_s, 2.0, "Orders submitted per wall second (0: none)");
ABSL_FLAG(int, burst, 0, "Extra orders submitted at once every --burst_every_s (0: no bursts)");
ABSL_FLAG(double, burst_every_s, 30.0, "Wall seconds between bursts");
ABSL_FLAG(int, max_orders, 100000, "At most this many orders in all");
ABSL_FLAG(int, submit_clients, 4, "Concurrent HTTP clients (threads) submitting orders, 1..64");
ABSL_FLAG(std::string, orders, "scenario",
          "scenario: the scenario's tasks in file order, then random ones; random: random loading -> unloading "
          "station pairs of the map");
ABSL_FLAG(double, stalls_per_hour, 0.0, "Stalls per moving forklift per warehouse hour (its drive stands still)");
ABSL_FLAG(double, stall_s, 20.0, "Length of a stall, warehouse seconds");
ABSL_FLAG(double, slows_per_hour, 0.0, "Slow-downs per moving forklift per warehouse hour");
ABSL_FLAG(double, slow_factor, 0.5, "Pace of a slowed forklift, (0, 1]");
ABSL_FLAG(double, slow_s, 60.0, "Length of a slow-down, warehouse seconds");
ABSL_FLAG(double, block_arcs_per_min, 0.0,
          "Blocked arcs injected per wall minute (POST /v1/faults): each on the arc most routes drive next");
ABSL_FLAG(double, block_clear_s, 20.0, "Wall seconds after which a blocked arc is cleared");
ABSL_FLAG(double, kills_per_min, 0.0, "Killed forklifts per wall minute (POST /v1/faults), each a random moving one");
ABSL_FLAG(int, max_faults, 100, "At most this many faults in all");
ABSL_FLAG(double, margin, 5.0, "Routing's safety margin, s, that the executed trajectories are checked with");
ABSL_FLAG(std::string, report, "build/load/report.json", "The report (JSON); the picture goes beside it (.svg)");
ABSL_FLAG(uint64_t, seed, 1, "Seed of the random orders, delays and faults");
ABSL_FLAG(std::string, log_level, "warn", "trace, debug, info, warn, error, critical or off");

namespace {

namespace wh = forklane::warehouse;
namespace ld = forklane::load;
namespace fleet_v1 = forklane::fleet::v1;
using json = nlohmann::json;

constexpr char kProgram[] = "forklane-load";

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Fail(const std::string& message) {
  std::cerr << kProgram << ": " << message << std::endl;
  return 1;
}

struct HostPort {
  std::string host;
  int port = 0;
  std::string str() const { return absl::StrCat(host, ":", port); }
};

// host:port on the loopback interface only.
absl::StatusOr<HostPort> ParseLoopback(const std::string& what, const std::string& address) {
  const size_t colon = address.rfind(':');
  HostPort hp;
  if (colon == std::string::npos || !absl::SimpleAtoi(address.substr(colon + 1), &hp.port) || hp.port <= 0 ||
      hp.port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": expected host:port, got '", address, "'"));
  }
  hp.host = address.substr(0, colon);
  if (hp.host == "[::1]") hp.host = "::1";
  if (!(absl::StartsWith(hp.host, "127.") || hp.host == "localhost" || hp.host == "::1")) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": '", address,
                                                   "' is not a loopback address (127.0.0.0/8, localhost, [::1]): "
                                                   "forklane-load only loads this machine"));
  }
  return hp;
}

// What the run is aimed at.
struct Target {
  HostPort fleet, gateway;
  std::vector<std::pair<std::string, HostPort>> metrics;  // service name, /metrics address
  double time_scale = 0, epoch = 0;
  std::string map_path, scenario_path;
};

absl::StatusOr<Target> ResolveTarget() {
  Target t;
  std::string fleet = absl::GetFlag(FLAGS_fleet), gateway = absl::GetFlag(FLAGS_gateway);
  std::map<std::string, std::string> metrics;
  t.time_scale = absl::GetFlag(FLAGS_time_scale);
  t.epoch = absl::GetFlag(FLAGS_clock_epoch);
  t.map_path = absl::GetFlag(FLAGS_map);
  t.scenario_path = absl::GetFlag(FLAGS_scenario);
  const std::string file = absl::GetFlag(FLAGS_warehouse);
  if (!file.empty()) {
    const absl::Time give_up = absl::Now() + absl::Seconds(absl::GetFlag(FLAGS_wait_s));
    while (!std::filesystem::exists(file) && absl::Now() < give_up && !g_stop) absl::SleepFor(absl::Milliseconds(200));
    std::ifstream in(file);
    if (!in) return absl::NotFoundError(absl::StrCat("--warehouse: cannot read '", file, "'"));
    const json j = json::parse(in, nullptr, false);
    if (!j.is_object()) return absl::InvalidArgumentError(absl::StrCat(file, ": not a JSON object"));
    try {
      if (t.time_scale == 0) t.time_scale = j.at("time_scale").get<double>();
      if (t.epoch == 0) t.epoch = j.at("clock_epoch").get<double>();
      if (t.map_path.empty()) t.map_path = j.at("map").get<std::string>();
      if (t.scenario_path.empty()) t.scenario_path = j.at("scenario").get<std::string>();
      if (gateway.empty()) gateway = j.at("http").get<std::string>();
      for (const auto& [name, s] : j.at("services").items()) {
        metrics[name] = s.at("metrics").get<std::string>();
        if (name == "fleet-monitor" && fleet.empty()) fleet = s.at("grpc").get<std::string>();
      }
    } catch (const json::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat(file, ": ", e.what()));
    }
  }
  for (absl::string_view item : absl::StrSplit(absl::GetFlag(FLAGS_metrics), ',', absl::SkipEmpty())) {
    std::pair<std::string, std::string> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
    if (kv.second.empty()) return absl::InvalidArgumentError(absl::StrCat("--metrics: expected name=host:port, got '", item, "'"));
    metrics[kv.first] = kv.second;
  }
  if (fleet.empty() || gateway.empty()) return absl::InvalidArgumentError("--fleet and --gateway (or --warehouse) are required");
  if (!(t.time_scale > 0) || !std::isfinite(t.time_scale)) {
    return absl::InvalidArgumentError("--time_scale (or --warehouse) is required: a finite number > 0");
  }
  if (!(t.epoch > 0)) return absl::InvalidArgumentError("--clock_epoch (or --warehouse) is required");
  if (t.map_path.empty() || t.scenario_path.empty()) {
    return absl::InvalidArgumentError("--map and --scenario (or --warehouse) are required");
  }
  absl::StatusOr<HostPort> f = ParseLoopback("--fleet", fleet);
  if (!f.ok()) return f.status();
  t.fleet = *f;
  absl::StatusOr<HostPort> g = ParseLoopback("--gateway", gateway);
  if (!g.ok()) return g.status();
  t.gateway = *g;
  for (const auto& [name, address] : metrics) {
    absl::StatusOr<HostPort> m = ParseLoopback(absl::StrCat("--metrics ", name), address);
    if (!m.ok()) return m.status();
    t.metrics.emplace_back(name, *m);
  }
  return t;
}

std::vector<ld::MetricSample> Scrape(const HostPort& at) {
  const absl::StatusOr<std::string> text = wh::HttpGetText(at.host, at.port, "/metrics");
  if (!text.ok()) return {};
  return ld::ParseMetrics(*text);
}

// --- Orders -------------------------------------------------------------------

struct Submission {
  double at_s = 0;  // wall, since the run began
  double ms = 0;
  std::string code;  // "200", "503", "transport"
  std::string order_id;
};

class Submitter {
 public:
  Submitter(HostPort gateway, std::vector<wh::OrderSpec> orders, std::vector<double> due_s, absl::Time start, int clients)
      : gateway_(std::move(gateway)), orders_(std::move(orders)), due_s_(std::move(due_s)), start_(start) {
    for (int i = 0; i < clients; ++i) threads_.emplace_back([this] { Run(); });
  }
  ~Submitter() { Join(); }
  void Join() {
    for (std::thread& t : threads_) {
      if (t.joinable()) t.join();
    }
  }
  void Stop() { stop_ = true; }
  int64_t attempted() const { return next_.load() < static_cast<int64_t>(due_s_.size()) ? next_.load() : static_cast<int64_t>(due_s_.size()); }
  std::vector<Submission> Results() const {
    absl::MutexLock lock(&mu_);
    return results_;
  }
  int64_t ok() const { return ok_; }
  int64_t failed() const { return failed_; }

 private:
  void Run() {
    httplib::Client client = wh::GatewayHttpClient(gateway_.host, gateway_.port, absl::Seconds(30), absl::Seconds(5));
    client.set_keep_alive(true);
    client.set_write_timeout(30, 0);
    while (!stop_ && !g_stop) {
      const int64_t k = next_++;
      if (k >= static_cast<int64_t>(due_s_.size())) return;
      const absl::Time due = start_ + absl::Seconds(due_s_[static_cast<size_t>(k)]);
      while (absl::Now() < due && !stop_ && !g_stop) absl::SleepFor(std::min(due - absl::Now(), absl::Milliseconds(50)));
      if (stop_ || g_stop) return;
      const wh::OrderSpec& order = orders_[static_cast<size_t>(k)];
      const absl::Time sent = absl::Now();
      const httplib::Result r = client.Post("/v1/orders", wh::SubmitOrderJson(order), "application/json");
      const absl::Time got = absl::Now();
      Submission s;
      s.at_s = absl::ToDoubleSeconds(sent - start_);
      s.ms = absl::ToDoubleMilliseconds(got - sent);
      if (!r) {
        s.code = "transport";
      } else {
        s.code = absl::StrCat(r->status);
        if (r->status == 200) {
          const json j = json::parse(r->body, nullptr, false);
          if (j.is_object() && j.contains("id") && j["id"].is_string()) s.order_id = j["id"].get<std::string>();
        }
      }
      (s.code == "200" ? ok_ : failed_)++;
      absl::MutexLock lock(&mu_);
      results_.push_back(std::move(s));
    }
  }

  const HostPort gateway_;
  const std::vector<wh::OrderSpec> orders_;
  const std::vector<double> due_s_;
  const absl::Time start_;
  std::atomic<int64_t> next_{0};
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> ok_{0}, failed_{0};
  mutable absl::Mutex mu_;
  std::vector<Submission> results_ ABSL_GUARDED_BY(mu_);
  std::vector<std::thread> threads_;
};

// The due times (wall seconds from the start) of the orders: a steady rate
// plus bursts, within the duration and the count.
std::vector<double> OrderSchedule(double rate, int burst, double burst_every, double duration, int max_orders) {
  std::vector<double> due;
  if (rate > 0) {
    for (double t = 0; t < duration && static_cast<int>(due.size()) < max_orders; t += 1.0 / rate) due.push_back(t);
  }
  if (burst > 0 && burst_every > 0) {
    for (double t = burst_every; t < duration; t += burst_every) {
      for (int i = 0; i < burst; ++i) due.push_back(t);
    }
  }
  std::sort(due.begin(), due.end());
  if (static_cast<int>(due.size()) > max_orders) due.resize(static_cast<size_t>(max_orders));
  return due;
}

std::vector<wh::OrderSpec> MakeOrders(const forklane::map::WarehouseMap& map, const wh::Scenario& scenario, size_t n,
                                      bool from_scenario, const std::string& tag, std::mt19937_64& rng) {
  std::vector<const forklane::map::Station*> loading, unloading;
  for (const forklane::map::Station& s : map.stations()) {
    if (s.kind == forklane::map::StationKind::kLoading) loading.push_back(&s);
    if (s.kind == forklane::map::StationKind::kUnloading) unloading.push_back(&s);
  }
  std::vector<wh::OrderSpec> out;
  for (size_t k = 0; k < n; ++k) {
    wh::OrderSpec o;
    if (from_scenario && k < scenario.orders.size()) {
      o = scenario.orders[k];
    } else if (!loading.empty() && !unloading.empty()) {
      o.pickup_station = loading[std::uniform_int_distribution<size_t>(0, loading.size() - 1)(rng)]->id;
      o.dropoff_station = unloading[std::uniform_int_distribution<size_t>(0, unloading.size() - 1)(rng)]->id;
    }
    o.request_id = absl::StrCat(tag, "-", k + 1);  // unique per run: a new order, never an earlier run's
    out.push_back(std::move(o));
  }
  return out;
}

// --- Faults -------------------------------------------------------------------

struct InjectedFault {
  std::string id;
  std::string kind;
  double at_s = 0;  // wall, since the run began
  std::string forklift;                   // KILL
  std::vector<std::string> affected;      // BLOCK_ARC: the forklifts whose route ahead drove the arc
  int watch = -1;                         // BLOCK_ARC: VirtualFleet::WatchArc's number for it
  double clear_at_s = -1;                 // BLOCK_ARC
  bool cleared = false;
};

absl::StatusOr<std::string> PostJson(httplib::Client& client, const std::string& path, const std::string& body) {
  const httplib::Result r = client.Post(path, body, "application/json");
  if (!r) return absl::UnavailableError(absl::StrCat("POST ", path, ": ", httplib::to_string(r.error())));
  if (r->status != 200) return wh::HttpError(absl::StrCat("POST ", path), r->status, r->body);
  return r->body;
}

// --- Fleet events (alerts) ----------------------------------------------------------

class AlertWatch final : public grpc::ClientReadReactor<fleet_v1::FleetEvent> {
 public:
  explicit AlertWatch(const HostPort& fleet)
      : stub_(fleet_v1::FleetMonitor::NewStub(forklane::services::MakeChannel(fleet.str()))) {
    stub_->async()->WatchFleet(&context_, &request_, this);
    StartRead(&event_);
    StartCall();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    if (event_.has_alert()) {
      absl::MutexLock lock(&mu_);
      alerts_.emplace_back(event_.forklift_id(), event_.alert());
    }
    StartRead(&event_);
  }
  void OnDone(const grpc::Status&) override {
    absl::MutexLock lock(&mu_);
    done_ = true;
  }
  void Stop() {
    context_.TryCancel();
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(&done_));
  }
  std::vector<std::pair<std::string, std::string>> alerts() const {
    absl::MutexLock lock(&mu_);
    return alerts_;
  }

 private:
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> stub_;
  grpc::ClientContext context_;
  fleet_v1::WatchFleetRequest request_;
  fleet_v1::FleetEvent event_;
  mutable absl::Mutex mu_;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::pair<std::string, std::string>> alerts_ ABSL_GUARDED_BY(mu_);
};

// The orders as the gateway lists them (every page).
absl::StatusOr<std::vector<json>> ListOrders(const HostPort& gateway) {
  httplib::Client client = wh::GatewayHttpClient(gateway.host, gateway.port, absl::Seconds(60));
  std::vector<json> out;
  std::string token;
  for (int page = 0; page < 100000; ++page) {
    const std::string path = token.empty() ? "/v1/orders" : absl::StrCat("/v1/orders?page_token=", token);
    const httplib::Result r = client.Get(path);
    if (!r) return absl::UnavailableError(absl::StrCat("GET ", path, ": ", httplib::to_string(r.error())));
    if (r->status != 200) return wh::HttpError(absl::StrCat("GET ", path), r->status, r->body);
    const json j = json::parse(r->body, nullptr, false);
    if (!j.is_object()) return absl::InternalError(absl::StrCat("GET ", path, ": not JSON"));
    if (j.contains("orders")) {
      for (const json& o : j["orders"]) out.push_back(o);
    }
    token = j.value("nextPageToken", j.value("next_page_token", std::string()));
    if (token.empty()) break;
  }
  return out;
}

std::string Str(const json& o, const char* camel, const char* snake) {
  if (o.contains(camel) && o[camel].is_string()) return o[camel].get<std::string>();
  if (o.contains(snake) && o[snake].is_string()) return o[snake].get<std::string>();
  return "";
}
double Num(const json& o, const char* camel, const char* snake) {
  if (o.contains(camel) && o[camel].is_number()) return o[camel].get<double>();
  if (o.contains(snake) && o[snake].is_number()) return o[snake].get<double>();
  return 0.0;
}

std::string Fmt(double v) { return absl::StrFormat("%.1f", v); }

}  // namespace

int main(int argc, char** argv) {
  forklane::cli::ParseFlags(
      argc, argv, kProgram,
      "a load test of a running warehouse: N virtual forklifts on the fleet monitor, orders and faults through the "
      "gateway, a report.\n\n"
      "  forklane-warehouse --map M --scenario S --external_forklifts --out_dir build/load/run &\n"
      "  forklane-load --warehouse build/load/run/warehouse.json --wait_s 60 --duration_s 180 \\\n"
      "      [--orders_per_s 2] [--burst 0] [--stalls_per_hour 0] [--block_arcs_per_min 0] [--kills_per_min 0]\n"
      "      [--report build/load/report.json]\n\n"
      "Exit status: 0 nothing failed, 1 bad usage or a failed start, 2 dropped streams, false alerts, conflicts or\n"
      "refused orders (docs/load-test.md).",
      "tools/load");
  if (absl::Status s = forklane::services::InitLogging("load", absl::GetFlag(FLAGS_log_level)); !s.ok()) {
    return Fail(std::string(s.message()));
  }
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  signal(SIGPIPE, SIG_IGN);

  const double duration_s = absl::GetFlag(FLAGS_duration_s);
  if (!(duration_s >= 1 && duration_s <= 7200)) return Fail("--duration_s must be in [1, 7200]");
  if (!(absl::GetFlag(FLAGS_drain_s) >= 0 && absl::GetFlag(FLAGS_drain_s) <= 3600)) return Fail("--drain_s must be in [0, 3600]");
  const double memory_mark_s = absl::GetFlag(FLAGS_memory_mark_s);
  if (!(memory_mark_s >= 0 && std::isfinite(memory_mark_s))) {
    return Fail("--memory_mark_s must be a warehouse time >= 0");
  }
  if (!(absl::GetFlag(FLAGS_orders_per_s) >= 0 && absl::GetFlag(FLAGS_orders_per_s) <= 10000)) {
    return Fail("--orders_per_s must be in [0, 10000]");
  }
  if (absl::GetFlag(FLAGS_submit_clients) < 1 || absl::GetFlag(FLAGS_submit_clients) > 64) {
    return Fail("--submit_clients must be in [1, 64]");
  }
  if (absl::GetFlag(FLAGS_max_orders) < 0 || absl::GetFlag(FLAGS_burst) < 0 || absl::GetFlag(FLAGS_max_faults) < 0) {
    return Fail("--max_orders, --burst and --max_faults must be >= 0");
  }
  if (!(absl::GetFlag(FLAGS_slow_factor) > 0 && absl::GetFlag(FLAGS_slow_factor) <= 1)) {
    return Fail("--slow_factor must be in (0, 1]");
  }
  for (const auto& [name, v] : {std::pair{"--stalls_per_hour", absl::GetFlag(FLAGS_stalls_per_hour)},
                                std::pair{"--slows_per_hour", absl::GetFlag(FLAGS_slows_per_hour)},
                                std::pair{"--block_arcs_per_min", absl::GetFlag(FLAGS_block_arcs_per_min)},
                                std::pair{"--kills_per_min", absl::GetFlag(FLAGS_kills_per_min)},
                                std::pair{"--stall_s", absl::GetFlag(FLAGS_stall_s)},
                                std::pair{"--slow_s", absl::GetFlag(FLAGS_slow_s)},
                                std::pair{"--block_clear_s", absl::GetFlag(FLAGS_block_clear_s)},
                                std::pair{"--report_hz", absl::GetFlag(FLAGS_report_hz)},
                                std::pair{"--margin", absl::GetFlag(FLAGS_margin)}}) {
    if (!(v >= 0) || !std::isfinite(v)) return Fail(absl::StrCat(name, " must be a finite number >= 0"));
  }
  if (absl::GetFlag(FLAGS_report_hz) > 1000) return Fail("--report_hz must be at most 1000");
  if (absl::GetFlag(FLAGS_orders) != "scenario" && absl::GetFlag(FLAGS_orders) != "random") {
    return Fail("--orders must be scenario or random");
  }
  if (absl::GetFlag(FLAGS_report).empty()) return Fail("--report is required");

  absl::StatusOr<Target> target = ResolveTarget();
  if (!target.ok()) return Fail(std::string(target.status().message()));
  absl::StatusOr<forklane::map::WarehouseMap> map = forklane::map::LoadMapFile(target->map_path);
  if (!map.ok()) return Fail(std::string(map.status().message()));
  absl::StatusOr<wh::Scenario> scenario = wh::LoadScenario(target->scenario_path, *map);
  if (!scenario.ok()) return Fail(std::string(scenario.status().message()));
  const int wanted = absl::GetFlag(FLAGS_forklifts);
  if (wanted < 0 || wanted > static_cast<int>(scenario->forklifts.size())) {
    return Fail(absl::StrCat("--forklifts must be in [0, ", scenario->forklifts.size(), "] (the scenario's forklifts)"));
  }
  const size_t n = wanted == 0 ? scenario->forklifts.size() : static_cast<size_t>(wanted);
  std::vector<ld::ForkliftInit> inits;
  for (size_t i = 0; i < n; ++i) {
    const wh::ForkliftSpec& spec = scenario->forklifts[i];
    inits.push_back({spec.id, *map->FindNode(spec.node), spec.heading_deg.value_or(0.0)});
  }
  absl::StatusOr<forklane::fleet::ScaledSystemClock> clock =
      forklane::services::MakeWarehouseClock(target->time_scale, target->epoch);
  if (!clock.ok()) return Fail(std::string(clock.status().message()));
  const double report_hz =
      absl::GetFlag(FLAGS_report_hz) > 0 ? absl::GetFlag(FLAGS_report_hz) : std::max(10.0, target->time_scale / 2.0);

  // The service processes, by the port of their /metrics.
  std::vector<ld::ProcWatch> procs;
  for (const auto& [name, at] : target->metrics) {
    absl::StatusOr<pid_t> pid = ld::PidListeningOn(at.port);
    if (pid.ok()) {
      procs.emplace_back(name, *pid);
    } else {
      std::cerr << kProgram << ": " << name << ": no CPU or memory figures: " << pid.status().message() << std::endl;
    }
  }
  procs.emplace_back("forklane-load", getpid());
  // Every process's CPU and memory now; the memory's growth counts from the
  // warehouse time --memory_mark_s on.
  auto sample_procs = [&](absl::Time now) {
    const bool after_mark = forklane::TicksToSeconds(clock->Now()) >= memory_mark_s;
    for (ld::ProcWatch& p : procs) p.Sample(absl::ToDoubleSeconds(now - absl::UnixEpoch()), after_mark);
  };
  std::map<std::string, std::vector<ld::MetricSample>> before;
  for (const auto& [name, at] : target->metrics) before[name] = Scrape(at);

  const bool tty = isatty(STDERR_FILENO) != 0;
  std::cerr << absl::StrFormat("%s: %d virtual forklifts on %s (map %s, %d nodes), reports at %g Hz, time scale %g, "
                               "%g s of load, orders through %s\n",
                               kProgram, n, target->fleet.str(), map->name(), map->num_nodes(), report_hz,
                               target->time_scale, duration_s, target->gateway.str());

  // Connect.
  const absl::Time connect_start = absl::Now();
  ld::FleetConfig config;
  config.fleet_address = target->fleet.str();
  config.report_period = absl::Seconds(1.0 / report_hz);
  config.time_scale = target->time_scale;
  config.stalls_per_hour = absl::GetFlag(FLAGS_stalls_per_hour);
  config.stall_s = absl::GetFlag(FLAGS_stall_s);
  config.slows_per_hour = absl::GetFlag(FLAGS_slows_per_hour);
  config.slow_factor = absl::GetFlag(FLAGS_slow_factor);
  config.slow_s = absl::GetFlag(FLAGS_slow_s);
  config.seed = absl::GetFlag(FLAGS_seed);
  AlertWatch alerts(target->fleet);
  ld::VirtualFleet fleet(*map, *clock, config, inits, connect_start);
  fleet.Start();
  const absl::Time connect_deadline = connect_start + absl::Seconds(absl::GetFlag(FLAGS_connect_timeout_s));
  while (fleet.connected() < static_cast<int>(n) && absl::Now() < connect_deadline && !g_stop) {
    absl::SleepFor(absl::Milliseconds(50));
  }
  const double connect_s = absl::ToDoubleSeconds(absl::Now() - connect_start);
  if (fleet.connected() < static_cast<int>(n)) {
    const int up = fleet.connected();
    fleet.Stop(absl::Seconds(5));
    alerts.Stop();
    return Fail(absl::StrFormat("only %d of %d forklifts connected to %s within %.0f s", up, n, target->fleet.str(),
                                absl::ToDoubleSeconds(absl::Now() - connect_start)));
  }
  std::cerr << absl::StrFormat("  %d forklifts connected in %.1f s\n", n, connect_s);

  // Load.
  const absl::Time start = absl::Now();
  const double start_wall = absl::ToDoubleSeconds(start - connect_start);
  std::mt19937_64 rng(absl::GetFlag(FLAGS_seed));
  const std::vector<double> due = OrderSchedule(absl::GetFlag(FLAGS_orders_per_s), absl::GetFlag(FLAGS_burst),
                                                absl::GetFlag(FLAGS_burst_every_s), duration_s,
                                                absl::GetFlag(FLAGS_max_orders));
  const std::string tag = absl::StrCat("load-", absl::ToUnixMillis(start), "-", getpid());
  Submitter submitter(target->gateway,
                      MakeOrders(*map, *scenario, due.size(), absl::GetFlag(FLAGS_orders) == "scenario", tag, rng),
                      due, start, absl::GetFlag(FLAGS_submit_clients));
  httplib::Client faults_client = wh::GatewayHttpClient(target->gateway.host, target->gateway.port, absl::Seconds(30));
  std::vector<InjectedFault> faults;
  std::map<std::string, int64_t> fault_errors;
  std::set<std::string> kill_targets;
  std::exponential_distribution<double> block_gap(std::max(1e-9, absl::GetFlag(FLAGS_block_arcs_per_min) / 60.0));
  std::exponential_distribution<double> kill_gap(std::max(1e-9, absl::GetFlag(FLAGS_kills_per_min) / 60.0));
  double next_block = absl::GetFlag(FLAGS_block_arcs_per_min) > 0 ? block_gap(rng) : 1e18;
  double next_kill = absl::GetFlag(FLAGS_kills_per_min) > 0 ? kill_gap(rng) : 1e18;
  const auto alloc_metrics = std::find_if(target->metrics.begin(), target->metrics.end(),
                                          [](const auto& m) { return m.first == "allocation"; });
  const double done_before = alloc_metrics == target->metrics.end()
                                 ? 0
                                 : ld::SumMetric(before["allocation"], "forklane_allocation_orders_completed_total").value_or(0);
  double done_now = 0;
  absl::Time next_sample = start, next_scrape = start, next_line = start;
  const double drain_s = absl::GetFlag(FLAGS_drain_s);
  bool draining = false;
  int64_t last_reports = 0;
  absl::Time last_reports_at = start;
  double reports_per_s = 0;
  while (!g_stop) {
    const absl::Time now = absl::Now();
    const double t = absl::ToDoubleSeconds(now - start);
    if (t >= duration_s && !draining) {
      draining = true;
      submitter.Stop();
    }
    if (draining) {
      const bool all_final = static_cast<double>(submitter.ok()) <= done_now - done_before;
      if (t >= duration_s + drain_s || all_final || alloc_metrics == target->metrics.end()) break;
    }
    // Faults.
    if (!draining && static_cast<int>(faults.size()) < absl::GetFlag(FLAGS_max_faults)) {
      if (t >= next_block) {
        next_block = t + block_gap(rng);
        if (auto arc = fleet.BusiestArc()) {
          const std::string body = json{{"kind", "FAULT_KIND_BLOCK_ARC"},
                                        {"arc", {{"from", map->node(arc->first).id}, {"to", map->node(arc->second).id}}}}
                                       .dump();
          InjectedFault f;
          f.kind = "BLOCK_ARC";
          f.at_s = t;
          f.watch = fleet.WatchArc(arc->first, arc->second);
          f.affected = fleet.RoutesThrough(arc->first, arc->second);
          absl::StatusOr<std::string> reply = PostJson(faults_client, "/v1/faults", body);
          if (reply.ok()) {
            f.id = json::parse(*reply, nullptr, false).value("id", "");
            f.clear_at_s = t + absl::GetFlag(FLAGS_block_clear_s);
            faults.push_back(std::move(f));
          } else {
            fault_errors[std::string(absl::StatusCodeToString(reply.status().code()))]++;
          }
        }
      }
      if (t >= next_kill) {
        next_kill = t + kill_gap(rng);
        const std::string victim = fleet.RandomMovingForklift(rng);
        if (!victim.empty() && !kill_targets.contains(victim)) {
          kill_targets.insert(victim);
          absl::StatusOr<std::string> reply = PostJson(
              faults_client, "/v1/faults", json{{"kind", "FAULT_KIND_KILL_FORKLIFT"}, {"forklift_id", victim}}.dump());
          if (reply.ok()) {
            InjectedFault f;
            f.kind = "KILL_FORKLIFT";
            f.at_s = t;
            f.forklift = victim;
            f.id = json::parse(*reply, nullptr, false).value("id", "");
            faults.push_back(std::move(f));
          } else {
            fault_errors[std::string(absl::StatusCodeToString(reply.status().code()))]++;
          }
        }
      }
    }
    for (InjectedFault& f : faults) {
      if (f.clear_at_s >= 0 && !f.cleared && t >= f.clear_at_s && !f.id.empty()) {
        f.cleared = true;
        if (absl::StatusOr<std::string> r = PostJson(faults_client, absl::StrCat("/v1/faults/", f.id, ":clear"), "{}");
            !r.ok()) {
          fault_errors[std::string(absl::StatusCodeToString(r.status().code()))]++;
        }
      }
    }
    if (now >= next_sample) {
      sample_procs(now);
      next_sample = now + absl::Seconds(1);
    }
    if (now >= next_scrape && alloc_metrics != target->metrics.end()) {
      done_now = ld::SumMetric(Scrape(alloc_metrics->second), "forklane_allocation_orders_completed_total").value_or(done_now);
      next_scrape = now + absl::Seconds(2);
    }
    if (now >= next_line) {
      const int64_t reports = fleet.counters().reports;
      if (now > last_reports_at) reports_per_s = static_cast<double>(reports - last_reports) / absl::ToDoubleSeconds(now - last_reports_at);
      last_reports = reports;
      last_reports_at = now;
      const ld::LatencySummary recent = fleet.report_handling().SummarySince(absl::ToDoubleSeconds(now - connect_start) - 5.0);
      const std::string line = absl::StrFormat(
          "t=%.0f/%.0fs warehouse=%.0fs connected=%d/%d reports/s=%.0f handling p99(5s)=%.1fms orders %d ok %d failed "
          "%.0f done dropped=%d faults=%d%s",
          t, duration_s, forklane::TicksToSeconds(clock->Now()), fleet.connected(), n, reports_per_s, recent.p99_ms,
          submitter.ok(), submitter.failed(), done_now - done_before, fleet.counters().dropped_streams.load(),
          faults.size(), draining ? " (draining)" : "");
      if (tty) {
        std::cerr << "\r\033[K" << line << std::flush;
        next_line = now + absl::Milliseconds(500);
      } else {
        std::cerr << line << std::endl;
        next_line = now + absl::Seconds(5);
      }
    }
    absl::SleepFor(absl::Milliseconds(50));
  }
  if (tty) std::cerr << "\n";
  const bool interrupted = g_stop.load();
  submitter.Stop();
  submitter.Join();
  const absl::Time end = absl::Now();
  const double run_s = absl::ToDoubleSeconds(end - start);
  const double warehouse_end_s = forklane::TicksToSeconds(clock->Now());
  for (InjectedFault& f : faults) {
    if (f.clear_at_s >= 0 && !f.cleared && !f.id.empty()) {
      f.cleared = true;
      (void)PostJson(faults_client, absl::StrCat("/v1/faults/", f.id, ":clear"), "{}");
    }
  }
  const fleet_v1::GetTrajectoriesResponse trajectories = fleet.Trajectories();
  // The orders as the run left them, before the forklifts sign off (their
  // Goodbyes requeue the orders they hold, and the listing then names no
  // forklift for those).
  absl::StatusOr<std::vector<json>> listed = ListOrders(target->gateway);
  fleet.Stop(absl::Seconds(10));
  sample_procs(absl::Now());
  absl::SleepFor(absl::Milliseconds(500));  // the monitor counts the last reports
  alerts.Stop();
  std::map<std::string, std::vector<ld::MetricSample>> after;
  for (const auto& [name, at] : target->metrics) after[name] = Scrape(at);

  // --- Measures ---
  const ld::FleetCounters& c = fleet.counters();
  std::vector<ld::Measure> measures;
  measures.push_back({"report_handling", "report handling (report -> BodySeen at a neighbour)",
                      fleet.report_handling().Summary(), fleet.report_handling().Samples()});
  const std::vector<Submission> submissions = submitter.Results();
  std::map<std::string, int64_t> submit_codes;
  std::vector<float> submit_ms;
  std::vector<ld::LatencySample> submit_samples;
  std::map<std::string, std::string> our_orders;  // order id -> ""
  for (const Submission& s : submissions) {
    submit_codes[s.code]++;
    submit_ms.push_back(static_cast<float>(s.ms));
    submit_samples.push_back({static_cast<float>(s.at_s + start_wall), static_cast<float>(s.ms)});
    if (!s.order_id.empty()) our_orders[s.order_id] = "";
  }
  measures.push_back({"submit", "order submission (POST /v1/orders)", ld::Summarize(submit_ms), submit_samples});

  // Orders: states, lead times, route delivery.
  int64_t orders_done = 0, orders_failed = 0, orders_cancelled = 0, orders_open = 0;
  std::vector<float> lead_s, delivery_ms;
  std::vector<ld::LatencySample> delivery_samples;
  std::string list_error;
  if (!listed.ok()) {
    list_error = std::string(listed.status().message());
  } else {
    for (const json& o : *listed) {
      const std::string id = Str(o, "id", "id");
      if (!our_orders.contains(id)) continue;
      const std::string state = Str(o, "state", "state");
      const std::string forklift = Str(o, "forkliftId", "forklift_id");
      double assigned = -1, done_time = -1;
      if (o.contains("history")) {
        for (const json& e : o["history"]) {
          const std::string st = Str(e, "state", "state");
          if (st == "ORDER_STATE_ASSIGNED") assigned = Num(e, "time", "time");
          if (st == "ORDER_STATE_DONE") done_time = Num(e, "time", "time");
        }
      }
      if (state == "ORDER_STATE_DONE") {
        ++orders_done;
        if (done_time >= 0) lead_s.push_back(static_cast<float>(done_time - Num(o, "createdTime", "created_time")));
      } else if (state == "ORDER_STATE_FAILED") {
        ++orders_failed;
      } else if (state == "ORDER_STATE_CANCELLED") {
        ++orders_cancelled;
      } else {
        ++orders_open;
      }
      if (assigned >= 0 && !forklift.empty()) {
        const forklane::Ticks a = forklane::SecondsToTicks(assigned);
        for (const ld::RouteArrival& r : fleet.Routes(forklift)) {
          if (r.time < a) continue;
          const double ms = static_cast<double>(r.time - a) / target->time_scale;
          if (ms <= 60'000) {
            delivery_ms.push_back(static_cast<float>(ms));
            delivery_samples.push_back({static_cast<float>(r.wall_s), static_cast<float>(ms)});
          }
          break;
        }
      }
    }
  }
  measures.push_back({"route_delivery", "route delivery (assignment -> route at the forklift)", ld::Summarize(delivery_ms),
                      delivery_samples});
  // Fault to route: from the first report of a blocked arc to the next route
  // of every forklift whose route ahead drove it then: the ones that drove it
  // when it was blocked and got no other route before the report, and those
  // whose route received in between drove it (planned through it before
  // routing knew). One rerouted off it before the report needs no new route
  // (fault_routes_not_needed).
  std::vector<float> fault_ms;
  std::vector<ld::LatencySample> fault_samples;
  int64_t fault_routes_missing = 0, fault_routes_not_needed = 0, blocks_reported = 0;
  std::vector<std::string> ids;
  for (int i = 0; i < fleet.size(); ++i) ids.push_back(fleet.IdAt(i));
  for (const InjectedFault& f : faults) {
    if (f.kind != "BLOCK_ARC") continue;
    const std::optional<double> t0 = fleet.FirstBlockReport(f.id);
    if (!t0) continue;
    ++blocks_reported;
    ld::BlockedArcRun run;
    run.blocked_s = f.at_s;
    run.first_report_s = *t0;
    run.watch = f.watch;
    run.drove_at_block = f.affected;
    const ld::FaultRouteFigures got =
        ld::FaultRoutes(run, ids, [&fleet](const std::string& id) { return fleet.Routes(id); });
    for (const ld::LatencySample& sample : got.samples) {
      fault_ms.push_back(sample.ms);
      fault_samples.push_back(sample);
    }
    fault_routes_missing += got.missing;
    fault_routes_not_needed += got.not_needed;
  }
  measures.push_back({"fault_to_route", "fault to route (blocked arc reported -> new route)", ld::Summarize(fault_ms),
                      fault_samples});

  // Alerts: a forklift of this run taken out that was not killed on purpose.
  std::set<std::string> ours;
  for (const ld::ForkliftInit& i : inits) ours.insert(i.id);
  std::set<std::string> killed;
  for (const std::string& id : fleet.Killed()) killed.insert(id);
  int64_t false_alerts = 0, kill_alerts = 0;
  std::vector<std::string> false_alert_texts;
  for (const auto& [id, text] : alerts.alerts()) {
    if (!ours.contains(id)) continue;
    if (killed.contains(id) || kill_targets.contains(id)) {
      ++kill_alerts;
      continue;
    }
    ++false_alerts;
    if (false_alert_texts.size() < 20) false_alert_texts.push_back(absl::StrCat(id, ": ", text));
  }

  // Conflicts: the independent checker on what the virtual forklifts drove.
  std::map<std::string, std::optional<double>> headings;
  for (size_t i = 0; i < n; ++i) headings[scenario->forklifts[i].id] = scenario->forklifts[i].heading_deg;
  forklane::map::MotionModel motion;
  motion.safety_margin_seconds = absl::GetFlag(FLAGS_margin);
  const wh::ExecutedPlan executed = wh::PlanFromTrajectories(trajectories, *map, headings);
  const forklane::check::CheckReport checked =
      wh::CheckExecutedPlan(*map, wh::ExecutedCheckMotion(motion, /*physical=*/false), executed);
  std::vector<std::string> conflict_texts;
  json conflict_details = json::array();
  int64_t other_problems = 0;
  // The visits of a conflict's two forklifts within a minute of it: what
  // each drove there, to tell a fault of the plan from one of the drive.
  const auto visits_near = [&trajectories](const std::string& id, double at) {
    json out = json::array();
    for (const fleet_v1::Trajectory& t : trajectories.trajectories()) {
      if (t.forklift_id() != id) continue;
      for (const fleet_v1::Visit& v : t.visits()) {
        if (v.arrive_s() > at + 60 || (v.has_depart() && v.depart_s() < at - 60)) continue;
        out.push_back({{"node", v.node()}, {"arrive_s", v.arrive_s()},
                       {"depart_s", v.has_depart() ? json(v.depart_s()) : json("open")}});
      }
    }
    return out;
  };
  for (const forklane::check::Problem& p : checked.problems) {
    const bool conflict =
        p.kind == forklane::check::ProblemKind::kNodeOverlap || p.kind == forklane::check::ProblemKind::kArcOverlap;
    if (!conflict) {
      ++other_problems;
    } else if (conflict_texts.size() < 20) {
      conflict_texts.push_back(p.message);
      if (conflict_details.size() < 5) {
        conflict_details.push_back({{"conflict", p.message},
                                    {p.forklift, visits_near(p.forklift, p.start)},
                                    {p.other_forklift, visits_near(p.other_forklift, p.start)}});
      }
    }
  }

  // Routing's planning time per mission (its histogram over the run).
  std::map<std::string, double> scalars;
  if (after.contains("routing")) {
    const ld::HistogramDelta plan = ld::HistogramBetween(before["routing"], after["routing"],
                                                         "forklane_routing_plan_duration_seconds");
    scalars["routing_plans"] = plan.count;
    scalars["routing_plan_p50_ms"] = plan.Quantile(0.5) * 1000;
    scalars["routing_plan_p99_ms"] = plan.Quantile(0.99) * 1000;
    scalars["routing_plan_mean_ms"] = plan.count > 0 ? plan.sum / plan.count * 1000 : 0;
  }
  const ld::LatencySummary lead = ld::Summarize(lead_s);
  const double warehouse_run_h = run_s * target->time_scale / 3600.0;
  scalars["forklifts"] = static_cast<double>(n);
  scalars["duration_s"] = run_s;
  scalars["warehouse_duration_s"] = run_s * target->time_scale;
  scalars["warehouse_end_s"] = warehouse_end_s;
  scalars["memory_mark_s"] = memory_mark_s;
  scalars["time_scale"] = target->time_scale;
  scalars["report_hz"] = report_hz;
  scalars["connect_s"] = connect_s;
  scalars["false_alerts"] = static_cast<double>(false_alerts);
  scalars["kill_alerts"] = static_cast<double>(kill_alerts);
  scalars["dropped_streams"] = static_cast<double>(c.dropped_streams);
  scalars["links_ended_by_monitor"] = static_cast<double>(c.links_ended_by_monitor);
  scalars["ticker_pass_max_ms"] = static_cast<double>(c.ticker_pass_max_us) / 1000.0;
  scalars["ticker_pass_max_at_s"] = static_cast<double>(c.ticker_pass_max_at_ms) / 1000.0;
  scalars["ticker_one_max_ms"] = static_cast<double>(c.ticker_one_max_us) / 1000.0;
  scalars["conflicts"] = checked.conflicts();
  scalars["checker_other_problems"] = static_cast<double>(other_problems);
  scalars["orders_submitted"] = static_cast<double>(submitter.ok());
  scalars["orders_refused"] = static_cast<double>(submitter.failed());
  scalars["orders_scheduled"] = static_cast<double>(due.size());
  scalars["orders_done"] = static_cast<double>(orders_done);
  scalars["orders_failed"] = static_cast<double>(orders_failed);
  scalars["orders_cancelled"] = static_cast<double>(orders_cancelled);
  scalars["orders_open"] = static_cast<double>(orders_open);
  scalars["orders_per_hour"] = warehouse_run_h > 0 ? static_cast<double>(orders_done) / warehouse_run_h : 0;
  scalars["order_lead_time_p50_s"] = lead.p50_ms;  // (seconds: the series is in warehouse seconds)
  scalars["order_lead_time_p99_s"] = lead.p99_ms;
  scalars["order_lead_time_max_s"] = lead.max_ms;
  scalars["order_lead_time_mean_s"] = lead.mean_ms;
  scalars["reports_sent"] = static_cast<double>(c.reports);
  scalars["reports_skipped"] = static_cast<double>(c.reports_skipped);
  scalars["hellos"] = static_cast<double>(c.hellos);
  scalars["routes_received"] = static_cast<double>(c.routes);
  scalars["stops_received"] = static_cast<double>(c.stops);
  scalars["bodies_seen_received"] = static_cast<double>(c.bodies_seen);
  scalars["faults_received"] = static_cast<double>(c.faults);
  scalars["bad_routes"] = static_cast<double>(c.bad_routes);
  scalars["stalls"] = static_cast<double>(c.stalls);
  scalars["slows"] = static_cast<double>(c.slows);
  scalars["killed"] = static_cast<double>(c.killed);
  scalars["blocked_arc_reports"] = static_cast<double>(c.blocked_reports);
  scalars["faults_injected"] = static_cast<double>(faults.size());
  scalars["blocked_arcs_reported"] = static_cast<double>(blocks_reported);
  scalars["fault_routes_missing"] = static_cast<double>(fault_routes_missing);
  scalars["fault_routes_not_needed"] = static_cast<double>(fault_routes_not_needed);
  scalars["interrupted"] = interrupted ? 1 : 0;
  // The services' own counters over the run (after - before), to compare.
  auto delta = [&](const std::string& service, const std::string& name,
                   const std::map<std::string, std::string>& match = {}) -> std::optional<double> {
    if (!after.contains(service)) return std::nullopt;
    const std::optional<double> a = ld::SumMetric(after[service], name, match);
    if (!a) return std::nullopt;
    return *a - ld::SumMetric(before[service], name, match).value_or(0);
  };
  json services_counted = json::object();
  for (const auto& [key, value] :
       {std::pair{"allocation_orders_submitted", delta("allocation", "forklane_allocation_orders_submitted_total")},
        std::pair{"allocation_orders_completed", delta("allocation", "forklane_allocation_orders_completed_total")},
        std::pair{"gateway_order_posts_200", delta("gateway", "forklane_gateway_http_requests_total",
                                                   {{"route", "/v1/orders"}, {"method", "POST"}, {"code", "200"}})},
        std::pair{"fleet_progress_reports", delta("fleet-monitor", "forklane_fleet_progress_reports_total")},
        std::pair{"fleet_alerts", delta("fleet-monitor", "forklane_fleet_alerts_total")},
        std::pair{"fleet_reroutes", delta("fleet-monitor", "forklane_fleet_reroutes_total")},
        std::pair{"fleet_waits", delta("fleet-monitor", "forklane_fleet_waits_total")},
        std::pair{"fleet_orders_done", delta("fleet-monitor", "forklane_fleet_orders_done_total")},
        std::pair{"routing_replans", delta("routing", "forklane_routing_replans_total")}}) {
    services_counted[key] = value ? json(*value) : json();
  }
  json extra = {{"submit_errors_by_code", json::object()},
                {"fault_errors_by_code", fault_errors},
                {"submit_codes", submit_codes},
                {"services_counted", services_counted},
                {"false_alert_examples", false_alert_texts},
                {"conflict_examples", conflict_texts},
                {"conflict_details", conflict_details},
                {"target", {{"fleet", target->fleet.str()}, {"gateway", target->gateway.str()},
                            {"map", target->map_path}, {"scenario", target->scenario_path}}}};
  for (const auto& [code, count] : submit_codes) {
    if (code != "200") extra["submit_errors_by_code"][code] = count;
  }
  if (!list_error.empty()) extra["orders_list_error"] = list_error;
  extra["ticker_one_max_forklift"] = fleet.IdAt(c.ticker_one_max_index);
  std::vector<ld::ServiceUsage> usage;
  for (const ld::ProcWatch& p : procs) {
    usage.push_back({p.name(), static_cast<int>(p.pid()), p.cpu_cores_peak(), p.cpu_cores_mean(), p.rss_mb_peak(),
                     p.rss_mb_first(), p.rss_mb_last(), p.rss_mb_at_mark(), p.rss_growth_after_mark_pct(),
                     p.cpu_series()});
  }
  const std::string report_path = absl::GetFlag(FLAGS_report);
  std::filesystem::path svg_path(report_path);
  svg_path.replace_extension(".svg");
  std::error_code error;
  if (std::filesystem::path(report_path).has_parent_path()) {
    std::filesystem::create_directories(std::filesystem::path(report_path).parent_path(), error);
  }
  bool written = true;
  {
    std::ofstream out(report_path);
    out << ld::ReportJson(scalars, measures, usage, extra.dump());
    written = written && static_cast<bool>(out);
  }
  {
    std::ofstream out(svg_path);
    out << ld::ReportSvg(absl::StrFormat("forklane-load: %d forklifts, %.0f s at time scale %g, %d orders", n, run_s,
                                         target->time_scale, submitter.ok()),
                         measures, usage, run_s + start_wall);
    written = written && static_cast<bool>(out);
  }
  if (!written) std::cerr << kProgram << ": cannot write " << report_path << " or " << svg_path.string() << std::endl;

  // Summary.
  for (const std::string& text : false_alert_texts) std::cerr << "false alert: " << text << "\n";
  for (const std::string& text : conflict_texts) std::cerr << "conflict: " << text << "\n";
  std::string cpu;
  for (const ld::ServiceUsage& u : usage) {
    absl::StrAppendFormat(&cpu, " %s=%.2fcores/%.0fMB", u.name, u.cpu_cores_peak, u.rss_mb_peak);
  }
  std::cout << absl::StrFormat(
                   "forklifts=%d duration_s=%.0f reports=%d report_handling_p99_ms=%s false_alerts=%d "
                   "dropped_streams=%d conflicts=%d orders_submitted=%d refused=%d orders_done=%d submit_p99_ms=%s "
                   "route_delivery_p99_ms=%s fault_to_route_p99_ms=%s routing_plan_p99_ms=%s orders_per_hour=%.0f\n"
                   "peak:%s\n",
                   n, run_s, c.reports.load(), Fmt(measures[0].summary.p99_ms), false_alerts, c.dropped_streams.load(),
                   checked.conflicts(), submitter.ok(), submitter.failed(), orders_done, Fmt(measures[1].summary.p99_ms),
                   Fmt(measures[2].summary.p99_ms), Fmt(measures[3].summary.p99_ms),
                   Fmt(scalars.contains("routing_plan_p99_ms") ? scalars["routing_plan_p99_ms"] : 0),
                   scalars["orders_per_hour"], cpu)
            << "report: " << report_path << "  picture: " << svg_path.string() << std::endl;
  const bool failed = false_alerts > 0 || c.dropped_streams > 0 || checked.conflicts() > 0 || submitter.failed() > 0;
  return failed ? 2 : 0;
}
