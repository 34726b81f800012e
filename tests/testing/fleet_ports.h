// In-memory routing and allocation ports (core/fleet/ports.h) for tests of
// the fleet supervisor: each records its calls, in order, as short lines
// ("replan F1 from D1", "close D1-A fault-1", "release F1") and answers as
// the test scripts it. A replan may come from several threads at once (a
// parallel fan-out): its records are kept under a lock, its script is called
// outside it (a call may re-enter the supervisor from a script); the other
// calls are single-threaded.
#ifndef FORKLANE_TESTS_TESTING_FLEET_PORTS_H_
#define FORKLANE_TESTS_TESTING_FLEET_PORTS_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "core/fleet/ports.h"
#include "core/map/warehouse_map.h"

namespace forklane::testing {

class FakeRoutingPort final : public fleet::RoutingPort {
 public:
  explicit FakeRoutingPort(const map::WarehouseMap& map) : map_(map) {}

  // Every call, in order.
  std::vector<std::string> calls;
  std::vector<fleet::ReplanQuery> replans;
  std::vector<fleet::MissionQuery> missions;
  // The answers; unscripted replans and missions fail (kUnavailable).
  std::function<absl::StatusOr<fleet::ReplanResult>(const fleet::ReplanQuery&)> on_replan =
      [](const fleet::ReplanQuery&) -> absl::StatusOr<fleet::ReplanResult> {
    return absl::UnavailableError("no replan scripted");
  };
  std::function<absl::StatusOr<fleet::MissionResult>(const fleet::MissionQuery&)> on_mission =
      [](const fleet::MissionQuery&) -> absl::StatusOr<fleet::MissionResult> {
    return absl::UnavailableError("no mission scripted");
  };

  absl::Status RegisterForklift(const std::string& forklift, map::NodeIndex node, Ticks time,
                                double heading_deg) override {
    calls.push_back(absl::StrCat("register ", forklift, " at ", map_.node(node).id, " t=", time, " heading=", heading_deg));
    return absl::OkStatus();
  }
  absl::StatusOr<fleet::ReplanResult> Replan(const fleet::ReplanQuery& query) override {
    {
      absl::MutexLock lock(&mu_);
      calls.push_back(absl::StrCat("replan ", query.forklift, " from ", map_.node(query.node).id));
      replans.push_back(query);
    }
    return on_replan(query);
  }
  absl::StatusOr<fleet::MissionResult> PlanMission(const fleet::MissionQuery& query) override {
    calls.push_back(absl::StrCat("mission ", query.forklift));
    missions.push_back(query);
    return on_mission(query);
  }
  absl::Status SetSpeedFactor(const std::string& forklift, double speed_factor) override {
    calls.push_back(absl::StrCat("speed ", forklift, " ", speed_factor));
    return absl::OkStatus();
  }
  absl::Status ReleaseForklift(const std::string& forklift) override {
    calls.push_back(absl::StrCat("release ", forklift));
    return absl::OkStatus();
  }
  absl::Status ParkForklift(const std::string& forklift, map::NodeIndex node, Ticks time) override {
    calls.push_back(absl::StrCat("park ", forklift, " ", map_.node(node).id, " ", time));
    return park_status;
  }
  absl::Status park_status;  // what ParkForklift answers
  absl::Status SetArcOpen(map::ArcIndex arc, bool open, const std::string& fault_id) override {
    calls.push_back(absl::StrCat(open ? "open " : "close ", ArcName(arc), " ", fault_id));
    return absl::OkStatus();
  }

  // "A-B": the arc's two ends as the map stores them.
  std::string ArcName(map::ArcIndex arc) const {
    return absl::StrCat(map_.node(map_.arc(arc).from).id, "-", map_.node(map_.arc(arc).to).id);
  }

 private:
  const map::WarehouseMap& map_;
  absl::Mutex mu_;
};

class FakeAllocationPort final : public fleet::AllocationPort {
 public:
  std::vector<std::string> calls;
  // The orders each forklift's release puts back in the queue.
  absl::flat_hash_map<std::string, std::vector<std::string>> held;
  absl::Status done_status = absl::OkStatus();

  absl::Status ReportOrderDone(const std::string& order_id, const std::string& forklift, Ticks time) override {
    calls.push_back(absl::StrCat("done ", order_id, " by ", forklift, " t=", time));
    return done_status;
  }
  absl::StatusOr<std::vector<std::string>> ReleaseForklift(const std::string& forklift, Ticks) override {
    calls.push_back(absl::StrCat("release ", forklift));
    std::vector<std::string> requeued = std::move(held[forklift]);
    held.erase(forklift);
    return requeued;
  }
};

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_FLEET_PORTS_H_
