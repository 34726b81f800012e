#include "core/map/geometry.h"

#include <algorithm>
#include <cmath>

namespace forklane::map {

double Distance(Point a, Point b) { return std::hypot(a.x - b.x, a.y - b.y); }

SegmentProjection ProjectOntoSegment(Point p, Point a, Point b) {
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  if (!(len2 > 0.0)) return {0.0, 0.0, a, Distance(p, a)};
  const double t = ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2;
  const double clamped = std::clamp(t, 0.0, 1.0);
  const Point closest{a.x + clamped * dx, a.y + clamped * dy};
  return {t, clamped, closest, Distance(p, closest)};
}

double DistanceToSegment(Point p, Point a, Point b) { return ProjectOntoSegment(p, a, b).distance; }

}  // namespace forklane::map
