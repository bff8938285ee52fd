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

// min ½ xᵀ W x - bᵀ x over the blocks is solved iff, with r = b - W x (minus the gradient):
// a gap row has x >= 0, r <= 0 and x r = 0; a friction block either sticks (|x| < R, r = 0) or
// slides (|x| = R and r = ν x, ν >= 0).
TEST(ContactDual, GapRowsAndFrictionTogetherSatisfyTheirOptimalityConditions) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-2.0, 1.0);
  int active_gaps = 0, sliding = 0, sticking = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const int gaps = 1 + trial % 4, contacts = 1 + (trial / 4) % 3;
    const int n = gaps + 2 * contacts;
    const int columns = trial % 2 == 0 ? n : std::max(1, n - 2);  // redundant rows too
    const Eigen::MatrixXd A = Eigen::MatrixXd::NullaryExpr(n, columns, [&] { return normal(rng); });
    const Eigen::MatrixXd W = A * A.transpose() + 1e-6 * Eigen::MatrixXd::Identity(n, n);
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
    std::vector<DualBlock> blocks;
    // Interleaved: a gap row, a contact, ...
    int row = 0;
    for (int k = 0; k < std::max(gaps, contacts); ++k) {
      if (k < gaps) blocks.push_back({row++, -1.0, 1.0});
      if (k < contacts) {
        blocks.push_back({row, std::pow(10.0, decade(rng)), 1.0});
        row += 2;
      }
    }
    ASSERT_EQ(row, n);
    const Eigen::VectorXd x =
        solve_contact_dual(W, b, blocks, Eigen::VectorXd::Zero(n), 1e-13, 20000);
    const Eigen::VectorXd r = b - W * x;
    const double scale = b.cwiseAbs().maxCoeff();
    for (const DualBlock& block : blocks) {
      const int i = block.row;
      if (block.bound < 0.0) {
        EXPECT_GE(x(i), 0.0);
        EXPECT_LT(r(i), 1e-9 * scale) << "gap row " << i;
        EXPECT_LT(std::abs(x(i) * r(i)), 1e-9 * scale * (1.0 + x(i))) << "gap row " << i;
        active_gaps += x(i) > 0.0;
        continue;
      }
      const Eigen::Vector2d xi = x.segment<2>(i), ri = r.segment<2>(i);
      EXPECT_LE(xi.norm(), block.bound * (1.0 + 1e-12));
      if (xi.norm() < block.bound * (1.0 - 1e-9)) {
        EXPECT_LT(ri.norm(), 1e-8 * scale) << "sticking contact " << i;
        ++sticking;
      } else {
        const Eigen::Vector2d direction = xi / xi.norm();
        EXPECT_GT(ri.dot(direction), -1e-8 * scale) << "sliding contact " << i;
        EXPECT_LT(std::abs(ri.x() * direction.y() - ri.y() * direction.x()), 1e-8 * scale)
            << "sliding contact " << i;
        ++sliding;
      }
    }
  }
  std::printf("active gap rows %d, sliding %d, sticking %d\n", active_gaps, sliding, sticking);
  EXPECT_GT(active_gaps, 5);
  EXPECT_GT(sliding, 5);
  EXPECT_GT(sticking, 2);
}

}  // namespace
}  // namespace tumble
