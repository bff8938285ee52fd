#include "collision/feature_distance.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace tumble {
namespace {

struct PointOnFeature {
  Eigen::Vector3d q;
  double distance2;
  bool active;
};

// Activity of the point at parameter t on edge i of f.
bool edge_point_active(const Feature& f, int i, double t) {
  if (t <= 0.0) return f.vertices[static_cast<size_t>(i)].active;
  if (t >= 1.0) return f.vertices[(static_cast<size_t>(i) + 1) % f.vertices.size()].active;
  return f.vertices[static_cast<size_t>(i)].edge_active;
}

PointOnFeature point_to_feature(const Eigen::Vector3d& p, const Feature& f, double tol) {
  if (f.is_point()) return {f.point(0), (p - f.point(0)).squaredNorm(), f.vertices[0].active};
  if (f.is_polygon() && projects_into_polygon(f, p, tol)) {
    const Eigen::Vector3d q = p - f.normal * f.normal.dot(p - f.point(0));
    return {q, (p - q).squaredNorm(), true};
  }
  PointOnFeature best{Eigen::Vector3d::Zero(), std::numeric_limits<double>::infinity(), true};
  for (int i = 0; i < f.edge_count(); ++i) {
    const SegmentClosest c = closest_segments(p, p, f.point(i), f.edge_end(i));
    const double d2 = (c.p - c.q).squaredNorm();
    if (d2 < best.distance2) best = {c.q, d2, edge_point_active(f, i, c.t)};
  }
  return best;
}

}  // namespace

SegmentClosest closest_segments(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                const Eigen::Vector3d& b0, const Eigen::Vector3d& b1) {
  const Eigen::Vector3d d1 = a1 - a0;
  const Eigen::Vector3d d2 = b1 - b0;
  const Eigen::Vector3d r = a0 - b0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (a == 0.0 && e == 0.0) {
    s = t = 0.0;
  } else if (a == 0.0) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e == 0.0) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      // Parallel segments (denom 0): any s works; Ericson takes 0.
      s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return {s, t, a0 + s * d1, b0 + t * d2};
}

bool projects_into_polygon(const Feature& polygon, const Eigen::Vector3d& p, double tol) {
  const int n = static_cast<int>(polygon.vertices.size());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d edge = polygon.edge_end(i) - polygon.point(i);
    if (edge.cross(p - polygon.point(i)).dot(polygon.normal) < -tol * edge.norm()) return false;
  }
  return true;
}

FeatureClosest closest_features(const Feature& a, const Feature& b, double tol) {
  FeatureClosest best;
  double best2 = std::numeric_limits<double>::infinity();
  for (const FeatureVertex& v : a.vertices) {
    const PointOnFeature c = point_to_feature(v.position, b, tol);
    if (c.distance2 < best2) {
      best2 = c.distance2;
      best = {v.position, c.q, 0.0, c.active};
    }
  }
  for (const FeatureVertex& w : b.vertices) {
    const PointOnFeature c = point_to_feature(w.position, a, tol);
    if (c.distance2 < best2) {
      best2 = c.distance2;
      best = {c.q, w.position, 0.0, w.active};
    }
  }
  for (int i = 0; i < a.edge_count(); ++i) {
    for (int j = 0; j < b.edge_count(); ++j) {
      const SegmentClosest c =
          closest_segments(a.point(i), a.edge_end(i), b.point(j), b.edge_end(j));
      const double d2 = (c.p - c.q).squaredNorm();
      if (d2 < best2) {
        best2 = d2;
        best = {c.p, c.q, 0.0, edge_point_active(b, j, c.t)};
      }
    }
  }
  best.distance = std::sqrt(best2);
  return best;
}

FeatureClosest closest_polytopes(const ConvexPolytope& a, const Placement& pa,
                                 const ConvexPolytope& b, const Placement& pb, double tol) {
  auto world_faces = [](const ConvexPolytope& p, const Placement& placement) {
    std::vector<Feature> faces;
    for (const PolytopeFace& f : p.faces) {
      Feature face;
      for (int v : f.vertices)
        face.vertices.push_back({placement.to_world(p.vertices[static_cast<size_t>(v)])});
      face.normal = placement.rotation * f.normal;
      faces.push_back(std::move(face));
    }
    return faces;
  };
  auto world_vertices = [](const ConvexPolytope& p, const Placement& placement) {
    std::vector<Eigen::Vector3d> out;
    for (const Eigen::Vector3d& v : p.vertices) out.push_back(placement.to_world(v));
    return out;
  };
  const std::vector<Feature> fa = world_faces(a, pa);
  const std::vector<Feature> fb = world_faces(b, pb);
  const std::vector<Eigen::Vector3d> va = world_vertices(a, pa);
  const std::vector<Eigen::Vector3d> vb = world_vertices(b, pb);

  FeatureClosest best;
  double best2 = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q, bool b_active) {
    const double d2 = (p - q).squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      best = {p, q, 0.0, b_active};
    }
  };
  for (const Eigen::Vector3d& v : va)
    for (const Feature& f : fb)
      if (projects_into_polygon(f, v, tol))
        consider(v, v - f.normal * f.normal.dot(v - f.point(0)), true);
  for (size_t i = 0; i < vb.size(); ++i)
    for (const Feature& f : fa)
      if (projects_into_polygon(f, vb[i], tol))
        consider(vb[i] - f.normal * f.normal.dot(vb[i] - f.point(0)), vb[i], b.vertex_active[i]);
  // Vertex-vertex and vertex-edge pairs, also for points and segments.
  for (const Eigen::Vector3d& v : va)
    for (size_t j = 0; j < vb.size(); ++j) consider(v, vb[j], b.vertex_active[j]);
  for (const Eigen::Vector3d& v : va)
    for (size_t j = 0; j < b.edges.size(); ++j) {
      const SegmentClosest c = closest_segments(v, v, vb[static_cast<size_t>(b.edges[j][0])],
                                                vb[static_cast<size_t>(b.edges[j][1])]);
      consider(c.p, c.q, b.edge_active[j]);
    }
  for (size_t i = 0; i < a.edges.size(); ++i) {
    const Eigen::Vector3d& a0 = va[static_cast<size_t>(a.edges[i][0])];
    const Eigen::Vector3d& a1 = va[static_cast<size_t>(a.edges[i][1])];
    for (size_t j = 0; j < vb.size(); ++j) {
      const SegmentClosest c = closest_segments(a0, a1, vb[j], vb[j]);
      consider(c.p, c.q, b.vertex_active[j]);
    }
    for (size_t j = 0; j < b.edges.size(); ++j) {
      const SegmentClosest c = closest_segments(a0, a1, vb[static_cast<size_t>(b.edges[j][0])],
                                                vb[static_cast<size_t>(b.edges[j][1])]);
      consider(c.p, c.q, b.edge_active[j]);
    }
  }
  best.distance = std::sqrt(best2);
  return best;
}

}  // namespace tumble
