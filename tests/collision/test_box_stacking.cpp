// Box on box and hull on hull: the contact set is the overlap polygon of the two facing faces,
// each corner with the exact gap of its feature pair. Expected polygons come from clipping the
// two faces in the plane (Sutherland-Hodgman, written in the test helpers).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "collision_test_helpers.hpp"
#include "polytope_reference.hpp"

namespace tumble {
namespace {

using namespace collision_test;

constexpr double kActivation = 1e-3;

// The horizontal face of a box at a z-rotation as a CCW polygon in the xy plane.
std::vector<Eigen::Vector2d> box_face_xy(const Eigen::Vector3d& size, const BodyPose& pose) {
  std::vector<Eigen::Vector2d> out;
  const double hx = size.x() / 2, hy = size.y() / 2;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy),
                                   Eigen::Vector2d(hx, hy), Eigen::Vector2d(-hx, hy)})
    out.push_back(pose.x.head<2>() + pose.rotation().topLeftCorner<2, 2>() * c);
  return out;
}

struct StackCase {
  const char* name;
  Eigen::Vector3d bottom_size, top_size;
  Eigen::Vector2d offset;
  double bottom_angle, top_angle;
  double gap;
};

void PrintTo(const StackCase& k, std::ostream* os) {
  *os << k.name;
}

class BoxOnBox : public ::testing::TestWithParam<StackCase> {};

TEST_P(BoxOnBox, ContactsAreTheOverlapCorners) {
  const StackCase& k = GetParam();
  const CollisionWorld world({body_with(BoxShape{k.bottom_size}), body_with(BoxShape{k.top_size})},
                             std::nullopt);
  const double top_z = k.bottom_size.z() / 2 + k.top_size.z() / 2 + k.gap;
  const Poses poses{
      pose_at(Eigen::Vector3d(0.1, 0.2, 0.0), rot_z(k.bottom_angle)),
      pose_at(Eigen::Vector3d(0.1 + k.offset.x(), 0.2 + k.offset.y(), top_z), rot_z(k.top_angle))};
  const std::vector<Contact> contacts = world.contacts(poses, kActivation);
  const std::vector<Eigen::Vector2d> expected =
      clip_polygon(box_face_xy(k.top_size, poses[1]), box_face_xy(k.bottom_size, poses[0]));
  std::vector<Eigen::Vector2d> actual;
  for (const Contact& c : contacts) {
    EXPECT_EQ(c.body_a, 0);
    EXPECT_EQ(c.body_b, 1);
    EXPECT_NEAR(c.gap, k.gap, 1e-12);
    EXPECT_TRUE(c.normal.isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));  // from the top box (B) down
    actual.push_back(world_a(poses, c).head<2>());
    EXPECT_NEAR((world_a(poses, c) - world_b(poses, c)).head<2>().norm(), 0.0, 1e-12);
  }
  EXPECT_TRUE(same_point_sets(actual, expected, 1e-12)) << k.name;
  expect_consistent(poses, contacts);
  EXPECT_NEAR(world.min_distance(poses, kActivation), k.gap, 1e-12);
}

const Eigen::Vector3d kBig(0.4, 0.3, 0.2);
const Eigen::Vector3d kSmall(0.25, 0.2, 0.1);
INSTANTIATE_TEST_SUITE_P(
    Stacks, BoxOnBox,
    ::testing::Values(
        StackCase{"centred equal", kBig, kBig, {0, 0}, 0.3, 0.3, 5e-4},
        StackCase{"centred equal, penetrating", kBig, kBig, {0, 0}, 0.3, 0.3, -5e-4},
        StackCase{"smaller on top", kBig, kSmall, {0, 0}, 0.0, 0.0, 5e-4},
        StackCase{"offset", kBig, kBig, {0.05, 0.03}, 0.0, 0.0, 5e-4},
        StackCase{"offset along x, collinear side edges", kBig, kBig, {0.07, 0.0}, 0.0, 0.0, 5e-4},
        StackCase{"offset, penetrating", kBig, kSmall, {0.12, -0.1}, 0.2, 0.2, -5e-4},
        StackCase{"rotated 30 deg", kBig, kBig, {0, 0}, 0.0, std::numbers::pi / 6, 5e-4},
        StackCase{
            "rotated 30 deg, penetrating", kBig, kBig, {0, 0}, 0.0, std::numbers::pi / 6, -5e-4},
        StackCase{"rotated and offset", kBig, kSmall, {0.1, 0.08}, 0.1, 0.7, 2e-4},
        StackCase{"square rotated 45 deg",
                  Eigen::Vector3d(0.2, 0.2, 0.2),
                  Eigen::Vector3d(0.2, 0.2, 0.2),
                  {0, 0},
                  0.0,
                  std::numbers::pi / 4,
                  5e-4}),
    [](const ::testing::TestParamInfo<StackCase>& param) {
      return "case" + std::to_string(param.index);
    });

// A slightly tilted top box: every contact is an exact vertex-face or edge-edge pair and the
// closest one is the true distance (brute force over the triangles).
TEST(BoxOnBoxTilted, EveryContactIsAnExactFeaturePair) {
  const Eigen::Vector3d size(0.3, 0.2, 0.1);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(BoxShape{size})}, std::nullopt);
  for (double angle : {0.0, 0.3, std::numbers::pi / 6}) {
    const Eigen::Matrix3d R = rot_z(angle) * rot(Eigen::Vector3d(1, -0.5, 0), 2e-3);
    BodyPose top = pose_at(Eigen::Vector3d(0.03, -0.02, 0.0), R);
    double low = 1e9;
    for (const Eigen::Vector3d& c : box_corners(size, top)) low = std::min(low, c.z());
    top.x.z() = 0.05 + 3e-4 - low;
    const Poses poses{pose_at(Eigen::Vector3d::Zero()), top};
    const auto contacts = world.contacts(poses, kActivation);
    const RefPolytope A = ref_polytope(box_mesh(size), poses[0]);
    const RefPolytope B = ref_polytope(box_mesh(size), poses[1]);
    EXPECT_GE(contacts.size(), 3u) << angle;
    for (const Contact& c : contacts)
      EXPECT_NEAR(c.gap, reference_gap(A, B, world_a(poses, c), world_b(poses, c), c.normal),
                  1e-12);
    const double exact = mesh_mesh_distance(world_triangles(box_mesh(size), poses[0]),
                                            world_triangles(box_mesh(size), poses[1]));
    EXPECT_NEAR(min_gap(contacts), exact, 1e-12);
    EXPECT_NEAR(world.min_distance(poses, 1.0), exact, 1e-12);
    expect_consistent(poses, contacts);
  }
}

TEST(BoxOnBoxEdges, CrossedEdgesGiveOneExactContact) {
  const double s = 0.2;
  const Eigen::Vector3d size(s, s, s);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(BoxShape{size})}, std::nullopt);
  const double q = std::numbers::pi / 4;
  // Bottom cube with an edge along x on top, top cube with an edge along y at the bottom.
  const double edge = s / std::numbers::sqrt2;
  const Poses poses{
      pose_at(Eigen::Vector3d::Zero(), rot(Eigen::Vector3d::UnitX(), q)),
      pose_at(Eigen::Vector3d(0.01, 0.02, 2 * edge + 4e-4), rot(Eigen::Vector3d::UnitY(), q))};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].gap, 4e-4, 1e-12);
  EXPECT_TRUE(contacts[0].normal.isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE(world_a(poses, contacts[0]).isApprox(Eigen::Vector3d(0.01, 0.0, edge), 1e-12));
  expect_consistent(poses, contacts);
}

TEST(BoxOnBoxEdges, CornerToCornerGivesTheClosestPair) {
  const double s = 0.2;
  const Eigen::Vector3d size(s, s, s);
  const CollisionWorld world({body_with(BoxShape{size}), body_with(BoxShape{size})}, std::nullopt);
  const Eigen::Vector3d delta(1e-4, 2e-4, 3e-4);
  const Poses poses{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(s, s, s) + delta)};
  const auto contacts = world.contacts(poses, kActivation);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].gap, delta.norm(), 1e-15);
  EXPECT_TRUE(world_a(poses, contacts[0]).isApprox(Eigen::Vector3d(s, s, s) / 2, 1e-12));
  EXPECT_TRUE(world_b(poses, contacts[0]).isApprox(Eigen::Vector3d(s, s, s) / 2 + delta, 1e-12));
  expect_consistent(poses, contacts);
}

// Random orientations, B lowered along a random direction until the exact (brute-force) distance
// is 4e-4: the closest contact has exactly that gap, every contact is an exact feature pair.
TEST(BoxOnBoxRandom, ClosestContactIsTheExactDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d sa(0.3, 0.2, 0.1), sb(0.15, 0.25, 0.2);
  const CollisionWorld world({body_with(BoxShape{sa}), body_with(BoxShape{sb})}, std::nullopt);
  int pairs_checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Matrix3d Ra =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    const Eigen::Matrix3d Rb =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    auto distance_at = [&](double t) {
      return mesh_mesh_distance(world_triangles(box_mesh(sa), pose_at(Eigen::Vector3d::Zero(), Ra)),
                                world_triangles(box_mesh(sb), pose_at(t * dir, Rb)));
    };
    double lo = 0.0, hi = 1.0;  // distance_at(0) = 0 (overlap), distance_at(1) > 0
    for (int it = 0; it < 80; ++it) {
      const double mid = 0.5 * (lo + hi);
      (distance_at(mid) < 4e-4 ? lo : hi) = mid;
    }
    const Poses poses{pose_at(Eigen::Vector3d::Zero(), Ra), pose_at(hi * dir, Rb)};
    const double exact = distance_at(hi);
    const auto contacts = world.contacts(poses, kActivation);
    ASSERT_FALSE(contacts.empty());
    EXPECT_NEAR(min_gap(contacts), exact, 1e-12) << trial;
    EXPECT_NEAR(world.min_distance(poses, 1.0), exact, 1e-12) << trial;
    const RefPolytope A = ref_polytope(box_mesh(sa), poses[0]);
    const RefPolytope B = ref_polytope(box_mesh(sb), poses[1]);
    for (const Contact& c : contacts) {
      const double ref = reference_gap(A, B, world_a(poses, c), world_b(poses, c), c.normal);
      // The closest pair may be vertex-edge or vertex-vertex: then it is the exact distance.
      if (std::isnan(ref))
        EXPECT_NEAR(c.gap, exact, 1e-12) << trial;
      else
        EXPECT_NEAR(c.gap, ref, 1e-12) << trial;
    }
    expect_consistent(poses, contacts);
    ++pairs_checked;
  }
  EXPECT_EQ(pairs_checked, 40);
}

// Hexagonal prisms (convex hulls) stacked and turned: the overlap of two hexagons.
TEST(HullOnHull, ContactsAreTheOverlapCorners) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 6; ++k)
    for (double z : {-0.05, 0.05})
      points.emplace_back(0.1 * std::cos(k * std::numbers::pi / 3),
                          0.1 * std::sin(k * std::numbers::pi / 3), z);
  const TriangleMesh hull = convex_hull(points);
  const CollisionWorld world({body_with(ConvexHullShape{hull}), body_with(ConvexHullShape{hull})},
                             std::nullopt);
  for (double gap : {5e-4, -5e-4}) {
    const Poses poses{pose_at(Eigen::Vector3d::Zero(), rot_z(0.1)),
                      pose_at(Eigen::Vector3d(0.02, 0.01, 0.1 + gap), rot_z(0.1 + 0.3))};
    const auto contacts = world.contacts(poses, kActivation);
    auto hexagon = [&](const BodyPose& p) {
      std::vector<Eigen::Vector2d> out;
      for (int k = 0; k < 6; ++k)
        out.push_back(p.x.head<2>() +
                      p.rotation().topLeftCorner<2, 2>() *
                          Eigen::Vector2d(0.1 * std::cos(k * std::numbers::pi / 3),
                                          0.1 * std::sin(k * std::numbers::pi / 3)));
      return out;
    };
    const auto expected = clip_polygon(hexagon(poses[1]), hexagon(poses[0]));
    std::vector<Eigen::Vector2d> actual;
    for (const Contact& c : contacts) {
      EXPECT_NEAR(c.gap, gap, 1e-12);
      actual.push_back(world_a(poses, c).head<2>());
    }
    EXPECT_TRUE(same_point_sets(actual, expected, 1e-12));
    expect_consistent(poses, contacts);
  }
}

}  // namespace
}  // namespace tumble
