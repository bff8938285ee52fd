// A triangle mesh that collides as its triangles (a MeshShape, fixed or moving): a Bullet BVH
// over its triangles in the shape frame for the mid phase (btBvhTriangleMeshShape, queried with
// boxes carried into that frame, so the mesh may move: note, "Meshes"), and each triangle as a
// flat convex shape for the narrow phase.
//
// Contacts with a mesh come from its triangles one by one. So that a convex body on a flat
// region made of many triangles gets the contacts of one face, not one per triangle, features
// that cannot be touched from outside first are switched off (ConvexPolytope::*_active):
//   edges   between coplanar triangles (1 - cos of the dihedral angle < 1e-10) or concave ones;
//   vertices none of whose edges is active (inside flat regions, bottoms of pits);
// and each vertex and edge is active in one triangle only (the first that has it), so that it is
// one primitive, not one per incident triangle.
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
  int bvh_node_count() const;  // nodes of the BVH (Bullet's quantized tree)
  const ConvexCollisionShape& triangle(int i) const { return triangles_[static_cast<size_t>(i)]; }
  // The centroid of triangle i (shape frame); every point of it lies within triangle(i).extent.
  const Eigen::Vector3d& centroid(int i) const { return centroids_[static_cast<size_t>(i)]; }
  double max_extent() const { return max_extent_; }  // the largest triangle extent
  const Eigen::AlignedBox3d& local_bounds() const { return bounds_; }  // shape frame

  // Indices, ascending, of the triangles whose bounding boxes overlap `box` (shape frame).
  void overlapping_triangles(const Eigen::AlignedBox3d& box, std::vector<int>& out) const;

 private:
  struct Bvh;
  std::vector<ConvexCollisionShape> triangles_;
  std::vector<Eigen::Vector3d> centroids_;
  double max_extent_ = 0.0;
  Eigen::AlignedBox3d bounds_;
  std::unique_ptr<Bvh> bvh_;
};

// World box of the mesh at a placement (conservative: the transformed local box).
Eigen::AlignedBox3d world_bounds(const CollisionMesh& mesh, const Placement& placement);

// The box, in the frame of `placement`, that contains the world box `world`.
Eigen::AlignedBox3d box_in_frame(const Eigen::AlignedBox3d& world, const Placement& placement);

}  // namespace tumble
