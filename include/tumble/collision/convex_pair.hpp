// The narrow phase of one pair of convex collision shapes: exact signed distance, and the
// multi-point contact set.
//
// Distance. Point and segment cores (sphere, capsule) pairs in closed form. Otherwise Bullet's
// GJK (btGjkEpaSolver2::Distance, margin-0 cores) gives the separating direction n; the facing
// features along n (contact_feature.hpp) then give the exact closest pair in closed form
// (feature_distance.hpp). Overlapping polytopes: separating-axis test (exact). Overlapping
// pairs with a cylinder: Bullet's EPA (btGjkEpaSolver2::Penetration), to its tolerance. For
// cylinders out of contact the GJK witnesses are used as they are (measured error ~1e-13 m).
//
// Contacts. The feature contacts between the facing features (feature_contacts.hpp), plus the
// closest pair itself when none of them is as close (vertex-vertex, vertex-edge, or edges that
// do not cross seen along n; cylinder rims between the rim points). A point core (sphere) gives
// the closest pair only.
#pragma once

#include <vector>

#include "tumble/collision/collision_shape.hpp"
#include "tumble/collision/feature_contacts.hpp"
#include "tumble/collision/separating_axis.hpp"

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
