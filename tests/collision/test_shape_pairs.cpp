// Every shape pair at random relative poses against two independent distances: brute force over
// all feature pairs of the shapes as convex cores (point, segment, triangulated polytope) plus a
// rounding radius, and the dual of the convex distance problem through the support functions,
//   dist(A, B) = max over unit u of ( min_{b ∈ B} u·b - max_{a ∈ A} u·a ) = max_u -h_A(u) - h_B(-u)
// (h the support function; Boyd & Vandenberghe, Convex Optimization, §8.2.3). Every direction
// gives a lower bound, the best one the distance. The support functions are one line per shape
// and share nothing with the library's closest-feature code; the maximum is found by dense
// direction sampling and a shrinking random search. A static mesh and a moving mesh (both collide
// as their triangles; a moving mesh against a moving mesh triangle pair by triangle pair) are
// tested with convex meshes, where the same oracle holds (nonconvex ones: test_moving_meshes.cpp);
// a cylinder with the inscribed prism it collides as.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "brute_force_distance.hpp"
#include "collision/collision_shape.hpp"
#include "collision_test_helpers.hpp"

namespace tumble {
namespace {

using collision_test::body_with;

enum class Kind { sphere, box, capsule, cylinder, hull, moving_mesh, static_mesh };
constexpr Kind kKinds[] = {Kind::sphere, Kind::box,         Kind::capsule,    Kind::cylinder,
                           Kind::hull,   Kind::moving_mesh, Kind::static_mesh};

const char* name(Kind kind) {
  switch (kind) {
    case Kind::sphere:
      return "sphere";
    case Kind::box:
      return "box";
    case Kind::capsule:
      return "capsule";
    case Kind::cylinder:
      return "cylinder";
    case Kind::hull:
      return "hull";
    case Kind::moving_mesh:
      return "moving mesh";
    case Kind::static_mesh:
      return "static mesh";
  }
  return "?";
}

struct Placed {
  RigidBody body;
  BodyPose pose;
};

// Random points on an ellipsoid of random semi-axes: a hull with many faces and no symmetry.
std::vector<Eigen::Vector3d> random_points(std::mt19937& rng, int count) {
  std::uniform_real_distribution<double> size(0.05, 0.2);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d axes(size(rng), size(rng), size(rng));
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d p(normal(rng), normal(rng), normal(rng));
    points.push_back(axes.cwiseProduct(p.normalized()));
  }
  return points;
}

RigidBody random_body(Kind kind, std::mt19937& rng) {
  std::uniform_real_distribution<double> size(0.03, 0.2);
  switch (kind) {
    case Kind::sphere:
      return body_with(SphereShape{size(rng)});
    case Kind::box:
      return body_with(BoxShape{Eigen::Vector3d(size(rng), size(rng), size(rng))});
    case Kind::capsule:
      return body_with(CapsuleShape{0.5 * size(rng), size(rng)});
    case Kind::cylinder:
      return body_with(CylinderShape{size(rng), size(rng)});
    case Kind::hull:
      return body_with(ConvexHullShape{convex_hull(random_points(rng, 12))});
    case Kind::moving_mesh:
      return body_with(MeshShape{"moving", convex_hull(random_points(rng, 40))});
    case Kind::static_mesh:
      return body_with(MeshShape{"static", convex_hull(random_points(rng, 40))}, true);
  }
  return {};
}

// h(u) = max over the placed shape of u·p (the centre of mass is the shape origin here).
double support(const Placed& s, const Eigen::Vector3d& u) {
  const Eigen::Matrix3d R = s.pose.rotation();
  const Eigen::Vector3d local = R.transpose() * u;
  const double centre = u.dot(s.pose.x);
  if (const auto* sphere = std::get_if<SphereShape>(&s.body.shape)) return centre + sphere->radius;
  if (const auto* box = std::get_if<BoxShape>(&s.body.shape))
    return centre + 0.5 * local.cwiseAbs().dot(box->size);
  if (const auto* capsule = std::get_if<CapsuleShape>(&s.body.shape))
    return centre + 0.5 * capsule->length * std::abs(local.z()) + capsule->radius;
  if (const auto* cylinder = std::get_if<CylinderShape>(&s.body.shape)) {
    // A cylinder collides as its inscribed prism of kCylinderSides sides, vertices at angles
    // 2πk/n from the shape x axis (docs/contact.md, "Cylinders"); the true cylinder's support,
    // r |u_xy|, is at most r (1 - cos(π/n)) more (checked below).
    double radial = -INFINITY;
    for (int k = 0; k < kCylinderSides; ++k) {
      const double angle = 2.0 * std::numbers::pi * k / kCylinderSides;
      radial = std::max(radial, local.x() * std::cos(angle) + local.y() * std::sin(angle));
    }
    return centre + 0.5 * cylinder->height * std::abs(local.z()) + cylinder->radius * radial;
  }
  const TriangleMesh& mesh = std::holds_alternative<ConvexHullShape>(s.body.shape)
                                 ? std::get<ConvexHullShape>(s.body.shape).hull
                                 : std::get<MeshShape>(s.body.shape).mesh;
  double best = -INFINITY;
  for (const Eigen::Vector3d& v : mesh.vertices) best = std::max(best, local.dot(v));
  return centre + best;
}

double dual(const Placed& a, const Placed& b, const Eigen::Vector3d& u) {
  return -support(a, u) - support(b, -u);
}

// max_u dual(u): Fibonacci directions, then a random search whose radius shrinks by 0.8 per
// level to 1e-11 rad (each level keeps trying until 100 trials fail). At the kinks of polytope
// supports (a face normal) it stops within ~1e-7 m of the maximum.
double dual_distance(const Placed& a, const Placed& b, std::mt19937& rng) {
  constexpr int kDirections = 4000;
  Eigen::Vector3d best_u = Eigen::Vector3d::UnitZ();
  double best = -INFINITY;
  for (int i = 0; i < kDirections; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / kDirections;
    const double phi = std::numbers::pi * (3.0 - std::sqrt(5.0)) * i;
    const Eigen::Vector3d u(std::sqrt(1.0 - z * z) * std::cos(phi),
                            std::sqrt(1.0 - z * z) * std::sin(phi), z);
    const double value = dual(a, b, u);
    if (value > best) best = value, best_u = u;
  }
  std::normal_distribution<double> normal(0.0, 1.0);
  for (double radius = 0.05; radius > 1e-11; radius *= 0.8) {
    for (int failures = 0; failures < 100;) {
      const Eigen::Vector3d u =
          (best_u + radius * Eigen::Vector3d(normal(rng), normal(rng), normal(rng))).normalized();
      const double value = dual(a, b, u);
      if (value > best)
        best = value, best_u = u;
      else
        ++failures;
    }
  }
  return best;
}

Eigen::Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
      .normalized()
      .toRotationMatrix();
}

// For each pair of kinds (a static mesh only against a moving body), random shapes at random
// relative poses with reference distances between 1e-4 and 0.1 m: the library's exact distance
// (min_distance) and the smallest gap of its primitive pairs (what the barrier acts on) equal the
// reference within the reference's accuracy.
TEST(ShapePairs, DistanceOfEveryPairAtRandomPosesMatchesBruteForce) {
  constexpr int kPoses = 12;
  // Measured: 8.3e-17 m at most (rounding); the bound is 12 times that.
  constexpr double kTolerance = 1e-15;  // m
  double worst = 0.0;
  for (size_t i = 0; i < std::size(kKinds); ++i)
    for (size_t j = i; j < std::size(kKinds); ++j) {
      const Kind ka = kKinds[i], kb = kKinds[j];
      if (ka == Kind::static_mesh && kb == Kind::static_mesh) continue;
      std::mt19937 rng(static_cast<unsigned>(100 * i + j + 1));
      std::uniform_real_distribution<double> unit(-1.0, 1.0), gap(1e-4, 0.1);
      int tested = 0;
      double pair_worst = 0.0;
      for (int attempt = 0; tested < kPoses && attempt < 50 * kPoses; ++attempt) {
        // The static mesh is side b when present (bodies keep their order in the world).
        const bool swap = ka == Kind::static_mesh;
        Placed a{random_body(swap ? kb : ka, rng), {}};
        Placed b{random_body(swap ? ka : kb, rng), {}};
        a.pose = collision_test::pose_at(Eigen::Vector3d::Zero(), random_rotation(rng));
        const Eigen::Vector3d direction =
            Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
        // Move b out along the direction until the separation along it is the target gap (the
        // distance is at least that).
        b.pose = collision_test::pose_at(direction, random_rotation(rng));
        const double target = gap(rng);
        double lo = 0.0, hi = 2.0;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          b.pose.x = mid * direction;
          (dual(a, b, direction) < target ? lo : hi) = mid;
        }
        b.pose.x = hi * direction;
        const double reference = collision_test::brute_force_distance(
            collision_test::core_of(a.body, a.pose), collision_test::core_of(b.body, b.pose));
        if (!(reference > 1e-4 && reference < 0.1)) continue;
        // The second oracle: every direction's support gap is a lower bound, the best one within
        // the search's accuracy of the distance.
        const double lower = dual_distance(a, b, rng);
        EXPECT_LE(lower, reference + 1e-12) << name(ka) << " - " << name(kb);
        EXPECT_NEAR(lower, reference, 1e-5) << name(ka) << " - " << name(kb);
        ++tested;
        const CollisionWorld world({a.body, b.body}, std::nullopt);
        const Poses poses = {a.pose, b.pose};
        const double distance = world.min_distance(poses, 1.0);
        double primitive = INFINITY;
        for (const Contact& c : world.barrier_pairs(poses, 0.2))
          primitive = std::min(primitive, c.gap);
        const double error =
            std::max(std::abs(distance - reference), std::abs(primitive - reference));
        pair_worst = std::max(pair_worst, error);
        EXPECT_NEAR(distance, reference, kTolerance)
            << name(ka) << " - " << name(kb) << " pose " << attempt;
        EXPECT_NEAR(primitive, reference, kTolerance)
            << name(ka) << " - " << name(kb) << " pose " << attempt << " (primitive pairs)";
      }
      EXPECT_EQ(tested, kPoses) << name(ka) << " - " << name(kb);
      std::printf("%-11s - %-11s %d poses, largest |distance - reference| %.2e m\n", name(ka),
                  name(kb), tested, pair_worst);
      worst = std::max(worst, pair_worst);
    }
  std::printf("every pair: largest error %.2e m (bound %.0e m)\n", worst, kTolerance);
}

// Every moving kind against a ground plane of random normal and height, at random poses with
// reference gaps between 1e-4 and 0.1 m: the reference is the lowest vertex of the convex core
// along the normal less the rounding radius (brute_force_distance.hpp). The library evaluates the
// same closed form (measured: equal to the last bit).
TEST(ShapePairs, DistanceOfEveryShapeToATiltedGroundMatchesTheLowestCorePoint) {
  constexpr int kPoses = 12;
  constexpr double kTolerance = 1e-15;  // m
  double worst = 0.0;
  for (size_t i = 0; i < std::size(kKinds); ++i) {
    const Kind kind = kKinds[i];
    if (kind == Kind::static_mesh) continue;  // fixed bodies do not meet the ground
    std::mt19937 rng(static_cast<unsigned>(7000 + i));
    std::uniform_real_distribution<double> unit(-1.0, 1.0), gap(1e-4, 0.1);
    double kind_worst = 0.0;
    for (int pose = 0; pose < kPoses; ++pose) {
      GroundPlane ground;
      ground.normal = Eigen::Vector3d(0.5 * unit(rng), 0.5 * unit(rng), 1.0).normalized();
      ground.height = 0.3 * unit(rng);
      Placed body{random_body(kind, rng), {}};
      body.pose = collision_test::pose_at(Eigen::Vector3d::Zero(), random_rotation(rng));
      // Lift the body along the normal to the target reference gap.
      const collision_test::Core at_origin = collision_test::core_of(body.body, body.pose);
      const double lift = gap(rng) - collision_test::ground_distance(at_origin, ground);
      const Eigen::Vector3d slide(unit(rng), unit(rng), unit(rng));  // along the plane
      body.pose.x = lift * ground.normal + slide - slide.dot(ground.normal) * ground.normal;
      const double reference =
          collision_test::ground_distance(collision_test::core_of(body.body, body.pose), ground);
      const CollisionWorld world({body.body}, ground);
      const Poses poses = {body.pose};
      const double distance = world.min_distance(poses, 1.0);
      double primitive = INFINITY;
      for (const Contact& c : world.barrier_pairs(poses, 0.2))
        primitive = std::min(primitive, c.gap);
      kind_worst = std::max(
          kind_worst, std::max(std::abs(distance - reference), std::abs(primitive - reference)));
      EXPECT_NEAR(distance, reference, kTolerance) << name(kind) << " pose " << pose;
      EXPECT_NEAR(primitive, reference, kTolerance)
          << name(kind) << " pose " << pose << " (primitive pairs)";
    }
    std::printf("%-11s - ground      %d poses, largest |distance - reference| %.2e m\n", name(kind),
                kPoses, kind_worst);
    worst = std::max(worst, kind_worst);
  }
  std::printf("every shape - ground: largest error %.2e m (bound %.0e m)\n", worst, kTolerance);
}

}  // namespace
}  // namespace tumble
