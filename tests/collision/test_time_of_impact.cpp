// Time of impact: never a penetrating (or closer than min_separation) configuration at the
// returned t, close to the true first time, and 1 when nothing comes close. The truth is the
// brute-force distance of brute_force_distance.hpp, not the library's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <utility>

#include "brute_force_distance.hpp"
#include "collision_test_helpers.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using namespace collision_test;

// The straight-line interpolation the world is specified to use.
Poses interpolate(const Poses& from, const Poses& to, double s) {
  Poses out;
  for (size_t i = 0; i < from.size(); ++i) {
    BodyPose p;
    p.x = (1 - s) * from[i].x + s * to[i].x;
    p.R0 = from[i].rotation();
    p.omega = s * so3::log(to[i].rotation() * from[i].rotation().transpose());
    out.push_back(p);
  }
  return out;
}

// The smallest distance between the bodies (and the ground) at `poses` by the brute-force oracle
// of brute_force_distance.hpp, which shares nothing with the library's distance code.
double oracle_distance(const std::vector<RigidBody>& bodies,
                       const std::optional<GroundPlane>& ground, const Poses& poses) {
  std::vector<Core> cores;
  for (size_t i = 0; i < bodies.size(); ++i) cores.push_back(core_of(bodies[i], poses[i]));
  double best = INFINITY;
  for (size_t i = 0; i < cores.size(); ++i) {
    if (ground && !bodies[i].fixed) best = std::min(best, ground_distance(cores[i], *ground));
    for (size_t j = i + 1; j < cores.size(); ++j)
      if (!bodies[i].fixed || !bodies[j].fixed)
        best = std::min(best, brute_force_distance(cores[i], cores[j]));
  }
  return best;
}

// A world with the bodies it was built from, for the oracle.
struct OracleWorld {
  std::vector<RigidBody> bodies;
  std::optional<GroundPlane> ground;
  CollisionWorld world;
  OracleWorld(std::vector<RigidBody> b, std::optional<GroundPlane> g)
      : bodies(std::move(b)), ground(g), world(bodies, ground) {}
  double distance(const Poses& poses) const { return oracle_distance(bodies, ground, poses); }
};

// First s at which the oracle's distance drops below `level`, by dense sampling then bisection.
double first_time_below(const OracleWorld& scene, const Poses& from, const Poses& to,
                        double level) {
  constexpr int kSamples = 4000;
  for (int k = 1; k <= kSamples; ++k) {
    const double s = static_cast<double>(k) / kSamples;
    if (scene.distance(interpolate(from, to, s)) < level) {
      double lo = static_cast<double>(k - 1) / kSamples, hi = s;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (scene.distance(interpolate(from, to, mid)) < level ? hi : lo) = mid;
      }
      return lo;
    }
  }
  return 1.0;
}

void expect_safe_and_tight(const OracleWorld& scene, const Poses& from, const Poses& to,
                           double min_sep) {
  const double t = scene.world.time_of_impact(from, to, min_sep);
  const double truth = first_time_below(scene, from, to, min_sep);
  ASSERT_LT(truth, 1.0);
  EXPECT_GE(scene.distance(interpolate(from, to, t)), min_sep - 1e-12);
  EXPECT_LE(t, truth + 1e-9);
  EXPECT_GT(t, truth - 0.01 * truth);  // within 1% of the first contact
  std::printf("time of impact %.6f, first contact %.6f\n", t, truth);
}

TEST(TimeOfImpact, FastSphereDoesNotTunnelThroughAThinWall) {
  // r = 5 mm sphere at 50 m/s, wall 1 cm thick, one 0.01 s step: 0.5 m per step.
  const double r = 0.005;
  for (bool mesh_wall : {false, true}) {
    const Eigen::Vector3d wall_size(0.01, 1.0, 1.0);
    RigidBody wall = mesh_wall ? body_with(MeshShape{"wall", box_mesh(wall_size)}, true)
                               : body_with(BoxShape{wall_size}, true);
    const OracleWorld scene({wall, body_with(SphereShape{r})}, std::nullopt);
    const CollisionWorld& world = scene.world;
    const Poses from{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(-0.2, 0.1, 0.0))};
    const Poses to{pose_at(Eigen::Vector3d::Zero()), pose_at(Eigen::Vector3d(0.3, 0.1, 0.0))};
    const double min_sep = 1e-4;
    const double t = world.time_of_impact(from, to, min_sep);
    // Exact: the sphere's surface reaches x = -0.005 - min_sep at t = (0.2 - 0.005 - r - min_sep) /
    // 0.5.
    const double exact = (0.2 - 0.005 - r - min_sep) / 0.5;
    EXPECT_LE(t, exact + 1e-12) << mesh_wall;
    EXPECT_GT(t, exact * (1 - 1e-3)) << mesh_wall;
    EXPECT_GE(scene.distance(interpolate(from, to, t)), min_sep - 1e-12) << mesh_wall;
  }
}

TEST(TimeOfImpact, RotatingLongBoxSweepsIntoTheGround) {
  const Eigen::Vector3d size(1.0, 0.1, 0.1);
  const OracleWorld scene({body_with(BoxShape{size})}, GroundPlane{});
  // Centre 0.2 above the ground, the bar turns by 60 degrees about y: its end comes down.
  const Poses from{pose_at(Eigen::Vector3d(0, 0, 0.2))};
  const Poses to{
      pose_at(Eigen::Vector3d(0.05, 0, 0.2), rot(Eigen::Vector3d::UnitY(), std::numbers::pi / 3))};
  expect_safe_and_tight(scene, from, to, 1e-3);
}

TEST(TimeOfImpact, TumblingBoxOntoABoxAndACylinder) {
  const OracleWorld scene({body_with(BoxShape{Eigen::Vector3d(0.4, 0.4, 0.2)}, true),
                           body_with(BoxShape{Eigen::Vector3d(0.2, 0.1, 0.15)}),
                           body_with(CylinderShape{0.1, 0.1}, true)},
                          std::nullopt);
  const Poses from{pose_at(Eigen::Vector3d::Zero()),
                   pose_at(Eigen::Vector3d(0.05, 0, 0.4), rot_z(0.3)),
                   pose_at(Eigen::Vector3d(0.6, 0, 0))};
  const Poses to{
      pose_at(Eigen::Vector3d::Zero()),
      pose_at(Eigen::Vector3d(0.1, 0.05, -0.1), rot(Eigen::Vector3d(1, 1, 0), 1.2) * rot_z(0.3)),
      pose_at(Eigen::Vector3d(0.6, 0, 0))};
  expect_safe_and_tight(scene, from, to, 5e-4);
}

TEST(TimeOfImpact, ReturnsOneWhenNothingComesClose) {
  const CollisionWorld world(
      {body_with(BoxShape{Eigen::Vector3d(0.2, 0.2, 0.2)}), body_with(SphereShape{0.1})},
      GroundPlane{});
  const Poses from{pose_at(Eigen::Vector3d(0, 0, 0.5)), pose_at(Eigen::Vector3d(1, 0, 0.5))};
  const Poses to{pose_at(Eigen::Vector3d(0, 0.3, 0.4), rot_z(2.0)),
                 pose_at(Eigen::Vector3d(1, 0.3, 0.4))};
  EXPECT_EQ(world.time_of_impact(from, to, 1e-3), 1.0);
  // Sliding along the ground at a constant gap never closes the distance.
  const Poses slide_from{pose_at(Eigen::Vector3d(0, 0, 0.1 + 2e-3)),
                         pose_at(Eigen::Vector3d(1, 0, 0.5))};
  const Poses slide_to{pose_at(Eigen::Vector3d(0.5, 0, 0.1 + 2e-3)),
                       pose_at(Eigen::Vector3d(1, 0, 0.5))};
  EXPECT_EQ(world.time_of_impact(slide_from, slide_to, 1e-3), 1.0);
}

TEST(TimeOfImpact, ZeroWhenAlreadyCloserThanTheSeparation) {
  const CollisionWorld world({body_with(SphereShape{0.1})}, GroundPlane{});
  const Poses from{pose_at(Eigen::Vector3d(0, 0, 0.1 + 1e-4))};
  const Poses to{pose_at(Eigen::Vector3d(0, 0, 0.5))};
  EXPECT_EQ(world.time_of_impact(from, to, 1e-3), 0.0);
}

// Spin radius (collision/conservative_advancement.hpp): a turn moves no core point of a sphere,
// nor of a capsule turning about its axis, so rolling along the ground at a gap never closes it.
TEST(TimeOfImpact, RollingSphereAndCapsuleAreNotCutByTheirSpin) {
  const double r = 0.03;
  const double gap = 2e-3;
  const OracleWorld scene({body_with(SphereShape{r}), body_with(CapsuleShape{r, 0.1})},
                          GroundPlane{});
  const CollisionWorld& world = scene.world;
  const Eigen::Matrix3d lying = rot(Eigen::Vector3d::UnitX(), std::numbers::pi / 2);  // axis y
  const Poses from{pose_at(Eigen::Vector3d(0, 0, r + gap)),
                   pose_at(Eigen::Vector3d(1, 0, r + gap), lying)};
  // 0.6 rad of roll per step each (about y), rolling without slip along x.
  const Poses to{pose_at(Eigen::Vector3d(0.6 * r, 0, r + gap), rot(Eigen::Vector3d::UnitY(), 0.6)),
                 pose_at(Eigen::Vector3d(1 + 0.6 * r, 0, r + gap),
                         rot(Eigen::Vector3d::UnitY(), 0.6) * lying)};
  EXPECT_EQ(world.time_of_impact(from, to, 1e-3), 1.0);
  // The same capsule turning end over end (about x) does sweep its ends into the ground.
  const Poses tumble_to{
      pose_at(Eigen::Vector3d(0.6 * r, 0, r + gap)),
      pose_at(Eigen::Vector3d(1, 0, r + gap), rot(Eigen::Vector3d::UnitX(), -1.2) * lying)};
  expect_safe_and_tight(scene, from, tumble_to, 1e-3);
}

// Generated pairs: random shapes of every convex type with their centre of mass off the shape
// origin, random orientations, random motions with turns up to 2.5 rad. The time of impact must
// never pass the first time the pair comes within min_separation (the brute-force oracle by
// dense sampling), must be a safe configuration, and must not stop far short of the contact.
TEST(TimeOfImpact, RandomShapesAndMotionsNeverPassTheFirstContact) {
  std::mt19937 rng(20261217);
  std::uniform_real_distribution<double> size(0.03, 0.2);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  auto random_vector = [&](double scale) -> Eigen::Vector3d {
    return Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * scale;
  };
  auto random_rotation = [&](double max_angle) {
    return rot(random_vector(1.0), max_angle * 0.5 * (1.0 + unit(rng)));
  };
  auto random_body = [&](int kind) {
    RigidBody body;
    switch (kind) {
      case 0:
        body = body_with(SphereShape{size(rng)});
        break;
      case 1:
        body = body_with(BoxShape{Eigen::Vector3d(size(rng), size(rng), size(rng))});
        break;
      case 2:
        body = body_with(CapsuleShape{0.5 * size(rng), size(rng)});
        break;
      case 3:
        body = body_with(CylinderShape{size(rng), size(rng)});
        break;
      default: {
        std::vector<Eigen::Vector3d> points;
        for (int i = 0; i < 10; ++i) points.push_back(random_vector(0.1));
        body = body_with(ConvexHullShape{convex_hull(points)});
      }
    }
    body.center_of_mass = random_vector(0.02);
    return body;
  };
  int checked = 0;
  double loosest = 1.0;  // the smallest t / first contact over the pairs that touch
  for (int trial = 0; trial < 60; ++trial) {
    const bool ground = trial % 4 == 0;
    std::vector<RigidBody> bodies{random_body(trial % 5)};
    if (!ground) bodies.push_back(random_body((trial / 5) % 5));
    const OracleWorld scene(bodies,
                            ground ? std::optional<GroundPlane>(GroundPlane{}) : std::nullopt);
    const CollisionWorld& world = scene.world;
    Poses from{pose_at(Eigen::Vector3d(0, 0, 0.35), random_rotation(3.0))};
    Poses to{pose_at(from[0].x + random_vector(0.15) - Eigen::Vector3d(0, 0, 0.2),
                     random_rotation(2.5) * from[0].rotation())};
    if (!ground) {
      from.push_back(pose_at(Eigen::Vector3d(0, 0, 0), random_rotation(3.0)));
      to.push_back(pose_at(random_vector(0.1), random_rotation(2.5) * from[1].rotation()));
    }
    const double min_sep = 1e-3;
    if (scene.distance(from) <= min_sep) continue;
    const double t = world.time_of_impact(from, to, min_sep);
    const double truth = first_time_below(scene, from, to, min_sep);
    EXPECT_LE(t, truth + 1e-9) << "trial " << trial;
    EXPECT_GE(scene.distance(interpolate(from, to, t)), min_sep - 1e-12) << "trial " << trial;
    // Conservative advancement stops short of the first contact; measured at most 1.6 % short.
    if (truth < 1.0) {
      EXPECT_GT(t, 0.95 * truth) << "trial " << trial;
      loosest = std::min(loosest, t / truth);
    }
    ++checked;
  }
  std::printf("%d pairs, smallest time of impact / first contact %.4f\n", checked, loosest);
  EXPECT_GE(checked, 40);
}

}  // namespace
}  // namespace tumble
