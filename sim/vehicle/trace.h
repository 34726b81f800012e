// -----------------------------------------------------------------------------
// File: trace.h
// -----------------------------------------------------------------------------
//
// The executed trajectory of a simulated forklift: its TRUE pose at every
// control step (Vehicle::TakeTrace), written as CSV one line at a time while
// it drives, read back for the closed-loop check that no two forklift bodies
// ever touched (issue 4; Vivaldini et al. 2010, section IV: "the final paths
// ... were collision-free").
//
// CSV: a header line "time_s,x,y,theta", then one line per sample: warehouse
// time in seconds (3 decimals: whole ticks), x and y in metres, theta in
// radians (6 decimals each), every line ending in '\n'. Times strictly
// increase.
#ifndef FORKLANE_SIM_VEHICLE_TRACE_H_
#define FORKLANE_SIM_VEHICLE_TRACE_H_

#include <cstddef>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/common/time.h"
#include "sim/localization/kinematics.h"

namespace forklane::sim {

struct TraceSample {
  Ticks time = 0;
  Pose2D pose;
};

// "time_s,x,y,theta\n".
std::string TraceCsvHeader();
// One sample as a CSV line, "12.350,5.000000,3.250000,1.570796\n".
std::string TraceCsvLine(const TraceSample& sample);

// Reads a trace file written with the two functions above. Errors name the
// file, and the line as "path:line:": kNotFound when it cannot be read;
// kInvalidArgument for a missing or different header, a line without
// exactly 4 fields, a field that is not a finite number (naming it), or a
// time not after the previous line's.
absl::StatusOr<std::vector<TraceSample>> ReadTraceCsv(absl::string_view path);

// The pose of `trace` (sorted by time, not empty) at time `t`: interpolated
// linearly between the samples around it (the heading the short way round),
// its first pose before it starts and its last pose after it ends.
Pose2D PoseAt(const std::vector<TraceSample>& trace, Ticks t);

struct BodyDistance {
  double distance_m = 0.0;  // +infinity with fewer than two non-empty traces
  size_t a = 0;             // indices into the traces, a < b
  size_t b = 0;
  Ticks time = 0;  // when (the earliest time of the minimum)
};

// The minimum distance (FootprintDistance, 0 when touching) between any two
// bodies of `footprint` over the traces' common time span, from the latest
// first sample of the non-empty traces to `until`, sampled every `step`
// ticks (a step < 1 counts as 1) and at `until` (only at the start when
// `until` precedes it); each trace is held at its
// last pose after it ends (a dead forklift stays where it stopped). Empty
// traces are skipped. Ties go to the earliest time, then the lowest pair.
BodyDistance MinBodyDistance(const std::vector<std::vector<TraceSample>>& traces,
                             const Footprint& footprint, Ticks step, Ticks until);

}  // namespace forklane::sim

#endif  // FORKLANE_SIM_VEHICLE_TRACE_H_
