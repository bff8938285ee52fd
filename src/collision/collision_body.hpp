// A body as the collision world sees it, and the narrow phase between two bodies or a body and
// the ground, whatever their geometry (convex shape or static triangle mesh).
//
// A MeshShape on a fixed body stays a triangle mesh (StaticMesh); every other shape, including a
// MeshShape on a dynamic body, is a ConvexCollisionShape. Mesh pairs always have the convex body
// as A and the mesh as B. Contact sets against a mesh are the union of those against its
// triangles (convex_contacts), deduplicated, plus the mesh's closest pair if none of them is as
// close.
#pragma once

#include <Eigen/Geometry>
#include <variant>
#include <vector>

#include "collision/collision_shape.hpp"
#include "collision/convex_pair.hpp"
#include "collision/static_mesh.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/collision/ground_plane.hpp"

namespace tumble {

struct CollisionBody {
  bool is_static = false;  // fixed bodies
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();
  double bounding_radius = 0.0;  // about the centre of mass
  // The core's vertices relative to the centre of mass, body frame (none for a static mesh): the
  // points whose motion bounds the shape's (spin_radius, collision/conservative_advancement.hpp).
  std::vector<Eigen::Vector3d> core_offsets;
  // Radius of the largest ball about the centre of mass inside the body (0 for a static mesh):
  // a motion shorter than this cannot carry another body through it.
  double inscribed_radius = 0.0;
  std::variant<ConvexCollisionShape, StaticMesh> geometry;

  const ConvexCollisionShape* convex() const {
    return std::get_if<ConvexCollisionShape>(&geometry);
  }
  const StaticMesh* mesh() const { return std::get_if<StaticMesh>(&geometry); }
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
                      const StaticMesh& mesh, const Placement& mesh_placement, double reach,
                      std::vector<int>& out);

// Smallest signed distance of the convex shape to the triangles within `reach` (+infinity if
// none), with its separation.
Separation mesh_separation(const ConvexCollisionShape& shape, const Placement& placement,
                           const StaticMesh& mesh, const Placement& mesh_placement, double reach);
void mesh_contacts(const ConvexCollisionShape& shape, const Placement& placement,
                   const StaticMesh& mesh, const Placement& mesh_placement, double activation,
                   std::vector<WorldContact>& out);

}  // namespace tumble
