// Newton's method on the incremental potential E(q) of one time step, q = (δx, w) per body.
//
// One iteration: assemble the gradient and the exact Hessian at the current configuration and
// factorise it with CHOLMOD (supernodal LLᵀ); if it is not positive definite, assemble the
// Hessian again with every non-convex term projected to PSD and factorise that; solve H d = -g,
// backtrack along d on the true energy (rotations applied through exp), then
//   - re-centred parametrization (default): R0 <- exp(w) R0, w <- 0, so that every derivative
//     is taken at w = 0 with Panetta's Sec. 4 identity forms;
//   - fixed-reference parametrization (Sec. 1 alternative): R0 stays for the whole step, w
//     moves with the general Sec. 2/5 formulas, |w| is bounded by `rotation_bound` and R0 is
//     re-centred only when the bound is active.
//
// Convergence (scale-aware): the Newton step is below `tolerance` in every DOF, measured as
// max_b max(|δx_b| / length_scale, |δw_b|): a relative position change and an angle. Newton
// converges quadratically, so the state after the final (applied) step is accurate to about
// tolerance². A step that does not converge within `max_iterations` is reported in the result.
#pragma once

#include <array>
#include <vector>

#include "tumble/energy/energy_terms.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

enum class Parametrization { recentered, fixed_reference };

struct NewtonSettings {
  Parametrization parametrization = Parametrization::recentered;
  double tolerance = 1e-9;
  // 100: a solve whose exact Hessian is indefinite near its solution converges linearly under
  // the projected Hessian (measured at about 0.72 per iteration on a generated pile, 8.8e-5 to
  // 3e-8 in 24 iterations), so 50 cut such solves short of 1e-9 and split their steps; with 100
  // the nine generated piles of docs/contact.md have 0 of 540 steps not converged against 1.
  int max_iterations = 100;
  double length_scale = 1.0;                             // m
  double rotation_bound = 0.5 * 3.14159265358979323846;  // rad, fixed_reference only
  int max_line_search_steps = 40;
};

// Seconds per part of minimize. line_search is the backtracking on the energy without the
// collision filter, which is collision detection and timed by whoever supplies it.
struct NewtonTimings {
  double assembly = 0.0;
  double analysis = 0.0;  // set_pattern: comparing the pattern, analysing it when it changed
  double factorization = 0.0;
  double solve = 0.0;
  double gap_limit = 0.0;  // the gap-limited directions, their pair queries (collision) excepted
  double line_search = 0.0;
};

// Why a Newton solve ended.
enum class NewtonStop {
  converged,            // the step fell below the tolerance
  iteration_limit,      // max_iterations reached
  no_descent,           // the line search found no decrease along the Newton direction
  at_separation_floor,  // every body already at the time-of-impact floor: no step possible
  not_factorizable,     // even the projected, shifted Hessian did not factorise
  invalid_system,       // a NaN or Inf in the gradient or Hessian
};

struct NewtonResult {
  bool converged = false;
  NewtonStop stop = NewtonStop::iteration_limit;
  int iterations = 0;              // Newton iterations (linear solves)
  int projected_iterations = 0;    // iterations whose exact Hessian was indefinite
  int damped_iterations = 0;       // of those, iterations that took it damped (not projected)
  int curved_iterations = 0;       // of those, iterations that took the prox contacts' curvature
  int line_search_steps = 0;       // backtracking halvings over all iterations
  int expanded_iterations = 0;     // iterations whose full step the line search expanded
  int recenterings = 0;            // fixed_reference: times the bound forced a re-centring
  int step_bound_cuts = 0;         // iterations whose step was cut by the time of impact
  int gap_limited_iterations = 0;  // iterations whose direction the pairs' gaps limited
  // 1 when the solve stopped on its error estimate (newton.cpp, kQuadraticContraction), not on a
  // step below the tolerance; summed over a step's solves by the caller.
  int estimated_stops = 0;
  // The last iteration factorised the exact Hessian of every term (no prox step, damping,
  // projection or shift): a step solved with that factor is a Newton step (Simulation::solve's
  // re-lag step, which then counts for the next solve's error estimate).
  bool exact_factor = false;
  int prox_iterations = 0;         // iterations with friction contacts at their kink
                                   // (solver/friction_kinks.hpp)
  int prox_fallbacks = 0;          // of those, iterations whose prox step was not a descent
                                   // direction (the plain Newton step was taken)
  int motor_prox_iterations = 0;   // iterations with joint motors outside their smooth zone
                                   // (solver/motor_kinks.hpp)
  bool invalid = false;            // a non-finite gradient or Hessian stopped the solve
  double gradient_norm = 0.0;      // |g| at the last assembled configuration
  std::vector<double> step_sizes;  // scaled Newton step per iteration (convergence history)
  NewtonTimings timings;
};

// Terms whose set depends on the configuration: the contact barrier on the true geometry
// (sim/contact_stage.hpp). minimize rebuilds them at every iterate, evaluates their energy on the
// geometry of every line-search trial, and first cuts every step to a fraction of its time of
// impact, so that every iterate is intersection-free (IPC's CCD-filtered line search).
class ConfigurationTerms {
 public:
  virtual ~ConfigurationTerms() = default;
  // Rebuilds the terms at an iterate; lays out the system's pattern again if their couplings
  // changed.
  virtual void update(const Poses& poses, NewtonSystem& system) = 0;
  // Adds the derivatives of the terms of the last update.
  virtual void add_derivatives(const Poses& poses, HessianKind kind,
                               NewtonSystem& system) const = 0;
  // Their energy at any configuration, on that configuration's geometry (+inf where it is not
  // intersection-free).
  virtual double value(const Poses& poses) const = 0;
  // The fraction in [0, 1] of the straight step from -> to that the line search may take, per DOF
  // block (bodies that cannot meet during the step may take different fractions). `factors` has
  // one entry per block, 1 on entry.
  virtual void step_bounds(const Poses& from, const Poses& to, std::vector<double>& factors) = 0;
  // Whether the line search may accept a trial configuration of the last bounded step.
  virtual bool admissible(const Poses& trial) const = 0;
  // The pairs that a step from -> to may close (every primitive pair within the activation
  // distance plus the largest distance a body's point moves along the step), each with its gap at
  // `from` and the gap's gradient over the two bodies' DOFs; kept for row_gaps.
  struct GapRow {
    std::array<int, 2> bodies{kWorld, kWorld};
    double gap = 0.0;
    Eigen::Matrix<double, 12, 1> gradient = Eigen::Matrix<double, 12, 1>::Zero();
  };
  virtual void gap_rows(const Poses& from, const Poses& to, std::vector<GapRow>& rows) = 0;
  // The gaps of the pairs of the last gap_rows at another configuration, in the same order.
  virtual void row_gaps(const Poses& poses, std::vector<double>& gaps) const = 0;
  // Seconds of collision detection these calls have taken so far (their own timer).
  virtual double collision_seconds() const = 0;
};

// The configuration after the full step d (over the system's DOF blocks) from `base`, re-centred
// (ω = 0): where Newton's next iterate would start.
Poses stepped_poses(const Poses& base, const NewtonSystem& system, const Eigen::VectorXd& d);

// The convergence measure of a step d over `blocks` DOF blocks: max over the blocks of
// max(|δx| / length_scale, |δw|).
double scaled_step_size(const Eigen::VectorXd& d, int blocks, const NewtonSettings& settings);

// Minimises terms.value (+ configuration_terms->value) over the DOFs of the bodies with
// system.dof_block(b) >= 0, starting from and updating `poses`. The system's pattern must cover
// every coupling of `terms` (configuration terms extend it themselves). It converges when a step
// is below settings.tolerance, or when the error left after a full step, estimated from the
// contraction of the last two, is below a tenth of it (newton.cpp, kQuadraticContraction).
// `entry_step` > 0: the scaled size of a Newton step of this objective that led to `poses` (the
// friction re-lag's estimated step, Simulation::solve), the estimate's first d_{k-1}.
NewtonResult minimize(const EnergyTerms& terms, const NewtonSettings& settings, Poses& poses,
                      NewtonSystem& system, CholmodSolver& solver,
                      ConfigurationTerms* configuration_terms = nullptr, double entry_step = 0.0);

// The Newton direction d (H d = -g, H the factorised matrix in `solver`) limited by the gaps of the
// primitive pairs it would close: the minimiser of the quadratic model subject to
//     gap_i(q + d) >= kKeptGapFraction gap_i(q)
// for every pair of configuration_terms.gap_rows, each gap linearised (gap_i + a_i·d, a_i its
// gradient) and corrected by its measured nonlinearity along the last direction (a second-order
// correction, as in SQP: the turn of a body moves its points on circles, which the linear model
// misses by about ρ θ²/2). Solved through the multipliers: d' = d + H⁻¹ Aᵀ λ, λ >= 0
// complementary to the active constraints (projected Gauss-Seidel on A H⁻¹ Aᵀ). d = 0 is
// feasible, so d' is a descent direction where λ is exact (the caller checks gᵀd' < 0). Returns
// whether it limited d. The pairs of a group of rows too large to form (solver/delassus.hpp,
// kMaxDenseGroupRows) are not limited: the time-of-impact bound and the line search's exact
// check guard them as any other. Derivation and measurements: docs/contact.md, "Gap-limited
// directions".
// With `prox` (d is then the prox step of the friction contacts at their kink, which the system
// leaves out: solver/friction_kinks.hpp), their forces are solved again with the multipliers in
// one dual, so that the limited direction is the prox step of the model with the gaps'
// constraints, not the prox step of the model without them with the gaps' correction added.
inline constexpr double kKeptGapFraction = 0.25;
struct ProxContacts;
bool gap_limited_direction(ConfigurationTerms& configuration_terms, const Poses& poses,
                           const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d,
                           const ProxContacts* prox = nullptr);

// Assembles the gradient and Hessian of `terms` at `poses` into `system`. A friction term whose
// skip_friction entry is set (the prox step treats it through its linearised slip) gives only its
// slip's curvature (FrictionTerm::slip_curvature): the prox step's model of h(u(q)) is
// h(u + J d) plus the force on u's second derivative, as an SQP model keeps the constraints'
// curvature; without it the prox step converged linearly, at rates up to 0.985 per iteration
// (a generated pile of 20, seed 17, step 20: 100 iterations from 2e-1 to 9e-7).
void assemble(const EnergyTerms& terms, const Poses& poses, HessianKind kind, NewtonSystem& system,
              const std::vector<char>* skip_friction = nullptr);

}  // namespace tumble
