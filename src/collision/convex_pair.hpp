// The narrow phase of one pair of convex collision shapes: exact signed distance, and the
// multi-point contact set.
//
// Distance.
//   * Point and segment cores (sphere, capsule pairs): closed form.
//   * Otherwise Bullet's GJK (btGjkEpaSolver2::Distance on the margin-0 cores) gives the
//     separating direction n. Its answer is checked against the separation along n (a lower
//     bound of the distance) and GJK is rerun from other directions if it fails, because
//     Bullet's GJK sometimes stops early. The features facing each other along n
//     (contact_feature.hpp) then give the closest pair in closed form (feature_distance.hpp):
//     exact to rounding for polytopes, and for a cylinder wherever the closest point is on its
//     side or over a cap's polygon; near a cylinder's rim GJK's pair stands (observed within
//     1e-9 of the size of the exact distance).
//   * Overlapping polytopes (and polytopes whose GJK answer never passed its check): the
//     separating-axis test, exact; if it finds them apart after all, every feature pair is tried.
//   * Overlapping pairs with a cylinder: Bullet's EPA (btGjkEpaSolver2::Penetration), to its
//     tolerance.
//
// Contacts. The feature contacts between the facing features (feature_contacts.hpp), plus the
// closest pair itself when none of them is as close (vertex-vertex, vertex-edge, edges that do
// not cross seen along n, a cylinder's rim between its rim points). A point core (sphere) gives
// the closest pair only.
#pragma once

#include <vector>

#include "collision/collision_shape.hpp"
#include "collision/feature_contacts.hpp"
#include "collision/separation.hpp"

namespace tumble {

// Length slack of the geometric tests, relative to the size of the pair.
inline constexpr double kRelativeTolerance = 1e-9;

// Signed distance of the two shapes (rounding included: core distance - radius_a - radius_b),
// the normal from B to A and the witness points on the cores.
Separation convex_separation(const ConvexCollisionShape& a, const Placement& pa,
                             const ConvexCollisionShape& b, const Placement& pb);

// Appends the pair's contacts with gap < activation (world frame, gap = normal · (pa - pb) -
// radius_a - radius_b) and returns the separation. The closest pair is added only if B's point
// of it is on an active feature (static meshes: a neighbouring triangle reports it instead).
Separation convex_contacts(const ConvexCollisionShape& a, const Placement& pa,
                           const ConvexCollisionShape& b, const Placement& pb, double activation,
                           std::vector<WorldContact>& out);

}  // namespace tumble
