#include "collision/collision_body.hpp"

#include <limits>

namespace tumble {
namespace {}  // namespace

CollisionBody make_collision_body(const RigidBody& body) {
  CollisionBody out;
  out.is_static = body.fixed;
  out.center_of_mass = body.center_of_mass;
  const auto* mesh = std::get_if<MeshShape>(&body.shape);
  if (body.fixed && mesh != nullptr) {
    StaticMesh m(mesh->mesh);
    double r = 0.0;
    for (const Eigen::Vector3d& v : mesh->mesh.vertices)
      r = std::max(r, (v - body.center_of_mass).norm());
    out.bounding_radius = r;
    out.geometry = std::move(m);
  } else {
    ConvexCollisionShape shape = make_convex_collision_shape(body.shape);
    out.bounding_radius = bounding_radius(shape, body.center_of_mass);
    for (const Eigen::Vector3d& v : shape.polytope.vertices)
      out.core_offsets.push_back(v - body.center_of_mass);
    if (shape.kind == CoreKind::cylinder) {
      // An exact cylinder core has no vertices: the corners of its box contain it.
      const double r = shape.cylinder_radius;
      const double h = shape.cylinder_half_height;
      for (double x : {-r, r})
        for (double y : {-r, r})
          for (double z : {-h, h})
            out.core_offsets.emplace_back(Eigen::Vector3d(x, y, z) - body.center_of_mass);
    }
    // The largest ball about the centre of mass inside the shape: its core's face planes (a point
    // or segment core has none) plus the rounding radius.
    double inscribed = shape.polytope.faces.empty() ? 0.0 : std::numeric_limits<double>::infinity();
    for (const PolytopeFace& face : shape.polytope.faces)
      inscribed =
          std::min(inscribed,
                   face.normal.dot(shape.polytope.vertices[static_cast<size_t>(face.vertices[0])] -
                                   body.center_of_mass));
    out.inscribed_radius = std::max(0.0, inscribed) + shape.radius;
    out.geometry = std::move(shape);
  }
  return out;
}

Eigen::AlignedBox3d world_bounds(const CollisionBody& body, const Placement& placement) {
  if (const StaticMesh* mesh = body.mesh()) return world_bounds(*mesh, placement);
  return world_bounds(*body.convex(), placement);
}

double ground_distance(const ConvexCollisionShape& shape, const Placement& placement,
                       const GroundPlane& ground) {
  const Eigen::Vector3d p = lowest_core_point(shape, placement, ground.normal);
  return ground.normal.dot(p) - ground.height - shape.radius;
}

void ground_contacts(const ConvexCollisionShape& shape, const Placement& placement,
                     const GroundPlane& ground, double activation, std::vector<WorldContact>& out) {
  // Called for every body near the ground in every contact query: the candidate buffer is kept
  // (per thread, as queries may run on several) instead of allocated each time.
  thread_local std::vector<Eigen::Vector3d> points;
  points.clear();
  plane_candidate_points(shape, placement, ground.normal, points);
  for (const Eigen::Vector3d& p : points) {
    const double height = ground.normal.dot(p) - ground.height;
    const double gap = height - shape.radius;
    if (gap < activation) out.push_back({p, p - height * ground.normal, ground.normal, gap});
  }
}

void nearby_triangles(const ConvexCollisionShape& shape, const Placement& placement,
                      const StaticMesh& mesh, const Placement& mesh_placement, double reach,
                      std::vector<int>& out) {
  const Eigen::AlignedBox3d box = padded(world_bounds(shape, placement), std::max(reach, 0.0));
  mesh.overlapping_triangles(box_in_frame(box, mesh_placement), out);
}

Separation mesh_separation(const ConvexCollisionShape& shape, const Placement& placement,
                           const StaticMesh& mesh, const Placement& mesh_placement, double reach) {
  std::vector<int> triangles;
  nearby_triangles(shape, placement, mesh, mesh_placement, reach, triangles);
  Separation best;
  best.distance = std::numeric_limits<double>::infinity();
  for (int t : triangles) {
    const Separation s = convex_separation(shape, placement, mesh.triangle(t), mesh_placement);
    if (s.distance < best.distance) best = s;
  }
  return best;
}

void mesh_contacts(const ConvexCollisionShape& shape, const Placement& placement,
                   const StaticMesh& mesh, const Placement& mesh_placement, double activation,
                   std::vector<WorldContact>& out) {
  std::vector<int> triangles;
  nearby_triangles(shape, placement, mesh, mesh_placement, activation, triangles);
  const size_t begin = out.size();
  Separation closest;
  closest.distance = std::numeric_limits<double>::infinity();
  for (int t : triangles) {
    const Separation s =
        convex_contacts(shape, placement, mesh.triangle(t), mesh_placement, activation, out);
    if (s.distance < closest.distance) closest = s;
  }
  if (closest.distance >= activation) return;
  const double tol = kRelativeTolerance * shape.extent;
  bool covered = false;
  for (size_t i = begin; i < out.size(); ++i)
    covered = covered || out[i].gap <= closest.distance + tol;
  const double radius = shape.radius;
  if (!covered)
    out.push_back({closest.pa, closest.pb, closest.normal,
                   closest.normal.dot(closest.pa - closest.pb) - radius});
  remove_duplicate_contacts(out, begin, tol);
}

}  // namespace tumble
