#include "collision/collision_body.hpp"

#include <algorithm>
#include <limits>

namespace tumble {

CollisionBody make_collision_body(const RigidBody& body) {
  CollisionBody out;
  out.is_static = body.fixed;
  out.center_of_mass = body.center_of_mass;
  const auto* mesh = std::get_if<MeshShape>(&body.shape);
  if (mesh != nullptr && (body.fixed || mesh->collision == MeshCollision::mesh)) {
    CollisionMesh m(mesh->mesh);
    double r = 0.0;
    for (const Eigen::Vector3d& v : mesh->mesh.vertices)
      r = std::max(r, (v - body.center_of_mass).norm());
    out.bounding_radius = r;
    out.geometry = std::move(m);
    if (!body.fixed) {
      // The hull's vertices bound every point of the mesh (their distance from any axis is a
      // convex function), so they bound its motion too.
      ConvexCollisionShape hull = make_convex_collision_shape(body.shape);
      for (const Eigen::Vector3d& v : hull.polytope.vertices)
        out.core_offsets.push_back(v - body.center_of_mass);
      out.hull = std::move(hull);
    }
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
  if (const CollisionMesh* mesh = body.mesh()) return world_bounds(*mesh, placement);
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

namespace {

// `reach` (>= 0), but at most the size of the box around both boxes, past which a larger reach
// changes nothing: an unbounded query (reach = +infinity) stays finite, where infinite box
// corners carried into a mesh's frame would give NaN (0 × inf).
double bounded_reach(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b, double reach) {
  const double span = (a.max().cwiseMax(b.max()) - a.min().cwiseMin(b.min())).norm();
  return std::clamp(reach, 0.0, span);
}

}  // namespace

void nearby_triangles(const ConvexCollisionShape& shape, const Placement& placement,
                      const CollisionMesh& mesh, const Placement& mesh_placement, double reach,
                      std::vector<int>& out) {
  const Eigen::AlignedBox3d shape_box = world_bounds(shape, placement);
  const Eigen::AlignedBox3d box =
      padded(shape_box, bounded_reach(shape_box, world_bounds(mesh, mesh_placement), reach));
  mesh.overlapping_triangles(box_in_frame(box, mesh_placement), out);
}

Separation mesh_separation(const ConvexCollisionShape& shape, const Placement& placement,
                           const CollisionMesh& mesh, const Placement& mesh_placement,
                           double reach) {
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
                   const CollisionMesh& mesh, const Placement& mesh_placement, double activation,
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

void nearby_triangle_pairs(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                           const Placement& pb, double reach, std::vector<TrianglePair>& out) {
  const double pad = bounded_reach(world_bounds(a, pa), world_bounds(b, pb), reach);
  std::vector<int> near_b, near_a;
  a.overlapping_triangles(box_in_frame(padded(world_bounds(b, pb), pad), pa), near_b);
  for (int i : near_b) {
    near_a.clear();
    const Eigen::AlignedBox3d box = padded(world_bounds(a.triangle(i), pa), pad);
    b.overlapping_triangles(box_in_frame(box, pb), near_a);
    const Eigen::Vector3d ca = pa.to_world(a.centroid(i));
    for (int j : near_a) {
      const double bound =
          (ca - pb.to_world(b.centroid(j))).norm() - a.triangle(i).extent - b.triangle(j).extent;
      if (bound < pad) out.push_back({i, j, bound});
    }
  }
}

void sort_nearest_first(std::vector<TrianglePair>& pairs) {
  std::sort(pairs.begin(), pairs.end(), [](const TrianglePair& x, const TrianglePair& y) {
    return x.bound < y.bound || (x.bound == y.bound && (x.a < y.a || (x.a == y.a && x.b < y.b)));
  });
}

Separation mesh_mesh_separation(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                                const Placement& pb, double reach) {
  // Branch and bound over the triangle pairs within a search radius r, nearest bounds first,
  // until no remaining pair can be closer. A pair left out has a bound >= r, so once the best
  // distance is below r it is the answer; otherwise r grows (x4) up to `reach`. Starting from the
  // gap between the two boxes plus a tenth of a triangle keeps an unbounded query (the energy
  // report's min_gap) from listing every pair of the two meshes.
  const Eigen::AlignedBox3d box_a = world_bounds(a, pa), box_b = world_bounds(b, pb);
  const double box_gap =
      (box_a.min() - box_b.max()).cwiseMax(box_b.min() - box_a.max()).cwiseMax(0.0).norm();
  double radius = std::min(reach, box_gap + 0.1 * (a.max_extent() + b.max_extent()));
  std::vector<TrianglePair> pairs;
  for (;;) {
    pairs.clear();
    nearby_triangle_pairs(a, pa, b, pb, radius, pairs);
    sort_nearest_first(pairs);
    Separation best;
    best.distance = std::numeric_limits<double>::infinity();
    for (const TrianglePair& p : pairs) {
      if (p.bound >= best.distance) break;
      const Separation s = convex_separation(a.triangle(p.a), pa, b.triangle(p.b), pb);
      if (s.distance < best.distance) best = s;
    }
    if (best.distance < radius || radius >= reach) return best;
    radius = std::min(reach, 4.0 * radius);
  }
}

void mesh_mesh_contacts(const CollisionMesh& a, const Placement& pa, const CollisionMesh& b,
                        const Placement& pb, double activation, std::vector<WorldContact>& out) {
  std::vector<TrianglePair> pairs;
  nearby_triangle_pairs(a, pa, b, pb, activation, pairs);
  const size_t begin = out.size();
  Separation closest;
  closest.distance = std::numeric_limits<double>::infinity();
  double tol = 0.0;
  for (const TrianglePair& p : pairs) {
    const Separation s = convex_contacts(a.triangle(p.a), pa, b.triangle(p.b), pb, activation, out);
    if (s.distance < closest.distance) closest = s;
    tol = std::max(tol, kRelativeTolerance * a.triangle(p.a).extent);
  }
  if (closest.distance >= activation) return;
  bool covered = false;
  for (size_t i = begin; i < out.size(); ++i)
    covered = covered || out[i].gap <= closest.distance + tol;
  if (!covered)
    out.push_back(
        {closest.pa, closest.pb, closest.normal, closest.normal.dot(closest.pa - closest.pb)});
  remove_duplicate_contacts(out, begin, tol);
}

}  // namespace tumble
