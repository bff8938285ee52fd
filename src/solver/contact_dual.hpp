// The dual of a contact step: min ½ xᵀ W x - bᵀ x over blocks of multipliers, each either a gap
// row's multiplier (one row, x >= 0) or a friction contact's force (two rows, |x| <= bound), by
// exact block coordinate descent (projected Gauss-Seidel; one 2x2 trust-region subproblem per
// friction contact). W is a Delassus operator J H⁻¹ Jᵀ (solver/delassus.hpp), b the rows' values
// at the Newton step. The friction prox step (friction_kinks.hpp) solves it with friction blocks
// alone, the gap-limited direction (newton.hpp) with gap rows and, when a prox step was taken,
// the handled contacts' friction in the same dual.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace tumble {

struct DualBlock {
  int row = 0;          // its first row in W
  double bound = -1.0;  // < 0: a gap row, x >= 0; else a friction force over rows row, row + 1
  double weight = 1.0;  // a sweep's change of this block counts as |Δx| weight
};

// What a solve did: its sweeps, whether it met the tolerance, and whether Newton on the active
// set (contact_dual.cpp) finished it.
struct DualStatistics {
  int sweeps = 0;
  int finish_tries = 0;
  bool converged = false;
  bool finished = false;
};

// Sweeps over the blocks in order from x until no block changes by more than `tolerance`
// (weighted), at most `max_sweeps`. A gap row with W_ii <= 0 (one the system does not move) is
// left as it is; a friction block's 2x2 block of W must be positive definite. With `finish`,
// duals of at most 48 rows try Newton on the sweeps' active set after 10, 30 and 90 sweeps
// (contact_dual.cpp, docs/contact.md "The dual's finish").
Eigen::VectorXd solve_contact_dual(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                                   const std::vector<DualBlock>& blocks, Eigen::VectorXd x,
                                   double tolerance, int max_sweeps, bool finish = false,
                                   DualStatistics* statistics = nullptr);

}  // namespace tumble
