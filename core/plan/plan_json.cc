// The plan file format (docs/plan-format.md).
//
// Output is written directly rather than through an nlohmann::json document:
// building and dumping a DOM of 240k waypoints (800 forklifts x 300) took 1.5
// to 2 s on the development machine, while big runs need their plan written
// in a fraction of a second. The
// layout is that of nlohmann's dump(2) except that each waypoint takes one
// line. Every number is written as an exact decimal rounded to what the plan
// means: times to the millisecond (the core's tick, core/common/time.h),
// positions, headings and the planning wall time to six decimals; trailing
// zeros are trimmed, so integral values appear as integers (18, 18.5, 1.414).
// Reading uses nlohmann through core/common/json_reader.h.
#include "core/plan/plan_json.h"

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "nlohmann/json.hpp"

namespace forklane::plan {
namespace {

// Decimals kept when writing.
constexpr int kTimeDecimals = 3;      // seconds: milliseconds
constexpr int kPositionDecimals = 6;  // metres: micrometres
constexpr int kAngleDecimals = 6;     // degrees: microdegrees
constexpr int kWallTimeDecimals = 6;  // planning_seconds: microseconds

// Appends `value` rounded to `decimals` (0..6) places as a JSON number with
// trailing zeros (and a bare ".") trimmed. The digits are those of the
// rounded integer count of 10^-decimals units, so they are exact, and reading
// them back yields the double nearest that decimal.
void AppendNumber(double value, int decimals, std::string& out) {
  static constexpr int64_t kPow10[] = {1, 10, 100, 1000, 10000, 100000, 1000000};
  const int64_t unit = kPow10[decimals];
  const double scaled = value * static_cast<double>(unit);
  char buffer[32];
  if (!std::isfinite(scaled)) {
    out += "null";  // JSON has no infinity; plans hold finite numbers
    return;
  }
  if (std::fabs(scaled) >= 9e18) {  // beyond int64: no sub-unit digits to keep anyway
    const int n = std::snprintf(buffer, sizeof(buffer), "%.17g", value);
    out.append(buffer, static_cast<size_t>(n));
    return;
  }
  int64_t units = std::llround(scaled);
  if (units < 0) {
    out += '-';
    units = -units;
  }
  char* end = std::to_chars(buffer, buffer + sizeof(buffer), units / unit).ptr;
  int64_t fraction = units % unit;
  if (fraction != 0) {
    int digits = decimals;
    while (fraction % 10 == 0) {
      fraction /= 10;
      --digits;
    }
    *end++ = '.';
    for (int i = digits - 1; i >= 0; --i) {
      end[i] = static_cast<char>('0' + fraction % 10);
      fraction /= 10;
    }
    end += digits;
  }
  out.append(buffer, end);
}

// Appends `text` as a JSON string. Plain printable ASCII (every id we make)
// is copied; anything else is escaped by nlohmann, which also replaces
// invalid UTF-8 with U+FFFD instead of throwing.
void AppendString(absl::string_view text, std::string& out) {
  bool plain = true;
  for (const char c : text) {
    plain = plain && c >= 0x20 && c < 0x7f && c != '"' && c != '\\';
  }
  if (plain) {
    absl::StrAppend(&out, "\"", text, "\"");
    return;
  }
  out += nlohmann::json(std::string(text))
             .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

absl::string_view ActionName(Action action) {
  switch (action) {
    case Action::kLoad: return "load";
    case Action::kUnload: return "unload";
    case Action::kNone: break;
  }
  return "";
}

// One line: {"node": "n12", "x": 3, "y": 4, "arrive": 0, "depart": 18}
void AppendWaypoint(const Waypoint& w, std::string& out) {
  out += "{\"node\": ";
  AppendString(w.node, out);
  out += ", \"x\": ";
  AppendNumber(w.x, kPositionDecimals, out);
  out += ", \"y\": ";
  AppendNumber(w.y, kPositionDecimals, out);
  out += ", \"arrive\": ";
  AppendNumber(w.arrive, kTimeDecimals, out);
  out += ", \"depart\": ";
  AppendNumber(w.depart, kTimeDecimals, out);
  if (w.action != Action::kNone) {
    absl::StrAppend(&out, ", \"action\": \"", ActionName(w.action), "\", \"station\": ");
    AppendString(w.station, out);
  }
  out += '}';
}

void AppendForklift(const ForkliftPlan& f, std::string& out) {
  out += "    {\n      \"id\": ";
  AppendString(f.id, out);
  if (f.initial_heading_deg) {
    out += ",\n      \"initial_heading_deg\": ";
    AppendNumber(*f.initial_heading_deg, kAngleDecimals, out);
  }
  if (f.failure) {
    out += ",\n      \"failure\": ";
    AppendString(*f.failure, out);
  }
  if (f.removed_at) {
    out += ",\n      \"removed_at\": ";
    AppendNumber(*f.removed_at, kTimeDecimals, out);
  }
  if (f.waypoints.empty()) {
    out += ",\n      \"waypoints\": []\n    }";
    return;
  }
  out += ",\n      \"waypoints\": [";
  for (size_t k = 0; k < f.waypoints.size(); ++k) {
    out += k == 0 ? "\n        " : ",\n        ";
    AppendWaypoint(f.waypoints[k], out);
  }
  out += "\n      ]\n    }";
}

absl::StatusOr<Waypoint> ReadWaypoint(const nlohmann::json& value, const std::string& source,
                                      const std::string& path) {
  FL_ASSIGN_OR_RETURN(json::ObjectReader reader, json::ObjectReader::Make(value, source, path));
  FL_RETURN_IF_ERROR(
      reader.CheckKeys({"node", "x", "y", "arrive", "depart", "action", "station"}));
  Waypoint w;
  FL_ASSIGN_OR_RETURN(w.node, reader.String("node"));
  FL_ASSIGN_OR_RETURN(w.x, reader.Number("x"));
  FL_ASSIGN_OR_RETURN(w.y, reader.Number("y"));
  FL_ASSIGN_OR_RETURN(w.arrive, reader.Number("arrive"));
  FL_ASSIGN_OR_RETURN(w.depart, reader.Number("depart"));
  if (w.depart < w.arrive) {
    return reader.Error("depart", absl::StrCat("departs at ", w.depart,
                                               " s, before it arrives at ", w.arrive, " s"));
  }
  FL_ASSIGN_OR_RETURN(const std::optional<std::string> action, reader.OptionalString("action"));
  if (!action.has_value()) {
    if (reader.Has("station")) {
      return reader.Error("station",
                          "given without an action (only a \"load\" or \"unload\" waypoint "
                          "serves a station)");
    }
    return w;
  }
  if (*action == "load") {
    w.action = Action::kLoad;
  } else if (*action == "unload") {
    w.action = Action::kUnload;
  } else {
    return reader.Error("action", absl::StrCat("unknown action '", *action,
                                               "' (expected \"load\" or \"unload\")"));
  }
  if (!reader.Has("station")) {
    return reader.Error("station", absl::StrCat("missing: ", w.action == Action::kLoad ? "a" : "an",
                                                " \"", *action,
                                                "\" waypoint must name the station it serves"));
  }
  FL_ASSIGN_OR_RETURN(w.station, reader.String("station"));
  return w;
}

absl::StatusOr<ForkliftPlan> ReadForklift(const nlohmann::json& value, const std::string& source,
                                          const std::string& path) {
  FL_ASSIGN_OR_RETURN(json::ObjectReader reader, json::ObjectReader::Make(value, source, path));
  FL_RETURN_IF_ERROR(reader.CheckKeys({"id", "initial_heading_deg", "failure", "removed_at", "waypoints"}));
  ForkliftPlan f;
  FL_ASSIGN_OR_RETURN(f.id, reader.String("id"));
  FL_ASSIGN_OR_RETURN(f.initial_heading_deg, reader.OptionalNumber("initial_heading_deg"));
  FL_ASSIGN_OR_RETURN(f.failure, reader.OptionalString("failure"));
  FL_ASSIGN_OR_RETURN(f.removed_at, reader.OptionalNumber("removed_at"));
  FL_ASSIGN_OR_RETURN(const nlohmann::json* waypoints, reader.Array("waypoints"));
  f.waypoints.reserve(waypoints->size());
  for (size_t k = 0; k < waypoints->size(); ++k) {
    const std::string waypoint_path = absl::StrCat(path, ".waypoints[", k, "]");
    FL_ASSIGN_OR_RETURN(Waypoint w, ReadWaypoint((*waypoints)[k], source, waypoint_path));
    if (k > 0 && w.arrive < f.waypoints.back().depart) {
      return absl::InvalidArgumentError(absl::StrCat(
          source, ": ", waypoint_path, ".arrive: arrives at ", w.arrive,
          " s, before the forklift departs from waypoints[", k - 1, "] at ",
          f.waypoints.back().depart, " s"));
    }
    f.waypoints.push_back(std::move(w));
  }
  if (f.removed_at && (f.waypoints.empty() || *f.removed_at < f.waypoints.back().arrive)) {
    return reader.Error("removed_at", f.waypoints.empty()
                                          ? std::string("needs at least one waypoint")
                                          : absl::StrCat("is ", *f.removed_at, " s, before the arrival at the last waypoint (",
                                                         f.waypoints.back().arrive, " s)"));
  }
  return f;
}

absl::StatusOr<double> NonNegative(const json::ObjectReader& reader, absl::string_view key) {
  FL_ASSIGN_OR_RETURN(const double value, reader.Number(key));
  if (value < 0.0) return reader.Error(key, absl::StrCat("must be >= 0, got ", value));
  return value;
}

absl::StatusOr<PlanMetrics> ReadMetrics(const nlohmann::json& value, const std::string& source) {
  FL_ASSIGN_OR_RETURN(json::ObjectReader reader,
                      json::ObjectReader::Make(value, source, "metrics"));
  FL_RETURN_IF_ERROR(
      reader.CheckKeys({"sum_of_costs", "makespan", "turns", "planning_seconds"}));
  PlanMetrics m;
  FL_ASSIGN_OR_RETURN(m.sum_of_costs, NonNegative(reader, "sum_of_costs"));
  FL_ASSIGN_OR_RETURN(m.makespan, NonNegative(reader, "makespan"));
  FL_ASSIGN_OR_RETURN(const double turns, NonNegative(reader, "turns"));
  if (turns != std::trunc(turns) || turns > 2147483647.0) {
    return reader.Error("turns", absl::StrCat("must be a whole number, got ", turns));
  }
  m.turns = static_cast<int>(turns);
  FL_ASSIGN_OR_RETURN(m.planning_seconds, NonNegative(reader, "planning_seconds"));
  return m;
}

}  // namespace

std::string PlanToJson(const Plan& plan) {
  size_t waypoints = 0;
  for (const ForkliftPlan& f : plan.forklifts) waypoints += f.waypoints.size();
  std::string out;
  out.reserve(128 * plan.forklifts.size() + 96 * waypoints + 256);  // typical line lengths

  out += "{\n  \"forklifts\": [";
  for (size_t i = 0; i < plan.forklifts.size(); ++i) {
    out += i == 0 ? "\n" : ",\n";
    AppendForklift(plan.forklifts[i], out);
  }
  out += plan.forklifts.empty() ? "],\n" : "\n  ],\n";
  out += "  \"metrics\": {\n    \"sum_of_costs\": ";
  AppendNumber(plan.metrics.sum_of_costs, kTimeDecimals, out);
  out += ",\n    \"makespan\": ";
  AppendNumber(plan.metrics.makespan, kTimeDecimals, out);
  absl::StrAppend(&out, ",\n    \"turns\": ", plan.metrics.turns, ",\n    \"planning_seconds\": ");
  AppendNumber(plan.metrics.planning_seconds, kWallTimeDecimals, out);
  out += "\n  }\n}\n";
  return out;
}

absl::StatusOr<Plan> ParsePlanJson(absl::string_view json_text, absl::string_view source_name) {
  FL_ASSIGN_OR_RETURN(const nlohmann::json document, json::Parse(json_text, source_name));
  const std::string source(source_name);
  FL_ASSIGN_OR_RETURN(json::ObjectReader top, json::ObjectReader::Make(document, source, ""));
  FL_RETURN_IF_ERROR(top.CheckKeys({"forklifts", "metrics"}));
  FL_ASSIGN_OR_RETURN(const nlohmann::json* forklifts, top.Array("forklifts"));

  Plan plan;
  plan.forklifts.reserve(forklifts->size());
  absl::flat_hash_map<std::string, size_t> index_of_id;
  for (size_t i = 0; i < forklifts->size(); ++i) {
    const std::string path = absl::StrCat("forklifts[", i, "]");
    FL_ASSIGN_OR_RETURN(ForkliftPlan f, ReadForklift((*forklifts)[i], source, path));
    if (const auto [it, inserted] = index_of_id.emplace(f.id, i); !inserted) {
      return absl::InvalidArgumentError(absl::StrCat(source, ": ", path,
                                                     ".id: duplicate forklift id '", f.id,
                                                     "' (also forklifts[", it->second, "])"));
    }
    plan.forklifts.push_back(std::move(f));
  }
  if (top.Has("metrics")) {
    FL_ASSIGN_OR_RETURN(plan.metrics, ReadMetrics(*document.find("metrics"), source));
  }
  return plan;
}

absl::StatusOr<Plan> LoadPlanJson(const std::string& path) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(path));
  return ParsePlanJson(text, path);
}

}  // namespace forklane::plan
