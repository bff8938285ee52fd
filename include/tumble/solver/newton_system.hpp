// Assembly of the Newton system H d = -g from per-term blocks.
//
// Unknowns: six per dynamic body, (δx, w), in body order. Fixed bodies and the world have none.
// The Hessian is block-sparse with dense 6x6 blocks: one per dynamic body on the diagonal and
// one per pair of dynamic bodies coupled by a term. Its lower triangle is laid out once per
// coupling set (the pattern handed to CHOLMOD) together with, for every block, the offset of
// its entries in the value array, so scattering a term is direct indexing, with no triplets,
// sorting or allocation per iteration.
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <utility>
#include <vector>

#include "tumble/energy/term_derivatives.hpp"
#include "tumble/solver/cholmod_solver.hpp"

namespace tumble {

class NewtonSystem {
 public:
  // body_blocks[b] is the DOF block of body b, or -1 when the body has no DOFs (fixed).
  // couplings: pairs of bodies joined by some term (any order; pairs with a fixed body ignored).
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
  // Offset of entry (row 0, column c) of the lower block (row block r, column block c) in
  // values_ for each of the block's six columns; rows follow contiguously.
  struct BlockOffsets {
    std::array<int, 6> column_offset;
  };
  void add_block(int row_block, int column_block, const Eigen::Matrix<double, 6, 6>& block);

  std::vector<int> dof_block_;
  int blocks_ = 0;
  SparsePattern pattern_;
  std::map<std::pair<int, int>, BlockOffsets> offsets_;  // key (row block >= column block)
  std::vector<double> values_;
  Eigen::VectorXd gradient_;
};

}  // namespace tumble
