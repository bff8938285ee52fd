// The convex collision geometry of a body: a core (point, segment, polytope or cylinder) in the
// shape frame, rounded by a radius, plus the Bullet shape of the core that GJK runs on.
//
//   shape                 core                               radius
//   SphereShape           point at the origin                sphere radius
//   CapsuleShape          segment (0,0,±length/2)            capsule radius
//   BoxShape              box polytope                       0
//   ConvexHullShape       hull polytope (coplanar faces merged)  0
//   MeshShape (dynamic)   polytope of the mesh's convex hull     0   (as MuJoCo does)
//   CylinderShape         inscribed 32-sided prism           0
//
// Bullet keeps spheres and capsules as a point / segment plus a margin and puts margins around
// (hulls) or inside (boxes) polytopes (note, "Margins"). All Bullet cores here have margin 0, so
// GJK measures the exact core distance and the rounding radius is subtracted by us, once.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>

#include "collision/convex_polytope.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/energy/body_kinematics.hpp"

class btConvexShape;

namespace tumble {

// Where a body's shape frame sits in the world at a pose: world = rotation * s + translation.
// The pose's x is the centre of mass, so translation = x - rotation * center_of_mass.
struct Placement {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d to_world(const Eigen::Vector3d& s) const { return rotation * s + translation; }
};

Placement placement_of(const BodyPose& pose, const Eigen::Vector3d& center_of_mass);

enum class CoreKind { point, segment, polytope, cylinder };

// Cylinder caps are approximated, for contact generation only, by this many rim points fixed in
// the body (plus the exact support point of the rim): see support_feature.
inline constexpr int kCylinderRimPoints = 32;

// A cylinder collides as the prism inscribed in it with this many sides (axis z, centred): its
// surface lies within r (1 - cos(π/32)) = 0.48% of the radius of the true cylinder's.
inline constexpr int kCylinderSides = 32;
ConvexPolytope cylinder_prism(double radius, double height);

struct BulletShapeDeleter {
  void operator()(btConvexShape* shape) const;
};

struct ConvexCollisionShape {
  CoreKind kind = CoreKind::point;
  ConvexPolytope polytope;  // the core for point, segment and polytope; empty for a cylinder
  double radius = 0.0;      // rounding radius
  double cylinder_radius = 0.0;
  double cylinder_half_height = 0.0;
  double extent = 0.0;  // largest distance of a shape point from the shape-frame origin
  std::unique_ptr<btConvexShape, BulletShapeDeleter> bullet_core;  // margin 0, shape frame
};

// Builds the collision shape of a convex Shape (a MeshShape as its convex hull). Throws
// MeshError if a hull is degenerate.
ConvexCollisionShape make_convex_collision_shape(const Shape& shape);

// A mesh triangle as a flat convex shape (triangle_polytope core).
ConvexCollisionShape make_triangle_collision_shape(const Eigen::Vector3d& v0,
                                                   const Eigen::Vector3d& v1,
                                                   const Eigen::Vector3d& v2);

// Largest distance from the centre of mass of a point of the shape (rounding included): the
// lever arm that bounds how fast a rotation moves the surface.
double bounding_radius(const ConvexCollisionShape& shape, const Eigen::Vector3d& center_of_mass);

// `box` grown by `pad` on every side.
inline Eigen::AlignedBox3d padded(Eigen::AlignedBox3d box, double pad) {
  box.min().array() -= pad;
  box.max().array() += pad;
  return box;
}

// Exact world bounding box at a placement (rounding included).
Eigen::AlignedBox3d world_bounds(const ConvexCollisionShape& shape, const Placement& placement);

// The lowest core point along -direction, i.e. the support point in -direction (exact; for a
// cylinder the analytic rim point).
Eigen::Vector3d lowest_core_point(const ConvexCollisionShape& shape, const Placement& placement,
                                  const Eigen::Vector3d& direction);

// Core points that may touch a plane with outward normal `normal`: every polytope vertex, the
// point, the segment ends, and for a cylinder the rim points of both caps plus each cap's exact
// lowest rim point. Appended to `out` (world coordinates).
void plane_candidate_points(const ConvexCollisionShape& shape, const Placement& placement,
                            const Eigen::Vector3d& normal, std::vector<Eigen::Vector3d>& out);

}  // namespace tumble
