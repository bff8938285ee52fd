// Moving meshes collide as their triangles (MeshCollision::mesh): two interlocking rings, which
// a convex hull could not even hold apart, at random threaded poses. Against the brute-force
// oracle of brute_force_distance.hpp (every vertex against every vertex, edge and triangle of the
// other surface, every edge pair: the distance of two triangulated surfaces, convex or not): the
// world's min_distance, the smallest barrier-pair gap within the activation distance, and the
// time of impact of a random motion, which must stop before the surfaces touch.
#include <gtest/gtest.h>

#include <unistd.h>
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "brute_force_distance.hpp"
#include "collision/conservative_advancement.hpp"
#include "collision_test_helpers.hpp"
#include "random_scenes.hpp"

namespace tumble {
namespace {

using namespace collision_test;

constexpr double kMajor = 0.3, kMinor = 0.06;  // m

// A coarse torus (16 x 8 segments) through the OBJ reader, as a scene would load it.
TriangleMesh torus() {
  const std::filesystem::path path = std::filesystem::path(::testing::TempDir()) /
                                     ("tumble_torus_" + std::to_string(::getpid()) + ".obj");
  {
    std::ofstream out(path);
    out << scenegen::torus_obj(kMajor, kMinor, 16, 8);
  }
  TriangleMesh mesh = load_obj(path.string());
  std::filesystem::remove(path);
  return mesh;
}

// Ring b threaded through ring a (a in the xy plane at the origin, b in the xz plane centred on
// the x axis), each turned and shifted at random by a little.
struct Threaded {
  BodyPose a, b;
};
Threaded random_threaded(std::mt19937& rng) {
  std::uniform_real_distribution<double> small(-1.0, 1.0);
  auto jitter = [&](double angle) {
    return rot(Eigen::Vector3d(small(rng), small(rng), small(rng)), angle * small(rng));
  };
  Threaded t;
  t.a = pose_at(Eigen::Vector3d::Zero(), jitter(0.2));
  t.b = pose_at(Eigen::Vector3d(0.3 + 0.1 * small(rng), 0.03 * small(rng), 0.03 * small(rng)),
                jitter(0.3) * rot(Eigen::Vector3d::UnitX(), 0.5 * std::numbers::pi));
  return t;
}

TEST(MovingMeshes, InterlockingRingsDistanceIsTheBruteForceOne) {
  const TriangleMesh ring = torus();
  const CollisionWorld world({body_with(MeshShape{"a", ring}), body_with(MeshShape{"b", ring})},
                             std::nullopt);
  std::mt19937 rng(7);
  int near = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const Threaded t = random_threaded(rng);
    const Poses poses{t.a, t.b};
    const RigidBody body = body_with(MeshShape{"a", ring});
    const double truth = brute_force_distance(core_of(body, t.a), core_of(body, t.b));
    if (truth <= 0.0) continue;  // the jitter made them cross: not a configuration to ask about
    EXPECT_NEAR(world.min_distance(poses, INFINITY), truth, 1e-9 * kMajor) << "trial " << trial;
    // Within the activation distance the barrier sees the same distance (its smallest gap).
    const double activation = truth + 1e-3;
    double smallest = INFINITY;
    for (const Contact& c : world.barrier_pairs(poses, activation))
      smallest = std::min(smallest, c.gap);
    EXPECT_NEAR(smallest, truth, 1e-9 * kMajor) << "trial " << trial;
    ++near;
  }
  EXPECT_GE(near, 8);
}

TEST(MovingMeshes, TimeOfImpactStopsBeforeTheRingsTouch) {
  const TriangleMesh ring = torus();
  const RigidBody body = body_with(MeshShape{"a", ring});
  const CollisionWorld world({body, body}, std::nullopt);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int cut = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const Threaded from = random_threaded(rng);
    if (brute_force_distance(core_of(body, from.a), core_of(body, from.b)) <= 1e-3) continue;
    // b moves 0.2 m towards a and turns up to 0.6 rad: through a's tube unless stopped.
    Poses to{from.a, from.b};
    to[1].x += Eigen::Vector3d(-0.2, 0.05 * unit(rng), 0.05 * unit(rng));
    to[1].R0 = rot(Eigen::Vector3d(unit(rng), unit(rng), unit(rng)), 0.6 * unit(rng)) * to[1].R0;
    const double separation = 1e-4;
    const double t = world.time_of_impact({from.a, from.b}, to, separation);
    // At t (and on a dense sampling of the path up to it) the rings are apart.
    const BodyMotion motion = body_motion(from.b, to[1]);
    for (int k = 0; k <= 20; ++k) {
      const double s = t * k / 20.0;
      const double d = brute_force_distance(core_of(body, from.a), core_of(body, motion.at(s)));
      EXPECT_GT(d, 0.0) << "trial " << trial << " at s = " << s << " (t = " << t << ")";
    }
    if (t < 1.0) ++cut;
  }
  EXPECT_GE(cut, 5);  // most of these motions do run into the other ring
}

}  // namespace
}  // namespace tumble
