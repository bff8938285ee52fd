// The prox step for friction at its kink (solver/friction_kinks.hpp): the dual against its
// optimality conditions, and Newton with the prox step on friction problems whose solution sits
// at a kink, against the analytic solution (a body that must stick).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "solver/friction_kinks.hpp"
#include "tumble/solver/newton.hpp"

namespace tumble {
namespace {

// min ½ fᵀ W f - fᵀ b, |f_i| <= R_i is solved iff, with u = b - W f, each contact either sticks
// (|f_i| < R_i and u_i = 0) or slides (|f_i| = R_i and u_i = ν f_i, ν >= 0).
void expect_dual_optimal(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                         const std::vector<double>& bounds, const Eigen::VectorXd& f) {
  const Eigen::VectorXd u = b - W * f;
  const double scale = b.cwiseAbs().maxCoeff();
  for (size_t i = 0; i < bounds.size(); ++i) {
    const Eigen::Vector2d fi = f.segment<2>(2 * static_cast<Eigen::Index>(i));
    const Eigen::Vector2d ui = u.segment<2>(2 * static_cast<Eigen::Index>(i));
    const double R = bounds[i];
    EXPECT_LE(fi.norm(), R * (1.0 + 1e-12)) << "contact " << i;
    if (fi.norm() < R * (1.0 - 1e-9)) {
      EXPECT_LT(ui.norm(), 1e-9 * scale) << "sticking contact " << i;
    } else {
      const Eigen::Vector2d direction = fi / fi.norm();
      EXPECT_GT(ui.dot(direction), -1e-9 * scale) << "sliding contact " << i;
      EXPECT_LT(std::abs(ui.x() * direction.y() - ui.y() * direction.x()), 1e-9 * scale)
          << "sliding contact " << i << " slips along its force";
    }
  }
}

TEST(FrictionDual, SatisfiesItsOptimalityConditions) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-2.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const int m = 1 + trial % 6;
    // W = A Aᵀ + c I: with fewer columns than rows A Aᵀ is singular (redundant contacts), the
    // compliance c keeps it definite, as in the prox step.
    const int columns = trial % 2 == 0 ? 2 * m : std::max(1, m);
    const Eigen::MatrixXd A =
        Eigen::MatrixXd::NullaryExpr(2 * m, columns, [&] { return normal(rng); });
    const Eigen::MatrixXd W = A * A.transpose() + 1e-6 * Eigen::MatrixXd::Identity(2 * m, 2 * m);
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(2 * m, [&] { return normal(rng); });
    std::vector<double> bounds;
    for (int i = 0; i < m; ++i) bounds.push_back(std::pow(10.0, decade(rng)));
    const Eigen::VectorXd f = solve_friction_dual(W, b, bounds, Eigen::VectorXd::Zero(2 * m));
    expect_dual_optimal(W, b, bounds, f);
  }
}

constexpr double kTimeStep = 1.0 / 60.0;
constexpr double kGravity = 9.81;

// A body of mass m at the origin whose inertia predicts a displacement `drift` in one step.
InertiaTerm inertia(double mass, const Eigen::Vector3d& drift) {
  InertiaTerm term;
  term.body = 0;
  term.mass = mass;
  term.second_moment = 1e-3 * mass * Eigen::Matrix3d::Identity();
  term.predicted_position = drift;
  term.time_step = kTimeStep;
  return term;
}

// Friction between a point of body 0 and a surface of the world that itself moves by
// `surface_motion` during the step.
FrictionTerm friction(const Eigen::Vector3d& point, double mu, double normal_force,
                      const Eigen::Vector3d& surface_motion) {
  FrictionTerm term;
  term.a = {0, point};
  term.b = {kWorld, point};
  term.tangent.col(0) = Eigen::Vector3d::UnitX();
  term.tangent.col(1) = Eigen::Vector3d::UnitY();
  term.start_separation = -surface_motion;
  term.coefficient = mu;
  term.normal_force = normal_force;
  term.slip_distance = 1e-5 * kTimeStep;  // the default slip speed
  return term;
}

// Newton from the inertial prediction x̃ (as a step starts), where the slip is outside the
// smooth zone.
NewtonResult solve(const EnergyTerms& terms, Poses& poses) {
  poses[0].x = terms.inertia[0].predicted_position;
  NewtonSystem system;
  system.build({0}, {});
  CholmodSolver solver;
  NewtonSettings settings;
  settings.max_iterations = 50;
  return minimize(terms, settings, poses, system, solver);
}

// A light body at 0.5 m/s pressed between the ground and a heavy body sliding over it at 1 m/s: the
// heavy body's friction (μλ_top = 49.5 N) is below the ground's bound (50 N), so the light body
// sticks to the ground. Its inertia gives the Newton model a curvature of m/h² = 360 N/m against
// forces of 50 N: a plain Newton step overshoots zero slip by 0.14 m, 10⁶ times the smooth zone.
// Measured: 4 iterations with the prox step, 14 without (the line search halving towards the
// kink).
TEST(FrictionKinks, LightBodyBetweenHeavyOnesSticksToTheGround) {
  EnergyTerms terms;
  terms.inertia.push_back(inertia(0.1, Eigen::Vector3d(0.5 * kTimeStep, 0, 0)));
  terms.friction.push_back(friction(Eigen::Vector3d::Zero(), 0.5, 100.0, Eigen::Vector3d::Zero()));
  terms.friction.push_back(
      friction(Eigen::Vector3d::Zero(), 0.5, 99.0, Eigen::Vector3d(kTimeStep, 0.3 * kTimeStep, 0)));
  Poses poses(1);
  const NewtonResult result = solve(terms, poses);
  std::printf("light body: %d iterations (%d with the prox step), displacement %.3e m\n",
              result.iterations, result.prox_iterations, poses[0].x.norm());
  EXPECT_TRUE(result.converged);
  EXPECT_LE(result.iterations, 6);
  EXPECT_LT(poses[0].x.norm(), terms.friction[0].slip_distance);  // stuck to the ground
}

// A 2 kg box on the ground (μ = 0.5) sliding along x at `speed`, its contact point at `point`
// from the centre of mass.
EnergyTerms sliding_box(double speed, const Eigen::Vector3d& point) {
  const double mass = 2.0;
  EnergyTerms terms;
  terms.inertia.push_back(inertia(mass, Eigen::Vector3d(speed * kTimeStep, 0, 0)));
  terms.friction.push_back(friction(point, 0.5, mass * kGravity, Eigen::Vector3d::Zero()));
  return terms;
}

// A box sliding at 5 cm/s stops within one step when μ g h > v (0.08 m/s here); its contact
// point lies 0.1 m below the centre of mass, so the friction also turns it. Measured: 4
// iterations with the prox step, 11 without.
TEST(FrictionKinks, SlidingBoxStopsWithinTheStep) {
  const EnergyTerms terms = sliding_box(0.05, Eigen::Vector3d(0, 0, -0.1));
  Poses poses(1);
  const NewtonResult result = solve(terms, poses);
  const double slip = terms.friction[0].slip(poses).norm();
  std::printf("stopping box: %d iterations (%d with the prox step), slip %.3e m\n",
              result.iterations, result.prox_iterations, slip);
  EXPECT_TRUE(result.converged);
  EXPECT_LE(result.iterations, 6);
  EXPECT_LT(slip, terms.friction[0].slip_distance);
}

// Where the solution slides the prox step must not hold it: the same box at 0.5 m/s keeps
// sliding, and its centre of mass moves by the Coulomb impulse, h (v - μ g h) (the contact point's
// slip is along x, so the friction acts along -x with μλ throughout the step).
TEST(FrictionKinks, FastBoxKeepsSlidingWithTheCoulombImpulse) {
  const double speed = 0.5;
  const EnergyTerms terms = sliding_box(speed, Eigen::Vector3d::Zero());
  Poses poses(1);
  const NewtonResult result = solve(terms, poses);
  EXPECT_TRUE(result.converged);
  EXPECT_NEAR(poses[0].x.x(), kTimeStep * (speed - 0.5 * kGravity * kTimeStep), 1e-12);
}

}  // namespace
}  // namespace tumble
