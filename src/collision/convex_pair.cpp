#include "collision/convex_pair.hpp"

#include <BulletCollision/NarrowPhaseCollision/btGjkEpa2.h>
#include <btBulletCollisionCommon.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <limits>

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

Separation convex_separation(const ConvexCollisionShape& a, const Placement& pa,
                             const ConvexCollisionShape& b, const Placement& pb) {
  const double radius = a.radius + b.radius;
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
