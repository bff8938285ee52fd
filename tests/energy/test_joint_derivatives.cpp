// Central finite-difference checks of every joint term's gradient and exact Hessian over the six
// DOFs (δx, w) of each body, at w = 0 (re-centred Newton) and at random w (fixed reference), with
// non-zero multipliers so that every part of the energies (J1)-(J6) is exercised.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <tuple>

#include "derivative_check.hpp"
#include "tumble/energy/energy_terms.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using namespace tumble::testing;

JointAnchor random_anchor(int body) {
  return {body, random_vector(body == kWorld ? 1.0 : 0.4), random_rotation()};
}

class JointDerivatives : public ::testing::TestWithParam<bool> {};  // param: at identity

TEST_P(JointDerivatives, Constraints) {
  for (JointType type : {JointType::ball, JointType::hinge, JointType::slider, JointType::fixed}) {
    for (int trial = 0; trial < 3; ++trial) {
      const Poses poses = random_poses(2, GetParam());
      JointConstraintTerm term;
      term.type = type;
      term.a = random_anchor(0);
      term.b = random_anchor(trial == 2 ? kWorld : 1);
      term.data.linear_stiffness = 40.0;
      term.data.angular_stiffness = 7.0;
      term.data.multipliers = Eigen::Matrix<double, 6, 1>::Random() * 5.0;
      for (int i = term.count(); i < 6; ++i) term.data.multipliers[i] = 0.0;
      check_derivatives(term, poses);
      JointConstraintTerm world_first = term;  // the world on side a
      world_first.a = random_anchor(kWorld);
      world_first.b = random_anchor(0);
      check_derivatives(world_first, poses);
    }
  }
}

// A coordinate and the step-start value it is unwrapped about.
struct RandomCoordinate {
  JointCoordinate c;
  double reference = 0.0;
};

RandomCoordinate random_coordinate(JointType type, bool to_world) {
  RandomCoordinate out;
  out.c.type = type;
  out.c.a = random_anchor(0);
  out.c.b = random_anchor(to_world ? kWorld : 1);
  out.reference = uniform(-3.0, 3.0);
  return out;
}

TEST_P(JointDerivatives, Coordinates) {
  for (JointType type : {JointType::hinge, JointType::slider}) {
    for (bool to_world : {false, true}) {
      const Poses poses = random_poses(2, GetParam());
      const auto [c, reference] = random_coordinate(type, to_world);
      // The coordinate itself (as a unit spring with its target at 0 and no damping, the
      // derivatives are those of ½ q²) and the value/evaluate agreement.
      EXPECT_NEAR(c.value(poses, reference), c.evaluate(poses, reference).value, 1e-14);
      JointSpringTerm spring{c, 3.0, 0.0, 0.0, {reference, 0.01}};
      check_derivatives(spring, poses);
    }
  }
}

TEST_P(JointDerivatives, LimitsMotorsDrives) {
  for (JointType type : {JointType::hinge, JointType::slider}) {
    for (bool to_world : {false, true}) {
      const Poses poses = random_poses(2, GetParam());
      const auto [c, reference] = random_coordinate(type, to_world);
      const double q = c.value(poses, reference);
      // Limit: below the lower bound, above the upper one, and inside with a multiplier that
      // keeps the penalty active.
      for (const auto& [lower, upper, mu] :
           {std::tuple{q + 0.2, q + 1.0, 0.0}, std::tuple{q - 1.0, q - 0.2, 0.5},
            std::tuple{q - 0.1, q + 0.1, 3.0}}) {
        JointLimitTerm limit{c, lower, upper, {reference, 25.0, mu, mu}};
        check_derivatives(limit, poses);
      }
      // Motor: slipping (|y| > ε) and sticking (|y| < ε), both signs.
      for (double y_over_eps : {-3.0, -0.4, 0.3, 4.0}) {
        const double eps = 0.05, h = 0.01;
        JointMotorTerm motor{c, 0.0, 2.0, {reference, eps, h}};
        motor.speed = (q - reference - y_over_eps * eps) / h;
        check_derivatives(motor, poses);
      }
      JointSpringTerm drive{c, 5.0, q + 0.3, 2.0, {reference, 0.01}};
      check_derivatives(drive, poses);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AtIdentityAndRandomW, JointDerivatives, ::testing::Bool());

// The residuals vanish when the frames agree, and the angular residuals are first-order angles:
// a relative turn by a small θ about a constrained axis gives |c| = sin θ.
TEST(JointResiduals, VanishWhenAlignedAndMeasureAngles) {
  Poses poses(2);
  poses[0].x = Eigen::Vector3d(0.1, 0.2, 0.3);
  poses[0].R0 = random_rotation();
  poses[1].x = Eigen::Vector3d(-0.4, 0.5, 0.2);
  poses[1].R0 = random_rotation();
  const Eigen::Vector3d world_anchor(0.3, -0.1, 0.7);
  const Eigen::Matrix3d world_frame = random_rotation();
  JointConstraintTerm term;
  for (JointType type : {JointType::ball, JointType::hinge, JointType::slider, JointType::fixed}) {
    term.type = type;
    term.a = {0, poses[0].R0.transpose() * (world_anchor - poses[0].x),
              poses[0].R0.transpose() * world_frame};
    term.b = {1, poses[1].R0.transpose() * (world_anchor - poses[1].x),
              poses[1].R0.transpose() * world_frame};
    EXPECT_LT(term.residuals(poses).cwiseAbs().maxCoeff(), 1e-14);
    // Turn body b by θ about the anchor frame's x axis: the hinge allows it about z only.
    const double theta = 1e-4;
    Poses turned = poses;
    const Eigen::Matrix3d turn = so3::exp(theta * world_frame.col(0));
    turned[1].R0 = turn * poses[1].R0;
    turned[1].x = world_anchor + turn * (poses[1].x - world_anchor);
    const double expected = type == JointType::ball ? 0.0 : std::sin(theta);
    EXPECT_NEAR(term.error(turned, 1.0), expected, 1e-12);
  }
}

}  // namespace
}  // namespace tumble
