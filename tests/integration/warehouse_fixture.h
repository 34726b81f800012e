// The fixture of the whole-warehouse integration tests: the real binaries
// started on loopback (warehouse.h) with the paper's scenario, clients of the
// gateway's REST and gRPC doors and of the fleet monitor, and the helpers
// the tests share (submitting the paper orders, waiting until they are
// final, checking the executed trajectories, reading metrics). A subclass
// may change the warehouse's options (Configure) before it starts.
#ifndef FORKLANE_TESTS_INTEGRATION_WAREHOUSE_FIXTURE_H_
#define FORKLANE_TESTS_INTEGRATION_WAREHOUSE_FIXTURE_H_

#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "core/plan/plan_json.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/gateway/v1/gateway_service.grpc.pb.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "tests/integration/warehouse.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/wait.h"
#include "tools/warehouse/executed_plan.h"

namespace forklane::testing {

namespace fleet_v1 = ::forklane::fleet::v1;
namespace gateway_v1 = ::forklane::gateway::v1;

inline constexpr auto kRunLimit = std::chrono::seconds(240);  // wall time for the 12 paper orders

inline std::unique_ptr<grpc::ClientContext> Ctx() {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(kWaitLimit));
  return ctx;
}

// The value of a sample `name{labels}` (or `name` without labels) in an
// exposition; -1 when absent.
inline double Sample(const std::string& text, const std::string& series) {
  const std::string key = series + " ";
  for (size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    if (at == 0 || text[at - 1] == '\n') return std::stod(text.substr(at + key.size()));
  }
  return -1;
}

struct Order {
  std::string pickup, dropoff, request_id;
};

class WarehouseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    WarehouseOptions options;
    options.map_path = absl::StrCat(FL_SOURCE_DIR, "/sim/scenarios/paper-warehouse.json");
    options.scenario_path = absl::StrCat(FL_SOURCE_DIR, "/sim/scenarios/paper-orders.json");
    options.log_dir = absl::StrCat(FL_BINARY_DIR, "/integration-", test);
    Configure(options);
    warehouse_ = std::make_unique<Warehouse>(options);
    std::string error;
    ASSERT_TRUE(warehouse_->Start(&error)) << error;
    http_ = std::make_unique<httplib::Client>("127.0.0.1", warehouse_->gateway_http_port());
    http_->set_read_timeout(absl::ToChronoSeconds(kWaitLimit));
    gateway_ = gateway_v1::Gateway::NewStub(
        grpc::CreateChannel(warehouse_->gateway_grpc(), grpc::InsecureChannelCredentials()));
    fleet_ = fleet_v1::FleetMonitor::NewStub(
        grpc::CreateChannel(warehouse_->fleet(), grpc::InsecureChannelCredentials()));
    for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) {
      for (const plan::TransportTask& t : f.tasks) orders_.push_back({t.pickup_station, t.dropoff_station, "paper-" + t.id});
    }
    ASSERT_EQ(orders_.size(), 12u);
  }

  // Changes the options before the warehouse starts (the default keeps them).
  virtual void Configure(WarehouseOptions&) {}

  void TearDown() override {
    if (HasFailure() && warehouse_ != nullptr) std::cerr << warehouse_->LogTails();
  }

  // Submits order `i`: even ones over REST, odd ones over the gateway's gRPC.
  std::string Submit(size_t i) {
    const Order& o = orders_[i];
    if (i % 2 == 0) {
      const nlohmann::json body = {{"pickup_station", o.pickup}, {"dropoff_station", o.dropoff},
                                   {"pallets", 1}, {"request_id", o.request_id}};
      httplib::Result res = http_->Post("/v1/orders", body.dump(), "application/json");
      EXPECT_TRUE(res);
      if (!res) return "";
      EXPECT_EQ(res->status, 200) << res->body;
      return nlohmann::json::parse(res->body).value("id", "");
    }
    gateway_v1::SubmitOrderRequest request;
    request.set_pickup_station(o.pickup);
    request.set_dropoff_station(o.dropoff);
    request.set_pallets(1);
    request.set_request_id(o.request_id);
    gateway_v1::Order reply;
    const grpc::Status s = gateway_->SubmitOrder(Ctx().get(), request, &reply);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return reply.id();
  }

  // The fleet monitor's status of forklift `id`; nullopt when it does not list it.
  std::optional<fleet_v1::ForkliftStatus> Status(const std::string& id) {
    fleet_v1::ListForkliftsResponse list;
    if (!fleet_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok()) return std::nullopt;
    for (const fleet_v1::ForkliftStatus& f : list.forklifts()) {
      if (f.forklift_id() == id) return f;
    }
    return std::nullopt;
  }
  // Waits until the monitor has a report from forklift `id` at or after
  // warehouse time `time_s`: the forklift has run that far on the warehouse
  // clock, however slowly a loaded machine let it.
  bool WaitReportedAt(const std::string& id, double time_s) {
    return WaitUntil([&] {
      const std::optional<fleet_v1::ForkliftStatus> f = Status(id);
      return f.has_value() && f->last_report_s() >= time_s;
    });
  }

  // POST /v1/faults/{id}:clear (the operator ends a fault, tows a wreck).
  void Clear(const std::string& id) {
    httplib::Result res = http_->Post(absl::StrCat("/v1/faults/", id, ":clear"), "{}", "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << res->body;
  }
  nlohmann::json Faults() {
    httplib::Result res = http_->Get("/v1/faults");
    if (!res || res->status != 200) return nlohmann::json::object();
    return nlohmann::json::parse(res->body);
  }
  // Waits until the monitor lists the wreck of forklift `id` where it
  // stopped; its fault's id, empty if it never does.
  std::string WaitWreckOf(const std::string& id) {
    std::string wreck;
    WaitUntil(
        [&] {
          for (const nlohmann::json& f : Faults().value("faults", nlohmann::json::array())) {
            if (f.value("forkliftId", "") == id && f.contains("position")) wreck = f.value("id", "");
          }
          return !wreck.empty();
        },
        kWaitLimit, absl::Milliseconds(50));
    return wreck;
  }
  // The states an order went through, oldest first.
  static std::vector<std::string> StatesOf(const nlohmann::json& order) {
    std::vector<std::string> states;
    for (const nlohmann::json& e : order.value("history", nlohmann::json::array())) states.push_back(e.value("state", ""));
    return states;
  }

  nlohmann::json ListOrders() {
    httplib::Result res = http_->Get("/v1/orders");
    if (!res || res->status != 200) return nlohmann::json::object();
    return nlohmann::json::parse(res->body);
  }

  // Waits until every order is final; returns the last listing.
  nlohmann::json WaitAllFinal() {
    const auto end = std::chrono::steady_clock::now() + kRunLimit;
    nlohmann::json list;
    while (std::chrono::steady_clock::now() < end) {
      list = ListOrders();
      const nlohmann::json orders = list.value("orders", nlohmann::json::array());
      size_t final = 0;
      for (const nlohmann::json& o : orders) {
        const std::string state = o.value("state", "");
        final += state == "ORDER_STATE_DONE" || state == "ORDER_STATE_FAILED" || state == "ORDER_STATE_CANCELLED";
      }
      if (orders.size() == orders_.size() && final == orders.size()) return list;
      EXPECT_THAT(warehouse_->Exited(), ::testing::IsEmpty()) << "a process died";
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    ADD_FAILURE() << "orders not all final after " << kRunLimit.count() << " s: " << list.dump();
    return list;
  }

  // The executed trajectories, checked by the independent conflict checker
  // with routing's motion model and safety margin. Taken once every forklift
  // in service is parked again (back at its depot): an open last visit then
  // really is a parked forklift, not one whose departure is still unreported.
  check::CheckReport CheckExecuted(plan::Plan* plan_out = nullptr) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < end) {
      httplib::Result res = http_->Get("/v1/fleet");
      bool parked = res && res->status == 200;
      if (parked) {
        for (const nlohmann::json& f : nlohmann::json::parse(res->body).value("forklifts", nlohmann::json::array())) {
          const std::string state = f.value("state", "");
          parked = parked && (state == "FORKLIFT_STATE_IDLE" || state == "FORKLIFT_STATE_OUT_OF_SERVICE");
        }
      }
      if (parked) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    fleet_v1::GetTrajectoriesResponse trajectories;
    const grpc::Status s = fleet_->GetTrajectories(Ctx().get(), fleet_v1::GetTrajectoriesRequest(), &trajectories);
    EXPECT_TRUE(s.ok()) << s.error_message();
    std::map<std::string, std::optional<double>> headings;
    for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) headings[f.id] = f.heading_deg;
    const warehouse::ExecutedPlan executed = warehouse::PlanFromTrajectories(trajectories, warehouse_->map(), headings);
    map::MotionModel motion;
    motion.safety_margin_seconds = warehouse_->options().margin_s;  // routing's --margin
    if (plan_out != nullptr) *plan_out = executed.plan;
    // Beside the services' logs, for a look at what a failed check found.
    std::ofstream(absl::StrCat(warehouse_->options().log_dir, "/executed-plan.json")) << plan::PlanToJson(executed.plan);
    return warehouse::CheckExecutedPlan(warehouse_->map(),
                                        warehouse::ExecutedCheckMotion(motion, warehouse_->options().physical),
                                        executed);
  }

  std::unique_ptr<Warehouse> warehouse_;
  std::unique_ptr<httplib::Client> http_;
  std::unique_ptr<gateway_v1::Gateway::Stub> gateway_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> fleet_;
  std::vector<Order> orders_;
};

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_INTEGRATION_WAREHOUSE_FIXTURE_H_
