#include "collision/convex_pair.hpp"

#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>
#include <btBulletCollisionCommon.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "collision/contact_feature.hpp"
#include "collision/feature_distance.hpp"
#include "collision/separating_axis.hpp"

namespace tumble {
namespace {

btTransform to_bt(const Placement& p) {
  const Eigen::Matrix3d& R = p.rotation;
  const btMatrix3x3 basis(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1),
                          R(2, 2));
  return btTransform(basis, btVector3(p.translation.x(), p.translation.y(), p.translation.z()));
}

Eigen::Vector3d from_bt(const btVector3& v) {
  return {v.x(), v.y(), v.z()};
}

bool is_rounded_core(const ConvexCollisionShape& s) {
  return s.kind == CoreKind::point || s.kind == CoreKind::segment;
}

// Ends of a point (twice the same) or segment core, world.
std::pair<Eigen::Vector3d, Eigen::Vector3d> core_segment(const ConvexCollisionShape& s,
                                                         const Placement& p) {
  const auto& v = s.polytope.vertices;
  return {p.to_world(v.front()), p.to_world(v.back())};
}

// Closed form for two point/segment cores.
Separation rounded_core_separation(const ConvexCollisionShape& a, const Placement& pa,
                                   const ConvexCollisionShape& b, const Placement& pb) {
  const auto [a0, a1] = core_segment(a, pa);
  const auto [b0, b1] = core_segment(b, pb);
  const SegmentClosest c = closest_segments(a0, a1, b0, b1);
  Separation s;
  s.pa = c.p;
  s.pb = c.q;
  const Eigen::Vector3d offset = c.p - c.q;
  s.distance = offset.norm();
  if (s.distance > 0.0) {
    s.normal = offset / s.distance;
  } else {
    // Cores intersect: any normal is as good as another; prefer the common perpendicular.
    const Eigen::Vector3d perpendicular = (a1 - a0).cross(b1 - b0);
    const Eigen::Vector3d axis =
        (a1 - a0).squaredNorm() > 0.0 ? Eigen::Vector3d(a1 - a0) : Eigen::Vector3d(b1 - b0);
    s.normal = perpendicular.norm() > 0.0 ? Eigen::Vector3d(perpendicular.normalized())
               : axis.squaredNorm() > 0.0 ? axis.unitOrthogonal()
                                          : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
    if (s.normal.dot((a0 + a1) - (b0 + b1)) < 0.0) s.normal = -s.normal;
  }
  return s;
}

double pair_tolerance(const ConvexCollisionShape& a, const ConvexCollisionShape& b) {
  return kRelativeTolerance * std::max(a.extent, b.extent);
}

enum class GjkOutcome { separated, overlapping, unverified };

struct GjkResult {
  GjkOutcome outcome = GjkOutcome::unverified;
  Separation separation;  // core distance (no rounding), witnesses, normal from B to A
};

// GJK with a check of its answer. Bullet's btGjkEpaSolver2::Distance can stop early on hulls,
// reporting a distance several millimetres too large for some initial directions (seen on 2 in
// 200 random hull pairs). The separation along GJK's own normal, min_A n·p - max_B n·q, is a
// lower bound of the distance, so an answer within 1e-6 of the size of it is accepted; otherwise
// GJK is rerun from other initial directions, and the closest unverified answer is kept.
GjkResult verified_gjk(const ConvexCollisionShape& a, const Placement& pa,
                       const ConvexCollisionShape& b, const Placement& pb) {
  const double accept = 1e-6 * std::max(a.extent, b.extent);
  const btTransform ta = to_bt(pa);
  const btTransform tb = to_bt(pb);
  const Eigen::Vector3d offset = pa.translation - pb.translation;
  const std::array<Eigen::Vector3d, 4> guesses{
      offset.squaredNorm() > 0.0 ? Eigen::Vector3d(offset)
                                 : Eigen::Vector3d(Eigen::Vector3d::UnitZ()),
      Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  GjkResult best;
  best.separation.distance = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& g : guesses) {
    btGjkEpaSolver2::sResults r;
    if (!btGjkEpaSolver2::Distance(a.bullet_core.get(), ta, b.bullet_core.get(), tb,
                                   btVector3(g.x(), g.y(), g.z()), r)) {
      if (r.status == btGjkEpaSolver2::sResults::Penetrating) return {GjkOutcome::overlapping, {}};
      continue;
    }
    Separation s;
    s.pa = from_bt(r.witnesses[0]);
    s.pb = from_bt(r.witnesses[1]);
    s.distance = (s.pa - s.pb).norm();
    if (s.distance == 0.0) return {GjkOutcome::overlapping, {}};
    s.normal = (s.pa - s.pb) / s.distance;
    const double lower = s.normal.dot(lowest_core_point(a, pa, s.normal)) -
                         s.normal.dot(lowest_core_point(b, pb, -s.normal));
    if (s.distance - lower <= accept) return {GjkOutcome::separated, s};
    if (s.distance < best.separation.distance) best.separation = s;
  }
  if (!std::isfinite(best.separation.distance)) return {GjkOutcome::overlapping, {}};
  return best;
}

// Penetration of pairs with a cylinder: Bullet's EPA, to its tolerance.
Separation epa_penetration(const ConvexCollisionShape& a, const Placement& pa,
                           const ConvexCollisionShape& b, const Placement& pb) {
  Separation s;
  btGjkEpaSolver2::sResults r;
  Eigen::Vector3d guess = pa.translation - pb.translation;
  if (guess.squaredNorm() == 0.0) guess = Eigen::Vector3d::UnitZ();
  if (btGjkEpaSolver2::Penetration(a.bullet_core.get(), to_bt(pa), b.bullet_core.get(), to_bt(pb),
                                   btVector3(guess.x(), guess.y(), guess.z()), r)) {
    // Bullet returns this normal in A's frame (the witnesses are in the world), from B to A;
    // pb = pa + normal * depth.
    s.pa = from_bt(r.witnesses[0]);
    s.pb = from_bt(r.witnesses[1]);
    s.normal = (pa.rotation * from_bt(r.normal)).normalized();
    s.distance = s.normal.dot(s.pa - s.pb);
  } else {
    // EPA failed (degenerate touching): contact at zero distance.
    s.pa = s.pb = 0.5 * (pa.translation + pb.translation);
    s.normal = guess.normalized();
    s.distance = 0.0;
  }
  return s;
}

}  // namespace

namespace {

bool is_triangle(const ConvexCollisionShape& shape) {
  return shape.kind == CoreKind::polytope && shape.polytope.flat &&
         shape.polytope.vertices.size() == 3;
}

// Whether the segment [p, q] crosses the triangle t (world vertices) at a point strictly inside
// both: the ends on opposite sides of its plane, and the crossing point on the inner side of
// each edge.
bool segment_crosses_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                              const std::array<Eigen::Vector3d, 3>& t) {
  const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]);
  const double dp = n.dot(p - t[0]), dq = n.dot(q - t[0]);
  if (dp * dq >= 0.0) return false;
  const Eigen::Vector3d x = p + (dp / (dp - dq)) * (q - p);
  for (int k = 0; k < 3; ++k)
    if (n.dot((t[static_cast<size_t>((k + 1) % 3)] - t[static_cast<size_t>(k)])
                  .cross(x - t[static_cast<size_t>(k)])) <= 0.0)
      return false;
  return true;
}

// The closest point of triangle t (world vertices) to p (Ericson, Real-Time Collision Detection,
// Sec. 5.1.5), and where it lies: inside (region -1), on edge k (t[k], t[k+1]) (region k), or at
// vertex k (region 3 + k).
struct TriangleClosest {
  Eigen::Vector3d point;
  int region = -1;
};
TriangleClosest closest_on_triangle(const Eigen::Vector3d& p,
                                    const std::array<Eigen::Vector3d, 3>& t) {
  const Eigen::Vector3d &a = t[0], &b = t[1], &c = t[2];
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, 3};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, 4};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return {a + (d1 / (d1 - d3)) * ab, 0};
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, 5};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return {a + (d2 / (d2 - d6)) * ac, 2};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return {b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), 1};
  const double denom = 1.0 / (va + vb + vc);
  return {a + ab * (vb * denom) + ac * (vc * denom), -1};
}

// Two mesh triangles, the pair that moving meshes meet most (collision_mesh.hpp): apart unless an
// edge of one crosses the other (two triangles that intersect always have such an edge), and
// then their exact distance is the nearest of their 6 vertex-triangle and 9 edge-edge pairs, in
// closed form, without GJK or allocation (ties keep the first, in that order). Measured on a chain
// of three 768-triangle rings (100 steps at h = 0.01, the same 2,288 Newton iterations): 15.2 s
// with GJK and the features, 12.1 s with closest_polytopes here, 7.1 s with this. nullopt when
// they cross or touch: the general path decides.
std::optional<Separation> separated_triangles(const ConvexCollisionShape& a, const Placement& pa,
                                              const ConvexCollisionShape& b, const Placement& pb,
                                              double tol) {
  std::array<Eigen::Vector3d, 3> ta, tb;
  for (size_t k = 0; k < 3; ++k) {
    ta[k] = pa.to_world(a.polytope.vertices[k]);
    tb[k] = pb.to_world(b.polytope.vertices[k]);
  }
  for (size_t k = 0; k < 3; ++k)
    if (segment_crosses_triangle(ta[k], ta[(k + 1) % 3], tb) ||
        segment_crosses_triangle(tb[k], tb[(k + 1) % 3], ta))
      return std::nullopt;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_a = Eigen::Vector3d::Zero(), best_b = Eigen::Vector3d::Zero();
  bool b_active = true;
  const ConvexPolytope& B = b.polytope;
  auto b_vertex_active = [&](size_t k) { return B.vertex_active.empty() || B.vertex_active[k]; };
  auto b_edge_active = [&](size_t k) { return B.edge_active.empty() || B.edge_active[k]; };
  // triangle_polytope's edge k joins its vertices k and k + 1.
  auto b_region_active = [&](int region) {
    if (region < 0) return true;
    return region < 3 ? b_edge_active(static_cast<size_t>(region))
                      : b_vertex_active(static_cast<size_t>(region - 3));
  };
  auto consider = [&](const Eigen::Vector3d& on_a, const Eigen::Vector3d& on_b, bool active) {
    const double d = (on_a - on_b).norm();
    if (d < best) {
      best = d;
      best_a = on_a;
      best_b = on_b;
      b_active = active;
    }
  };
  for (size_t k = 0; k < 3; ++k) {
    const TriangleClosest c = closest_on_triangle(ta[k], tb);
    consider(ta[k], c.point, b_region_active(c.region));
  }
  for (size_t k = 0; k < 3; ++k) {
    const TriangleClosest c = closest_on_triangle(tb[k], ta);
    consider(c.point, tb[k], b_vertex_active(k));
  }
  for (size_t i = 0; i < 3; ++i)
    for (size_t j = 0; j < 3; ++j) {
      const SegmentClosest c = closest_segments(ta[i], ta[(i + 1) % 3], tb[j], tb[(j + 1) % 3]);
      const bool active = c.t <= 0.0   ? b_vertex_active(j)
                          : c.t >= 1.0 ? b_vertex_active((j + 1) % 3)
                                       : b_edge_active(j);
      consider(c.p, c.q, active);
    }
  if (!(best > tol)) return std::nullopt;
  return Separation{best, (best_a - best_b) / best, best_a, best_b, b_active};
}

}  // namespace

Separation convex_separation(const ConvexCollisionShape& a, const Placement& pa,
                             const ConvexCollisionShape& b, const Placement& pb) {
  const double radius = a.radius + b.radius;
  if (is_triangle(a) && is_triangle(b))
    if (const std::optional<Separation> s = separated_triangles(a, pa, b, pb, pair_tolerance(a, b)))
      return *s;
  Separation s;
  if (is_rounded_core(a) && is_rounded_core(b)) {
    s = rounded_core_separation(a, pa, b, pb);
    s.distance -= radius;
    return s;
  }
  const bool has_cylinder = a.kind == CoreKind::cylinder || b.kind == CoreKind::cylinder;
  const double tol = pair_tolerance(a, b);
  const GjkResult gjk = verified_gjk(a, pa, b, pb);
  if (gjk.outcome == GjkOutcome::separated ||
      (gjk.outcome == GjkOutcome::unverified && has_cylinder)) {
    s = gjk.separation;
  } else if (!has_cylinder) {
    // Overlap, or a GJK answer that failed its check: the separating-axis test decides, and if
    // the polytopes are apart after all, every feature pair is tried.
    s = separating_axis(a.polytope, pa, b.polytope, pb);
    if (s.distance > 0.0) {
      const FeatureClosest c = closest_polytopes(a.polytope, pa, b.polytope, pb, tol);
      // Touching (the closest pair at distance 0, two boxes side by side): no direction from the
      // pair, the separating axis's normal stands (dividing by 0 gave a NaN normal, and an
      // index of -1 in the features; found by tools/fuzz).
      if (c.distance > 0.0)
        s = {c.distance, (c.pa - c.pb) / c.distance, c.pa, c.pb, c.b_active};
      else
        s.distance = c.distance;
    }
    s.distance -= radius;
    return s;
  } else {
    s = epa_penetration(a, pa, b, pb);
    s.distance -= radius;
    return s;
  }
  // Exact distance from the features facing each other along GJK's direction. GJK's witnesses
  // and the features' closest points are both points of the shapes, so both distances are upper
  // bounds of the true one. For polytopes the features hold the closest pair and give it
  // exactly; for a cylinder they do when the closest point is on its side or inside a cap's
  // polygon, otherwise (near the rim) they are farther and GJK's pair stands. The features win
  // ties up to rounding (1e-12 of the size), so that their activity flags (static meshes)
  // decide whether the pair is reported.
  const Feature fa = support_feature(a, pa, -s.normal);
  const Feature fb = support_feature(b, pb, s.normal);
  const FeatureClosest c = closest_features(fa, fb, tol);
  if (c.distance <= s.distance + 1e-3 * tol) {
    s.pa = c.pa;
    s.pb = c.pb;
    s.b_active = c.b_active;
    s.distance = c.distance;
    if (c.distance > 0.0) s.normal = (c.pa - c.pb) / c.distance;
  }
  s.distance -= radius;
  return s;
}

Separation convex_contacts(const ConvexCollisionShape& a, const Placement& pa,
                           const ConvexCollisionShape& b, const Placement& pb, double activation,
                           std::vector<WorldContact>& out) {
  const Separation s = convex_separation(a, pa, b, pb);
  if (s.distance >= activation) return s;
  const double radius = a.radius + b.radius;
  const double tol = pair_tolerance(a, b);
  const size_t begin = out.size();
  if (a.kind != CoreKind::point && b.kind != CoreKind::point) {
    const Feature fa = support_feature(a, pa, -s.normal);
    const Feature fb = support_feature(b, pb, s.normal);
    feature_contacts(fa, fb, s.normal, radius, activation, tol, out);
  }
  bool covered = false;
  for (size_t i = begin; i < out.size(); ++i) covered = covered || out[i].gap <= s.distance + tol;
  if (!covered && s.b_active)
    out.push_back({s.pa, s.pb, s.normal, s.normal.dot(s.pa - s.pb) - radius});
  remove_duplicate_contacts(out, begin, tol);
  return s;
}

}  // namespace tumble
