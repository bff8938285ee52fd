#include "collision/primitive_pairs.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "collision/feature_distance.hpp"

namespace tumble {
namespace {

// A core in world coordinates: vertices and face polygons. Reused through `place` (one per side
// and thread): building it afresh allocated a vector per face at every call, and calls come at
// every Newton iterate and line-search trial for every pair of bodies near each other.
struct WorldCore {
  const ConvexPolytope* polytope = nullptr;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<Eigen::Vector3d>> faces;
  std::vector<Eigen::Vector3d> normals;
  Eigen::AlignedBox3d box;  // of the vertices

  void place(const ConvexPolytope& p, const Placement& placement) {
    polytope = &p;
    vertices.clear();
    box.setEmpty();
    for (const Eigen::Vector3d& v : p.vertices) {
      vertices.push_back(placement.to_world(v));
      box.extend(vertices.back());
    }
    // A flat polytope's back face is its front face seen from behind: the same distances.
    const size_t face_count = p.flat ? std::min<size_t>(1, p.faces.size()) : p.faces.size();
    faces.resize(face_count);
    normals.clear();
    for (size_t f = 0; f < face_count; ++f) {
      faces[f].clear();
      for (int v : p.faces[f].vertices) faces[f].push_back(vertices[static_cast<size_t>(v)]);
      normals.push_back(placement.rotation * p.faces[f].normal);
    }
  }
  // The box grown by `reach` on every side: a point or segment outside it is farther than
  // `reach` from every feature of the core (they all lie in the box).
  Eigen::AlignedBox3d reach_box(double reach) const {
    return {box.min().array() - reach, box.max().array() + reach};
  }
  bool vertex_active(size_t i) const {
    return polytope->vertex_active.empty() || polytope->vertex_active[i];
  }
  bool edge_active(size_t i) const {
    return polytope->edge_active.empty() || polytope->edge_active[i];
  }
  Eigen::Vector3d edge_start(size_t i) const {
    return vertices[static_cast<size_t>(polytope->edges[i][0])];
  }
  Eigen::Vector3d edge_end(size_t i) const {
    return vertices[static_cast<size_t>(polytope->edges[i][1])];
  }
};

AttachedVector point_on(int side, const Eigen::Vector3d& p) {
  return {side, false, p};
}
AttachedVector direction_on(int side, const Eigen::Vector3d& d) {
  return {side, true, d};
}

PrimitiveDistance point_point(int p_side, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  PrimitiveDistance d;
  d.kind = PairKind::point_point;
  // p on side a first.
  d.vectors[0] = point_on(0, p_side == 0 ? p : q);
  d.vectors[1] = point_on(1, p_side == 0 ? q : p);
  return d;
}

PrimitiveDistance point_edge(int p_side, const Eigen::Vector3d& p, const Eigen::Vector3d& e0,
                             const Eigen::Vector3d& e1) {
  PrimitiveDistance d;
  d.kind = PairKind::point_edge;
  d.vectors[0] = point_on(p_side, p);
  d.vectors[1] = point_on(1 - p_side, e0);
  d.vectors[2] = direction_on(1 - p_side, (e1 - e0).normalized());
  return d;
}

PrimitiveDistance point_face(int p_side, const Eigen::Vector3d& p, const Eigen::Vector3d& o,
                             const Eigen::Vector3d& n) {
  PrimitiveDistance d;
  d.kind = PairKind::point_face;
  d.vectors[0] = point_on(p_side, p);
  d.vectors[1] = point_on(1 - p_side, o);
  d.vectors[2] = direction_on(1 - p_side, n);
  return d;
}

// The features of a pair (PrimitivePair::features): its kind and the side of its point, then the
// indices of what it joins. Edges are keyed by their vertices (low, high), as faces list them.
std::array<int, 4> point_point_key(int vertex_a, int vertex_b) {
  return {static_cast<int>(PairKind::point_point), vertex_a, vertex_b, -1};
}
std::array<int, 4> point_edge_key(int p_side, int vertex, int e0, int e1) {
  return {static_cast<int>(PairKind::point_edge) + 4 * p_side, vertex, std::min(e0, e1),
          std::max(e0, e1)};
}
std::array<int, 4> point_face_key(int p_side, int vertex, int face) {
  return {static_cast<int>(PairKind::point_face) + 4 * p_side, vertex, face, -1};
}

// Appends the pair (pa on A, pb on B) if its gap is below the activation distance.
bool add_pair(const Eigen::Vector3d& pa, const Eigen::Vector3d& pb, const PrimitiveDistance& f,
              const std::array<int, 4>& features, double radius, double activation,
              std::vector<PrimitivePair>& out) {
  const Eigen::Vector3d s = pa - pb;
  const double distance = s.norm();
  const double gap = distance - radius;
  if (gap >= activation) return false;
  PrimitivePair pair;
  pair.pa = pa;
  pair.pb = pb;
  // At zero distance the direction is undefined; the gap (<= 0) makes the energy infinite anyway.
  pair.normal = distance > 0.0 ? Eigen::Vector3d(s / distance) : Eigen::Vector3d::UnitZ();
  pair.gap = gap;
  pair.distance = f;
  pair.features = features;
  out.push_back(pair);
  return true;
}

// Pairs from `first` on that join the same features as an earlier one are merged into it (its
// multiplicity counts them), in the order first found.
void merge_repeated_pairs(std::vector<PrimitivePair>& out, size_t first) {
  size_t kept = first;
  for (size_t i = first; i < out.size(); ++i) {
    bool merged = false;
    if (out[i].features[0] >= 0)
      for (size_t j = first; j < kept && !merged; ++j)
        if (out[j].features == out[i].features) {
          out[j].multiplicity += out[i].multiplicity;
          merged = true;
        }
    if (merged) continue;
    if (kept != i) out[kept] = std::move(out[i]);
    ++kept;
  }
  out.erase(out.begin() + static_cast<std::ptrdiff_t>(kept), out.end());
}

// The distance function of the closest pair of a point (side p_side, vertex `vertex`) and a
// segment (other side, its vertices e0 and e1), with its features.
std::pair<PrimitiveDistance, std::array<int, 4>> point_segment(int p_side, int vertex,
                                                               const Eigen::Vector3d& p,
                                                               const Eigen::Vector3d& e0, int i0,
                                                               const Eigen::Vector3d& e1, int i1,
                                                               const SegmentClosest& c) {
  auto point_point_pair = [&](const Eigen::Vector3d& q, int other) {
    return std::pair{point_point(p_side, p, q),
                     p_side == 0 ? point_point_key(vertex, other) : point_point_key(other, vertex)};
  };
  if (c.t <= 0.0) return point_point_pair(e0, i0);
  if (c.t >= 1.0) return point_point_pair(e1, i1);
  return {point_edge(p_side, p, e0, e1), point_edge_key(p_side, vertex, i0, i1)};
}

// Vertices of `from` (side `side`) against the faces of `to`.
void vertex_face_pairs(const WorldCore& from, const WorldCore& to, int side, double radius,
                       double activation, std::vector<PrimitivePair>& out) {
  const double reach = activation + radius;
  const Eigen::AlignedBox3d near = to.reach_box(reach);
  for (size_t v = 0; v < from.vertices.size(); ++v) {
    if (!from.vertex_active(v)) continue;
    const Eigen::Vector3d& p = from.vertices[v];
    if (!near.contains(p)) continue;
    for (size_t f = 0; f < to.faces.size(); ++f) {
      // The distance to the polygon is at least the distance to its plane.
      if (std::abs(to.normals[f].dot(p - to.faces[f][0])) >= reach) continue;
      const std::vector<Eigen::Vector3d>& polygon = to.faces[f];
      const PolygonClosest c = closest_point_on_polygon(p, polygon, to.normals[f]);
      const std::vector<int>& indices = to.polytope->faces[f].vertices;
      const size_t k = static_cast<size_t>(c.index);
      const int corner = indices[k];
      const int next = indices[(k + 1) % indices.size()];
      const int vertex = static_cast<int>(v);
      PrimitiveDistance d;
      std::array<int, 4> features;
      if (c.region == PairKind::point_face) {
        // Unsigned: a point behind the face's plane (near its boundary) measures from behind.
        const double sign = to.normals[f].dot(p - polygon[0]) >= 0.0 ? 1.0 : -1.0;
        d = point_face(side, p, polygon[0], sign * to.normals[f]);
        features = point_face_key(side, vertex, static_cast<int>(f));
      } else if (c.region == PairKind::point_edge) {
        d = point_edge(side, p, polygon[k], polygon[(k + 1) % polygon.size()]);
        features = point_edge_key(side, vertex, corner, next);
      } else {
        d = point_point(side, p, polygon[k]);
        features = side == 0 ? point_point_key(vertex, corner) : point_point_key(corner, vertex);
      }
      if (side == 0)
        add_pair(p, c.point, d, features, radius, activation, out);
      else
        add_pair(c.point, p, d, features, radius, activation, out);
    }
  }
}

// Vertices of `from` (side `side`) against the edges (segments) of a faceless `to` (a capsule).
void vertex_edge_pairs(const WorldCore& from, const WorldCore& to, int side, double radius,
                       double activation, std::vector<PrimitivePair>& out) {
  for (size_t v = 0; v < from.vertices.size(); ++v) {
    const Eigen::Vector3d& p = from.vertices[v];
    for (size_t e = 0; e < to.polytope->edges.size(); ++e) {
      const std::array<int, 2>& ends = to.polytope->edges[e];
      const Eigen::Vector3d e0 = to.edge_start(e), e1 = to.edge_end(e);
      const SegmentClosest c = closest_segments(p, p, e0, e1);
      const auto [d, features] =
          point_segment(side, static_cast<int>(v), p, e0, ends[0], e1, ends[1], c);
      if (side == 0)
        add_pair(p, c.q, d, features, radius, activation, out);
      else
        add_pair(c.q, p, d, features, radius, activation, out);
    }
  }
}

void edge_edge_pairs(const WorldCore& a, const WorldCore& b, double radius, double activation,
                     std::vector<PrimitivePair>& out) {
  const double reach = activation + radius;
  // The edges of each core that come within `reach` of the other's box (a cylinder has 96 edges:
  // all 96 × 96 pairs were 40 % of a pile of cylinders' step).
  thread_local std::vector<size_t> near_a, near_b;
  auto near_edges = [](const WorldCore& core, const Eigen::AlignedBox3d& other,
                       std::vector<size_t>& near) {
    near.clear();
    for (size_t i = 0; i < core.polytope->edges.size(); ++i)
      if (core.edge_active(i) &&
          other.intersects(Eigen::AlignedBox3d(core.edge_start(i)).extend(core.edge_end(i))))
        near.push_back(i);
  };
  near_edges(a, b.reach_box(reach), near_a);
  near_edges(b, a.reach_box(reach), near_b);
  for (size_t i : near_a) {
    const Eigen::Vector3d a0 = a.edge_start(i);
    const Eigen::Vector3d a1 = a.edge_end(i);
    const Eigen::Vector3d ea = a1 - a0;
    for (size_t j : near_b) {
      const Eigen::Vector3d b0 = b.edge_start(j);
      const Eigen::Vector3d b1 = b.edge_end(j);
      const Eigen::Vector3d eb = b1 - b0;
      // Bounding spheres of the two segments.
      if ((0.5 * (a0 + a1 - b0 - b1)).norm() >= 0.5 * (ea.norm() + eb.norm()) + reach) continue;
      const Eigen::Vector3d w = ea.cross(eb);
      if (w.squaredNorm() == 0.0) continue;  // parallel: the mollifier is 0
      const SegmentClosest c = closest_segments(a0, a1, b0, b1);
      const bool a_inside = c.s > 0.0 && c.s < 1.0;
      const bool b_inside = c.t > 0.0 && c.t < 1.0;
      const std::array<int, 2>& ends_a = a.polytope->edges[i];
      const std::array<int, 2>& ends_b = b.polytope->edges[j];
      const int end_a = ends_a[c.s >= 1.0 ? 1 : 0];  // the end nearest, where clamped
      const int end_b = ends_b[c.t >= 1.0 ? 1 : 0];
      PrimitiveDistance d;
      std::array<int, 4> features;
      if (a_inside && b_inside) {
        d.kind = PairKind::edge_edge;
        d.vectors = {point_on(0, a0), direction_on(0, ea), point_on(1, b0), direction_on(1, eb)};
        d.sign = (c.p - c.q).dot(w) >= 0.0 ? 1.0 : -1.0;
        features = {static_cast<int>(PairKind::edge_edge), static_cast<int>(i), static_cast<int>(j),
                    -1};
      } else if (a_inside) {
        d = point_edge(1, c.q, a0, a1);
        features = point_edge_key(1, end_b, ends_a[0], ends_a[1]);
      } else if (b_inside) {
        d = point_edge(0, c.p, b0, b1);
        features = point_edge_key(0, end_a, ends_b[0], ends_b[1]);
      } else {
        d = point_point(0, c.p, c.q);
        features = point_point_key(end_a, end_b);
      }
      const double threshold = kMollifierFraction * ea.squaredNorm() * eb.squaredNorm();
      // Mollified (m < 1): an energy of its own, never merged.
      if (w.squaredNorm() < threshold) features[0] = -1;
      if (!add_pair(c.p, c.q, d, features, radius, activation, out)) continue;
      out.back().edge_a = ea;
      out.back().edge_b = eb;
      out.back().mollifier_threshold = threshold;
    }
  }
}

}  // namespace

PolygonClosest closest_point_on_polygon(const Eigen::Vector3d& p,
                                        const std::vector<Eigen::Vector3d>& polygon,
                                        const Eigen::Vector3d& normal) {
  const size_t n = polygon.size();
  bool inside = true;
  for (size_t k = 0; k < n && inside; ++k) {
    const Eigen::Vector3d& v = polygon[k];
    inside = (polygon[(k + 1) % n] - v).cross(p - v).dot(normal) >= 0.0;
  }
  if (inside) return {p - normal * normal.dot(p - polygon[0]), PairKind::point_face, 0};
  PolygonClosest best{polygon[0], PairKind::point_point, 0};
  double best2 = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < n; ++k) {
    const SegmentClosest c = closest_segments(p, p, polygon[k], polygon[(k + 1) % n]);
    const double d2 = (p - c.q).squaredNorm();
    if (d2 >= best2) continue;
    best2 = d2;
    if (c.t <= 0.0)
      best = {polygon[k], PairKind::point_point, static_cast<int>(k)};
    else if (c.t >= 1.0)
      best = {polygon[(k + 1) % n], PairKind::point_point, static_cast<int>((k + 1) % n)};
    else
      best = {c.q, PairKind::point_edge, static_cast<int>(k)};
  }
  return best;
}

void primitive_pairs(const ConvexPolytope& a, const Placement& pa, const ConvexPolytope& b,
                     const Placement& pb, double radius, double activation,
                     std::vector<PrimitivePair>& out) {
  const size_t first = out.size();
  thread_local WorldCore A, B;
  A.place(a, pa);
  B.place(b, pb);
  const bool a_faces = !A.faces.empty();
  const bool b_faces = !B.faces.empty();
  if (b_faces) vertex_face_pairs(A, B, 0, radius, activation, out);
  if (a_faces) vertex_face_pairs(B, A, 1, radius, activation, out);
  // Cores without faces: a point or a segment (sphere, capsule).
  if (!a_faces && !b_faces) {
    if (a.edges.empty() && b.edges.empty()) {
      // Two sphere centres.
      add_pair(A.vertices[0], B.vertices[0], point_point(0, A.vertices[0], B.vertices[0]),
               point_point_key(0, 0), radius, activation, out);
    } else {
      if (!b.edges.empty()) vertex_edge_pairs(A, B, 0, radius, activation, out);
      if (!a.edges.empty()) vertex_edge_pairs(B, A, 1, radius, activation, out);
    }
  }
  if (!a.edges.empty() && !b.edges.empty()) edge_edge_pairs(A, B, radius, activation, out);
  merge_repeated_pairs(out, first);
}

void ground_primitive_pairs(const ConvexPolytope& a, const Placement& pa, double radius,
                            const GroundPlane& ground, double activation,
                            std::vector<PrimitivePair>& out) {
  for (const Eigen::Vector3d& v : a.vertices) {
    const Eigen::Vector3d p = pa.to_world(v);
    const double height = ground.normal.dot(p) - ground.height;
    if (height - radius >= activation) continue;
    PrimitivePair pair;
    pair.pa = p;
    pair.pb = p - height * ground.normal;
    pair.normal = ground.normal;
    pair.gap = height - radius;
    pair.distance = point_face(0, p, ground.height * ground.normal, ground.normal);
    out.push_back(pair);
  }
}

}  // namespace tumble
