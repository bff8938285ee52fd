#include "solver/contact_dual.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace tumble {

namespace {

// Newton on the secular equation converges monotonically and quadratically; 60 iterations is a
// bound that rounding alone could reach, not a tuned figure.
constexpr int kSecularIterations = 60;

// The sweeps after which Newton on the active set is tried (finish_on_active_set): the first at
// kFirstFinishSweep, then at kFinishSweepGrowth times the last (10, 30, 90), for duals of at most
// kFinishMaxRows rows. Measured (docs/performance.md, "stop 49"): of the 29,867 prox duals of a
// generated pile of 50 (seed 1, 60 steps), 1,640 had run to their sweep cap (500) and 183 still
// did with the finish; a try costs about one sweep per row of W (an LU of the set), so later and
// rarer tries, and the rows' bound (above 48 rows a try cost more than it saved), keep it below
// what the sweeps it saves cost.
constexpr int kFirstFinishSweep = 10;
constexpr int kFinishSweepGrowth = 3;
constexpr Eigen::Index kFinishMaxRows = 48;

// argmin ½ fᵀ A f - cᵀ f over |f| <= R, A 2x2 symmetric positive definite: the unconstrained
// minimiser if it lies in the disk, else f(ν) = (A + ν I)⁻¹ c with |f(ν)| = R, ν > 0, found by
// Newton on the secular equation 1/R - 1/|f(ν)| = 0 (Moré & Sorensen 1983), which is concave
// in ν and so converges monotonically from ν = 0. A is a contact's diagonal block of W, the same
// at every sweep of the dual: its factor and eigenbasis are computed once (the eigensolver at
// every sweep had been a tenth of the dual's time).
class DiskMinimizer {
 public:
  explicit DiskMinimizer(const Eigen::Matrix2d& A) : A_(A), llt_(A) {}

  // Whether the unconstrained minimiser A⁻¹ c lies in the disk (the contact sticks).
  bool inside(const Eigen::Vector2d& c, double R) const { return llt_.solve(c).norm() <= R; }

  Eigen::Vector2d operator()(const Eigen::Vector2d& c, double R) {
    const Eigen::Vector2d free = llt_.solve(c);
    if (free.norm() <= R) return free;
    if (!eigen_) eigen_.emplace(A_);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>& eig = *eigen_;
    const Eigen::Vector2d a = eig.eigenvalues();
    const Eigen::Vector2d ct = eig.eigenvectors().transpose() * c;
    // In A's eigenbasis f_k(ν) = c_k / (a_k + ν).
    auto solution = [&](double nu) { return Eigen::Vector2d(ct.array() / (a.array() + nu)); };
    double nu = 0.0;
    for (int iteration = 0; iteration < kSecularIterations; ++iteration) {
      const Eigen::Vector2d q = solution(nu);
      const double norm = q.norm();
      if (std::abs(norm - R) <= 1e-14 * R) break;
      // d|f|/dν = -Σ c_k² / (a_k + ν)³ / |f|; φ = 1/R - 1/|f|, φ' = (d|f|/dν) / |f|².
      double dnorm = 0.0;
      for (int k = 0; k < 2; ++k) dnorm -= q[k] * q[k] / (a[k] + nu);
      dnorm /= norm;
      nu = std::max(0.0, nu - (1.0 / R - 1.0 / norm) / (dnorm / (norm * norm)));
    }
    const Eigen::Vector2d q = solution(nu);
    const Eigen::Vector2d f = eig.eigenvectors() * q;
    const double norm = f.norm();
    return norm > R ? Eigen::Vector2d(f * (R / norm)) : f;
  }

 private:
  Eigen::Matrix2d A_;
  Eigen::LLT<Eigen::Matrix2d> llt_;
  std::optional<Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>> eigen_;
};

// A block's exact minimiser with the others fixed, at w = W x - b: a gap row's (W_ii > 0)
// max(0, x_i - w_i / W_ii); a friction block's argmin over its disk of ½ yᵀ A y - cᵀ y with
// A = W_kk and c (friction_target) = A x_k - w_k.
double gap_row_minimizer(const Eigen::MatrixXd& W, const Eigen::VectorXd& w,
                         const Eigen::VectorXd& x, Eigen::Index i) {
  return std::max(0.0, x(i) - w(i) / W(i, i));
}
Eigen::Vector2d friction_target(const Eigen::MatrixXd& W, const Eigen::VectorXd& w,
                                const Eigen::VectorXd& x, Eigen::Index i) {
  return W.block<2, 2>(i, i) * x.segment<2>(i) - w.segment<2>(i);
}

// The change one sweep would make to each block at x, the largest (weighted): the sweeps' own
// stopping test, taken without moving x (a Jacobi pass), so that a point found otherwise is
// held to the same tolerance as the sweeps.
double largest_sweep_change(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                            const std::vector<DualBlock>& blocks,
                            std::vector<std::optional<DiskMinimizer>>& disks,
                            const Eigen::VectorXd& x) {
  const Eigen::VectorXd w = W * x - b;
  double largest = 0.0;
  for (size_t k = 0; k < blocks.size(); ++k) {
    const DualBlock& block = blocks[k];
    const Eigen::Index i = block.row;
    if (block.bound < 0.0) {
      if (!(W(i, i) > 0.0)) continue;
      largest = std::max(largest, std::abs(gap_row_minimizer(W, w, x, i) - x(i)) * block.weight);
      continue;
    }
    const Eigen::Vector2d next = (*disks[k])(friction_target(W, w, x, i), block.bound);
    largest = std::max(largest, (next - x.segment<2>(i)).norm() * block.weight);
  }
  return largest;
}

// Newton's method on the optimality conditions of an active set, the set chosen again from each
// result until it stays (a primal-dual active-set method, Hintermüller, Ito & Kunisch 2002).
// The set at x: a gap row whose sweep step max(0, x_i - w_i / W_ii) is > 0 is free (w_i = 0),
// else it stays at 0; a friction block whose local minimiser lies in its disk is free
// (w_k = 0), one whose local minimiser lies outside slides on the rim, w_k + ν_k f_k = 0 and
// ½ (|f_k|² - R_k²) = 0, with its multiplier ν_k one more unknown. The Jacobian is
// [[W_FF + diag(ν_k I), C], [Cᵀ, 0]], C holding each rim block's f_k (the rim's normal): an
// indefinite saddle-point matrix, so LU with partial pivoting. Gap rows alone make the
// conditions linear, solved in one iteration; rims converge quadratically. The result is
// returned only if it passes the sweeps' own stopping test (largest_sweep_change), which also
// rejects what a singular W_FF gives (rows of several primitive pairs between the same two
// bodies are linearly dependent, and the set's solution is then far from unique).
std::optional<Eigen::VectorXd> finish_on_active_set(
    const Eigen::MatrixXd& W, const Eigen::VectorXd& b, const std::vector<DualBlock>& blocks,
    std::vector<std::optional<DiskMinimizer>>& disks, Eigen::VectorXd x, double tolerance) {
  // Active sets tried: from the sweeps' point the set is usually right or a few rows off.
  constexpr int kActiveSets = 6;
  // Newton iterations on one set: quadratic convergence needs a handful; the bound ends a set
  // whose rims do not converge. A step below kSetStepTolerance of |x| is rounding.
  constexpr int kSetIterations = 8;
  constexpr double kSetStepTolerance = 1e-14;
  struct Rim {
    Eigen::Index row = 0;
    double bound = 0.0;
    double nu = 0.0;
  };
  std::vector<Eigen::Index> free_rows, last_free_rows, rim_rows, last_rim_rows;
  std::vector<Rim> rims;
  std::vector<Eigen::Index> position(static_cast<size_t>(W.rows()), -1);  // a row's place in F
  for (int set = 0; set < kActiveSets; ++set) {
    free_rows.clear();
    rims.clear();
    rim_rows.clear();
    const Eigen::VectorXd w = W * x - b;
    for (size_t k = 0; k < blocks.size(); ++k) {
      const DualBlock& block = blocks[k];
      const Eigen::Index i = block.row;
      if (block.bound < 0.0) {
        if (!(W(i, i) > 0.0)) continue;  // a row the system does not move stays as it is
        if (gap_row_minimizer(W, w, x, i) > 0.0) {
          free_rows.push_back(i);
        } else {
          x(i) = 0.0;
        }
        continue;
      }
      if (!(block.bound > 0.0)) continue;  // no friction to apply: x stays as it is
      free_rows.push_back(i);
      free_rows.push_back(i + 1);
      const Eigen::Vector2d c = friction_target(W, w, x, i);
      if (disks[k]->inside(c, block.bound)) continue;
      // On the rim, at the local minimiser f, where w_k = A f - c: ν from w_k + ν f = 0 in the
      // least-squares sense.
      const Eigen::Vector2d f = (*disks[k])(c, block.bound);
      x.segment<2>(i) = f;
      const Eigen::Vector2d pull = c - W.block<2, 2>(i, i) * f;  // -w_k at f
      rims.push_back({i, block.bound, std::max(0.0, pull.dot(f)) / f.squaredNorm()});
      rim_rows.push_back(i);
    }
    if (set > 0 && free_rows == last_free_rows && rim_rows == last_rim_rows) return std::nullopt;
    last_free_rows = free_rows;
    last_rim_rows = rim_rows;
    const Eigen::Index nf = static_cast<Eigen::Index>(free_rows.size());
    const Eigen::Index n = nf + static_cast<Eigen::Index>(rims.size());
    if (n == 0) return std::nullopt;
    std::fill(position.begin(), position.end(), -1);
    for (Eigen::Index j = 0; j < nf; ++j) position[static_cast<size_t>(free_rows[j])] = j;
    Eigen::MatrixXd J(n, n);
    Eigen::VectorXd residual(n);
    for (int iteration = 0; iteration < kSetIterations; ++iteration) {
      const Eigen::VectorXd wi = W * x - b;
      J.setZero();
      for (Eigen::Index p = 0; p < nf; ++p) {
        residual(p) = wi(free_rows[p]);
        for (Eigen::Index q = 0; q < nf; ++q) J(p, q) = W(free_rows[p], free_rows[q]);
      }
      for (size_t r = 0; r < rims.size(); ++r) {
        const Rim& rim = rims[r];
        const Eigen::Index p = position[static_cast<size_t>(rim.row)];
        const Eigen::Index q = nf + static_cast<Eigen::Index>(r);
        const Eigen::Vector2d f = x.segment<2>(rim.row);
        residual.segment<2>(p) += rim.nu * f;
        residual(q) = 0.5 * (f.squaredNorm() - rim.bound * rim.bound);
        J(p, p) += rim.nu;
        J(p + 1, p + 1) += rim.nu;
        J.block<2, 1>(p, q) = f;
        J.block<1, 2>(q, p) = f.transpose();
      }
      const Eigen::VectorXd delta = -J.partialPivLu().solve(residual);
      if (!delta.allFinite()) return std::nullopt;
      for (Eigen::Index p = 0; p < nf; ++p) x(free_rows[p]) += delta(p);
      for (size_t r = 0; r < rims.size(); ++r)
        rims[r].nu += delta(nf + static_cast<Eigen::Index>(r));
      if (rims.empty() || delta.norm() <= kSetStepTolerance * (1.0 + x.norm())) break;
    }
    if (largest_sweep_change(W, b, blocks, disks, x) <= tolerance) return x;
  }
  return std::nullopt;
}

}  // namespace

Eigen::VectorXd solve_contact_dual(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                                   const std::vector<DualBlock>& blocks, Eigen::VectorXd x,
                                   double tolerance, int max_sweeps, bool finish,
                                   DualStatistics* statistics) {
  std::vector<std::optional<DiskMinimizer>> disks(blocks.size());
  for (size_t k = 0; k < blocks.size(); ++k)
    if (blocks[k].bound >= 0.0) disks[k].emplace(W.block<2, 2>(blocks[k].row, blocks[k].row));
  DualStatistics local;
  DualStatistics& stats = statistics != nullptr ? *statistics : local;
  stats = DualStatistics{};
  // w = W x - b (the dual's gradient), kept up to date by the columns of each block that changes
  // (W is symmetric): a block that stays put costs nothing, where a dot product with its rows of
  // W at every sweep had been a quarter of a landing pile's step (compare_engines' pile of 100).
  Eigen::VectorXd w = W * x - b;
  int next_finish = kFirstFinishSweep;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    ++stats.sweeps;
    double largest = 0.0;
    for (size_t k = 0; k < blocks.size(); ++k) {
      const DualBlock& block = blocks[k];
      const Eigen::Index i = block.row;
      if (block.bound < 0.0) {
        if (!(W(i, i) > 0.0)) continue;  // a row the system does not move
        const double next = gap_row_minimizer(W, w, x, i);
        const double change = next - x(i);
        if (change == 0.0) continue;
        largest = std::max(largest, std::abs(change) * block.weight);
        x(i) = next;
        w += change * W.col(i);
        continue;
      }
      const Eigen::Vector2d next = (*disks[k])(friction_target(W, w, x, i), block.bound);
      const Eigen::Vector2d delta = next - x.segment<2>(i);
      if (delta.isZero(0.0)) continue;
      largest = std::max(largest, delta.norm() * block.weight);
      x.segment<2>(i) = next;
      w += W.middleCols<2>(i) * delta;
    }
    if (largest <= tolerance) {
      stats.converged = true;
      break;
    }
    // Sweeps that have not converged by now are usually past choosing the active set and
    // creeping along an ill-conditioned W: finish with Newton on that set (at growing intervals,
    // as each try costs about as much as a sweep per row of W).
    if (finish && stats.sweeps == next_finish && W.rows() <= kFinishMaxRows) {
      next_finish *= kFinishSweepGrowth;
      ++stats.finish_tries;
      if (std::optional<Eigen::VectorXd> finished =
              finish_on_active_set(W, b, blocks, disks, x, tolerance)) {
        stats.finished = true;
        stats.converged = true;
        return *finished;
      }
    }
  }
  return x;
}

}  // namespace tumble
