#include "tools/load/stats.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane::load {
namespace {

TEST(StatsTest, NearestRankPercentiles) {
  std::vector<float> ms;
  for (int i = 1; i <= 100; ++i) ms.push_back(static_cast<float>(i));
  const LatencySummary s = Summarize(ms);
  EXPECT_EQ(s.count, 100);
  EXPECT_DOUBLE_EQ(s.p50_ms, 50);
  EXPECT_DOUBLE_EQ(s.p99_ms, 99);
  EXPECT_DOUBLE_EQ(s.max_ms, 100);
  EXPECT_DOUBLE_EQ(s.mean_ms, 50.5);
  EXPECT_EQ(Summarize({}).count, 0);
  EXPECT_DOUBLE_EQ(Summarize({7}).p99_ms, 7);
}

TEST(StatsTest, SeriesKeepsAnEvenSpreadPastItsCap) {
  LatencySeries series(8);
  for (int i = 0; i < 100; ++i) series.Add(i, i);
  const std::vector<LatencySample> kept = series.Samples();
  EXPECT_LT(kept.size(), 8u);
  EXPECT_GT(kept.size(), 2u);
  EXPECT_FLOAT_EQ(kept.front().at_s, 0);
  EXPECT_EQ(series.SummarySince(90).count, static_cast<int64_t>(std::count_if(
                                               kept.begin(), kept.end(), [](const auto& s) { return s.at_s >= 90; })));
}

constexpr char kExposition[] = R"(# HELP forklane_gateway_http_requests_total x
# TYPE forklane_gateway_http_requests_total counter
forklane_gateway_http_requests_total{code="200",method="POST",route="/v1/orders"} 12
forklane_gateway_http_requests_total{code="503",method="POST",route="/v1/orders"} 3
forklane_gateway_http_requests_total{code="200",method="GET",route="/v1/orders"} 5
forklane_fleet_progress_reports_total 1234
forklane_routing_plan_duration_seconds_bucket{le="0.001"} 10
forklane_routing_plan_duration_seconds_bucket{le="0.01"} 90
forklane_routing_plan_duration_seconds_bucket{le="0.1"} 100
forklane_routing_plan_duration_seconds_bucket{le="+Inf"} 100
forklane_routing_plan_duration_seconds_sum 0.5
forklane_routing_plan_duration_seconds_count 100
)";

TEST(StatsTest, SumsSamplesMatchingLabels) {
  const std::vector<MetricSample> s = ParseMetrics(kExposition);
  EXPECT_EQ(SumMetric(s, "forklane_gateway_http_requests_total"), 20);
  EXPECT_EQ(SumMetric(s, "forklane_gateway_http_requests_total", {{"method", "POST"}, {"code", "200"}}), 12);
  EXPECT_EQ(SumMetric(s, "forklane_fleet_progress_reports_total"), 1234);
  EXPECT_EQ(SumMetric(s, "forklane_gateway_http_requests_total", {{"code", "404"}}), std::nullopt);
  EXPECT_EQ(SumMetric(s, "forklane_fleet_progress_reports"), std::nullopt);
}

TEST(StatsTest, HistogramQuantilesOfTheChangeBetweenTwoScrapes) {
  const std::vector<MetricSample> before = ParseMetrics(
      "forklane_routing_plan_duration_seconds_bucket{le=\"0.001\"} 10\n"
      "forklane_routing_plan_duration_seconds_bucket{le=\"0.01\"} 10\n"
      "forklane_routing_plan_duration_seconds_bucket{le=\"0.1\"} 10\n"
      "forklane_routing_plan_duration_seconds_bucket{le=\"+Inf\"} 10\n"
      "forklane_routing_plan_duration_seconds_count 10\n");
  const HistogramDelta d = HistogramBetween(before, ParseMetrics(kExposition), "forklane_routing_plan_duration_seconds");
  EXPECT_DOUBLE_EQ(d.count, 90);
  // All 90 new ones are in (0.001, 0.01]: the median is halfway through it.
  EXPECT_NEAR(d.Quantile(0.5), 0.001 + 0.009 * 45.0 / 80.0, 1e-9);
  EXPECT_NEAR(d.Quantile(0.99), 0.01 + 0.09 * (89.1 - 80.0) / 10.0, 1e-9);
  EXPECT_DOUBLE_EQ(HistogramDelta{}.Quantile(0.5), 0);
}

}  // namespace
}  // namespace forklane::load
