#include "tumble/solver/cholmod_solver.hpp"

#include "tumble/assert.hpp"
#include "tumble/threads.hpp"

#include <cholmod.h>
#include <omp.h>

#include <algorithm>
#include <stdexcept>

namespace tumble {

struct CholmodSolver::Impl {
  cholmod_common common;
  cholmod_sparse* matrix = nullptr;
  cholmod_factor* factor = nullptr;
  cholmod_dense* rhs = nullptr;
  cholmod_dense* solution = nullptr;
  cholmod_dense* workspace_y = nullptr;
  cholmod_dense* workspace_e = nullptr;
  // solve_columns' own: its widths differ from solve's single column.
  cholmod_dense* column_solution = nullptr;
  cholmod_dense* column_y = nullptr;
  cholmod_dense* column_e = nullptr;
  SparsePattern pattern;
  bool has_pattern = false;

  Impl() {
    cholmod_start(&common);
    // Supernodal LLᵀ always: it fails on indefinite matrices instead of producing an LDLᵀ with
    // negative pivots. Errors are reported through `status`, not printed.
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.final_ll = 1;
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Impl() {
    release();
    cholmod_finish(&common);
  }
  void release() {
    cholmod_free_sparse(&matrix, &common);
    cholmod_free_factor(&factor, &common);
    cholmod_free_dense(&rhs, &common);
    cholmod_free_dense(&solution, &common);
    cholmod_free_dense(&workspace_y, &common);
    cholmod_free_dense(&workspace_e, &common);
    cholmod_free_dense(&column_solution, &common);
    cholmod_free_dense(&column_y, &common);
    cholmod_free_dense(&column_e, &common);
  }
};

CholmodSolver::CholmodSolver() : impl_(std::make_unique<Impl>()) {}
CholmodSolver::~CholmodSolver() = default;

void CholmodSolver::set_pattern(const SparsePattern& pattern) {
  if (impl_->has_pattern && impl_->pattern == pattern) return;
  impl_->release();
  cholmod_common* c = &impl_->common;
  const size_t n = static_cast<size_t>(pattern.size);
  const size_t nnz = pattern.row_indices.size();
  // stype = -1: symmetric, lower triangle stored.
  impl_->matrix =
      cholmod_allocate_sparse(n, n, nnz, /*sorted=*/1, /*packed=*/1, /*stype=*/-1, CHOLMOD_REAL, c);
  if (impl_->matrix == nullptr) throw std::runtime_error("CHOLMOD: cannot allocate the matrix");
  std::copy(pattern.column_starts.begin(), pattern.column_starts.end(),
            static_cast<int*>(impl_->matrix->p));
  std::copy(pattern.row_indices.begin(), pattern.row_indices.end(),
            static_cast<int*>(impl_->matrix->i));
  std::fill_n(static_cast<double*>(impl_->matrix->x), nnz, 0.0);
  impl_->factor = cholmod_analyze(impl_->matrix, c);
  if (impl_->factor == nullptr || c->status < CHOLMOD_OK)
    throw std::runtime_error("CHOLMOD: symbolic analysis failed");
  impl_->rhs = cholmod_zeros(n, 1, CHOLMOD_REAL, c);
  impl_->pattern = pattern;
  impl_->has_pattern = true;
  ++symbolic_analyses_;
}

bool CholmodSolver::factorize(const std::vector<double>& values, double shift) {
  if (!impl_->has_pattern) throw std::logic_error("CholmodSolver::factorize before set_pattern");
  cholmod_common* c = &impl_->common;
  std::copy(values.begin(), values.end(), static_cast<double*>(impl_->matrix->x));
  double beta[2] = {shift, 0.0};
  // CHOLMOD's supernodal factorisation opens OpenMP teams of CHOLMOD_OMP_NUM_THREADS (4, fixed
  // when Debian built it) for supernodes wider than 32 columns, whatever OMP_NUM_THREADS says:
  // a run asked to use one thread had four, whose wake-ups (about 50 futex calls per step of
  // the tower of 10) cost 5 % of the pyramid of 55 and took the other core. With one thread
  // asked, every OpenMP region of the factorisation is made inactive (max active levels 0).
  const bool serial = thread_count() == 1;
  const int levels = omp_get_max_active_levels();
  if (serial) omp_set_max_active_levels(0);
  cholmod_factorize_p(impl_->matrix, beta, nullptr, 0, impl_->factor, c);
  if (serial) omp_set_max_active_levels(levels);
  return c->status == CHOLMOD_OK && impl_->factor->minor == impl_->factor->n;
}

Eigen::VectorXd CholmodSolver::solve(const Eigen::VectorXd& b) {
  cholmod_common* c = &impl_->common;
  std::copy(b.data(), b.data() + b.size(), static_cast<double*>(impl_->rhs->x));
  // cholmod_solve2 reuses its solution and workspace arrays between calls.
  if (!cholmod_solve2(CHOLMOD_A, impl_->factor, impl_->rhs, nullptr, &impl_->solution, nullptr,
                      &impl_->workspace_y, &impl_->workspace_e, c))
    throw std::runtime_error("CHOLMOD: solve failed");
  const double* x = static_cast<const double*>(impl_->solution->x);
  return Eigen::Map<const Eigen::VectorXd>(x, b.size());
}

namespace {

// `*handle` shaped as rows x cols with leading dimension d, in its own storage when that is large
// enough. cholmod_solve2 reallocates a dense argument whose nrow, ncol or d differ from what it
// needs (cholmod_ensure_dense), so the shape is set here and the storage kept at its largest.
void shape_dense(cholmod_dense** handle, size_t rows, size_t cols, size_t d, cholmod_common* c) {
  cholmod_dense* m = *handle;
  if (m != nullptr && m->nzmax >= d * cols) {
    m->nrow = rows;
    m->ncol = cols;
    m->d = d;
    return;
  }
  cholmod_free_dense(handle, c);
  *handle = cholmod_allocate_dense(rows, cols, d, CHOLMOD_REAL, c);
  if (*handle == nullptr) throw std::runtime_error("CHOLMOD: cannot allocate a dense matrix");
}

}  // namespace

void CholmodSolver::solve_columns(const Eigen::Ref<const Eigen::MatrixXd>& B,
                                  Eigen::Ref<Eigen::MatrixXd> X) {
  TUMBLE_ASSERT(X.rows() == B.rows() && X.cols() == B.cols(), "X is shaped as B");
  cholmod_common* c = &impl_->common;
  const size_t n = static_cast<size_t>(B.rows());
  const size_t columns = static_cast<size_t>(B.cols());
  // B's storage seen as a CHOLMOD dense matrix (CHOLMOD reads it and never frees it).
  cholmod_dense rhs{};
  rhs.nrow = n;
  rhs.ncol = columns;
  rhs.d = static_cast<size_t>(B.outerStride());
  rhs.nzmax = rhs.d * columns;
  rhs.x = const_cast<double*>(B.data());
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  // The shapes cholmod_solve2 asks of a supernodal factor: X and Y n x columns, E columns x
  // maxesize (CHOLMOD/Cholesky/cholmod_solve.c).
  shape_dense(&impl_->column_solution, n, columns, n, c);
  shape_dense(&impl_->column_y, n, columns, n, c);
  shape_dense(&impl_->column_e, columns, impl_->factor->maxesize, columns, c);
  if (!cholmod_solve2(CHOLMOD_A, impl_->factor, &rhs, nullptr, &impl_->column_solution, nullptr,
                      &impl_->column_y, &impl_->column_e, c))
    throw std::runtime_error("CHOLMOD: solve failed");
  X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(impl_->column_solution->x),
                                        B.rows(), B.cols());
}

}  // namespace tumble
