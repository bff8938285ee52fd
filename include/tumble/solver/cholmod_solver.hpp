// Sparse Cholesky for the Newton system through CHOLMOD's supernodal LLᵀ (SuiteSparse).
//
// The matrix is symmetric, stored as its lower triangle in compressed columns. The symbolic
// analysis (fill-reducing ordering, supernode structure) is computed once per sparsity pattern
// and reused while the pattern is unchanged; the numeric factorisation runs every Newton
// iteration. Supernodal LLᵀ (never simplicial LDLᵀ, which "succeeds" on indefinite matrices)
// reports a matrix that is not positive definite; `factorize` then returns false.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace tumble {

// Lower-triangular compressed-column pattern: column_starts has n + 1 entries.
struct SparsePattern {
  int size = 0;
  std::vector<int> column_starts;
  std::vector<int> row_indices;

  bool operator==(const SparsePattern&) const = default;
};

class CholmodSolver {
 public:
  CholmodSolver();
  ~CholmodSolver();
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;

  // Analyses the pattern unless it equals the one analysed last.
  void set_pattern(const SparsePattern& pattern);
  // Numeric factorisation of (A + shift I) with A given by its values in pattern order.
  // Returns false when the matrix is not positive definite.
  bool factorize(const std::vector<double>& values, double shift = 0.0);
  // Solves A x = b with the last successful factorisation.
  Eigen::VectorXd solve(const Eigen::VectorXd& b);
  // The same for every column of B at once (CHOLMOD's multi-column solve), into X (as many rows
  // and columns as B). CHOLMOD's solution and workspaces keep the largest width asked so far, so
  // that repeated solves of a few dozen columns allocate (and page-fault) nothing.
  void solve_columns(const Eigen::Ref<const Eigen::MatrixXd>& B, Eigen::Ref<Eigen::MatrixXd> X);

  int symbolic_analyses() const { return symbolic_analyses_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int symbolic_analyses_ = 0;
};

}  // namespace tumble
