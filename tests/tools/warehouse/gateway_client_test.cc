// The gateway's REST client against a fake gateway (cpp-httplib in-process):
// canonical proto JSON in both field-name styles, error replies, 503.
#include "tools/warehouse/gateway_client.h"

#include <chrono>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "tests/testing/socket_options.h"
#include "tests/testing/status_matchers.h"

namespace forklane::warehouse {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;
using ::testing::HasSubstr;

// Serves canned replies on a free loopback port while it lives.
class FakeGateway {
 public:
  FakeGateway() {
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~FakeGateway() {
    server_.stop();
    thread_.join();
  }
  httplib::Server& server() { return server_; }
  int port() const { return port_; }

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
};

const OrderSpec kOrder{"paper-orders-F1-T1", "D-05", "dock-2"};

TEST(GatewayClientTest, SubmitOrderPostsTheFourFields) {
  const nlohmann::json body = nlohmann::json::parse(SubmitOrderJson(kOrder));
  EXPECT_EQ(body, nlohmann::json::parse(R"({"pickup_station": "D-05", "dropoff_station": "dock-2",
                                            "pallets": 1, "request_id": "paper-orders-F1-T1"})"));
}

TEST(GatewayClientTest, SubmitOrderReadsTheCreatedOrder) {
  FakeGateway fake;
  std::string posted;
  fake.server().Post("/v1/orders", [&](const httplib::Request& req, httplib::Response& res) {
    posted = req.body;
    res.set_content(R"({"id": "o-1", "requestId": "paper-orders-F1-T1", "state": "ORDER_STATE_QUEUED",
                        "createdTime": 2.5, "someNewField": true})",
                    "application/json");
  });
  const absl::StatusOr<gateway::v1::Order> order = GatewayClient("127.0.0.1", fake.port()).SubmitOrder(kOrder);
  ASSERT_THAT(order, IsOk());
  EXPECT_EQ(order->id(), "o-1");
  EXPECT_EQ(order->state(), allocation::v1::ORDER_STATE_QUEUED);
  EXPECT_EQ(order->created_time(), 2.5);
  EXPECT_EQ(posted, SubmitOrderJson(kOrder));
}

// A POST's headers and body go out in two writes: with Nagle's algorithm
// the body waited for the gateway's delayed ACK (forklane-load measured order
// submission p50 45 ms at 12 orders/s). The client's end of the connection,
// looked up while the fake gateway answers, has TCP_NODELAY.
TEST(GatewayClientTest, RequestsGoOutWithoutNagleDelay) {
  FakeGateway fake;
  std::optional<bool> nodelay;
  fake.server().Post("/v1/orders", [&](const httplib::Request& req, httplib::Response& res) {
    nodelay = forklane::testing::TcpNoDelayOf(req.remote_port, fake.port());
    res.set_content(R"({"id": "o-1", "requestId": "paper-orders-F1-T1", "state": "ORDER_STATE_QUEUED"})",
                    "application/json");
  });
  ASSERT_THAT(GatewayClient("127.0.0.1", fake.port()).SubmitOrder(kOrder), IsOk());
  ASSERT_TRUE(nodelay.has_value()) << "the client's end of the connection was not found";
  EXPECT_TRUE(*nodelay);
}

TEST(GatewayClientTest, ServiceUnavailableIsUnavailable) {
  FakeGateway fake;
  fake.server().Post("/v1/orders", [](const httplib::Request&, httplib::Response& res) {
    res.status = 503;
    res.set_content(R"({"code": 14, "message": "task allocation does not answer", "details": []})",
                    "application/json");
  });
  EXPECT_THAT(GatewayClient("127.0.0.1", fake.port()).SubmitOrder(kOrder),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("HTTP 503: task allocation does not answer")));
}

TEST(GatewayClientTest, NoGatewayIsUnavailable) {
  int port = 0;
  {
    FakeGateway gone;
    port = gone.port();
  }
  EXPECT_THAT(GatewayClient("127.0.0.1", port).SubmitOrder(kOrder), StatusIs(absl::StatusCode::kUnavailable));
}

TEST(GatewayClientTest, BadRequestKeepsTheGatewaysMessage) {
  FakeGateway fake;
  fake.server().Post("/v1/orders", [](const httplib::Request&, httplib::Response& res) {
    res.status = 400;
    res.set_content(R"({"code": 3, "message": "pickup_station 'A-99': unknown station"})", "application/json");
  });
  EXPECT_THAT(GatewayClient("127.0.0.1", fake.port()).SubmitOrder(kOrder),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("POST /v1/orders paper-orders-F1-T1: HTTP 400: pickup_station 'A-99'")));
}

TEST(GatewayClientTest, ListOrdersAcceptsBothFieldNameStyles) {
  FakeGateway fake;
  fake.server().Get("/v1/orders", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"orders": [
        {"id": "o-1", "forkliftId": "F2", "state": "ORDER_STATE_DONE",
         "history": [{"state": "ORDER_STATE_QUEUED", "time": 1}, {"state": "ORDER_STATE_DONE", "time": 99.5}]},
        {"id": "o-2", "forklift_id": "F3", "state": 3, "created_time": 4}]})",
                    "application/json");
  });
  const absl::StatusOr<std::vector<gateway::v1::Order>> orders = GatewayClient("127.0.0.1", fake.port()).ListOrders();
  ASSERT_THAT(orders, IsOk());
  ASSERT_EQ(orders->size(), 2u);
  EXPECT_EQ((*orders)[0].forklift_id(), "F2");
  ASSERT_EQ((*orders)[0].history_size(), 2);
  EXPECT_EQ((*orders)[0].history(1).time(), 99.5);
  EXPECT_EQ((*orders)[1].forklift_id(), "F3");
  EXPECT_EQ((*orders)[1].state(), allocation::v1::ORDER_STATE_IN_PROGRESS);
}

TEST(GatewayClientTest, ListOrdersFollowsThePageTokensToTheEnd) {
  FakeGateway fake;
  std::vector<std::string> asked;
  fake.server().Get("/v1/orders", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string token = req.has_param("page_token") ? req.get_param_value("page_token") : "";
    asked.push_back(req.get_param_value("page_size") + "/" + token + "/" + req.get_param_value("state"));
    if (token.empty()) {
      res.set_content(R"({"orders": [{"id": "o-1"}, {"id": "o-2"}], "nextPageToken": "t2"})", "application/json");
    } else if (token == "t2") {
      res.set_content(R"({"orders": [{"id": "o-3"}], "next_page_token": "t3"})", "application/json");
    } else {
      res.set_content(R"({"orders": [{"id": "o-4"}]})", "application/json");
    }
  });
  const absl::StatusOr<std::vector<gateway::v1::Order>> orders =
      GatewayClient("127.0.0.1", fake.port()).ListOrders(allocation::v1::ORDER_STATE_DONE);
  ASSERT_THAT(orders, IsOk());
  ASSERT_EQ(orders->size(), 4u);
  EXPECT_EQ((*orders)[3].id(), "o-4");
  EXPECT_THAT(asked, ::testing::ElementsAre("1000//ORDER_STATE_DONE", "1000/t2/ORDER_STATE_DONE",
                                            "1000/t3/ORDER_STATE_DONE"));
}

TEST(GatewayClientTest, ListOrdersRefusesAnEmptyPageThatIsNotTheLast) {
  FakeGateway fake;
  fake.server().Get("/v1/orders", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"nextPageToken": "again"})", "application/json");
  });
  EXPECT_THAT(GatewayClient("127.0.0.1", fake.port()).ListOrders(),
              StatusIs(absl::StatusCode::kInternal, HasSubstr("empty page")));
}

TEST(GatewayClientTest, CountOrdersReadsTheCounts) {
  FakeGateway fake;
  fake.server().Get("/v1/orders:count", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"total": 12, "inProgress": 5, "done": 6, "queued": 1})", "application/json");
  });
  const absl::StatusOr<gateway::v1::OrderCounts> counts = GatewayClient("127.0.0.1", fake.port()).CountOrders();
  ASSERT_THAT(counts, IsOk());
  EXPECT_EQ(counts->total(), 12);
  EXPECT_EQ(counts->in_progress(), 5);
  EXPECT_EQ(counts->done(), 6);
  EXPECT_EQ(counts->queued(), 1);
}

TEST(GatewayClientTest, GetFleetReadsTheForklifts) {
  FakeGateway fake;
  std::string view;  // the launcher asks for the states, not the routes
  fake.server().Get("/v1/fleet", [&view](const httplib::Request& req, httplib::Response& res) {
    view = req.get_param_value("view");
    res.set_content(R"({"forklifts": [{"id": "F1", "state": "FORKLIFT_STATE_MOVING", "lastNode": "W-09"}]})",
                    "application/json");
  });
  const absl::StatusOr<gateway::v1::Fleet> fleet = GatewayClient("127.0.0.1", fake.port()).GetFleet();
  ASSERT_THAT(fleet, IsOk());
  ASSERT_EQ(fleet->forklifts_size(), 1);
  EXPECT_EQ(fleet->forklifts(0).state(), fleet::v1::FORKLIFT_STATE_MOVING);
  EXPECT_EQ(fleet->forklifts(0).last_node(), "W-09");
  EXPECT_EQ(view, "FORKLIFT_STATUS_VIEW_BASIC");
}

TEST(GatewayClientTest, MalformedReplyIsAnError) {
  FakeGateway fake;
  fake.server().Get("/v1/fleet", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("<html>not json</html>", "text/html");
  });
  EXPECT_THAT(GatewayClient("127.0.0.1", fake.port()).GetFleet(),
              StatusIs(absl::StatusCode::kInternal, HasSubstr("GET /v1/fleet: unreadable reply")));
}

TEST(GatewayClientTest, HttpStatusesMapToCodes) {
  EXPECT_EQ(HttpStatusToCode(400), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(HttpStatusToCode(404), absl::StatusCode::kNotFound);
  EXPECT_EQ(HttpStatusToCode(409), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(HttpStatusToCode(503), absl::StatusCode::kUnavailable);
  EXPECT_EQ(HttpStatusToCode(429), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(HttpStatusToCode(500), absl::StatusCode::kInternal);
}

TEST(GatewayClientTest, ErrorBodysGrpcCodeWins) {
  EXPECT_THAT(HttpError("POST /v1/orders/o-1:cancel", 400,
                        R"({"code": 9, "message": "order 'o-1' is in progress", "details": []})"),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("HTTP 400: order 'o-1' is in progress")));
}

TEST(GatewayClientTest, NonJsonErrorBodyIsQuotedAsIs) {
  EXPECT_THAT(HttpError("GET /x", 502, "Bad Gateway"),
              StatusIs(absl::StatusCode::kInternal, HasSubstr("GET /x: HTTP 502: Bad Gateway")));
}

TEST(GatewayClientTest, MetricsPageIsReadAsText) {
  FakeGateway fake;
  fake.server().Get("/metrics", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("forklane_x 1\n", "text/plain");
  });
  EXPECT_THAT(HttpGetText("127.0.0.1", fake.port(), "/metrics"), IsOk());
  EXPECT_EQ(*HttpGetText("127.0.0.1", fake.port(), "/metrics"), "forklane_x 1\n");
  EXPECT_THAT(HttpGetText("127.0.0.1", fake.port(), "/nothing"), StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace forklane::warehouse
