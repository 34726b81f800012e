// The warehouse generator (sim/scenarios/generate_warehouse.py) as a command:
// what it writes loads with the real map and task-file loaders, has the
// layout docs/generated-warehouse.md promises, and forklane-plan plans it
// completely with no conflict (re-checked here with the conflict checker).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <queue>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/check/conflict_checker.h"
#include "core/map/map_json.h"
#include "core/plan/plan_json.h"
#include "core/plan/task_file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/process.h"

namespace forklane {
namespace {

using ::forklane::testing::CommandResult;
using ::forklane::testing::RunCommand;
using ::testing::HasSubstr;

const std::string kGenerator = std::string(FL_SOURCE_DIR) + "/sim/scenarios/generate_warehouse.py";

std::map<std::string, std::string> Summary(const std::string& out) {
  std::map<std::string, std::string> fields;
  const std::regex kv(R"((\w+)=([^\s]+))");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), kv); it != std::sregex_iterator(); ++it) {
    fields[(*it)[1]] = (*it)[2];
  }
  return fields;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh directory for one test (ctest runs tests in parallel).
std::string TempDir(const std::string& name) {
  const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string unique = std::string(test->test_suite_name()) + "_" + test->name() + "_" + name;
  std::replace(unique.begin(), unique.end(), '/', '_');
  const auto dir = std::filesystem::temp_directory_path() / ("forklane_generate_warehouse_test_" + unique);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

CommandResult RunGenerator(const std::string& args) {
  return RunCommand(std::string(FL_PYTHON) + " " + kGenerator + " " + args);
}

struct Generated {
  std::string map_path;
  std::string tasks_path;
};

Generated Generate(int forklifts, int seed, const std::string& dir, const std::string& extra = "") {
  const CommandResult run =
      RunGenerator(absl::StrCat("--forklifts ", forklifts, " --seed ", seed, " --out ", dir, " ", extra));
  EXPECT_EQ(run.exit_code, 0) << run.output;
  const std::string stem = absl::StrCat("n", forklifts, "-s", seed);
  return {absl::StrCat(dir, "/warehouse-", stem, ".json"), absl::StrCat(dir, "/orders-", stem, ".json")};
}

// Nodes reachable from `from` along the map's moves (forward), or from which
// `from` is reachable (backward).
std::set<int> Reachable(const map::WarehouseMap& m, map::NodeIndex from, bool forward) {
  std::set<int> seen = {from.value()};
  std::queue<map::NodeIndex> todo;
  todo.push(from);
  while (!todo.empty()) {
    const map::NodeIndex v = todo.front();
    todo.pop();
    for (const map::Move& move : forward ? m.moves_from(v) : m.moves_into(v)) {
      if (seen.insert(move.to.value()).second) todo.push(move.to);
    }
  }
  return seen;
}

TEST(GenerateWarehouseTest, AnswersHelpAndVersion) {
  const CommandResult help = RunGenerator("--help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_THAT(help.output, HasSubstr("generate_warehouse.py"));
  EXPECT_THAT(help.output, HasSubstr("--forklifts"));
  EXPECT_THAT(help.output, HasSubstr("--orders_per_forklift"));
  const CommandResult version = RunGenerator("--version");
  EXPECT_EQ(version.exit_code, 0) << version.output;
  EXPECT_THAT(version.output, HasSubstr("generate_warehouse.py (forklane 0."));
}

TEST(GenerateWarehouseTest, RejectsAFleetOutOfRange) {
  const std::string dir = TempDir("range");
  const CommandResult zero = RunGenerator("--forklifts 0 --out " + dir);
  EXPECT_EQ(zero.exit_code, 2) << zero.output;
  EXPECT_THAT(zero.output, HasSubstr("--forklifts must be in 1..5000, got 0"));
  const CommandResult negative = RunGenerator("--forklifts 10 --orders_per_forklift -1 --out " + dir);
  EXPECT_EQ(negative.exit_code, 2) << negative.output;
  EXPECT_THAT(negative.output, HasSubstr("--orders_per_forklift must be >= 0"));
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

TEST(GenerateWarehouseTest, SameFlagsSameBytesAndTheSeedDrawsTheOrders) {
  const Generated a = Generate(100, 7, TempDir("seed_a"));
  const Generated b = Generate(100, 7, TempDir("seed_b"));
  const Generated c = Generate(100, 8, TempDir("seed_c"));
  EXPECT_EQ(ReadFile(a.map_path), ReadFile(b.map_path));
  EXPECT_EQ(ReadFile(a.tasks_path), ReadFile(b.tasks_path));
  EXPECT_NE(ReadFile(a.tasks_path), ReadFile(c.tasks_path));
  // The layout depends on N only: the same nodes, arcs and stations (all but
  // the map's name) for another seed.
  const auto ma = map::LoadMapFile(a.map_path);
  const auto mc = map::LoadMapFile(c.map_path);
  ASSERT_TRUE(ma.ok() && mc.ok());
  const auto body = [](const std::string& json) { return json.substr(json.find("\"nodes\"")); };
  EXPECT_EQ(body(map::MapToJson(*ma)), body(map::MapToJson(*mc)));
}

TEST(GenerateWarehouseTest, MoreOrdersPerForkliftAndTheReleaseSpacing) {
  const Generated g = Generate(10, 1, TempDir("orders"), "--orders_per_forklift 5 --release_spacing 7.5");
  const auto m = map::LoadMapFile(g.map_path);
  ASSERT_TRUE(m.ok()) << m.status();
  const auto tasks = plan::LoadTaskFile(g.tasks_path, *m);
  ASSERT_TRUE(tasks.ok()) << tasks.status();
  for (size_t k = 0; k < tasks->forklifts.size(); ++k) {
    EXPECT_EQ(tasks->forklifts[k].tasks.size(), 5u);
    EXPECT_DOUBLE_EQ(tasks->forklifts[k].release, 7.5 * static_cast<double>(k));
  }
}

// N and seed.
class GeneratedWarehouseTest : public ::testing::TestWithParam<std::pair<int, int>> {
 protected:
  void SetUp() override {
    const auto [n, seed] = GetParam();
    dir_ = TempDir(absl::StrCat("n", n, "_s", seed));
    files_ = Generate(n, seed, dir_);
    auto m = map::LoadMapFile(files_.map_path);
    ASSERT_TRUE(m.ok()) << m.status();
    map_ = std::make_unique<map::WarehouseMap>(std::move(*m));
    auto tasks = plan::LoadTaskFile(files_.tasks_path, *map_);
    ASSERT_TRUE(tasks.ok()) << tasks.status();
    tasks_ = std::move(*tasks);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  int Forklifts() const { return GetParam().first; }
  std::vector<const map::Station*> StationsOf(map::StationKind kind) const {
    std::vector<const map::Station*> out;
    for (const map::Station& s : map_->stations()) {
      if (s.kind == kind) out.push_back(&s);
    }
    return out;
  }

  std::string dir_;
  Generated files_;
  std::unique_ptr<map::WarehouseMap> map_;  // set by SetUp
  plan::TaskFile tasks_;
};

TEST_P(GeneratedWarehouseTest, GrowsWithTheFleet) {
  const int n = Forklifts();
  // About 8 nodes per forklift, a few more in small warehouses, where the
  // walls and lanes weigh more.
  EXPECT_GE(map_->num_nodes(), 8 * n);
  EXPECT_LE(map_->num_nodes(), n >= 100 ? 11 * n : 15 * n);
  EXPECT_EQ(StationsOf(map::StationKind::kDepot).size(), static_cast<size_t>(n));
  EXPECT_EQ(StationsOf(map::StationKind::kCharger).size(), static_cast<size_t>((n + 9) / 10));
  const size_t docks = StationsOf(map::StationKind::kUnloading).size();
  EXPECT_GE(docks, std::max<size_t>(2, static_cast<size_t>(n) / 10));
  EXPECT_LE(docks, std::max<size_t>(2, static_cast<size_t>(n) / 5));
  EXPECT_GE(StationsOf(map::StationKind::kLoading).size(), 4u * static_cast<size_t>(n));
}

TEST_P(GeneratedWarehouseTest, StationsHaveTheirKindsOfNodeAndHeadings) {
  for (const map::Station& s : map_->stations()) {
    const map::Node& node = map_->node(s.node);
    switch (s.kind) {
      case map::StationKind::kLoading:
        // A shelf slot on an east-west aisle: the forklift faces the rack.
        EXPECT_EQ(node.kind, map::NodeKind::kShelf) << s.id;
        ASSERT_TRUE(s.heading_deg.has_value()) << s.id;
        EXPECT_EQ(std::fabs(*s.heading_deg), 90.0) << s.id;
        break;
      case map::StationKind::kUnloading:
        // A dock door in the south wall, at the end of a spur.
        EXPECT_EQ(node.kind, map::NodeKind::kUnloading) << s.id;
        ASSERT_TRUE(s.heading_deg.has_value()) << s.id;
        EXPECT_EQ(*s.heading_deg, -90.0) << s.id;
        EXPECT_EQ(map_->moves_from(s.node).size(), 1u) << s.id;
        break;
      case map::StationKind::kDepot:
      case map::StationKind::kCharger:
        EXPECT_EQ(node.kind, s.kind == map::StationKind::kDepot ? map::NodeKind::kDepot
                                                               : map::NodeKind::kCharger)
            << s.id;
        EXPECT_FALSE(s.heading_deg.has_value()) << s.id;
        EXPECT_EQ(map_->moves_from(s.node).size(), 1u) << s.id << " is a dead-end bay";
        break;
    }
  }
  // Both racks of an aisle are served: slots facing north and south.
  int north = 0;
  int south = 0;
  for (const map::Station* s : StationsOf(map::StationKind::kLoading)) {
    (*s->heading_deg > 0 ? north : south) += 1;
  }
  EXPECT_GT(north, 0);
  EXPECT_GT(south, 0);
}

TEST_P(GeneratedWarehouseTest, LanesAreOneWayAndEveryNodeReachesEveryOther) {
  int one_way = 0;
  for (const map::Arc& arc : map_->arcs()) {
    if (!arc.two_way) {
      ++one_way;
    } else {
      // Only the dead-end bays and dock spurs are two-way.
      const map::NodeKind a = map_->node(arc.from).kind;
      const map::NodeKind b = map_->node(arc.to).kind;
      const auto bay = [](map::NodeKind k) {
        return k == map::NodeKind::kDepot || k == map::NodeKind::kCharger || k == map::NodeKind::kUnloading;
      };
      EXPECT_TRUE(bay(a) || bay(b)) << map_->node(arc.from).id << " - " << map_->node(arc.to).id;
    }
  }
  EXPECT_GT(one_way, map_->num_arcs() / 2);
  // Strongly connected: everything reaches the first depot and back, so every
  // depot reaches every station and returns.
  const map::NodeIndex depot = StationsOf(map::StationKind::kDepot).front()->node;
  EXPECT_EQ(Reachable(*map_, depot, /*forward=*/true).size(), static_cast<size_t>(map_->num_nodes()));
  EXPECT_EQ(Reachable(*map_, depot, /*forward=*/false).size(), static_cast<size_t>(map_->num_nodes()));
}

TEST_P(GeneratedWarehouseTest, OrdersStartAtTheDepotsAndAreStaggered) {
  ASSERT_EQ(tasks_.forklifts.size(), static_cast<size_t>(Forklifts()));
  std::set<std::string> pickups;
  size_t total = 0;
  for (size_t k = 0; k < tasks_.forklifts.size(); ++k) {
    const plan::ForkliftTasks& f = tasks_.forklifts[k];
    // Each stands on its own depot, facing the lane, and returns there.
    ASSERT_TRUE(f.depot_station.has_value()) << f.id;
    const map::Station* depot = map_->FindStation(*f.depot_station);
    ASSERT_NE(depot, nullptr);
    EXPECT_EQ(depot->kind, map::StationKind::kDepot) << f.id;
    EXPECT_EQ(map_->node(depot->node).id, f.start_node) << f.id;
    ASSERT_TRUE(f.heading_deg.has_value()) << f.id;
    EXPECT_DOUBLE_EQ(*f.heading_deg, map_->moves_from(depot->node).front().heading_deg) << f.id;
    // Released one after the other, two tasks each.
    EXPECT_DOUBLE_EQ(f.release, 2.0 * static_cast<double>(k)) << f.id;
    EXPECT_EQ(f.tasks.size(), 2u) << f.id;
    for (const plan::TransportTask& t : f.tasks) {
      pickups.insert(t.pickup_station);
      ++total;
    }
  }
  EXPECT_EQ(pickups.size(), total) << "a pallet is fetched from a slot once";
}

TEST_P(GeneratedWarehouseTest, ForklanePlanPlansItCompletelyWithoutConflicts) {
  const std::string out = dir_ + "/plan.json";
  const CommandResult run =
      RunCommand(std::string(FL_PLAN_BINARY) + " --map " + files_.map_path + " --tasks " +
                 files_.tasks_path + " --out " + out + " --progress=false --time_limit 600");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto summary = Summary(run.output);
  EXPECT_EQ(summary.at("planned"), std::to_string(Forklifts()));
  EXPECT_EQ(summary.at("conflicts"), "0");
  EXPECT_EQ(summary.at("problems"), "0");

  const auto plan = plan::LoadPlanJson(out);
  ASSERT_TRUE(plan.ok()) << plan.status();
  const check::CheckReport report = check::CheckPlan(*map_, map::MotionModel{}, *plan);
  EXPECT_TRUE(report.ok()) << report.problems.size() << " problems, the first: "
                           << (report.problems.empty() ? "" : report.problems.front().message);
  // Every forklift did its tasks and parked back at its depot.
  ASSERT_EQ(plan->forklifts.size(), tasks_.forklifts.size());
  for (size_t k = 0; k < plan->forklifts.size(); ++k) {
    const plan::ForkliftPlan& f = plan->forklifts[k];
    EXPECT_FALSE(f.failure.has_value()) << f.id;
    const auto served = std::count_if(f.waypoints.begin(), f.waypoints.end(),
                                      [](const plan::Waypoint& w) { return w.action != plan::Action::kNone; });
    EXPECT_EQ(served, 4) << f.id;
    ASSERT_FALSE(f.waypoints.empty());
    EXPECT_EQ(f.waypoints.back().node, tasks_.forklifts[k].start_node) << f.id;
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, GeneratedWarehouseTest,
                         ::testing::Values(std::pair{10, 1}, std::pair{10, 2}, std::pair{30, 3},
                                           std::pair{100, 1}, std::pair{100, 2},
                                           std::pair{300, 1}),
                         [](const auto& param_info) {
                           return absl::StrCat("N", param_info.param.first, "Seed",
                                               param_info.param.second);
                         });

}  // namespace
}  // namespace forklane
