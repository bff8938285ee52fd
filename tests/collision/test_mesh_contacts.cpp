// Static triangle meshes (fixed MeshShape) and fixed convex bodies as walls and inclines.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "collision_test_helpers.hpp"

namespace tumble {
namespace {

using namespace collision_test;

constexpr double kActivation = 1e-3;

// An open, flat n x n grid of squares of side `cell` in the plane z = 0, facing +z.
TriangleMesh floor_grid(int n, double cell) {
  TriangleMesh m;
  const double half = 0.5 * n * cell;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.vertices.emplace_back(i * cell - half, j * cell - half, 0.0);
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

TEST(MeshContacts, BoxOnAFlatTriangulatedFloorGetsItsFourCorners) {
  const Eigen::Vector3d size(0.3, 0.2, 0.1);
  const CollisionWorld world(
      {body_with(MeshShape{"floor", floor_grid(8, 0.1)}, true), body_with(BoxShape{size})},
      std::nullopt);
  for (double gap : {4e-4, -4e-4}) {
    const Eigen::Matrix3d R = rot_z(0.37) * rot(Eigen::Vector3d(1, 1, 0), 1e-3);
    BodyPose box = pose_at(Eigen::Vector3d(0.013, -0.021, 0.0), R);
    double low = 1e9;
    for (const Eigen::Vector3d& c : box_corners(size, box)) low = std::min(low, c.z());
    box.x.z() = gap - low;
    const Poses poses{pose_at(Eigen::Vector3d::Zero()), box};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 4u) << gap;
    for (const Contact& c : contacts) {
      EXPECT_EQ(c.body_a, 1);  // the convex body is A in a mesh pair
      EXPECT_EQ(c.body_b, 0);
      EXPECT_TRUE(c.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-15));
      EXPECT_NEAR(c.gap, world_a(poses, c).z(), 1e-15);
    }
    EXPECT_NEAR(min_gap(contacts), gap, 1e-15);
    EXPECT_NEAR(world.min_distance(poses, 1.0), gap, 1e-15);
    expect_consistent(poses, contacts);
  }
}

TEST(MeshContacts, SphereOverASharedVertexGetsOneContact) {
  const CollisionWorld world(
      {body_with(MeshShape{"floor", floor_grid(4, 0.1)}, true), body_with(SphereShape{0.05})},
      std::nullopt);
  // Exactly above a grid vertex (6 triangles meet there), then above an edge, then a face.
  for (const Eigen::Vector2d& xy :
       {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.05, 0.0), Eigen::Vector2d(0.03, 0.07)}) {
    const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                      pose_at(Eigen::Vector3d(xy.x(), xy.y(), 0.05 + 2e-4))};
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_NEAR(contacts[0].gap, 2e-4, 1e-15);
    expect_consistent(poses, contacts);
  }
}

TEST(MeshContacts, BoxOnAnInclineGivenAsMesh) {
  // A fixed box mesh turned into a 20 degree incline; a box rests on its top face.
  const double slope = 20.0 * std::numbers::pi / 180.0;
  const Eigen::Vector3d ramp(2.0, 1.0, 0.2), size(0.2, 0.2, 0.2);
  const Eigen::Matrix3d Rr = rot(Eigen::Vector3d::UnitY(), -slope);
  const CollisionWorld world(
      {body_with(MeshShape{"ramp", box_mesh(ramp)}, true), body_with(BoxShape{size})},
      std::nullopt);
  const Eigen::Vector3d n = Rr.col(2);
  const Eigen::Vector3d box_x = Rr * Eigen::Vector3d(0.1, 0.05, 0.1 + 0.1 + 3e-4);
  const Poses poses{pose_at(Eigen::Vector3d::Zero(), Rr), pose_at(box_x, Rr * rot_z(0.25))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 4u);
  for (const Contact& c : contacts) {
    EXPECT_TRUE(c.normal.isApprox(n, 1e-12));
    EXPECT_NEAR(c.gap, 3e-4, 1e-12);
  }
  expect_consistent(poses, contacts);
}

TEST(MeshContacts, BoxOverTheEdgeOfAMeshStep) {
  // A box half over the edge of a mesh block: contacts from the block's top face (box corners
  // above it) and from the block's sharp top edge crossing the box's bottom edges.
  const Eigen::Vector3d block(0.4, 0.4, 0.2), size(0.2, 0.2, 0.1);
  const CollisionWorld world(
      {body_with(MeshShape{"block", box_mesh(block)}, true), body_with(BoxShape{size})},
      std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                    pose_at(Eigen::Vector3d(0.2, 0.0, 0.1 + 0.05 + 2e-4), rot_z(0.1))};
  const auto contacts = world.contacts(poses, kActivation);
  // The overlap of the box's bottom (turned 0.1 rad) with the block's top face (x <= 0.2).
  auto face_xy = [&](const Eigen::Vector3d& s, const BodyPose& p) {
    std::vector<Eigen::Vector2d> out;
    for (const Eigen::Vector2d& c : {Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1),
                                     Eigen::Vector2d(1, 1), Eigen::Vector2d(-1, 1)})
      out.push_back(p.x.head<2>() +
                    p.rotation().topLeftCorner<2, 2>() * c.cwiseProduct(s.head<2>() / 2));
    return out;
  };
  const auto expected = clip_polygon(face_xy(size, poses[1]), face_xy(block, poses[0]));
  std::vector<Eigen::Vector2d> actual;
  for (const Contact& c : contacts) {
    EXPECT_NEAR(c.gap, 2e-4, 1e-12);
    actual.push_back(world_a(poses, c).head<2>());
  }
  EXPECT_TRUE(same_point_sets(actual, expected, 1e-12));
  expect_consistent(poses, contacts);
}

TEST(MeshContacts, FixedConvexBoxAsAWall) {
  const Eigen::Vector3d wall(0.01, 1.0, 1.0);
  const CollisionWorld world({body_with(BoxShape{wall}, true), body_with(SphereShape{0.02}),
                              body_with(BoxShape{Eigen::Vector3d(0.1, 0.1, 0.1)})},
                             std::nullopt);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()),
                    pose_at(Eigen::Vector3d(0.005 + 0.02 + 1e-4, 0.2, 0.1)),
                    pose_at(Eigen::Vector3d(-0.005 - 0.05 - 3e-4, -0.2, 0.0),
                            rot(Eigen::Vector3d::UnitX(), 0.2))};
  const auto contacts = world.contacts(poses, kActivation);
  int sphere = 0, box = 0;
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, 0);  // lower index
    if (c.body_b == 1) {
      ++sphere;
      EXPECT_NEAR(c.gap, 1e-4, 1e-15);
      EXPECT_TRUE(c.normal.isApprox(-Eigen::Vector3d::UnitX(), 1e-15));
    }
    if (c.body_b == 2) {
      ++box;
      EXPECT_NEAR(c.gap, 3e-4, 1e-15);
      EXPECT_TRUE(c.normal.isApprox(Eigen::Vector3d::UnitX(), 1e-15));
    }
  }
  EXPECT_EQ(sphere, 1);
  EXPECT_EQ(box, 4);
  expect_consistent(poses, contacts);
}

TEST(MeshContacts, PairsOfFixedBodiesAreSkipped) {
  const CollisionWorld world({body_with(MeshShape{"floor", floor_grid(2, 0.5)}, true),
                              body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)}, true),
                              body_with(SphereShape{0.1}, true)},
                             GroundPlane{});
  const Poses poses{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(0, 0, 0.05)),
                    pose_at(Eigen::Vector3d(0.05, 0, 0.1))};
  EXPECT_TRUE(world.contacts(poses, 0.1).empty());
  EXPECT_EQ(world.min_distance(poses, 0.1), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace tumble
