// -----------------------------------------------------------------------------
// File: metrics_text.h
// -----------------------------------------------------------------------------
//
// Reading a service's /metrics page (the Prometheus text exposition format,
// version 0.0.4): forklane-warehouse reports the fleet monitor's reroutes and
// task allocation's reassignments from their counters, and forklane-load
// compares its own counts with the services' and reads routing's histogram.
#ifndef FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_
#define FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"

namespace forklane::warehouse {

// One sample line: `name{label="value",...} value [timestamp]`.
struct MetricSample {
  std::string name;
  std::map<std::string, std::string> labels;  // values unescaped (\\, \", \n)
  double value = 0;                           // +Inf, -Inf and NaN as Prometheus writes them
};

// Every sample of `exposition`, in order. Comment lines and malformed lines
// are skipped.
std::vector<MetricSample> ParseMetrics(absl::string_view exposition);

// The sum of the samples named exactly `name` (so "x_total" does not match
// "x_total_extra" or "x") whose labels include every pair of `match`; absent
// when none matches.
std::optional<double> SumMetric(const std::vector<MetricSample>& samples, absl::string_view name,
                                const std::map<std::string, std::string>& match = {});
// The same over every label set of `name` in `exposition`.
std::optional<double> SumMetric(absl::string_view exposition, absl::string_view name);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_
