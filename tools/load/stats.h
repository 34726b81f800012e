// -----------------------------------------------------------------------------
// File: stats.h
// -----------------------------------------------------------------------------
//
// What forklane-load measures and how it reads the services: latency series
// (every sample kept with the wall second it was taken at, summarized by
// nearest-rank percentiles), the Prometheus text format with labels and
// histograms (routing's planning time per mission), and the CPU and memory
// of a process from /proc (found by the TCP port it listens on).
#ifndef FORKLANE_TOOLS_LOAD_STATS_H_
#define FORKLANE_TOOLS_LOAD_STATS_H_

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "tools/warehouse/metrics_text.h"

namespace forklane::load {

struct LatencySample {
  float at_s = 0;  // wall seconds since the run began
  float ms = 0;    // the latency, wall milliseconds
};

struct LatencySummary {
  int64_t count = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0, mean_ms = 0;
};

// Nearest-rank percentiles of `ms` (sorted in place): p in (0, 100].
LatencySummary Summarize(std::vector<float> ms);

// Thread-safe; keeps at most `cap` samples (then every k-th, k doubling, so
// that a long run keeps an even spread).
class LatencySeries {
 public:
  explicit LatencySeries(size_t cap = 4'000'000) : cap_(cap) {}
  void Add(double at_s, double ms);
  std::vector<LatencySample> Samples() const;
  LatencySummary Summary() const;
  // The samples taken at or after `since_s`.
  LatencySummary SummarySince(double since_s) const;

 private:
  mutable absl::Mutex mu_;
  const size_t cap_;
  int64_t seen_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t stride_ ABSL_GUARDED_BY(mu_) = 1;
  std::vector<LatencySample> samples_ ABSL_GUARDED_BY(mu_);
};

// One sample line of the Prometheus text format.
// The services' /metrics pages are read with tools/warehouse/metrics_text.h.
using warehouse::MetricSample;
using warehouse::ParseMetrics;
using warehouse::SumMetric;

// A histogram's change between two scrapes: cumulative bucket counts by
// upper bound, the count and the sum.
struct HistogramDelta {
  std::vector<std::pair<double, double>> buckets;  // (le, cumulative count), +inf last
  double count = 0;
  double sum = 0;
  // The q-quantile (0..1) by linear interpolation inside its bucket (as
  // Prometheus' histogram_quantile does); 0 when empty.
  double Quantile(double q) const;
};
HistogramDelta HistogramBetween(const std::vector<MetricSample>& before, const std::vector<MetricSample>& after,
                                absl::string_view name);

// The pid of the process with a socket listening on TCP `port` (IPv4 or
// IPv6, any address): /proc/net/tcp{,6} and /proc/<pid>/fd. kNotFound when
// none (or it is not visible to this user).
absl::StatusOr<pid_t> PidListeningOn(int port);

// CPU time (user + system, seconds) and resident memory (MiB) of `pid` now.
struct ProcSample {
  double cpu_s = 0;
  double rss_mb = 0;
};
absl::StatusOr<ProcSample> ReadProc(pid_t pid);

// Peak CPU (cores, over sampling intervals of about a second) and peak RSS
// of one process, and how much its RSS grew after a mark (the end of a
// warm-up: the first sample with `after_mark` is the base).
class ProcWatch {
 public:
  ProcWatch(std::string name, pid_t pid) : name_(std::move(name)), pid_(pid) {}
  // Reads /proc; `wall_s` is a monotonic wall time in seconds.
  void Sample(double wall_s, bool after_mark = false);
  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  double cpu_cores_peak() const { return cpu_peak_; }
  double cpu_cores_mean() const;
  double rss_mb_peak() const { return rss_peak_; }
  double rss_mb_first() const { return rss_first_; }
  double rss_mb_last() const { return rss_last_; }
  // The RSS of the first sample after the mark, and the peak after it over
  // that, in percent; nullopt before the mark.
  std::optional<double> rss_mb_at_mark() const { return rss_mark_; }
  std::optional<double> rss_growth_after_mark_pct() const;
  bool alive() const { return alive_; }
  // (wall_s, cores) and (wall_s, rss) over the run, for the picture.
  const std::vector<std::pair<double, double>>& cpu_series() const { return cpu_series_; }

 private:
  std::string name_;
  pid_t pid_;
  bool alive_ = true;
  std::optional<ProcSample> first_;
  double first_wall_ = 0;
  std::optional<ProcSample> last_;
  double last_wall_ = 0;
  double cpu_peak_ = 0;
  double rss_peak_ = 0, rss_first_ = 0, rss_last_ = 0;
  std::optional<double> rss_mark_;
  double rss_peak_after_mark_ = 0;
  std::vector<std::pair<double, double>> cpu_series_;
};

}  // namespace forklane::load

#endif  // FORKLANE_TOOLS_LOAD_STATS_H_
