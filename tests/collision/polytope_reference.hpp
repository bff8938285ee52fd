// Reference polytope for the tests: vertices, face planes and real (non-coplanar) edges of a
// convex triangle mesh at a pose, and the exact gap of a contact recomputed from the feature
// pair it must be (vertex-face either way, or edge-edge), identified by where its points lie.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "collision_test_helpers.hpp"

namespace tumble::collision_test {

struct RefPolytope {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> faces;  // (outward normal, point)
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> edges;  // (end, end)
};

inline RefPolytope ref_polytope(const TriangleMesh& m, const BodyPose& pose) {
  RefPolytope p;
  const Eigen::Matrix3d R = pose.rotation();
  for (const Eigen::Vector3d& v : m.vertices) p.vertices.push_back(pose.x + R * v);
  std::vector<Eigen::Vector3d> normals;
  std::map<std::pair<int, int>, std::vector<size_t>> edge_tris;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    const Eigen::Vector3d& a = p.vertices[static_cast<size_t>(tri[0])];
    const Eigen::Vector3d n = (p.vertices[static_cast<size_t>(tri[1])] - a)
                                  .cross(p.vertices[static_cast<size_t>(tri[2])] - a)
                                  .normalized();
    normals.push_back(n);
    p.faces.emplace_back(n, a);
    for (int k = 0; k < 3; ++k) {
      const int i = tri[static_cast<size_t>(k)], j = tri[static_cast<size_t>((k + 1) % 3)];
      edge_tris[{std::min(i, j), std::max(i, j)}].push_back(t);
    }
  }
  for (const auto& [e, tris] : edge_tris)
    if (tris.size() == 2 && normals[tris[0]].dot(normals[tris[1]]) < 1.0 - 1e-9)
      p.edges.emplace_back(p.vertices[static_cast<size_t>(e.first)],
                           p.vertices[static_cast<size_t>(e.second)]);
  return p;
}

// Exact gap of the feature pair that contact points pa, pb with normal n must come from; NaN if
// they are not on a vertex-face or edge-edge pair of A and B with that normal.
inline double reference_gap(const RefPolytope& A, const RefPolytope& B, const Eigen::Vector3d& pa,
                            const Eigen::Vector3d& pb, const Eigen::Vector3d& n,
                            double tol = 1e-10) {
  auto is_vertex = [&](const RefPolytope& P, const Eigen::Vector3d& q) {
    for (const Eigen::Vector3d& v : P.vertices)
      if ((v - q).norm() < tol) return true;
    return false;
  };
  auto face_with_normal =
      [&](const RefPolytope& P,
          const Eigen::Vector3d& normal) -> const std::pair<Eigen::Vector3d, Eigen::Vector3d>* {
    for (const auto& f : P.faces)
      if ((f.first - normal).norm() < 1e-9) return &f;
    return nullptr;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (is_vertex(A, pa)) {
    if (const auto* f = face_with_normal(B, n)) return f->first.dot(pa - f->second);
  }
  if (is_vertex(B, pb)) {
    if (const auto* f = face_with_normal(A, -n)) return f->first.dot(pb - f->second);
  }
  for (const auto& ea : A.edges) {
    if (point_segment_distance(pa, ea.first, ea.second) > tol) continue;
    for (const auto& eb : B.edges) {
      if (point_segment_distance(pb, eb.first, eb.second) > tol) continue;
      Eigen::Vector3d m = (ea.second - ea.first).cross(eb.second - eb.first);
      if (m.norm() < 1e-12) continue;
      m.normalize();
      if (m.dot(n) < 0) m = -m;
      if ((m - n).norm() > 1e-9) continue;
      return m.dot(ea.first - eb.first);
    }
  }
  return nan;
}

}  // namespace tumble::collision_test
