// Shared helpers of the collision tests: body and pose builders, and exact reference geometry
// written independently of the library (brute-force triangle distances, 2D polygon clipping).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tumble/body/mesh.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/collision/collision_world.hpp"

namespace tumble::collision_test {

inline RigidBody body_with(Shape shape, bool fixed = false) {
  RigidBody b;
  b.shape = std::move(shape);
  b.fixed = fixed;
  b.mass = 1.0;
  return b;
}

inline Eigen::Matrix3d rot(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}
inline Eigen::Matrix3d rot_z(double a) {
  return rot(Eigen::Vector3d::UnitZ(), a);
}

inline BodyPose pose_at(const Eigen::Vector3d& x,
                        const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  BodyPose p;
  p.x = x;
  p.R0 = R;
  return p;
}

// World position of a contact point.
inline Eigen::Vector3d world_point(const Poses& poses, int body, const Eigen::Vector3d& point) {
  if (body == kWorld) return point;
  const BodyPose& p = poses[static_cast<size_t>(body)];
  return p.x + p.rotation() * point;
}
inline Eigen::Vector3d world_a(const Poses& poses, const Contact& c) {
  return world_point(poses, c.body_a, c.point_a);
}
inline Eigen::Vector3d world_b(const Poses& poses, const Contact& c) {
  return world_point(poses, c.body_b, c.point_b);
}

// gap = normal · (p_a - p_b) - radius, evaluated from the poses (what the Newton energy sees).
inline void expect_consistent(const Poses& poses, const std::vector<Contact>& contacts,
                              double tol = 1e-12) {
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.normal.norm(), 1.0, 1e-12);
    EXPECT_NEAR(c.normal.dot(world_a(poses, c) - world_b(poses, c)) - c.radius, c.gap, tol);
  }
}

// Bisects the offset t in [0, 1] along a direction at which distance(t) reaches `target`
// (distance decreasing towards t = 0); returns the end of the bracket on the far side.
template <class Distance>
double offset_at_gap(const Distance& distance, double target) {
  double lo = 0, hi = 1;
  for (int it = 0; it < 70; ++it)
    ((distance(0.5 * (lo + hi)) < target) ? lo : hi) = 0.5 * (lo + hi);
  return hi;
}

inline double min_gap(const std::vector<Contact>& contacts) {
  double m = std::numeric_limits<double>::infinity();
  for (const Contact& c : contacts) m = std::min(m, c.gap);
  return m;
}

// Box corners in the world (box centred at its centre of mass).
inline std::vector<Eigen::Vector3d> box_corners(const Eigen::Vector3d& size, const BodyPose& pose) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d local((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                                (i & 4 ? 0.5 : -0.5) * size.z());
    out.push_back(pose.x + pose.rotation() * local);
  }
  return out;
}

// Box as a closed triangle mesh in its own frame (12 triangles, outward winding).
inline TriangleMesh box_mesh(const Eigen::Vector3d& size) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                            (i & 4 ? 0.5 : -0.5) * size.z());
  m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                 {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return m;
}

// Reference closest-point routines, written for the tests (brute force where possible).
// Distance from p to segment [a, b].
inline double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

// Distance of two segments: the interior stationary point if it exists, else the four
// end-to-segment distances.
inline double segment_segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                       const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  double best = std::min({point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1),
                          point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)});
  const Eigen::Vector3d u = p1 - p0, v = q1 - q0, w = p0 - q0;
  const double a = u.dot(u), b = u.dot(v), c = v.dot(v), d = u.dot(w), e = v.dot(w);
  const double den = a * c - b * b;
  if (den > 1e-14 * a * c) {
    const double s = (b * e - c * d) / den, t = (a * e - b * d) / den;
    if (s >= 0 && s <= 1 && t >= 0 && t <= 1)
      best = std::min(best, (p0 + s * u - q0 - t * v).norm());
  }
  return best;
}

// Distance from p to triangle (a, b, c): the plane distance if the foot is inside, else edges.
inline double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d foot = p - n * n.dot(p - a);
  const bool inside = (b - a).cross(foot - a).dot(n) >= 0 && (c - b).cross(foot - b).dot(n) >= 0 &&
                      (a - c).cross(foot - c).dot(n) >= 0;
  if (inside) return std::abs(n.dot(p - a));
  return std::min({point_segment_distance(p, a, b), point_segment_distance(p, b, c),
                   point_segment_distance(p, c, a)});
}

// Signed distance from p to the solid bounded by convex triangles (negative inside).
inline double point_convex_signed_distance(
    const Eigen::Vector3d& p, const std::vector<std::array<Eigen::Vector3d, 3>>& tris) {
  double outside = std::numeric_limits<double>::infinity();
  double inside = -std::numeric_limits<double>::infinity();
  for (const auto& t : tris) {
    outside = std::min(outside, point_triangle_distance(p, t[0], t[1], t[2]));
    inside = std::max(inside, (t[1] - t[0]).cross(t[2] - t[0]).normalized().dot(p - t[0]));
  }
  return inside < 0 ? inside : outside;
}

inline std::vector<std::array<Eigen::Vector3d, 3>> world_triangles(const TriangleMesh& m,
                                                                   const BodyPose& pose) {
  std::vector<std::array<Eigen::Vector3d, 3>> out;
  for (const auto& t : m.triangles) {
    std::array<Eigen::Vector3d, 3> w;
    for (int k = 0; k < 3; ++k)
      w[static_cast<size_t>(k)] =
          pose.x + pose.rotation() * m.vertices[static_cast<size_t>(t[static_cast<size_t>(k)])];
    out.push_back(w);
  }
  return out;
}

// Whether segment [p, q] crosses triangle (a, b, c) (signed volumes change sign).
inline bool segment_crosses_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                     const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                     const Eigen::Vector3d& c) {
  auto vol = [](const Eigen::Vector3d& w, const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                const Eigen::Vector3d& z) { return (x - w).cross(y - w).dot(z - w); };
  const double sp = vol(a, b, c, p), sq = vol(a, b, c, q);
  if (sp * sq > 0) return false;
  const double s1 = vol(p, q, a, b), s2 = vol(p, q, b, c), s3 = vol(p, q, c, a);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

// Distance between two closed triangle meshes' surfaces: 0 if an edge of one crosses a triangle
// of the other, else the minimum over triangle pairs of vertex-triangle and edge-edge distances.
// For convex solids neither inside the other this is the distance of the solids.
inline double mesh_mesh_distance(const std::vector<std::array<Eigen::Vector3d, 3>>& A,
                                 const std::vector<std::array<Eigen::Vector3d, 3>>& B) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& ta : A)
    for (const auto& tb : B) {
      for (int k = 0; k < 3; ++k) {
        const size_t k0 = static_cast<size_t>(k), k1 = static_cast<size_t>((k + 1) % 3);
        if (segment_crosses_triangle(ta[k0], ta[k1], tb[0], tb[1], tb[2]) ||
            segment_crosses_triangle(tb[k0], tb[k1], ta[0], ta[1], ta[2]))
          return 0.0;
        best = std::min(best,
                        point_triangle_distance(ta[static_cast<size_t>(k)], tb[0], tb[1], tb[2]));
        best = std::min(best,
                        point_triangle_distance(tb[static_cast<size_t>(k)], ta[0], ta[1], ta[2]));
        for (int l = 0; l < 3; ++l)
          best =
              std::min(best, segment_segment_distance(
                                 ta[static_cast<size_t>(k)], ta[static_cast<size_t>((k + 1) % 3)],
                                 tb[static_cast<size_t>(l)], tb[static_cast<size_t>((l + 1) % 3)]));
      }
    }
  return best;
}

// Sutherland-Hodgman: convex polygon `subject` clipped by convex polygon `clip` (both CCW, 2D).
inline std::vector<Eigen::Vector2d> clip_polygon(std::vector<Eigen::Vector2d> subject,
                                                 const std::vector<Eigen::Vector2d>& clip) {
  auto side = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
    const Eigen::Vector2d e = b - a, d = p - a;
    return e.x() * d.y() - e.y() * d.x();
  };
  for (size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const Eigen::Vector2d& a = clip[i];
    const Eigen::Vector2d& b = clip[(i + 1) % clip.size()];
    std::vector<Eigen::Vector2d> out;
    for (size_t j = 0; j < subject.size(); ++j) {
      const Eigen::Vector2d& p = subject[j];
      const Eigen::Vector2d& q = subject[(j + 1) % subject.size()];
      const double sp = side(a, b, p), sq = side(a, b, q);
      if (sp >= 0) out.push_back(p);
      if ((sp >= 0) != (sq >= 0)) out.push_back(p + (q - p) * (sp / (sp - sq)));
    }
    subject = out;
  }
  return subject;
}

// Every expected point has a distinct actual point within tol and vice versa.
inline ::testing::AssertionResult same_point_sets(const std::vector<Eigen::Vector2d>& actual,
                                                  const std::vector<Eigen::Vector2d>& expected,
                                                  double tol) {
  if (actual.size() != expected.size())
    return ::testing::AssertionFailure()
           << actual.size() << " points, expected " << expected.size();
  std::vector<bool> used(actual.size(), false);
  for (const Eigen::Vector2d& e : expected) {
    bool found = false;
    for (size_t i = 0; i < actual.size() && !found; ++i)
      if (!used[i] && (actual[i] - e).norm() <= tol) used[i] = found = true;
    if (!found)
      return ::testing::AssertionFailure() << "no contact at (" << e.x() << ", " << e.y() << ")";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace tumble::collision_test
