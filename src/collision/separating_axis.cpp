#include "collision/separating_axis.hpp"

#include <Eigen/Geometry>
#include <limits>
#include <vector>

#include "collision/feature_distance.hpp"

namespace tumble {
namespace {

struct WorldPolytope {
  const ConvexPolytope& p;
  std::vector<Eigen::Vector3d> vertices;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation;

  WorldPolytope(const ConvexPolytope& polytope, const Placement& placement)
      : p(polytope), rotation(placement.rotation) {
    vertices.reserve(p.vertices.size());
    for (const Eigen::Vector3d& v : p.vertices) {
      vertices.push_back(placement.to_world(v));
      centroid += vertices.back();
    }
    centroid /= static_cast<double>(vertices.size());
  }
  Eigen::Vector3d face_normal(int f) const {
    return rotation * p.faces[static_cast<size_t>(f)].normal;
  }
  const Eigen::Vector3d& face_point(int f) const {
    return vertices[static_cast<size_t>(p.faces[static_cast<size_t>(f)].vertices[0])];
  }
  // Index of the vertex minimising direction · v.
  int lowest(const Eigen::Vector3d& direction) const {
    int best = 0;
    double best_dot = direction.dot(vertices[0]);
    for (size_t i = 1; i < vertices.size(); ++i) {
      const double d = direction.dot(vertices[i]);
      if (d < best_dot) {
        best_dot = d;
        best = static_cast<int>(i);
      }
    }
    return best;
  }
  bool solid() const {
    if (p.flat || p.faces.empty()) return false;
    for (const auto& ef : p.edge_faces)
      if (ef[1] < 0) return false;
    return true;
  }
};

// Gregorius: the arcs (a, b) and (c, d) on the Gauss map cross.
bool is_minkowski_face(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       const Eigen::Vector3d& d) {
  const Eigen::Vector3d bxa = b.cross(a);
  const Eigen::Vector3d dxc = d.cross(c);
  const double cba = c.dot(bxa);
  const double dba = d.dot(bxa);
  const double adc = a.dot(dxc);
  const double bdc = b.dot(dxc);
  return cba * dba < 0.0 && adc * bdc < 0.0 && cba * bdc > 0.0;
}

}  // namespace

Separation separating_axis(const ConvexPolytope& a, const Placement& pa, const ConvexPolytope& b,
                           const Placement& pb) {
  const WorldPolytope A(a, pa);
  const WorldPolytope B(b, pb);
  Separation best;
  best.distance = -std::numeric_limits<double>::infinity();

  // Faces of B: A's deepest vertex below the face plane.
  for (int f = 0; f < static_cast<int>(b.faces.size()); ++f) {
    const Eigen::Vector3d n = B.face_normal(f);
    const Eigen::Vector3d& v = A.vertices[static_cast<size_t>(A.lowest(n))];
    const double s = n.dot(v - B.face_point(f));
    if (s > best.distance) best = {s, n, v, v - s * n, true};
  }
  // Faces of A: B's deepest vertex below the face plane; the normal from B to A is -n.
  for (int f = 0; f < static_cast<int>(a.faces.size()); ++f) {
    const Eigen::Vector3d n = A.face_normal(f);
    const int iw = B.lowest(n);
    const Eigen::Vector3d& w = B.vertices[static_cast<size_t>(iw)];
    const double s = n.dot(w - A.face_point(f));
    if (s > best.distance) best = {s, -n, w - s * n, w, b.vertex_active[static_cast<size_t>(iw)]};
  }
  // Edge pairs.
  const bool prune = A.solid() && B.solid();
  for (size_t i = 0; i < a.edges.size(); ++i) {
    const Eigen::Vector3d& a0 = A.vertices[static_cast<size_t>(a.edges[i][0])];
    const Eigen::Vector3d& a1 = A.vertices[static_cast<size_t>(a.edges[i][1])];
    const Eigen::Vector3d da = a1 - a0;
    for (size_t j = 0; j < b.edges.size(); ++j) {
      const Eigen::Vector3d& b0 = B.vertices[static_cast<size_t>(b.edges[j][0])];
      const Eigen::Vector3d& b1 = B.vertices[static_cast<size_t>(b.edges[j][1])];
      const Eigen::Vector3d db = b1 - b0;
      const Eigen::Vector3d c = da.cross(db);
      const double cn = c.norm();
      // Parallel edges: their axes are face axes, already tried.
      if (cn <= 1e-9 * da.norm() * db.norm()) continue;
      Eigen::Vector3d m = c / cn;
      double s = 0.0;
      if (prune) {
        const Eigen::Vector3d a_n0 = A.face_normal(a.edge_faces[i][0]);
        const Eigen::Vector3d a_n1 = A.face_normal(a.edge_faces[i][1]);
        const Eigen::Vector3d b_n0 = B.face_normal(b.edge_faces[j][0]);
        const Eigen::Vector3d b_n1 = B.face_normal(b.edge_faces[j][1]);
        if (!is_minkowski_face(a_n0, a_n1, -b_n0, -b_n1)) continue;
        if (m.dot(b0 - B.centroid) < 0.0) m = -m;  // outward from B
        s = m.dot(a0 - b0);
        if (s > best.distance) {
          const SegmentClosest cl = closest_segments(a0, a1, b0, b1);
          best = {s, m, cl.p, cl.q, b.edge_active[j]};
        }
      } else {
        for (int sign = 0; sign < 2; ++sign) {
          const Eigen::Vector3d axis = sign == 0 ? m : Eigen::Vector3d(-m);
          const Eigen::Vector3d& v = A.vertices[static_cast<size_t>(A.lowest(axis))];
          const Eigen::Vector3d& w = B.vertices[static_cast<size_t>(B.lowest(-axis))];
          s = axis.dot(v - w);
          if (s > best.distance) best = {s, axis, v, v - s * axis, b.edge_active[j]};
        }
      }
    }
  }
  return best;
}

}  // namespace tumble
