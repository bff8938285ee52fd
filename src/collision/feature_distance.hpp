// Exact closest points between features (points, segments, convex polygons in 3D).
//
// GJK (Bullet) finds the separating direction and the features that face each other; the
// distance is then recomputed here from the features themselves, in closed form, so that gaps are
// exact to rounding rather than to GJK's termination tolerance. Between two disjoint convex
// polygons the closest pair is always a vertex against the other polygon or an edge against an
// edge, so trying all of those is exact.
#pragma once

#include <Eigen/Core>

#include "collision/contact_feature.hpp"

namespace tumble {

struct SegmentClosest {
  double s = 0.0;  // parameter on the first segment, in [0, 1]
  double t = 0.0;  // parameter on the second segment, in [0, 1]
  Eigen::Vector3d p;
  Eigen::Vector3d q;
};

// Closest points of segments [a0, a1] and [b0, b1] (degenerate segments allowed). Ericson,
// Real-Time Collision Detection, Sec. 5.1.9.
SegmentClosest closest_segments(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                const Eigen::Vector3d& b0, const Eigen::Vector3d& b1);

// Whether p projects (along the polygon normal) into the polygon, with slack `tol` (a length).
bool projects_into_polygon(const Feature& polygon, const Eigen::Vector3d& p, double tol);

struct FeatureClosest {
  Eigen::Vector3d pa;  // on feature a
  Eigen::Vector3d pb;  // on feature b
  double distance = 0.0;
  bool b_active = true;  // the point on b lies on an active vertex / edge of b, or inside b
};

// Closest points of two features, assumed disjoint. Ties keep the first candidate in the order
// vertices of a, vertices of b, edge pairs.
FeatureClosest closest_features(const Feature& a, const Feature& b, double tol);

// Closest points of two disjoint convex polytopes (points, segments and triangles included) by
// trying every vertex-face, vertex-edge and edge-edge pair: O(V F + E²), exact, and independent
// of GJK, which is what it is for: the fallback when GJK's answer fails its check.
FeatureClosest closest_polytopes(const ConvexPolytope& a, const Placement& pa,
                                 const ConvexPolytope& b, const Placement& pb, double tol);

}  // namespace tumble
