#include "solver/friction_kinks.hpp"

#include "solver/contact_dual.hpp"
#include "solver/delassus.hpp"
#include "tumble/assert.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace tumble {

namespace {

// Block coordinate descent stops when a sweep changes no force by more than this fraction of the
// largest bound, or after kDualSweeps sweeps (the prox step only needs a direction; an inexact f
// still gives a descent direction, the line search sees the true energy).
constexpr double kDualTolerance = 1e-12;
constexpr int kDualSweeps = 500;
// The prox step's duals are finished by Newton on their active set (solver/contact_dual.hpp);
// the gap-limited directions' are not (solver/newton.cpp). Measured (docs/performance.md, "stop
// 50"): with the finish on both, compare_engines' pile of 100 boxes took 105 -> 114 Newton
// iterations and its pile of 1,000 at 4/15 123 -> 140; on the prox duals alone 105 and 121, and
// the generated piles kept most of the gain (landings of piles of 50 from the same states: 30.1 s
// with both, 31.9 s with the prox duals alone, 39.6 s with neither).
constexpr bool kFinishDual = true;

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
  const double largest = bounds.empty() ? 0.0 : *std::max_element(bounds.begin(), bounds.end());
  std::vector<DualBlock> blocks;
  for (size_t i = 0; i < bounds.size(); ++i)
    blocks.push_back({2 * static_cast<int>(i), bounds[i], 1.0});
  return solve_contact_dual(W, b, blocks, std::move(f), kDualTolerance * largest, kDualSweeps,
                            kFinishDual);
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
                              Eigen::VectorXd& gradient, ProxContacts* kept) const {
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
  Eigen::VectorXd slips(2 * m);    // the handled contacts' slips u
  Eigen::VectorXd current(2 * m);  // and their forces μλ û
  Eigen::VectorXd forces(2 * m);   // the dual's solution
  std::vector<double> compliances(static_cast<size_t>(m));
  for (int k = 0; k < m; ++k) {
    const Eigen::Vector2d u = friction[contacts[static_cast<size_t>(k)].term].slip(poses);
    slips.segment<2>(2 * k) = u;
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
      b.segment<2>(2 * j) = slips.segment<2>(2 * k) + apply(c.jacobian, c.offsets, d);
      start.segment<2>(2 * j) = current.segment<2>(2 * k);
      group_bounds[static_cast<size_t>(j)] = bounds[static_cast<size_t>(k)];
      // The compliance ε/μλ of each contact (a Huber smoothing of width ε of its Coulomb term,
      // the width of D's smooth zone) keeps the dual strictly convex where the contacts are
      // redundant (four corners of a face give 8 rows for 3 tangential DOFs).
      const double compliance = friction[c.term].slip_distance / bounds[static_cast<size_t>(k)];
      compliances[static_cast<size_t>(k)] = compliance;
      W(2 * j, 2 * j) += compliance;
      W(2 * j + 1, 2 * j + 1) += compliance;
    }
    // Outside its zone a handled contact's force (its gradient in u) is μλ û. It starts the
    // dual: at a stationary point of E it solves the dual exactly (b - W f = u - compliance f is
    // parallel to f), so the prox step is zero there however few sweeps are done.
    const Eigen::VectorXd f = solve_friction_dual(W, b, group_bounds, start);
    delassus.add_response(group, f, step);
    for (int j = 0; j < contacts_here; ++j)
      forces.segment<2>(group.rows[2 * static_cast<size_t>(j)]) = f.segment<2>(2 * j);
  }
  if (kept != nullptr) {
    kept->rows = std::move(rows);
    kept->bounds = bounds;
    kept->compliances = std::move(compliances);
    kept->slips = std::move(slips);
    kept->forces = std::move(forces);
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
