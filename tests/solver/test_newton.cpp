// The Newton direction limited by the gaps of the pairs it would close (gap_limited_direction,
// solver/newton.hpp), against the closed form of its quadratic program and against the true gaps
// of a turning body; the line search's expansion of a step whose modified Hessian overstated the
// curvature, against the force balance of the solution.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "solver/friction_kinks.hpp"
#include "tumble/energy/inertia.hpp"
#include "tumble/energy/spring.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {
namespace {

// One body (block 0) whose points `offsets` (shape frame, from the centre of mass) keep gaps to
// the plane z = 0: gap_i = z of x + R r_i.
class PointsAbovePlane final : public ConfigurationTerms {
 public:
  explicit PointsAbovePlane(std::vector<Eigen::Vector3d> offsets) : offsets_(std::move(offsets)) {}

  double gap(const Poses& poses, size_t i) const {
    return (poses[0].x + poses[0].rotation() * offsets_[i]).z();
  }
  void update(const Poses&, NewtonSystem&) override {}
  void add_derivatives(const Poses&, HessianKind, NewtonSystem&) const override {}
  double value(const Poses&) const override { return 0.0; }
  void step_bounds(const Poses&, const Poses&, std::vector<double>&) override {}
  bool admissible(const Poses&) const override { return true; }
  void gap_rows(const Poses& from, const Poses&, std::vector<GapRow>& rows) override {
    rows.clear();
    for (size_t i = 0; i < offsets_.size(); ++i) {
      GapRow row;
      row.bodies = {0, kWorld};
      row.gap = gap(from, i);
      // d/dw of e_zᵀ exp(w) R0 r at w = 0 is (R r) × e_z.
      const Eigen::Vector3d p = from[0].rotation() * offsets_[i];
      row.gradient.segment<3>(0) = Eigen::Vector3d::UnitZ();
      row.gradient.segment<3>(3) = p.cross(Eigen::Vector3d::UnitZ());
      rows.push_back(row);
    }
  }
  void row_gaps(const Poses& poses, std::vector<double>& gaps) const override {
    gaps.clear();
    for (size_t i = 0; i < offsets_.size(); ++i) gaps.push_back(gap(poses, i));
  }
  double collision_seconds() const override { return 0.0; }

 private:
  std::vector<Eigen::Vector3d> offsets_;
};

// The system H d = -g for one body, factorised.
struct OneBody {
  NewtonSystem system;
  CholmodSolver solver;
  Eigen::Matrix<double, 6, 6> H;
  Eigen::Matrix<double, 6, 1> g;

  OneBody(const Eigen::Matrix<double, 6, 6>& hessian, const Eigen::Matrix<double, 6, 1>& gradient)
      : H(hessian), g(gradient) {
    system.build({0}, {});
    TermDerivatives term;
    term.bodies = {0, kWorld};
    term.hessian.topLeftCorner<6, 6>() = H;
    term.gradient.head<6>() = g;
    system.add(term);
    solver.set_pattern(system.pattern());
    EXPECT_TRUE(solver.factorize(system.hessian_values()));
  }
  Eigen::VectorXd newton_direction() { return solver.solve(-system.gradient()); }
};

Poses at_height(double z) {
  Poses poses(1);
  poses[0].x = Eigen::Vector3d(0, 0, z);
  return poses;
}

// M Mᵀ + I for a random M (fixed seed): symmetric positive definite, coupling every DOF.
Eigen::Matrix<double, 6, 6> random_spd(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::Matrix<double, 6, 6> M;
  for (int i = 0; i < 36; ++i) M.data()[i] = normal(rng);
  return M * M.transpose() + Eigen::Matrix<double, 6, 6>::Identity();
}

// A translation towards the plane: one active row, so d' is the closed form of the equality-
// constrained program, d' = d + λ H⁻¹a with a·d' = -(1 - τ) gap, on a random SPD H.
TEST(GapLimitedDirection, OneRowIsTheClosedFormOfItsQuadraticProgram) {
  const Eigen::Matrix<double, 6, 6> H = random_spd(7);
  Eigen::Matrix<double, 6, 1> g;
  g << 0.1, -0.2, 5.0, 0.0, 0.0, 0.0;
  OneBody body(H, g);
  PointsAbovePlane terms({Eigen::Vector3d::Zero()});
  const double gap = 0.01;
  const Poses poses = at_height(gap);
  const Eigen::VectorXd d = body.newton_direction();
  ASSERT_LT(gap + d(2), kKeptGapFraction * gap) << "the plain direction must close the gap";
  Eigen::VectorXd limited = d;
  ASSERT_TRUE(gap_limited_direction(terms, poses, body.system, body.solver, limited));
  Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
  a(2) = 1.0;
  const Eigen::Matrix<double, 6, 1> Hinv_a = H.ldlt().solve(a);
  const double lambda = (-(1.0 - kKeptGapFraction) * gap - a.dot(d)) / a.dot(Hinv_a);
  const Eigen::VectorXd expected = d + lambda * Hinv_a;
  std::printf("one row: λ = %.6g, |d' - closed form| = %.3g\n", lambda,
              (limited - expected).norm());
  EXPECT_GT(lambda, 0.0);
  EXPECT_LT((limited - expected).norm(), 1e-12 * expected.norm());
  EXPECT_NEAR(gap + limited(2), kKeptGapFraction * gap, 1e-14);
  EXPECT_LT(body.system.gradient().dot(limited), 0.0) << "a descent direction";
}

// A body asked to turn by 0.5 rad about y, its point r = (0.1, 0, 0.1) m from the centre 0.1 mm
// above the plane: the point's height is z + 0.1 (cos θ - sin θ), which the linear gap
// 0.1 mm + 0.1 (δz/0.1 - θ) overestimates by about 0.1 θ²/2, more than the gap itself. Only
// with the correction does the true gap at the end of the step keep τ of its value.
TEST(GapLimitedDirection, ATurnKeepsTheTrueGapOfItsPoint) {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Identity();
  H.bottomRightCorner<3, 3>() *= 1e-2;  // light in rotation
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  g(4) = -0.5e-2;  // d = +0.5 rad about y: lowers the point at +x
  OneBody body(H, g);
  const double gap = 1e-4;
  const Eigen::Vector3d r(0.1, 0, 0.1);
  PointsAbovePlane terms({r});
  const Poses poses = at_height(gap - r.z());
  Eigen::VectorXd d = body.newton_direction();
  Poses trial = poses;
  trial[0].omega = d.segment<3>(3);
  std::printf("plain direction: turn %.3f rad, end gap %.3e m\n", d(4), terms.gap(trial, 0));
  ASSERT_LT(terms.gap(trial, 0), 0.0);
  ASSERT_TRUE(gap_limited_direction(terms, poses, body.system, body.solver, d));
  trial[0].x = poses[0].x + d.segment<3>(0);
  trial[0].omega = d.segment<3>(3);
  const double end_gap = terms.gap(trial, 0);
  const double linear = gap + d(2) + r.cross(Eigen::Vector3d::UnitZ()).dot(d.segment<3>(3));
  std::printf("limited direction: turn %.3e rad, lift %.3e m, end gap %.4e m (linear %.4e m)\n",
              d(4), d(2), end_gap, linear);
  EXPECT_GT(linear - end_gap, 10.0 * gap) << "the turn's curvature matters here";
  EXPECT_GE(end_gap, 0.99 * kKeptGapFraction * gap);
  EXPECT_GT(d(4), 0.0) << "still turns the way the model asks";
  EXPECT_LT(body.system.gradient().dot(d), 0.0) << "a descent direction";
}

// A direction that keeps every gap above τ of its value is left alone.
TEST(GapLimitedDirection, AClearDirectionIsUnchanged) {
  Eigen::Matrix<double, 6, 1> g;
  g << 1.0, 0.5, -0.3, 0.01, 0.02, 0.0;  // moves up and sideways
  OneBody body(Eigen::Matrix<double, 6, 6>::Identity(), g);
  PointsAbovePlane terms({Eigen::Vector3d(0.05, 0.05, -0.05)});
  const Poses poses = at_height(0.06);
  const Eigen::VectorXd d = body.newton_direction();
  Eigen::VectorXd limited = d;
  EXPECT_FALSE(gap_limited_direction(terms, poses, body.system, body.solver, limited));
  EXPECT_EQ(limited, d);
}

// With a prox step (a sliding contact that the system leaves out, solver/friction_kinks.hpp) the
// limited direction minimises the whole model, the contact's Coulomb term included:
//     min ½ dᵀ H d + gᵀ d + h(u + J d)  subject to  gap + a·d >= τ gap,
// h the contact's Huber-smoothed Coulomb term (bound R, compliance c: h'(v) = v / c for
// |v| <= R c, else R v / |v|). Checked through the problem's optimality conditions at the
// returned d': H d' + g + Jᵀ h'(u + J d') = λ a with λ >= 0 and the constraint active. H couples
// the contact's slip with the gap (random SPD), so the prox step's force, solved without the
// constraint, is not the one at the solution: adding the gap's correction alone leaves a residual.
TEST(GapLimitedDirection, WithAProxStepSolvesTheFrictionWithTheGap) {
  const Eigen::Matrix<double, 6, 6> H = random_spd(11);
  Eigen::Matrix<double, 6, 1> g;
  g << 2.0, -1.0, 5.0, 0.3, -0.2, 0.1;
  OneBody body(H, g);
  PointsAbovePlane terms({Eigen::Vector3d::Zero()});
  const double gap = 0.01;
  const Poses poses = at_height(gap);
  // The contact: slip along x and y of the body's translation, sliding at u.
  Eigen::Matrix<double, 2, 6> J = Eigen::Matrix<double, 2, 6>::Zero();
  J(0, 0) = 1.0;
  J(1, 1) = 1.0;
  const Eigen::Vector2d u(0.02, -0.01);
  const double R = 1.5, c = 1e-6;
  ProxContacts prox;
  for (int row = 0; row < 2; ++row) {
    ConstraintRow r;
    r.blocks = {0, -1};
    r.values.head<6>() = J.row(row).transpose();
    prox.rows.push_back(r);
  }
  prox.bounds = {R};
  prox.compliances = {c};
  prox.slips = u;
  // The prox step without the constraint: d = d0 - H⁻¹ Jᵀ f, f from the friction dual.
  const Eigen::Matrix<double, 6, 1> d0 = -H.ldlt().solve(g);
  const Eigen::Matrix<double, 6, 2> Y = H.ldlt().solve(J.transpose());
  const Eigen::MatrixXd W = J * Y + c * Eigen::Matrix2d::Identity();
  prox.forces = solve_friction_dual(W, u + J * d0, {R}, R * u.normalized());
  const Eigen::VectorXd d = d0 - Y * prox.forces;
  ASSERT_LT(gap + d(2), kKeptGapFraction * gap) << "the prox step must close the gap";
  Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
  a(2) = 1.0;
  // The residual of the optimality conditions at d' (after the best λ >= 0).
  auto residual = [&](const Eigen::VectorXd& limited, double* lambda) {
    const Eigen::Vector2d v = u + J * limited;
    const Eigen::Vector2d force =
        v.norm() <= R * c ? Eigen::Vector2d(v / c) : Eigen::Vector2d(R * v.normalized());
    const Eigen::Matrix<double, 6, 1> r = H * limited + g + J.transpose() * force;
    *lambda = r.dot(a);
    return (r - *lambda * a).norm() / g.norm();
  };
  Eigen::VectorXd joint = d, separate = d;
  ASSERT_TRUE(gap_limited_direction(terms, poses, body.system, body.solver, joint, &prox));
  ASSERT_TRUE(gap_limited_direction(terms, poses, body.system, body.solver, separate));
  double lambda = 0.0, lambda_separate = 0.0;
  const double joint_residual = residual(joint, &lambda);
  const double separate_residual = residual(separate, &lambda_separate);
  std::printf("joint dual: residual %.3g, λ = %.6g; gap's correction alone: residual %.3g\n",
              joint_residual, lambda, separate_residual);
  EXPECT_LT(joint_residual, 1e-9);
  EXPECT_GT(lambda, 0.0);
  EXPECT_NEAR(gap + joint(2), kKeptGapFraction * gap, 1e-12);
  EXPECT_GT(separate_residual, 1e-3) << "the case must need the joint dual";
  const Eigen::Vector2d v = u + J * joint;
  const double slope = g.dot(joint) + R * u.normalized().dot(J * joint);  // E's, h' at u
  EXPECT_LT(slope, 0.0) << "a descent direction (v = " << v.transpose() << ")";
}

// Springs from world anchors at x ± (a, 0, 0) to a body's centre, both of rest length `rest`.
void add_spring_pair(EnergyTerms& terms, int body, const Eigen::Vector3d& x, double a,
                     double stiffness, double rest, double time_step) {
  for (const double side : {-a, a}) {
    SpringTerm spring;
    spring.a = {kWorld, x + Eigen::Vector3d(side, 0.0, 0.0)};
    spring.b = {body, Eigen::Vector3d::Zero()};
    spring.stiffness = stiffness;
    spring.rest_length = rest;
    spring.data.start_length = a;
    spring.data.time_step = time_step;
    terms.springs.push_back(spring);
  }
}

// A light body (10 g, h = 1/60: inertia m/h² = 36 N/m) between two springs from anchors 0.1 m
// away on either side, compressed to 1/1.175 of their rest length (k = 100 N/m), and predicted
// 0.1 mm off their axis: across the axis the springs' curvature 2k (1 - L/a) = -35 N/m nearly
// cancels the inertia, so the true curvature is 1 N/m. A second body sits on the saddle of two
// springs compressed to half their length (k = 30 N/m, -60 N/m across), where nothing moves it
// (its gradient is zero) but its exact Hessian stays indefinite, so every iteration takes the
// projected Hessian, which drops every spring's negative curvature: the first body's model
// curvature is then 36 N/m, 36 times the true one, and each step goes 1/36 of the way to the
// solution (y = 3.2 mm; 3.6 mm to first order). The line search doubles such steps while the energy
// falls (kMaxExpansion). The solution must balance inertia and spring force. Measured: 2
// iterations, both expanded; without the expansion, not converged in 100 (y = 3.127 of 3.211 mm,
// each step 0.97 of the last).
TEST(LineSearch, ExpandsStepsOfAHessianThatOverstatesTheCurvature) {
  constexpr double kStep = 1.0 / 60.0, kMass = 0.01, kAnchor = 0.1, kRest = 1.175 * kAnchor;
  constexpr double kStiffness = 100.0;
  EnergyTerms terms;
  Poses poses(2);
  const std::array<Eigen::Vector3d, 2> predicted = {Eigen::Vector3d(0.0, 1e-4, 0.0),
                                                    Eigen::Vector3d(0.0, 0.0, 1.0)};
  for (int body = 0; body < 2; ++body) {
    InertiaTerm inertia;
    inertia.body = body;
    inertia.mass = kMass;
    inertia.second_moment = 1e-6 * Eigen::Matrix3d::Identity();
    inertia.predicted_position = predicted[static_cast<size_t>(body)];
    inertia.time_step = kStep;
    terms.inertia.push_back(inertia);
    poses[static_cast<size_t>(body)].x = inertia.predicted_position;
  }
  add_spring_pair(terms, 0, Eigen::Vector3d::Zero(), kAnchor, kStiffness, kRest, kStep);
  add_spring_pair(terms, 1, predicted[1], kAnchor, 30.0, 2.0 * kAnchor, kStep);
  NewtonSystem system;
  system.build({0, 1}, {});
  CholmodSolver solver;
  NewtonSettings settings;
  settings.max_iterations = 100;
  settings.tolerance = 1e-7;  // above the steps whose energy decrease rounding hides
  const NewtonResult result = minimize(terms, settings, poses, system, solver);
  const Eigen::Vector3d x = poses[0].x;
  Eigen::Vector3d balance = kMass / (kStep * kStep) * (x - predicted[0]);
  for (const double side : {-kAnchor, kAnchor}) {
    const Eigen::Vector3d r = x - Eigen::Vector3d(side, 0.0, 0.0);
    balance += kStiffness * (r.norm() - kRest) * r.normalized();
  }
  std::printf(
      "springs: %d iterations, %d projected, %d expanded; y = %.6e m, force balance "
      "%.2e N\n",
      result.iterations, result.projected_iterations, result.expanded_iterations, x.y(),
      balance.norm());
  ASSERT_TRUE(result.converged);
  EXPECT_LT(balance.norm(), 1e-5);  // 1 N/m times the tolerance's 1e-7 m, with a margin
  EXPECT_GT(x.y(), 3.0e-3);         // 36 times the predicted offset, to first order
  EXPECT_EQ(result.projected_iterations, result.iterations);
  EXPECT_GT(result.expanded_iterations, 0);
  EXPECT_LE(result.iterations, 20);
}

// Newton stops on its error estimate (newton.cpp, kQuadraticContraction): a body between two
// stiff springs, predicted 2 to 15 cm off their axis, whose exact Hessian stays positive definite,
// so every step is a full Newton step and converges quadratically. Where a solve stops after a
// step still above the tolerance (the step before it contracted by θ <= 0.1 and θ/(1 - θ) of it
// is below a tenth of the tolerance: offsets 2, 10 and 15 cm, whose last steps were 2.9e-9,
// 1.0e-9 and 1.5e-9; at 5 cm a step falls below the tolerance first), the iterate it returns is
// within that tenth of the solution, found by solving on to a tolerance of 1e-15 (measured: at
// most 1.2e-17).
TEST(NewtonStop, TheErrorEstimateLeavesLessThanATenthOfTheTolerance) {
  int estimated = 0;
  for (const double offset : {0.02, 0.05, 0.1, 0.15}) {
    constexpr double kStep = 0.01, kMass = 1.0, kAnchor = 0.1, kStiffness = 1e4;
    EnergyTerms terms;
    Poses poses(1);
    InertiaTerm inertia;
    inertia.body = 0;
    inertia.mass = kMass;
    inertia.second_moment = 1e-3 * Eigen::Matrix3d::Identity();
    inertia.predicted_position = Eigen::Vector3d(0.01, offset, 0.0);
    inertia.time_step = kStep;
    terms.inertia.push_back(inertia);
    poses[0].x = inertia.predicted_position;
    add_spring_pair(terms, 0, Eigen::Vector3d::Zero(), kAnchor, kStiffness, 0.5 * kAnchor, kStep);
    NewtonSystem system;
    system.build({0}, {});
    CholmodSolver solver;
    NewtonSettings settings;
    settings.tolerance = 1e-9;
    const NewtonResult result = minimize(terms, settings, poses, system, solver);
    ASSERT_TRUE(result.converged);
    std::printf("offset %.2f: %d iterations, steps", offset, result.iterations);
    for (double size : result.step_sizes) std::printf(" %.2g", size);
    EXPECT_EQ(result.projected_iterations, 0);
    if (result.estimated_stops == 1) {
      ++estimated;
      EXPECT_GT(result.step_sizes.back(), settings.tolerance) << "offset " << offset;
    } else {
      EXPECT_LE(result.step_sizes.back(), settings.tolerance) << "offset " << offset;
    }
    Poses solution = poses;
    settings.tolerance = 1e-15;
    ASSERT_TRUE(minimize(terms, settings, solution, system, solver).converged);
    const double error = (poses[0].x - solution[0].x).norm() / settings.length_scale;
    std::printf("; error left %.2g\n", error);
    EXPECT_LT(error, 0.1 * 1e-9) << "offset " << offset;
  }
  EXPECT_GE(estimated, 2);
}

}  // namespace
}  // namespace tumble
