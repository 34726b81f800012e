// One metric out of a Prometheus text exposition.
#include "tools/warehouse/metrics_text.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane::warehouse {
namespace {

constexpr char kExposition[] = R"(# HELP forklane_fleet_reroutes_total Reroutes.
# TYPE forklane_fleet_reroutes_total counter
forklane_fleet_reroutes_total 3
# TYPE forklane_allocation_reassignments_total counter
forklane_allocation_reassignments_total{reason="forklift released"} 2
forklane_allocation_reassignments_total{reason="odd } \" label"} 1.5 1700000000000
forklane_fleet_reroutes_total_created 1.7e9
forklane_fleet_reroutes 9
)";

TEST(MetricsTextTest, ReadsAnUnlabelledSample) {
  EXPECT_EQ(SumMetric(kExposition, "forklane_fleet_reroutes_total"), 3.0);
}

TEST(MetricsTextTest, SumsEveryLabelSetAndIgnoresTimestamps) {
  EXPECT_EQ(SumMetric(kExposition, "forklane_allocation_reassignments_total"), 3.5);
}

TEST(MetricsTextTest, MatchesOnlyTheExactName) {
  EXPECT_EQ(SumMetric(kExposition, "forklane_fleet_reroutes"), 9.0);
  EXPECT_EQ(SumMetric(kExposition, "forklane_fleet"), std::nullopt);
}

TEST(MetricsTextTest, AbsentMetricIsNoValue) {
  EXPECT_EQ(SumMetric(kExposition, "forklane_nothing_total"), std::nullopt);
  EXPECT_EQ(SumMetric("", "forklane_fleet_reroutes_total"), std::nullopt);
}

TEST(MetricsTextTest, CommentsAreNotSamples) {
  EXPECT_EQ(SumMetric("# forklane_x 5\nforklane_x 1\n", "forklane_x"), 1.0);
}

}  // namespace
}  // namespace forklane::warehouse
