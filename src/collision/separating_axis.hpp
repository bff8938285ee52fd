// Exact signed distance of two overlapping convex polytopes by the separating-axis test.
//
// For polytopes the penetration depth is the smallest overlap over the face normals of both and
// the cross products of their edge directions, so SAT is exact, whereas EPA stops at a tolerance.
// Used when GJK reports overlap. Edge pairs of two solid polytopes are pruned to those that form
// a face of the Minkowski difference (their Gauss-map arcs cross: D. Gregorius, "The Separating
// Axis Test between Convex Polyhedra", GDC 2013); with a point, segment or flat triangle every
// edge pair is tried, with full support functions.
#pragma once

#include <Eigen/Core>

#include "collision/collision_shape.hpp"
#include "collision/separation.hpp"

namespace tumble {

// The axis of largest separation (the least overlap), as a core distance (no rounding).
// Positive when the polytopes are apart (then only a lower bound of the distance).
Separation separating_axis(const ConvexPolytope& a, const Placement& pa, const ConvexPolytope& b,
                           const Placement& pb);

}  // namespace tumble
