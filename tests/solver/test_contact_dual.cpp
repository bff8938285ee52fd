// The contact dual (solver/contact_dual.hpp) with gap rows and friction contacts together,
// against its optimality conditions on random Delassus matrices.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "solver/contact_dual.hpp"

namespace tumble {
namespace {

// A random dual: `gaps` gap rows and `contacts` friction contacts interleaved, W = A Aᵀ + εI with
// A of `columns` columns (fewer than the rows: linearly dependent rows, W nearly singular, as
// with several primitive pairs between the same two bodies).
struct RandomDual {
  Eigen::MatrixXd W;
  Eigen::VectorXd b;
  std::vector<DualBlock> blocks;
};

RandomDual random_dual(std::mt19937_64& rng, int gaps, int contacts, int missing_columns) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-2.0, 1.0);
  const int n = gaps + 2 * contacts;
  const int columns = std::max(1, n - missing_columns);
  RandomDual dual;
  const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(n, columns, [&] { return normal(rng); });
  dual.W = A * A.transpose() + 1e-6 * Eigen::MatrixXd::Identity(n, n);
  dual.b = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  int row = 0;
  for (int k = 0; k < std::max(gaps, contacts); ++k) {
    if (k < gaps) dual.blocks.push_back({row++, -1.0, 1.0});
    if (k < contacts) {
      dual.blocks.push_back({row, std::pow(10.0, decade(rng)), 1.0});
      row += 2;
    }
  }
  return dual;
}

struct Counts {
  int active_gaps = 0, sliding = 0, sticking = 0;
};

// min ½ xᵀ W x - bᵀ x over the blocks is solved iff, with r = b - W x (minus the gradient):
// a gap row has x >= 0, r <= 0 and x r = 0; a friction block either sticks (|x| < R, r = 0) or
// slides (|x| = R and r = ν x, ν >= 0).
void expect_optimal(const RandomDual& dual, const Eigen::VectorXd& x, Counts& counts) {
  const Eigen::VectorXd r = dual.b - dual.W * x;
  const double scale = dual.b.cwiseAbs().maxCoeff();
  for (const DualBlock& block : dual.blocks) {
    const int i = block.row;
    if (block.bound < 0.0) {
      EXPECT_GE(x(i), 0.0);
      EXPECT_LT(r(i), 1e-9 * scale) << "gap row " << i;
      EXPECT_LT(std::abs(x(i) * r(i)), 1e-9 * scale * (1.0 + x(i))) << "gap row " << i;
      counts.active_gaps += x(i) > 0.0;
      continue;
    }
    const Eigen::Vector2d xi = x.segment<2>(i), ri = r.segment<2>(i);
    EXPECT_LE(xi.norm(), block.bound * (1.0 + 1e-12));
    if (xi.norm() < block.bound * (1.0 - 1e-9)) {
      EXPECT_LT(ri.norm(), 1e-8 * scale) << "sticking contact " << i;
      ++counts.sticking;
    } else {
      const Eigen::Vector2d direction = xi / xi.norm();
      EXPECT_GT(ri.dot(direction), -1e-8 * scale) << "sliding contact " << i;
      EXPECT_LT(std::abs(ri.x() * direction.y() - ri.y() * direction.x()), 1e-8 * scale)
          << "sliding contact " << i;
      ++counts.sliding;
    }
  }
}

TEST(ContactDual, GapRowsAndFrictionTogetherSatisfyTheirOptimalityConditions) {
  std::mt19937_64 rng(3);
  Counts counts;
  for (int trial = 0; trial < 30; ++trial) {
    const RandomDual dual = random_dual(rng, 1 + trial % 4, 1 + (trial / 4) % 3, trial % 2 * 2);
    const Eigen::VectorXd x = solve_contact_dual(
        dual.W, dual.b, dual.blocks, Eigen::VectorXd::Zero(dual.b.size()), 1e-13, 20000);
    expect_optimal(dual, x, counts);
  }
  std::printf("active gap rows %d, sliding %d, sticking %d\n", counts.active_gaps, counts.sliding,
              counts.sticking);
  EXPECT_GT(counts.active_gaps, 5);
  EXPECT_GT(counts.sliding, 5);
  EXPECT_GT(counts.sticking, 2);
}

// Newton on the sweeps' active set (contact_dual.cpp) ends a dual the sweeps alone leave far
// from its tolerance: larger, coupled duals (up to 40 rows) given 40 sweeps. Whatever ends them,
// sweeps or Newton, the result must meet the optimality conditions; and Newton must end most,
// or it does nothing.
TEST(ContactDual, NewtonOnTheActiveSetEndsDualsTheSweepsLeaveUnconverged) {
  std::mt19937_64 rng(11);
  Counts counts;
  int finished = 0, unconverged_without = 0, trials = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int gaps = 2 + trial % 12, contacts = 1 + (trial / 3) % 10;
    const RandomDual dual = random_dual(rng, gaps, contacts, trial % 3 == 0 ? 3 : 0);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dual.b.size());
    const double tolerance = 1e-12 * (1.0 + dual.b.cwiseAbs().maxCoeff());
    // The same sweeps without a try of Newton (none before sweep 10): do they converge?
    DualStatistics sweeps_only;
    solve_contact_dual(dual.W, dual.b, dual.blocks, zero, tolerance, 9, true, &sweeps_only);
    DualStatistics stats;
    const Eigen::VectorXd x =
        solve_contact_dual(dual.W, dual.b, dual.blocks, zero, tolerance, 40, true, &stats);
    if (sweeps_only.converged) continue;
    ++trials;
    ++unconverged_without;
    if (stats.finished) {
      ++finished;
      EXPECT_LE(stats.sweeps, 30) << "trial " << trial;  // tries after sweeps 10 and 30
      expect_optimal(dual, x, counts);
    }
  }
  std::printf(
      "%d of %d duals unconverged after 9 sweeps; Newton ended %d of them (active %d, "
      "sliding %d, sticking %d)\n",
      unconverged_without, trials, finished, counts.active_gaps, counts.sliding, counts.sticking);
  EXPECT_GT(trials, 30);
  EXPECT_GT(finished, trials * 3 / 4);
  EXPECT_GT(counts.sliding, 20);
  EXPECT_GT(counts.sticking, 10);
}

}  // namespace
}  // namespace tumble
