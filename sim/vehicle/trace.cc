#include "sim/vehicle/trace.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "core/map/dimensions.h"

namespace forklane::sim {
namespace {

constexpr absl::string_view kHeader = "time_s,x,y,theta";
constexpr const char* kFieldNames[] = {"time_s", "x", "y", "theta"};

absl::Status LineError(absl::string_view path, size_t line, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": ", what));
}

// Pose of the segment a-b at fraction f, the heading the short way round.
Pose2D Interpolate(const Pose2D& a, const Pose2D& b, double f) {
  return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y),
          WrapAngle(a.theta + f * WrapAngle(b.theta - a.theta))};
}

// PoseAt for times that only increase: remembers the segment reached.
class TraceCursor {
 public:
  explicit TraceCursor(const std::vector<TraceSample>& trace) : trace_(trace) {}

  Pose2D At(Ticks t) {
    while (next_ < trace_.size() && trace_[next_].time <= t) ++next_;
    if (next_ == 0) return trace_.front().pose;
    if (next_ == trace_.size()) return trace_.back().pose;
    const TraceSample& a = trace_[next_ - 1];
    const TraceSample& b = trace_[next_];
    const double f = static_cast<double>(t - a.time) / static_cast<double>(b.time - a.time);
    return Interpolate(a.pose, b.pose, f);
  }

 private:
  const std::vector<TraceSample>& trace_;
  size_t next_ = 0;  // the first sample after the time last asked
};

}  // namespace

std::string TraceCsvHeader() { return absl::StrCat(kHeader, "\n"); }

std::string TraceCsvLine(const TraceSample& sample) {
  return absl::StrFormat("%.3f,%.6f,%.6f,%.6f\n", TicksToSeconds(sample.time), sample.pose.x,
                         sample.pose.y, sample.pose.theta);
}

absl::StatusOr<std::vector<TraceSample>> ReadTraceCsv(absl::string_view path) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(std::string(path)));
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();  // the final '\n'
  if (lines.empty() || absl::StripSuffix(lines[0], "\r") != kHeader) {
    return LineError(path, 1, absl::StrCat("expected the header '", kHeader, "'"));
  }
  std::vector<TraceSample> trace;
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t line = i + 1;
    const std::vector<absl::string_view> fields =
        absl::StrSplit(absl::StripSuffix(lines[i], "\r"), ',');
    if (fields.size() != 4) {
      return LineError(path, line,
                       absl::StrCat("expected 4 fields (", kHeader, "), got ", fields.size()));
    }
    double values[4];
    for (size_t f = 0; f < 4; ++f) {
      if (!absl::SimpleAtod(fields[f], &values[f]) || !std::isfinite(values[f])) {
        return LineError(path, line,
                         absl::StrCat(kFieldNames[f], " '", fields[f], "' is not a finite number"));
      }
    }
    const TraceSample sample{SecondsToTicks(values[0]), {values[1], values[2], values[3]}};
    if (!trace.empty() && sample.time <= trace.back().time) {
      return LineError(path, line,
                       absl::StrCat("time ", fields[0], " s is not after the previous line's ",
                                    TicksToSeconds(trace.back().time), " s"));
    }
    trace.push_back(sample);
  }
  return trace;
}

Pose2D PoseAt(const std::vector<TraceSample>& trace, Ticks t) { return TraceCursor(trace).At(t); }

BodyDistance MinBodyDistance(const std::vector<std::vector<TraceSample>>& traces,
                             const Footprint& footprint, Ticks step, Ticks until) {
  BodyDistance best{std::numeric_limits<double>::infinity(), 0, 0, 0};
  std::vector<size_t> live;  // indices of the non-empty traces
  std::vector<TraceCursor> cursors;
  Ticks start = std::numeric_limits<Ticks>::min();
  for (size_t i = 0; i < traces.size(); ++i) {
    if (traces[i].empty()) continue;
    live.push_back(i);
    cursors.emplace_back(traces[i]);
    start = std::max(start, traces[i].front().time);
  }
  if (live.size() < 2) return best;
  best.time = start;
  step = std::max<Ticks>(step, 1);
  // Two bodies whose centres are further apart than this (the body's
  // diagonal) plus the best distance so far cannot beat it.
  const double diameter = 2.0 * map::HalfDiagonal(footprint);
  std::vector<Pose2D> poses(live.size());
  for (Ticks t = start;; t = std::min(t + step, until)) {
    for (size_t i = 0; i < live.size(); ++i) poses[i] = cursors[i].At(t);
    for (size_t i = 0; i < live.size(); ++i) {
      for (size_t j = i + 1; j < live.size(); ++j) {
        const double centres = std::hypot(poses[i].x - poses[j].x, poses[i].y - poses[j].y);
        if (centres - diameter >= best.distance_m) continue;
        const double d = FootprintDistance(poses[i], footprint, poses[j], footprint);
        if (d < best.distance_m) best = {d, live[i], live[j], t};
      }
    }
    if (t >= until) break;
  }
  return best;
}

}  // namespace forklane::sim
