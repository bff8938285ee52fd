// Sphere, capsule and cylinder pairs: gaps against distances computed here (clamping into a
// box, point-triangle distances over a hull, point-segment distances).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "collision_test_helpers.hpp"

namespace tumble {
namespace {

using namespace collision_test;

constexpr double kActivation = 1e-3;

TEST(SphereContacts, SphereSphere) {
  const CollisionWorld world({body_with(SphereShape{0.1}), body_with(SphereShape{0.05})},
                             std::nullopt);
  const Eigen::Vector3d ca(0.1, 0.2, 0.3);
  const Eigen::Vector3d dir = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double gap : {4e-4, -4e-4}) {
    const Eigen::Vector3d cb = ca + dir * (0.15 + gap);
    const Poses poses{pose_at(ca, rot_z(0.2)), pose_at(cb, rot(Eigen::Vector3d(1, 1, 1), 0.4))};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_NEAR(contacts[0].gap, (cb - ca).norm() - 0.15, 1e-15);
    EXPECT_DOUBLE_EQ(contacts[0].radius, 0.15);
    EXPECT_TRUE(contacts[0].normal.isApprox(-dir, 1e-12));  // from B to A
    EXPECT_TRUE(contacts[0].point_a.isZero(1e-15));
    EXPECT_TRUE(contacts[0].point_b.isZero(1e-15));
    expect_consistent(poses, contacts);
  }
}

// Distance from p to an oriented box, by clamping into it.
double point_box_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& size,
                          const BodyPose& box) {
  const Eigen::Vector3d local = box.rotation().transpose() * (p - box.x);
  const Eigen::Vector3d clamped = local.cwiseMax(-size / 2).cwiseMin(size / 2);
  return (local - clamped).norm();
}

TEST(SphereContacts, SphereNearBoxFaceEdgeAndCorner) {
  const Eigen::Vector3d size(0.4, 0.3, 0.2);
  const double r = 0.05;
  const CollisionWorld world({body_with(BoxShape{size}), body_with(SphereShape{r})}, std::nullopt);
  const BodyPose box = pose_at(Eigen::Vector3d(0.1, -0.1, 0.2), rot(Eigen::Vector3d(1, 2, 3), 0.7));
  // Points of a face, an edge and a corner of the box (its frame), and directions away from them.
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cases{
      {Eigen::Vector3d(0.05, -0.04, 0.1), Eigen::Vector3d(0, 0, 1)},
      {Eigen::Vector3d(0.2, 0.03, 0.1), Eigen::Vector3d(1, 0, 1).normalized()},
      {Eigen::Vector3d(0.2, 0.15, 0.1), Eigen::Vector3d(1, 1, 1).normalized()},
      {Eigen::Vector3d(0.05, -0.04, 0.1), Eigen::Vector3d(0.3, -0.2, 1).normalized()}};
  for (const auto& [anchor, local_dir] : cases) {
    const Eigen::Vector3d centre_local = anchor + local_dir * (r + 3e-4);
    const Eigen::Vector3d centre = box.x + box.rotation() * centre_local;
    const Poses poses{box, pose_at(centre)};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 1u);
    const double expected = point_box_distance(centre, size, box) - r;
    EXPECT_NEAR(contacts[0].gap, expected, 1e-15);
    EXPECT_NEAR(world.min_distance(poses, 1.0), expected, 1e-15);
    expect_consistent(poses, contacts);
  }
}

TEST(SphereContacts, SphereInsideBoxGetsTheNearestFace) {
  const Eigen::Vector3d size(0.4, 0.3, 0.2);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(SphereShape{0.05})},
                             std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(0.05, 0.02, 0.09))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].gap, -0.01 - 0.05, 1e-15);  // centre 0.01 below the top face
  EXPECT_TRUE(contacts[0].normal.isApprox(-Eigen::Vector3d::UnitZ(), 1e-15));
  expect_consistent(poses, contacts);
}

TEST(SphereContacts, SphereNearHull) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 20; ++i) points.emplace_back(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
  const TriangleMesh hull = convex_hull(points);
  const double r = 0.03;
  const CollisionWorld world({body_with(ConvexHullShape{hull}), body_with(SphereShape{r})},
                             std::nullopt);
  const BodyPose hull_pose =
      pose_at(Eigen::Vector3d(0.5, 0, 0), rot(Eigen::Vector3d(0, 1, 1), 0.3));
  const auto tris = world_triangles(hull, hull_pose);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    auto distance = [&](double t) {
      return point_convex_signed_distance(hull_pose.x + t * dir, tris);
    };
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 80; ++it)
      ((distance(0.5 * (lo + hi)) < r + 2e-4) ? lo : hi) = 0.5 * (lo + hi);
    const Poses poses{hull_pose, pose_at(hull_pose.x + hi * dir)};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_NEAR(contacts[0].gap, distance(hi) - r, 1e-14) << trial;
    expect_consistent(poses, contacts);
  }
}

TEST(CapsuleContacts, CapsuleSphere) {
  const double rc = 0.04, L = 0.3, rs = 0.06;
  const CollisionWorld world({body_with(CapsuleShape{rc, L}), body_with(SphereShape{rs})},
                             std::nullopt);
  const BodyPose cap = pose_at(Eigen::Vector3d(0.1, 0.1, 0.1), rot(Eigen::Vector3d(1, 0, 1), 0.8));
  const Eigen::Vector3d e0 = cap.x + cap.rotation() * Eigen::Vector3d(0, 0, -L / 2);
  const Eigen::Vector3d e1 = cap.x + cap.rotation() * Eigen::Vector3d(0, 0, L / 2);
  for (const Eigen::Vector3d& target :
       {Eigen::Vector3d(0.1, 0.3, 0.1), Eigen::Vector3d(0.4, 0.2, 0.4),
        Eigen::Vector3d(-0.3, 0.1, -0.2)}) {
    // Put the sphere 2e-4 from the capsule surface along the line to `target`.
    const Eigen::Vector3d dir = (target - cap.x).normalized();
    double lo = 0, hi = 1;
    for (int it = 0; it < 80; ++it)
      ((point_segment_distance(cap.x + 0.5 * (lo + hi) * dir, e0, e1) < rc + rs + 2e-4) ? lo : hi) =
          0.5 * (lo + hi);
    const Eigen::Vector3d c = cap.x + hi * dir;
    const Poses poses{cap, pose_at(c)};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_NEAR(contacts[0].gap, point_segment_distance(c, e0, e1) - rc - rs, 1e-15);
    EXPECT_DOUBLE_EQ(contacts[0].radius, rc + rs);
    expect_consistent(poses, contacts);
  }
}

TEST(CapsuleContacts, CapsuleLyingOnABoxFace) {
  const double r = 0.03, L = 0.2;
  const Eigen::Vector3d size(0.4, 0.3, 0.1);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(CapsuleShape{r, L})},
                             std::nullopt);
  const Eigen::Matrix3d R = rot_z(0.5) * rot(Eigen::Vector3d::UnitY(), std::numbers::pi / 2 + 1e-3);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                    pose_at(Eigen::Vector3d(0.02, 0.01, 0.05 + r + 2e-4), R)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 2u);
  for (const Contact& c : contacts) {
    EXPECT_NEAR(std::abs(c.point_b.z()), L / 2, 1e-15);  // the segment ends
    EXPECT_NEAR(c.gap, world_b(poses, c).z() - 0.05 - r, 1e-15);
    EXPECT_DOUBLE_EQ(c.radius, r);
  }
  expect_consistent(poses, contacts);
}

TEST(CapsuleContacts, CapsuleAcrossANarrowBox) {
  // The segment overhangs the top face on both sides: contacts where it crosses the face edges.
  const double r = 0.02, L = 0.6;
  const Eigen::Vector3d size(0.1, 0.1, 0.1);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(CapsuleShape{r, L})},
                             std::nullopt);
  const Eigen::Matrix3d R = rot(Eigen::Vector3d::UnitY(), std::numbers::pi / 2 + 2e-3);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                    pose_at(Eigen::Vector3d(0, 0.01, 0.05 + r + 3e-4), R)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 2u);
  const Eigen::Vector3d axis = R.col(2);
  for (const Contact& c : contacts) {
    const Eigen::Vector3d pa = world_a(poses, c);
    EXPECT_NEAR(std::abs(pa.x()), 0.05, 1e-15);  // on the top face's edges x = ±0.05
    EXPECT_NEAR(pa.z(), 0.05, 1e-15);
    // Line-line distance of the edge (along y) and the capsule axis, minus the radius.
    const Eigen::Vector3d m = Eigen::Vector3d::UnitY().cross(axis).normalized();
    EXPECT_NEAR(c.gap, std::abs(m.dot(poses[1].x - pa)) - r, 1e-15);
  }
  expect_consistent(poses, contacts);
}

TEST(CapsuleContacts, ParallelCapsulesGiveTwoContacts) {
  const double r = 0.03, L = 0.3;
  const CollisionWorld world({body_with(CapsuleShape{r, L}), body_with(CapsuleShape{r, L})},
                             std::nullopt);
  const Eigen::Matrix3d R = rot(Eigen::Vector3d::UnitY(), std::numbers::pi / 2);
  const Poses poses{pose_at(Eigen::Vector3d::Zero(), R),
                    pose_at(Eigen::Vector3d(0.1, 0, 2 * r + 5e-4), R)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 2u);
  for (const Contact& c : contacts) EXPECT_NEAR(c.gap, 5e-4, 1e-15);
  expect_consistent(poses, contacts);
}

// Two boxes side by side at exactly zero gap (found by tools/fuzz in a mutated pyramid): the
// closest pair has no direction, so the separating axis's normal must stand; it was (pa - pb)/0,
// a NaN normal and a face index of -1 in the contact features (undefined behaviour).
TEST(BoxContacts, BoxesTouchingAtZeroGapGiveAFiniteNormal) {
  const Eigen::Vector3d size(0.2, 0.2, 0.2);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(BoxShape{size})}, std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d(-0.725, 0, 0.50006)),
                    pose_at(Eigen::Vector3d(-0.525, 0, 0.50006))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_FALSE(contacts.empty());
  for (const Contact& c : contacts) {
    EXPECT_TRUE(c.normal.allFinite());
    EXPECT_NEAR(std::abs(c.normal.x()), 1.0, 1e-12);
    EXPECT_NEAR(c.gap, 0.0, 1e-12);
  }
}

// A pair of features reached from several faces and edges is listed once, with that count as its
// multiplicity (the barrier's energy is the same, computed once). Counted by hand: two equal boxes
// face to face, aligned, meet where each corner of A's bottom face is over a corner of B's top
// face. Each corner of either face is over the other's face (a vertex–face pair, 8 in all) and in
// the planes of the other's two side faces at that corner (vertex–face pairs whose closest point
// is the other's corner: 2 from each side); the 3 edges at A's corner and the 3 at B's corner
// give the same corner pair wherever they are not parallel (6 of the 9). So 4 corner pairs of
// multiplicity 2 + 2 + 6 = 10, and 8 vertex–face pairs of 1: 48 before merging, as before.
TEST(BoxContacts, AFeaturePairReachedSeveralWaysIsOnePairWithItsMultiplicity) {
  const Eigen::Vector3d size(0.2, 0.2, 0.2);
  const double gap = 2e-4;
  const CollisionWorld boxes({body_with(BoxShape{size}), body_with(BoxShape{size})}, std::nullopt);
  const Poses stacked{pose_at(Eigen::Vector3d(0.1, -0.3, 0.2)),
                      pose_at(Eigen::Vector3d(0.1, -0.3, 0.2 + size.z() + gap))};
  int faces = 0, corners = 0, counted = 0;
  for (const Contact& c : boxes.barrier_pairs(stacked, kActivation)) {
    EXPECT_NEAR(c.gap, gap, 1e-15);
    counted += c.multiplicity;
    if (c.distance.kind == PairKind::point_face) {
      ++faces;
      EXPECT_EQ(c.multiplicity, 1);
    } else {
      ASSERT_EQ(c.distance.kind, PairKind::point_point);
      ++corners;
      EXPECT_EQ(c.multiplicity, 10);
    }
  }
  EXPECT_EQ(faces, 8);
  EXPECT_EQ(corners, 4);
  EXPECT_EQ(counted, 48);

  // A sphere off a box corner is in the reach of the corner's three faces (one corner pair of
  // multiplicity 3), off an edge in that of its two faces (one point–edge pair of 2).
  const double r = 0.05;
  const CollisionWorld sphere_box({body_with(BoxShape{size}), body_with(SphereShape{r})},
                                  std::nullopt);
  const BodyPose box = pose_at(Eigen::Vector3d(0.1, -0.1, 0.2), rot(Eigen::Vector3d(1, 2, 3), 0.7));
  const struct {
    Eigen::Vector3d anchor, direction;
    PairKind kind;
    int multiplicity;
  } cases[] = {
      {Eigen::Vector3d(0.1, 0.1, 0.1), Eigen::Vector3d(1, 1, 1).normalized(), PairKind::point_point,
       3},
      {Eigen::Vector3d(0.1, 0.03, 0.1), Eigen::Vector3d(1, 0, 1).normalized(), PairKind::point_edge,
       2},
      {Eigen::Vector3d(0.05, -0.04, 0.1), Eigen::Vector3d(0, 0, 1), PairKind::point_face, 1}};
  for (const auto& test : cases) {
    const Eigen::Vector3d centre =
        box.x + box.rotation() * (test.anchor + test.direction * (r + gap));
    const auto pairs = sphere_box.barrier_pairs({box, pose_at(centre)}, kActivation);
    ASSERT_EQ(pairs.size(), 1u);
    EXPECT_EQ(pairs[0].distance.kind, test.kind);
    EXPECT_EQ(pairs[0].multiplicity, test.multiplicity);
    EXPECT_NEAR(pairs[0].gap, gap, 1e-15);
  }
}

TEST(CylinderContacts, CylinderStandingOnABox) {
  const double r = 0.05, h = 0.2;
  const CollisionWorld world(
      {body_with(BoxShape{Eigen::Vector3d(0.4, 0.4, 0.1)}), body_with(CylinderShape{r, h})},
      std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                    pose_at(Eigen::Vector3d(0.02, 0.03, 0.05 + h / 2 + 3e-4), rot_z(0.3))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_GE(contacts.size(), 3u);
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.gap, 3e-4, 1e-14);
    EXPECT_NEAR(c.point_b.head<2>().norm(), r, 1e-14);
  }
  EXPECT_NEAR(world.min_distance(poses, 1.0), 3e-4, 1e-12);
  expect_consistent(poses, contacts);
}

// A cylinder lying on a box with a face of its prism down (the prism's face normals are at
// (k + 1/2) π/16 about its axis), a sphere on the opposite face: the barrier's pairs are the four
// corners of the bottom face over the box; the sphere's centre is over the top face, and within
// d̂ of the two neighbouring faces' shared edges (each face counts its own distance).
TEST(CylinderContacts, CylinderLyingOnABoxAndNearASphere) {
  const double r = 0.05, h = 0.2;
  const CollisionWorld world({body_with(BoxShape{Eigen::Vector3d(0.4, 0.4, 0.1)}),
                              body_with(CylinderShape{r, h}), body_with(SphereShape{0.04})},
                             std::nullopt);
  const Eigen::Matrix3d R = rot(Eigen::Vector3d::UnitX(), std::numbers::pi / 2) *
                            rot_z(-std::numbers::pi / 2 - std::numbers::pi / 32);
  const double apothem = r * std::cos(std::numbers::pi / 32);
  const Eigen::Vector3d cyl(0.0, 0.0, 0.05 + apothem + 2e-4);
  const Eigen::Vector3d sphere = cyl + Eigen::Vector3d(0, 0, apothem + 0.04 + 5e-4);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()), pose_at(cyl, R), pose_at(sphere)};
  int box_cylinder = 0, cylinder_sphere = 0, sphere_over_face = 0;
  for (const Contact& c : world.barrier_pairs(poses, kActivation)) {
    if (c.body_a == 0 && c.body_b == 1) {
      ++box_cylinder;
      EXPECT_NEAR(c.gap, 2e-4, 1e-12);
    }
    if (c.body_a == 1 && c.body_b == 2) {
      ++cylinder_sphere;
      EXPECT_GE(c.gap, 5e-4 - 1e-12);
      if (std::abs(c.gap - 5e-4) < 1e-12) ++sphere_over_face;
    }
  }
  EXPECT_EQ(box_cylinder, 4);
  EXPECT_EQ(cylinder_sphere, 3);
  EXPECT_EQ(sphere_over_face, 1);
}

TEST(CylinderContacts, CylinderSinkingIntoATurnedBox) {
  // The box is turned a quarter about x, so its frame differs from the world: the penetration
  // normal must still come out in world coordinates (Bullet's EPA reports it in A's frame).
  const double r = 0.05, h = 0.2;
  const CollisionWorld world(
      {body_with(BoxShape{Eigen::Vector3d(0.4, 0.1, 0.4)}), body_with(CylinderShape{r, h})},
      std::nullopt);
  const Poses poses{
      pose_at(Eigen::Vector3d::Zero(), rot(Eigen::Vector3d::UnitX(), std::numbers::pi / 2)),
      pose_at(Eigen::Vector3d(0.03, 0.02, 0.05 + h / 2 - 4e-4), rot_z(0.3))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_GE(contacts.size(), 3u);
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.gap, -4e-4, 1e-12);
    EXPECT_TRUE(c.normal.isApprox(-Eigen::Vector3d::UnitZ(), 1e-9));
  }
  EXPECT_NEAR(world.min_distance(poses, 1.0), -4e-4, 1e-9);
  expect_consistent(poses, contacts);
}

// Random hull pairs and capsule-box pairs at random distances: against brute force over the
// triangles. (Bullet's GJK stops early on a few of these hull pairs; see convex_pair.cpp.)
TEST(RandomPairs, HullHullAndCapsuleBoxDistancesAreExact) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random_rotation = [&] {
    return Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  };
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<Eigen::Vector3d> pa, pb;
    for (int i = 0; i < 12; ++i) {
      pa.emplace_back(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
      pb.emplace_back(0.08 * u(rng), 0.12 * u(rng), 0.1 * u(rng));
    }
    const TriangleMesh ha = convex_hull(pa), hb = convex_hull(pb);
    const CollisionWorld world({body_with(ConvexHullShape{ha}), body_with(ConvexHullShape{hb})},
                               std::nullopt);
    const Eigen::Matrix3d Ra = random_rotation(), Rb = random_rotation();
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double target = std::pow(10.0, -1 - 4 * (u(rng) + 1) / 2);
    auto distance = [&](double t) {
      return mesh_mesh_distance(world_triangles(ha, pose_at(Eigen::Vector3d::Zero(), Ra)),
                                world_triangles(hb, pose_at(t * dir, Rb)));
    };
    const double hi = offset_at_gap(distance, target);
    const Poses poses{pose_at(Eigen::Vector3d::Zero(), Ra), pose_at(hi * dir, Rb)};
    const double exact = distance(hi);
    EXPECT_NEAR(world.min_distance(poses, 1.0), exact, 1e-12) << "hulls " << trial;
    const auto contacts = world.contacts(poses, 2 * target);
    ASSERT_FALSE(contacts.empty()) << trial;
    EXPECT_NEAR(min_gap(contacts), exact, 1e-12) << "hulls " << trial;
    expect_consistent(poses, contacts, 1e-13);
  }
  for (int trial = 0; trial < 60; ++trial) {
    const double r = 0.02 + 0.03 * (u(rng) + 1), L = 0.05 + 0.2 * (u(rng) + 1);
    const Eigen::Vector3d size(0.2, 0.15, 0.1);
    const CollisionWorld world({body_with(BoxShape{size}), body_with(CapsuleShape{r, L})},
                               std::nullopt);
    const Eigen::Matrix3d Ra = random_rotation(), Rb = random_rotation();
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const auto tris = world_triangles(box_mesh(size), pose_at(Eigen::Vector3d::Zero(), Ra));
    auto distance = [&](double t) {
      const Eigen::Vector3d e0 = t * dir + Rb * Eigen::Vector3d(0, 0, -L / 2);
      const Eigen::Vector3d e1 = t * dir + Rb * Eigen::Vector3d(0, 0, L / 2);
      double d = 1e9;
      for (const auto& tri : tris) {
        if (segment_crosses_triangle(e0, e1, tri[0], tri[1], tri[2])) return -r;
        d = std::min({d, point_triangle_distance(e0, tri[0], tri[1], tri[2]),
                      point_triangle_distance(e1, tri[0], tri[1], tri[2])});
        for (size_t k = 0; k < 3; ++k)
          d = std::min(d, segment_segment_distance(e0, e1, tri[k], tri[(k + 1) % 3]));
      }
      return d - r;
    };
    const double target = std::pow(10.0, -5 + 3 * (u(rng) + 1) / 2);
    const double hi = offset_at_gap(distance, target);
    const Poses poses{pose_at(Eigen::Vector3d::Zero(), Ra), pose_at(hi * dir, Rb)};
    const double exact = distance(hi);
    EXPECT_NEAR(world.min_distance(poses, 1.0), exact, 1e-12) << "capsule " << trial;
    const auto contacts = world.contacts(poses, 2 * target);
    ASSERT_FALSE(contacts.empty()) << trial;
    EXPECT_NEAR(min_gap(contacts), exact, 1e-12) << "capsule " << trial;
    expect_consistent(poses, contacts, 1e-13);
  }
}

}  // namespace
}  // namespace tumble
