// The dispatcher's battery rules (services/allocation/dispatcher.h; Fig. 3 of
// the paper: "to a charger when the battery asks") over real gRPC on
// loopback: the real routing service plans the missions, and a fleet monitor
// whose listing the test writes (battery levels included) records the routes
// dispatched to it. Also the binary's refusal of bad --charge_below and
// --charged_above values.
#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "core/map/map_json.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "services/allocation/allocation_service.h"
#include "services/allocation/dispatcher.h"
#include "services/allocation/order_store.h"
#include "services/common/metrics.h"
#include "services/common/server_runner.h"
#include "services/routing/routing_service.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/metrics_check.h"
#include "tests/testing/process.h"
#include "tests/testing/routing_calls.h"
#include "tests/testing/wait.h"

namespace forklane::services::allocation {
namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;
namespace v1 = ::forklane::allocation::v1;
namespace fleet_v1 = ::forklane::fleet::v1;
namespace routing_v1 = ::forklane::routing::v1;

// A fleet monitor that lists what the test set and records every Dispatch.
class ListingFleetMonitor final : public fleet_v1::FleetMonitor::Service {
 public:
  void SetFleet(const fleet_v1::ListForkliftsResponse& fleet) {
    absl::MutexLock lock(&mu_);
    fleet_ = fleet;
  }
  std::vector<fleet_v1::DispatchRequest> dispatched() const {
    absl::MutexLock lock(&mu_);
    return dispatched_;
  }

  // From now on a listing with the routes carries a route of 6.7 MB besides:
  // a busy fleet's, more than a client takes in one message by default.
  void ListLongRoutes() {
    absl::MutexLock lock(&mu_);
    long_routes_ = true;
  }

  grpc::Status ListForklifts(grpc::ServerContext*, const fleet_v1::ListForkliftsRequest* request,
                             fleet_v1::ListForkliftsResponse* response) override {
    absl::MutexLock lock(&mu_);
    *response = fleet_;
    if (request->view() == fleet_v1::FORKLIFT_STATUS_VIEW_BASIC) {
      for (fleet_v1::ForkliftStatus& f : *response->mutable_forklifts()) f.clear_route();
    } else if (long_routes_) {
      fleet_v1::ForkliftStatus* busy = response->add_forklifts();
      busy->set_forklift_id("F-busy");
      busy->set_state(fleet_v1::FORKLIFT_STATE_MOVING);
      for (int i = 0; i < 250000; ++i) busy->mutable_route()->add_waypoints()->set_node(absl::StrCat("W-", i % 10, "-long-name-of-a-node"));
    }
    return grpc::Status::OK;
  }
  // From now on a Dispatch returns only once `n` are in flight together (or
  // its caller gave up): a round that sends its missions one after the other
  // never gets there.
  void HoldDispatchesUntil(int n) {
    absl::MutexLock lock(&mu_);
    hold_until_ = n;
  }
  int most_in_flight() const {
    absl::MutexLock lock(&mu_);
    return most_in_flight_;
  }
  // From now on every Dispatch answers `status` (OK: as usual).
  void AnswerDispatches(grpc::Status status) {
    absl::MutexLock lock(&mu_);
    answer_ = std::move(status);
  }
  // When each dispatch came, on `clock` (once set).
  void Timestamp(const testing::FakeClock* clock) {
    absl::MutexLock lock(&mu_);
    clock_ = clock;
  }
  std::vector<Ticks> received_at() const {
    absl::MutexLock lock(&mu_);
    return received_at_;
  }

  grpc::Status Dispatch(grpc::ServerContext* ctx, const fleet_v1::DispatchRequest* request,
                        fleet_v1::DispatchResponse*) override {
    absl::MutexLock lock(&mu_);
    ++in_flight_;
    most_in_flight_ = std::max(most_in_flight_, in_flight_);
    auto enough = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return most_in_flight_ >= hold_until_; };
    while (!enough() && !ctx->IsCancelled()) mu_.AwaitWithTimeout(absl::Condition(&enough), absl::Milliseconds(50));
    --in_flight_;
    if (!enough()) return grpc::Status(grpc::StatusCode::CANCELLED, "the caller gave up");
    if (!answer_.ok()) return answer_;
    dispatched_.push_back(*request);
    received_at_.push_back(clock_ != nullptr ? clock_->Peek() : 0);
    return grpc::Status::OK;
  }

 private:
  mutable absl::Mutex mu_;
  fleet_v1::ListForkliftsResponse fleet_ ABSL_GUARDED_BY(mu_);
  std::vector<fleet_v1::DispatchRequest> dispatched_ ABSL_GUARDED_BY(mu_);
  int hold_until_ ABSL_GUARDED_BY(mu_) = 0;
  bool long_routes_ ABSL_GUARDED_BY(mu_) = false;
  int in_flight_ ABSL_GUARDED_BY(mu_) = 0;
  int most_in_flight_ ABSL_GUARDED_BY(mu_) = 0;
  const testing::FakeClock* clock_ ABSL_GUARDED_BY(mu_) = nullptr;
  std::vector<Ticks> received_at_ ABSL_GUARDED_BY(mu_);
  grpc::Status answer_ ABSL_GUARDED_BY(mu_);
};

// Two chargers at the ends of a corridor: C1 at x = 0, C2 at x = 20.
constexpr char kTwoChargers[] = R"({"name": "two-chargers",
    "nodes": [{"id": "C1", "x": 0, "y": 0, "kind": "charger"}, {"id": "n1", "x": 5, "y": 0},
              {"id": "n2", "x": 8, "y": 0}, {"id": "n3", "x": 14, "y": 0},
              {"id": "C2", "x": 20, "y": 0, "kind": "charger"}],
    "arcs": [{"from": "C1", "to": "n1"}, {"from": "n1", "to": "n2"}, {"from": "n2", "to": "n3"},
             {"from": "n3", "to": "C2"}],
    "stations": [{"id": "charger-1", "node": "C1", "kind": "charger"},
                 {"id": "charger-2", "node": "C2", "kind": "charger"}]})";

class DispatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<map::WarehouseMap> m =
        map::LoadMapJson(std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json");
    ASSERT_TRUE(m.ok()) << m.status();
    Start(std::move(*m));
  }
  void TearDown() override { Stop(); }

  // Serves allocation, routing and the fleet monitor on `m`.
  void Start(map::WarehouseMap m) {
    map_ = std::make_unique<map::WarehouseMap>(std::move(m));
    absl::StatusOr<std::unique_ptr<OrderStore>> store = OrderStore::Open(":memory:");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
    metrics_ = std::make_unique<Metrics>("allocation");
    ASSERT_TRUE(metrics_->Expose("127.0.0.1:0").ok());
    absl::StatusOr<std::unique_ptr<AllocationService>> service =
        AllocationService::Create(*map_, motion_, *store_, *metrics_);
    ASSERT_TRUE(service.ok()) << service.status();
    service_ = std::move(*service);
    routing_metrics_ = std::make_unique<Metrics>("routing");
    routing_service_ = std::make_unique<routing::RoutingService>(*map_, motion_, *routing_metrics_);
    monitor_ = std::make_unique<ListingFleetMonitor>();
    absl::StatusOr<std::unique_ptr<ServerRunner>> server = ServerRunner::Start(
        {"127.0.0.1:0", {}}, {service_.get(), routing_service_.get(), monitor_.get()});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    server_->SetServing(true);
    auto channel = grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials());
    allocation_ = v1::TaskAllocation::NewStub(channel);
    routing_ = routing_v1::Routing::NewStub(channel);
    dispatcher_ = std::make_unique<Dispatcher>(*map_, clock_, *service_, routing_,
                                               fleet_v1::FleetMonitor::NewStub(channel), *metrics_);
  }
  void Stop() {
    dispatcher_.reset();
    allocation_.reset();
    routing_.reset();
    if (server_) server_->Shutdown(absl::Seconds(1));
    server_.reset();
    monitor_.reset();
    routing_service_.reset();
    routing_metrics_.reset();
    service_.reset();
    metrics_.reset();
    store_.reset();
  }

  std::unique_ptr<grpc::ClientContext> Ctx() {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + absl::ToChronoSeconds(forklane::testing::kWaitLimit));
    return ctx;
  }
  // An idle forklift at `node` (registered there with routing) in the listing.
  void Idle(const std::string& id, const std::string& node, double battery, const std::string& home = "") {
    routing_v1::RegisterForkliftRequest req;
    req.set_forklift_id(id);
    req.set_node(node);
    routing_v1::RegisterForkliftResponse resp;
    ASSERT_TRUE(routing_->RegisterForklift(Ctx().get(), req, &resp).ok()) << id;
    fleet_v1::ForkliftStatus* f = fleet_.add_forklifts();
    f->set_forklift_id(id);
    f->set_state(fleet_v1::FORKLIFT_STATE_IDLE);
    f->set_last_node(node);
    f->set_home_node(home.empty() ? node : home);
    f->set_battery(battery);
  }
  void SubmitOrder(const std::string& pickup = "A-01", const std::string& dropoff = "dock-1") {
    v1::SubmitOrderRequest req;
    req.set_request_id(absl::StrCat("r-", ++requests_));
    req.set_pickup_station(pickup);
    req.set_dropoff_station(dropoff);
    v1::SubmitOrderResponse resp;
    ASSERT_TRUE(allocation_->SubmitOrder(Ctx().get(), req, &resp).ok());
  }
  v1::Order GetOrder(const std::string& id) {
    v1::GetOrderRequest req;
    req.set_id(id);
    v1::GetOrderResponse resp;
    EXPECT_TRUE(allocation_->GetOrder(Ctx().get(), req, &resp).ok()) << id;
    return resp.order();
  }
  // Lists `fleet_` and runs one round.
  void Round() {
    monitor_->SetFleet(fleet_);
    ASSERT_TRUE(dispatcher_->Round().ok());
  }
  // The routes sent to `forklift`.
  std::vector<fleet_v1::DispatchRequest> SentTo(const std::string& forklift) const {
    std::vector<fleet_v1::DispatchRequest> sent;
    for (const fleet_v1::DispatchRequest& d : monitor_->dispatched()) {
      if (d.route().forklift_id() == forklift) sent.push_back(d);
    }
    return sent;
  }
  static std::string LastNode(const fleet_v1::DispatchRequest& d) {
    return d.route().waypoints().empty() ? "" : d.route().waypoints(d.route().waypoints_size() - 1).node();
  }
  // Every route sent, as "<forklift> -> <last node> (order <id>)".
  std::vector<std::string> Sent() const {
    std::vector<std::string> sent;
    for (const fleet_v1::DispatchRequest& d : monitor_->dispatched()) {
      sent.push_back(absl::StrCat(d.route().forklift_id(), " -> ", LastNode(d), " (order ", d.order_id(), ")"));
    }
    return sent;
  }

  map::MotionModel motion_;
  testing::FakeClock clock_;
  fleet_v1::ListForkliftsResponse fleet_;
  int requests_ = 0;
  std::unique_ptr<map::WarehouseMap> map_;
  std::unique_ptr<OrderStore> store_;
  std::unique_ptr<Metrics> metrics_;
  std::unique_ptr<AllocationService> service_;
  std::unique_ptr<Metrics> routing_metrics_;
  std::unique_ptr<routing::RoutingService> routing_service_;
  std::unique_ptr<ListingFleetMonitor> monitor_;
  std::unique_ptr<ServerRunner> server_;
  std::unique_ptr<v1::TaskAllocation::Stub> allocation_;
  std::shared_ptr<routing_v1::Routing::StubInterface> routing_;
  std::unique_ptr<Dispatcher> dispatcher_;
};

// F1 at D1 is the nearer to A-01, but its battery asks for the charger.
TEST_F(DispatcherTest, LowBatteryForkliftGoesToTheChargerAndAChargedOneTakesTheOrder) {
  Idle("F1", "D1", 0.2);
  Idle("F2", "D6", 1.0);
  SubmitOrder("A-01", "dock-1");
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1");
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].order_id(), "");
  EXPECT_EQ(LastNode(f1[0]), "CH");
  EXPECT_EQ(f1[0].route().leg_ends_size(), 1) << "one stop: the charger, no depot after it";
  EXPECT_EQ(f1[0].route().waypoints(f1[0].route().waypoints_size() - 1).action(),
            ::forklane::common::v1::ACTION_NONE);
  const std::vector<fleet_v1::DispatchRequest> f2 = SentTo("F2");
  ASSERT_EQ(f2.size(), 1u);
  EXPECT_EQ(f2[0].order_id(), "o-1");
  const v1::Order order = GetOrder("o-1");
  EXPECT_EQ(order.state(), v1::ORDER_STATE_IN_PROGRESS);
  EXPECT_EQ(order.forklift_id(), "F2");
}

TEST_F(DispatcherTest, ForkliftChargingAtTheChargerGetsNoOrder) {
  Idle("F1", "CH", 0.5, "D1");  // above charge_below, below charged_above
  SubmitOrder();
  Round();
  EXPECT_THAT(Sent(), IsEmpty());
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_QUEUED);
}

TEST_F(DispatcherTest, ForkliftChargingAtTheChargerIsNotSentHome) {
  Idle("F1", "CH", 0.5, "D1");
  Round();
  EXPECT_THAT(Sent(), IsEmpty());
  EXPECT_THAT(forklane::testing::ScrapeMetrics(metrics_->port()),
              HasSubstr("forklane_allocation_depot_returns_total 0\n"));
}

// Arrived with a low battery: it charges where it is, no second trip.
TEST_F(DispatcherTest, LowBatteryForkliftAtTheChargerStaysThere) {
  Idle("F1", "CH", 0.1, "D1");
  Round();
  EXPECT_THAT(Sent(), IsEmpty());
}

TEST_F(DispatcherTest, ForkliftChargedToChargedAboveTakesAnOrder) {
  Idle("F1", "CH", 0.9, "D1");  // exactly DispatcherConfig's charged_above
  SubmitOrder();
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1");
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].order_id(), "o-1");
  EXPECT_EQ(GetOrder("o-1").forklift_id(), "F1");
}

TEST_F(DispatcherTest, ChargedForkliftWithoutAnOrderGoesHome) {
  Idle("F1", "CH", 0.95, "D1");
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1");
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].order_id(), "");
  EXPECT_EQ(LastNode(f1[0]), "D1");
}

// CH is taken by F1: F2, low, gets no order and no trip while it waits at home.
TEST_F(DispatcherTest, LowBatteryForkliftWaitsAtHomeWhileTheChargerIsTaken) {
  Idle("F1", "CH", 0.5, "D1");
  Idle("F2", "D2", 0.1);
  SubmitOrder();
  Round();
  EXPECT_THAT(Sent(), IsEmpty());
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_QUEUED);
}

TEST_F(DispatcherTest, LowBatteryForkliftAwayFromHomeGoesHomeWhileTheChargerIsTaken) {
  Idle("F1", "CH", 0.5, "D1");
  Idle("F2", "W-06", 0.1, "D2");
  Round();
  const std::vector<fleet_v1::DispatchRequest> f2 = SentTo("F2");
  ASSERT_EQ(f2.size(), 1u);
  EXPECT_EQ(LastNode(f2[0]), "D2");
}

TEST_F(DispatcherTest, ChargerTripsAreCounted) {
  Idle("F1", "D1", 0.1);
  Idle("F2", "D2", 1.0);
  Round();
  ASSERT_EQ(SentTo("F1").size(), 1u);
  const std::string text = forklane::testing::ScrapeMetrics(metrics_->port());
  EXPECT_THAT(text, HasSubstr("forklane_allocation_charger_trips_total 1\n"));
  EXPECT_THAT(text, HasSubstr("forklane_allocation_depot_returns_total 0\n"));
}

// F1 (at n1) takes C1, the nearest; C1 is then the nearer for F2 (at n2) too,
// but taken: F2 goes to C2.
TEST_F(DispatcherTest, SecondLowBatteryForkliftGoesToTheNextFreeCharger) {
  Stop();
  absl::StatusOr<map::WarehouseMap> m = map::ParseMapJson(kTwoChargers, "two-chargers.json");
  ASSERT_TRUE(m.ok()) << m.status();
  Start(std::move(*m));
  Idle("F1", "n1", 0.1);
  Idle("F2", "n2", 0.1);
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1"), f2 = SentTo("F2");
  ASSERT_EQ(f1.size(), 1u);
  ASSERT_EQ(f2.size(), 1u);
  EXPECT_EQ(LastNode(f1[0]), "C1");
  EXPECT_EQ(LastNode(f2[0]), "C2");
}

// A forklift already on its way to C1 (sent in an earlier round) keeps it.
TEST_F(DispatcherTest, ChargerAnotherForkliftDrivesToIsSkipped) {
  Stop();
  absl::StatusOr<map::WarehouseMap> m = map::ParseMapJson(kTwoChargers, "two-chargers.json");
  ASSERT_TRUE(m.ok()) << m.status();
  Start(std::move(*m));
  fleet_v1::ForkliftStatus* driving = fleet_.add_forklifts();
  driving->set_forklift_id("F1");
  driving->set_state(fleet_v1::FORKLIFT_STATE_MOVING);
  driving->set_last_node("n2");
  driving->mutable_route()->add_waypoints()->set_node("n1");
  driving->mutable_route()->add_waypoints()->set_node("C1");
  driving->set_destination_node("C1");  // as the monitor lists it
  Idle("F2", "n1", 0.1);
  Round();
  const std::vector<fleet_v1::DispatchRequest> f2 = SentTo("F2");
  ASSERT_EQ(f2.size(), 1u);
  EXPECT_EQ(LastNode(f2[0]), "C2");
}

// The depot rule (core/allocation/depot.h) on the floor: a mission ends at
// the forklift's home depot; without one, at its last unload.
TEST_F(DispatcherTest, MissionEndsAtTheForkliftsHomeDepot) {
  Idle("F1", "D2", 1.0);
  SubmitOrder("A-01", "dock-1");
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1");
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].order_id(), "o-1");
  EXPECT_EQ(LastNode(f1[0]), "D2");
  EXPECT_EQ(f1[0].route().leg_ends_size(), 3) << "load, unload, depot";
}

TEST_F(DispatcherTest, MissionOfAForkliftWithoutAHomeDepotEndsAtTheUnload) {
  Idle("F1", "W-06", 1.0);  // home on a plain aisle node
  SubmitOrder("A-01", "dock-1");
  Round();
  const std::vector<fleet_v1::DispatchRequest> f1 = SentTo("F1");
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].order_id(), "o-1");
  EXPECT_EQ(LastNode(f1[0]), map_->node(map_->FindStation("dock-1")->node).id);
  EXPECT_EQ(f1[0].route().leg_ends_size(), 2) << "load, unload";
}

// Issue 13: a round planned and sent its missions one after the other (each
// waiting on routing, the fleet monitor and its order's commit): about 3 a
// second, with hundreds of forklifts idle and orders queued. Now they go
// `parallel` (4) at a time: both of these are in flight together.
TEST_F(DispatcherTest, MissionsOfARoundAreSentAtOnce) {
  Idle("F1", "D1", 1.0);
  Idle("F2", "D6", 1.0);
  SubmitOrder("A-01", "dock-1");
  SubmitOrder("B-05", "dock-2");
  monitor_->HoldDispatchesUntil(2);
  Round();
  EXPECT_EQ(monitor_->most_in_flight(), 2);
  ASSERT_EQ(SentTo("F1").size(), 1u);
  ASSERT_EQ(SentTo("F2").size(), 1u);
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_IN_PROGRESS);
  EXPECT_EQ(GetOrder("o-2").state(), v1::ORDER_STATE_IN_PROGRESS);
  EXPECT_THAT(forklane::testing::ScrapeMetrics(metrics_->port()),
              HasSubstr("forklane_allocation_round_duration_seconds_count 1"));
}

// Issue 13: in a warehouse hour at 1,000 forklifts dispatching stopped for
// good after 540 s: with half the fleet driving, the fleet's listing with
// every route outgrew gRPC's 4 MB messages, each round's listing failed, and
// the orders queued up. The dispatcher lists the fleet without the routes.
TEST_F(DispatcherTest, BusyFleetsListingDoesNotStopTheRounds) {
  monitor_->ListLongRoutes();
  Idle("F1", "D1", 1.0);
  SubmitOrder("A-01", "dock-1");
  Round();
  ASSERT_EQ(SentTo("F1").size(), 1u);
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_IN_PROGRESS);
}

// Issue 13: at 1,000 forklifts, missions were planned to start 2 warehouse
// seconds after they were asked for, while planning them took up to 19 (a
// round's trips queue at routing): the routes came after their first
// departure, the forklifts drove them late, out of their windows, and two
// met at a node. A route planned too late is not sent: routing takes it
// back, the forklift stays parked where it stands, and the next try plans
// with a lead that covers how long planning took.
TEST_F(DispatcherTest, AMissionPlannedTooLateToBeDrivenOnTimeIsNotSentAndPlannedAgainFurtherAhead) {
  Idle("F1", "D1", 1.0);
  SubmitOrder("A-01", "dock-1");
  clock_.RunOnEveryRead(SecondsToTicks(3));  // every look at the clock: 3 s later
  monitor_->Timestamp(&clock_);
  Round();
  EXPECT_THAT(Sent(), IsEmpty());
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_QUEUED);
  routing_v1::GetRouteRequest which;
  which.set_forklift_id("F1");
  routing_v1::GetRouteResponse route;
  ASSERT_TRUE(routing_->GetRoute(Ctx().get(), which, &route).ok());
  EXPECT_EQ(route.route().waypoints_size(), 0);  // parked at D1 again, in service
  EXPECT_THAT(forklane::testing::ScrapeMetrics(metrics_->port()),
              HasSubstr("forklane_allocation_dispatches_total{outcome=\"late\"} 1"));

  // Tried again after its backoff, planned from further ahead: sent.
  ASSERT_TRUE(forklane::testing::WaitUntil([&] {
    Round();
    return !SentTo("F1").empty();
  }));
  const fleet_v1::DispatchRequest sent = SentTo("F1").front();
  EXPECT_EQ(sent.route().waypoints(0).node(), "D1");
  // It came no later than its forklift is to leave.
  EXPECT_GE(SecondsToTicks(sent.route().waypoints(0).depart_s()), monitor_->received_at().front());
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_IN_PROGRESS);
}

// A route the fleet monitor refuses (one that does not start where the
// forklift stands) is taken back in routing, and the forklift parked again
// where the monitor's listing has it; the order goes back to the queue.
TEST_F(DispatcherTest, ARouteTheMonitorRefusesIsTakenBackAndTheForkliftParkedWhereItStands) {
  Idle("F1", "D1", 1.0);
  SubmitOrder("A-01", "dock-1");
  monitor_->AnswerDispatches(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, "it stands elsewhere"));
  Round();
  EXPECT_EQ(GetOrder("o-1").state(), v1::ORDER_STATE_QUEUED);
  const routing_v1::ListReservationsResponse held = forklane::testing::ReservationsOf(*routing_, "F1");
  ASSERT_EQ(held.reservations_size(), 1);  // nothing of the mission
  EXPECT_EQ(held.reservations(0).node(), "D1");
  EXPECT_FALSE(held.reservations(0).has_end());
  EXPECT_THAT(forklane::testing::ScrapeMetrics(metrics_->port()),
              HasSubstr("forklane_allocation_dispatches_total{outcome=\"failed\"} 1"));
}

// The binary refuses battery levels outside 0 <= --charge_below <
// --charged_above <= 1, naming the flag.
TEST(AllocationBinaryTest, RefusesBadBatteryLevels) {
  struct Case {
    std::string flags;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"--charge_below=-0.1", "--charge_below must be in [0, 1), got -0.1"},
      {"--charge_below=1 --charged_above=1", "--charge_below must be in [0, 1), got 1"},
      {"--charged_above=1.5", "--charged_above must be in (0, 1], got 1.5"},
      {"--charged_above=0", "--charged_above must be in (0, 1], got 0"},
      {"--charge_below=0.5 --charged_above=0.5", "--charge_below (0.5) must be below --charged_above (0.5)"},
      {"--charge_below=0.8 --charged_above=0.6", "--charge_below (0.8) must be below --charged_above (0.6)"},
  };
  const std::string map = std::string(FL_SOURCE_DIR) + "/sim/scenarios/paper-warehouse.json";
  for (const Case& c : cases) {
    const forklane::testing::CommandResult run = forklane::testing::RunCommand(absl::StrCat(
        FL_ALLOCATION_BINARY, " --map ", map, " --db :memory: --listen 127.0.0.1:0 --metrics_listen 127.0.0.1:0 ",
        c.flags));
    EXPECT_EQ(run.exit_code, 1) << c.flags;
    EXPECT_THAT(run.output, HasSubstr(c.message)) << c.flags;
  }
}

}  // namespace
}  // namespace forklane::services::allocation
