#include "solver/friction_kinks.hpp"

#include "solver/delassus.hpp"
#include "tumble/assert.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace tumble {

namespace {

// Block coordinate descent stops when a sweep changes no force by more than this fraction of the
// largest bound, or after kDualSweeps sweeps (the prox step only needs a direction; an inexact f
// still gives a descent direction, the line search sees the true energy).
constexpr double kDualTolerance = 1e-12;
constexpr int kDualSweeps = 500;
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

// The handled contacts' DOF columns: for each side with a DOF block, its first global index.
struct ContactColumns {
  size_t term = 0;
  std::array<int, 2> offsets{-1, -1};
  Eigen::Matrix<double, 2, 12> jacobian;
};

std::array<int, 2> dof_offsets(const FrictionTerm& term, const NewtonSystem& system) {
  std::array<int, 2> out{-1, -1};
  const std::array<int, 2> bodies = term.bodies();
  for (int side = 0; side < 2; ++side) {
    const int block = system.dof_block(bodies[static_cast<size_t>(side)]);
    if (block >= 0) out[static_cast<size_t>(side)] = 6 * block;
  }
  return out;
}

// J d for one contact.
Eigen::Vector2d apply(const Eigen::Matrix<double, 2, 12>& J, const std::array<int, 2>& offsets,
                      const Eigen::VectorXd& d) {
  Eigen::Vector2d out = Eigen::Vector2d::Zero();
  for (int side = 0; side < 2; ++side)
    if (offsets[static_cast<size_t>(side)] >= 0)
      out += J.middleCols<6>(6 * side) * d.segment<6>(offsets[static_cast<size_t>(side)]);
  return out;
}

}  // namespace

Eigen::VectorXd solve_friction_dual(const Eigen::MatrixXd& W, const Eigen::VectorXd& b,
                                    const std::vector<double>& bounds, Eigen::VectorXd f) {
  const int m = static_cast<int>(bounds.size());
  const double largest = bounds.empty() ? 0.0 : *std::max_element(bounds.begin(), bounds.end());
  std::vector<DiskMinimizer> disks;
  disks.reserve(static_cast<size_t>(m));
  for (int i = 0; i < m; ++i) disks.emplace_back(W.block<2, 2>(2 * i, 2 * i));
  // g = W f, kept up to date by the two columns of each contact whose force changes (W is
  // symmetric, solver/delassus.hpp), instead of a product with its two rows at every sweep.
  Eigen::VectorXd g = W * f;
  for (int sweep = 0; sweep < kDualSweeps; ++sweep) {
    double change = 0.0;
    for (int i = 0; i < m; ++i) {
      // c_i = b_i - Σ_{j≠i} W_ij f_j
      const Eigen::Vector2d c = b.segment<2>(2 * i) - g.segment<2>(2 * i) +
                                W.block<2, 2>(2 * i, 2 * i) * f.segment<2>(2 * i);
      const Eigen::Vector2d next = disks[static_cast<size_t>(i)](c, bounds[static_cast<size_t>(i)]);
      const Eigen::Vector2d delta = next - f.segment<2>(2 * i);
      if (delta.isZero(0.0)) continue;
      change = std::max(change, delta.norm());
      f.segment<2>(2 * i) = next;
      g += W.middleCols<2>(2 * i) * delta;
    }
    if (change <= kDualTolerance * largest) break;
  }
  return f;
}

void FrictionKinks::begin(const std::vector<FrictionTerm>& friction) {
  flagged_.assign(friction.size(), 0);
  handled_.assign(friction.size(), 0);
  last_slip_.assign(friction.size(), Eigen::Vector2d::Zero());
  has_last_slip_.assign(friction.size(), 0);
  handled_count_ = 0;
}

void FrictionKinks::observe(const std::vector<FrictionTerm>& friction, const Poses& poses) {
  handled_count_ = 0;
  for (size_t i = 0; i < friction.size(); ++i) {
    handled_[i] = 0;
    if (!friction[i].active()) continue;
    const Eigen::Vector2d u = friction[i].slip(poses);
    if (has_last_slip_[i] != 0 && u.dot(last_slip_[i]) < 0.0) flagged_[i] = 1;
    last_slip_[i] = u;
    has_last_slip_[i] = 1;
    if (flagged_[i] != 0 && u.norm() >= friction[i].slip_distance) {
      handled_[i] = 1;
      ++handled_count_;
    }
  }
}

void FrictionKinks::release() {
  std::fill(handled_.begin(), handled_.end(), 0);
  handled_count_ = 0;
}

bool FrictionKinks::flag_reversals(const std::vector<FrictionTerm>& friction, const Poses& poses,
                                   const NewtonSystem& system, const Eigen::VectorXd& d) {
  bool changed = false;
  for (size_t i = 0; i < friction.size(); ++i) {
    const FrictionTerm& term = friction[i];
    if (handled_[i] != 0 || !term.active()) continue;
    const Eigen::Vector2d& u = last_slip_[i];     // observe() took it at these poses
    if (u.norm() < term.slip_distance) continue;  // smooth here: the exact Hessian is right
    const Eigen::Vector2d du = apply(term.slip_jacobian(poses), dof_offsets(term, system), d);
    if (u.dot(u + du) >= 0.0) continue;
    flagged_[i] = 1;
    handled_[i] = 1;
    ++handled_count_;
    changed = true;
  }
  return changed;
}

bool FrictionKinks::prox_step(const std::vector<FrictionTerm>& friction, const Poses& poses,
                              const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d,
                              Eigen::VectorXd& gradient) const {
  std::vector<ContactColumns> contacts;
  std::vector<double> bounds;
  for (size_t i = 0; i < friction.size(); ++i) {
    if (handled_[i] == 0) continue;
    contacts.push_back({i, dof_offsets(friction[i], system), friction[i].slip_jacobian(poses)});
    bounds.push_back(friction[i].bound());
  }
  const int m = static_cast<int>(contacts.size());
  // Row 2k + r is row r of contact k's slip Jacobian; Y = H⁻¹ Jᵀ and W = J Y group by group
  // (solver/delassus.hpp: contacts of bodies that the system does not couple are independent).
  std::vector<ConstraintRow> rows(2 * static_cast<size_t>(m));
  for (int k = 0; k < m; ++k) {
    const ContactColumns& c = contacts[static_cast<size_t>(k)];
    for (int row = 0; row < 2; ++row) {
      ConstraintRow& r = rows[2 * static_cast<size_t>(k) + static_cast<size_t>(row)];
      for (int side = 0; side < 2; ++side)
        if (c.offsets[static_cast<size_t>(side)] >= 0)
          r.blocks[static_cast<size_t>(side)] = c.offsets[static_cast<size_t>(side)] / 6;
      r.values = c.jacobian.row(row).transpose();
    }
  }
  const DelassusGroups delassus(system, solver, rows, kMaxDenseGroupRows,
                                DelassusGroups::OverBound::skip_all);
  for (const DelassusGroups::Group& group : delassus.groups())
    if (!group.dense) return false;
  Eigen::VectorXd step = Eigen::VectorXd::Zero(d.size());
  Eigen::VectorXd current(2 * m);  // the handled contacts' forces μλ û, below
  for (int k = 0; k < m; ++k) {
    const Eigen::Vector2d u = friction[contacts[static_cast<size_t>(k)].term].slip(poses);
    current.segment<2>(2 * k) = bounds[static_cast<size_t>(k)] * u / u.norm();
  }
  for (const DelassusGroups::Group& group : delassus.groups()) {
    // A contact's two rows share their blocks, so they are adjacent in its group: contact
    // group.rows[2j] / 2.
    const int contacts_here = static_cast<int>(group.rows.size()) / 2;
    TUMBLE_ASSERT(2 * contacts_here == static_cast<int>(group.rows.size()),
                  "a contact's two rows are in one group");
    std::vector<double> group_bounds(static_cast<size_t>(contacts_here));
    Eigen::VectorXd b(2 * contacts_here), start(2 * contacts_here);
    Eigen::MatrixXd W = 0.5 * (group.delassus + group.delassus.transpose());
    for (int j = 0; j < contacts_here; ++j) {
      const int k = group.rows[2 * static_cast<size_t>(j)] / 2;
      const ContactColumns& c = contacts[static_cast<size_t>(k)];
      b.segment<2>(2 * j) = friction[c.term].slip(poses) + apply(c.jacobian, c.offsets, d);
      start.segment<2>(2 * j) = current.segment<2>(2 * k);
      group_bounds[static_cast<size_t>(j)] = bounds[static_cast<size_t>(k)];
      // The compliance ε/μλ of each contact (a Huber smoothing of width ε of its Coulomb term,
      // the width of D's smooth zone) keeps the dual strictly convex where the contacts are
      // redundant (four corners of a face give 8 rows for 3 tangential DOFs).
      const double compliance = friction[c.term].slip_distance / bounds[static_cast<size_t>(k)];
      W(2 * j, 2 * j) += compliance;
      W(2 * j + 1, 2 * j + 1) += compliance;
    }
    // Outside its zone a handled contact's force (its gradient in u) is μλ û. It starts the
    // dual: at a stationary point of E it solves the dual exactly (b - W f = u - compliance f is
    // parallel to f), so the prox step is zero there however few sweeps are done.
    const Eigen::VectorXd f = solve_friction_dual(W, b, group_bounds, start);
    delassus.add_response(group, f, step);
  }
  d -= step;
  for (int k = 0; k < m; ++k) {
    const ContactColumns& c = contacts[static_cast<size_t>(k)];
    for (int side = 0; side < 2; ++side)
      if (c.offsets[static_cast<size_t>(side)] >= 0)
        gradient.segment<6>(c.offsets[static_cast<size_t>(side)]) +=
            c.jacobian.middleCols<6>(6 * side).transpose() * current.segment<2>(2 * k);
  }
  return true;
}

}  // namespace tumble
