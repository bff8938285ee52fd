// Responses H⁻¹ aᵢ and the Delassus operator W = A H⁻¹ Aᵀ of constraint rows aᵢ over the Newton
// system's DOFs, computed group by group. Both the friction prox step (friction_kinks.hpp) and
// the gap-limited directions (newton.hpp) need them.
//
// H couples only the blocks that its terms join, so H is block diagonal over the connected
// components of that coupling graph, and so are its factor and its inverse: H⁻¹ aᵢ vanishes
// outside the components of aᵢ's (at most two) blocks, and W is block diagonal over the groups
// of rows that share a component. Rows of different groups therefore share the right-hand
// sides of one multi-column solve (column t holds the t-th row of every group), so a direction
// costs as many back-substitutions as the largest group has rows, not as all rows together,
// and each response is stored over its group's DOFs only. Before (one dense solve and one
// dense n-vector per row, one dense m×m matrix for all rows) a pile of 1000 boxes landing in
// separate columns spent 39 of its 53 s per step here (bench_pile BM_BoxPile/1000, 2026-12-24).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

// One constraint row aᵢ: the gradient of a scalar over at most two DOF blocks of six (-1: the
// world or a fixed body).
struct ConstraintRow {
  std::array<int, 2> blocks{-1, -1};
  Eigen::Matrix<double, 12, 1> values = Eigen::Matrix<double, 12, 1>::Zero();

  // aᵢ · v for v over all of the system's DOFs.
  double dot(const Eigen::VectorXd& v) const;
};

// The most rows of a group whose responses and Delassus matrix are formed (dense). A group's
// response is 6·blocks × rows doubles and each sweep over its W costs rows² operations, so a
// group of a whole pile does not fit: compare_engines' pile of 1000 boxes at h = 4/15 s merges
// into one group of 1000 bodies and 2000-3300 rows (160 MB of responses, 87 MB of W, about 2 s of
// Gauss-Seidel per round), and its first step had not ended after 10 minutes. Bounded, that step
// took 40 s (65 Newton iterations) at 1024 rows, 42 s (98) at 512 and 22.5 s (93) at 256 (26 s, 93,
// with the response bound below and the friction dual all or nothing), one thread, 2026-12-24; a
// generated pile of 300 bodies (30 steps) and the test suite, whose groups stay below 256 rows, are
// unchanged. Callers treat a larger group without it (newton.cpp's gap-limited direction,
// friction_kinks.hpp).
constexpr size_t kMaxDenseGroupRows = 256;
// The most response entries (rows × 6·blocks) of a formed group: 12 MB, what 256 rows over 1000
// bodies take. A group's blocks also join through the Hessian's couplings (springs, joints, the
// other contacts), so a few rows can span a whole spring grid of 10,000 bodies (123 MB at 256
// rows).
constexpr size_t kMaxDenseResponseEntries = kMaxDenseGroupRows * 6 * 1000;

// Responses H⁻¹ aᵢ kept from one DelassusGroups to the next over the same factor, by a key of the
// caller's (rows that share a key must be equal). The gap-limited direction's correction rounds
// (newton.cpp) add rows to those of the round before and keep the prox step's: each round had
// solved all of them again, 24,914 responses for about 5,500 distinct rows in compare_engines'
// pile of 100 (37 limited directions, 25 of them through all six rounds).
class ResponseCache {
 public:
  struct Entry {
    std::vector<int> blocks;  // ascending, where the response can be nonzero
    Eigen::VectorXd values;   // 6 per block
  };
  const Entry* find(size_t key) const {
    return key < entries_.size() && entries_[key] ? &*entries_[key] : nullptr;
  }
  void store(size_t key, Entry entry) {
    if (key >= entries_.size()) entries_.resize(key + 1);
    entries_[key] = std::move(entry);
  }

 private:
  std::vector<std::optional<Entry>> entries_;
};

// A DelassusGroups' cache and its rows' keys (one per row); none by default.
struct CachedResponses {
  ResponseCache* cache = nullptr;
  const std::vector<size_t>* keys = nullptr;
};

class DelassusGroups {
 public:
  struct Group {
    std::vector<int> rows;     // indices into the rows given, ascending
    std::vector<int> blocks;   // the DOF blocks where the responses can be nonzero, ascending
    bool dense = true;         // false above the bounds: response and delassus are left empty
    Eigen::MatrixXd response;  // 6·blocks × rows: H⁻¹ aᵢ on those blocks
    Eigen::MatrixXd delassus;  // rows × rows: aᵢ · H⁻¹ aⱼ
  };

  // What a group above the bounds does to the others.
  enum class OverBound {
    skip_group,  // the others are formed
    skip_all,    // none is formed (the caller cannot use part of the groups)
  };

  // `solver` holds the factor of the system's Hessian (its current pattern).
  // `rows` must outlive the groups (apply() reads them). A group of more than `max_rows` rows or
  // kMaxDenseResponseEntries response entries is found but not formed (Group::dense false).
  // With a cache (CachedResponses), row i's response is looked up under keys[i] and solved (then
  // stored) only when the cache lacks it; the factor must be the one its entries were solved with.
  DelassusGroups(const NewtonSystem& system, CholmodSolver& solver,
                 const std::vector<ConstraintRow>& rows, size_t max_rows = kMaxDenseGroupRows,
                 OverBound over_bound = OverBound::skip_group, CachedResponses cached = {});
  DelassusGroups(const NewtonSystem&, CholmodSolver&, std::vector<ConstraintRow>&&,
                 size_t = kMaxDenseGroupRows, OverBound = OverBound::skip_group,
                 CachedResponses = {}) = delete;

  const std::vector<Group>& groups() const { return groups_; }
  // Responses this construction solved (not found in its cache).
  size_t solved_rows() const { return solved_rows_; }
  // d += Σ_t x_t H⁻¹ a_{rows[t]} over the group's rows (x indexed like group.rows); dense groups.
  void add_response(const Group& group, const Eigen::VectorXd& x, Eigen::VectorXd& d) const;
  // a_{rows[t]} · v for every row of the group.
  Eigen::VectorXd apply(const Group& group, const Eigen::VectorXd& v) const;

 private:
  const std::vector<ConstraintRow>& rows_;
  std::vector<Group> groups_;
  size_t solved_rows_ = 0;
};

}  // namespace tumble
