#include "collision/collision_shape.hpp"

#include <BulletCollision/CollisionShapes/btTriangleShape.h>
#include <btBulletCollisionCommon.h>

#include <cmath>
#include <numbers>
#include <type_traits>
#include <vector>

namespace tumble {
namespace {

btVector3 to_bt(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

std::unique_ptr<btConvexShape, BulletShapeDeleter> hull_core(
    const std::vector<Eigen::Vector3d>& points) {
  auto* hull = new btConvexHullShape();
  for (const Eigen::Vector3d& p : points) hull->addPoint(to_bt(p), false);
  hull->recalcLocalAabb();
  hull->setMargin(0.0);
  return std::unique_ptr<btConvexShape, BulletShapeDeleter>(hull);
}

ConvexCollisionShape polytope_shape(ConvexPolytope polytope, CoreKind kind, double radius) {
  ConvexCollisionShape out;
  out.kind = kind;
  out.radius = radius;
  double extent = 0.0;
  for (const Eigen::Vector3d& v : polytope.vertices) extent = std::max(extent, v.norm());
  out.extent = extent + radius;
  if (kind == CoreKind::point) {
    // A btSphereShape's margin is its radius (note, "Margins"): radius 0 is the bare point.
    out.bullet_core.reset(new btSphereShape(0.0));
  } else {
    out.bullet_core = hull_core(polytope.vertices);
  }
  out.polytope = std::move(polytope);
  return out;
}

Eigen::Vector3d rim_point(const ConvexCollisionShape& c, double angle, double z) {
  return {c.cylinder_radius * std::cos(angle), c.cylinder_radius * std::sin(angle), z};
}

}  // namespace

ConvexPolytope cylinder_prism(double radius, double height) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < kCylinderSides; ++k) {
    const double angle = 2.0 * std::numbers::pi * k / kCylinderSides;
    for (double z : {-0.5 * height, 0.5 * height})
      points.emplace_back(radius * std::cos(angle), radius * std::sin(angle), z);
  }
  return polytope_from_convex_mesh(convex_hull(points));
}

void BulletShapeDeleter::operator()(btConvexShape* shape) const {
  delete shape;
}

Placement placement_of(const BodyPose& pose, const Eigen::Vector3d& center_of_mass) {
  Placement p;
  p.rotation = pose.rotation();
  p.translation = pose.x - p.rotation * center_of_mass;
  return p;
}

ConvexCollisionShape make_convex_collision_shape(const Shape& shape) {
  return std::visit(
      [](const auto& s) -> ConvexCollisionShape {
        using T = std::decay_t<decltype(s)>;
        if constexpr (std::is_same_v<T, SphereShape>) {
          return polytope_shape(point_polytope(Eigen::Vector3d::Zero()), CoreKind::point, s.radius);
        } else if constexpr (std::is_same_v<T, CapsuleShape>) {
          const Eigen::Vector3d half(0.0, 0.0, 0.5 * s.length);
          return polytope_shape(segment_polytope(-half, half), CoreKind::segment, s.radius);
        } else if constexpr (std::is_same_v<T, BoxShape>) {
          ConvexCollisionShape out = polytope_shape(box_polytope(s.size), CoreKind::polytope, 0.0);
          // btBoxShape has a cheaper support function than a generic hull; with margin 0 its
          // half extents are the box's (btBoxShape keeps its margin inside the extents).
          auto* box = new btBoxShape(to_bt(0.5 * s.size));
          box->setMargin(0.0);
          out.bullet_core.reset(box);
          return out;
        } else if constexpr (std::is_same_v<T, CylinderShape>) {
          // The inscribed prism (docs/contact.md, "Cylinders"): the barrier, the distances and
          // the time of impact must all see one geometry, and the barrier needs faces and edges.
          return polytope_shape(cylinder_prism(s.radius, s.height), CoreKind::polytope, 0.0);
        } else if constexpr (std::is_same_v<T, ConvexHullShape>) {
          return polytope_shape(polytope_from_convex_mesh(convex_hull(s.hull.vertices)),
                                CoreKind::polytope, 0.0);
        } else {
          return polytope_shape(polytope_from_convex_mesh(convex_hull(s.mesh.vertices)),
                                CoreKind::polytope, 0.0);
        }
      },
      shape);
}

ConvexCollisionShape make_triangle_collision_shape(const Eigen::Vector3d& v0,
                                                   const Eigen::Vector3d& v1,
                                                   const Eigen::Vector3d& v2) {
  ConvexCollisionShape out = polytope_shape(triangle_polytope(v0, v1, v2), CoreKind::polytope, 0.0);
  auto* triangle = new btTriangleShape(to_bt(v0), to_bt(v1), to_bt(v2));
  triangle->setMargin(0.0);
  out.bullet_core.reset(triangle);
  return out;
}

double bounding_radius(const ConvexCollisionShape& shape, const Eigen::Vector3d& center_of_mass) {
  if (shape.kind == CoreKind::cylinder) {
    const double radial = center_of_mass.head<2>().norm() + shape.cylinder_radius;
    const double axial = std::abs(center_of_mass.z()) + shape.cylinder_half_height;
    return std::hypot(radial, axial);
  }
  double r = 0.0;
  for (const Eigen::Vector3d& v : shape.polytope.vertices)
    r = std::max(r, (v - center_of_mass).norm());
  return r + shape.radius;
}

Eigen::AlignedBox3d world_bounds(const ConvexCollisionShape& shape, const Placement& placement) {
  Eigen::AlignedBox3d box;
  if (shape.kind == CoreKind::cylinder) {
    const Eigen::Vector3d axis = placement.rotation.col(2);
    Eigen::Vector3d half;
    for (int i = 0; i < 3; ++i)
      half[i] = shape.cylinder_half_height * std::abs(axis[i]) +
                shape.cylinder_radius * std::sqrt(std::max(0.0, 1.0 - axis[i] * axis[i]));
    box.extend(placement.translation - half);
    box.extend(placement.translation + half);
    return box;
  }
  for (const Eigen::Vector3d& v : shape.polytope.vertices) box.extend(placement.to_world(v));
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(shape.radius);
  box.min() -= r;
  box.max() += r;
  return box;
}

Eigen::Vector3d lowest_core_point(const ConvexCollisionShape& shape, const Placement& placement,
                                  const Eigen::Vector3d& direction) {
  const Eigen::Vector3d local = -(placement.rotation.transpose() * direction);
  if (shape.kind != CoreKind::cylinder)
    return placement.to_world(
        shape.polytope.vertices[static_cast<size_t>(support_vertex(shape.polytope, local))]);
  const double z = local.z() >= 0.0 ? shape.cylinder_half_height : -shape.cylinder_half_height;
  const double radial = local.head<2>().norm();
  // A cap facing the direction exactly: every rim point is lowest; take the one at angle 0.
  const double angle = radial > 0.0 ? std::atan2(local.y(), local.x()) : 0.0;
  return placement.to_world(rim_point(shape, angle, z));
}

void plane_candidate_points(const ConvexCollisionShape& shape, const Placement& placement,
                            const Eigen::Vector3d& normal, std::vector<Eigen::Vector3d>& out) {
  if (shape.kind != CoreKind::cylinder) {
    for (const Eigen::Vector3d& v : shape.polytope.vertices) out.push_back(placement.to_world(v));
    return;
  }
  const Eigen::Vector3d local = -(placement.rotation.transpose() * normal);
  const double radial = local.head<2>().norm();
  const double exact_angle = std::atan2(local.y(), local.x());
  const double step = 2.0 * std::numbers::pi / kCylinderRimPoints;
  for (double z : {-shape.cylinder_half_height, shape.cylinder_half_height}) {
    for (int k = 0; k < kCylinderRimPoints; ++k)
      out.push_back(placement.to_world(rim_point(shape, step * k, z)));
    // The exact lowest rim point, unless the cap is parallel to the plane (then every rim point
    // is lowest and the samples already span the cap) or it coincides with a sample.
    const double nearest = step * std::round(exact_angle / step);
    if (radial > 1e-12 && std::abs(exact_angle - nearest) > 1e-12)
      out.push_back(placement.to_world(rim_point(shape, exact_angle, z)));
  }
}

}  // namespace tumble
