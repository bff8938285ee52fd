// A body as the collision world sees it, and the narrow phase between two bodies or a body and
// the ground, whatever their geometry (convex shape or triangle mesh).
//
// A MeshShape stays a triangle mesh (CollisionMesh), fixed or moving, unless it asks to collide
// as its convex hull (MeshCollision::convex_hull, moving bodies only); every other shape is a
// ConvexCollisionShape. Pairs of a convex body and a mesh have the convex body as A and the mesh
// as B; two meshes meet triangle against triangle. Contact sets against a mesh are the union of
// those against its triangles (convex_contacts), deduplicated, plus the mesh's closest pair if
// none of them is as close. The ground sees a moving mesh as its convex hull, which has the same
// distance to a plane and the same lowest points.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <utility>
#include <variant>
#include <vector>

#include "collision/collision_mesh.hpp"
#include "collision/collision_shape.hpp"
#include "collision/convex_pair.hpp"
#include "tumble/assert.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/collision/ground_plane.hpp"

namespace tumble {

struct CollisionBody {
  bool is_static = false;  // fixed bodies
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  double bounding_radius = 0.0;  // about the centre of mass
  // The core's vertices relative to the centre of mass, body frame (none for a static mesh; a
  // moving mesh's hull vertices): the points whose motion bounds the shape's (spin_radius,
  // collision/conservative_advancement.hpp).
  std::vector<Eigen::Vector3d> core_offsets;
  // Radius of the largest ball about the centre of mass inside the body (0 for a mesh): a motion
  // shorter than this cannot carry another body through it.
  double inscribed_radius = 0.0;
  std::variant<ConvexCollisionShape, CollisionMesh> geometry;
  // A moving mesh's convex hull: what the ground meets (unset for every other body).
  std::optional<ConvexCollisionShape> hull;

  const ConvexCollisionShape* convex() const {
    return std::get_if<ConvexCollisionShape>(&geometry);
  }
  const CollisionMesh* mesh() const { return std::get_if<CollisionMesh>(&geometry); }
  // The convex shape the ground meets: the shape itself, or a moving mesh's hull.
  const ConvexCollisionShape& ground_shape() const {
    TUMBLE_ASSERT(hull || convex() != nullptr, "the ground meets a moving body only");
    return hull ? *hull : *convex();
  }
};

CollisionBody make_collision_body(const RigidBody& body);

Eigen::AlignedBox3d world_bounds(const CollisionBody& body, const Placement& placement);

// Signed distance body-ground and the contacts with gap < activation (A = body, B = ground;
// contact points on the ground are the feet of the body points on the plane).
double ground_distance(const ConvexCollisionShape& shape, const Placement& placement,
                       const GroundPlane& ground);
void ground_contacts(const ConvexCollisionShape& shape, const Placement& placement,
                     const GroundPlane& ground, double activation, std::vector<WorldContact>& out);

// Triangles of `mesh` whose boxes come within `reach` of the convex shape's box.
void nearby_triangles(const ConvexCollisionShape& shape, const Placement& placement,
                      const CollisionMesh& mesh, const Placement& mesh_placement, double reach,
                      std::vector<int>& out);

// Smallest signed distance of the convex shape to the triangles within `reach` (+infinity if
// none), with its separation.
Separation mesh_separation(const ConvexCollisionShape& shape, const Placement& placement,
                           const CollisionMesh& mesh, const Placement& mesh_placement,
                           double reach);
void mesh_contacts(const ConvexCollisionShape& shape, const Placement& placement,
                   const CollisionMesh& mesh, const Placement& mesh_placement, double activation,
                   std::vector<WorldContact>& out);

// Two meshes: the triangle pairs (A's index, B's index) whose bounding spheres (about the
// centroids, radius the triangle's extent) come within `reach` of each other, each with that
// lower bound of its distance; the smallest distance over those pairs (+infinity if none); their
// contacts with gap < activation, deduplicated.
struct TrianglePair {
  int a = 0, b = 0;
  double bound = 0.0;  // |c_a - c_b| - extent_a - extent_b <= the pair's distance
};
void nearby_triangle_pairs(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                           const Placement& pb, double reach, std::vector<TrianglePair>& out);
// Nearest bound first, ties by triangle indices (a fixed order whatever the BVH's).
void sort_nearest_first(std::vector<TrianglePair>& pairs);
Separation mesh_mesh_separation(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                                const Placement& pb, double reach);
void mesh_mesh_contacts(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                        const Placement& pb, double activation, std::vector<WorldContact>& out);

}  // namespace tumble
