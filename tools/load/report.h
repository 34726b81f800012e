// -----------------------------------------------------------------------------
// File: report.h
// -----------------------------------------------------------------------------
//
// The final report of forklane-load: the JSON document (docs/load-test.md,
// "The report") and its picture (SVG: each latency over the run, as p50 and
// p99 per time bin, and its percentiles).
#ifndef FORKLANE_TOOLS_LOAD_REPORT_H_
#define FORKLANE_TOOLS_LOAD_REPORT_H_

#include <map>
#include <string>
#include <vector>

#include "tools/load/stats.h"

namespace forklane::load {

// One latency measure: its summary and its samples (for the picture).
struct Measure {
  std::string key;    // "report_handling": JSON keys <key>_p50_ms, ...
  std::string title;  // for the picture
  LatencySummary summary;
  std::vector<LatencySample> samples;
};

struct ServiceUsage {
  std::string name;
  int pid = 0;
  double cpu_cores_peak = 0;
  double cpu_cores_mean = 0;
  double rss_mb_peak = 0;
  double rss_mb_first = 0;
  double rss_mb_last = 0;
  // From the first sample after the memory mark (ProcWatch); absent from the
  // report when the run ended before it.
  std::optional<double> rss_mb_at_mark;
  std::optional<double> rss_growth_after_mark_pct;
  std::vector<std::pair<double, double>> cpu_series;
};

// The JSON document: `scalars` and `measures` flattened into top-level keys
// (<key>_p50_ms, _p90_ms, _p99_ms, _max_ms, _mean_ms, _count), `services`
// under "services", `extra` (already JSON) merged in at the top level.
std::string ReportJson(const std::map<std::string, double>& scalars, const std::vector<Measure>& measures,
                       const std::vector<ServiceUsage>& services, const std::string& extra_json);

// The picture: one panel per measure (p50 and p99 per bin of `bin_s` wall
// seconds, log scale), the CPU of every service, and a table of the
// percentiles. `title` heads it.
std::string ReportSvg(const std::string& title, const std::vector<Measure>& measures,
                      const std::vector<ServiceUsage>& services, double duration_s);

}  // namespace forklane::load

#endif  // FORKLANE_TOOLS_LOAD_REPORT_H_
