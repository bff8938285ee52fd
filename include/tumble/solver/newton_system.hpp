// Assembly of the Newton system H d = -g from per-term blocks.
//
// Unknowns: six per dynamic body, (δx, w), in body order. Fixed bodies and the world have none.
// The Hessian is block-sparse with dense 6x6 blocks: one per dynamic body on the diagonal and
// one per pair of dynamic bodies coupled by a term. Its lower triangle is laid out once per
// coupling set (the pattern handed to CHOLMOD) together with, per column block, the sorted row
// blocks below the diagonal, so scattering a term is a short binary search and direct indexing,
// with no triplets, sorting or allocation per iteration.
//
// The contact set is gathered again after every Newton solve, and mostly couples the same
// bodies as before; build() therefore compares the normalised coupling set with the current one
// and, when it is unchanged, keeps the layout (and CHOLMOD its symbolic analysis).
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "tumble/energy/term_derivatives.hpp"
#include "tumble/solver/cholmod_solver.hpp"

namespace tumble {

class NewtonSystem {
 public:
  // body_blocks[b] is the DOF block of body b, or -1 when the body has no DOFs (fixed).
  // couplings: pairs of bodies joined by some term (any order, repeats allowed; pairs with a
  // fixed body ignored). Zeroes the values; the pattern is only rebuilt when the blocks or the
  // set of coupled block pairs differ from the last build.
  void build(const std::vector<int>& body_blocks,
             const std::vector<std::pair<int, int>>& couplings);

  void clear();  // zero gradient and Hessian values, keep the pattern
  void add(const TermDerivatives& term);

  const SparsePattern& pattern() const { return pattern_; }
  const std::vector<double>& hessian_values() const { return values_; }
  const Eigen::VectorXd& gradient() const { return gradient_; }
  int blocks() const { return blocks_; }
  int dof_block(int body) const { return body < 0 ? -1 : dof_block_[static_cast<size_t>(body)]; }

  // Dense copy of the full symmetric Hessian (tests and diagnostics only).
  Eigen::MatrixXd dense_hessian() const;

 private:
  void add_block(int row_block, int column_block, const Eigen::Matrix<double, 6, 6>& block);

  std::vector<int> dof_block_;
  int blocks_ = 0;
  bool built_ = false;
  SparsePattern pattern_;
  // Coupled block pairs (column block, row block), row > column, sorted and unique: the key
  // that decides whether build() must lay the pattern out again.
  std::vector<std::pair<int, int>> coupled_blocks_;
  std::vector<std::pair<int, int>> scratch_;  // the candidate key, kept to reuse its storage
  // Row blocks below the diagonal of column block c: below_rows_[below_starts_[c] ...
  // below_starts_[c + 1]), ascending; the k-th one starts 6 - j + 6 k entries after the start
  // of the block column's column j (the diagonal block's rows j..5 come first).
  std::vector<int> below_starts_;
  std::vector<int> below_rows_;
  std::vector<double> values_;
  Eigen::VectorXd gradient_;
};

}  // namespace tumble
