#include "tumble/solver/newton_system.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>

namespace tumble {

void NewtonSystem::build(const std::vector<int>& body_blocks,
                         const std::vector<std::pair<int, int>>& couplings) {
  int blocks = 0;
  for (int block : body_blocks) blocks = std::max(blocks, block + 1);
  auto block_of = [&](int body) { return body < 0 ? -1 : body_blocks[static_cast<size_t>(body)]; };
  scratch_.clear();
  for (const auto& [body_a, body_b] : couplings) {
    const int a = block_of(body_a);
    const int b = block_of(body_b);
    if (a < 0 || b < 0 || a == b) continue;
    scratch_.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(scratch_.begin(), scratch_.end());
  scratch_.erase(std::unique(scratch_.begin(), scratch_.end()), scratch_.end());
  if (built_ && blocks == blocks_ && scratch_ == coupled_blocks_ && body_blocks == dof_block_) {
    clear();
    return;
  }
  built_ = true;
  dof_block_ = body_blocks;
  blocks_ = blocks;
  coupled_blocks_.swap(scratch_);

  below_starts_.assign(static_cast<size_t>(blocks_) + 1, 0);
  below_rows_.clear();
  below_rows_.reserve(coupled_blocks_.size());
  for (const auto& [column, row] : coupled_blocks_) {
    ++below_starts_[static_cast<size_t>(column) + 1];
    below_rows_.push_back(row);
  }
  for (size_t c = 0; c < static_cast<size_t>(blocks_); ++c)
    below_starts_[c + 1] += below_starts_[c];

  pattern_ = SparsePattern{};
  pattern_.size = 6 * blocks_;
  pattern_.column_starts.assign(static_cast<size_t>(pattern_.size) + 1, 0);
  pattern_.row_indices.reserve(21 * static_cast<size_t>(blocks_) + 36 * below_rows_.size());
  int nnz = 0;
  for (int c = 0; c < blocks_; ++c) {
    const auto rows_begin = below_rows_.begin() + below_starts_[static_cast<size_t>(c)];
    const auto rows_end = below_rows_.begin() + below_starts_[static_cast<size_t>(c) + 1];
    for (int j = 0; j < 6; ++j) {
      const int column = 6 * c + j;
      pattern_.column_starts[static_cast<size_t>(column)] = nnz;
      // Diagonal block: rows j..5 of this block (lower triangle), then the blocks below.
      for (int i = j; i < 6; ++i) pattern_.row_indices.push_back(6 * c + i);
      nnz += 6 - j;
      for (auto r = rows_begin; r != rows_end; ++r) {
        for (int i = 0; i < 6; ++i) pattern_.row_indices.push_back(6 * *r + i);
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
  const bool diagonal = row_block == column_block;
  int below = 0;  // entries of each column between the diagonal block and this block
  if (!diagonal) {
    const auto first = below_rows_.begin() + below_starts_[static_cast<size_t>(column_block)];
    const auto last = below_rows_.begin() + below_starts_[static_cast<size_t>(column_block) + 1];
    const auto found = std::lower_bound(first, last, row_block);
    if (found == last || *found != row_block)
      throw std::out_of_range("NewtonSystem: block outside the pattern");
    below = 6 * static_cast<int>(found - first);
  }
  for (int j = 0; j < 6; ++j) {
    const int start = pattern_.column_starts[static_cast<size_t>(6 * column_block + j)];
    // The diagonal block holds rows j..5 of column j, stored from its start.
    double* column = values_.data() + (diagonal ? start - j : start + 6 - j + below);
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
