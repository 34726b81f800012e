// The concurrent order posting: every order once, a bounded window over the
// file order, the retries of the one-at-a-time launcher, cancellation; and
// the keep-alive client against a real cpp-httplib server.
#include "tools/warehouse/order_submitter.h"

#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "tests/testing/status_matchers.h"
#include "tests/testing/wait.h"
#include "tools/warehouse/ports.h"

namespace forklane::warehouse {
namespace {

using ::forklane::testing::IsOk;
using ::forklane::testing::StatusIs;

std::vector<OrderSpec> Orders(int n) {
  std::vector<OrderSpec> orders;
  for (int i = 0; i < n; ++i) orders.push_back({absl::StrCat("r", i), "L1", "U1"});
  return orders;
}

int IndexOf(const OrderSpec& order) {
  int i = -1;
  EXPECT_TRUE(absl::SimpleAtoi(order.request_id.substr(1), &i));
  return i;
}

SubmitOptions Fast(int connections) {
  SubmitOptions options;
  options.connections = connections;
  options.retry_pause = absl::Milliseconds(1);
  return options;
}

bool WaitDone(OrderSubmitter& submitter) {
  return ::forklane::testing::WaitUntil([&] { return submitter.Wait(absl::Milliseconds(100)); });
}

// A thread-safe fake gateway: records every attempt, and checks the window
// (when order i is sent, every order up to i - window has its answer).
class FakeGateway {
 public:
  explicit FakeGateway(int window) : window_(window) {}
  SubmitFn Connect() {
    return [this](const OrderSpec& order) -> absl::StatusOr<gateway::v1::Order> {
      const int i = IndexOf(order);
      {
        std::lock_guard<std::mutex> lock(mu_);
        for (int j = 0; j <= i - window_; ++j) {
          if (!answered_.count(j)) ++window_violations_;
        }
        ++attempts_[i];
        ++in_flight_;
        most_in_flight_ = std::max(most_in_flight_, in_flight_);
      }
      absl::StatusOr<gateway::v1::Order> reply = answer_ ? answer_(i, attempts_at(i)) : absl::StatusOr<gateway::v1::Order>(gateway::v1::Order());
      // Give the other workers a moment to overlap (not a wait for a result).
      absl::SleepFor(absl::Milliseconds(2));
      std::lock_guard<std::mutex> lock(mu_);
      --in_flight_;
      if (reply.ok() || reply.status().code() != absl::StatusCode::kUnavailable) answered_.insert(i);
      return reply;
    };
  }
  int attempts_at(int i) {
    std::lock_guard<std::mutex> lock(mu_);
    return attempts_[i];
  }
  std::function<absl::StatusOr<gateway::v1::Order>(int, int)> answer_;
  std::mutex mu_;
  std::map<int, int> attempts_;
  std::set<int> answered_;
  int in_flight_ = 0;
  int most_in_flight_ = 0;
  int window_violations_ = 0;
  const int window_;
};

TEST(OrderSubmitterTest, SubmitsEveryOrderOnceWithinTheWindow) {
  FakeGateway gateway(4);
  OrderSubmitter submitter(Orders(200), [&] { return gateway.Connect(); }, Fast(4));
  ASSERT_TRUE(WaitDone(submitter));
  EXPECT_EQ(submitter.submitted(), 200);
  ASSERT_EQ(gateway.attempts_.size(), 200u);
  for (const auto& [i, attempts] : gateway.attempts_) EXPECT_EQ(attempts, 1) << i;
  EXPECT_EQ(gateway.window_violations_, 0);
  EXPECT_GT(gateway.most_in_flight_, 1);
  EXPECT_LE(gateway.most_in_flight_, 4);
}

TEST(OrderSubmitterTest, OneConnectionKeepsTheFileOrderExactly) {
  FakeGateway gateway(1);
  OrderSubmitter submitter(Orders(30), [&] { return gateway.Connect(); }, Fast(1));
  ASSERT_TRUE(WaitDone(submitter));
  EXPECT_EQ(submitter.submitted(), 30);
  EXPECT_EQ(gateway.window_violations_, 0);
  EXPECT_EQ(gateway.most_in_flight_, 1);
}

TEST(OrderSubmitterTest, RetriesUnavailableAndStopsOnOtherErrors) {
  FakeGateway gateway(3);
  gateway.answer_ = [](int i, int attempt) -> absl::StatusOr<gateway::v1::Order> {
    if (i == 5 && attempt <= 2) return absl::UnavailableError("503");
    if (i == 7) return absl::InvalidArgumentError("POST /v1/orders r7: HTTP 400: unknown station");
    return gateway::v1::Order();
  };
  OrderSubmitter submitter(Orders(20), [&] { return gateway.Connect(); }, Fast(3));
  ASSERT_TRUE(WaitDone(submitter));
  const std::vector<absl::Status> statuses = submitter.statuses();
  EXPECT_THAT(statuses[5], IsOk());
  EXPECT_EQ(gateway.attempts_[5], 3);
  EXPECT_THAT(statuses[7], StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(gateway.attempts_[7], 1);
  EXPECT_EQ(submitter.submitted(), 19);
}

TEST(OrderSubmitterTest, GivesUpOnAnUnavailableGatewayAfterRetryFor) {
  FakeGateway gateway(2);
  gateway.answer_ = [](int, int) -> absl::StatusOr<gateway::v1::Order> { return absl::UnavailableError("503"); };
  SubmitOptions options = Fast(2);
  options.retry_for = absl::Milliseconds(30);
  OrderSubmitter submitter(Orders(3), [&] { return gateway.Connect(); }, options);
  ASSERT_TRUE(WaitDone(submitter));
  for (const absl::Status& s : submitter.statuses()) EXPECT_THAT(s, StatusIs(absl::StatusCode::kUnavailable));
  EXPECT_GT(gateway.attempts_[0], 1);
}

TEST(OrderSubmitterTest, CancelStopsRetriesAndMarksTheRest) {
  FakeGateway gateway(2);
  gateway.answer_ = [](int, int) -> absl::StatusOr<gateway::v1::Order> { return absl::UnavailableError("503"); };
  SubmitOptions options = Fast(2);
  options.retry_for = absl::Hours(1);
  OrderSubmitter submitter(Orders(10), [&] { return gateway.Connect(); }, options);
  ASSERT_TRUE(::forklane::testing::WaitUntil([&] { return gateway.attempts_at(0) > 0; }));
  EXPECT_FALSE(submitter.Wait(absl::Milliseconds(1)));
  submitter.Cancel();
  const std::vector<absl::Status> statuses = submitter.statuses();
  EXPECT_THAT(statuses[9], StatusIs(absl::StatusCode::kCancelled));
  EXPECT_EQ(submitter.submitted(), 0);
}

TEST(OrderSubmitterTest, KeepAliveClientPostsToARealServerConcurrently) {
  httplib::Server server;
  std::mutex mu;
  std::set<std::string> request_ids;
  std::atomic<int> in_flight{0}, most{0};
  server.Post("/v1/orders", [&](const httplib::Request& request, httplib::Response& response) {
    const int now = ++in_flight;
    int seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {
    }
    const nlohmann::json body = nlohmann::json::parse(request.body);
    const std::string id = body.at("request_id").get<std::string>();
    {
      std::lock_guard<std::mutex> lock(mu);
      request_ids.insert(id);
    }
    if (id == "r3") {
      response.status = 400;
      response.set_content(R"({"code": 3, "message": "bad station"})", "application/json");
    } else {
      response.set_content(absl::StrCat(R"({"id": "o-)", id, R"(", "requestId": ")", id, R"("})"),
                           "application/json");
    }
    absl::SleepFor(absl::Milliseconds(5));
    --in_flight;
  });
  const int port = server.bind_to_any_port("127.0.0.1");
  ASSERT_GT(port, 0);
  std::thread serving([&] { server.listen_after_bind(); });
  {
    OrderSubmitter submitter(Orders(60), [&] { return KeepAliveSubmitter("127.0.0.1", port); }, Fast(4));
    ASSERT_TRUE(WaitDone(submitter));
    EXPECT_EQ(submitter.submitted(), 59);
    EXPECT_THAT(submitter.statuses()[3], StatusIs(absl::StatusCode::kInvalidArgument));
  }
  server.stop();
  serving.join();
  EXPECT_EQ(request_ids.size(), 60u);
  EXPECT_GT(most.load(), 1);
}

}  // namespace
}  // namespace forklane::warehouse
