// A self-contained SVG 1.1 picture of a plan on its map. Layers, bottom to
// top: the map (arcs as thin grey lines, one-way arcs dashed; for big grids
// the blocked cells instead), the stations as small squares coloured by kind,
// each forklift's route (a polyline from a circle at its start to a square at
// its end), the marks (red rings with the label as tooltip), then the legend.
//
// Coordinates: the drawing is about kDrawWidth pixels wide, aspect kept.
// MovingAI grids keep their file's orientation (row 0 at the top); other maps
// are drawn like a floor plan, +y up.
#include "core/plan/plan_svg.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace forklane::plan {
namespace {

constexpr double kDrawWidth = 1000.0;   // px, width of the map drawing
constexpr double kMaxDrawHeight = 3000.0;  // px, cap for very tall maps
constexpr double kMargin = 40.0;        // px around the drawing
constexpr double kLegendWidth = 180.0;  // px, column right of the drawing
constexpr double kLegendRow = 16.0;     // px per legend entry
constexpr size_t kMaxLegendEntries = 30;
// Grids with more nodes than this show blocked cells instead of arcs.
constexpr int kMaxGridNodesWithArcs = 5000;
constexpr double kGoldenAngleDeg = 137.50776405003785;

// Escapes the five XML special characters.
std::string Escape(absl::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// A pixel value with one decimal, without a trailing ".0".
std::string Px(double v) {
  char buffer[32];
  const int n = std::snprintf(buffer, sizeof(buffer), "%.1f", v);
  absl::string_view s(buffer, static_cast<size_t>(std::max(n, 0)));
  if (s.size() >= 2 && s.substr(s.size() - 2) == ".0") s.remove_suffix(2);
  if (s == "-0") s = "0";
  return std::string(s);
}

// The i-th forklift colour: hues a golden angle apart, so that neighbours in
// the list never look alike, however many there are.
std::string RouteColour(size_t i) {
  const double hue = std::fmod(static_cast<double>(i) * kGoldenAngleDeg, 360.0);
  constexpr double kSaturation = 0.75;
  constexpr double kLightness = 0.42;
  const double chroma = (1.0 - std::fabs(2.0 * kLightness - 1.0)) * kSaturation;
  const double h = hue / 60.0;  // the sextant of the colour wheel, [0, 6)
  const double second = chroma * (1.0 - std::fabs(std::fmod(h, 2.0) - 1.0));
  // Per sextant, which of (chroma, second, 0) goes to red, green and blue.
  const double rgb_by_sextant[6][3] = {{chroma, second, 0.0}, {second, chroma, 0.0},
                                       {0.0, chroma, second}, {0.0, second, chroma},
                                       {second, 0.0, chroma}, {chroma, 0.0, second}};
  const double* rgb = rgb_by_sextant[std::clamp(static_cast<int>(h), 0, 5)];
  const double m = kLightness - chroma / 2.0;
  char buffer[8];
  std::snprintf(buffer, sizeof(buffer), "#%02x%02x%02x",
                static_cast<unsigned>(std::lround((rgb[0] + m) * 255.0)),
                static_cast<unsigned>(std::lround((rgb[1] + m) * 255.0)),
                static_cast<unsigned>(std::lround((rgb[2] + m) * 255.0)));
  return buffer;
}

absl::string_view StationColour(map::StationKind kind) {
  switch (kind) {
    case map::StationKind::kLoading: return "#1f77b4";
    case map::StationKind::kUnloading: return "#ff7f0e";
    case map::StationKind::kDepot: return "#2ca02c";
    case map::StationKind::kCharger: return "#9467bd";
  }
  return "#000000";
}

// Maps metres to pixels.
class Frame {
 public:
  Frame(const map::WarehouseMap& map, const Plan& plan, const std::vector<SvgMark>& marks) {
    y_down_ = map.grid().has_value();
    if (map.grid().has_value()) {
      // Cells are unit squares centred on (column, row).
      Extend(-0.5, -0.5);
      Extend(map.grid()->width - 0.5, map.grid()->height - 0.5);
    }
    for (const map::Node& n : map.nodes()) Extend(n.x, n.y);
    for (const ForkliftPlan& f : plan.forklifts) {
      for (const Waypoint& w : f.waypoints) Extend(w.x, w.y);
    }
    for (const SvgMark& m : marks) Extend(m.x, m.y);
    if (min_x_ > max_x_) {  // nothing to draw
      min_x_ = min_y_ = 0.0;
      max_x_ = max_y_ = 1.0;
    }
    const double w = max_x_ - min_x_;
    const double h = max_y_ - min_y_;
    scale_ = w > 0.0 ? kDrawWidth / w : (h > 0.0 ? kDrawWidth / h : 1.0);
    if (h * scale_ > kMaxDrawHeight) scale_ = kMaxDrawHeight / h;
  }

  double X(double x) const { return kMargin + (x - min_x_) * scale_; }
  double Y(double y) const {
    return kMargin + (y_down_ ? y - min_y_ : max_y_ - y) * scale_;
  }
  double scale() const { return scale_; }
  double width() const { return (max_x_ - min_x_) * scale_; }
  double height() const { return (max_y_ - min_y_) * scale_; }

 private:
  void Extend(double x, double y) {
    min_x_ = std::min(min_x_, x);
    max_x_ = std::max(max_x_, x);
    min_y_ = std::min(min_y_, y);
    max_y_ = std::max(max_y_, y);
  }

  bool y_down_ = false;
  double min_x_ = std::numeric_limits<double>::infinity();
  double min_y_ = std::numeric_limits<double>::infinity();
  double max_x_ = -std::numeric_limits<double>::infinity();
  double max_y_ = -std::numeric_limits<double>::infinity();
  double scale_ = 1.0;
};

void DrawArcs(const map::WarehouseMap& map, const Frame& frame, std::string& out) {
  std::string two_way;
  std::string one_way;
  for (const map::Arc& arc : map.arcs()) {
    const map::Node& a = map.node(arc.from);
    const map::Node& b = map.node(arc.to);
    absl::StrAppend(arc.two_way ? &two_way : &one_way, "<line x1=\"", Px(frame.X(a.x)),
                    "\" y1=\"", Px(frame.Y(a.y)), "\" x2=\"", Px(frame.X(b.x)), "\" y2=\"",
                    Px(frame.Y(b.y)), "\"/>\n");
  }
  if (!two_way.empty()) {
    absl::StrAppend(&out, "<g stroke=\"#c0c0c0\" stroke-width=\"1\" stroke-linecap=\"round\">\n",
                    two_way, "</g>\n");
  }
  if (!one_way.empty()) {
    absl::StrAppend(&out,
                    "<g stroke=\"#c0c0c0\" stroke-width=\"1\" stroke-dasharray=\"4 2\">\n",
                    one_way, "</g>\n");
  }
}

// The grid's area in light grey, then its blocked cells, one rectangle per
// horizontal run to keep the file small.
void DrawBlockedCells(const map::GridInfo& grid, const Frame& frame, std::string& out) {
  absl::StrAppend(&out, "<g fill=\"#404040\" shape-rendering=\"crispEdges\">\n<rect x=\"",
                  Px(frame.X(-0.5)), "\" y=\"", Px(frame.Y(-0.5)), "\" width=\"",
                  Px(grid.width * frame.scale()), "\" height=\"", Px(grid.height * frame.scale()),
                  "\" fill=\"#f0f0f0\"/>\n");
  for (int row = 0; row < grid.height; ++row) {
    int col = 0;
    while (col < grid.width) {
      if (grid.NodeAt(col, row) != map::kNoNode) {
        ++col;
        continue;
      }
      const int first = col;
      while (col < grid.width && grid.NodeAt(col, row) == map::kNoNode) ++col;
      absl::StrAppend(&out, "<rect x=\"", Px(frame.X(first - 0.5)), "\" y=\"",
                      Px(frame.Y(row - 0.5)), "\" width=\"", Px((col - first) * frame.scale()),
                      "\" height=\"", Px(frame.scale()), "\"/>\n");
    }
  }
  absl::StrAppend(&out, "</g>\n");
}

void DrawStations(const map::WarehouseMap& map, const Frame& frame, double size,
                  std::string& out) {
  if (map.stations().empty()) return;
  absl::StrAppend(&out, "<g font-family=\"sans-serif\" font-size=\"10\" fill=\"#202020\">\n");
  for (const map::Station& s : map.stations()) {
    const map::Node& n = map.node(s.node);
    const double x = frame.X(n.x);
    const double y = frame.Y(n.y);
    const std::string id = Escape(s.id);
    absl::StrAppend(&out, "<rect x=\"", Px(x - size / 2), "\" y=\"", Px(y - size / 2),
                    "\" width=\"", Px(size), "\" height=\"", Px(size), "\" fill=\"",
                    StationColour(s.kind), "\"><title>", id, " (",
                    map::StationKindName(s.kind), ")</title></rect>\n");
    absl::StrAppend(&out, "<text x=\"", Px(x + size / 2 + 2), "\" y=\"", Px(y - size / 2 - 1),
                    "\">", id, "</text>\n");
  }
  absl::StrAppend(&out, "</g>\n");
}

void DrawRoute(const ForkliftPlan& f, const std::string& colour, const Frame& frame,
               double size, std::string& out) {
  if (f.waypoints.empty()) return;
  const std::string id = Escape(f.id);
  const double start_x = frame.X(f.waypoints.front().x);
  const double start_y = frame.Y(f.waypoints.front().y);
  absl::StrAppend(&out, "<g fill=\"", colour, "\"><title>", id,
                  f.failure ? absl::StrCat(" (failed: ", Escape(*f.failure), ")") : "",
                  "</title>\n");
  if (!f.failure) {
    absl::StrAppend(&out, "<polyline fill=\"none\" stroke=\"", colour, "\" stroke-width=\"",
                    Px(std::clamp(size / 4, 1.0, 2.0)),
                    "\" stroke-opacity=\"0.85\" stroke-linejoin=\"round\" points=\"");
    std::string last;
    for (const Waypoint& w : f.waypoints) {
      // Waiting and turning in place repeat a point; write it once.
      std::string point = absl::StrCat(Px(frame.X(w.x)), ",", Px(frame.Y(w.y)));
      if (point == last) continue;
      absl::StrAppend(&out, last.empty() ? "" : " ", point);
      last = std::move(point);
    }
    absl::StrAppend(&out, "\"/>\n");
    const Waypoint& end = f.waypoints.back();
    absl::StrAppend(&out, "<rect x=\"", Px(frame.X(end.x) - size / 2), "\" y=\"",
                    Px(frame.Y(end.y) - size / 2), "\" width=\"", Px(size), "\" height=\"",
                    Px(size), "\"/>\n");
  }
  absl::StrAppend(&out, "<circle cx=\"", Px(start_x), "\" cy=\"", Px(start_y), "\" r=\"",
                  Px(size / 2), "\"/>\n</g>\n");
}

void DrawMarks(const std::vector<SvgMark>& marks, const Frame& frame, double size,
               std::string& out) {
  if (marks.empty()) return;
  absl::StrAppend(&out, "<g fill=\"none\" stroke=\"#e00000\" stroke-width=\"2.5\">\n");
  for (const SvgMark& m : marks) {
    absl::StrAppend(&out, "<circle cx=\"", Px(frame.X(m.x)), "\" cy=\"", Px(frame.Y(m.y)),
                    "\" r=\"", Px(size + 3), "\"><title>", Escape(m.label),
                    "</title></circle>\n");
  }
  absl::StrAppend(&out, "</g>\n");
}

void DrawLegend(const Plan& plan, double left, std::string& out) {
  absl::StrAppend(&out, "<g font-family=\"sans-serif\" font-size=\"12\" fill=\"#202020\">\n");
  for (size_t i = 0; i < plan.forklifts.size(); ++i) {
    const ForkliftPlan& f = plan.forklifts[i];
    const double y = kMargin + kLegendRow * static_cast<double>(i);
    absl::StrAppend(&out, "<rect x=\"", Px(left), "\" y=\"", Px(y),
                    "\" width=\"12\" height=\"12\" fill=\"", RouteColour(i), "\"/><text x=\"",
                    Px(left + 18), "\" y=\"", Px(y + 10), "\">", Escape(f.id),
                    f.failure ? " (failed)" : "", "</text>\n");
  }
  absl::StrAppend(&out, "</g>\n");
}

// Marker size in pixels: a fraction of a typical arc's drawn length, so that
// markers on a dense grid do not swallow their neighbours.
double MarkerSize(const map::WarehouseMap& map, const Frame& frame) {
  constexpr double kMin = 3.0;
  constexpr double kMax = 8.0;
  if (map.num_arcs() == 0) return kMax;
  double total = 0.0;
  for (const map::Arc& arc : map.arcs()) total += arc.length;
  const double mean_px = total / map.num_arcs() * frame.scale();
  return std::clamp(0.6 * mean_px, kMin, kMax);
}

}  // namespace

std::string PlanToSvg(const map::WarehouseMap& map, const Plan& plan,
                      const std::vector<SvgMark>& marks) {
  const Frame frame(map, plan, marks);
  const double size = MarkerSize(map, frame);
  const bool legend = !plan.forklifts.empty() && plan.forklifts.size() <= kMaxLegendEntries;
  const double width = 2 * kMargin + frame.width() + (legend ? kLegendWidth : 0.0);
  const double legend_height = legend ? kLegendRow * static_cast<double>(plan.forklifts.size()) : 0;
  const double height = 2 * kMargin + std::max(frame.height(), legend_height);
  const std::string title = Escape(absl::StrCat("Plan on map '", map.name(), "': ",
                                                plan.forklifts.size(), " forklifts, makespan ",
                                                plan.metrics.makespan, " s, sum of costs ",
                                                plan.metrics.sum_of_costs, " s"));

  std::string out;
  absl::StrAppend(&out, "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"",
                  Px(width), "\" height=\"", Px(height), "\" viewBox=\"0 0 ", Px(width), " ",
                  Px(height), "\">\n<title>", title, "</title>\n");
  absl::StrAppend(&out, "<rect x=\"0\" y=\"0\" width=\"", Px(width), "\" height=\"", Px(height),
                  "\" fill=\"#ffffff\"/>\n");
  absl::StrAppend(&out, "<text x=\"", Px(kMargin), "\" y=\"", Px(kMargin / 2 + 5),
                  "\" font-family=\"sans-serif\" font-size=\"14\" fill=\"#202020\">", title,
                  "</text>\n");

  if (map.grid().has_value() && map.num_nodes() > kMaxGridNodesWithArcs) {
    DrawBlockedCells(*map.grid(), frame, out);
  } else {
    DrawArcs(map, frame, out);
  }
  DrawStations(map, frame, size, out);
  for (size_t i = 0; i < plan.forklifts.size(); ++i) {
    DrawRoute(plan.forklifts[i], RouteColour(i), frame, size, out);
  }
  DrawMarks(marks, frame, size, out);
  if (legend) DrawLegend(plan, 2 * kMargin + frame.width(), out);
  absl::StrAppend(&out, "</svg>\n");
  return out;
}

}  // namespace forklane::plan
