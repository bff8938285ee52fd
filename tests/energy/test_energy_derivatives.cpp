// Central finite-difference checks of every energy term's gradient and exact Hessian over the
// six DOFs (δx, w) of each body, at w = 0 (re-centred Newton) and at random w (fixed reference).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "derivative_check.hpp"
#include "math/psd_projection.hpp"
#include "tumble/energy/energy_terms.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using namespace tumble::testing;

class EnergyDerivatives : public ::testing::TestWithParam<bool> {};  // param: at identity

TEST_P(EnergyDerivatives, Inertia) {
  for (int trial = 0; trial < 5; ++trial) {
    const Poses poses = random_poses(1, GetParam());
    const Eigen::Matrix3d B = Eigen::Matrix3d::Random();
    InertiaTerm term{0,
                     uniform(0.5, 2.0),
                     B * B.transpose() + 0.1 * Eigen::Matrix3d::Identity(),
                     random_vector(1.0),
                     random_rotation() + 0.1 * Eigen::Matrix3d::Random(),
                     0.1};
    check_derivatives(term, poses);
  }
}

TEST_P(EnergyDerivatives, Gravity) {
  const Poses poses = random_poses(1, GetParam());
  check_derivatives(GravityTerm{0, 2.0, Eigen::Vector3d(0.1, -0.3, -9.81)}, poses);
}

TEST_P(EnergyDerivatives, ForceAndTorque) {
  for (int trial = 0; trial < 5; ++trial) {
    const Poses poses = random_poses(1, GetParam());
    ForceTerm term{0, random_vector(0.5), random_vector(3.0), random_vector(2.0),
                   random_rotation()};
    check_derivatives(term, poses);
  }
}

TEST_P(EnergyDerivatives, SpringBetweenBodies) {
  for (int trial = 0; trial < 5; ++trial) {
    const Poses poses = random_poses(2, GetParam());
    SpringTerm term{{0, random_vector(0.3)}, {1, random_vector(0.3)}, 50.0, 0.0, 0.0, 0.0, 0.01};
    const double length = term.length(poses);
    // Stretched, compressed, and damped.
    for (double rest : {0.5 * length, 1.5 * length}) {
      term.rest_length = rest;
      term.damping = 0.0;
      check_derivatives(term, poses);
      term.damping = 3.0;
      term.data.start_length = 0.8 * length;
      check_derivatives(term, poses);
    }
  }
}

TEST_P(EnergyDerivatives, SpringToWorldPointAndZeroRestLength) {
  const Poses poses = random_poses(1, GetParam());
  SpringTerm to_world{
      {kWorld, Eigen::Vector3d(0.2, 0.1, 2.0)}, {0, random_vector(0.3)}, 20.0, 0.7, 1.5, 0.4, 0.01};
  check_derivatives(to_world, poses);
  SpringTerm zero_length{
      {0, random_vector(0.3)}, {kWorld, Eigen::Vector3d(1, 2, 3)}, 20.0, 0.0, 0.0, 0.0, 0.01};
  check_derivatives(zero_length, poses);
}

// A primitive distance as an energy term, for the derivative check.
struct DistanceTerm {
  PrimitiveDistance distance;
  std::array<int, 2> bodies;
  double value(const Poses& poses) const { return distance.value(poses, bodies); }
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const {
    TermDerivatives d = distance.derivatives(poses, bodies);
    if (kind == HessianKind::projected) d.hessian = project_psd<12>(d.hessian);
    return d;
  }
};

// Every distance kind with random attached vectors, between two bodies and with side b the world.
// A sample whose distance is below 0.05 (a point almost on the line, say, where the distance's
// curvature 1/d outgrows what central differences of step 1e-5 resolve) is drawn again.
std::vector<PrimitiveDistance> random_distances(const Poses& poses) {
  auto point = [](int side) { return AttachedVector{side, false, random_vector(0.3)}; };
  auto direction = [](int side, bool unit) {
    const Eigen::Vector3d d = random_vector(1.0);
    return AttachedVector{side, true, unit ? Eigen::Vector3d(d.normalized()) : d};
  };
  auto well_conditioned = [&](const PrimitiveDistance& d) {
    for (const std::array<int, 2> bodies : {std::array<int, 2>{0, 1}, {0, kWorld}, {kWorld, 1}})
      if (d.value(poses, bodies) < 0.05) return false;
    return true;
  };
  std::vector<PrimitiveDistance> out;
  auto add = [&](PairKind kind, auto draw) {
    PrimitiveDistance d;
    d.kind = kind;
    do {
      d.vectors = draw();
      d.sign = kind == PairKind::edge_edge && d.value(poses, {0, 1}) < 0.0 ? -1.0 : 1.0;
    } while (!well_conditioned(d));
    out.push_back(d);
  };
  using Vectors = std::array<AttachedVector, 4>;
  add(PairKind::point_point, [&] { return Vectors{point(0), point(1), {}, {}}; });
  for (int p_side : {0, 1}) {
    add(PairKind::point_edge, [&] {
      return Vectors{point(p_side), point(1 - p_side), direction(1 - p_side, true), {}};
    });
    add(PairKind::point_face, [&] {
      return Vectors{point(p_side), point(1 - p_side), direction(1 - p_side, true), {}};
    });
  }
  add(PairKind::edge_edge, [&] {
    return Vectors{point(0), direction(0, false), point(1), direction(1, false)};
  });
  return out;
}

TEST_P(EnergyDerivatives, PrimitiveDistances) {
  for (int trial = 0; trial < 3; ++trial) {
    const Poses poses = random_poses(2, GetParam());
    for (const PrimitiveDistance& d : random_distances(poses)) {
      SCOPED_TRACE(static_cast<int>(d.kind));
      check_derivatives(DistanceTerm{d, {0, 1}}, poses);
      check_derivatives(DistanceTerm{d, {0, kWorld}}, poses);
      check_derivatives(DistanceTerm{d, {kWorld, 1}}, poses);
    }
  }
}

// The barrier of a primitive pair (each kind), between two bodies and against the world, and
// friction in both regimes (sticking |u| < ε and sliding |u| >= ε).
TEST_P(EnergyDerivatives, ContactBarrierAndFriction) {
  for (int trial = 0; trial < 3; ++trial) {
    const Poses poses = random_poses(2, GetParam());
    for (const PrimitiveDistance& d : random_distances(poses)) {
      for (const std::array<int, 2> bodies : {std::array<int, 2>{0, 1}, {0, kWorld}}) {
        BarrierTerm term;
        term.bodies = bodies;
        term.distance = d;
        // Place the radius so that the current gap is inside (0, d̂), where central differences
        // of step 1e-5 resolve the barrier's curvature.
        term.barrier = {0.1, 50.0};
        term.radius = d.value(poses, bodies) - 0.04;
        check_derivatives(term, poses);
        // A pair found three times (PrimitivePair::multiplicity) is three times the barrier.
        BarrierTerm thrice = term;
        thrice.multiplicity = 3.0;
        check_derivatives(thrice, poses);
        const TermDerivatives once = term.derivatives(poses, HessianKind::exact);
        const TermDerivatives three = thrice.derivatives(poses, HessianKind::exact);
        EXPECT_NEAR(thrice.value(poses), 3.0 * term.value(poses), 1e-12 * thrice.value(poses));
        EXPECT_NEAR(thrice.normal_force(poses), 3.0 * term.normal_force(poses),
                    1e-12 * thrice.normal_force(poses));
        EXPECT_LE((three.gradient - 3.0 * once.gradient).norm(), 1e-12 * three.gradient.norm());
        EXPECT_LE((three.hessian - 3.0 * once.hessian).norm(), 1e-12 * three.hessian.norm());
      }
    }
    FrictionTerm friction;
    friction.a = {0, random_vector(0.2)};
    friction.b = {1, random_vector(0.2)};
    friction.tangent = tangent_basis(random_vector(1.0).normalized());
    friction.coefficient = 0.6;
    friction.normal_force = 3.0;
    const Eigen::Vector3d separation =
        attachment_position(poses, friction.a) - attachment_position(poses, friction.b);
    for (double slip : {0.3, 5.0}) {  // in units of ε
      friction.slip_distance = 5e-2;  // several FD steps across the smoothing scale
      friction.start_separation =
          separation - slip * friction.slip_distance * friction.tangent.col(0);
      check_derivatives(friction, poses);
      // The force on a's point is minus the gradient in a's position, b's the opposite.
      const TermDerivatives d = friction.derivatives(poses, HessianKind::exact);
      EXPECT_LE((friction.force(poses) + d.gradient.head<3>()).norm(), 1e-14 * d.gradient.norm());
      EXPECT_LE((friction.force(poses) - d.gradient.segment<3>(6)).norm(),
                1e-14 * d.gradient.norm());
      // The gradient alone (the re-lag's test, Simulation::relag_estimate) is the same.
      const TermDerivatives alone = friction.gradient(poses);
      EXPECT_EQ(alone.bodies, d.bodies);
      EXPECT_LE((alone.gradient - d.gradient).norm(), 1e-14 * d.gradient.norm());
      EXPECT_TRUE(alone.hessian.isZero(0.0));
      // The Hessian splits into the slip's curvature and D's curvature through the slip's
      // Jacobian (what the prox step's model keeps, and what Newton adds to it where it is
      // indefinite: newton.cpp), neither with a gradient; the second is positive semidefinite
      // (D is convex in u).
      const TermDerivatives kinematic = friction.slip_curvature(poses, HessianKind::exact);
      const TermDerivatives in_slip = friction.slip_hessian(poses);
      EXPECT_EQ(in_slip.bodies, d.bodies);
      EXPECT_TRUE(in_slip.gradient.isZero(0.0));
      EXPECT_LE((kinematic.hessian + in_slip.hessian - d.hessian).norm(), 1e-12 * d.hessian.norm());
      EXPECT_GT(in_slip.hessian.norm(), 1e-3 * d.hessian.norm());
      using Hessian = Eigen::Matrix<double, 12, 12>;
      const double lowest =
          Eigen::SelfAdjointEigenSolver<Hessian>(in_slip.hessian).eigenvalues().minCoeff();
      EXPECT_GE(lowest, -1e-12 * in_slip.hessian.norm());
    }
    FrictionTerm to_ground = friction;
    to_ground.b = {kWorld, Eigen::Vector3d(0.1, 0.2, -1)};
    check_derivatives(to_ground, poses);
    FrictionTerm from_ground = to_ground;  // the world on side a: b's force is -force()
    std::swap(from_ground.a, from_ground.b);
    const TermDerivatives g = from_ground.derivatives(poses, HessianKind::exact);
    EXPECT_LE((from_ground.force(poses) - g.gradient.segment<3>(6)).norm(),
              1e-14 * g.gradient.norm());
    EXPECT_LE((from_ground.gradient(poses).gradient - g.gradient).norm(),
              1e-14 * g.gradient.norm());
  }
}

// An edge–edge pair inside the mollifier's band: m(x) b(d) with x = |R_a e_a × R_b e_b|², the
// edges nearly parallel (x a fraction of ε_x), between two bodies and against a fixed edge.
TEST_P(EnergyDerivatives, MollifiedEdgeEdgeBarrier) {
  for (int trial = 0; trial < 4; ++trial) {
    const Poses poses = random_poses(2, GetParam());
    // World edges at a fifth of the band's angle, expressed in each body's frame.
    const Eigen::Vector3d u = random_vector(1.0).normalized() * 0.3;
    const double angle = 0.2 * std::asin(std::sqrt(kMollifierFraction));
    const Eigen::Vector3d v =
        Eigen::AngleAxisd(angle, u.unitOrthogonal()) * Eigen::Vector3d(u.normalized() * 0.2);
    for (const std::array<int, 2> bodies : {std::array<int, 2>{0, 1}, {0, kWorld}}) {
      BarrierTerm term;
      term.bodies = bodies;
      term.distance.kind = PairKind::edge_edge;
      // The closest points of the two lines 0.05 apart along their common normal, as in contact
      // (a far-off point would make the distance of nearly parallel lines ill-conditioned).
      const Eigen::Vector3d pa = poses[0].x + random_vector(0.3);
      const Eigen::Vector3d pb = pa - 0.05 * u.cross(v).normalized();
      auto local = [&](int body, const Eigen::Vector3d& world, bool direction) {
        if (body == kWorld) return world;
        const BodyPose& pose = poses[static_cast<size_t>(body)];
        return Eigen::Vector3d(pose.rotation().transpose() *
                               (direction ? world : Eigen::Vector3d(world - pose.x)));
      };
      term.distance.vectors = {AttachedVector{0, false, local(0, pa, false)},
                               AttachedVector{0, true, local(0, u, true)},
                               AttachedVector{1, false, local(bodies[1], pb, false)},
                               AttachedVector{1, true, local(bodies[1], v, true)}};
      term.edge_a = term.distance.vectors[1].local;
      term.edge_b = term.distance.vectors[3].local;
      term.mollifier_threshold = kMollifierFraction * u.squaredNorm() * v.squaredNorm();
      term.barrier = {0.1, 50.0};
      term.radius = term.distance.value(poses, bodies) - 0.04;
      ASSERT_LT(u.cross(v).squaredNorm(), term.mollifier_threshold);
      check_derivatives(term, poses);
    }
  }
}

// b(d) = -κ (d - d̂)² ln(d/d̂): C² at d̂, infinite at 0, derivatives against central differences.
TEST(ContactBarrier, ValueAndDerivatives) {
  const BarrierParameters p{1e-3, 7.0};
  EXPECT_EQ(log_barrier(1e-3, p), 0.0);
  EXPECT_EQ(log_barrier(2e-3, p), 0.0);
  EXPECT_TRUE(std::isinf(log_barrier(0.0, p)));
  EXPECT_TRUE(std::isinf(log_barrier(-1e-6, p)));
  EXPECT_NEAR(log_barrier_derivative(1e-3 - 1e-12, p), 0.0, 1e-10);
  EXPECT_NEAR(log_barrier_second_derivative(1e-3 - 1e-12, p), 0.0, 1e-6);
  for (double d : {1e-6, 1e-5, 3e-4, 9e-4}) {
    // The closed form itself (not only its derivatives' consistency).
    const double s = d - 1e-3;
    EXPECT_NEAR(log_barrier(d, p), -7.0 * s * s * std::log(d / 1e-3),
                1e-14 * std::abs(log_barrier(d, p)));
    const double h = 1e-4 * d;
    EXPECT_NEAR(log_barrier_derivative(d, p),
                (log_barrier(d + h, p) - log_barrier(d - h, p)) / (2 * h),
                1e-6 * std::abs(log_barrier_derivative(d, p)));
    EXPECT_NEAR(log_barrier_second_derivative(d, p),
                (log_barrier_derivative(d + h, p) - log_barrier_derivative(d - h, p)) / (2 * h),
                1e-6 * std::abs(log_barrier_second_derivative(d, p)));
    EXPECT_GT(log_barrier_second_derivative(d, p), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(AtIdentityAndAway, EnergyDerivatives, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& param) {
                           return param.param ? "AtIdentity" : "RandomOmega";
                         });

// The projected Hessian is PSD and equals the exact one where the exact one is PSD.
TEST(EnergyProjection, ProjectedHessianIsPositiveSemiDefinite) {
  const Poses poses = random_poses(2, true);
  SpringTerm term{{0, random_vector(0.3)}, {1, random_vector(0.3)}, 50.0, 0.0, 0.0, 0.0, 0.01};
  term.rest_length = 2.0 * term.length(poses);  // compressed: the exact Hessian is indefinite
  const TermDerivatives exact = term.derivatives(poses, HessianKind::exact);
  const TermDerivatives projected = term.derivatives(poses, HessianKind::projected);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> exact_eigen(exact.hessian);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> projected_eigen(projected.hessian);
  EXPECT_LT(exact_eigen.eigenvalues().minCoeff(), -1e-3);
  EXPECT_GT(projected_eigen.eigenvalues().minCoeff(), -1e-9);
  EXPECT_EQ(exact.gradient, projected.gradient);

  GravityTerm gravity{0, 1.0, Eigen::Vector3d(0, 0, -9.81)};
  EXPECT_EQ(gravity.derivatives(poses, HessianKind::exact).hessian,
            gravity.derivatives(poses, HessianKind::projected).hessian);
}

}  // namespace
}  // namespace tumble
