#include "solver/delassus.hpp"

#include <algorithm>
#include <numeric>

#include "tumble/assert.hpp"

namespace tumble {

namespace {

// Right-hand sides per multi-column solve: bounds the scratch (n × this) when one group holds
// many rows (a settled pile is one component), at no cost otherwise.
constexpr int kColumnsPerSolve = 64;

}  // namespace

double ConstraintRow::dot(const Eigen::VectorXd& v) const {
  double sum = 0.0;
  for (int side = 0; side < 2; ++side)
    if (blocks[static_cast<size_t>(side)] >= 0)
      sum += values.segment<6>(6 * side).dot(v.segment<6>(6 * blocks[static_cast<size_t>(side)]));
  return sum;
}

DelassusGroups::DelassusGroups(const NewtonSystem& system, CholmodSolver& solver,
                               const std::vector<ConstraintRow>& rows, size_t max_rows,
                               OverBound over_bound, CachedResponses cached)
    : rows_(rows) {
  TUMBLE_ASSERT(
      cached.cache == nullptr || (cached.keys != nullptr && cached.keys->size() == rows.size()),
      "a key for every row of a cached DelassusGroups");
  const int blocks = system.blocks();
  // Union-find over the blocks: the couplings of the pattern, then the blocks each row joins.
  std::vector<int> parent(static_cast<size_t>(blocks));
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int i) {
    while (parent[static_cast<size_t>(i)] != i)
      i = parent[static_cast<size_t>(i)] =
          parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    return i;
  };
  auto unite = [&](int a, int b) { parent[static_cast<size_t>(root(a))] = root(b); };
  const SparsePattern& pattern = system.pattern();
  for (int column = 0; column < pattern.size; ++column)
    for (int k = pattern.column_starts[static_cast<size_t>(column)];
         k < pattern.column_starts[static_cast<size_t>(column) + 1]; ++k)
      unite(column / 6, pattern.row_indices[static_cast<size_t>(k)] / 6);
  for (const ConstraintRow& row : rows)
    if (row.blocks[0] >= 0 && row.blocks[1] >= 0) unite(row.blocks[0], row.blocks[1]);

  // Groups in the order of their first row; a row on no block (never emitted: the world against
  // a fixed body) belongs to none and has no response.
  std::vector<int> group_of_root(static_cast<size_t>(blocks), -1);
  for (size_t i = 0; i < rows.size(); ++i) {
    const int block = rows[i].blocks[0] >= 0 ? rows[i].blocks[0] : rows[i].blocks[1];
    if (block < 0) continue;
    int& g = group_of_root[static_cast<size_t>(root(block))];
    if (g < 0) {
      g = static_cast<int>(groups_.size());
      groups_.emplace_back();
    }
    groups_[static_cast<size_t>(g)].rows.push_back(static_cast<int>(i));
  }
  if (groups_.empty()) return;
  std::vector<int> local_offset(static_cast<size_t>(blocks), -1);  // DOF offset in its group
  for (int b = 0; b < blocks; ++b) {
    const int g = group_of_root[static_cast<size_t>(root(b))];
    if (g < 0) continue;
    Group& group = groups_[static_cast<size_t>(g)];
    local_offset[static_cast<size_t>(b)] = 6 * static_cast<int>(group.blocks.size());
    group.blocks.push_back(b);
  }
  bool any_over = false;
  for (Group& group : groups_) {
    group.dense = group.rows.size() <= max_rows &&
                  group.rows.size() * 6 * group.blocks.size() <= kMaxDenseResponseEntries;
    any_over = any_over || !group.dense;
  }
  if (any_over && over_bound == OverBound::skip_all)
    for (Group& group : groups_) group.dense = false;
  // Each dense group's rows whose responses are to be solved (positions in group.rows); the
  // others are copied from the cache. A cached response was stored over the blocks of its group
  // then; those of them outside this group are where it vanishes.
  std::vector<std::vector<size_t>> pending(groups_.size());
  size_t widest = 0;
  for (size_t g = 0; g < groups_.size(); ++g) {
    Group& group = groups_[g];
    if (!group.dense) continue;
    group.response.resize(6 * static_cast<Eigen::Index>(group.blocks.size()),
                          static_cast<Eigen::Index>(group.rows.size()));
    for (size_t t = 0; t < group.rows.size(); ++t) {
      const ResponseCache::Entry* entry =
          cached.cache != nullptr
              ? cached.cache->find((*cached.keys)[static_cast<size_t>(group.rows[t])])
              : nullptr;
      if (entry == nullptr) {
        pending[g].push_back(t);
        continue;
      }
      auto column = group.response.col(static_cast<Eigen::Index>(t));
      column.setZero();
      for (size_t k = 0; k < entry->blocks.size(); ++k) {
        const int block = entry->blocks[k];
        if (group_of_root[static_cast<size_t>(root(block))] != static_cast<int>(g)) continue;
        column.segment<6>(local_offset[static_cast<size_t>(block)]) =
            entry->values.segment<6>(6 * static_cast<Eigen::Index>(k));
      }
    }
    widest = std::max(widest, pending[g].size());
    solved_rows_ += pending[g].size();
  }

  // Column t of a solve holds pending row t of every group that has one: the groups' DOFs are
  // disjoint and H does not couple them, so each group's part of the solution is its own response.
  const Eigen::Index n = 6 * static_cast<Eigen::Index>(blocks);
  // Reused: n x 64 doubles each, allocated afresh at every call had cost page faults worth a
  // tenth of a landing pile's step.
  thread_local Eigen::MatrixXd rhs_buffer, solution_buffer;
  if (rhs_buffer.rows() != n) {
    rhs_buffer.resize(n, kColumnsPerSolve);
    solution_buffer.resize(n, kColumnsPerSolve);
  }
  for (size_t first = 0; first < widest; first += kColumnsPerSolve) {
    const size_t count = std::min<size_t>(kColumnsPerSolve, widest - first);
    auto rhs = rhs_buffer.leftCols(static_cast<Eigen::Index>(count));
    rhs.setZero();
    for (size_t g = 0; g < groups_.size(); ++g) {
      for (size_t j = first; j < std::min(first + count, pending[g].size()); ++j) {
        const ConstraintRow& row = rows[static_cast<size_t>(groups_[g].rows[pending[g][j]])];
        for (int side = 0; side < 2; ++side)
          if (row.blocks[static_cast<size_t>(side)] >= 0)
            rhs.col(static_cast<Eigen::Index>(j - first))
                .segment<6>(6 * row.blocks[static_cast<size_t>(side)]) +=
                row.values.segment<6>(6 * side);
      }
    }
    auto solution = solution_buffer.leftCols(static_cast<Eigen::Index>(count));
    solver.solve_columns(rhs, solution);
    for (size_t g = 0; g < groups_.size(); ++g) {
      Group& group = groups_[g];
      for (size_t j = first; j < std::min(first + count, pending[g].size()); ++j) {
        const size_t t = pending[g][j];
        auto column = group.response.col(static_cast<Eigen::Index>(t));
        for (size_t k = 0; k < group.blocks.size(); ++k)
          column.segment<6>(6 * static_cast<Eigen::Index>(k)) =
              solution.col(static_cast<Eigen::Index>(j - first)).segment<6>(6 * group.blocks[k]);
        if (cached.cache != nullptr)
          cached.cache->store((*cached.keys)[static_cast<size_t>(group.rows[t])],
                              {group.blocks, column});
      }
    }
  }

  for (Group& group : groups_) {
    if (!group.dense) continue;
    const Eigen::Index m = static_cast<Eigen::Index>(group.rows.size());
    group.delassus.resize(m, m);
    for (Eigen::Index s = 0; s < m; ++s) {
      const ConstraintRow& row = rows[static_cast<size_t>(group.rows[static_cast<size_t>(s)])];
      for (Eigen::Index t = 0; t < m; ++t) {
        double sum = 0.0;
        for (int side = 0; side < 2; ++side) {
          const int block = row.blocks[static_cast<size_t>(side)];
          if (block < 0) continue;
          const int offset = local_offset[static_cast<size_t>(block)];
          TUMBLE_ASSERT(offset >= 0, "a row's blocks belong to its group");
          sum += row.values.segment<6>(6 * side).dot(group.response.col(t).segment<6>(offset));
        }
        group.delassus(s, t) = sum;
      }
    }
    // a_s H⁻¹ a_t and a_t H⁻¹ a_s differ by rounding only: exactly symmetric, the solvers can
    // read W by columns (contiguous) where they mean its rows.
    group.delassus = (0.5 * (group.delassus + group.delassus.transpose())).eval();
  }
}

void DelassusGroups::add_response(const Group& group, const Eigen::VectorXd& x,
                                  Eigen::VectorXd& d) const {
  TUMBLE_ASSERT(group.dense, "a response only of a group that was formed");
  const Eigen::VectorXd local = group.response * x;
  for (size_t k = 0; k < group.blocks.size(); ++k)
    d.segment<6>(6 * group.blocks[k]) += local.segment<6>(6 * static_cast<Eigen::Index>(k));
}

Eigen::VectorXd DelassusGroups::apply(const Group& group, const Eigen::VectorXd& v) const {
  Eigen::VectorXd out(static_cast<Eigen::Index>(group.rows.size()));
  for (size_t t = 0; t < group.rows.size(); ++t)
    out(static_cast<Eigen::Index>(t)) = rows_[static_cast<size_t>(group.rows[t])].dot(v);
  return out;
}

}  // namespace tumble
