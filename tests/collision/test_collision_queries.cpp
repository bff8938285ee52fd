// Query-level properties: statelessness and determinism, culling, min_distance, and that every
// contact's gap is what the Newton energy evaluates from the poses.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "collision_test_helpers.hpp"

namespace tumble {
namespace {

using namespace collision_test;

// A small pile: a column of three boxes on the ground, a sphere and a capsule leaning on it, a
// cylinder nearby, and a fixed wall.
struct Pile {
  std::vector<RigidBody> bodies;
  Poses poses;
};

Pile pile(double jitter, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  Pile p;
  const Eigen::Vector3d s(0.2, 0.2, 0.2);
  for (int i = 0; i < 3; ++i) {
    p.bodies.push_back(body_with(BoxShape{s}));
    p.poses.push_back(
        pose_at(Eigen::Vector3d(u(rng), u(rng), 0.1 + 0.2 * i + 3e-4 * (i + 1) + u(rng) * 1e-3),
                rot_z(0.2 * i) * rot(Eigen::Vector3d(1, 0, 0), u(rng) * 1e-2)));
  }
  p.bodies.push_back(body_with(SphereShape{0.05}));
  p.poses.push_back(pose_at(Eigen::Vector3d(0.15 + 1e-4, 0.0, 0.05 + 2e-4)));
  p.bodies.push_back(body_with(CapsuleShape{0.03, 0.3}));
  p.poses.push_back(
      pose_at(Eigen::Vector3d(-0.1 - 0.03 - 2e-4, 0.0, 0.3), rot(Eigen::Vector3d::UnitY(), 0.1)));
  p.bodies.push_back(body_with(CylinderShape{0.05, 0.1}));
  p.poses.push_back(pose_at(Eigen::Vector3d(0.0, 0.16 + u(rng) * 1e-3, 0.05 + 1e-4), rot_z(0.3)));
  p.bodies.push_back(body_with(BoxShape{Eigen::Vector3d(0.02, 1, 1)}, true));
  p.poses.push_back(pose_at(Eigen::Vector3d(0.0, -0.2 - 0.01 - 5e-4, 0.5)));
  return p;
}

bool same_contacts(const std::vector<Contact>& a, const std::vector<Contact>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].body_a != b[i].body_a || a[i].body_b != b[i].body_b || a[i].point_a != b[i].point_a ||
        a[i].point_b != b[i].point_b || a[i].normal != b[i].normal || a[i].radius != b[i].radius ||
        a[i].gap != b[i].gap)
      return false;
  }
  return true;
}

TEST(CollisionQueries, StatelessAndDeterministic) {
  const Pile p = pile(0.01, 1);
  const CollisionWorld world(p.bodies, GroundPlane{});
  const auto first = world.contacts(p.poses, 2e-3);
  ASSERT_GT(first.size(), 10u);
  EXPECT_TRUE(same_contacts(first, world.contacts(p.poses, 2e-3)));
  // Another configuration in between (pairs appear and disappear in the broadphase).
  const Pile other = pile(0.05, 2);
  const auto between = world.contacts(other.poses, 2e-2);
  EXPECT_FALSE(same_contacts(first, between));
  world.min_distance(other.poses, 0.1);
  EXPECT_TRUE(same_contacts(first, world.contacts(p.poses, 2e-3)));
  // A fresh world gives the same contacts in the same order.
  const CollisionWorld fresh(p.bodies, GroundPlane{});
  EXPECT_TRUE(same_contacts(first, fresh.contacts(p.poses, 2e-3)));
  // Ground contacts first, then pairs in ascending order.
  std::pair<int, int> previous{-2, -2};
  bool pairs_started = false;
  for (const Contact& c : first) {
    if (c.body_b == kWorld) {
      EXPECT_FALSE(pairs_started);
      continue;
    }
    pairs_started = true;
    const std::pair<int, int> key{std::min(c.body_a, c.body_b), std::max(c.body_a, c.body_b)};
    EXPECT_LE(previous, key);
    previous = key;
  }
}

TEST(CollisionQueries, GapsAreWhatTheEnergySeesAndMinDistanceIsTheSmallest) {
  for (unsigned seed = 0; seed < 5; ++seed) {
    const Pile p = pile(0.01, seed);
    const CollisionWorld world(p.bodies, GroundPlane{});
    const auto contacts = world.contacts(p.poses, 2e-3);
    expect_consistent(p.poses, contacts);
    for (const Contact& c : contacts) EXPECT_LT(c.gap, 2e-3);
    EXPECT_NEAR(world.min_distance(p.poses, 2e-3), min_gap(contacts), 1e-12);
  }
}

TEST(CollisionQueries, ActivationDistanceCulls) {
  const CollisionWorld world(
      {body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)}), body_with(SphereShape{0.1})},
      std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(0, 0, 0.2 + 5e-3))};
  EXPECT_TRUE(world.contacts(poses, 4e-3).empty());
  ASSERT_EQ(world.contacts(poses, 6e-3).size(), 1u);
  EXPECT_NEAR(world.contacts(poses, 6e-3)[0].gap, 5e-3, 1e-15);
  EXPECT_NEAR(world.min_distance(poses, 1e-2), 5e-3, 1e-15);
  // Beyond max_distance the broadphase culls the pair.
  EXPECT_EQ(world.min_distance(poses, 1e-3), std::numeric_limits<double>::infinity());
}

TEST(CollisionQueries, RejectsWrongPoseCount) {
  const CollisionWorld world({body_with(SphereShape{0.1})}, std::nullopt);
  EXPECT_THROW(world.contacts({}, 1e-3), std::invalid_argument);
}

}  // namespace
}  // namespace tumble
