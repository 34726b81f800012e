// -----------------------------------------------------------------------------
// File: geometry.h
// -----------------------------------------------------------------------------
//
// Plane geometry in the map's frame, the one copy shared by the core, the
// simulator and the services: a point, the distance between two points, and
// the projection of a point onto a segment (where along an arc a forklift is,
// how far it is from the arc's lane).
//
// Units: metres, in the frame of the map's node coordinates (NodeSpec::x, y).
// The functions expect finite coordinates; they do not check them.
#ifndef FORKLANE_CORE_MAP_GEOMETRY_H_
#define FORKLANE_CORE_MAP_GEOMETRY_H_

namespace forklane::map {

// A position in the map's plane, metres.
struct Point {
  double x = 0.0;
  double y = 0.0;

  friend bool operator==(const Point&, const Point&) = default;
};

// The Euclidean distance between a and b, metres.
double Distance(Point a, Point b);

// Where a point p lies relative to the segment from a to b. The segment's
// points are a + t (b - a) for t in [0, 1].
struct SegmentProjection {
  // The parameter of p's foot on the line through a and b: < 0 before a,
  // > 1 beyond b. 0 for a degenerate segment.
  double t_unclamped = 0.0;
  // t_unclamped clamped to [0, 1]: the parameter of `closest`.
  double t_clamped = 0.0;
  // a + t_clamped (b - a): the point of the segment nearest p (at
  // t_clamped = 1 it may differ from b by a rounding error).
  Point closest;
  // Distance(p, closest), metres: p's distance to the segment.
  double distance = 0.0;
};

// The projection of p onto the segment a-b. A degenerate segment (a == b, or
// a and b so close that the squared length rounds to 0) is the point a:
// both parameters are 0, `closest` is a and `distance` is Distance(p, a).
SegmentProjection ProjectOntoSegment(Point p, Point a, Point b);

// The distance from p to the segment a-b, metres (to a when a == b):
// ProjectOntoSegment(p, a, b).distance.
double DistanceToSegment(Point p, Point a, Point b);

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_GEOMETRY_H_
