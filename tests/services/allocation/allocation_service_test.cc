// The task-allocation service over a real gRPC channel on loopback: health,
// orders (submit, idempotent retries, every documented error, the lifecycle
// as reported by the fleet monitor, cancel), fleet sizing against the core,
// assignment rounds, releasing a forklift, persistence across a restart, the
// /metrics endpoint (values and promtool's lint) and the binary's exit codes.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <thread>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/allocation/fleet_sizing.h"
#include "core/map/map_json.h"
#include "core/routing/sipp_planner.h"
#include "gmock/gmock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "services/allocation/allocation_service.h"
#include "services/allocation/dispatcher.h"
#include "services/allocation/order_store.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/routing/routing_service.h"
#include "tests/testing/free_port.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/process.h"
#include "tests/testing/wait.h"
#include "tests/testing/wait_serving.h"


namespace forklane::services::allocation {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
namespace v1 = ::forklane::allocation::v1;

class AllocationServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
    Start(":memory:");
  }
  void TearDown() override { Stop(); }

  // Opens the store at `path` and serves a fresh service on it.
  void Start(const std::string& path) {
    absl::StatusOr<std::unique_ptr<OrderStore>> store = OrderStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
    metrics_ = std::make_unique<Metrics>("allocation");
    ASSERT_TRUE(metrics_->Expose("127.0.0.1:0").ok());
    absl::StatusOr<std::unique_ptr<AllocationService>> service =
        AllocationService::Create(*map_, motion_, *store_, *metrics_);
    ASSERT_TRUE(service.ok()) << service.status();
    service_ = std::move(*service);
    if (routing_peer_ != nullptr) service_->SetRouting(routing_peer_);
    absl::StatusOr<std::unique_ptr<ServerRunner>> server =
        ServerRunner::Start({"127.0.0.1:0", {"forklane.allocation.v1.TaskAllocation"}}, {service_.get()});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    server_->SetServing(true);
    channel_ = grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials());
    stub_ = v1::TaskAllocation::NewStub(channel_);
  }
  void Stop() {
    stub_.reset();
    channel_.reset();
    if (server_) server_->Shutdown(absl::Seconds(1));
    server_.reset();
    service_.reset();
    metrics_.reset();
    store_.reset();
  }

  std::unique_ptr<grpc::ClientContext> Ctx() {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(forklane::testing::kWaitLimit));
    return ctx;
  }
  static v1::SubmitOrderRequest Request(const std::string& request_id, const std::string& pickup = "A-01",
                                        const std::string& dropoff = "dock-1", int pallets = 1) {
    v1::SubmitOrderRequest req;
    req.set_request_id(request_id);
    req.set_pickup_station(pickup);
    req.set_dropoff_station(dropoff);
    req.set_pallets(pallets);
    return req;
  }
  grpc::Status Submit(const v1::SubmitOrderRequest& req, v1::Order* order = nullptr) {
    v1::SubmitOrderResponse resp;
    grpc::Status status = stub_->SubmitOrder(Ctx().get(), req, &resp);
    if (order != nullptr) *order = resp.order();
    return status;
  }
  std::vector<v1::Order> List() {
    v1::ListOrdersResponse resp;
    EXPECT_TRUE(stub_->ListOrders(Ctx().get(), v1::ListOrdersRequest(), &resp).ok());
    return {resp.orders().begin(), resp.orders().end()};
  }
  v1::Order Get(const std::string& id) {
    v1::GetOrderRequest req;
    req.set_id(id);
    v1::GetOrderResponse resp;
    EXPECT_TRUE(stub_->GetOrder(Ctx().get(), req, &resp).ok()) << id;
    return resp.order();
  }
  grpc::Status Assign(const std::vector<std::pair<std::string, std::string>>& forklifts,
                      v1::AssignOrdersResponse* resp, double now = 0) {
    v1::AssignOrdersRequest req;
    for (const auto& [id, node] : forklifts) {
      v1::IdleForklift* f = req.add_forklifts();
      f->set_forklift_id(id);
      f->set_node(node);
    }
    req.set_now_s(now);
    return stub_->AssignOrders(Ctx().get(), req, resp);
  }
  grpc::Status Report(const std::string& order, v1::OrderState state, const std::string& forklift,
                      double t = 0) {
    v1::ReportOrderStateRequest req;
    req.set_order_id(order);
    req.set_state(state);
    req.set_forklift_id(forklift);
    req.set_time_s(t);
    v1::ReportOrderStateResponse resp;
    return stub_->ReportOrderState(Ctx().get(), req, &resp);
  }
  std::string Scrape() { return forklane::testing::ScrapeMetrics(metrics_->port()); }

  map::MotionModel motion_;
  std::shared_ptr<::forklane::routing::v1::Routing::StubInterface> routing_peer_;  // for the next Start
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<OrderStore> store_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<AllocationService> service_;
  std::unique_ptr<ServerRunner> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::TaskAllocation::Stub> stub_;
};

TEST_F(AllocationServiceTest, HealthReportsServingForServerAndService) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  for (const std::string name : {"", "forklane.allocation.v1.TaskAllocation"}) {
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(name);
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(Ctx().get(), req, &resp).ok()) << name;
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING) << name;
  }
}

TEST_F(AllocationServiceTest, SubmittedOrdersAreQueuedAndListed) {
  v1::SubmitOrderRequest req = Request("r-1", "A-01", "dock-1", 0);
  req.set_due_time_s(600);
  req.set_time_s(12.5);
  v1::Order order;
  ASSERT_TRUE(Submit(req, &order).ok());
  EXPECT_EQ(order.id(), "o-1");
  EXPECT_EQ(order.state(), v1::ORDER_STATE_QUEUED);
  EXPECT_EQ(order.pallets(), 1);  // 0 means 1
  EXPECT_TRUE(order.has_due_time_s());
  EXPECT_DOUBLE_EQ(order.due_time_s(), 600);
  EXPECT_DOUBLE_EQ(order.created_s(), 12.5);
  ASSERT_EQ(order.history_size(), 1);
  EXPECT_EQ(order.history(0).state(), v1::ORDER_STATE_QUEUED);
  ASSERT_TRUE(Submit(Request("r-2", "B-03", "dock-2", 3)).ok());
  EXPECT_EQ(Get("o-1").DebugString(), order.DebugString());
  EXPECT_FALSE(Get("o-2").has_due_time_s());
  const std::vector<v1::Order> all = List();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id(), "o-1");
  EXPECT_EQ(all[1].id(), "o-2");
  EXPECT_EQ(all[1].pallets(), 3);
}

TEST_F(AllocationServiceTest, IdempotentRetryReturnsTheSameOrderAndAddsNone) {
  v1::Order first, again;
  ASSERT_TRUE(Submit(Request("r-1"), &first).ok());
  v1::SubmitOrderRequest retry = Request("r-1");
  retry.set_time_s(30);  // a retry comes later; still the same request
  ASSERT_TRUE(Submit(retry, &again).ok());
  EXPECT_EQ(again.id(), first.id());
  EXPECT_DOUBLE_EQ(again.created_s(), first.created_s());
  EXPECT_EQ(List().size(), 1u);
  v1::Order next;
  ASSERT_TRUE(Submit(Request("r-2"), &next).ok());
  EXPECT_EQ(next.id(), "o-2");
}

TEST_F(AllocationServiceTest, ConflictingRetryIsAlreadyExists) {
  ASSERT_TRUE(Submit(Request("r-1", "A-01", "dock-1", 1)).ok());
  const grpc::Status status = Submit(Request("r-1", "A-01", "dock-1", 2));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_THAT(status.error_message(), HasSubstr("r-1"));
  EXPECT_EQ(List().size(), 1u);
}

TEST_F(AllocationServiceTest, InvalidSubmissionsStoreNothing) {
  struct Case {
    v1::SubmitOrderRequest req;
    grpc::StatusCode code;
    std::string names;
  };
  v1::SubmitOrderRequest negative_due = Request("r-6");
  negative_due.set_due_time_s(-1);
  v1::SubmitOrderRequest negative_time = Request("r-7");
  negative_time.set_time_s(-3);
  const std::vector<Case> cases = {
      {Request("r-1", "Z-99"), grpc::StatusCode::NOT_FOUND, "Z-99"},
      {Request("r-2", "A-01", "dock-9"), grpc::StatusCode::NOT_FOUND, "dock-9"},
      {Request("r-3", "dock-1", "dock-2"), grpc::StatusCode::INVALID_ARGUMENT, "dock-1"},
      {Request("r-4", "A-01", "B-01"), grpc::StatusCode::INVALID_ARGUMENT, "B-01"},
      {Request("r-5", "A-01", "dock-1", 101), grpc::StatusCode::INVALID_ARGUMENT, "101"},
      {negative_due, grpc::StatusCode::INVALID_ARGUMENT, "due_time_s"},
      {negative_time, grpc::StatusCode::INVALID_ARGUMENT, "time_s"},
      {Request(""), grpc::StatusCode::INVALID_ARGUMENT, "request_id"},
  };
  for (const Case& c : cases) {
    const grpc::Status status = Submit(c.req);
    EXPECT_EQ(status.error_code(), c.code) << c.req.ShortDebugString();
    EXPECT_THAT(status.error_message(), HasSubstr(c.names)) << c.req.ShortDebugString();
    EXPECT_THAT(status.error_message(), ::testing::Not(HasSubstr("o-1"))) << "names an id never given out";
  }
  EXPECT_TRUE(List().empty());
  v1::Order first;
  ASSERT_TRUE(Submit(Request("r-8"), &first).ok());
  EXPECT_EQ(first.id(), "o-1");  // failed submissions used no id
}

TEST_F(AllocationServiceTest, GetAndListErrors) {
  v1::GetOrderRequest get;
  v1::GetOrderResponse got;
  EXPECT_EQ(stub_->GetOrder(Ctx().get(), get, &got).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  get.set_id("o-42");
  const grpc::Status missing = stub_->GetOrder(Ctx().get(), get, &got);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(missing.error_message(), HasSubstr("o-42"));
  v1::ListOrdersRequest list;
  list.set_state(v1::ORDER_STATE_UNSPECIFIED);
  v1::ListOrdersResponse listed;
  EXPECT_EQ(stub_->ListOrders(Ctx().get(), list, &listed).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(AllocationServiceTest, ListFiltersByState) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  ASSERT_TRUE(Submit(Request("r-2")).ok());
  v1::CancelOrderRequest cancel;
  cancel.set_id("o-1");
  v1::CancelOrderResponse cancelled;
  ASSERT_TRUE(stub_->CancelOrder(Ctx().get(), cancel, &cancelled).ok());
  v1::ListOrdersRequest list;
  list.set_state(v1::ORDER_STATE_QUEUED);
  v1::ListOrdersResponse queued;
  ASSERT_TRUE(stub_->ListOrders(Ctx().get(), list, &queued).ok());
  ASSERT_EQ(queued.orders_size(), 1);
  EXPECT_EQ(queued.orders(0).id(), "o-2");
}

TEST_F(AllocationServiceTest, ListPagesThroughEveryOrderOnceWithTokens) {
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(Submit(Request(absl::StrCat("r-", i))).ok());
  std::vector<std::string> seen;
  std::string token;
  int pages = 0;
  do {
    v1::ListOrdersRequest req;
    req.set_page_size(3);
    req.set_page_token(token);
    v1::ListOrdersResponse resp;
    ASSERT_TRUE(stub_->ListOrders(Ctx().get(), req, &resp).ok());
    EXPECT_LE(resp.orders_size(), 3);
    for (const v1::Order& o : resp.orders()) seen.push_back(o.id());
    token = resp.next_page_token();
    if (pages == 0) {
      ASSERT_TRUE(Submit(Request("r-late")).ok());  // appears on a later page
    }
    ASSERT_LT(++pages, 10);
  } while (!token.empty());
  EXPECT_THAT(seen, ElementsAre("o-1", "o-2", "o-3", "o-4", "o-5", "o-6", "o-7", "o-8"));
  EXPECT_EQ(pages, 3);
  // No page_size: the default page holds them all; no token then.
  v1::ListOrdersResponse all;
  ASSERT_TRUE(stub_->ListOrders(Ctx().get(), v1::ListOrdersRequest(), &all).ok());
  EXPECT_EQ(all.orders_size(), 8);
  EXPECT_TRUE(all.next_page_token().empty());
}

TEST_F(AllocationServiceTest, ListFiltersByStateAndForkliftAcrossPages) {
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(Submit(Request(absl::StrCat("r-", i))).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}, {"F2", "D3"}}, &assigned).ok());
  ASSERT_EQ(assigned.assignments_size(), 2);
  std::vector<std::string> queued;
  std::string token;
  do {
    v1::ListOrdersRequest req;
    req.set_state(v1::ORDER_STATE_QUEUED);
    req.set_page_size(1);
    req.set_page_token(token);
    v1::ListOrdersResponse resp;
    ASSERT_TRUE(stub_->ListOrders(Ctx().get(), req, &resp).ok());
    for (const v1::Order& o : resp.orders()) {
      EXPECT_EQ(o.state(), v1::ORDER_STATE_QUEUED);
      queued.push_back(o.id());
    }
    token = resp.next_page_token();
  } while (!token.empty() && queued.size() < 10);
  EXPECT_EQ(queued.size(), 2u);
  v1::ListOrdersRequest of_f1;
  of_f1.set_forklift_id("F1");
  v1::ListOrdersResponse f1;
  ASSERT_TRUE(stub_->ListOrders(Ctx().get(), of_f1, &f1).ok());
  ASSERT_EQ(f1.orders_size(), 1);
  EXPECT_EQ(f1.orders(0).forklift_id(), "F1");
  of_f1.set_forklift_id("F9");
  ASSERT_TRUE(stub_->ListOrders(Ctx().get(), of_f1, &f1).ok());
  EXPECT_EQ(f1.orders_size(), 0);
  // The counts, without a list.
  v1::CountOrdersResponse counts;
  ASSERT_TRUE(stub_->CountOrders(Ctx().get(), v1::CountOrdersRequest(), &counts).ok());
  EXPECT_EQ(counts.counts().total(), 4);
  EXPECT_EQ(counts.counts().queued(), 2);
  EXPECT_EQ(counts.counts().assigned(), 2);
  EXPECT_EQ(counts.counts().done(), 0);
}

TEST_F(AllocationServiceTest, BadPageSizeOrTokenIsInvalidArgument) {
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(Submit(Request(absl::StrCat("r-", i))).ok());
  v1::ListOrdersResponse resp;
  v1::ListOrdersRequest negative;
  negative.set_page_size(-1);
  grpc::Status s = stub_->ListOrders(Ctx().get(), negative, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("page_size"));
  for (const std::string token : {"garbage!", "bm90IGEgdG9rZW4", "djE6OTk5fC0xfA"}) {  // the last: position 999
    v1::ListOrdersRequest bad;
    bad.set_page_token(token);
    s = stub_->ListOrders(Ctx().get(), bad, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << token;
    EXPECT_THAT(s.error_message(), HasSubstr("page_token")) << token;
  }
  // A token used with other filters.
  v1::ListOrdersRequest first;
  first.set_page_size(1);
  ASSERT_TRUE(stub_->ListOrders(Ctx().get(), first, &resp).ok());
  ASSERT_FALSE(resp.next_page_token().empty());
  v1::ListOrdersRequest other;
  other.set_page_token(resp.next_page_token());
  other.set_state(v1::ORDER_STATE_DONE);
  s = stub_->ListOrders(Ctx().get(), other, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("other filters"));
  // Above the maximum: capped, not refused.
  v1::ListOrdersRequest huge;
  huge.set_page_size(1 << 30);
  EXPECT_TRUE(stub_->ListOrders(Ctx().get(), huge, &resp).ok());
}

TEST_F(AllocationServiceTest, CancelsAQueuedOrderButNotAFinalOne) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  v1::CancelOrderRequest cancel;
  cancel.set_id("o-1");
  cancel.set_time_s(5);
  v1::CancelOrderResponse resp;
  ASSERT_TRUE(stub_->CancelOrder(Ctx().get(), cancel, &resp).ok());
  EXPECT_EQ(resp.order().state(), v1::ORDER_STATE_CANCELLED);
  EXPECT_EQ(Get("o-1").state(), v1::ORDER_STATE_CANCELLED);
  const grpc::Status again = stub_->CancelOrder(Ctx().get(), cancel, &resp);
  EXPECT_EQ(again.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(again.error_message(), HasSubstr("ORDER_STATE_CANCELLED"));
  cancel.set_id("o-9");
  EXPECT_EQ(stub_->CancelOrder(Ctx().get(), cancel, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(AllocationServiceTest, ReportedStatesFollowTheLifecycle) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &assigned, 1).ok());
  ASSERT_EQ(assigned.assignments_size(), 1);
  ASSERT_TRUE(Report("o-1", v1::ORDER_STATE_IN_PROGRESS, "F1", 2).ok());
  ASSERT_TRUE(Report("o-1", v1::ORDER_STATE_DONE, "F1", 90).ok());
  const v1::Order done = Get("o-1");
  EXPECT_EQ(done.state(), v1::ORDER_STATE_DONE);
  EXPECT_EQ(done.forklift_id(), "F1");
  std::vector<v1::OrderState> states;
  for (const v1::OrderEvent& e : done.history()) states.push_back(e.state());
  EXPECT_THAT(states, ElementsAre(v1::ORDER_STATE_QUEUED, v1::ORDER_STATE_ASSIGNED, v1::ORDER_STATE_IN_PROGRESS,
                                  v1::ORDER_STATE_DONE));
  EXPECT_DOUBLE_EQ(done.history(3).time_s(), 90);
}

TEST_F(AllocationServiceTest, IllegalReportsAreRefused) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  ASSERT_TRUE(Submit(Request("r-2")).ok());
  const grpc::Status unassigned = Report("o-2", v1::ORDER_STATE_DONE, "F1");
  EXPECT_EQ(unassigned.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(unassigned.error_message(), HasSubstr("o-2"));
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &assigned, 10).ok());
  ASSERT_EQ(assigned.assignments_size(), 1);
  const std::string order = assigned.assignments(0).order_id();
  // Assigned -> done skips in_progress.
  const grpc::Status skipped = Report(order, v1::ORDER_STATE_DONE, "F1", 20);
  EXPECT_EQ(skipped.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(skipped.error_message(), HasSubstr("ORDER_STATE_ASSIGNED"));
  const grpc::Status other = Report(order, v1::ORDER_STATE_IN_PROGRESS, "F2", 20);
  EXPECT_EQ(other.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(other.error_message(), HasSubstr("F2"));
  EXPECT_EQ(Report(order, v1::ORDER_STATE_IN_PROGRESS, "F1", 5).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);  // earlier than the assignment
  EXPECT_EQ(Report(order, v1::ORDER_STATE_ASSIGNED, "F1", 20).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Report(order, v1::ORDER_STATE_CANCELLED, "F1", 20).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Report(order, v1::ORDER_STATE_UNSPECIFIED, "F1", 20).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Report(order, v1::ORDER_STATE_IN_PROGRESS, "", 20).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Report("o-77", v1::ORDER_STATE_IN_PROGRESS, "F1", 20).error_code(), grpc::StatusCode::NOT_FOUND);
  ASSERT_TRUE(Report(order, v1::ORDER_STATE_IN_PROGRESS, "F1", 20).ok());
  ASSERT_TRUE(Report(order, v1::ORDER_STATE_FAILED, "F1", 30).ok());
  const grpc::Status final_state = Report(order, v1::ORDER_STATE_QUEUED, "F1", 40);
  EXPECT_EQ(final_state.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(final_state.error_message(), HasSubstr("ORDER_STATE_FAILED"));
  EXPECT_EQ(Get(order).state(), v1::ORDER_STATE_FAILED);
}

// The orders of the paper's scenario style: shelves to docks, some with due
// times, sized for six forklifts at the depots.
v1::SizeFleetRequest PaperSizing() {
  v1::SizeFleetRequest req;
  const std::vector<std::tuple<std::string, std::string, int, double>> items = {
      {"A-01", "dock-1", 1, 120}, {"B-04", "dock-2", 2, 200}, {"C-08", "dock-3", 1, 120},
      {"D-02", "dock-1", 1, 150}, {"A-07", "dock-2", 1, 0},   {"C-03", "dock-3", 3, 300}};
  for (const auto& [pickup, dropoff, pallets, due] : items) {
    v1::OrderItem* item = req.add_items();
    item->set_pickup_station(pickup);
    item->set_dropoff_station(dropoff);
    item->set_pallets(pallets);
    if (due > 0) item->set_due_time_s(due);
  }
  for (const char* depot : {"D1", "D2", "D3", "D4", "D5", "D6"}) req.add_forklift_nodes(depot);
  return req;
}

TEST_F(AllocationServiceTest, SizeFleetAgreesWithTheCoreOnThePaperMap) {
  const v1::SizeFleetRequest req = PaperSizing();
  v1::SizeFleetResponse resp;
  ASSERT_TRUE(stub_->SizeFleet(Ctx().get(), req, &resp).ok());
  // The same question asked of the core directly, with the routing core's
  // turn-free travel times.
  ::forklane::routing::SippPlanner planner(*map_, motion_);
  const ::forklane::allocation::TravelTimeFn travel = [&](map::NodeIndex a, map::NodeIndex b) {
    const uint32_t t = (*planner.TimeToGoal(b))[a];
    return t == ::forklane::routing::SippPlanner::kUnreachableTime ? -1.0 : TicksToSeconds(t);
  };
  std::vector<::forklane::allocation::Order> orders;
  for (int i = 0; i < req.items_size(); ++i) {
    ::forklane::allocation::Order o;
    o.id = o.request_id = absl::StrCat("items[", i, "]");
    o.pickup_station = req.items(i).pickup_station();
    o.dropoff_station = req.items(i).dropoff_station();
    o.pallets = req.items(i).pallets();
    if (req.items(i).has_due_time_s()) o.due_time = SecondsToTicks(req.items(i).due_time_s());
    orders.push_back(o);
  }
  std::vector<map::NodeIndex> starts;
  for (const std::string& n : req.forklift_nodes()) starts.push_back(*map_->FindNode(n));
  absl::StatusOr<::forklane::allocation::FleetSizing> core = ::forklane::allocation::SizeFleet(
      orders, *map_, starts, travel, {motion_.load_seconds, motion_.unload_seconds}, 0);
  ASSERT_TRUE(core.ok()) << core.status();
  EXPECT_EQ(resp.forklifts_needed(), core->forklifts_needed);
  EXPECT_GE(resp.forklifts_needed(), 2);  // the due times need more than one forklift
  EXPECT_EQ(resp.feasible(), core->feasible);
  EXPECT_THAT(std::vector<std::string>(resp.late_orders().begin(), resp.late_orders().end()),
              ::testing::ContainerEq(core->late_orders));
  EXPECT_DOUBLE_EQ(resp.makespan_s(), core->makespan_s);
  EXPECT_EQ(resp.method(), core->method);
  EXPECT_GT(resp.makespan_s(), 0);
}

TEST_F(AllocationServiceTest, SizeFleetWithoutItemsSizesTheQueuedOrders) {
  const v1::SizeFleetRequest items = PaperSizing();
  for (int i = 0; i < items.items_size(); ++i) {
    v1::SubmitOrderRequest req = Request(absl::StrCat("r-", i), items.items(i).pickup_station(),
                                         items.items(i).dropoff_station(), items.items(i).pallets());
    if (items.items(i).has_due_time_s()) req.set_due_time_s(items.items(i).due_time_s());
    ASSERT_TRUE(Submit(req).ok());
  }
  v1::SizeFleetResponse from_items, from_queue;
  ASSERT_TRUE(stub_->SizeFleet(Ctx().get(), items, &from_items).ok());
  v1::SizeFleetRequest queued;
  queued.mutable_forklift_nodes()->CopyFrom(items.forklift_nodes());
  ASSERT_TRUE(stub_->SizeFleet(Ctx().get(), queued, &from_queue).ok());
  EXPECT_EQ(from_queue.forklifts_needed(), from_items.forklifts_needed());
  EXPECT_DOUBLE_EQ(from_queue.makespan_s(), from_items.makespan_s());
  EXPECT_EQ(from_queue.feasible(), from_items.feasible());
}

TEST_F(AllocationServiceTest, SizeFleetErrors) {
  v1::SizeFleetRequest no_forklifts = PaperSizing();
  no_forklifts.clear_forklift_nodes();
  v1::SizeFleetResponse resp;
  EXPECT_EQ(stub_->SizeFleet(Ctx().get(), no_forklifts, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  v1::SizeFleetRequest bad_node = PaperSizing();
  bad_node.set_forklift_nodes(2, "X9");
  const grpc::Status node = stub_->SizeFleet(Ctx().get(), bad_node, &resp);
  EXPECT_EQ(node.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(node.error_message(), HasSubstr("forklift_nodes[2]"));
  v1::SizeFleetRequest bad_station = PaperSizing();
  bad_station.mutable_items(1)->set_pickup_station("Q-01");
  const grpc::Status station = stub_->SizeFleet(Ctx().get(), bad_station, &resp);
  EXPECT_EQ(station.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(station.error_message(), HasSubstr("Q-01"));
  v1::SizeFleetRequest bad_due = PaperSizing();
  bad_due.mutable_items(3)->set_due_time_s(-2);
  const grpc::Status due = stub_->SizeFleet(Ctx().get(), bad_due, &resp);
  EXPECT_EQ(due.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(due.error_message(), HasSubstr("items[3].due_time_s"));
}

TEST_F(AllocationServiceTest, AssignsEachOrderToExactlyOneForklift) {
  ASSERT_TRUE(Submit(Request("r-1", "A-01", "dock-1", 2)).ok());
  ASSERT_TRUE(Submit(Request("r-2", "B-05", "dock-2")).ok());
  ASSERT_TRUE(Submit(Request("r-3", "C-02", "dock-3")).ok());
  ASSERT_TRUE(Submit(Request("r-4", "D-08", "dock-1")).ok());
  v1::AssignOrdersResponse resp;
  ASSERT_TRUE(Assign({{"F1", "D1"}, {"F2", "D3"}, {"F3", "D6"}}, &resp).ok());
  ASSERT_EQ(resp.assignments_size(), 3);
  ASSERT_EQ(resp.unassigned_orders_size(), 1);
  std::set<std::string> orders, forklifts;
  for (const v1::Assignment& a : resp.assignments()) {
    orders.insert(a.order_id());
    forklifts.insert(a.forklift_id());
    const v1::Order stored = Get(a.order_id());
    EXPECT_EQ(stored.state(), v1::ORDER_STATE_ASSIGNED);
    EXPECT_EQ(stored.forklift_id(), a.forklift_id());
    EXPECT_EQ(a.stops_size(), 2 * stored.pallets());
    EXPECT_EQ(a.stops(0).station(), stored.pickup_station());
    EXPECT_EQ(a.stops(0).kind(), v1::STOP_KIND_LOAD);
    EXPECT_EQ(a.stops(1).station(), stored.dropoff_station());
    EXPECT_EQ(a.stops(1).kind(), v1::STOP_KIND_UNLOAD);
  }
  EXPECT_EQ(orders.size(), 3u);
  EXPECT_EQ(forklifts.size(), 3u);
  EXPECT_EQ(orders.count(resp.unassigned_orders(0)), 0u);
  EXPECT_EQ(Get(resp.unassigned_orders(0)).state(), v1::ORDER_STATE_QUEUED);
  // A forklift that holds an order is not idle.
  const grpc::Status busy = Assign({{"F2", "D3"}}, &resp);
  EXPECT_EQ(busy.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(busy.error_message(), HasSubstr("F2"));
  // The last order goes to a new forklift; then nothing is left.
  v1::AssignOrdersResponse last;
  ASSERT_TRUE(Assign({{"F4", "D2"}}, &last).ok());
  ASSERT_EQ(last.assignments_size(), 1);
  EXPECT_EQ(last.assignments(0).order_id(), resp.unassigned_orders(0));
}

// Given a routing service, assignment costs come from its TravelTimes: a
// routing service whose forklifts drive at half speed doubles the approach.
TEST_F(AllocationServiceTest, TravelTimesComeFromRoutingWhenGiven) {
  ASSERT_TRUE(Submit(Request("r-1", "D-08", "dock-1")).ok());
  v1::AssignOrdersResponse local;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &local).ok());
  ASSERT_EQ(local.assignments_size(), 1);

  map::MotionModel slow;
  slow.max_speed_mps = 0.5;
  Metrics routing_metrics("routing");
  ::forklane::services::routing::RoutingService routing_service(*map_, slow, routing_metrics);
  absl::StatusOr<std::unique_ptr<ServerRunner>> routing_server = ServerRunner::Start({"127.0.0.1:0", {}}, {&routing_service});
  ASSERT_TRUE(routing_server.ok());
  routing_peer_ = ::forklane::routing::v1::Routing::NewStub(
      grpc::CreateChannel((*routing_server)->target(), grpc::InsecureChannelCredentials()));
  Stop();
  Start(":memory:");
  ASSERT_TRUE(Submit(Request("r-1", "D-08", "dock-1")).ok());
  v1::AssignOrdersResponse remote;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &remote).ok());
  ASSERT_EQ(remote.assignments_size(), 1);
  EXPECT_NEAR(remote.assignments(0).cost_s(), 2 * local.assignments(0).cost_s(), 0.01);
  EXPECT_GT(local.assignments(0).cost_s(), 10.0);
  Stop();
  routing_peer_.reset();
  (*routing_server)->Shutdown(absl::Seconds(1));
}

TEST_F(AllocationServiceTest, WatchOrdersStreamsEveryCommittedChangeAndResumes) {
  auto ctx = Ctx();
  auto stream = stub_->WatchOrders(ctx.get(), v1::WatchOrdersRequest());
  stream->WaitForInitialMetadata();  // subscribed: sent once the server follows the log
  v1::Order order;
  ASSERT_TRUE(Submit(Request("r-1"), &order).ok());
  ASSERT_TRUE(Submit(Request("r-1")).ok());  // a retry changes nothing: no update
  v1::CancelOrderRequest cancel;
  cancel.set_id(order.id());
  v1::CancelOrderResponse cancelled;
  ASSERT_TRUE(stub_->CancelOrder(Ctx().get(), cancel, &cancelled).ok());
  v1::OrderUpdate first, second;
  ASSERT_TRUE(stream->Read(&first));
  ASSERT_TRUE(stream->Read(&second));
  EXPECT_EQ(first.seq(), 1);
  EXPECT_EQ(first.order().state(), v1::ORDER_STATE_QUEUED);
  EXPECT_EQ(second.seq(), 2);
  EXPECT_EQ(second.order().id(), order.id());
  EXPECT_EQ(second.order().state(), v1::ORDER_STATE_CANCELLED);
  ctx->TryCancel();
  (void)stream->Finish();
  // Resuming after seq 1 replays the cancellation.
  auto again_ctx = Ctx();
  v1::WatchOrdersRequest resume;
  resume.set_after_seq(1);
  auto again = stub_->WatchOrders(again_ctx.get(), resume);
  v1::OrderUpdate replayed;
  ASSERT_TRUE(again->Read(&replayed));
  EXPECT_EQ(replayed.seq(), 2);
  EXPECT_EQ(replayed.order().state(), v1::ORDER_STATE_CANCELLED);
  again_ctx->TryCancel();
  (void)again->Finish();
}

// An order no path can serve is refused at submission, not failed later.
TEST_F(AllocationServiceTest, OrderThatNoForkliftCanCarryOutIsRefused) {
  Stop();
  absl::StatusOr<map::WarehouseMap> islands = map::ParseMapJson(R"({"name": "islands",
      "nodes": [{"id": "a", "x": 0, "y": 0, "kind": "shelf"}, {"id": "b", "x": 5, "y": 0},
                {"id": "c", "x": 20, "y": 0}, {"id": "d", "x": 25, "y": 0, "kind": "unloading"}],
      "arcs": [{"from": "a", "to": "b"}, {"from": "c", "to": "d"}],
      "stations": [{"id": "L", "node": "a", "kind": "loading"}, {"id": "U", "node": "d", "kind": "unloading"}]})",
                                                                "islands.json");
  ASSERT_TRUE(islands.ok()) << islands.status();
  map_ = std::make_unique<map::WarehouseMap>(std::move(*islands));
  Start(":memory:");
  const grpc::Status refused = Submit(Request("r-1", "L", "U"));
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), HasSubstr("'U' cannot be reached from pickup station 'L'"));
  EXPECT_TRUE(List().empty());
}

// An order of several pallets drives back from the dropoff between its trips:
// without a way back it could never be carried out, so it is refused too.
TEST_F(AllocationServiceTest, MultiPalletOrderWithoutAWayBackIsRefused) {
  Stop();
  absl::StatusOr<map::WarehouseMap> one_way = map::ParseMapJson(R"({"name": "one-way",
      "nodes": [{"id": "c", "x": 0, "y": 5}, {"id": "a", "x": 0, "y": 0, "kind": "shelf"},
                {"id": "b", "x": 5, "y": 0}, {"id": "d", "x": 10, "y": 0, "kind": "unloading"}],
      "arcs": [{"from": "c", "to": "a", "two_way": false}, {"from": "a", "to": "b", "two_way": false},
               {"from": "b", "to": "d", "two_way": false}],
      "stations": [{"id": "L", "node": "a", "kind": "loading"}, {"id": "U", "node": "d", "kind": "unloading"}]})",
                                                                 "one-way.json");
  ASSERT_TRUE(one_way.ok()) << one_way.status();
  map_ = std::make_unique<map::WarehouseMap>(std::move(*one_way));
  Start(":memory:");
  const grpc::Status one = Submit(Request("r-1", "L", "U", 1));
  ASSERT_TRUE(one.ok()) << one.error_message();
  const grpc::Status refused = Submit(Request("r-2", "L", "U", 2));
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(refused.error_message(), HasSubstr("order 'r-2'"));
  EXPECT_THAT(refused.error_message(), HasSubstr("'L' cannot be reached from dropoff station 'U'"));
  EXPECT_EQ(List().size(), 1u);
}

TEST_F(AllocationServiceTest, EmptyStationIsInvalidArgument) {
  const grpc::Status pickup = Submit(Request("r-1", "", "dock-1"));
  EXPECT_EQ(pickup.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(pickup.error_message(), HasSubstr("order 'r-1': empty pickup_station"));
  const grpc::Status dropoff = Submit(Request("r-2", "A-01", ""));
  EXPECT_EQ(dropoff.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(dropoff.error_message(), HasSubstr("empty dropoff_station"));
  EXPECT_TRUE(List().empty());
}

// The dispatcher catches up on a DONE the fleet monitor could not report: an
// idle forklift whose last finished order is the one it holds in progress.
TEST_F(AllocationServiceTest, DispatcherCatchesUpOnADoneTheMonitorCouldNotReport) {
  v1::Order order;
  ASSERT_TRUE(Submit(Request("r-1"), &order).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &assigned).ok());
  ASSERT_TRUE(Report(order.id(), v1::ORDER_STATE_IN_PROGRESS, "F1", 1).ok());
  testing::FakeClock clock(5000);
  Dispatcher dispatcher(*map_, clock, *service_, nullptr, nullptr, *metrics_);
  auto listing = [](fleet::v1::ForkliftState state, const std::string& last_done) {
    fleet::v1::ListForkliftsResponse fleet;
    fleet::v1::ForkliftStatus* f = fleet.add_forklifts();
    f->set_forklift_id("F1");
    f->set_state(state);
    f->set_last_node("D1");
    f->set_last_done_order_id(last_done);
    return fleet;
  };
  // Still driving, or idle after another order: nothing to catch up.
  EXPECT_THAT(dispatcher.Reconcile(listing(fleet::v1::FORKLIFT_STATE_MOVING, order.id())), ::testing::IsEmpty());
  EXPECT_THAT(dispatcher.Reconcile(listing(fleet::v1::FORKLIFT_STATE_IDLE, "o-99")), ::testing::IsEmpty());
  EXPECT_EQ(Get(order.id()).state(), v1::ORDER_STATE_IN_PROGRESS);
  // Idle, and done with the order it holds here.
  EXPECT_THAT(dispatcher.Reconcile(listing(fleet::v1::FORKLIFT_STATE_IDLE, order.id())), ElementsAre(order.id()));
  EXPECT_EQ(Get(order.id()).state(), v1::ORDER_STATE_DONE);
  EXPECT_THAT(Scrape(), HasSubstr("forklane_allocation_orders_completed_total 1"));
  // Once is enough.
  EXPECT_THAT(dispatcher.Reconcile(listing(fleet::v1::FORKLIFT_STATE_IDLE, order.id())), ::testing::IsEmpty());
}

// Issue 13: while orders kept arriving, every assignment round failed with
// "order 'o-14': time 235173 ms is before its last event at 235416 ms": a
// round takes its time first, then (after a call to routing and the lock)
// assigns every queued order, including those submitted meanwhile, stamped
// later. Such an order now waits for the next round; the others are assigned.
TEST_F(AllocationServiceTest, SteadyOrderStreamDuringRoundsNeverStallsAssignment) {
  const std::vector<std::pair<std::string, std::string>> docks = {{"A-01", "dock-1"}, {"B-05", "dock-2"},
                                                                   {"C-02", "dock-3"}, {"D-08", "dock-1"}};
  int assigned = 0;
  for (int round = 0; round < 8; ++round) {
    const double now = 10.0 * (round + 1);
    // One order before the round's time, and one "during" the round: after it.
    for (const double at : {now - 5, now + 0.25}) {
      v1::SubmitOrderRequest req = Request(absl::StrCat("r-", round, "-", at), docks[round % 4].first,
                                           docks[round % 4].second);
      req.set_time_s(at);
      ASSERT_TRUE(Submit(req).ok());
    }
    v1::AssignOrdersResponse resp;
    const std::string forklift = absl::StrCat("F", round);
    const grpc::Status s = Assign({{forklift, "D1"}, {forklift + "b", "D3"}}, &resp, now);
    ASSERT_TRUE(s.ok()) << "round " << round << ": " << s.error_message();
    assigned += resp.assignments_size();
    for (const v1::Assignment& a : resp.assignments()) EXPECT_LE(Get(a.order_id()).created_s(), now);
    // Through the dispatcher's entry point too.
    v1::SubmitOrderRequest late = Request(absl::StrCat("late-", round), docks[(round + 1) % 4].first,
                                          docks[(round + 1) % 4].second);
    late.set_time_s(now + 0.5);
    ASSERT_TRUE(Submit(late).ok());
    absl::StatusOr<std::vector<DispatchItem>> items =
        service_->AssignIdle({{absl::StrCat("G", round), *map_->FindNode("D6")}}, SecondsToTicks(now), {});
    ASSERT_TRUE(items.ok()) << "round " << round << ": " << items.status();
    assigned += static_cast<int>(items->size());
  }
  // Every round assigned what existed at its time: nothing stalled.
  EXPECT_GE(assigned, 8 * 2);
}

// One order that cannot be assigned (here: its queued event lies in the far
// future, a client's clock gone wrong) does not fail the round for the others.
TEST_F(AllocationServiceTest, OneOrderFromTheFutureDoesNotFailTheRound) {
  v1::SubmitOrderRequest future = Request("r-future", "A-01", "dock-1");
  future.set_time_s(1e6);
  ASSERT_TRUE(Submit(future).ok());
  v1::SubmitOrderRequest now = Request("r-now", "B-05", "dock-2");
  now.set_time_s(1);
  ASSERT_TRUE(Submit(now).ok());
  v1::AssignOrdersResponse resp;
  const grpc::Status s = Assign({{"F1", "D1"}, {"F2", "D3"}}, &resp, 2);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(resp.assignments_size(), 1);
  EXPECT_EQ(resp.assignments(0).order_id(), "o-2");
  EXPECT_EQ(Get("o-1").state(), v1::ORDER_STATE_QUEUED);
}

TEST_F(AllocationServiceTest, AssignOrdersErrors) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  v1::AssignOrdersResponse resp;
  const grpc::Status node = Assign({{"F1", "nowhere"}}, &resp);
  EXPECT_EQ(node.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(node.error_message(), HasSubstr("nowhere"));
  const grpc::Status no_id = Assign({{"", "D1"}}, &resp);
  EXPECT_EQ(no_id.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(no_id.error_message(), HasSubstr("forklifts[0].forklift_id"));
  EXPECT_EQ(Assign({{"F1", "D1"}, {"F1", "D2"}}, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Get("o-1").state(), v1::ORDER_STATE_QUEUED);
}

TEST_F(AllocationServiceTest, ReleasingAForkliftRequeuesItsUnfinishedOrders) {
  ASSERT_TRUE(Submit(Request("r-1", "A-01", "dock-1")).ok());
  ASSERT_TRUE(Submit(Request("r-2", "D-08", "dock-3")).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}, {"F2", "D6"}}, &assigned).ok());
  ASSERT_EQ(assigned.assignments_size(), 2);
  const std::string f1_order = assigned.assignments(0).forklift_id() == "F1" ? assigned.assignments(0).order_id()
                                                                             : assigned.assignments(1).order_id();
  const std::string f2_order = f1_order == "o-1" ? "o-2" : "o-1";
  ASSERT_TRUE(Report(f1_order, v1::ORDER_STATE_IN_PROGRESS, "F1", 3).ok());
  v1::ReleaseForkliftRequest release;
  release.set_forklift_id("F1");
  release.set_time_s(4);
  v1::ReleaseForkliftResponse released;
  ASSERT_TRUE(stub_->ReleaseForklift(Ctx().get(), release, &released).ok());
  EXPECT_THAT(std::vector<std::string>(released.requeued_orders().begin(), released.requeued_orders().end()),
              ElementsAre(f1_order));
  const v1::Order requeued = Get(f1_order);
  EXPECT_EQ(requeued.state(), v1::ORDER_STATE_QUEUED);
  EXPECT_EQ(requeued.forklift_id(), "");
  EXPECT_EQ(Get(f2_order).state(), v1::ORDER_STATE_ASSIGNED);
  // Releasing it again requeues nothing; an empty id is refused.
  ASSERT_TRUE(stub_->ReleaseForklift(Ctx().get(), release, &released).ok());
  EXPECT_EQ(released.requeued_orders_size(), 0);
  release.set_forklift_id("");
  EXPECT_EQ(stub_->ReleaseForklift(Ctx().get(), release, &released).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
}

// The fleet monitor's clock may be a few milliseconds behind allocation's:
// a release dated before the order's last event still requeues it (at that
// event's time), so that no order of a forklift taken out is lost.
TEST_F(AllocationServiceTest, ReleaseDatedBeforeTheLastEventStillRequeues) {
  ASSERT_TRUE(Submit(Request("r-1", "A-01", "dock-1")).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &assigned).ok());
  ASSERT_EQ(assigned.assignments_size(), 1);
  const std::string order = assigned.assignments(0).order_id();
  ASSERT_TRUE(Report(order, v1::ORDER_STATE_IN_PROGRESS, "F1", 10).ok());
  v1::ReleaseForkliftRequest release;
  release.set_forklift_id("F1");
  release.set_time_s(9.4);
  v1::ReleaseForkliftResponse released;
  const grpc::Status s = stub_->ReleaseForklift(Ctx().get(), release, &released);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_THAT(std::vector<std::string>(released.requeued_orders().begin(), released.requeued_orders().end()),
              ElementsAre(order));
  const v1::Order requeued = Get(order);
  EXPECT_EQ(requeued.state(), v1::ORDER_STATE_QUEUED);
  ASSERT_GE(requeued.history_size(), 1);
  EXPECT_DOUBLE_EQ(requeued.history(requeued.history_size() - 1).time_s(), 10.0);
}

TEST_F(AllocationServiceTest, OrdersSurviveARestartOnTheSameDatabase) {
  const std::string path = ::testing::TempDir() + "/allocation_restart_" + std::to_string(getpid()) + ".db";
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((path + suffix).c_str());
  Stop();
  Start(path);
  ASSERT_TRUE(Submit(Request("r-1", "A-01", "dock-1", 2)).ok());
  ASSERT_TRUE(Submit(Request("r-2", "B-02", "dock-2")).ok());
  ASSERT_TRUE(Submit(Request("r-3", "C-02", "dock-3")).ok());
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}}, &assigned, 1).ok());
  ASSERT_EQ(assigned.assignments_size(), 1);
  ASSERT_TRUE(Report(assigned.assignments(0).order_id(), v1::ORDER_STATE_IN_PROGRESS, "F1", 2).ok());
  v1::CancelOrderRequest cancel;
  cancel.set_id(assigned.unassigned_orders(0));
  v1::CancelOrderResponse cancelled;
  ASSERT_TRUE(stub_->CancelOrder(Ctx().get(), cancel, &cancelled).ok());
  std::vector<std::string> before;
  for (const v1::Order& o : List()) before.push_back(o.DebugString());
  Stop();
  Start(path);
  std::vector<std::string> after;
  for (const v1::Order& o : List()) after.push_back(o.DebugString());
  EXPECT_EQ(after, before);
  ASSERT_EQ(after.size(), 3u);
  // The id sequence continues, and retries are still recognized.
  v1::Order fourth, retry;
  ASSERT_TRUE(Submit(Request("r-4"), &fourth).ok());
  EXPECT_EQ(fourth.id(), "o-4");
  ASSERT_TRUE(Submit(Request("r-2", "B-02", "dock-2"), &retry).ok());
  EXPECT_EQ(retry.id(), "o-2");
  Stop();
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((path + suffix).c_str());
}

TEST_F(AllocationServiceTest, MetricsCountWhatHappenedAndPassPromtool) {
  ASSERT_TRUE(Submit(Request("r-1")).ok());
  ASSERT_TRUE(Submit(Request("r-1")).ok());  // a retry: not a new submission
  ASSERT_TRUE(Submit(Request("r-2", "B-01", "dock-2")).ok());
  ASSERT_TRUE(Submit(Request("r-3", "C-01", "dock-3")).ok());
  EXPECT_EQ(Submit(Request("r-4", "Z-99")).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::AssignOrdersResponse assigned;
  ASSERT_TRUE(Assign({{"F1", "D1"}, {"F2", "D2"}}, &assigned).ok());
  ASSERT_EQ(assigned.assignments_size(), 2);
  const std::string done = assigned.assignments(0).order_id();
  ASSERT_TRUE(Report(done, v1::ORDER_STATE_IN_PROGRESS, "F1", 1).ok());
  ASSERT_TRUE(Report(done, v1::ORDER_STATE_DONE, "F1", 2).ok());
  const std::string text = Scrape();
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(text, HasSubstr("forklane_allocation_orders_submitted_total 3\n"));
  EXPECT_THAT(text, HasSubstr("forklane_allocation_assignments_total 2\n"));
  EXPECT_THAT(text, HasSubstr("forklane_allocation_orders_completed_total 1\n"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_allocation_orders{state="queued"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_allocation_orders{state="assigned"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_allocation_orders{state="done"} 1)"));
  EXPECT_THAT(text, HasSubstr(R"(forklane_allocation_orders{state="cancelled"} 0)"));
  EXPECT_THAT(text, HasSubstr(
      R"(forklane_rpc_server_handled_total{code="OK",method="SubmitOrder",service="allocation"} 4)"));
  EXPECT_THAT(text, HasSubstr(
      R"(forklane_rpc_server_handled_total{code="NOT_FOUND",method="SubmitOrder",service="allocation"} 1)"));
  // promtool's lint of the exposition (naming conventions, types, help).
  const std::string path = ::testing::TempDir() + "/allocation_metrics_" + std::to_string(getpid()) + ".txt";
  const forklane::testing::CommandResult lint = forklane::testing::PromtoolCheckMetrics(FL_PROMTOOL, text, path);
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  unlink(path.c_str());
}

// The real binary: serves, then exits 0 on SIGTERM.
TEST(AllocationBinaryTest, StopsGracefullyOnSigterm) {
  const std::string map = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json";
  const std::string listen = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  const std::string db = ::testing::TempDir() + "/allocation_binary_" + std::to_string(getpid()) + ".db";
  std::vector<std::string> args = {FL_ALLOCATION_BINARY, "--map", map, "--db", db, "--listen", listen,
                                   "--metrics_listen", "127.0.0.1:0", "--log_level", "warn"};
  forklane::testing::ChildProcess server(args);
  ASSERT_TRUE(server.started());
  EXPECT_TRUE(forklane::testing::WaitServing(listen)) << "the server did not come up on " << listen;
  const int status = server.Stop(SIGTERM);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(access(db.c_str(), F_OK), 0) << "the database was not created";
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((db + suffix).c_str());
}

// Commit before the reply, with group commits: every order the binary
// acknowledged is in its database after a SIGKILL in the middle of many
// concurrent submissions (and the orders it did not acknowledge may or may
// not be; none is half there: each loads back whole).
TEST(AllocationBinaryTest, EveryAcknowledgedOrderSurvivesASigkillUnderConcurrentSubmission) {
  const std::string map = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json";
  const std::string listen = absl::StrCat("127.0.0.1:", forklane::testing::FreePort());
  const std::string db = ::testing::TempDir() + "/allocation_sigkill_" + std::to_string(getpid()) + ".db";
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((db + suffix).c_str());
  std::vector<std::string> args = {FL_ALLOCATION_BINARY, "--map", map, "--db", db, "--listen", listen,
                                   "--metrics_listen", "127.0.0.1:0", "--log_level", "warn"};
  forklane::testing::ChildProcess server(args);
  ASSERT_TRUE(server.started());
  ASSERT_TRUE(forklane::testing::WaitServing(listen)) << "the server did not come up on " << listen;

  constexpr int kThreads = 16;
  constexpr int kPerThread = 400;  // bounded; the kill comes long before
  std::atomic<int> acknowledged{0};
  std::vector<std::vector<std::string>> acked(kThreads);
  std::vector<std::thread> clients;
  for (int t = 0; t < kThreads; ++t) {
    clients.emplace_back([&, t] {
      auto stub = v1::TaskAllocation::NewStub(grpc::CreateChannel(listen, grpc::InsecureChannelCredentials()));
      for (int i = 0; i < kPerThread; ++i) {
        v1::SubmitOrderRequest req;
        req.set_request_id(absl::StrCat("kill-", t, "-", i));
        req.set_pickup_station("A-01");
        req.set_dropoff_station("dock-1");
        req.set_time_s(i);
        v1::SubmitOrderResponse resp;
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
        if (!stub->SubmitOrder(&ctx, req, &resp).ok()) return;  // the server is gone
        acked[t].push_back(req.request_id());
        ++acknowledged;
      }
    });
  }
  // Killed in full flight: some hundreds acknowledged, more on the way.
  EXPECT_TRUE(forklane::testing::WaitUntil([&] { return acknowledged.load() >= 300; }));
  const int status = server.Stop(SIGKILL);
  for (std::thread& c : clients) c.join();
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

  absl::StatusOr<std::unique_ptr<OrderStore>> store = OrderStore::Open(db);
  ASSERT_TRUE(store.ok()) << store.status();
  absl::StatusOr<std::vector<StoredOrder>> stored = (*store)->Load();
  ASSERT_TRUE(stored.ok()) << stored.status();
  std::set<std::string> in_db;
  for (const StoredOrder& o : *stored) {
    in_db.insert(o.order.request_id);
    EXPECT_EQ(o.events.size(), 1u) << o.order.id;  // whole: the order and its first event
  }
  int checked = 0;
  for (const std::vector<std::string>& ids : acked) {
    for (const std::string& id : ids) {
      EXPECT_EQ(in_db.count(id), 1u) << "acknowledged order " << id << " was lost";
      ++checked;
    }
  }
  EXPECT_GE(checked, 300);
  // And the service starts again on that file, with every order.
  store->reset();
  forklane::testing::ChildProcess again(args);
  ASSERT_TRUE(again.started());
  ASSERT_TRUE(forklane::testing::WaitServing(listen));
  auto stub = v1::TaskAllocation::NewStub(grpc::CreateChannel(listen, grpc::InsecureChannelCredentials()));
  v1::CountOrdersResponse counts;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub->CountOrders(&ctx, v1::CountOrdersRequest(), &counts).ok());
  EXPECT_EQ(counts.counts().total(), static_cast<int>(stored->size()));
  EXPECT_EQ(WEXITSTATUS(again.Stop(SIGTERM)), 0);
  for (const char* suffix : {"", "-wal", "-shm"}) unlink((db + suffix).c_str());
}

TEST(AllocationBinaryTest, MissingMapIsAnError) {
  const forklane::testing::CommandResult run = forklane::testing::RunCommand(
      absl::StrCat(FL_ALLOCATION_BINARY, " --listen 127.0.0.1:0 --db :memory:"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.output, HasSubstr("--map is required"));
}

}  // namespace
}  // namespace forklane::services::allocation
