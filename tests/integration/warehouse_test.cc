// Integration tests of the whole warehouse: the real service binaries on
// loopback (tests/integration/warehouse.h), orders submitted through the
// gateway over REST and over gRPC, run to completion at 20x on the paper's
// scenario. They assert what a user relies on: every order done, no two
// executed trajectories in conflict (the independent checker), metrics that
// match what happened, documented errors, and a forklift killed mid-route
// whose order is finished by another with an operator alert.
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "forklane/gateway/v1/gateway_service.grpc.pb.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "tests/integration/warehouse.h"
#include "tests/integration/warehouse_fixture.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/wait.h"
#include "tests/testing/wait_serving.h"
#include "tools/warehouse/executed_plan.h"

namespace forklane::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST_F(WarehouseTest, PaperOrdersAreAllDoneWithoutConflictsAndTheMetricsAgree) {
  std::vector<std::string> ids;
  for (size_t i = 0; i < orders_.size(); ++i) ids.push_back(Submit(i));
  ASSERT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), orders_.size());
  // A retry, over REST or gRPC, returns the order made first and adds nothing.
  EXPECT_EQ(Submit(0), ids[0]);
  EXPECT_EQ(Submit(1), ids[1]);
  EXPECT_EQ(ListOrders().value("orders", nlohmann::json::array()).size(), orders_.size());

  const nlohmann::json list = WaitAllFinal();
  std::set<std::string> forklifts;
  for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) forklifts.insert(f.id);
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    EXPECT_EQ(o.value("state", ""), "ORDER_STATE_DONE") << o.dump();
    EXPECT_TRUE(forklifts.contains(o.value("forkliftId", ""))) << o.dump();
    EXPECT_THAT(StatesOf(o), ::testing::ElementsAre("ORDER_STATE_QUEUED", "ORDER_STATE_ASSIGNED",
                                               "ORDER_STATE_IN_PROGRESS", "ORDER_STATE_DONE"))
        << o.dump();
  }

  plan::Plan executed;
  const check::CheckReport report = CheckExecuted(&executed);
  EXPECT_EQ(report.conflicts(), 0);
  EXPECT_TRUE(report.ok()) << (report.problems.empty() ? "" : report.problems.front().message);
  ASSERT_EQ(executed.forklifts.size(), forklifts.size());
  for (const plan::ForkliftPlan& f : executed.forklifts) EXPECT_GT(f.waypoints.size(), 1u) << f.id << " never moved";

  const double n = static_cast<double>(orders_.size());
  const std::string allocation = ScrapeMetrics(warehouse_->metrics_port("allocation"));
  EXPECT_EQ(Sample(allocation, "forklane_allocation_orders_submitted_total"), n);
  EXPECT_EQ(Sample(allocation, "forklane_allocation_orders_completed_total"), n);
  EXPECT_EQ(Sample(allocation, "forklane_allocation_orders{state=\"done\"}"), n);
  EXPECT_EQ(Sample(allocation, "forklane_allocation_dispatches_total{outcome=\"dispatched\"}"), n);
  EXPECT_EQ(Sample(allocation, "forklane_allocation_reassignments_total"), 0);
  const std::string fleet = ScrapeMetrics(warehouse_->metrics_port("fleet"));
  EXPECT_EQ(Sample(fleet, "forklane_fleet_orders_done_total"), n);
  EXPECT_EQ(Sample(fleet, "forklane_fleet_alerts_total"), 0);
  const std::string gateway = ScrapeMetrics(warehouse_->metrics_port("gateway"));
  EXPECT_EQ(Sample(gateway, "forklane_gateway_http_requests_total{code=\"200\",method=\"POST\",route=\"/v1/orders\"}"),
            n / 2 + 1);  // the REST half, and the retry above
  const std::string routing = ScrapeMetrics(warehouse_->metrics_port("routing"));
  EXPECT_GE(Sample(routing, "forklane_routing_plans_total{outcome=\"feasible\"}"), n);
  // Every route the monitor sent (missions, returns home, reroutes) reached a forklift.
  std::vector<std::pair<std::string, std::string>> scraped = {
      {"allocation", allocation}, {"fleet", fleet}, {"gateway", gateway}, {"routing", routing}};
  double routes_received = 0;
  for (const plan::ForkliftTasks& f : warehouse_->scenario().forklifts) {
    const std::string text = ScrapeMetrics(warehouse_->metrics_port("forklift-" + f.id));
    EXPECT_EQ(Sample(text, "forklane_forklift_connected"), 1) << f.id;
    EXPECT_GE(Sample(text, "forklane_forklift_routes_received_total"), 1) << f.id;
    routes_received += Sample(text, "forklane_forklift_routes_received_total");
    scraped.emplace_back("forklift-" + f.id, text);
  }
  EXPECT_EQ(routes_received, Sample(allocation, "forklane_allocation_dispatches_total{outcome=\"dispatched\"}") +
                                 Sample(allocation, "forklane_allocation_depot_returns_total") +
                                 Sample(fleet, "forklane_fleet_reroutes_total"));
  for (const auto& [name, text] : scraped) {
    const CommandResult lint = PromtoolCheckMetrics(FL_PROMTOOL, text, absl::StrCat(FL_BINARY_DIR, "/integration-", name, ".prom"));
    EXPECT_EQ(lint.exit_code, 0) << name << ": " << lint.output;
  }
  for (const std::string& address :
       {warehouse_->routing(), warehouse_->allocation(), warehouse_->fleet(), warehouse_->gateway_grpc()}) {
    EXPECT_TRUE(WaitServing(address)) << address;  // still serving
  }
}

TEST_F(WarehouseTest, KilledForkliftsOrderIsDoneByAnotherAndTheOperatorAlerted) {
  // Listen to the gateway's event stream the whole time.
  std::mutex mu;
  std::string events;
  std::atomic<bool> stop{false};
  std::atomic<bool> subscribed{false};
  httplib::Client sse("127.0.0.1", warehouse_->gateway_http_port());
  sse.set_read_timeout(300, 0);
  std::thread listener([&] {
    sse.Get(
        "/v1/events",
        [&](const httplib::Response&) {
          subscribed = true;  // the gateway sends the headers once the stream follows its events
          return true;
        },
        [&](const char* data, size_t size) {
          std::lock_guard<std::mutex> lock(mu);
          events.append(data, size);
          return !stop.load();
        });
  });
  // However the test ends, the listener is stopped and joined.
  struct Joiner {
    std::atomic<bool>& stop;
    httplib::Client& sse;
    std::thread& listener;
    ~Joiner() {
      stop = true;
      sse.stop();
      if (listener.joinable()) listener.join();
    }
  } joiner{stop, sse, listener};
  // Subscribed before anything happens.
  ASSERT_TRUE(WaitUntil([&] { return subscribed.load(); })) << "the event stream never answered";
  for (size_t i = 0; i < orders_.size(); ++i) ASSERT_FALSE(Submit(i).empty());

  // Wait for an order in progress and kill its forklift on the way.
  std::string victim, victim_order;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (victim.empty() && std::chrono::steady_clock::now() < end) {
    for (const nlohmann::json& o : ListOrders().value("orders", nlohmann::json::array())) {
      if (o.value("state", "") == "ORDER_STATE_IN_PROGRESS") {
        victim = o.value("forkliftId", "");
        victim_order = o.value("id", "");
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_FALSE(victim.empty()) << "no order ever went in progress";
  // 10 warehouse seconds down the road: it has reported that long since.
  ASSERT_TRUE(WaitReportedAt(victim, warehouse_->Now() + 10.0)) << victim << " stopped reporting";
  warehouse_->KillForklift(victim);

  // The monitor takes it out of service, lists its wreck where it stopped
  // and gives its order back to allocation.
  const std::string wreck = WaitWreckOf(victim);
  ASSERT_FALSE(wreck.empty()) << "no wreck listed for " << victim << ": " << Faults().dump();
  const auto victim_history = [&] {
    for (const nlohmann::json& o : ListOrders().value("orders", nlohmann::json::array())) {
      if (o.value("id", "") == victim_order) return StatesOf(o);
    }
    return std::vector<std::string>();
  };
  ASSERT_TRUE(WaitUntil([&] { return victim_history().size() >= 4; })) << victim_order << " never given back";
  // The wreck stands in the way while the others work on, until the victim's
  // order is assigned again or 60 warehouse seconds have passed. Then the
  // operator tows it away: where it died decides which orders it cuts off
  // (on the west aisle south of W-21 it closes the one way out of rack row
  // D), and those can only be served once it is gone.
  const double requeued_s = warehouse_->Now();
  WaitUntil([&] { return victim_history().size() >= 5 || warehouse_->Now() >= requeued_s + 60.0; },
            kWaitLimit, absl::Milliseconds(100));
  Clear(wreck);

  const nlohmann::json list = WaitAllFinal();
  for (const nlohmann::json& o : list.value("orders", nlohmann::json::array())) {
    EXPECT_EQ(o.value("state", ""), "ORDER_STATE_DONE") << o.dump();
    EXPECT_NE(o.value("forkliftId", ""), victim) << o.dump();
    if (o.value("id", "") != victim_order) continue;
    std::vector<std::string> states;
    for (const nlohmann::json& e : o.value("history", nlohmann::json::array())) states.push_back(e.value("state", ""));
    EXPECT_THAT(states, ::testing::ElementsAre("ORDER_STATE_QUEUED", "ORDER_STATE_ASSIGNED",
                                               "ORDER_STATE_IN_PROGRESS", "ORDER_STATE_QUEUED",
                                               "ORDER_STATE_ASSIGNED", "ORDER_STATE_IN_PROGRESS",
                                               "ORDER_STATE_DONE"))
        << o.dump();
  }
  const check::CheckReport report = CheckExecuted();
  EXPECT_EQ(report.conflicts(), 0) << (report.problems.empty() ? "" : report.problems.front().message);

  const std::string allocation = ScrapeMetrics(warehouse_->metrics_port("allocation"));
  EXPECT_GE(Sample(allocation, "forklane_allocation_reassignments_total"), 1);
  EXPECT_EQ(Sample(allocation, "forklane_allocation_orders_completed_total"), static_cast<double>(orders_.size()));
  EXPECT_EQ(Sample(ScrapeMetrics(warehouse_->metrics_port("fleet")), "forklane_fleet_alerts_total"), 1);

  stop = true;
  http_->Post("/v1/orders", "{}", "application/json");  // one more event, so that the listener wakes up
  sse.stop();
  listener.join();
  std::lock_guard<std::mutex> lock(mu);
  EXPECT_THAT(events, HasSubstr("event: alert"));
  EXPECT_THAT(events, HasSubstr(absl::StrCat("forklift ", victim, " out of service")));
  EXPECT_THAT(events, HasSubstr("event: order"));
}

// The documented errors of docs/api.md, from the real binaries, over both
// front doors; nothing is half-applied.
TEST_F(WarehouseTest, BadRequestsGetTheirDocumentedErrorsAndChangeNothing) {
  struct Case {
    std::string what, method, path, body;
    int http;
    int grpc_code;
  };
  const std::vector<Case> cases = {
      {"malformed JSON", "POST", "/v1/orders", "{\"pickup_station\": ", 400, 3},
      {"unknown field", "POST", "/v1/orders", R"({"pickup_station": "A-01", "dropoff_station": "dock-1", "colour": 1})",
       400, 3},
      {"unknown station", "POST", "/v1/orders",
       R"({"pickup_station": "A-01", "dropoff_station": "dock-9", "request_id": "bad-1"})", 404, 5},
      {"pickup not a loading station", "POST", "/v1/orders",
       R"({"pickup_station": "dock-1", "dropoff_station": "dock-2", "request_id": "bad-2"})", 400, 3},
      {"too many pallets", "POST", "/v1/orders",
       R"({"pickup_station": "A-01", "dropoff_station": "dock-1", "pallets": 101, "request_id": "bad-3"})", 400, 3},
      {"unknown order", "GET", "/v1/orders/o-999", "", 404, 5},
      {"unknown order cancelled", "POST", "/v1/orders/o-999:cancel", "", 404, 5},
      {"bad state filter", "GET", "/v1/orders?state=DONE", "", 400, 3},
      {"unknown query parameter", "GET", "/v1/orders?colour=red", "", 400, 3},
      {"malformed fleet-size item", "GET", "/v1/fleet-size?orders=A-01", "", 400, 3},
      {"unknown path", "GET", "/v1/ordrs", "", 404, 5},
  };
  for (const Case& c : cases) {
    httplib::Result res = c.method == "GET" ? http_->Get(c.path) : http_->Post(c.path, c.body, "application/json");
    ASSERT_TRUE(res) << c.what;
    EXPECT_EQ(res->status, c.http) << c.what << ": " << res->body;
    const nlohmann::json error = nlohmann::json::parse(res->body, nullptr, false);
    EXPECT_EQ(error.value("code", -1), c.grpc_code) << c.what << ": " << res->body;
    EXPECT_FALSE(error.value("message", "").empty()) << c.what;
  }
  // A request_id reused with other content is a conflict, and the first order stays as it was.
  const std::string id = Submit(0);
  const nlohmann::json other = {{"pickup_station", "B-01"}, {"dropoff_station", "dock-3"},
                                {"request_id", orders_[0].request_id}};
  httplib::Result reused = http_->Post("/v1/orders", other.dump(), "application/json");
  ASSERT_TRUE(reused);
  EXPECT_EQ(reused->status, 409) << reused->body;

  // The same mistakes over gRPC carry the same codes.
  gateway_v1::SubmitOrderRequest unknown;
  unknown.set_pickup_station("A-01");
  unknown.set_dropoff_station("dock-9");
  unknown.set_request_id("bad-grpc-1");
  gateway_v1::Order reply;
  EXPECT_EQ(gateway_->SubmitOrder(Ctx().get(), unknown, &reply).error_code(), grpc::StatusCode::NOT_FOUND);
  gateway_v1::SubmitOrderRequest no_key = unknown;
  no_key.set_dropoff_station("dock-1");
  no_key.clear_request_id();
  EXPECT_EQ(gateway_->SubmitOrder(Ctx().get(), no_key, &reply).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  gateway_v1::GetOrderRequest missing;
  missing.set_id("o-999");
  EXPECT_EQ(gateway_->GetOrder(Ctx().get(), missing, &reply).error_code(), grpc::StatusCode::NOT_FOUND);

  // Exactly one order exists: the good one, unchanged.
  const nlohmann::json orders = ListOrders().value("orders", nlohmann::json::array());
  ASSERT_EQ(orders.size(), 1u) << orders.dump();
  EXPECT_EQ(orders[0].value("id", ""), id);
  EXPECT_EQ(orders[0].value("pickupStation", ""), orders_[0].pickup);
  const std::string allocation = ScrapeMetrics(warehouse_->metrics_port("allocation"));
  EXPECT_EQ(Sample(allocation, "forklane_allocation_orders_submitted_total"), 1);
}

}  // namespace
}  // namespace forklane::testing
