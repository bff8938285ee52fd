#include "solver/contact_dual.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace tumble {

namespace {

// Newton on the secular equation converges monotonically and quadratically; 60 iterations is a
// bound that rounding alone could reach, not a tuned figure.
constexpr int kSecularIterations = 60;

// argmin ½ fᵀ A f - cᵀ f over |f| <= R, A 2x2 symmetric positive definite: the unconstrained
// minimiser if it lies in the disk, else f(ν) = (A + ν I)⁻¹ c with |f(ν)| = R, ν > 0, found by
// Newton on the secular equation 1/R - 1/|f(ν)| = 0 (Moré & Sorensen 1983), which is concave
// in ν and so converges monotonically from ν = 0. A is a contact's diagonal block of W, the same
// at every sweep of the dual: its factor and eigenbasis are computed once (the eigensolver at
// every sweep had been a tenth of the dual's time).
class DiskMinimizer {
 public:
  explicit DiskMinimizer(const Eigen::Matrix2d& A) : A_(A), llt_(A) {}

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

}  // namespace

Eigen::VectorXd solve_contact_dual(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                                   const std::vector<DualBlock>& blocks, Eigen::VectorXd x,
                                   double tolerance, int max_sweeps) {
  std::vector<std::optional<DiskMinimizer>> disks(blocks.size());
  for (size_t k = 0; k < blocks.size(); ++k)
    if (blocks[k].bound >= 0.0) disks[k].emplace(W.block<2, 2>(blocks[k].row, blocks[k].row));
  // w = W x - b (the dual's gradient), kept up to date by the columns of each block that changes
  // (W is symmetric): a block that stays put costs nothing, where a dot product with its rows of
  // W at every sweep had been a quarter of a landing pile's step (compare_engines' pile of 100).
  Eigen::VectorXd w = W * x - b;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    double largest = 0.0;
    for (size_t k = 0; k < blocks.size(); ++k) {
      const DualBlock& block = blocks[k];
      const Eigen::Index i = block.row;
      if (block.bound < 0.0) {
        if (!(W(i, i) > 0.0)) continue;  // a row the system does not move
        const double next = std::max(0.0, x(i) - w(i) / W(i, i));
        const double change = next - x(i);
        if (change == 0.0) continue;
        largest = std::max(largest, std::abs(change) * block.weight);
        x(i) = next;
        w += change * W.col(i);
        continue;
      }
      // argmin over the disk of ½ yᵀ A y - cᵀ y, A = W_kk, c = A x_k - w_k.
      const Eigen::Vector2d c = W.block<2, 2>(i, i) * x.segment<2>(i) - w.segment<2>(i);
      const Eigen::Vector2d next = (*disks[k])(c, block.bound);
      const Eigen::Vector2d delta = next - x.segment<2>(i);
      if (delta.isZero(0.0)) continue;
      largest = std::max(largest, delta.norm() * block.weight);
      x.segment<2>(i) = next;
      w += W.middleCols<2>(i) * delta;
    }
    if (largest <= tolerance) break;
  }
  return x;
}

}  // namespace tumble
