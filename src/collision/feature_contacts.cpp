#include "collision/feature_contacts.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "collision/feature_distance.hpp"

namespace tumble {
namespace {

double cross2(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

// Vertices of `vertices_of` over the face `face`, whose outward normal is `sign` times the
// contact normal (sign = +1: face of B, vertices of A; sign = -1: face of A, vertices of B).
void vertex_face_contacts(const Feature& vertices_of, const Feature& face, double sign,
                          double radius, double activation, double tol,
                          std::vector<WorldContact>& out) {
  for (const FeatureVertex& v : vertices_of.vertices) {
    if (!v.active || !projects_into_polygon(face, v.position, tol)) continue;
    const double height = face.normal.dot(v.position - face.point(0));
    const double gap = height - radius;
    if (gap >= activation) continue;
    const Eigen::Vector3d foot = v.position - height * face.normal;
    if (sign > 0.0)
      out.push_back({v.position, foot, face.normal, gap});
    else
      out.push_back({foot, v.position, -face.normal, gap});
  }
}

void edge_edge_contacts(const Feature& a, const Feature& b, const Eigen::Vector3d& n, double radius,
                        double activation, double tol, std::vector<WorldContact>& out) {
  const Eigen::Vector3d u = n.unitOrthogonal();
  const Eigen::Vector3d w = n.cross(u);
  auto flat = [&](const Eigen::Vector3d& p) { return Eigen::Vector2d(u.dot(p), w.dot(p)); };
  for (int i = 0; i < a.edge_count(); ++i) {
    if (!a.vertices[static_cast<size_t>(i)].edge_active) continue;
    const Eigen::Vector3d& a0 = a.point(i);
    const Eigen::Vector3d da = a.edge_end(i) - a0;
    const Eigen::Vector2d a0f = flat(a0);
    const Eigen::Vector2d daf = flat(a.edge_end(i)) - a0f;
    for (int j = 0; j < b.edge_count(); ++j) {
      if (!b.vertices[static_cast<size_t>(j)].edge_active) continue;
      const Eigen::Vector3d& b0 = b.point(j);
      const Eigen::Vector3d db = b.edge_end(j) - b0;
      const Eigen::Vector2d b0f = flat(b0);
      const Eigen::Vector2d dbf = flat(b.edge_end(j)) - b0f;
      // Crossing seen along n (a corner of the overlap polygon), strictly inside both edges:
      // crossings at an edge end are that end's vertex contact.
      const double denom = cross2(daf, dbf);
      const double la = daf.norm();
      const double lb = dbf.norm();
      if (std::abs(denom) <= kParallelEdgeSine * la * lb) continue;
      const double s = cross2(b0f - a0f, dbf) / denom;
      const double t = cross2(b0f - a0f, daf) / denom;
      const double sa = tol / la;
      const double sb = tol / lb;
      if (s <= sa || s >= 1.0 - sa || t <= sb || t >= 1.0 - sb) continue;
      // The exact edge-edge pair: closest points of the two lines, which must lie on the edges.
      const Eigen::Vector3d c = da.cross(db);
      const double cn = c.norm();
      if (cn <= kParallelEdgeSine * da.norm() * db.norm()) continue;
      const Eigen::Vector3d normal =
          c.dot(n) >= 0.0 ? Eigen::Vector3d(c / cn) : Eigen::Vector3d(-c / cn);
      const Eigen::Vector3d r = a0 - b0;
      const double A = da.squaredNorm();
      const double B = da.dot(db);
      const double C = db.squaredNorm();
      const double D = da.dot(r);
      const double E = db.dot(r);
      const double den = A * C - B * B;
      const double sl = (B * E - C * D) / den;
      const double tl = (A * E - B * D) / den;
      if (sl < -sa || sl > 1.0 + sa || tl < -sb || tl > 1.0 + sb) continue;
      const Eigen::Vector3d pa = a0 + sl * da;
      const Eigen::Vector3d pb = b0 + tl * db;
      const double gap = normal.dot(pa - pb) - radius;
      if (gap < activation) out.push_back({pa, pb, normal, gap});
    }
  }
}

// Two segments (capsule cores side by side): each end over the other segment.
void segment_end_contacts(const Feature& a, const Feature& b, double radius, double activation,
                          double tol, std::vector<WorldContact>& out) {
  auto add = [&](const Eigen::Vector3d& p, const Feature& other, bool p_on_a) {
    const Eigen::Vector3d& q0 = other.point(0);
    const Eigen::Vector3d& q1 = other.point(1);
    const SegmentClosest c = closest_segments(p, p, q0, q1);
    const double slack = tol / (q1 - q0).norm();
    if (c.t <= slack || c.t >= 1.0 - slack) return;
    const Eigen::Vector3d offset = p_on_a ? Eigen::Vector3d(p - c.q) : Eigen::Vector3d(c.q - p);
    const double distance = offset.norm();
    if (distance == 0.0 || distance - radius >= activation) return;
    if (p_on_a)
      out.push_back({p, c.q, offset / distance, distance - radius});
    else
      out.push_back({c.q, p, offset / distance, distance - radius});
  };
  for (const FeatureVertex& v : a.vertices)
    if (v.active) add(v.position, b, true);
  for (const FeatureVertex& v : b.vertices)
    if (v.active) add(v.position, a, false);
}

}  // namespace

void feature_contacts(const Feature& a, const Feature& b, const Eigen::Vector3d& n, double radius,
                      double activation, double tol, std::vector<WorldContact>& out) {
  if (b.is_polygon() && b.normal.dot(n) > 0.0)
    vertex_face_contacts(a, b, 1.0, radius, activation, tol, out);
  if (a.is_polygon() && a.normal.dot(n) < 0.0)
    vertex_face_contacts(b, a, -1.0, radius, activation, tol, out);
  edge_edge_contacts(a, b, n, radius, activation, tol, out);
  if (a.is_segment() && b.is_segment()) segment_end_contacts(a, b, radius, activation, tol, out);
}

void remove_duplicate_contacts(std::vector<WorldContact>& out, size_t begin, double tol) {
  constexpr double kSameNormal = 1.0 - 5e-13;  // 1 - cos(1e-6)
  size_t kept = begin;
  for (size_t j = begin; j < out.size(); ++j) {
    bool duplicate = false;
    for (size_t i = begin; i < kept; ++i) {
      if ((out[i].pa - out[j].pa).norm() <= tol && (out[i].pb - out[j].pb).norm() <= tol &&
          out[i].normal.dot(out[j].normal) >= kSameNormal) {
        if (out[j].gap < out[i].gap) out[i] = out[j];
        duplicate = true;
        break;
      }
    }
    if (!duplicate) out[kept++] = out[j];
  }
  out.resize(kept);
}

}  // namespace tumble
