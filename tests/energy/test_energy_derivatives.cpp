// Central finite-difference checks of every energy term's gradient and exact Hessian over the
// six DOFs (δx, w) of each body, at w = 0 (re-centred Newton) and at random w (fixed reference).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "derivative_check.hpp"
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
      term.start_length = 0.8 * length;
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

// Barrier and friction of a contact point, with both friction regimes (sticking |u| < ε and
// sliding |u| >= ε), between two bodies and against the ground.
TEST_P(EnergyDerivatives, ContactBarrierAndFriction) {
  for (int trial = 0; trial < 4; ++trial) {
    const Poses poses = random_poses(2, GetParam());
    ContactTerm term;
    term.a = {0, random_vector(0.2)};
    term.b = {1, random_vector(0.2)};
    term.normal = random_vector(1.0).normalized();
    term.barrier = {1e-2, 50.0};
    // Place the radius so that the current gap is inside (0, d̂).
    const double raw =
        term.normal.dot(attachment_position(poses, term.a) - attachment_position(poses, term.b));
    term.radius = raw - 4e-3;
    term.friction_a = {0, random_vector(0.2)};
    term.friction_b = {1, random_vector(0.2)};
    term.tangent = tangent_basis(term.normal);
    term.friction_coefficient = 0.6;
    term.normal_force = 3.0;
    const Eigen::Vector3d separation =
        attachment_position(poses, term.friction_a) - attachment_position(poses, term.friction_b);
    for (double slip : {0.3, 5.0}) {  // in units of ε
      term.slip_distance = 5e-2;      // several FD steps across the smoothing scale
      term.start_separation = separation - slip * term.slip_distance * term.tangent.col(0);
      check_derivatives(term, poses, 5e-6);
    }
    ContactTerm ground = term;
    ground.b = {kWorld, Eigen::Vector3d(0, 0, -1)};
    ground.friction_b = {kWorld, Eigen::Vector3d(0.1, 0.2, -1)};
    ground.radius = ground.normal.dot(attachment_position(poses, ground.a) - ground.b.point) - 7e-3;
    check_derivatives(ground, poses, 5e-6);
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
