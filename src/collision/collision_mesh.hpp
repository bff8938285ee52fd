// A static triangle mesh (a MeshShape on a fixed body): a Bullet BVH over its triangles for the
// mid phase (btBvhTriangleMeshShape, static only: note, "Meshes"), and each triangle as a flat
// convex shape for the narrow phase.
//
// Contacts with a mesh come from its triangles one by one. So that a convex body on a flat
// region made of many triangles gets the contacts of one face, not one per triangle, features
// that cannot be touched from outside first are switched off (ConvexPolytope::*_active):
//   edges   between coplanar triangles (1 - cos of the dihedral angle < 1e-10) or concave ones;
//   vertices none of whose edges is active (inside flat regions, bottoms of pits).
// Vertex-over-face contacts against triangle faces are always generated; duplicates across the
// triangles sharing an edge are removed by the caller.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "collision/collision_shape.hpp"
#include "tumble/body/mesh.hpp"

namespace tumble {

class CollisionMesh {
 public:
  explicit CollisionMesh(const TriangleMesh& mesh);  // mesh in the shape frame, closed or not
  ~CollisionMesh();
  CollisionMesh(CollisionMesh&&) noexcept;
  CollisionMesh& operator=(CollisionMesh&&) noexcept;

  int triangle_count() const { return static_cast<int>(triangles_.size()); }
  const ConvexCollisionShape& triangle(int i) const { return triangles_[static_cast<size_t>(i)]; }
  const Eigen::AlignedBox3d& local_bounds() const { return bounds_; }  // shape frame

  // Indices, ascending, of the triangles whose bounding boxes overlap `box` (shape frame).
  void overlapping_triangles(const Eigen::AlignedBox3d& box, std::vector<int>& out) const;

 private:
  struct Bvh;
  std::vector<ConvexCollisionShape> triangles_;
  Eigen::AlignedBox3d bounds_;
  std::unique_ptr<Bvh> bvh_;
};

// World box of the mesh at a placement (conservative: the transformed local box).
Eigen::AlignedBox3d world_bounds(const CollisionMesh& mesh, const Placement& placement);

// The box, in the frame of `placement`, that contains the world box `world`.
Eigen::AlignedBox3d box_in_frame(const Eigen::AlignedBox3d& world, const Placement& placement);

}  // namespace tumble
