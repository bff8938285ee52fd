// solve_constraint_space (solver/constraint_space.hpp) against the dense Schur complement
// J H⁻¹ Jᵀ formed explicitly: random SPD Hessians over a chain of bodies, random constraint rows
// between neighbours and to the world, penalties spanning six decades.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "solver/constraint_space.hpp"

namespace tumble {
namespace {

struct Problem {
  NewtonSystem system;
  CholmodSolver solver;
  std::vector<ConstraintRow> rows;
  Eigen::MatrixXd jacobian;  // dense, rows x 6·blocks
};

// A chain of `bodies` bodies (body 1 fixed, so it has no DOFs), each coupled to the next; per
// coupling `per_pair` random rows, and one row from body 0 to the world.
void make_problem(Problem& p, int bodies, int per_pair, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-3.0, 3.0);
  std::vector<int> blocks(static_cast<size_t>(bodies), -1);
  int count = 0;
  for (int b = 0; b < bodies; ++b)
    if (b != 1) blocks[static_cast<size_t>(b)] = count++;
  std::vector<std::pair<int, int>> couplings;
  for (int b = 0; b + 1 < bodies; ++b) couplings.emplace_back(b, b + 1);
  p.system.build(blocks, couplings);
  p.system.clear();
  // H: per body a random SPD 6x6 block scaled over decades, plus random PSD coupling blocks.
  for (int b = 0; b < bodies; ++b) {
    TermDerivatives t;
    t.bodies = {b, kWorld};
    const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(6, 6, [&] { return normal(rng); });
    t.hessian.topLeftCorner<6, 6>() =
        std::pow(10.0, decade(rng)) * (A * A.transpose() + Eigen::MatrixXd::Identity(6, 6));
    p.system.add(t);
  }
  for (int b = 0; b + 1 < bodies; ++b) {
    TermDerivatives t;
    t.bodies = {b, b + 1};
    const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(12, 3, [&] { return normal(rng); });
    t.hessian = A * A.transpose();
    p.system.add(t);
  }
  p.solver.set_pattern(p.system.pattern());
  ASSERT_TRUE(p.solver.factorize(p.system.hessian_values()));
  auto add_row = [&](int a, int b) {
    ConstraintRow row;
    row.bodies = {a, b};
    for (int i = 0; i < 12; ++i) row.gradient[i] = normal(rng);
    row.residual = 1e-3 * normal(rng);
    row.stiffness = std::pow(10.0, decade(rng));
    p.rows.push_back(row);
  };
  add_row(0, kWorld);
  for (int b = 0; b + 1 < bodies; ++b)
    for (int k = 0; k < per_pair; ++k) add_row(b, b + 1);
  p.jacobian = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p.rows.size()), 6 * count);
  for (size_t r = 0; r < p.rows.size(); ++r)
    for (int side = 0; side < 2; ++side) {
      const int block = p.system.dof_block(p.rows[r].bodies[static_cast<size_t>(side)]);
      if (block >= 0)
        p.jacobian.block<1, 6>(static_cast<Eigen::Index>(r), 6 * block) =
            p.rows[r].gradient.segment<6>(6 * side).transpose();
    }
}

TEST(ConstraintSpace, SolvesTheSchurComplementSystem) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Problem p;
    make_problem(p, 12, 2, seed);
    const Eigen::MatrixXd H = p.system.dense_hessian();
    const Eigen::MatrixXd S = p.jacobian * H.llt().solve(p.jacobian.transpose());
    Eigen::VectorXd c(static_cast<Eigen::Index>(p.rows.size()));
    for (size_t r = 0; r < p.rows.size(); ++r) c[static_cast<Eigen::Index>(r)] = p.rows[r].residual;
    const Eigen::VectorXd expected = S.ldlt().solve(c);
    ConstraintSpaceSettings settings;
    settings.relative = 1e-10;
    settings.absolute = 0.0;
    const ConstraintSpaceResult result =
        solve_constraint_space(p.rows, p.system, p.solver, settings);
    ASSERT_TRUE(result.ok);
    // The residual of (C1) is what the iteration controls; the step follows it through S⁻¹.
    EXPECT_LE((S * result.step - c).lpNorm<Eigen::Infinity>(), 1e-9 * c.lpNorm<Eigen::Infinity>())
        << "seed " << seed;
    EXPECT_LE((result.step - expected).norm(), 1e-6 * expected.norm()) << "seed " << seed;
    EXPECT_LT(result.iterations, 200);
  }
}

// The absolute floor: a residual already below it takes no iteration and no step.
TEST(ConstraintSpace, StopsAtTheAbsoluteFloor) {
  Problem p;
  make_problem(p, 6, 1, 9);
  for (ConstraintRow& row : p.rows) row.residual *= 1e-12;
  ConstraintSpaceSettings settings;
  settings.absolute = 1e-12;
  const ConstraintSpaceResult result = solve_constraint_space(p.rows, p.system, p.solver, settings);
  EXPECT_TRUE(result.ok);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_EQ(result.step.norm(), 0.0);
}

}  // namespace
}  // namespace tumble
