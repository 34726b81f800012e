// -----------------------------------------------------------------------------
// File: metrics_text.h
// -----------------------------------------------------------------------------
//
// Reading one number out of a service's /metrics page (the Prometheus text
// exposition format, version 0.0.4): forklane-warehouse reports the fleet
// monitor's reroutes and task allocation's reassignments from their counters.
#ifndef FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_
#define FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_

#include <optional>

#include "absl/strings/string_view.h"

namespace forklane::warehouse {

// The sum of every sample of metric `name` (all its label sets) in
// `exposition`; absent when no sample has that exact name (so
// "x_total" does not match "x_total_extra" or "x"). Comment lines and
// malformed lines are skipped.
std::optional<double> SumMetric(absl::string_view exposition, absl::string_view name);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_METRICS_TEXT_H_
