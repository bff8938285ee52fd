// Contacts with the ground plane: box, sphere, capsule, cylinder, convex hull, dynamic mesh.
// Expected gaps are heights of shape points computed here from the poses.
#include <gtest/gtest.h>

#include <limits>

#include <cmath>
#include <numbers>

#include "collision_test_helpers.hpp"

namespace tumble {
namespace {

using namespace collision_test;

constexpr double kActivation = 2e-3;

// A box tilted slightly about a horizontal axis and turned about z, lowered so that its lowest
// corner is at height `lowest`.
Poses tilted_box_pose(const Eigen::Vector3d& size, double lowest) {
  const Eigen::Matrix3d R = rot_z(0.4) * rot(Eigen::Vector3d(1, 2, 0), 1.5e-3);
  BodyPose pose = pose_at(Eigen::Vector3d(0.3, -0.2, 0.0), R);
  double min_z = 1e9;
  for (const Eigen::Vector3d& c : box_corners(size, pose)) min_z = std::min(min_z, c.z());
  pose.x.z() += lowest - min_z;
  return {pose};
}

class BoxOnGround : public ::testing::TestWithParam<double> {};

TEST_P(BoxOnGround, FourBottomCornersWithExactGaps) {
  const Eigen::Vector3d size(0.4, 0.3, 0.2);
  const CollisionWorld world({body_with(BoxShape{size})}, GroundPlane{});
  const Poses poses = tilted_box_pose(size, GetParam());
  const std::vector<Contact> contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 4u);
  std::vector<Eigen::Vector3d> bottom;
  for (const Eigen::Vector3d& c : box_corners(size, poses[0]))
    if (c.z() < 0.01) bottom.push_back(c);
  ASSERT_EQ(bottom.size(), 4u);
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, 0);
    EXPECT_EQ(c.body_b, kWorld);
    EXPECT_EQ(c.radius, 0.0);
    EXPECT_TRUE(c.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-15));
    const Eigen::Vector3d pa = world_a(poses, c);
    double nearest = 1e9;
    for (const Eigen::Vector3d& corner : bottom) nearest = std::min(nearest, (corner - pa).norm());
    EXPECT_LT(nearest, 1e-12);
    EXPECT_NEAR(c.gap, pa.z(), 1e-12);
    const Eigen::Vector3d pb = world_b(poses, c);
    EXPECT_NEAR(pb.z(), 0.0, 1e-15);
    EXPECT_NEAR((pb - pa).head<2>().norm(), 0.0, 1e-15);
  }
  EXPECT_NEAR(min_gap(contacts), GetParam(), 1e-12);
  expect_consistent(poses, contacts);
  EXPECT_NEAR(world.min_distance(poses, kActivation), GetParam(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Gaps, BoxOnGround, ::testing::Values(5e-4, -5e-4));

TEST(GroundContacts, SphereGivesItsCentrePlusRadius) {
  const CollisionWorld world({body_with(SphereShape{0.1})}, GroundPlane{});
  const Poses poses{pose_at(Eigen::Vector3d(1.0, 2.0, 0.1 + 3e-4), rot_z(0.7))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_EQ(contacts[0].radius, 0.1);
  EXPECT_NEAR(contacts[0].gap, 3e-4, 1e-15);
  EXPECT_TRUE(contacts[0].point_a.isZero(1e-15));
  EXPECT_TRUE(world_b(poses, contacts[0]).isApprox(Eigen::Vector3d(1.0, 2.0, 0.0), 1e-15));
  expect_consistent(poses, contacts);
}

TEST(GroundContacts, TiltedPlaneAtAHeight) {
  GroundPlane g;
  g.normal = Eigen::Vector3d(0.3, 0.0, 1.0).normalized();
  g.height = 0.25;
  const CollisionWorld world({body_with(SphereShape{0.1})}, g);
  const Eigen::Vector3d centre = g.normal * (0.25 + 0.1 + 1e-4) + Eigen::Vector3d(0.0, 0.7, 0.0);
  const Poses poses{pose_at(centre)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].gap, g.normal.dot(centre) - g.height - 0.1, 1e-15);
  EXPECT_TRUE(contacts[0].normal.isApprox(g.normal, 1e-15));
  expect_consistent(poses, contacts);
}

TEST(GroundContacts, CapsuleLyingGivesBothSegmentEnds) {
  const double r = 0.05, L = 0.4;
  const CollisionWorld world({body_with(CapsuleShape{r, L})}, GroundPlane{});
  // Axis nearly horizontal (z axis of the shape turned onto x, tilted by 1e-3).
  const Eigen::Matrix3d R = rot_z(0.3) * rot(Eigen::Vector3d::UnitY(), std::numbers::pi / 2 - 1e-3);
  const Poses poses{pose_at(Eigen::Vector3d(0, 0, r + 1e-3), R)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 2u);
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.radius, r);
    EXPECT_NEAR(std::abs(c.point_a.z()), L / 2, 1e-15);
    EXPECT_NEAR(c.gap, world_a(poses, c).z() - r, 1e-15);
  }
  expect_consistent(poses, contacts);
  // Standing: only the lower end is within reach.
  const Poses standing{pose_at(Eigen::Vector3d(0, 0, L / 2 + r + 5e-4))};
  const auto one = world.contacts(standing, kActivation);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0].point_a.z(), -L / 2, 1e-15);
  EXPECT_NEAR(one[0].gap, 5e-4, 1e-15);
}

TEST(GroundContacts, CylinderStandingGivesItsRim) {
  const double r = 0.1, h = 0.3;
  const CollisionWorld world({body_with(CylinderShape{r, h})}, GroundPlane{});
  const Poses poses{pose_at(Eigen::Vector3d(0.2, 0.1, h / 2 + 5e-4), rot_z(0.1))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_GE(contacts.size(), 3u);
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.gap, 5e-4, 1e-15);
    EXPECT_NEAR(c.point_a.head<2>().norm(), r, 1e-15);  // on the rim
    EXPECT_NEAR(c.point_a.z(), -h / 2, 1e-15);
  }
  expect_consistent(poses, contacts);
  // The support polygon spans the cap: its rim points surround the axis.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Contact& c : contacts) mean += c.point_a;
  EXPECT_LT((mean / static_cast<double>(contacts.size())).head<2>().norm(), 1e-12);
}

// A cylinder collides as its inscribed 32-sided prism: the lowest point is the lowest of the
// prism's 64 vertices (computed here from their angles), within r (1 - cos(π/32)) above the true
// cylinder's, for tilted and lying orientations.
TEST(GroundContacts, CylinderCollidesAsItsInscribedPrism) {
  const double r = 0.1, h = 0.3;
  const CollisionWorld world({body_with(CylinderShape{r, h})}, GroundPlane{});
  for (const Eigen::Matrix3d& R :
       {Eigen::Matrix3d(rot(Eigen::Vector3d(1, 1, 0), 0.2) * rot_z(0.05)),
        Eigen::Matrix3d(rot(Eigen::Vector3d::UnitX(), std::numbers::pi / 2) * rot_z(0.123))}) {
    double lowest = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 32; ++k)
      for (double z : {-h / 2, h / 2}) {
        const double angle = 2 * std::numbers::pi * k / 32;
        lowest = std::min(lowest,
                          (R * Eigen::Vector3d(r * std::cos(angle), r * std::sin(angle), z)).z());
      }
    // The true cylinder's lowest point, for the bound.
    const Eigen::Vector3d axis = R.col(2);
    const double exact = -(h / 2 * std::abs(axis.z()) + r * std::sqrt(1 - axis.z() * axis.z()));
    EXPECT_GE(lowest, exact - 1e-15);
    EXPECT_LE(lowest, exact + r * (1 - std::cos(std::numbers::pi / 32)));
    const Poses poses{pose_at(Eigen::Vector3d(0, 0, -lowest + 4e-4), R)};
    const auto pairs = world.barrier_pairs(poses, kActivation);
    ASSERT_GE(pairs.size(), 1u);
    EXPECT_NEAR(min_gap(pairs), 4e-4, 1e-14);
    EXPECT_NEAR(world.min_distance(poses, 1.0), 4e-4, 1e-14);
  }
}

TEST(GroundContacts, ConvexHullRestsOnItsFace) {
  // Hexagonal prism (radius 0.1, height 0.2) from its 12 vertices, standing on a hexagon.
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 6; ++k)
    for (double z : {-0.1, 0.1})
      points.emplace_back(0.1 * std::cos(k * std::numbers::pi / 3),
                          0.1 * std::sin(k * std::numbers::pi / 3), z);
  const CollisionWorld world({body_with(ConvexHullShape{convex_hull(points)})}, GroundPlane{});
  const Poses poses{pose_at(Eigen::Vector3d(0, 0, 0.1 + 2e-4), rot_z(0.2))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 6u);
  for (const Contact& c : contacts) EXPECT_NEAR(c.gap, 2e-4, 1e-15);
  expect_consistent(poses, contacts);
}

TEST(GroundContacts, DynamicMeshCollidesAsItsHull) {
  const Eigen::Vector3d size(0.2, 0.2, 0.2);
  MeshShape mesh{"box", box_mesh(size)};
  const CollisionWorld world({body_with(mesh)}, GroundPlane{});
  const Poses poses = tilted_box_pose(size, 3e-4);
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 4u);
  EXPECT_NEAR(min_gap(contacts), 3e-4, 1e-12);
  expect_consistent(poses, contacts);
}

TEST(GroundContacts, CentreOfMassOffsetMovesTheShape) {
  // Points are relative to the centre of mass, which need not be the shape origin.
  RigidBody b = body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)});
  b.center_of_mass = Eigen::Vector3d(0.01, 0.02, 0.03);
  const CollisionWorld world({b}, GroundPlane{});
  // Shape origin at height 0.1 + 1e-4: the centre of mass is 0.03 above it.
  const Poses poses{pose_at(Eigen::Vector3d(0, 0, 0.1 + 1e-4 + 0.03))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 4u);
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.gap, 1e-4, 1e-15);
    EXPECT_NEAR(c.point_a.z(), -0.1 - 0.03, 1e-15);
  }
}

TEST(GroundContacts, ActivationDistanceCullsAndFixedBodiesAreSkipped) {
  const CollisionWorld world({body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)}),
                              body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)}, true)},
                             GroundPlane{});
  const Poses poses{pose_at(Eigen::Vector3d(0, 0, 0.1 + 1.5e-3)),
                    pose_at(Eigen::Vector3d(1, 0, 0.05))};
  EXPECT_EQ(world.contacts(poses, 2e-3).size(), 4u);
  EXPECT_TRUE(world.contacts(poses, 1e-3).empty());  // the fixed box sinks into the ground: skipped
  EXPECT_NEAR(world.min_distance(poses, 1e-2), 1.5e-3, 1e-15);
}

}  // namespace
}  // namespace tumble
