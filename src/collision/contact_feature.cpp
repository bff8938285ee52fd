#include "collision/contact_feature.hpp"

#include "tumble/assert.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace tumble {
namespace {

Feature polytope_feature(const ConvexPolytope& p, const Placement& placement,
                         const Eigen::Vector3d& local) {
  Feature out;
  if (p.faces.empty()) {
    for (const Eigen::Vector3d& v : p.vertices) out.vertices.push_back({placement.to_world(v)});
    return out;
  }
  TUMBLE_ASSERT(local.allFinite(), "a finite support direction");
  const int top = support_vertex(p, local);
  int best = -1;
  double best_dot = -2.0;
  for (int f : p.vertex_faces[static_cast<size_t>(top)]) {
    const double d = p.faces[static_cast<size_t>(f)].normal.dot(local);
    if (d > best_dot) {
      best_dot = d;
      best = f;
    }
  }
  const PolytopeFace& face = p.faces[static_cast<size_t>(best)];
  out.vertices.reserve(face.vertices.size());
  for (size_t k = 0; k < face.vertices.size(); ++k) {
    const size_t v = static_cast<size_t>(face.vertices[k]);
    out.vertices.push_back({placement.to_world(p.vertices[v]), p.vertex_active[v],
                            p.edge_active[static_cast<size_t>(face.edges[k])]});
  }
  out.normal = placement.rotation * face.normal;
  return out;
}

Feature cylinder_feature(const ConvexCollisionShape& c, const Placement& placement,
                         const Eigen::Vector3d& local) {
  Feature out;
  const double r = c.cylinder_radius;
  const double h = c.cylinder_half_height;
  const double radial = local.head<2>().norm();
  if (std::abs(local.z()) < std::numbers::sqrt2 / 2.0) {
    const Eigen::Vector2d u = local.head<2>() / radial;
    out.vertices.push_back({placement.to_world(Eigen::Vector3d(r * u.x(), r * u.y(), -h))});
    out.vertices.push_back({placement.to_world(Eigen::Vector3d(r * u.x(), r * u.y(), h))});
    return out;
  }
  const double z = local.z() > 0.0 ? h : -h;
  const double step = 2.0 * std::numbers::pi / kCylinderRimPoints;
  std::vector<double> angles;
  angles.reserve(kCylinderRimPoints + 1);
  for (int k = 0; k < kCylinderRimPoints; ++k) angles.push_back(step * k);
  if (radial > 1e-12) {
    double exact = std::atan2(local.y(), local.x());
    if (exact < 0.0) exact += 2.0 * std::numbers::pi;
    const double nearest = step * std::round(exact / step);
    if (std::abs(exact - nearest) > 1e-12 && exact < 2.0 * std::numbers::pi)
      angles.insert(std::upper_bound(angles.begin(), angles.end(), exact), exact);
  }
  // Counter-clockwise about the cap's outward normal: increasing angle on the top cap (+z),
  // decreasing on the bottom cap.
  if (z < 0.0) std::reverse(angles.begin(), angles.end());
  out.vertices.reserve(angles.size());
  for (double a : angles)
    out.vertices.push_back(
        {placement.to_world(Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z))});
  out.normal = placement.rotation.col(2) * (z > 0.0 ? 1.0 : -1.0);
  return out;
}

}  // namespace

Feature support_feature(const ConvexCollisionShape& shape, const Placement& placement,
                        const Eigen::Vector3d& direction) {
  const Eigen::Vector3d local = placement.rotation.transpose() * direction;
  if (shape.kind == CoreKind::cylinder) return cylinder_feature(shape, placement, local);
  return polytope_feature(shape.polytope, placement, local);
}

}  // namespace tumble
