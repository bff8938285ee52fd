#include "tumble/solver/newton_system.hpp"

#include <algorithm>
#include <set>

namespace tumble {

void NewtonSystem::build(const std::vector<int>& body_blocks,
                         const std::vector<std::pair<int, int>>& couplings) {
  dof_block_ = body_blocks;
  blocks_ = 0;
  for (int block : dof_block_) blocks_ = std::max(blocks_, block + 1);

  // Off-diagonal blocks below the diagonal, by column block.
  std::vector<std::set<int>> below(static_cast<size_t>(blocks_));
  for (const auto& [body_a, body_b] : couplings) {
    const int a = dof_block(body_a);
    const int b = dof_block(body_b);
    if (a < 0 || b < 0 || a == b) continue;
    below[static_cast<size_t>(std::min(a, b))].insert(std::max(a, b));
  }

  pattern_ = SparsePattern{};
  pattern_.size = 6 * blocks_;
  pattern_.column_starts.assign(static_cast<size_t>(pattern_.size) + 1, 0);
  offsets_.clear();
  int nnz = 0;
  for (int c = 0; c < blocks_; ++c) {
    const std::set<int>& rows = below[static_cast<size_t>(c)];
    for (int j = 0; j < 6; ++j) {
      const int column = 6 * c + j;
      pattern_.column_starts[static_cast<size_t>(column)] = nnz;
      // Diagonal block: rows j..5 of this block (lower triangle).
      offsets_[{c, c}].column_offset[static_cast<size_t>(j)] = nnz - j;
      for (int i = j; i < 6; ++i) pattern_.row_indices.push_back(6 * c + i);
      nnz += 6 - j;
      for (int r : rows) {
        offsets_[{r, c}].column_offset[static_cast<size_t>(j)] = nnz;
        for (int i = 0; i < 6; ++i) pattern_.row_indices.push_back(6 * r + i);
        nnz += 6;
      }
    }
  }
  pattern_.column_starts.back() = nnz;
  values_.assign(static_cast<size_t>(nnz), 0.0);
  gradient_ = Eigen::VectorXd::Zero(pattern_.size);
}

void NewtonSystem::clear() {
  std::fill(values_.begin(), values_.end(), 0.0);
  gradient_.setZero();
}

void NewtonSystem::add_block(int row_block, int column_block,
                             const Eigen::Matrix<double, 6, 6>& block) {
  const BlockOffsets& o = offsets_.at({row_block, column_block});
  const bool diagonal = row_block == column_block;
  for (int j = 0; j < 6; ++j) {
    double* column = values_.data() + o.column_offset[static_cast<size_t>(j)];
    for (int i = diagonal ? j : 0; i < 6; ++i) column[i] += block(i, j);
  }
}

void NewtonSystem::add(const TermDerivatives& term) {
  const std::array<int, 2> block{dof_block(term.bodies[0]), dof_block(term.bodies[1])};
  for (int s = 0; s < 2; ++s) {
    if (block[static_cast<size_t>(s)] < 0) continue;
    gradient_.segment<6>(6 * block[static_cast<size_t>(s)]) += term.gradient.segment<6>(6 * s);
  }
  for (int s = 0; s < 2; ++s) {
    const int bs = block[static_cast<size_t>(s)];
    if (bs < 0) continue;
    for (int t = 0; t <= s; ++t) {
      const int bt = block[static_cast<size_t>(t)];
      if (bt < 0) continue;
      if (s == t) {
        add_block(bs, bs, term.hessian.block<6, 6>(6 * s, 6 * s));
      } else if (bs == bt) {
        // Both slots are the same body: the off-diagonal blocks fold onto its diagonal block.
        const Eigen::Matrix<double, 6, 6> off = term.hessian.block<6, 6>(6 * s, 6 * t);
        add_block(bs, bs, off + off.transpose());
      } else if (bs > bt) {
        add_block(bs, bt, term.hessian.block<6, 6>(6 * s, 6 * t));
      } else {
        add_block(bt, bs, term.hessian.block<6, 6>(6 * t, 6 * s));
      }
    }
  }
}

Eigen::MatrixXd NewtonSystem::dense_hessian() const {
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(pattern_.size, pattern_.size);
  for (int c = 0; c < pattern_.size; ++c) {
    for (int k = pattern_.column_starts[static_cast<size_t>(c)];
         k < pattern_.column_starts[static_cast<size_t>(c) + 1]; ++k) {
      const int r = pattern_.row_indices[static_cast<size_t>(k)];
      H(r, c) = values_[static_cast<size_t>(k)];
      H(c, r) = values_[static_cast<size_t>(k)];
    }
  }
  return H;
}

}  // namespace tumble
