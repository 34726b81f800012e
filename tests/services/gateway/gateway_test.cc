// The gateway end to end, in-process on loopback: real routing, task
// allocation (':memory:' orders) and fleet-monitor servers behind a real
// gateway (its gRPC server and its REST server), driven over REST with an
// httplib client and over gRPC with the generated stub. Covers every REST
// route and its documented errors, idempotency, the JSON mapping, the SSE
// event stream (order and alert frames, resumption), the HTTP metrics
// (promtool's lint and values), an unreachable backend, and the
// forklane-gateway binary (flags, health, SIGTERM). The fault-injection
// routes and the fleet's battery are tested against a small recording fleet
// monitor (a real gRPC server on loopback), which checks the gateway's
// forwarding in isolation.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "services/allocation/allocation_service.h"
#include "services/allocation/order_store.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/fleet_monitor/fleet_monitor_service.h"
#include "services/gateway/event_hub.h"
#include "services/gateway/gateway_service.h"
#include "services/gateway/rest_server.h"
#include "services/routing/routing_service.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/forklift_link.h"
#include "tests/testing/free_port.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/process.h"
#include "tests/testing/socket_options.h"
#include "tests/testing/wait.h"
#include "tests/testing/wait_serving.h"

namespace forklane::services::gateway {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;
using Json = nlohmann::json;
namespace allocation_v1 = ::forklane::allocation::v1;
namespace common_v1 = ::forklane::common::v1;
namespace fleet_v1 = ::forklane::fleet::v1;
namespace gateway_v1 = ::forklane::gateway::v1;
namespace routing_v1 = ::forklane::routing::v1;

// The body of a REST reply as JSON (null when there is none or it is not JSON).
Json BodyOf(const httplib::Result& res) {
  if (!res) return Json();
  Json json = Json::parse(res->body, nullptr, false);
  return json.is_discarded() ? Json() : json;
}

std::string OrderBody(const std::string& pickup, const std::string& dropoff, int pallets,
                      const std::string& request_id = "") {
  Json body = {{"pickupStation", pickup}, {"dropoffStation", dropoff}, {"pallets", pallets}};
  if (!request_id.empty()) body["requestId"] = request_id;
  return body.dump();
}

// Sends `request` as is to 127.0.0.1:`port` and reads until the server
// closes the connection (or it sends nothing for kWaitLimit).
// A socket connected to `port` on loopback, its reads bounded by the wait
// limit; -1 when it cannot connect.
int ConnectLoopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  timeval timeout{static_cast<time_t>(absl::ToInt64Seconds(forklane::testing::kWaitLimit)), 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

std::string RawHttp(int port, const std::string& request) {
  const int fd = ConnectLoopback(port);
  std::string reply;
  if (fd >= 0 && send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
    char buf[4096];
    ssize_t n = 0;
    while ((n = recv(fd, buf, sizeof buf, 0)) > 0) reply.append(buf, static_cast<size_t>(n));
  }
  if (fd >= 0) close(fd);
  return reply;
}

// One SSE frame as the gateway sends it.
struct SseFrame {
  int64_t id = 0;
  std::string event;
  Json data;
};

// The complete frames of an event stream; comments (": keepalive") skipped.
std::vector<SseFrame> ParseFrames(const std::string& text) {
  std::vector<SseFrame> frames;
  const size_t complete = text.rfind("\n\n");
  if (complete == std::string::npos) return frames;
  for (absl::string_view block : absl::StrSplit(absl::string_view(text).substr(0, complete), "\n\n")) {
    SseFrame frame;
    bool any = false;
    for (absl::string_view line : absl::StrSplit(block, '\n')) {
      if (absl::ConsumePrefix(&line, "id: ")) {
        any = absl::SimpleAtoi(line, &frame.id);
      } else if (absl::ConsumePrefix(&line, "event: ")) {
        frame.event = std::string(line);
      } else if (absl::ConsumePrefix(&line, "data: ")) {
        frame.data = Json::parse(line, nullptr, false);
      }
    }
    if (any) frames.push_back(std::move(frame));
  }
  return frames;
}

// A client reading GET `path` as an event stream on its own thread.
class SseReader {
 public:
  SseReader(int port, const std::string& path, httplib::Headers headers = {}) : client_("127.0.0.1", port) {
    client_.set_read_timeout(absl::ToChronoSeconds(forklane::testing::kWaitLimit));
    thread_ = std::thread([this, path, headers] {
      client_.Get(
          path, headers,
          [this](const httplib::Response& res) {
            {
              absl::MutexLock lock(&mu_);
              status_ = res.status;
              content_type_ = res.get_header_value("Content-Type");
            }
            connected_.Notify();
            return true;
          },
          [this](const char* data, size_t size) {
            absl::MutexLock lock(&mu_);
            text_.append(data, size);
            return !stop_;
          });
      if (!connected_.HasBeenNotified()) connected_.Notify();
    });
  }
  ~SseReader() {
    {
      absl::MutexLock lock(&mu_);
      stop_ = true;
    }
    client_.stop();
    thread_.join();
  }

  // Waits for the response headers; the HTTP status (-1 when none came).
  int WaitConnected() {
    connected_.WaitForNotificationWithTimeout(forklane::testing::kWaitLimit);
    absl::MutexLock lock(&mu_);
    return status_;
  }
  std::string content_type() {
    absl::MutexLock lock(&mu_);
    return content_type_;
  }
  // Waits until a frame satisfies `pred`; that frame, or nullopt.
  template <typename Pred>
  std::optional<SseFrame> WaitForFrame(Pred pred, absl::Duration timeout = forklane::testing::kWaitLimit) {
    std::optional<SseFrame> found;
    forklane::testing::WaitUntil(
        [&] {
          for (const SseFrame& f : frames()) {
            if (pred(f)) {
              found = f;
              return true;
            }
          }
          return false;
        },
        timeout);
    return found;
  }
  std::vector<SseFrame> frames() { return ParseFrames(text()); }
  bool WaitForText(const std::string& needle, absl::Duration timeout = forklane::testing::kWaitLimit) {
    absl::MutexLock lock(&mu_);
    auto found = [this, &needle]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return text_.find(needle) != std::string::npos; };
    return mu_.AwaitWithTimeout(absl::Condition(&found), timeout);
  }
  std::string text() {
    absl::MutexLock lock(&mu_);
    return text_;
  }

 private:
  httplib::Client client_;
  std::thread thread_;
  absl::Notification connected_;
  absl::Mutex mu_;
  int status_ ABSL_GUARDED_BY(mu_) = -1;
  std::string content_type_ ABSL_GUARDED_BY(mu_);
  std::string text_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
};

auto OrderFrameFor(const std::string& request_id) {
  return [request_id](const SseFrame& f) {
    return f.event == "order" && f.data.is_object() && f.data["order"]["requestId"] == request_id;
  };
}

std::unique_ptr<ServerRunner> StartServer(grpc::Service* service, const std::string& name) {
  absl::StatusOr<std::unique_ptr<ServerRunner>> server = ServerRunner::Start({"127.0.0.1:0", {name}}, {service});
  EXPECT_TRUE(server.ok()) << server.status();
  if (!server.ok()) return nullptr;
  (*server)->SetServing(true);
  return std::move(*server);
}

std::unique_ptr<grpc::ClientContext> Ctx() {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(forklane::testing::kWaitLimit));
  return ctx;
}

class GatewayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));

    routing_metrics_ = std::make_unique<Metrics>("routing");
    routing_service_ = std::make_unique<routing::RoutingService>(*map_, map::MotionModel{}, *routing_metrics_);
    routing_server_ = StartServer(routing_service_.get(), "forklane.routing.v1.Routing");

    absl::StatusOr<std::unique_ptr<allocation::OrderStore>> store = allocation::OrderStore::Open(":memory:");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
    allocation_metrics_ = std::make_unique<Metrics>("allocation");
    absl::StatusOr<std::unique_ptr<allocation::AllocationService>> allocation =
        allocation::AllocationService::Create(*map_, map::MotionModel{}, *store_, *allocation_metrics_);
    ASSERT_TRUE(allocation.ok()) << allocation.status();
    allocation_service_ = std::move(*allocation);
    allocation_server_ = StartServer(allocation_service_.get(), "forklane.allocation.v1.TaskAllocation");

    fleet_metrics_ = std::make_unique<Metrics>("fleet_monitor");
    fleet::MonitorConfig config;
    config.lateness_tolerance = 5 * kTicksPerSecond;
    config.silence_timeout = 60 * kTicksPerSecond;
    fleet_service_ = std::make_unique<fleet_monitor::FleetMonitorService>(
        *map_, clock_, config, *fleet_metrics_,
        routing_v1::Routing::NewStub(
            grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials())));
    fleet_server_ = StartServer(fleet_service_.get(), "forklane.fleet.v1.FleetMonitor");
    fleet_ = fleet_v1::FleetMonitor::NewStub(
        grpc::CreateChannel(fleet_server_->target(), grpc::InsecureChannelCredentials()));

    Backends backends =
        ConnectBackends(allocation_server_->target(), fleet_server_->target(), routing_server_->target());
    metrics_ = std::make_unique<Metrics>("gateway");
    ASSERT_TRUE(metrics_->Expose("127.0.0.1:0").ok());
    hub_ = std::make_unique<EventHub>(backends.allocation, backends.fleet);
    service_ = std::make_unique<GatewayService>(backends, clock_, forklane::testing::kWaitLimit, *hub_, *metrics_);
    server_ = StartServer(service_.get(), "forklane.gateway.v1.Gateway");
    RestOptions options;
    options.listen = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
    options.sse_keepalive = absl::Milliseconds(100);
    options.read_timeout = kReadTimeout;
    absl::StatusOr<std::unique_ptr<RestServer>> rest = RestServer::Start(options, *service_, *hub_, *metrics_);
    ASSERT_TRUE(rest.ok()) << rest.status();
    rest_ = std::move(*rest);
    hub_->Start();
    http_ = std::make_unique<httplib::Client>("127.0.0.1", rest_->port());
    gateway_ = gateway_v1::Gateway::NewStub(grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials()));
  }

  void TearDown() override {
    http_.reset();
    if (rest_) rest_->Stop();
    if (hub_) hub_->Stop();
    if (server_) server_->Shutdown(absl::Seconds(1));
    if (fleet_service_) fleet_service_->Stop();
    if (allocation_service_) allocation_service_->Stop();
    for (ServerRunner* s : {fleet_server_.get(), allocation_server_.get(), routing_server_.get()}) {
      if (s != nullptr) s->Shutdown(absl::Seconds(1));
    }
  }

  httplib::Result Post(const std::string& path, const std::string& body, const httplib::Headers& headers = {}) {
    return http_->Post(path.c_str(), headers, body, "application/json");
  }
  httplib::Result Get(const std::string& path) { return http_->Get(path.c_str()); }

  // Submits an order over REST; its id ("" on failure).
  std::string Submit(const std::string& request_id, const std::string& pickup = "A-01",
                     const std::string& dropoff = "dock-1") {
    const httplib::Result res = Post("/v1/orders", OrderBody(pickup, dropoff, 1, request_id));
    EXPECT_TRUE(res && res->status == 200) << (res ? res->body : "no reply");
    return BodyOf(res).value("id", "");
  }

  // Submits throw-away orders until the hub has the event of the latest one:
  // its subscription to allocation's WatchOrders (which starts "from now") is
  // then live, and no warm-up event is still on its way. Each order is given
  // a second to come through before the next is tried.
  void WaitHubFollowsOrders() {
    int i = 0;
    const bool follows = forklane::testing::WaitUntil([&] {
      const std::string request_id = absl::StrCat("warm-up-", i++);
      Submit(request_id);
      return forklane::testing::WaitUntil(
          [&] {
            const EventHub::Batch batch = hub_->Wait(0, absl::ZeroDuration());
            return !batch.events.empty() && batch.events.back().order().request_id() == request_id;
          },
          absl::Seconds(1));
    });
    ASSERT_TRUE(follows) << "the event hub never saw an order update";
  }

  // A simulated forklift's end of its monitor stream (tests/testing/forklift_link.h).
  using Link = forklane::testing::ForkliftLink;
  Link Connect(const std::string& id, const std::string& node) {
    return forklane::testing::ConnectForklift(*fleet_, id, node);
  }
  // Waits until the monitor lists `id` and routing has it registered.
  bool WaitListed(const std::string& id) {
    return forklane::testing::WaitUntil(
        [&] {
          fleet_v1::ListForkliftsResponse list;
          bool listed = false;
          if (fleet_->ListForklifts(Ctx().get(), fleet_v1::ListForkliftsRequest(), &list).ok()) {
            for (const auto& f : list.forklifts()) listed = listed || f.forklift_id() == id;
          }
          return listed && BodyOf(Get("/v1/reservations?forklift_id=" + id)).contains("reservations");
        },
        forklane::testing::kWaitLimit, absl::Milliseconds(20));
  }
  // Ends the link, reading what the monitor still sent (a forklift taken
  // out of service is told to stop).
  static void Hangup(Link& link) {
    link.stream->WritesDone();
    fleet_v1::MonitorMessage unread;
    while (link.stream->Read(&unread)) {
    }
    EXPECT_TRUE(link.stream->Finish().ok());
  }
  static void Fault(Link& link) {
    fleet_v1::ForkliftMessage m;
    m.mutable_progress()->set_time_s(2.0);
    m.mutable_progress()->set_problem(fleet_v1::PROBLEM_FAULT);
    ASSERT_TRUE(link.stream->Write(m));
  }

  std::string Scrape() { return forklane::testing::ScrapeMetrics(metrics_->port()); }

  // The REST server's read timeout here: a request it waits on for a body
  // takes this long, one it serves at once takes far less.
  static constexpr absl::Duration kReadTimeout = absl::Seconds(120);

  forklane::testing::FakeClock clock_{1000};
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<Metrics> routing_metrics_;
  std::unique_ptr<routing::RoutingService> routing_service_;
  std::unique_ptr<ServerRunner> routing_server_;
  std::unique_ptr<allocation::OrderStore> store_;
  std::unique_ptr<Metrics> allocation_metrics_;
  std::unique_ptr<allocation::AllocationService> allocation_service_;
  std::unique_ptr<ServerRunner> allocation_server_;
  std::unique_ptr<Metrics> fleet_metrics_;
  std::unique_ptr<fleet_monitor::FleetMonitorService> fleet_service_;
  std::unique_ptr<ServerRunner> fleet_server_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> fleet_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<EventHub> hub_;
  std::unique_ptr<GatewayService> service_;
  std::unique_ptr<ServerRunner> server_;
  std::unique_ptr<RestServer> rest_;
  std::unique_ptr<httplib::Client> http_;
  std::unique_ptr<gateway_v1::Gateway::Stub> gateway_;
};

// --- Orders over REST ---

TEST_F(GatewayTest, PostOrderCreatesAQueuedOrder) {
  const httplib::Result res = Post("/v1/orders", OrderBody("A-01", "dock-1", 2, "r-1"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
  const Json order = BodyOf(res);
  EXPECT_EQ(order["id"], "o-1");
  EXPECT_EQ(order["requestId"], "r-1");
  EXPECT_EQ(order["pickupStation"], "A-01");
  EXPECT_EQ(order["pallets"], 2);
  EXPECT_EQ(order["state"], "ORDER_STATE_QUEUED");
  EXPECT_EQ(order["createdTime"], 1.0);  // the gateway's clock, in seconds
  EXPECT_EQ(order["history"][0]["state"], "ORDER_STATE_QUEUED");
}

TEST_F(GatewayTest, RequestAcceptsSnakeCaseFieldNames) {
  const httplib::Result res =
      Post("/v1/orders", R"({"pickup_station": "A-01", "dropoff_station": "dock-2", "request_id": "r-snake"})");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(BodyOf(res)["dropoffStation"], "dock-2");
}

TEST_F(GatewayTest, RetryWithTheSameRequestIdCreatesNothing) {
  const std::string first = Submit("r-1");
  const std::string again = Submit("r-1");
  EXPECT_EQ(first, "o-1");
  EXPECT_EQ(again, first);
  EXPECT_EQ(BodyOf(Get("/v1/orders"))["orders"].size(), 1u);
}

TEST_F(GatewayTest, RequestIdReusedWithOtherContentIsConflict) {
  Submit("r-1", "A-01", "dock-1");
  const httplib::Result res = Post("/v1/orders", OrderBody("A-02", "dock-1", 1, "r-1"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 409);
  EXPECT_EQ(BodyOf(res)["code"], 6);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("r-1"));
  EXPECT_EQ(BodyOf(res)["details"], Json::array());
}

TEST_F(GatewayTest, IdempotencyKeyHeaderServesAsTheRequestId) {
  const httplib::Headers key = {{"Idempotency-Key", "key-7"}};
  const Json first = BodyOf(Post("/v1/orders", OrderBody("A-01", "dock-1", 1), key));
  const Json again = BodyOf(Post("/v1/orders", OrderBody("A-01", "dock-1", 1), key));
  EXPECT_EQ(first["requestId"], "key-7");
  EXPECT_EQ(again["id"], first["id"]);
  EXPECT_EQ(BodyOf(Get("/v1/orders"))["orders"].size(), 1u);
}

TEST_F(GatewayTest, WithoutAnyKeyEachPostIsANewOrder) {
  const Json first = BodyOf(Post("/v1/orders", OrderBody("A-01", "dock-1", 1)));
  const Json second = BodyOf(Post("/v1/orders", OrderBody("A-01", "dock-1", 1)));
  EXPECT_THAT(first["requestId"].get<std::string>(), StartsWith("rest-"));
  EXPECT_NE(first["requestId"], second["requestId"]);
  EXPECT_NE(first["id"], second["id"]);
}

TEST_F(GatewayTest, MalformedJsonIsBadRequestWithTheParserMessage) {
  const httplib::Result res = Post("/v1/orders", R"({"pickupStation": "A-01",)");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  const Json error = BodyOf(res);
  EXPECT_EQ(error["code"], 3);
  EXPECT_THAT(error["message"].get<std::string>(), StartsWith("request body: "));
  EXPECT_GT(error["message"].get<std::string>().size(), std::string("request body: ").size());
}

TEST_F(GatewayTest, UnknownJsonFieldIsBadRequestNamingIt) {
  const httplib::Result res = Post("/v1/orders", R"({"pickupStation": "A-01", "colour": "red"})");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 3);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("colour"));
}

TEST_F(GatewayTest, UnknownStationIsNotFound) {
  const httplib::Result res = Post("/v1/orders", OrderBody("Z-99", "dock-1", 1, "r-1"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(BodyOf(res)["code"], 5);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("Z-99"));
}

TEST_F(GatewayTest, PickupEqualToDropoffIsBadRequest) {
  const httplib::Result res = Post("/v1/orders", OrderBody("dock-1", "dock-1", 1, "r-1"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 3);
}

TEST_F(GatewayTest, PalletsOutOfRangeAreBadRequest) {
  for (int pallets : {101, -1}) {
    const httplib::Result res = Post("/v1/orders", OrderBody("A-01", "dock-1", pallets, absl::StrCat("r", pallets)));
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << pallets;
    EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("pallets")) << pallets;
  }
}

TEST_F(GatewayTest, ZeroPalletsMeansOne) {
  const httplib::Result res = Post("/v1/orders", OrderBody("A-01", "dock-1", 0, "r-0"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(BodyOf(res)["pallets"], 1);
}

TEST_F(GatewayTest, GetOrderReturnsItAndUnknownIsNotFound) {
  Submit("r-1");
  EXPECT_EQ(BodyOf(Get("/v1/orders/o-1"))["requestId"], "r-1");
  const httplib::Result res = Get("/v1/orders/o-99");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(BodyOf(res)["code"], 5);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("o-99"));
}

TEST_F(GatewayTest, ListOrdersFiltersByState) {
  Submit("r-1");
  Submit("r-2");
  ASSERT_EQ(Post("/v1/orders/o-1:cancel", "")->status, 200);
  const Json queued = BodyOf(Get("/v1/orders?state=ORDER_STATE_QUEUED"));
  ASSERT_EQ(queued["orders"].size(), 1u);
  EXPECT_EQ(queued["orders"][0]["id"], "o-2");
  const Json cancelled = BodyOf(Get("/v1/orders?state=ORDER_STATE_CANCELLED"));
  ASSERT_EQ(cancelled["orders"].size(), 1u);
  EXPECT_EQ(cancelled["orders"][0]["id"], "o-1");
  EXPECT_EQ(BodyOf(Get("/v1/orders"))["orders"].size(), 2u);
}

TEST_F(GatewayTest, ListOrdersPagesWithTokensAndFiltersOverRest) {
  for (int i = 1; i <= 5; ++i) Submit(absl::StrCat("r-", i));
  ASSERT_EQ(Post("/v1/orders/o-2:cancel", "")->status, 200);
  std::vector<std::string> ids;
  std::string token;
  for (int page = 0; page < 10; ++page) {
    const Json body = BodyOf(Get(absl::StrCat("/v1/orders?page_size=2&state=ORDER_STATE_QUEUED",
                                              token.empty() ? "" : "&page_token=" + token)));
    EXPECT_LE(body["orders"].size(), 2u);
    for (const Json& o : body["orders"]) ids.push_back(o["id"]);
    if (!body.contains("nextPageToken")) break;
    token = body["nextPageToken"];
  }
  EXPECT_THAT(ids, ::testing::ElementsAre("o-1", "o-3", "o-4", "o-5"));
  // The counts by state, without a list.
  const Json counts = BodyOf(Get("/v1/orders:count"));
  EXPECT_EQ(counts["total"], 5);
  EXPECT_EQ(counts["queued"], 4);
  EXPECT_EQ(counts["cancelled"], 1);
  // A bad token or page size is 400 naming the parameter.
  httplib::Result res = Get("/v1/orders?page_token=nonsense");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("page_token"));
  res = Get("/v1/orders?page_size=-3");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("page_size"));
}

TEST_F(GatewayTest, BadEnumInQueryIsBadRequestNamingIt) {
  const httplib::Result res = Get("/v1/orders?state=DONE");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 3);
  const std::string message = BodyOf(res)["message"];
  EXPECT_THAT(message, HasSubstr("query parameter 'state'"));
  EXPECT_THAT(message, HasSubstr("'DONE'"));
  EXPECT_THAT(message, HasSubstr("ORDER_STATE_DONE"));  // the values it could be
}

TEST_F(GatewayTest, UnknownQueryParameterIsBadRequestNamingIt) {
  const httplib::Result res = Get("/v1/orders?colour=red");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("'colour'"));
}

TEST_F(GatewayTest, QueryParameterOnABodyRouteIsBadRequest) {
  const httplib::Result res = Post("/v1/orders?pallets=2", OrderBody("A-01", "dock-1", 1, "r-1"));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("'pallets'"));
}

TEST_F(GatewayTest, CancelWorksOnceThenIsFailedPrecondition) {
  Submit("r-1");
  const httplib::Result cancelled = Post("/v1/orders/o-1:cancel", "");
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(BodyOf(cancelled)["state"], "ORDER_STATE_CANCELLED");
  const httplib::Result again = Post("/v1/orders/o-1:cancel", "{}");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 400);
  EXPECT_EQ(BodyOf(again)["code"], 9);
  EXPECT_THAT(BodyOf(again)["message"].get<std::string>(), HasSubstr("o-1"));
}

// curl -X POST sends neither Content-Length nor a body: it is served without
// waiting out the read timeout for a body that will not come.
TEST_F(GatewayTest, PostWithoutContentLengthIsServedAtOnce) {
  Submit("r-1");
  const absl::Time start = absl::Now();
  const std::string reply = RawHttp(rest_->port(), "POST /v1/orders/o-1:cancel HTTP/1.1\r\nHost: gateway\r\n"
                                                   "Connection: close\r\n\r\n");
  EXPECT_LT(absl::Now() - start, kReadTimeout / 2);
  EXPECT_THAT(reply, StartsWith("HTTP/1.1 200 OK"));
  EXPECT_THAT(reply, HasSubstr("ORDER_STATE_CANCELLED"));
}

// httplib writes a response's headers and its body with two writes: with
// Nagle's algorithm on, the body waited for the client's delayed ACK (up to
// 40 ms a response; order intake at 500/s had p99 92 ms). The connection the
// server accepted (in this process: found among its descriptors) has
// TCP_NODELAY set.
TEST_F(GatewayTest, AcceptedConnectionsSendWithoutNagleDelay) {
  const int client = ConnectLoopback(rest_->port());
  ASSERT_GE(client, 0);
  // One request answered on a connection kept open: the server has it.
  const std::string request = "GET /v1/map HTTP/1.1\r\nHost: gateway\r\n\r\n";
  ASSERT_EQ(send(client, request.data(), request.size(), 0), static_cast<ssize_t>(request.size()));
  char buf[256];
  ASSERT_GT(recv(client, buf, sizeof buf, 0), 0);
  sockaddr_in mine{};
  socklen_t len = sizeof mine;
  ASSERT_EQ(getsockname(client, reinterpret_cast<sockaddr*>(&mine), &len), 0);

  const std::optional<bool> nodelay = forklane::testing::TcpNoDelayOf(rest_->port(), ntohs(mine.sin_port));
  close(client);
  ASSERT_TRUE(nodelay.has_value()) << "the server's end of the connection was not found";
  EXPECT_TRUE(*nodelay);
}

TEST_F(GatewayTest, CancelUnknownOrderIsNotFound) {
  const httplib::Result res = Post("/v1/orders/o-5:cancel", "");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(BodyOf(res)["code"], 5);
}

// --- Map, fleet, reservations, fleet size ---

TEST_F(GatewayTest, MapHasNodesArcsAndStations) {
  const httplib::Result res = Get("/v1/map");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  const Json map = BodyOf(res);
  EXPECT_EQ(map["nodes"].size(), static_cast<size_t>(map_->num_nodes()));
  ASSERT_FALSE(map["arcs"].empty());
  EXPECT_TRUE(map["arcs"][0].contains("from"));
  EXPECT_TRUE(map["arcs"][0].contains("to"));
  std::map<std::string, std::string> kinds;
  for (const Json& station : map["stations"]) kinds[station["id"]] = station["kind"];
  EXPECT_EQ(kinds["A-01"], "STATION_KIND_LOADING");
  EXPECT_EQ(kinds["dock-1"], "STATION_KIND_UNLOADING");
  EXPECT_EQ(kinds["depot-1"], "STATION_KIND_DEPOT");
}

TEST_F(GatewayTest, FleetListsAConnectedForklift) {
  EXPECT_EQ(BodyOf(Get("/v1/fleet")), Json::object());  // nobody yet: no field printed
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const Json fleet = BodyOf(Get("/v1/fleet"));
  ASSERT_EQ(fleet["forklifts"].size(), 1u);
  EXPECT_EQ(fleet["forklifts"][0]["id"], "F1");
  EXPECT_EQ(fleet["forklifts"][0]["state"], "FORKLIFT_STATE_IDLE");
  Hangup(link);
}

// View BASIC leaves the routes out and says where each one ends; FULL (the
// default) carries them; a view that is not one is a 400 naming it.
TEST_F(GatewayTest, FleetBasicViewLeavesTheRoutesOutButSaysWhereTheyEnd) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  auto routing = routing_v1::Routing::NewStub(
      grpc::CreateChannel(routing_server_->target(), grpc::InsecureChannelCredentials()));
  routing_v1::PlanMissionRequest plan;
  plan.set_forklift_id("F1");
  plan.add_stops()->set_station("depot-2");
  plan.set_start_time_s(TicksToSeconds(clock_.Now()));
  plan.set_mode(routing_v1::PLANNER_MODE_TIME_WINDOWS_MANEUVERS);
  routing_v1::PlanMissionResponse planned;
  ASSERT_TRUE(routing->PlanMission(Ctx().get(), plan, &planned).ok());
  ASSERT_EQ(planned.outcome(), routing_v1::PLAN_OUTCOME_FEASIBLE) << planned.reason();
  fleet_v1::DispatchRequest dispatch;
  *dispatch.mutable_route() = planned.route();
  fleet_v1::DispatchResponse sent;
  ASSERT_TRUE(fleet_->Dispatch(Ctx().get(), dispatch, &sent).ok());

  const Json full = BodyOf(Get("/v1/fleet"));
  ASSERT_EQ(full["forklifts"].size(), 1u);
  EXPECT_TRUE(full["forklifts"][0].contains("route")) << full.dump();
  EXPECT_EQ(full["forklifts"][0].value("destinationNode", ""), "D2");
  const Json basic = BodyOf(Get("/v1/fleet?view=FORKLIFT_STATUS_VIEW_BASIC"));
  ASSERT_EQ(basic["forklifts"].size(), 1u);
  EXPECT_FALSE(basic["forklifts"][0].contains("route")) << basic.dump();
  EXPECT_EQ(basic["forklifts"][0].value("destinationNode", ""), "D2");
  EXPECT_EQ(basic["forklifts"][0].value("state", ""), "FORKLIFT_STATE_MOVING");
  const httplib::Result bad = Get("/v1/fleet?view=SOME");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_THAT(BodyOf(bad).value("message", ""), HasSubstr("view"));
  Hangup(link);
}

TEST_F(GatewayTest, ReservationsShowAParkedForklift) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const Json all = BodyOf(Get("/v1/reservations"));
  ASSERT_FALSE(all["reservations"].empty());
  EXPECT_EQ(all["reservations"][0]["forkliftId"], "F1");
  EXPECT_EQ(all["reservations"][0]["node"], "D1");
  EXPECT_EQ(all["reservations"][0]["kind"], "RESOURCE_KIND_NODE");
  const httplib::Result ghost = Get("/v1/reservations?forkliftId=ghost&fromS=0");
  ASSERT_TRUE(ghost);
  EXPECT_EQ(ghost->status, 404);
  EXPECT_THAT(BodyOf(ghost)["message"].get<std::string>(), HasSubstr("ghost"));
  Hangup(link);
}

TEST_F(GatewayTest, FleetSizeSizesTheGivenOrders) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const httplib::Result res = Get("/v1/fleet-size?orders=A-01,dock-1,2&orders=B-03,dock-2,1,100000");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const Json size = BodyOf(res);
  EXPECT_EQ(size["forkliftsAvailable"], 1);
  EXPECT_GE(size["forkliftsNeeded"].get<int>(), 1);
  EXPECT_GT(size["makespanS"].get<double>(), 0);
  EXPECT_FALSE(size["method"].get<std::string>().empty());
  Hangup(link);
}

TEST_F(GatewayTest, FleetSizeNamesLateItemsByTheirQueryIndex) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  // Due one second from now: no forklift can make it.
  const Json size = BodyOf(Get("/v1/fleet-size?orders=A-01,dock-1,1,100000&orders=B-03,dock-2,1,2"));
  EXPECT_FALSE(size.value("feasible", false));
  EXPECT_EQ(size["lateOrders"], Json::array({"orders[1]"}));
  Hangup(link);
}

TEST_F(GatewayTest, FleetSizeWithoutForkliftsIsFailedPrecondition) {
  const httplib::Result res = Get("/v1/fleet-size?orders=A-01,dock-1");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 9);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("no forklift is in service"));
}

TEST_F(GatewayTest, FleetSizeRejectsMalformedItemsNamingThem) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"orders=A-01,dock-1&orders=A-01", "orders[1] 'A-01': expected PICKUP,DROPOFF"},
      {"orders=A-01,dock-1,two", "pallets 'two' is not an integer"},
      {"orders=A-01,dock-1,1,soon", "due time 'soon' is not a number"},
      {"orders=,dock-1", "orders[0] ',dock-1': the pickup station is empty"},
      {"orders=A-01,dock-1,1,2,3", "got 5 field(s)"},
  };
  for (const auto& [query, expected] : cases) {
    const httplib::Result res = Get("/v1/fleet-size?" + query);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << query;
    EXPECT_EQ(BodyOf(res)["code"], 3) << query;
    EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr(expected)) << query;
  }
}

TEST_F(GatewayTest, FleetSizeWithAnUnknownStationIsNotFound) {
  Link link = Connect("F1", "D1");
  ASSERT_TRUE(WaitListed("F1"));
  const httplib::Result res = Get("/v1/fleet-size?orders=A-01,nowhere");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("nowhere"));
  Hangup(link);
}

// --- Routing of requests ---

TEST_F(GatewayTest, UnknownPathIsNotFoundWithAJsonBody) {
  const httplib::Result res = Get("/v1/nothing-here");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(BodyOf(res)["code"], 5);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("/v1/nothing-here"));
}

TEST_F(GatewayTest, WrongMethodOnAKnownPathIsMethodNotAllowed) {
  const httplib::Result res = http_->Delete("/v1/orders");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "POST, GET");
  EXPECT_EQ(BodyOf(res)["code"], 12);
  const httplib::Result get_cancel = Get("/v1/map:cancel");
  ASSERT_TRUE(get_cancel);
  EXPECT_EQ(get_cancel->status, 404);
  const httplib::Result post_map = Post("/v1/map", "{}");
  ASSERT_TRUE(post_map);
  EXPECT_EQ(post_map->status, 405);
}

TEST_F(GatewayTest, HugeBodyIsPayloadTooLarge) {
  const std::string huge = R"({"pickupStation": ")" + std::string(70 * 1024, 'x') + R"("})";
  const httplib::Result res = Post("/v1/orders", huge);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 413);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("65536"));
}

// --- The same calls over gRPC ---

TEST_F(GatewayTest, GrpcSubmitWithoutRequestIdIsInvalidArgument) {
  gateway_v1::SubmitOrderRequest request;
  request.set_pickup_station("A-01");
  request.set_dropoff_station("dock-1");
  gateway_v1::Order order;
  const grpc::Status status = gateway_->SubmitOrder(Ctx().get(), request, &order);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("request_id: required"));
}

TEST_F(GatewayTest, GrpcCallsGiveTheMatchingStatusCodes) {
  gateway_v1::SubmitOrderRequest submit;
  submit.set_request_id("g-1");
  submit.set_pickup_station("A-01");
  submit.set_dropoff_station("dock-1");
  gateway_v1::Order order;
  ASSERT_TRUE(gateway_->SubmitOrder(Ctx().get(), submit, &order).ok());
  EXPECT_EQ(order.state(), allocation_v1::ORDER_STATE_QUEUED);
  EXPECT_DOUBLE_EQ(order.created_time(), 1.0);

  submit.set_pallets(3);  // same key, other content
  EXPECT_EQ(gateway_->SubmitOrder(Ctx().get(), submit, &order).error_code(), grpc::StatusCode::ALREADY_EXISTS);
  submit.set_request_id("g-2");
  submit.set_pickup_station("Z-99");
  EXPECT_EQ(gateway_->SubmitOrder(Ctx().get(), submit, &order).error_code(), grpc::StatusCode::NOT_FOUND);

  gateway_v1::GetOrderRequest get;
  get.set_id("o-99");
  EXPECT_EQ(gateway_->GetOrder(Ctx().get(), get, &order).error_code(), grpc::StatusCode::NOT_FOUND);

  gateway_v1::CancelOrderRequest cancel;
  cancel.set_id("o-1");
  ASSERT_TRUE(gateway_->CancelOrder(Ctx().get(), cancel, &order).ok());
  EXPECT_EQ(order.state(), allocation_v1::ORDER_STATE_CANCELLED);
  EXPECT_EQ(gateway_->CancelOrder(Ctx().get(), cancel, &order).error_code(), grpc::StatusCode::FAILED_PRECONDITION);

  gateway_v1::GetFleetSizeRequest size;
  size.add_orders("A-01");
  gateway_v1::FleetSize sized;
  const grpc::Status malformed = gateway_->GetFleetSize(Ctx().get(), size, &sized);
  EXPECT_EQ(malformed.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(malformed.error_message(), HasSubstr("orders[0]"));
  size.set_orders(0, "A-01,dock-1");
  EXPECT_EQ(gateway_->GetFleetSize(Ctx().get(), size, &sized).error_code(), grpc::StatusCode::FAILED_PRECONDITION);

  gateway_v1::ListOrdersResponse list;
  ASSERT_TRUE(gateway_->ListOrders(Ctx().get(), gateway_v1::ListOrdersRequest(), &list).ok());
  EXPECT_EQ(list.orders_size(), 1);
  common_v1::WarehouseMap map;
  ASSERT_TRUE(gateway_->GetMap(Ctx().get(), gateway_v1::GetMapRequest(), &map).ok());
  EXPECT_EQ(map.nodes_size(), map_->num_nodes());
}

TEST_F(GatewayTest, GrpcWatchEventsResumesAfterASeq) {
  WaitHubFollowsOrders();
  const int64_t before = hub_->last_seq();
  Submit("r-watched");
  gateway_v1::WatchEventsRequest request;
  request.set_after_seq(before);
  auto ctx = Ctx();
  auto reader = gateway_->WatchEvents(ctx.get(), request);
  gateway_v1::Event event;
  // Warm-up orders may still be arriving; the watched one follows them.
  bool found = false;
  while (!found && reader->Read(&event)) {
    EXPECT_GT(event.seq(), before);
    found = event.order().request_id() == "r-watched";
  }
  ASSERT_TRUE(found);
  EXPECT_EQ(event.order().state(), allocation_v1::ORDER_STATE_QUEUED);
  ctx->TryCancel();
}

// --- Server-Sent Events ---

TEST_F(GatewayTest, EventsStreamAnOrderFrameAfterASubmit) {
  WaitHubFollowsOrders();
  SseReader reader(rest_->port(), "/v1/events");
  ASSERT_EQ(reader.WaitConnected(), 200);
  EXPECT_EQ(reader.content_type(), "text/event-stream");
  Submit("r-live");
  const std::optional<SseFrame> frame = reader.WaitForFrame(OrderFrameFor("r-live"));
  ASSERT_TRUE(frame) << reader.text();
  EXPECT_EQ(frame->data["seq"], std::to_string(frame->id));  // int64: a JSON string
  EXPECT_EQ(frame->data["order"]["state"], "ORDER_STATE_QUEUED");
  EXPECT_EQ(reader.frames().front().id, frame->id);  // nothing older: a live stream
}

TEST_F(GatewayTest, IdleEventStreamSendsKeepaliveComments) {
  SseReader reader(rest_->port(), "/v1/events");
  ASSERT_EQ(reader.WaitConnected(), 200);
  EXPECT_TRUE(reader.WaitForText(": keepalive\n\n")) << reader.text();  // every 100 ms here
  EXPECT_TRUE(reader.frames().empty());
}

TEST_F(GatewayTest, EventsResumeAfterLastEventId) {
  WaitHubFollowsOrders();
  int64_t first_id = 0;
  {
    SseReader reader(rest_->port(), "/v1/events");
    ASSERT_EQ(reader.WaitConnected(), 200);
    Submit("r-first");
    const std::optional<SseFrame> frame = reader.WaitForFrame(OrderFrameFor("r-first"));
    ASSERT_TRUE(frame) << reader.text();
    first_id = frame->id;
  }
  Submit("r-missed");
  SseReader resumed(rest_->port(), "/v1/events", {{"Last-Event-ID", std::to_string(first_id)}});
  ASSERT_EQ(resumed.WaitConnected(), 200);
  const std::optional<SseFrame> frame = resumed.WaitForFrame(OrderFrameFor("r-missed"));
  ASSERT_TRUE(frame) << resumed.text();
  EXPECT_EQ(frame->id, first_id + 1);
  EXPECT_EQ(resumed.frames().front().id, first_id + 1);
}

TEST_F(GatewayTest, EventsResumeAfterTheAfterSeqParameter) {
  WaitHubFollowsOrders();
  const int64_t before = hub_->last_seq();
  Submit("r-earlier");
  SseReader reader(rest_->port(), absl::StrCat("/v1/events?after_seq=", before));
  ASSERT_EQ(reader.WaitConnected(), 200);
  const std::optional<SseFrame> frame = reader.WaitForFrame(OrderFrameFor("r-earlier"));
  ASSERT_TRUE(frame) << reader.text();
  EXPECT_EQ(frame->id, before + 1);
}

TEST_F(GatewayTest, BadLastEventIdIsBadRequest) {
  const httplib::Result res = http_->Get("/v1/events", {{"Last-Event-ID", "yesterday"}});
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("'yesterday'"));
}

TEST_F(GatewayTest, FaultyForkliftGivesAnAlertFrame) {
  SseReader reader(rest_->port(), "/v1/events");
  ASSERT_EQ(reader.WaitConnected(), 200);
  auto alert = [](const SseFrame& f) { return f.event == "alert" && f.data["fleet"].contains("alert"); };
  // The hub follows the monitor's WatchFleet from "now": fault forklifts
  // until an alert has come through.
  std::vector<Link> links;
  std::optional<SseFrame> frame;
  for (int i = 1; i <= 6 && !frame; ++i) {
    const std::string id = absl::StrCat("F", i);
    links.push_back(Connect(id, absl::StrCat("D", i)));
    ASSERT_TRUE(WaitListed(id));
    Fault(links.back());
    frame = reader.WaitForFrame(alert, absl::Seconds(10));
  }
  ASSERT_TRUE(frame) << reader.text();
  EXPECT_THAT(frame->data["fleet"]["alert"].get<std::string>(), HasSubstr("out of service"));
  for (Link& link : links) Hangup(link);
}

// --- Metrics ---

TEST_F(GatewayTest, MetricsCountRequestsByRouteTemplateAndPassPromtool) {
  Submit("r-1");
  Submit("r-1");
  Get("/v1/orders/o-1");
  Get("/v1/orders/o-7");
  Get("/nowhere");
  const std::string text = Scrape();
  EXPECT_THAT(text, HasSubstr(R"(forklane_gateway_http_requests_total{code="200",method="POST",route="/v1/orders"} 2)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_gateway_http_requests_total{code="200",method="GET",route="/v1/orders/{id}"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_gateway_http_requests_total{code="404",method="GET",route="/v1/orders/{id}"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_gateway_http_requests_total{code="404",method="GET",route="unmatched"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_gateway_http_request_duration_seconds_count{method="POST",route="/v1/orders"} 2)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_rpc_server_handled_total{code="OK",method="SubmitOrder",service="gateway"} 2)"));
  EXPECT_THAT(text, Not(HasSubstr("o-7")));  // never the raw path
  const std::string scratch = absl::StrCat(::testing::TempDir(), "/gateway_metrics_", getpid(), ".txt");
  const forklane::testing::CommandResult lint = forklane::testing::PromtoolCheckMetrics(FL_PROMTOOL, text, scratch);
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  unlink(scratch.c_str());
}

TEST_F(GatewayTest, SseClientsGaugeCountsOpenStreams) {
  EXPECT_THAT(Scrape(), HasSubstr("forklane_gateway_sse_clients 0"));
  SseReader reader(rest_->port(), "/v1/events");
  ASSERT_EQ(reader.WaitConnected(), 200);
  EXPECT_THAT(Scrape(), HasSubstr("forklane_gateway_sse_clients 1"));
}

// --- Fault injection and the battery, against a recording fleet monitor ---

// A fleet monitor that records the fault requests it gets and answers them
// with canned replies, or with the status set by Fail(); it lists the
// forklifts set by SetForklifts(). Its other RPCs are UNIMPLEMENTED.
class RecordingFleetMonitor final : public fleet_v1::FleetMonitor::Service {
 public:
  using Clock = std::chrono::system_clock;

  // Echoes the fault with the next id ("fault-1", ...) and injected_s 12.5.
  grpc::Status InjectFault(grpc::ServerContext* ctx, const fleet_v1::Fault* request,
                           fleet_v1::Fault* reply) override {
    absl::MutexLock lock(&mu_);
    injected_.push_back(*request);
    last_deadline_ = ctx->deadline();
    if (!status_.ok()) return status_;
    *reply = *request;
    reply->set_id(absl::StrCat("fault-", injected_.size()));
    reply->set_injected_s(12.5);
    return grpc::Status::OK;
  }
  grpc::Status ListFaults(grpc::ServerContext*, const fleet_v1::ListFaultsRequest*,
                          fleet_v1::ListFaultsResponse* reply) override {
    absl::MutexLock lock(&mu_);
    if (!status_.ok()) return status_;
    *reply = faults_;
    return grpc::Status::OK;
  }
  // Returns a blocked arc W-21 -> W-22 under the id asked for.
  grpc::Status ClearFault(grpc::ServerContext*, const fleet_v1::ClearFaultRequest* request,
                          fleet_v1::Fault* reply) override {
    absl::MutexLock lock(&mu_);
    cleared_.push_back(request->id());
    if (!status_.ok()) return status_;
    reply->set_id(request->id());
    reply->set_kind(fleet_v1::FAULT_KIND_BLOCK_ARC);
    reply->mutable_arc()->set_from("W-21");
    reply->mutable_arc()->set_to("W-22");
    return grpc::Status::OK;
  }
  grpc::Status ListForklifts(grpc::ServerContext*, const fleet_v1::ListForkliftsRequest*,
                             fleet_v1::ListForkliftsResponse* reply) override {
    absl::MutexLock lock(&mu_);
    *reply = forklifts_;
    return grpc::Status::OK;
  }

  void Fail(grpc::Status status) {
    absl::MutexLock lock(&mu_);
    status_ = std::move(status);
  }
  void SetFaults(fleet_v1::ListFaultsResponse faults) {
    absl::MutexLock lock(&mu_);
    faults_ = std::move(faults);
  }
  void SetForklifts(fleet_v1::ListForkliftsResponse forklifts) {
    absl::MutexLock lock(&mu_);
    forklifts_ = std::move(forklifts);
  }
  std::vector<fleet_v1::Fault> injected() {
    absl::MutexLock lock(&mu_);
    return injected_;
  }
  std::vector<std::string> cleared() {
    absl::MutexLock lock(&mu_);
    return cleared_;
  }
  // The deadline of the latest InjectFault call.
  Clock::time_point last_deadline() {
    absl::MutexLock lock(&mu_);
    return last_deadline_;
  }

 private:
  absl::Mutex mu_;
  grpc::Status status_ ABSL_GUARDED_BY(mu_);
  fleet_v1::ListFaultsResponse faults_ ABSL_GUARDED_BY(mu_);
  fleet_v1::ListForkliftsResponse forklifts_ ABSL_GUARDED_BY(mu_);
  std::vector<fleet_v1::Fault> injected_ ABSL_GUARDED_BY(mu_);
  std::vector<std::string> cleared_ ABSL_GUARDED_BY(mu_);
  Clock::time_point last_deadline_ ABSL_GUARDED_BY(mu_);
};

// The gateway (gRPC and REST) in front of a RecordingFleetMonitor; task
// allocation and routing are not reachable (no test here calls them), and
// the event hub is not started.
class GatewayFaultTest : public ::testing::Test {
 protected:
  static constexpr absl::Duration kRpcTimeout = absl::Seconds(60);

  void SetUp() override {
    monitor_server_ = StartServer(&monitor_, "forklane.fleet.v1.FleetMonitor");
    ASSERT_NE(monitor_server_, nullptr);
    const std::string dead = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
    Backends backends = ConnectBackends(dead, monitor_server_->target(), dead);
    hub_ = std::make_unique<EventHub>(backends.allocation, backends.fleet);
    service_ = std::make_unique<GatewayService>(backends, clock_, kRpcTimeout, *hub_, metrics_);
    server_ = StartServer(service_.get(), "forklane.gateway.v1.Gateway");
    ASSERT_NE(server_, nullptr);
    absl::StatusOr<std::unique_ptr<RestServer>> rest = RestServer::Start({}, *service_, *hub_, metrics_);
    ASSERT_TRUE(rest.ok()) << rest.status();
    rest_ = std::move(*rest);
    http_ = std::make_unique<httplib::Client>("127.0.0.1", rest_->port());
    gateway_ = gateway_v1::Gateway::NewStub(grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials()));
  }

  void TearDown() override {
    http_.reset();
    if (rest_) rest_->Stop();
    if (server_) server_->Shutdown(absl::Seconds(1));
    if (monitor_server_) monitor_server_->Shutdown(absl::Seconds(1));
  }

  httplib::Result Post(const std::string& path, const std::string& body) {
    return http_->Post(path.c_str(), body, "application/json");
  }

  RecordingFleetMonitor monitor_;
  std::unique_ptr<ServerRunner> monitor_server_;
  forklane::testing::FakeClock clock_{1000};
  Metrics metrics_{"gateway"};
  std::unique_ptr<EventHub> hub_;
  std::unique_ptr<GatewayService> service_;
  std::unique_ptr<ServerRunner> server_;
  std::unique_ptr<RestServer> rest_;
  std::unique_ptr<httplib::Client> http_;
  std::unique_ptr<gateway_v1::Gateway::Stub> gateway_;
};

TEST_F(GatewayFaultTest, PostFaultReachesTheMonitorAndRepliesWithItsId) {
  const httplib::Result res =
      Post("/v1/faults", R"({"kind": "FAULT_KIND_BLOCK_ARC", "arc": {"from": "W-21", "to": "W-22"}})");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const std::vector<fleet_v1::Fault> injected = monitor_.injected();
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_EQ(injected[0].kind(), fleet_v1::FAULT_KIND_BLOCK_ARC);
  EXPECT_EQ(injected[0].arc().from(), "W-21");
  EXPECT_EQ(injected[0].arc().to(), "W-22");
  EXPECT_TRUE(injected[0].id().empty());
  const Json fault = BodyOf(res);
  EXPECT_EQ(fault["id"], "fault-1");
  EXPECT_EQ(fault["kind"], "FAULT_KIND_BLOCK_ARC");
  EXPECT_EQ(fault["arc"], Json({{"from", "W-21"}, {"to", "W-22"}}));
  EXPECT_EQ(fault["injectedS"], 12.5);
}

TEST_F(GatewayFaultTest, PostFaultPassesAForkliftFaultsFields) {
  const httplib::Result res =
      Post("/v1/faults", R"({"kind": "FAULT_KIND_STALL_FORKLIFT", "forkliftId": "F2", "durationS": 30})");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const std::vector<fleet_v1::Fault> injected = monitor_.injected();
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_EQ(injected[0].kind(), fleet_v1::FAULT_KIND_STALL_FORKLIFT);
  EXPECT_EQ(injected[0].forklift_id(), "F2");
  EXPECT_EQ(injected[0].duration_s(), 30.0);
  EXPECT_EQ(BodyOf(res)["forkliftId"], "F2");
}

TEST_F(GatewayFaultTest, PostFaultAcceptsTheKindByNumberAndSnakeCaseNames) {
  const httplib::Result res = Post("/v1/faults", R"({"kind": 5, "forklift_id": "F3", "speed_factor": 0.5})");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const std::vector<fleet_v1::Fault> injected = monitor_.injected();
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_EQ(injected[0].kind(), fleet_v1::FAULT_KIND_SLOW_FORKLIFT);
  EXPECT_EQ(injected[0].forklift_id(), "F3");
  EXPECT_EQ(injected[0].speed_factor(), 0.5);
  EXPECT_EQ(BodyOf(res)["kind"], "FAULT_KIND_SLOW_FORKLIFT");
}

TEST_F(GatewayFaultTest, MonitorErrorsKeepTheirCodeAndMessage) {
  struct Case {
    grpc::Status status;
    int http;
  };
  const std::vector<Case> cases = {
      {{grpc::StatusCode::INVALID_ARGUMENT, "fault: speed_factor 1.5 is not in (0, 1)"}, 400},
      {{grpc::StatusCode::NOT_FOUND, "fault: arc 'W-21' -> 'W-99' is not in the map"}, 404},
      {{grpc::StatusCode::FAILED_PRECONDITION, "fault: forklift 'F1' is already killed"}, 400},
  };
  for (const Case& c : cases) {
    monitor_.Fail(c.status);
    const httplib::Result res = Post("/v1/faults", R"({"kind": "FAULT_KIND_KILL_FORKLIFT", "forkliftId": "F1"})");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, c.http) << c.status.error_message();
    EXPECT_EQ(BodyOf(res)["code"], static_cast<int>(c.status.error_code()));
    EXPECT_EQ(BodyOf(res)["message"], c.status.error_message());
  }
}

TEST_F(GatewayFaultTest, UnknownFieldInAFaultIsBadRequestAndNeverReachesTheMonitor) {
  const httplib::Result res = Post("/v1/faults", R"({"kind": "FAULT_KIND_OBSTACLE", "colour": "red"})");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 3);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("colour"));
  EXPECT_TRUE(monitor_.injected().empty());
}

TEST_F(GatewayFaultTest, UnknownFaultKindIsBadRequestAndNeverReachesTheMonitor) {
  const httplib::Result res = Post("/v1/faults", R"({"kind": "FAULT_KIND_METEOR"})");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(BodyOf(res)["code"], 3);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("FAULT_KIND_METEOR"));
  EXPECT_TRUE(monitor_.injected().empty());
}

TEST_F(GatewayFaultTest, GetFaultsListsTheMonitorsFaultsInOrder) {
  fleet_v1::ListFaultsResponse faults;
  fleet_v1::Fault* obstacle = faults.add_faults();
  obstacle->set_id("fault-1");
  obstacle->set_kind(fleet_v1::FAULT_KIND_OBSTACLE);
  obstacle->mutable_position()->set_x(12);
  obstacle->mutable_position()->set_y(6);
  fleet_v1::Fault* drain = faults.add_faults();
  drain->set_id("fault-2");
  drain->set_kind(fleet_v1::FAULT_KIND_DRAIN_BATTERY);
  drain->set_forklift_id("F1");
  monitor_.SetFaults(faults);
  const httplib::Result res = http_->Get("/v1/faults");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const Json listed = BodyOf(res)["faults"];
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[0]["id"], "fault-1");
  EXPECT_EQ(listed[0]["position"], Json({{"x", 12}, {"y", 6}}));
  EXPECT_EQ(listed[1]["id"], "fault-2");
  EXPECT_EQ(listed[1]["kind"], "FAULT_KIND_DRAIN_BATTERY");
}

TEST_F(GatewayFaultTest, ClearPassesTheIdOfThePath) {
  const httplib::Result res = Post("/v1/faults/f-7:clear", "");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(monitor_.cleared(), std::vector<std::string>({"f-7"}));
  EXPECT_EQ(BodyOf(res)["id"], "f-7");
  EXPECT_EQ(BodyOf(res)["kind"], "FAULT_KIND_BLOCK_ARC");
}

TEST_F(GatewayFaultTest, ClearOfAnUnknownFaultIsNotFound) {
  monitor_.Fail({grpc::StatusCode::NOT_FOUND, "fault 'f-9' not found"});
  const httplib::Result res = Post("/v1/faults/f-9:clear", "{}");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(BodyOf(res)["code"], 5);
  EXPECT_THAT(BodyOf(res)["message"].get<std::string>(), HasSubstr("'f-9'"));
}

TEST_F(GatewayFaultTest, ClearIsPostOnly) {
  const httplib::Result res = http_->Get("/v1/faults/f-7:clear");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "POST");
  EXPECT_TRUE(monitor_.cleared().empty());
}

TEST_F(GatewayFaultTest, RestFaultCallHasTheGatewayDeadline) {
  const auto before = std::chrono::system_clock::now();
  ASSERT_EQ(Post("/v1/faults", R"({"kind": "FAULT_KIND_KILL_FORKLIFT", "forkliftId": "F1"})")->status, 200);
  const auto after = std::chrono::system_clock::now();
  const auto timeout = absl::ToChronoSeconds(kRpcTimeout);
  EXPECT_GT(monitor_.last_deadline(), before + timeout - std::chrono::seconds(1));
  EXPECT_LT(monitor_.last_deadline(), after + timeout + std::chrono::milliseconds(200));
}

TEST_F(GatewayFaultTest, GrpcInjectFaultForwardsTheFaultAndTheReply) {
  fleet_v1::Fault fault;
  fault.set_kind(fleet_v1::FAULT_KIND_OBSTACLE);
  fault.mutable_position()->set_x(20);
  fault.mutable_position()->set_y(9);
  fault.set_radius_m(0.8);
  fleet_v1::Fault reply;
  ASSERT_TRUE(gateway_->InjectFault(Ctx().get(), fault, &reply).ok());
  const std::vector<fleet_v1::Fault> injected = monitor_.injected();
  ASSERT_EQ(injected.size(), 1u);
  EXPECT_EQ(injected[0].SerializeAsString(), fault.SerializeAsString());
  EXPECT_EQ(reply.id(), "fault-1");
  EXPECT_EQ(reply.radius_m(), 0.8);
}

TEST_F(GatewayFaultTest, GrpcFaultErrorsKeepTheMonitorsStatus) {
  monitor_.Fail({grpc::StatusCode::FAILED_PRECONDITION, "fault: forklift 'F1' is already killed"});
  fleet_v1::Fault fault;
  fault.set_kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  fault.set_forklift_id("F1");
  fleet_v1::Fault reply;
  const grpc::Status status = gateway_->InjectFault(Ctx().get(), fault, &reply);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(status.error_message(), "fault: forklift 'F1' is already killed");
}

TEST_F(GatewayFaultTest, GrpcFaultCallKeepsTheCallersEarlierDeadline) {
  grpc::ClientContext ctx;
  const auto deadline = std::chrono::system_clock::now() + std::chrono::seconds(30);  // before kRpcTimeout
  ctx.set_deadline(deadline);
  fleet_v1::Fault fault;
  fault.set_kind(fleet_v1::FAULT_KIND_KILL_FORKLIFT);
  fault.set_forklift_id("F1");
  fleet_v1::Fault reply;
  ASSERT_TRUE(gateway_->InjectFault(&ctx, fault, &reply).ok());
  EXPECT_LT(monitor_.last_deadline(), deadline + std::chrono::milliseconds(200));
  EXPECT_GT(monitor_.last_deadline(), deadline - std::chrono::seconds(1));
}

TEST_F(GatewayFaultTest, GrpcListFaultsForwardsTheList) {
  fleet_v1::ListFaultsResponse faults;
  faults.add_faults()->set_id("fault-3");
  monitor_.SetFaults(faults);
  fleet_v1::ListFaultsResponse reply;
  ASSERT_TRUE(gateway_->ListFaults(Ctx().get(), fleet_v1::ListFaultsRequest(), &reply).ok());
  ASSERT_EQ(reply.faults_size(), 1);
  EXPECT_EQ(reply.faults(0).id(), "fault-3");
}

TEST_F(GatewayFaultTest, GrpcClearFaultForwardsTheId) {
  fleet_v1::ClearFaultRequest request;
  request.set_id("fault-4");
  fleet_v1::Fault reply;
  ASSERT_TRUE(gateway_->ClearFault(Ctx().get(), request, &reply).ok());
  EXPECT_EQ(monitor_.cleared(), std::vector<std::string>({"fault-4"}));
  EXPECT_EQ(reply.id(), "fault-4");
}

TEST_F(GatewayFaultTest, FleetCarriesTheBattery) {
  fleet_v1::ListForkliftsResponse fleet;
  fleet_v1::ForkliftStatus* f1 = fleet.add_forklifts();
  f1->set_forklift_id("F1");
  f1->set_state(fleet_v1::FORKLIFT_STATE_IDLE);
  f1->set_battery(0.42);
  monitor_.SetForklifts(fleet);
  const httplib::Result res = http_->Get("/v1/fleet");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const Json forklifts = BodyOf(res)["forklifts"];
  ASSERT_EQ(forklifts.size(), 1u);
  EXPECT_EQ(forklifts[0]["id"], "F1");
  EXPECT_EQ(forklifts[0]["battery"], 0.42);
}

// --- Backends down ---

TEST(GatewayUnavailableTest, BackendDownIsServiceUnavailable) {
  const std::string dead = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  Backends backends = ConnectBackends(dead, dead, dead);
  Metrics metrics("gateway");
  forklane::testing::FakeClock clock;
  EventHub hub(backends.allocation, backends.fleet);
  GatewayService service(backends, clock, forklane::testing::kWaitLimit, hub, metrics);
  absl::StatusOr<std::unique_ptr<RestServer>> rest = RestServer::Start({}, service, hub, metrics);
  ASSERT_TRUE(rest.ok()) << rest.status();
  httplib::Client http("127.0.0.1", (*rest)->port());
  const httplib::Result res = http.Get("/v1/map");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 503);
  EXPECT_EQ(BodyOf(res)["code"], 14);
  gateway_v1::Order order;
  grpc::ServerContext context;
  gateway_v1::GetOrderRequest get;
  get.set_id("o-1");
  EXPECT_EQ(service.GetOrder(&context, &get, &order).error_code(), grpc::StatusCode::UNAVAILABLE);
}

// --- The binary ---

TEST(GatewayBinaryTest, HelpAndVersionExitZero) {
  const forklane::testing::CommandResult help = forklane::testing::RunCommand(absl::StrCat(FL_GATEWAY_BINARY, " --help"));
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.output, HasSubstr("--http_listen"));
  const forklane::testing::CommandResult version =
      forklane::testing::RunCommand(absl::StrCat(FL_GATEWAY_BINARY, " --version"));
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.output, HasSubstr("forklane-gateway"));
}

TEST_F(GatewayTest, BinaryServesThenStopsOnSigterm) {
  const int grpc_port = forklane::testing::FreePort();
  const int http_port = forklane::testing::FreePort();
  forklane::testing::ChildProcess gateway(
      {FL_GATEWAY_BINARY, absl::StrCat("--listen=127.0.0.1:", grpc_port),
       absl::StrCat("--http_listen=127.0.0.1:", http_port), "--metrics_listen=127.0.0.1:0",
       "--allocation=" + allocation_server_->target(), "--fleet=" + fleet_server_->target(),
       "--routing=" + routing_server_->target(), "--log_level=warn"},
      absl::StrCat(::testing::TempDir(), "/gateway_binary_", getpid(), ".log"));
  ASSERT_TRUE(gateway.started());
  ASSERT_TRUE(forklane::testing::WaitServing(absl::StrCat("127.0.0.1:", grpc_port)));
  httplib::Client http("127.0.0.1", http_port);
  const httplib::Result res = http.Get("/v1/map");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(BodyOf(res)["nodes"].size(), static_cast<size_t>(map_->num_nodes()));
  http.stop();
  const int status = gateway.Stop(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace forklane::services::gateway
