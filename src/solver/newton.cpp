#include "tumble/solver/newton.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>

#include "math/parallel.hpp"
#include "solver/contact_dual.hpp"
#include "solver/delassus.hpp"
#include "solver/friction_kinks.hpp"
#include "solver/motor_kinks.hpp"
#include "tumble/assert.hpp"
#include "tumble/so3.hpp"

namespace tumble {

namespace {

// The relative damping σ of an indefinite exact Hessian, H + σ diag(H), tried in turn before the
// projected Hessian (minimize). Above 1e-3 the damped step would no longer bound the gradient as
// the exact one does, and the projected Hessian takes over. Each try is one numeric
// factorisation; on 16 generated piles of 20 (60 steps each) the damping took 66,323 -> 62,859
// Newton iterations, and 2 -> 0 steps not converged (docs/contact.md, "Limits").
constexpr std::array<double, 4> kExactDampings = {1e-6, 1e-5, 1e-4, 1e-3};

// The line search's expansion of a full step taken on a damped or projected Hessian
// (minimize): it doubles the step while the energy keeps falling, up to this factor. A
// modified Hessian can overstate the curvature along the step many times over (a light body
// pressed by a heavy one crept at 0.9985 per iteration, docs/contact.md "Expanded steps"), and
// the full step then decreases the energy by about -g·d, twice the model's -½ g·d. 2^10: in
// that trace no iteration took more than 2^7.
constexpr double kMaxExpansion = 1024.0;
// The full step's energy decrease, as a fraction of -g·d, from which the step is expanded: the
// quadratic model predicts 0.5 of it, an energy with no curvature along d gives 1.
constexpr double kExpansionDecrease = 0.9;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Configuration after a step of length alpha along d from `base`.
void step_poses(const Poses& base, const NewtonSystem& system, const Eigen::VectorXd& d,
                double alpha, Poses& out) {
  for (size_t b = 0; b < base.size(); ++b) {
    out[b] = base[b];
    const int block = system.dof_block(static_cast<int>(b));
    if (block < 0) continue;
    out[b].x += alpha * d.segment<3>(6 * block);
    out[b].omega += alpha * d.segment<3>(6 * block + 3);
  }
}

// R0 <- exp(w) R0, w <- 0 (the rotation is unchanged; only its parametrization moves).
void recenter(BodyPose& pose) {
  if (pose.at_identity()) return;
  pose.R0 = so3::exp(pose.omega) * pose.R0;
  pose.omega.setZero();
  TUMBLE_ASSERT(so3::is_rotation(pose.R0, 1e-6), "re-centred reference rotation");
}

// Largest alpha in [0, 1] with |w + alpha d| <= bound (|w| <= bound holds on entry).
double rotation_bound_step(const Eigen::Vector3d& w, const Eigen::Vector3d& d, double bound) {
  const double a = d.squaredNorm();
  if ((w + d).norm() <= bound || a == 0.0) return 1.0;
  const double b = 2.0 * w.dot(d);
  const double c = w.squaredNorm() - bound * bound;  // <= 0
  return (-b + std::sqrt(std::max(0.0, b * b - 4.0 * a * c))) / (2.0 * a);
}

}  // namespace

void assemble(const EnergyTerms& terms, const Poses& poses, HessianKind kind, NewtonSystem& system,
              const std::vector<char>* skip_friction) {
  system.clear();
  // Each term's derivatives on any thread, added to the system in term order (threads.hpp).
  thread_local std::vector<TermDerivatives> buffer;
  terms.for_each_list(
      [&](const auto& list, const std::vector<char>* skip) {
        parallel_in_order(
            list.size(), buffer,
            [&](size_t i, TermDerivatives& d) {
              using Term = std::decay_t<decltype(list[i])>;
              if constexpr (std::is_same_v<Term, FrictionTerm>) {
                // A term the prox step treats: its slip's curvature only (newton.hpp).
                const bool prox = skip != nullptr && (*skip)[i] != 0;
                d = prox ? list[i].slip_curvature(poses, kind) : list[i].derivatives(poses, kind);
              } else {
                d = list[i].derivatives(poses, kind);
              }
            },
            [&](size_t, const TermDerivatives& d) { system.add(d); });
      },
      skip_friction);
}

namespace {

// OpenBLAS "factorises" a matrix holding NaN: check before factorising.
bool finite_system(const NewtonSystem& system) {
  if (!system.gradient().allFinite()) return false;
  for (double v : system.hessian_values())
    if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

Poses stepped_poses(const Poses& base, const NewtonSystem& system, const Eigen::VectorXd& d) {
  Poses out = base;
  step_poses(base, system, d, 1.0, out);
  for (BodyPose& pose : out) recenter(pose);
  return out;
}

double scaled_step_size(const Eigen::VectorXd& d, int blocks, const NewtonSettings& settings) {
  double size = 0.0;
  for (int b = 0; b < blocks; ++b)
    size = std::max(
        {size, d.segment<3>(6 * b).norm() / settings.length_scale, d.segment<3>(6 * b + 3).norm()});
  return size;
}

bool gap_limited_direction(ConfigurationTerms& configuration_terms, const Poses& poses,
                           const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d,
                           const ProxContacts* prox) {
  // Rounds of the correction: each measures the pairs' gaps at the full step of the last
  // direction and limits again. Measured on mixed piles of seeds 2 and 4 (60 steps at 1/60,
  // every direction offered): 82 % and 76 % of them need no limit; of the others, half settle
  // within 5 rounds and half stop at this cap, their last direction unchecked (the
  // time-of-impact bound and the exact check of the line search still guard it).
  constexpr int kCorrectionRounds = 6;
  // Projected Gauss-Seidel on the rows' Delassus matrix, to a relative change of 1e-12.
  constexpr int kGaussSeidelSweeps = 200;
  constexpr double kGaussSeidelTolerance = 1e-12;
  Poses trial = poses;
  step_poses(poses, system, d, 1.0, trial);
  std::vector<ConfigurationTerms::GapRow> rows;
  configuration_terms.gap_rows(poses, trial, rows);
  if (rows.empty()) return false;
  // A row's gradient over the system's DOFs: two blocks of six (-1: the world or a fixed body).
  auto constraint_row = [&](const ConfigurationTerms::GapRow& row) {
    ConstraintRow r;
    r.values = row.gradient;
    for (int side = 0; side < 2; ++side)
      if (row.bodies[side] != kWorld) r.blocks[side] = system.dof_block(row.bodies[side]);
    return r;
  };
  const size_t n = rows.size();
  constexpr size_t kFree = static_cast<size_t>(-1);
  std::vector<size_t> slot(n, kFree);      // a constrained row's index in active
  std::vector<double> correction(n, 0.0);  // linear minus true gap at the last direction
  std::vector<size_t> active;              // rows with a constraint
  std::vector<ConstraintRow> a;            // their gradients a_i
  std::vector<double> lambda, gaps;
  // Rows of a group too large to form (solver/delassus.hpp): left to the time-of-impact bound
  // and the exact check for the rest of the rounds, unconstrained.
  std::vector<char> left_to_bound(n, 0);
  Eigen::VectorXd limited = d;
  Eigen::VectorXd friction_forces = prox != nullptr ? prox->forces : Eigen::VectorXd();
  // The rounds' responses, solved once each over the one factor: a gap row's key is its index
  // in `active`, a prox row's n + its index.
  ResponseCache responses;
  std::vector<size_t> keys;
  bool changed = false;
  for (int round = 0; round < kCorrectionRounds; ++round) {
    if (round > 0) step_poses(poses, system, limited, 1.0, trial);
    configuration_terms.row_gaps(trial, gaps);
    // Go on while a gap falls below τ of its value, or a constrained one stays above twice that
    // (its correction, from a longer direction, was too large).
    bool violated = false;
    for (size_t i = 0; i < n; ++i) {
      if (left_to_bound[i] != 0) continue;
      const bool keeps = gaps[i] >= kKeptGapFraction * rows[i].gap;
      const bool constrained = slot[i] != kFree;
      const bool loose =
          constrained && lambda[slot[i]] > 0.0 && gaps[i] > 2.0 * kKeptGapFraction * rows[i].gap;
      violated = violated || !keeps || loose;
      if (keeps && !constrained) continue;
      const ConstraintRow r = constraint_row(rows[i]);
      // The gap's nonlinearity at this direction (the linear gap minus the true one).
      correction[i] = std::max(0.0, rows[i].gap + r.dot(limited) - gaps[i]);
      if (constrained) continue;
      slot[i] = active.size();
      active.push_back(i);
      a.push_back(r);
      lambda.push_back(0.0);
    }
    if (!violated) break;
    // Constraint i: a_i·d' + (1 - τ) gap_i - correction_i >= 0, with d' = d + Σ λ_j H⁻¹ a_j,
    // solved group by group (solver/delassus.hpp: W is block diagonal over them). With a prox
    // step, its contacts' rows follow, negated (a force f moves d by -H⁻¹ Jᵀ f), their forces
    // starting from and measured against the prox step's (d already holds their response).
    std::vector<ConstraintRow> all = a;
    const size_t gap_count = a.size();
    if (prox != nullptr)
      for (const ConstraintRow& row : prox->rows) {
        all.push_back(row);
        all.back().values = -row.values;
      }
    keys.resize(all.size());
    for (size_t k = 0; k < all.size(); ++k) keys[k] = k < gap_count ? k : n + (k - gap_count);
    const DelassusGroups delassus(system, solver, all, kMaxDenseGroupRows,
                                  DelassusGroups::OverBound::skip_group, {&responses, &keys});
    Eigen::VectorXd candidate = d;
    bool solved = false;
    for (const DelassusGroups::Group& group : delassus.groups()) {
      auto gap_row = [&](size_t t) { return static_cast<size_t>(group.rows[t]) < gap_count; };
      if (!group.dense) {  // its friction keeps the prox step's forces
        for (size_t t = 0; t < group.rows.size(); ++t) {
          if (!gap_row(t)) continue;
          lambda[static_cast<size_t>(group.rows[t])] = 0.0;
          left_to_bound[active[static_cast<size_t>(group.rows[t])]] = 1;
        }
        continue;
      }
      solved = true;
      const Eigen::Index m = group.delassus.rows();
      const Eigen::MatrixXd& delassus_w = group.delassus;
      Eigen::VectorXd x(m), reference = Eigen::VectorXd::Zero(m), offset(m);
      Eigen::VectorXd compliance = Eigen::VectorXd::Zero(m);  // Σ, the friction rows' smoothing
      std::vector<DualBlock> blocks;
      for (Eigen::Index i = 0; i < m; ++i) {
        const size_t k = static_cast<size_t>(group.rows[static_cast<size_t>(i)]);
        if (gap_row(static_cast<size_t>(i))) {
          const size_t row = active[k];
          offset(i) = (1.0 - kKeptGapFraction) * rows[row].gap - correction[row];
          x(i) = lambda[k];
          blocks.push_back({static_cast<int>(i), -1.0, delassus_w(i, i)});
          continue;
        }
        const Eigen::Index r = static_cast<Eigen::Index>(k - gap_count);  // 2 contact + row
        const size_t contact = static_cast<size_t>(r / 2);
        offset(i) = -prox->slips(r);
        reference(i) = prox->forces(r);
        x(i) = friction_forces(r);
        compliance(i) = prox->compliances[contact];
        if (r % 2 == 0)  // a contact's two rows are adjacent (they share their blocks)
          blocks.push_back({static_cast<int>(i), prox->bounds[contact],
                            std::max(delassus_w(i, i), delassus_w(i + 1, i + 1)) + compliance(i)});
      }
      // The dual min ½ xᵀ (W + Σ) x + xᵀ (C d + offset - W reference), Σ the friction rows'
      // compliance (the prox step's smoothing, friction_kinks.cpp).
      const Eigen::VectorXd b = -(delassus.apply(group, d) + offset - delassus_w * reference);
      Eigen::MatrixXd W = delassus_w;
      W.diagonal() += compliance;
      const double scale = 1.0 + b.cwiseAbs().maxCoeff();
      x = solve_contact_dual(W, b, blocks, x, kGaussSeidelTolerance * scale, kGaussSeidelSweeps);
      for (Eigen::Index i = 0; i < m; ++i) {
        const size_t k = static_cast<size_t>(group.rows[static_cast<size_t>(i)]);
        if (gap_row(static_cast<size_t>(i)))
          lambda[k] = x(i);
        else
          friction_forces(static_cast<Eigen::Index>(k - gap_count)) = x(i);
      }
      delassus.add_response(group, x - reference, candidate);
    }
    if (!solved) break;
    limited = std::move(candidate);
    changed = true;
  }
  if (changed) d = limited;
  return changed;
}

namespace {

// Newton's stop on its error estimate, after the a-posteriori estimate |x_{k+1} - x*| <=
// θ/(1 - θ) |d_k| of Deuflhard 2004 ("Newton Methods for Nonlinear Problems", Sec. 2.1, his
// error-oriented Newton), there with θ from the simplified Newton correction at x_{k+1}, here
// from the last two corrections: two full steps of the exact Hessian in a row, d_{k-1} then d_k,
// contract by θ = |d_k| / |d_{k-1}|, and in Newton's quadratic phase the next contraction is
// smaller still (θ_{k+1} ≈ θ_k |d_k| / |d_{k-1}|), so θ/(1 - θ) |d_k| over-estimates what is
// left after d_k. A solve stops after d_k when that is below kEstimatedErrorFraction
// of solver.tolerance, instead of computing d_{k+1} (an assembly and a factorisation) only to
// find it below the tolerance. The estimate is trusted only where the contraction is that of
// the quadratic phase (θ <= kQuadraticContraction). A resting pyramid's steps had been
// 4.4e-7, 2.5e-9, 3.3e-13 (θ = 5.7e-3 at the second, 1.4e-11 estimated and 3.3e-13 found);
// compare_engines' pyramid at h = 4/15 takes 103 -> 74 Newton iterations (docs/performance.md,
// "stop 51"). A tenth of the tolerance: at the tolerance itself, a trapezoidal box dropped on
// the ground (Trapezoidal.DroppedBoxGainsNoEnergyOnImpact, whose rule does not damp what each
// solve leaves) vibrated on at 1.1e-6 of its energy scale against 2e-7; at a tenth, within it.
constexpr double kQuadraticContraction = 0.1;
constexpr double kEstimatedErrorFraction = 0.1;

}  // namespace

NewtonResult minimize(const EnergyTerms& terms, const NewtonSettings& settings, Poses& poses,
                      NewtonSystem& system, CholmodSolver& solver,
                      ConfigurationTerms* configuration_terms, double entry_step) {
  NewtonResult result;
  for (const BodyPose& pose : poses)  // a step never carries an invalid state into Newton
    TUMBLE_ASSERT(pose.x.allFinite() && pose.omega.allFinite() && so3::is_rotation(pose.R0, 1e-6),
                  "a finite configuration with rotation references enters Newton");
  if (system.blocks() == 0) {
    result.converged = true;
    result.stop = NewtonStop::converged;
    return result;
  }
  const bool fixed_reference = settings.parametrization == Parametrization::fixed_reference;
  Poses trial = poses;
  Poses expanded = poses;                 // the line search's expanded trials
  std::vector<double> expansion_factors;  // their time-of-impact bounds
  auto energy_at = [&](const Poses& q) {
    return terms.value(q) + (configuration_terms != nullptr ? configuration_terms->value(q) : 0.0);
  };
  double energy = energy_at(poses);
  std::vector<double> factors;
  FrictionKinks kinks;
  kinks.begin(terms.friction);

  // Assembles the system at `poses` without the friction contacts that the prox step treats,
  // and factorises it. The exact Hessian first: where it is positive definite (always near a
  // minimum, since the inertia blocks are) Newton converges quadratically. Where the Cholesky
  // factorisation reports it indefinite: with contacts in the prox step, their curvature across
  // the slip added; then that Hessian damped; then the per-term PSD-projected Hessian; should
  // rounding make even that fail, a growing diagonal shift (relative to the largest diagonal
  // entry) turns the step towards gradient descent.
  double shift = 0.0;          // > 0 only when even the projected Hessian needed regularising
  std::vector<double> damped;  // the exact Hessian's values (with the prox curvature), damped
  bool projected = false;      // this iteration's exact Hessian was indefinite (counted once)
  // Factorises a modified Hessian; where it is positive definite the iteration counts as
  // projected and in `counter` (which modification it took).
  auto factorize_modified = [&](const std::vector<double>& values, int& counter) {
    const auto start = Clock::now();
    const bool factorized = solver.factorize(values);
    result.timings.factorization += seconds_since(start);
    if (!factorized) return false;
    if (!projected) ++result.projected_iterations;
    projected = true;
    ++counter;
    return true;
  };
  // False (with the reason in result.stop) when the system gives no direction: the solve ends.
  auto assemble_and_factorize = [&]() {
    auto assemble_here = [&](HessianKind kind) {
      const auto start = Clock::now();
      assemble(terms, poses, kind, system, &kinks.handled());
      if (configuration_terms != nullptr) configuration_terms->add_derivatives(poses, kind, system);
      result.timings.assembly += seconds_since(start);
    };
    shift = 0.0;
    assemble_here(HessianKind::exact);
    if (!finite_system(system)) {
      result.invalid = true;
      result.stop = NewtonStop::invalid_system;
      return false;
    }
    auto start = Clock::now();
    const bool factorized = solver.factorize(system.hessian_values());
    result.timings.factorization += seconds_since(start);
    if (factorized) return true;
    // Indefinite with contacts in the prox step: first their friction's curvature across the
    // slip (FrictionTerm::slip_hessian), which the prox step's model would otherwise lack in its
    // H and which the true energy has. Traced on a generated pile of 20 (seed 17, step 20, a 4 g
    // hull squeezed under heavier bodies, seven contacts in the prox step): the exact Hessian
    // without it had a negative eigenvalue, -8.8e-5 of its diagonal, along a direction in which
    // the energy's second difference is +1.7e-3 of it; damped instead (below), Newton crept at
    // 0.9985 per iteration. The prox step's own Coulomb term |u + J d| then counts that curvature
    // twice, which leaves the sticking contacts' step along the slip exact (the curvature is zero
    // along û) and at most halves the steps across it. Proximal Newton converges with any
    // positive definite model (Lee, Sun & Saunders 2014), and its step stays zero exactly at a
    // stationary point, so this step counts for convergence as the exact one does.
    if (kinks.any_handled()) {
      const auto curvature_start = Clock::now();
      const std::vector<char>& handled = kinks.handled();
      for (size_t i = 0; i < handled.size(); ++i)
        if (handled[i] != 0) system.add(terms.friction[i].slip_hessian(poses));
      result.timings.assembly += seconds_since(curvature_start);
      if (factorize_modified(system.hessian_values(), result.curved_iterations)) return true;
    }
    // Indefinite, but often barely: near a solution the terms' curvature is positive but for
    // the negative geometric stiffness of a few contacts (a barrier's force on the curvature of
    // its distance, a friction force on that of its slip), which the inertia outweighs at the
    // solution only with the handled contacts' friction, which the prox step keeps out of H.
    // The exact Hessian damped, H + σ diag(H) with σ up to 1e-3 (kExactDampings), keeps Newton's
    // fast convergence there, where the projected one (every term's negative part dropped)
    // converges linearly: traced on a generated pile of 20 (seed 20, step 19), 100 iterations at
    // a rate of 0.87 per iteration, every one projected. Its step counts for convergence: with
    // σ <= 1e-3, |g| <= |(H + σ diag(H)) d| bounds the gradient by the step as H's own would.
    for (const double sigma : kExactDampings) {
      damped = system.hessian_values();
      const SparsePattern& p = system.pattern();
      for (int c = 0; c < p.size; ++c)
        damped[static_cast<size_t>(p.column_starts[static_cast<size_t>(c)])] *= 1.0 + sigma;
      if (factorize_modified(damped, result.damped_iterations)) return true;
    }
    if (!projected) ++result.projected_iterations;
    projected = true;
    assemble_here(HessianKind::projected);
    start = Clock::now();
    // At most 12 decades of shift; a matrix that still does not factorise holds NaN or Inf
    // (e.g. a contact at zero gap), and the solve ends as not converged.
    for (int attempt = 0; !solver.factorize(system.hessian_values(), shift); ++attempt) {
      if (attempt == 12) {
        result.timings.factorization += seconds_since(start);
        result.stop = NewtonStop::not_factorizable;
        return false;
      }
      double max_diagonal = 0.0;
      const SparsePattern& p = system.pattern();
      for (int c = 0; c < p.size; ++c)
        max_diagonal = std::max(
            max_diagonal,
            system.hessian_values()[static_cast<size_t>(p.column_starts[static_cast<size_t>(c)])]);
      shift = shift == 0.0 ? 1e-10 * std::max(max_diagonal, 1.0) : 10.0 * shift;
    }
    result.timings.factorization += seconds_since(start);
    return true;
  };
  auto newton_direction = [&]() {
    const auto start = Clock::now();
    Eigen::VectorXd d = solver.solve(-system.gradient());
    result.timings.solve += seconds_since(start);
    return d;
  };

  // The scaled size of the last iteration's step where it was a full step of the exact Hessian
  // (else 0): the error estimate's d_{k-1}. The caller's entry_step stands for it at the first.
  double last_full_step = entry_step;
  for (int iteration = 0; iteration < settings.max_iterations; ++iteration) {
    if (configuration_terms != nullptr) configuration_terms->update(poses, system);
    const auto analysis_start = Clock::now();
    solver.set_pattern(system.pattern());
    result.timings.analysis += seconds_since(analysis_start);
    kinks.observe(terms.friction, poses);
    projected = false;
    if (!assemble_and_factorize()) return result;
    Eigen::VectorXd d = newton_direction();
    // A contact that this direction would carry through zero slip is taken out of the system
    // and into the prox step (solver/friction_kinks.hpp).
    if (kinks.flag_reversals(terms.friction, poses, system, d)) {
      if (!assemble_and_factorize()) return result;
      d = newton_direction();
    }
    ++result.iterations;
    Eigen::VectorXd gradient = system.gradient();
    ProxContacts prox_contacts;  // those of the prox step, if taken (kinks.any_handled() after)
    if (kinks.any_handled()) {
      const auto start = Clock::now();
      const bool stepped =
          kinks.prox_step(terms.friction, poses, system, solver, d, gradient, &prox_contacts);
      result.timings.solve += seconds_since(start);
      ++result.prox_iterations;
      // Rounding or an inexact dual can leave the prox step uphill, and a group of contacts may
      // be too large for its dual (solver/delassus.hpp); then the Newton step of the whole
      // system (always a descent direction) is taken instead.
      if (!stepped || gradient.dot(d) >= 0.0) {
        kinks.release();
        if (!assemble_and_factorize()) return result;
        d = newton_direction();
        gradient = system.gradient();
        ++result.prox_fallbacks;
      }
    }
    // Motors outside their smooth zone take their prox step too (solver/motor_kinks.hpp); with
    // friction contacts at their kink the plain step is kept for them (the two duals are not
    // solved together).
    bool motor_prox = false;
    if (!kinks.any_handled() && !terms.joint_motors.empty()) {
      Eigen::VectorXd prox = d;
      const auto start = Clock::now();
      if (motor_prox_step(terms.joint_motors, poses, system, solver, prox) &&
          gradient.dot(prox) < 0.0) {
        d = std::move(prox);
        ++result.motor_prox_iterations;
        motor_prox = true;
      }
      result.timings.solve += seconds_since(start);
    }
    result.gradient_norm = gradient.norm();
    result.exact_factor = !projected && shift == 0.0 && !kinks.any_handled();

    const double step_size = scaled_step_size(d, system.blocks(), settings);
    result.step_sizes.push_back(step_size);

    // Backtracking (Armijo) on the true energy. Near the solution the energy decrease is at the
    // level of rounding in E itself, so increases within a few ulps of |E| are accepted.
    auto start = Clock::now();
    double alpha = 1.0;
    Eigen::VectorXd direction = d;
    // The step's length (the rotation bound of the fixed reference) and the time-of-impact bound,
    // which scales each block of the direction on its own; false if no progress is possible.
    auto bound_direction = [&]() {
      alpha = 1.0;
      if (fixed_reference) {
        for (size_t b = 0; b < poses.size(); ++b) {
          const int block = system.dof_block(static_cast<int>(b));
          if (block < 0) continue;
          alpha = std::min(alpha, rotation_bound_step(poses[b].omega, d.segment<3>(6 * block + 3),
                                                      settings.rotation_bound));
        }
      }
      direction = d;
      if (configuration_terms == nullptr) return true;
      step_poses(poses, system, d, alpha, trial);
      // The bound is collision detection and the caller times it as such; moving the line
      // search's start past it keeps it out of line_search, so that the parts of a step add up.
      const auto bound_start = Clock::now();
      factors.assign(static_cast<size_t>(system.blocks()), 1.0);
      configuration_terms->step_bounds(poses, trial, factors);
      start += Clock::now() - bound_start;
      if (*std::max_element(factors.begin(), factors.end()) <= 0.0) return false;
      for (int b = 0; b < system.blocks(); ++b)
        direction.segment<6>(6 * b) *= factors[static_cast<size_t>(b)];
      return true;
    };
    // Where the bound would cut the step or its first trial is rejected (the exact check or the
    // energy), the direction is limited by the gaps of the pairs it would close first
    // (gap_limited_direction), so that they are not left to creep; once per iteration.
    bool limited = false;
    auto limit_direction = [&]() {
      limited = true;
      Eigen::VectorXd candidate = d;
      const auto limit_start = Clock::now();
      const double collision_before = configuration_terms->collision_seconds();
      const bool changed =
          gap_limited_direction(*configuration_terms, poses, system, solver, candidate,
                                kinks.any_handled() ? &prox_contacts : nullptr);
      start += Clock::now() - limit_start;  // collision and solves, not the line search
      result.timings.gap_limit += seconds_since(limit_start) -
                                  (configuration_terms->collision_seconds() - collision_before);
      if (!changed || gradient.dot(candidate) >= 0.0) return false;
      d = std::move(candidate);
      ++result.gap_limited_iterations;
      return true;
    };
    auto cut = [&]() {
      return configuration_terms != nullptr &&
             *std::min_element(factors.begin(), factors.end()) < 1.0;
    };
    // No progress is possible: the solve ends, its line search's time counted.
    auto at_separation_floor = [&]() {
      result.timings.line_search += seconds_since(start);
      result.stop = NewtonStop::at_separation_floor;
      return result;
    };
    if (!bound_direction() || (cut() && limit_direction() && !bound_direction()))
      return at_separation_floor();
    if (cut()) ++result.step_bound_cuts;
    // A descent direction: H is block diagonal across bodies that no term couples, and blocks
    // are scaled alike within each coupled group (see ConfigurationTerms::step_bounds).
    double slope = gradient.dot(direction);  // < 0 for a descent direction
    const double rounding = 16.0 * std::numeric_limits<double>::epsilon() * std::abs(energy);
    double trial_energy = 0.0;
    // The full step of a damped or projected Hessian that fell as far as a straight line would
    // (the caller's test): the model overstated the curvature along d, so the step is doubled
    // while the energy keeps falling, each doubled step bounded by the time of impact as a whole
    // (no block cut) and checked exactly, as every trial is; `trial` and `trial_energy` become
    // the best. Not with a fixed reference, whose steps the rotation bound limits.
    auto expand_full_step = [&]() {
      int doublings = 0;
      for (double factor = 2.0; factor <= kMaxExpansion; factor *= 2.0) {
        step_poses(poses, system, direction, factor, expanded);
        const auto expansion_check = Clock::now();
        bool clear = true;
        if (configuration_terms != nullptr) {
          expansion_factors.assign(static_cast<size_t>(system.blocks()), 1.0);
          configuration_terms->step_bounds(poses, expanded, expansion_factors);
          clear = *std::min_element(expansion_factors.begin(), expansion_factors.end()) >= 1.0 &&
                  configuration_terms->admissible(expanded);
        }
        start += Clock::now() - expansion_check;  // collision, as the line search's exact check
        if (!clear) break;
        const double expanded_energy = energy_at(expanded);
        if (!(expanded_energy < trial_energy)) break;
        trial.swap(expanded);
        trial_energy = expanded_energy;
        ++doublings;
      }
      if (doublings > 0) ++result.expanded_iterations;
    };
    int halvings = 0;
    for (;; ++halvings) {
      step_poses(poses, system, direction, alpha, trial);
      // The exact check is collision detection, which the contact stage times as such.
      const auto check_start = Clock::now();
      const bool admissible =
          configuration_terms == nullptr || configuration_terms->admissible(trial);
      start += Clock::now() - check_start;
      trial_energy = admissible ? energy_at(trial) : std::numeric_limits<double>::infinity();
      // Near a solution the first-order decrease of the whole step, -g·d, falls below the
      // rounding of E itself (16 ulps of |E|, which grows with the bodies): the test above then
      // compares rounding noise, and halved steps crawl. A finite, admissible trial along a
      // descent direction is accepted there, as no evaluation of E could tell it from the current
      // one. Measured on compare_engines' pile of 10,000 boxes (h = 4/15, its first 3 steps): 227
      // -> 95 Newton iterations, 221 -> 59 s; the landing step's tail had been halved 1 to 18 times
      // per iteration at steps of 3e-8 to 6e-10 (docs/performance.md, "stop 46").
      const bool unresolvable = slope < 0.0 && -slope <= rounding && std::isfinite(trial_energy);
      const bool sufficient =
          trial_energy <= energy + 1e-4 * alpha * slope + rounding || unresolvable;
      if (!sufficient && halvings == 0 && configuration_terms != nullptr && !limited &&
          limit_direction()) {
        if (!bound_direction()) return at_separation_floor();
        slope = gradient.dot(direction);
        --halvings;  // the limited direction's first trial
        continue;
      }
      if (sufficient && halvings == 0 && alpha == 1.0 && projected && !fixed_reference &&
          energy - trial_energy >= kExpansionDecrease * -slope)
        expand_full_step();
      if (sufficient) break;
      if (halvings == settings.max_line_search_steps) break;
      alpha *= 0.5;
    }
    result.line_search_steps += halvings;
    result.timings.line_search += seconds_since(start);

    const bool accepted =
        halvings < settings.max_line_search_steps || trial_energy <= energy + rounding;
    if (accepted) {
      poses.swap(trial);
      energy = trial_energy;
    }
    for (BodyPose& pose : poses) {
      // Fixed reference: re-centre only a body whose rotation reached the bound.
      if (fixed_reference && pose.omega.norm() < (1.0 - 1e-9) * settings.rotation_bound) continue;
      if (fixed_reference && !pose.at_identity()) ++result.recenterings;
      recenter(pose);
    }
    // A shifted system's step is short because of the shift, not because the gradient vanished,
    // so it never counts as converged.
    if (step_size <= settings.tolerance && shift == 0.0) {
      result.converged = true;
      result.stop = NewtonStop::converged;
      return result;
    }
    // The error estimate (kQuadraticContraction above): only from full, uncut steps of the exact
    // Hessian's Newton direction (no prox step, gap limit or modified Hessian).
    const bool full_step =
        accepted && alpha == 1.0 && !cut() && !limited && !motor_prox && result.exact_factor;
    if (full_step && last_full_step > 0.0) {
      const double theta = step_size / last_full_step;
      if (theta <= kQuadraticContraction &&
          theta / (1.0 - theta) * step_size <= kEstimatedErrorFraction * settings.tolerance) {
        result.converged = true;
        result.stop = NewtonStop::converged;
        ++result.estimated_stops;
        return result;
      }
    }
    last_full_step = full_step ? step_size : 0.0;
    if (!accepted) {
      result.stop = NewtonStop::no_descent;  // along the Newton direction
      return result;
    }
  }
  result.stop = NewtonStop::iteration_limit;
  return result;
}

}  // namespace tumble
