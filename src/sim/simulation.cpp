#include "tumble/sim/simulation.hpp"

#include "tumble/assert.hpp"
#include "tumble/sim/restitution.hpp"

#include <cstdio>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "solver/constraint_space.hpp"
#include "tumble/so3.hpp"

namespace tumble {

namespace {
// Augmented-Lagrangian joints (docs/joints.md). The penalty stiffness is κ times the inertial
// stiffness of the lighter body, k = κ m/h² (κ I/h² for angular residuals), which bounds the
// residual of one Newton solve to about |Δλ|/k and lets each multiplier update contract the
// error by about 1/(1 + κ) for a single body.
constexpr double kJointPenaltyFactor = 1e4;  // κ
// A step ends when the joint error (EnergyReport::joint_error) is below this. The trapezoidal
// rule needs the tighter one: the residual's work is not dissipated, and at 1e-8 it made a double
// pendulum gain 4.4% of its energy scale over 10^5 steps (4e-5 at 1e-11).
constexpr double kJointTolerance = 1e-8;
constexpr double kTrapezoidalJointTolerance = 1e-11;
constexpr int kMaxJointIterations = 20;
// The trapezoidal rule's rounds, when slow, contract at a steady linear rate (0.4-0.6 while a
// joint limit engages, docs/joints.md). From this converged round on, a step whose rate over the
// last two rounds (the geometric mean) cannot reach the tolerance within kMaxJointIterations
// stops there and is made again by implicit Euler (Simulation::advance_trapezoidal) instead of
// spending the rest of the rounds; only while such a fallback is possible
// (solver.max_step_splits > 0). Not from the first rounds: their error may rise once before it
// converges.
constexpr int kFirstStallCheck = 4;
// The multiplier step's conjugate gradients stop once the predicted residual is below this
// fraction of the joint tolerance (ConstraintSpaceSettings::absolute).
constexpr double kMultiplierStepFloor = 1e-2;
// ε_v of the motor's smoothed effort bound (J5): the motor holds its target rate within this.
constexpr double kMotorSlipSpeed = 1e-3;  // rad/s or m/s
// A landing step (dimensionless): when the friction lag taken at a step's first solution carries
// more than this many times the total normal force of the lag that solve used, most of the
// contacts at that solution closed during the step and the solve ran without their friction, so
// its solution slides where the consistent one sticks. The next solve then starts again at the
// step's first iterate (Simulation::solve), where the slips are what the step started with,
// instead of dragging the bodies back across the friction's kink (about 2.7 µm wide at h = 4/15).
// Measured on compare_engines' pile of 100 boxes at h = 4/15, implicit Euler: its first step's
// second solve took 25 Newton iterations from the first iterate against 48 from the first
// solution, and the run 0.74 s instead of 1.41 s; the pile of 1000 at 2/15 14.2 s instead of 27.7
// s. Any ratio of 1.5 to 10 gave that; 10 keeps the generated mixed piles within 2 % of their
// iterations (1.5 restarted steps of theirs whose first solution slid little, +1-5 %).
constexpr double kLandingForceRatio = 10.0;

double total_normal_force(const std::vector<FrictionTerm>& friction) {
  double sum = 0.0;
  for (const FrictionTerm& term : friction) sum += term.normal_force;
  return sum;
}

// The world's integrator set to another for a scope (a step made again by implicit Euler) and
// restored when it ends, so that every setting derived from it follows (IntegrationSettings).
class IntegratorScope {
 public:
  IntegratorScope(IntegrationSettings& settings, Integrator integrator)
      : settings_(settings), saved_(settings.integrator) {
    settings_.integrator = integrator;
  }
  ~IntegratorScope() { settings_.integrator = saved_; }
  IntegratorScope(const IntegratorScope&) = delete;
  IntegratorScope& operator=(const IntegratorScope&) = delete;

 private:
  IntegrationSettings& settings_;
  Integrator saved_;
};

// Whether rounds whose error went from `before` (two rounds back) to `error` would still be above
// `tolerance` after `rounds_left` more at the same rate.
bool rounds_cannot_converge(double before, double error, double tolerance, int rounds_left) {
  if (error <= tolerance) return false;
  const double rate = std::sqrt(error / before);
  return rate >= 1.0 || error * std::pow(rate, rounds_left) > tolerance;
}

// The work of a Newton solve added to a total (counts, convergence history, timings).
void add_work(const NewtonResult& part, NewtonResult& total) {
  total.invalid = total.invalid || part.invalid;
  total.iterations += part.iterations;
  total.projected_iterations += part.projected_iterations;
  total.damped_iterations += part.damped_iterations;
  total.curved_iterations += part.curved_iterations;
  total.line_search_steps += part.line_search_steps;
  total.expanded_iterations += part.expanded_iterations;
  total.recenterings += part.recenterings;
  total.step_bound_cuts += part.step_bound_cuts;
  total.gap_limited_iterations += part.gap_limited_iterations;
  total.estimated_stops += part.estimated_stops;
  total.prox_iterations += part.prox_iterations;
  total.prox_fallbacks += part.prox_fallbacks;
  total.motor_prox_iterations += part.motor_prox_iterations;
  total.step_sizes.insert(total.step_sizes.end(), part.step_sizes.begin(), part.step_sizes.end());
  total.timings.assembly += part.timings.assembly;
  total.timings.analysis += part.timings.analysis;
  total.timings.factorization += part.timings.factorization;
  total.timings.solve += part.timings.solve;
  total.timings.gap_limit += part.timings.gap_limit;
  total.timings.line_search += part.timings.line_search;
}

// How a solve ended, as the total's.
void set_outcome(const NewtonResult& part, NewtonResult& total) {
  total.converged = part.converged;
  total.stop = part.stop;
  total.gradient_norm = part.gradient_norm;
}

// The work of a step's attempt (or part of a split step) added to the step's report.
void add_work(const StepReport& part, StepReport& total) {
  add_work(part.newton, total.newton);
  total.solves += part.solves;
  total.joint_iterations += part.joint_iterations;
  total.multiplier_iterations += part.multiplier_iterations;
  total.multiplier_fallbacks += part.multiplier_fallbacks;
  total.friction_lag_capped += part.friction_lag_capped;
  total.landing_restarts += part.landing_restarts;
  total.bdf2_restarts += part.bdf2_restarts;
  total.step_splits += part.step_splits;
  total.euler_fallbacks += part.euler_fallbacks;
}

void set_outcome(const StepReport& part, StepReport& total) {
  set_outcome(part.newton, total.newton);
  total.failure = part.failure;
  total.joint_error = part.joint_error;
  total.joint_tolerance = part.joint_tolerance;
  total.joint_rounds = part.joint_rounds;
}
}  // namespace

Simulation::Simulation(World world)
    : world_(std::move(world)),
      collision_(world_.bodies, world_.ground, jointed_body_pairs(world_)) {
  dof_block_.assign(world_.bodies.size(), -1);
  int blocks = 0;
  for (size_t i = 0; i < world_.bodies.size(); ++i)
    if (!world_.bodies[i].fixed) dof_block_[i] = blocks++;
  std::vector<std::pair<int, int>> couplings;
  for (const SpringTerm& spring : world_.terms.springs)
    couplings.emplace_back(spring.a.body, spring.b.body);
  couple_joints(couplings);
  system_.build(dof_block_, couplings);
  contacts_ = std::make_unique<ContactStage>(world_, collision_, dof_block_, couplings);
  set_joint_stiffness(world_.settings.stage_step());
  step_share_ = world_.settings.implicit_impulse_share();
  // The trapezoidal rule starts from the forces of the initial state. The dampers are referenced
  // to the state one stage back along the initial velocities, so that f_0 holds the damping force
  // -c l̇_0 of a body that starts moving (without it the rule is first order for damped systems).
  if (world_.settings.integrator == Integrator::trapezoidal) {
    const Poses start = current_poses(world_);
    predict(state_one_stage_back(world_, world_.settings.stage_step()));
    forces_ = smooth_forces(world_.terms, start);
  }
}

StepReport Simulation::step() {
  TUMBLE_ASSERT(!history_.started || history_.bodies.size() == world_.bodies.size(),
                "BDF2 history has one entry per body");
  TUMBLE_ASSERT(world_.settings.integrator != Integrator::trapezoidal ||
                    forces_.size() == world_.bodies.size(),
                "trapezoidal forces have one entry per body");
  using Clock = std::chrono::steady_clock;
  const auto start_time = Clock::now();
  StepReport report;
  contacts_->reset_collision_seconds();
  const double h = world_.settings.time_step;
  const bool restitution = has_restitution(world_);
  std::vector<BodyMotion> start;
  barrier_impulses_.clear();
  step_contacts_.clear();
  if (restitution) {
    start = body_motions(world_);
    barrier_impulses_.assign(world_.bodies.size(), Vector6d::Zero());
  }
  switch (world_.settings.integrator) {
    case Integrator::implicit_euler:
      advance_implicit_euler(h, world_.settings.max_step_splits, report);
      break;
    case Integrator::bdf2:
      advance_bdf2(report);
      break;
    case Integrator::trapezoidal:
      advance_trapezoidal(report);
      break;
  }
  if (restitution && report.failure != StepFailure::invalid_state) {
    const auto restitution_start = Clock::now();
    restitute(start, report);
    report.restitution_seconds =
        std::chrono::duration<double>(Clock::now() - restitution_start).count();
  }
  report.collision_seconds = contacts_->collision_seconds();

  ++world_.step;
  world_.time =
      static_cast<double>(world_.step) * world_.settings.time_step;  // no drift from summing h
  report.seconds = std::chrono::duration<double>(Clock::now() - start_time).count();
  return report;
}

// Implicit Euler over h; should it not converge, the state is taken back and h is split into two
// steps of h/2, each split again while it does not converge, at most `splits` times (Drake's
// implicit integrators shrink the step when Newton fails alike). Smaller steps converge more
// easily: the inertia m/h² grows against the forces, so an impact asks smaller turns of Newton
// (docs/contact.md, "Split steps"). The report adds up every attempt.
void Simulation::advance_implicit_euler(double h, int splits, StepReport& report) {
  std::optional<StepStart> restore;
  if (splits > 0) restore = step_start();
  StepReport attempt;
  take_step(h, Integrator::implicit_euler, attempt);
  add_work(attempt, report);
  set_outcome(attempt, report);
  if (attempt.newton.converged || splits == 0) return;
  restore_step_start(std::move(*restore));
  ++report.step_splits;
  // The outcome is that of the first part that failed, else the last part's. Once a part failed
  // at the deepest split, the rest of the step is not split again (under "stop" the run ends
  // there; under "continue" the step goes on), which bounds a step to 2 max_step_splits + 1
  // attempts.
  bool failed = false;
  for (int half = 0; half < 2; ++half) {
    set_joint_stiffness(0.5 * h);  // again for the second half: a split first half reset it
    StepReport part;
    advance_implicit_euler(0.5 * h, failed ? 0 : splits - 1, part);
    if (failed) part.newton.step_sizes.clear();  // the history ends with the failed solve's
    add_work(part, report);
    if (!failed) set_outcome(part, report);
    failed = failed || !part.newton.converged;
  }
  // The stiffness the caller steps with: the stage step of the integrator at the top (h: a BDF2
  // or trapezoidal fallback runs as implicit Euler and resets its own), the caller's part length
  // within a split.
  set_joint_stiffness(h == world_.settings.time_step ? world_.settings.stage_step() : h);
}

// One step by `method`; should it not converge, the state is taken back and the step made by
// implicit Euler, split as that needs (advance_implicit_euler), with every stage setting keyed on
// the integrator (the stage step of the joint stiffness, the implicit stage's impulse share of
// contacts, limits and motors, the joint tolerance and multiplier fraction) implicit Euler's.
// Returns whether it fell back; with max_step_splits 0 it does not.
bool Simulation::step_or_fall_back(Integrator method, StepReport& report) {
  const double h = world_.settings.time_step;
  const int splits = world_.settings.max_step_splits;
  std::optional<StepStart> restore;
  if (splits > 0) restore = step_start();
  StepReport attempt;
  take_step(h, method, attempt);
  add_work(attempt, report);
  set_outcome(attempt, report);
  if (attempt.newton.converged || splits == 0) return false;
  restore_step_start(std::move(*restore));
  ++report.euler_fallbacks;
  {
    const IntegratorScope euler(world_.settings, Integrator::implicit_euler);
    set_joint_stiffness(h);
    StepReport part;
    advance_implicit_euler(h, splits, part);
    add_work(part, report);
    set_outcome(part, report);
  }
  set_joint_stiffness(world_.settings.stage_step());
  return true;
}

// A BDF2 step, made by implicit Euler should it not converge; the next step is then implicit
// Euler's too, as after an impulse (BDF2 resumes from two states of one step length).
void Simulation::advance_bdf2(StepReport& report) {
  const StageState start = implicit_euler_stage(world_, world_.settings.time_step);
  if (!step_or_fall_back(Integrator::bdf2, report)) return;
  end_bdf2_step(start, report);
  history_.euler_next = true;
}

// A trapezoidal step, made by implicit Euler should it not converge. The failures this catches are
// the multiplier rounds that stall while a joint limit engages or pushes (docs/joints.md): an
// engaging limit is an inelastic impulse, which implicit Euler resolves as it resolves contact.
// The next step is the rule's again, from the smooth forces at the new state.
void Simulation::advance_trapezoidal(StepReport& report) {
  if (step_or_fall_back(Integrator::trapezoidal, report))
    forces_ = smooth_forces(world_.terms, current_poses(world_));
}

// The restitution stage (sim/restitution.hpp) after the step's solve: where a contact struck, the
// velocities of its bodies, of those in contact with them and of those jointed to them follow
// Poisson's impact law pair by pair; BDF2 restarts those bodies from their new velocities.
void Simulation::restitute(const std::vector<BodyMotion>& start, StepReport& report) {
  const RestitutionReport restitution =
      apply_restitution(world_, start, step_contacts_, barrier_impulses_);
  report.restitution_impacts = restitution.impacts;
  report.restitution_bodies = static_cast<int>(restitution.bodies.size());
  report.restitution_converged = restitution.converged;
  if (restitution.bodies.empty() || world_.settings.integrator != Integrator::bdf2 ||
      !history_.started)
    return;
  // BDF2 must not extrapolate across the velocity jump: the bodies it set start again from their
  // new state, with the starter's history one step back along their velocities under gravity
  // (bdf2_starting_history; a leaving body's acceleration is gravity's once its contact opens)
  // and no stop force, so that the next step is BDF2's where their contacts open. Implicit Euler
  // after the impulse instead loses ½ g h² of height per step of the rebound: 5.6 % of a 1 m drop's
  // rebound at e = 0.25, h = 1/60 (Restitution.SphereReboundsToESquaredOfItsDropHeight).
  std::vector<Vector6d> accelerations(world_.bodies.size(), Vector6d::Zero());
  std::vector<bool> set(world_.bodies.size(), false);
  for (int body : restitution.bodies) {
    accelerations[size_t(body)].head<3>() = world_.gravity;
    set[size_t(body)] = true;
  }
  const Bdf2History fresh = bdf2_starting_history(world_, accelerations);
  for (int body : restitution.bodies) {
    history_.bodies[size_t(body)] = fresh.bodies[size_t(body)];
    history_.bodies[size_t(body)].stop_force.setZero();
  }
  // Implicit Euler next only for an impulse the restitution did not take over, a step that fell
  // back to implicit Euler (its impulse test did not run) or a failed step. A body the stage set
  // that is still in contact (under a struck one) may take an impulse at the next step, which is
  // then solved by implicit Euler as any other.
  bool other_impulse = false;
  for (size_t i = 0; i < impulses_.size(); ++i)
    other_impulse = other_impulse || (impulses_[i] && !set[i]);
  history_.euler_next = other_impulse || report.euler_fallbacks > 0 || !report.newton.converged;
}

Simulation::StepStart Simulation::step_start() const {
  return {world_.bodies, world_.terms,       solved_joints_,   solved_limits_,
          history_,      world_.torque_work, barrier_impulses_};
}

void Simulation::restore_step_start(StepStart&& start) {
  world_.bodies = std::move(start.bodies);
  world_.terms = std::move(start.terms);
  solved_joints_ = std::move(start.solved_joints);
  solved_limits_ = std::move(start.solved_limits);
  history_ = std::move(start.history);
  world_.torque_work = start.torque_work;
  // The parts before the undone attempt keep theirs (a split's second half split again).
  barrier_impulses_ = std::move(start.barrier_impulses);
}

// One step of length h from the current state by `method` (implicit Euler's stage has length h;
// the other integrators take their own stages), then the velocities.
void Simulation::take_step(double h, Integrator method, StepReport& report) {
  const Poses start = current_poses(world_);
  StageState stage;
  Poses poses = start;  // Newton starts from the current, collision-free configuration
  const bool bdf2 = method == Integrator::bdf2;
  if (bdf2) {
    solve_bdf2_step(start, poses, stage, report);
  } else {
    stage = method == Integrator::implicit_euler ? implicit_euler_stage(world_, h) : stage_start();
    solve_stage(poses, stage, report);
  }
  if (!stage.exact) {  // trapezoidal: see explicit_half_step
    report.newton.converged = false;
    if (report.failure == StepFailure::none) report.failure = StepFailure::explicit_half_step;
  }
  // Never carry an invalid state: every accepted Newton iterate is finite and intersection-free
  // by construction (the line search rejects an infinite energy); should one still not be, the
  // step ends where it began, as not converged.
  if (!valid_state(poses)) {
    poses = start;
    report.newton.converged = false;
    report.failure = StepFailure::invalid_state;
  }
  update_velocities(stage, poses);
  step_share_ = world_.settings.implicit_impulse_share();
  // Restitution takes the barrier's impulses of every part of the step out (sim/restitution.hpp):
  // the reported force is the stage's times implicit_impulse_share, its impulse τ F.
  if (!barrier_impulses_.empty()) {
    step_contacts_ = contact_forces();
    add_barrier_impulses(world_, step_contacts_,
                         stage.tau / world_.settings.implicit_impulse_share(), barrier_impulses_);
  }
  if (bdf2) end_bdf2_step(stage, report);
  // Per part of a split step, as its work potential measures it (from the part's start).
  const Poses end = current_poses(world_);
  for (const ForceTerm& force : world_.terms.forces)
    world_.torque_work += force.torque_work(start, end);
}

// A BDF2 step (sim/integrator.hpp): the starter when the history is new, implicit Euler after an
// impulse, else the BDF2 stage; a step in which a body took an impulse is solved again by
// implicit Euler from `start`.
void Simulation::solve_bdf2_step(const Poses& start, Poses& poses, StageState& stage,
                                 StepReport& report) {
  impulses_.clear();
  if (!history_.started) {
    // BDF2's starter (sim/integrator.hpp, bdf2_starting_history): a trial step on the history
    // of constant velocities gives the accelerations that the history's velocities need.
    // The starting stop forces without a friction lag: what is left of one from before (a set
    // state, an undone step) is not part of the saved state, and a loaded one must step alike.
    world_.terms.friction.clear();
    const std::vector<Vector6d> start_forces = stop_forces(start);
    auto keep_start_forces = [&] {
      for (size_t i = 0; i < start_forces.size(); ++i)
        history_.bodies[i].stop_force = start_forces[i];
    };
    history_ = bdf2_starting_history(world_, {});
    stage = stage_start();
    solve_stage(poses, stage, report);
    keep_start_forces();
    // A trial step with an impulse (a landing within the first step) means a BDF2 step that
    // would be solved again by implicit Euler: implicit Euler solves it at once (the 2 m landing
    // of compare_engines' pile at h = 4/15 was solved three times).
    const bool impulse =
        report.newton.converged &&
        std::ranges::any_of(bdf2_impulses(world_, start, poses, stop_forces(poses), history_),
                            [](bool b) { return b; });
    if (report.newton.converged) {
      history_ = bdf2_starting_history(world_, bdf2_accelerations(world_, stage, poses));
      history_.euler_next = impulse;
      poses = start;
      report.failure = StepFailure::none;
    }
    keep_start_forces();
  }
  // BDF2 after an impulse (sim/integrator.hpp, bdf2_impulses): implicit Euler, whose velocity
  // (x_{t+1} - x_t)/h never reverses at a stop, until the history holds two states after it.
  const bool euler_step = history_.euler_next;
  if (euler_step) {
    stage = implicit_euler_stage(world_, world_.settings.time_step);
    solve_stage(poses, stage, report);
  } else if (report.newton.converged || report.solves == 0) {
    stage = stage_start();
    solve_stage(poses, stage, report);
  }
  if (report.newton.converged) {
    impulses_ = bdf2_impulses(world_, start, poses, stop_forces(poses), history_);
    const std::vector<bool>& impulses = impulses_;
    report.bdf2_restarts = static_cast<int>(std::count(impulses.begin(), impulses.end(), true));
    if (report.bdf2_restarts > 0 && !euler_step) {  // solved again by implicit Euler
      const Poses bdf2_poses = poses;
      const StageState bdf2_stage = stage;
      const EnergyTerms bdf2_terms = world_.terms;
      stage = implicit_euler_stage(world_, world_.settings.time_step);
      poses = start;
      solve_stage(poses, stage, report);
      if (!report.newton.converged) {
        // Keep the converged BDF2 step rather than fail the run (its stop may rebound once);
        // the next step is implicit Euler's anyway.
        poses = bdf2_poses;
        stage = bdf2_stage;
        world_.terms = bdf2_terms;
        report.newton.converged = true;
        report.newton.stop = NewtonStop::converged;
        report.failure = StepFailure::none;
      }
    }
  }
}

// The history after a BDF2 step: implicit Euler's states when that solved it, whether the next
// step must be implicit Euler's too, the stop forces at the new state; an undone step starts the
// method again with zero velocities, as implicit Euler's.
void Simulation::end_bdf2_step(const StageState& stage, const StepReport& report) {
  if (stage.rotation_start.empty()) bdf2_history_after_implicit_euler(world_, stage, history_);
  // After an impulse, and after a step that did not converge (its impulse test did not run).
  history_.euler_next = report.bdf2_restarts > 0 || !report.newton.converged;
  const std::vector<Vector6d> forces = stop_forces(current_poses(world_));
  for (size_t i = 0; i < forces.size(); ++i) history_.bodies[i].stop_force = forces[i];
  if (report.failure == StepFailure::invalid_state) {
    for (RigidBody& body : world_.bodies) {
      body.velocity.setZero();
      body.angular_velocity.setZero();
    }
    history_.started = false;
  }
}

// The stage's solve: predict, lag friction, then the augmented-Lagrangian rounds of Newton solves.
void Simulation::solve_stage(Poses& poses, StageState& stage, StepReport& report) {
  predict(stage);
  contacts_->begin_step(poses, stage, world_.terms.friction);
  start_from_prediction(poses);
  // Augmented Lagrangian for the joints (docs/joints.md): solve, measure the joint error, update
  // the multipliers; done when the error is below the integrator's joint tolerance. The updated
  // multipliers also warm-start the next step, so one round usually suffices. The trapezoidal
  // rule's explicit half step applies the multipliers too: it is redone after each update, and
  // every step takes at least two rounds, so that both halves use the same multipliers.
  const bool trapezoidal = world_.settings.integrator == Integrator::trapezoidal;
  const bool recompute_stage = trapezoidal && !world_.terms.joints.empty();
  const bool give_up_early = trapezoidal && world_.settings.max_step_splits > 0;
  std::vector<double> errors;  // after each converged round
  // Should the solve after a multiplier step fail (the step relies on the last factor, and the
  // round's contacts or curvature may have changed), the step is taken back and the round redone
  // from the same configuration with the classic update, which only moves λ by k c.
  MultiplierRestore restore;
  for (report.joint_iterations = 1;; ++report.joint_iterations) {
    solve(poses, stage, report);
    if (!report.newton.converged && restore.newton_step) {
      world_.terms.joints = std::move(restore.joints);
      world_.terms.joint_limits = std::move(restore.limits);
      poses = std::move(restore.poses);
      classic_multiplier_update(poses);
      restore.newton_step = false;
      ++report.multiplier_fallbacks;
      if (recompute_stage) {
        stage = stage_start();
        predict(stage);
      }
      continue;
    }
    if (!report.newton.converged) {
      report.failure = StepFailure::newton;
      break;
    }
    const double error = joint_error(poses);
    errors.push_back(error);
    restore = {world_.terms.joints, world_.terms.joint_limits, poses, false};
    solved_joints_ = restore.joints;
    solved_limits_ = restore.limits;
    restore.newton_step = update_joint_multipliers(poses, report);
    if (error <= joint_tolerance() && (!recompute_stage || report.joint_iterations > 1)) break;
    const int rounds = static_cast<int>(errors.size());
    const bool stalled =
        give_up_early && rounds >= kFirstStallCheck &&
        rounds_cannot_converge(errors[size_t(rounds - 3)], error, joint_tolerance(),
                               kMaxJointIterations - report.joint_iterations);
    if (report.joint_iterations >= kMaxJointIterations || stalled) {
      report.newton.converged = false;
      report.failure = StepFailure::joint_rounds;
      report.joint_error = error;
      report.joint_tolerance = joint_tolerance();
      report.joint_rounds = report.joint_iterations;
      break;
    }
    if (recompute_stage) {
      stage = stage_start();
      predict(stage);
    }
  }
}

// Newton on the stage's incremental potential, the barrier on the true geometry; then friction
// lagged again at the solution (normal forces, tangent bases and material points of its pairs)
// and solved again, until a solve starts at its own solution (one iteration), at most
// contact.max_solves solves (docs/contact.md, "Friction"). After a landing (kLandingForceRatio)
// the second solve starts at the first one's start.
void Simulation::solve(Poses& poses, const StageState& stage, StepReport& report) {
  NewtonResult& total = report.newton;
  const Poses first_iterate = poses;
  bool moved = false;       // the last solve started at the re-lag's step, not at its lag's poses
  double relag_step = 0.0;  // that step's scaled size (minimize's entry_step)
  for (int solves = 1;; ++solves) {
    ++report.solves;
    const NewtonResult solve = minimize(world_.terms, world_.settings.newton, poses, system_,
                                        solver_, contacts_.get(), relag_step);
    add_work(solve, total);
    set_outcome(solve, total);
    if (!solve.converged) return;
    const bool had_friction = !world_.terms.friction.empty();
    // A solve that started at its lag's own configuration and stayed there: the lag is
    // consistent. (One that started at the re-lag's step from it has moved, so it lags again.)
    if (solves > 1 && solve.iterations <= 1 && !moved) return;
    // At the cap the lag stays the one this solve used (what contact_forces() reports); the next
    // step lags again at these poses anyway.
    if (solves == world_.contact.max_solves) {
      if (had_friction) ++report.friction_lag_capped;
      return;
    }
    const std::vector<FrictionTerm> used = world_.terms.friction;
    const std::vector<double> relaxed =
        contacts_->relag(poses, stage, solves == 1, world_.terms.friction);
    if (!had_friction && world_.terms.friction.empty()) return;
    if (solves == 1 &&
        total_normal_force(world_.terms.friction) > kLandingForceRatio * total_normal_force(used)) {
      ++report.landing_restarts;
      poses = first_iterate;
      continue;
    }
    // Consistency is judged on the lag itself (the barrier forces at these poses, which the step
    // then ends on and reports); the next solve gets the relaxed forces. Judged on the relaxed
    // ones, a step ended on forces off by up to α r (RandomPile.StepsEndOnAConsistentFrictionLag:
    // 7e-8 to 1.5e-7 of the largest force on seeds 1-4, 1e-9 and 7e-8 on seeds 1 and 2 now).
    Eigen::VectorXd step;
    if (solve.iterations > 0) {
      step = relag_estimate(poses, used);
      if (scaled_step_size(step, system_.blocks(), world_.settings.newton) <=
          world_.settings.newton.tolerance)
        return;
    }
    if (!relaxed.empty()) {
      for (size_t i = 0; i < relaxed.size(); ++i)
        world_.terms.friction[i].normal_force = relaxed[i];
      if (solve.iterations > 0) step = relag_estimate(poses, used);
    }
    moved = solve.iterations > 0 && take_relag_step(poses, step);
    // The re-lag's step is a Newton step of the next solve's objective where the factor it was
    // solved with is the exact Hessian's; then it is the first of the error estimate's two.
    relag_step = moved && solve.exact_factor
                     ? scaled_step_size(step, system_.blocks(), world_.settings.newton)
                     : 0.0;
  }
}

// The solve that follows a re-lag starts with the Newton step -H⁻¹ (g_new(q)) at its start q, the
// last solution, where g_used(q) vanishes to the tolerance: so its step is -H⁻¹ (g_new - g_used),
// the friction terms' gradients alone, with H the Hessian at q. The factor of the last iteration
// stands in for it (its iterate is within the tolerance of q; where contacts at their kink were
// in the prox step, that factor lacks their friction curvature). Checked against the solve it
// replaces, run anyway on piles, the pyramid and a random tree: equal to 1-3 % above 1e-10
// (docs/contact.md, "The last solve is not run"). When that step is within the tolerance, the
// next solve would have converged at its first iteration: the lag is consistent, and the
// assembly and factorisation that solve would spend to find it (half of each resting step's
// work: scenes/tower_10.json 1260 Newton iterations in 600 steps) are saved.
Eigen::VectorXd Simulation::relag_estimate(const Poses& poses,
                                           const std::vector<FrictionTerm>& used) {
  Eigen::VectorXd change = Eigen::VectorXd::Zero(6 * static_cast<Eigen::Index>(system_.blocks()));
  auto add = [&](const std::vector<FrictionTerm>& terms, double sign) {
    for (const FrictionTerm& term : terms) {
      if (!term.active()) continue;
      const TermDerivatives d = term.gradient(poses);
      for (int side = 0; side < 2; ++side) {
        const int block = system_.dof_block(d.bodies[static_cast<size_t>(side)]);
        if (block >= 0) change.segment<6>(6 * block) += sign * d.gradient.segment<6>(6 * side);
      }
    }
  };
  add(world_.terms.friction, 1.0);
  add(used, -1.0);
  return solver_.solve(-change);
}

// Otherwise the estimated step is where the next solve starts, when the way there is clear and it
// lowers the new lag's energy: the solve would have spent its first iteration (an assembly and a
// factorisation) to find about the same step (compare_engines' pyramid at h = 4/15: 6e-8
// estimated, then 1e-7 found, in every resting step), and it starts within that step's error
// instead.
bool Simulation::take_relag_step(Poses& poses, const Eigen::VectorXd& step) {
  if (world_.settings.newton.parametrization == Parametrization::fixed_reference ||
      !step.allFinite())
    return false;
  auto energy = [&](const Poses& q) { return world_.terms.value(q) + contacts_->value(q); };
  const double before = energy(poses);
  Poses candidate = stepped_poses(poses, system_, step);
  // The candidate's energy last: the next solve's first iterate asks for its pairs again.
  const double after = energy(candidate);
  if (!(std::isfinite(after) && after < before && contacts_->clear_path(poses, candidate)))
    return false;
  poses = std::move(candidate);
  return true;
}

std::vector<BodyState> Simulation::body_states() const {
  std::vector<BodyState> states;
  states.reserve(world_.bodies.size());
  for (const RigidBody& body : world_.bodies) {
    BodyState state;
    state.rotation =
        body.omega.isZero(0.0) ? body.R0 : Eigen::Matrix3d(so3::exp(body.omega) * body.R0);
    const Eigen::Vector3d com_offset = state.rotation * body.center_of_mass;
    state.position = body.position - com_offset;
    state.velocity = body.velocity - body.angular_velocity.cross(com_offset);
    state.angular_velocity = body.angular_velocity;
    states.push_back(state);
  }
  return states;
}

void Simulation::set_body_states(const std::vector<BodyState>& states) {
  if (states.size() != world_.bodies.size())
    throw std::invalid_argument("expected the states of " + std::to_string(world_.bodies.size()) +
                                " bodies, got " + std::to_string(states.size()));
  std::vector<RigidBody> bodies = world_.bodies;
  const std::vector<BodyState> current = body_states();
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodyState& s = states[i];
    RigidBody& body = bodies[i];
    const std::string name = "body \"" + body.name + "\"";
    if (!s.position.allFinite() || !s.rotation.allFinite() || !s.velocity.allFinite() ||
        !s.angular_velocity.allFinite())
      throw std::invalid_argument(name + ": the state is not finite");
    if (!so3::is_rotation(s.rotation))  // within 1e-9
      throw std::invalid_argument(name + ": the orientation is not a rotation");
    if (body.fixed) {
      if (s.position != current[i].position || s.rotation != current[i].rotation ||
          !s.velocity.isZero(0.0) || !s.angular_velocity.isZero(0.0))
        throw std::invalid_argument(name + " is fixed: its state cannot change");
      continue;
    }
    const Eigen::Vector3d com_offset = s.rotation * body.center_of_mass;
    body.position = s.position + com_offset;
    body.R0 = s.rotation;
    body.omega.setZero();
    body.velocity = s.velocity + s.angular_velocity.cross(com_offset);
    body.angular_velocity = s.angular_velocity;
  }
  Poses poses(bodies.size());
  for (size_t i = 0; i < bodies.size(); ++i) {
    poses[i].x = bodies[i].position;
    poses[i].R0 = bodies[i].R0;
  }
  if (!valid_state(poses))
    throw std::invalid_argument("the configuration is not intersection-free (a gap <= 0)");
  world_.bodies = std::move(bodies);
  history_.started = false;  // BDF2 starts again from the new state
  if (world_.settings.integrator == Integrator::trapezoidal) {
    predict(state_one_stage_back(world_, world_.settings.stage_step()));
    forces_ = smooth_forces(world_.terms, current_poses(world_));
  }
}

namespace {

// The state's bytes: a tag and format version, then counts and doubles in a fixed order.
constexpr char kStateTag[8] = {'T', 'M', 'B', 'S', 'T', 'A', 'T', '2'};  // 2: BDF2 impulses

class StateWriter {
 public:
  void count(std::uint64_t n) { raw(&n, sizeof n); }
  void number(double x) { raw(&x, sizeof x); }
  template <typename Derived>
  void numbers(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) number(m.derived().data()[i]);
  }
  void raw(const void* data, size_t size) { bytes.append(static_cast<const char*>(data), size); }
  std::string bytes;
};

class StateReader {
 public:
  explicit StateReader(const std::string& bytes) : bytes_(bytes) {}
  std::uint64_t count() {
    std::uint64_t n = 0;
    raw(&n, sizeof n);
    return n;
  }
  double number() {
    double x = 0.0;
    raw(&x, sizeof x);
    return x;
  }
  template <typename Derived>
  void numbers(Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.derived().data()[i] = number();
  }
  void expect_count(std::uint64_t expected, const char* what) {
    const std::uint64_t n = count();
    if (n != expected)
      throw std::invalid_argument(std::string("the state has ") + std::to_string(n) + " " + what +
                                  ", the scene " + std::to_string(expected));
  }
  void raw(void* out, size_t size) {
    if (bytes_.size() - offset_ < size) throw std::invalid_argument("the state is truncated");
    std::memcpy(out, bytes_.data() + offset_, size);
    offset_ += size;
  }
  bool done() const { return offset_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  size_t offset_ = 0;
};

}  // namespace

std::string Simulation::save_state() const {
  StateWriter w;
  w.raw(kStateTag, sizeof kStateTag);
  w.count(static_cast<std::uint64_t>(world_.step));
  w.number(world_.time);
  w.number(world_.torque_work);
  w.count(world_.bodies.size());
  for (const RigidBody& body : world_.bodies) {
    w.numbers(body.position);
    w.numbers(body.R0);
    w.numbers(body.omega);
    w.numbers(body.velocity);
    w.numbers(body.angular_velocity);
  }
  const EnergyTerms& t = world_.terms;
  w.count(t.joints.size());
  for (const JointConstraintTerm& joint : t.joints) w.numbers(joint.data.multipliers);
  w.count(t.joint_limits.size());
  for (const JointLimitTerm& limit : t.joint_limits) {
    w.number(limit.data.lower_multiplier);
    w.number(limit.data.upper_multiplier);
    w.number(limit.data.reference);
  }
  w.count(t.joint_motors.size());
  for (const JointMotorTerm& motor : t.joint_motors) w.number(motor.data.reference);
  w.count(t.joint_springs.size());
  for (const JointSpringTerm& spring : t.joint_springs) w.number(spring.data.reference);
  w.count(forces_.size());
  for (const Vector6d& f : forces_) w.numbers(f);
  w.count(history_.started ? history_.bodies.size() : 0);
  if (history_.started) {
    w.number(history_.euler_next ? 1.0 : 0.0);
    for (const Bdf2History::Body& past : history_.bodies) {
      w.numbers(past.position);
      w.numbers(past.velocity);
      w.numbers(past.rotation);
      w.numbers(past.rotation_rate);
      w.numbers(past.current_rotation_rate);
      w.numbers(past.stop_force);
    }
  }
  return std::move(w.bytes);
}

void Simulation::load_state(const std::string& bytes) {
  StateReader r(bytes);
  char tag[sizeof kStateTag];
  r.raw(tag, sizeof tag);
  if (std::memcmp(tag, kStateTag, sizeof tag) != 0)
    throw std::invalid_argument("not a Tumble simulation state (or another format version)");
  // Read into copies: a bad state leaves this one as it was.
  std::vector<RigidBody> bodies = world_.bodies;
  EnergyTerms t = world_.terms;
  std::vector<Vector6d> forces = forces_;
  const long step = static_cast<long>(r.count());
  const double time = r.number();
  const double torque_work = r.number();
  r.expect_count(bodies.size(), "bodies");
  for (RigidBody& body : bodies) {
    r.numbers(body.position);
    r.numbers(body.R0);
    r.numbers(body.omega);
    r.numbers(body.velocity);
    r.numbers(body.angular_velocity);
    // Bad bytes are bad input, not a broken invariant: refused here, before Newton asserts.
    if (!body.position.allFinite() || !body.omega.allFinite() || !body.velocity.allFinite() ||
        !body.angular_velocity.allFinite() || !so3::is_rotation(body.R0, 1e-6))
      throw std::invalid_argument("the state of body \"" + body.name +
                                  "\" is not finite or its rotation is not a rotation");
  }
  r.expect_count(t.joints.size(), "joints");
  for (JointConstraintTerm& joint : t.joints) r.numbers(joint.data.multipliers);
  r.expect_count(t.joint_limits.size(), "joint limits");
  for (JointLimitTerm& limit : t.joint_limits) {
    limit.data.lower_multiplier = r.number();
    limit.data.upper_multiplier = r.number();
    limit.data.reference = r.number();
  }
  r.expect_count(t.joint_motors.size(), "joint motors");
  for (JointMotorTerm& motor : t.joint_motors) motor.data.reference = r.number();
  r.expect_count(t.joint_springs.size(), "joint drives");
  for (JointSpringTerm& spring : t.joint_springs) spring.data.reference = r.number();
  r.expect_count(forces.size(), "trapezoidal force blocks");
  for (Vector6d& f : forces) r.numbers(f);
  Bdf2History history;
  const std::uint64_t history_bodies = r.count();
  if (history_bodies != 0) {
    if (world_.settings.integrator != Integrator::bdf2 || history_bodies != bodies.size())
      throw std::invalid_argument("the state has a BDF2 history of " +
                                  std::to_string(history_bodies) + " bodies, the scene " +
                                  (world_.settings.integrator == Integrator::bdf2
                                       ? std::to_string(bodies.size())
                                       : std::string("does not use BDF2")));
    history.started = true;
    history.euler_next = r.number() != 0.0;
    history.bodies.resize(bodies.size());
    for (Bdf2History::Body& past : history.bodies) {
      r.numbers(past.position);
      r.numbers(past.velocity);
      r.numbers(past.rotation);
      r.numbers(past.rotation_rate);
      r.numbers(past.current_rotation_rate);
      r.numbers(past.stop_force);
    }
  }
  if (!r.done()) throw std::invalid_argument("the state has trailing bytes");
  // The collision world and the contact stage refer to world_, which stays where it is.
  world_.step = step;
  world_.time = time;
  world_.torque_work = torque_work;
  world_.bodies = std::move(bodies);
  world_.terms = std::move(t);
  forces_ = std::move(forces);
  history_ = std::move(history);
}

// Newton starts where the inertia terms put each body (x̃, Q̃: the step's motion without forces)
// when the whole way there from the stage start is clear: no pair closes below the separation
// floor of the start (conservative advancement, as the line search's bound) and the end state is
// valid. A body that rests or moves steadily then starts within the step's change of velocity of
// its solution: a creeping pyramid (scenes/pyramid_55.json) had started each step 1.7e-7 m (its
// creep per step, the friction's smooth zone ε_v h) from it, where the friction's curvature
// changes over ε, and took four Newton iterations per resting step at a linear rate. IPC starts
// from q_t; a prediction that collides is not taken, so nothing else changes there. The fixed
// reference parametrization keeps its references: it starts from q_t.
void Simulation::start_from_prediction(Poses& poses) const {
  if (world_.settings.newton.parametrization == Parametrization::fixed_reference) return;
  Poses candidate = poses;
  for (const InertiaTerm& term : world_.terms.inertia) {
    // A body whose prediction is where it is (at rest) keeps its pose bit for bit: a rounded
    // copy of it would change nothing but the rounding, which a hard landing step amplifies
    // (the first step of compare_engines' pile of 1000 at h = 1/15 took 436 Newton iterations
    // from the polar factor of its own rotation, 127 from q_t).
    const BodyPose& now = poses[static_cast<size_t>(term.body)];
    if (term.predicted_position == now.x && term.predicted_rotation == now.rotation()) continue;
    // Q̃ is a rotation only at rest (implicit Euler's 2R - exp(-τω)R, BDF2's blend of two):
    // its nearest rotation, the polar factor.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(term.predicted_rotation,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d rotation = svd.matrixU() * svd.matrixV().transpose();
    if (rotation.determinant() < 0.0 || !so3::is_rotation(rotation)) return;
    candidate[static_cast<size_t>(term.body)] = {term.predicted_position, rotation,
                                                 Eigen::Vector3d::Zero()};
  }
  if (contacts_->clear_path(poses, candidate) && valid_state(candidate))
    poses = std::move(candidate);
}

// Finite, a finite barrier energy on the state's own pairs, and every exact distance within d̂
// positive: the barrier's pairs and the exact distances are two computations, and a state must
// pass both. (An experimental build, since discarded, wrote energy.csv min_gap -3.9e-11 m on
// states that passed both checks; the cause is not found: docs/performance.md, "stop 47".)
bool Simulation::valid_state(const Poses& poses) const {
  for (const BodyPose& pose : poses)
    if (!pose.x.allFinite() || !pose.R0.allFinite() || !pose.omega.allFinite()) return false;
  return std::isfinite(contacts_->value(poses)) && contacts_->separated(poses);
}

void Simulation::couple_joints(std::vector<std::pair<int, int>>& couplings) const {
  const std::vector<std::pair<int, int>> jointed = jointed_body_pairs(world_);
  couplings.insert(couplings.end(), jointed.begin(), jointed.end());
}

// k = κ m/τ² and κ I/τ² (τ the stage step, I the mean principal moment, tr(inertia)/3) of the
// lighter dynamic body of each joint; limits use the stiffness of their coordinate's kind.
void Simulation::set_joint_stiffness(double h) {
  struct Scale {
    double mass, moment;
  };
  auto scale = [&](int a, int b) {
    Scale s{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    for (int body : {a, b}) {
      if (body == kWorld || world_.bodies[static_cast<size_t>(body)].fixed) continue;
      const RigidBody& rb = world_.bodies[static_cast<size_t>(body)];
      s.mass = std::min(s.mass, rb.mass);
      s.moment = std::min(s.moment, rb.inertia.trace() / 3.0);
    }
    return s;
  };
  for (JointConstraintTerm& joint : world_.terms.joints) {
    const Scale s = scale(joint.a.body, joint.b.body);
    joint.data.linear_stiffness = kJointPenaltyFactor * s.mass / (h * h);
    joint.data.angular_stiffness = kJointPenaltyFactor * s.moment / (h * h);
  }
  for (JointLimitTerm& limit : world_.terms.joint_limits) {
    const Scale s = scale(limit.coordinate.a.body, limit.coordinate.b.body);
    limit.data.stiffness = kJointPenaltyFactor *
                           (limit.coordinate.type == JointType::slider ? s.mass : s.moment) /
                           (h * h);
  }
  for (JointMotorTerm& motor : world_.terms.joint_motors) motor.data.slip = kMotorSlipSpeed * h;
}

// The multipliers' Newton step (solver/constraint_space.hpp, eq. C1) over every joint residual
// and every limit that pushes (its force max(0, μ - k g) is positive), with the factor of the
// solve just finished; should conjugate gradients meet a non-positive curvature (a factor gone
// stale), the classic update λ <- λ + k c instead. A limit's energy is -μ g + ½ k g² while it
// pushes, so its μ moves by -Δλ, and is clamped at 0, which releases it.
bool Simulation::update_joint_multipliers(const Poses& poses, StepReport& report) {
  // With the trapezoidal rule a joint's λ acts in both halves of the step (a limit's only in the
  // implicit one), so a change Δλ of a joint moves the residuals about twice as much as (C1)
  // predicts from the implicit half: to first order the response is A D Δλ with D = 2 on joint
  // rows and 1 on limit rows, whose solution is D⁻¹ times that of (C1): half the step on joint
  // rows. (Measured: the rounds then contract by only about 0.2; GMRES on the exact first-order
  // response J H⁻¹ (Jᵀ + J₀ᵀ), J₀ at the start of the step, did no better: docs/joints.md.)
  const double fraction = world_.settings.integrator == Integrator::trapezoidal ? 0.5 : 1.0;
  const double length_scale = world_.settings.newton.length_scale;
  std::vector<ConstraintRow> rows;
  for (const JointConstraintTerm& joint : world_.terms.joints) {
    const Eigen::Matrix<double, 6, 1> c = joint.residuals(poses);
    const Eigen::Matrix<double, 6, 12> J = joint.jacobian(poses);
    for (int i = 0; i < joint.count(); ++i) {
      const bool positional = i < joint.positional_count();
      rows.push_back({{joint.a.body, joint.b.body},
                      J.row(i).transpose(),
                      c[i],
                      positional ? joint.data.linear_stiffness : joint.data.angular_stiffness,
                      positional ? length_scale : 1.0});
    }
  }
  struct LimitRow {
    size_t limit;
    bool upper;
  };
  std::vector<LimitRow> limit_rows;
  for (size_t l = 0; l < world_.terms.joint_limits.size(); ++l) {
    const JointLimitTerm& limit = world_.terms.joint_limits[l];
    const JointScalar q = limit.coordinate.evaluate(poses, limit.data.reference);
    const std::array<int, 2> bodies{limit.coordinate.a.body, limit.coordinate.b.body};
    const double lower_gap = q.value - limit.lower, upper_gap = limit.upper - q.value;
    const double scale = limit.coordinate.type == JointType::slider ? length_scale : 1.0;
    if (limit.data.lower_multiplier - limit.data.stiffness * lower_gap > 0.0) {
      rows.push_back({bodies, q.gradient, lower_gap, limit.data.stiffness, scale});
      limit_rows.push_back({l, false});
    }
    if (limit.data.upper_multiplier - limit.data.stiffness * upper_gap > 0.0) {
      rows.push_back({bodies, -q.gradient, upper_gap, limit.data.stiffness, scale});
      limit_rows.push_back({l, true});
    }
  }
  ConstraintSpaceSettings settings;
  settings.absolute = kMultiplierStepFloor * joint_tolerance();
  const ConstraintSpaceResult step = solve_constraint_space(rows, system_, solver_, settings);
  report.multiplier_iterations += step.iterations;
  if (!step.ok) {
    ++report.multiplier_fallbacks;
    classic_multiplier_update(poses);
    return false;
  }
  Eigen::Index r = 0;
  for (JointConstraintTerm& joint : world_.terms.joints)
    for (int i = 0; i < joint.count(); ++i) joint.data.multipliers[i] += fraction * step.step[r++];
  for (const LimitRow& row : limit_rows) {
    JointLimitTerm& limit = world_.terms.joint_limits[row.limit];
    double& mu = row.upper ? limit.data.upper_multiplier : limit.data.lower_multiplier;
    mu = std::max(0.0, mu - step.step[r++]);
  }
  return true;
}

void Simulation::classic_multiplier_update(const Poses& poses) {
  const double fraction = world_.settings.integrator == Integrator::trapezoidal ? 0.5 : 1.0;
  for (JointConstraintTerm& joint : world_.terms.joints) joint.update_multipliers(poses, fraction);
  for (JointLimitTerm& limit : world_.terms.joint_limits) limit.update_multipliers(poses);
}

double Simulation::joint_tolerance() const {
  return world_.settings.integrator == Integrator::trapezoidal ? kTrapezoidalJointTolerance
                                                               : kJointTolerance;
}

double Simulation::joint_error(const Poses& poses) const {
  const double length_scale = world_.settings.newton.length_scale;
  double error = 0.0;
  for (const JointConstraintTerm& joint : world_.terms.joints)
    error = std::max(error, joint.error(poses, length_scale));
  for (const JointLimitTerm& limit : world_.terms.joint_limits)
    error = std::max(error, limit.error(poses) /
                                (limit.coordinate.type == JointType::slider ? length_scale : 1.0));
  return error;
}

// Implicit Euler: the current state. Trapezoidal rule: the explicit half step IE*(h/2) with the
// smooth forces of the last implicit stage and the joints' constraint forces at the current
// configuration with the current multipliers (sim/integrator.hpp).
StageState Simulation::stage_start() const {
  switch (world_.settings.integrator) {
    case Integrator::trapezoidal: {
      std::vector<Vector6d> forces = joint_constraint_forces(world_.terms, current_poses(world_));
      for (size_t i = 0; i < forces.size(); ++i) forces[i] += forces_[i];
      StageState half = explicit_half_step(world_, forces, world_.settings.stage_step());
      half.tau = world_.settings.stage_step();
      return half;
    }
    case Integrator::bdf2:
      return bdf2_stage(world_, history_);
    case Integrator::implicit_euler:
      break;
  }
  return implicit_euler_stage(world_, world_.settings.time_step);
}

// x̃ = x_s + τ v_s and Q̃ = R_s + (I - exp(-τ ω_s)) R_s for the inertia terms, τ the stage step and s
// the stage start; the values at the stage start that the damping and torque potentials are
// measured from.
void Simulation::predict(const StageState& stage) {
  const double h = stage.tau;
  const Poses& start = stage.poses;
  const bool given_prediction = !stage.rotation_prediction.empty();  // BDF2
  world_.terms.inertia.clear();
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    const RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d R = start[i].rotation();
    world_.terms.inertia.push_back(
        {static_cast<int>(i), body.mass, body.second_moment, start[i].x + h * stage.velocity[i],
         given_prediction ? stage.rotation_prediction[i]
                          : predicted_rotation(R, stage.angular_velocity[i], h),
         h});
  }
  // A torque's work potential has the exact torque as its gradient at its reference rotation,
  // and an error of ½ θ × T at a turn θ from it: implicit Euler and the trapezoidal rule refer it
  // to the stage start (an O(h) error, within their order); BDF2 to the predicted end rotation,
  // exp(τ ω̂) R̂, so that the error is O(h²) and the method keeps its order.
  for (ForceTerm& force : world_.terms.forces) {
    const size_t b = static_cast<size_t>(force.body);
    force.data.start_rotation =
        given_prediction
            ? Eigen::Matrix3d(so3::exp(h * stage.angular_velocity[b]) * start[b].rotation())
            : start[b].rotation();
  }
  for (SpringTerm& spring : world_.terms.springs) {
    spring.data.start_length = stage.start_value([&](const Poses& p) { return spring.length(p); });
    spring.data.time_step = h;
  }
  // q_s of the joint coordinates: each state's coordinate unwrapped from the previous step's,
  // then combined.
  auto start_coordinate = [&](const JointCoordinate& coordinate, double previous) {
    return stage.start_value([&](const Poses& p) { return coordinate.value(p, previous); });
  };
  for (JointLimitTerm& limit : world_.terms.joint_limits)
    limit.data.reference = start_coordinate(limit.coordinate, limit.data.reference);
  for (JointMotorTerm& motor : world_.terms.joint_motors) {
    motor.data.reference = start_coordinate(motor.coordinate, motor.data.reference);
    motor.data.time_step = h;
    motor.data.effort_scale = 1.0 / world_.settings.implicit_impulse_share();
  }
  for (JointSpringTerm& spring : world_.terms.joint_springs) {
    spring.data.reference = start_coordinate(spring.coordinate, spring.data.reference);
    spring.data.time_step = h;
  }
}

// v = (x - x_s)/τ and ω = log(R R_sᵀ)/τ (world frame): the velocities the implicit Euler stage's
// incremental potential is built on (see docs/integrators.md). For the trapezoidal rule, also the
// smooth forces at the new state, which its next explicit half step applies.
void Simulation::update_velocities(const StageState& stage, const Poses& end) {
  const double h = stage.tau;
  const bool bdf2 = !stage.rotation_start.empty();  // a BDF2 stage (not a restart's)
  if (bdf2) bdf2_update(world_, stage, end, history_);
  Poses recentred = end;
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    // Re-orthonormalise through the quaternion: products of exp() drift by rounding over many
    // steps; this moves R by O(1e-16) per step.
    const Eigen::Matrix3d R = Eigen::Quaterniond(end[i].rotation()).normalized().toRotationMatrix();
    if (!bdf2) {
      body.velocity = (end[i].x - stage.poses[i].x) / h;
      body.angular_velocity = so3::log(R * stage.poses[i].rotation().transpose()) / h;
    }
    TUMBLE_ASSERT(so3::is_rotation(R), "a body's rotation after the step");
    body.position = end[i].x;
    body.R0 = R;
    body.omega.setZero();
    recentred[i] = {end[i].x, R, Eigen::Vector3d::Zero()};
  }
  if (world_.settings.integrator == Integrator::trapezoidal)
    forces_ = smooth_forces(world_.terms, recentred);
}

EnergyReport Simulation::energies() const {
  EnergyReport e;
  const Poses poses = current_poses(world_);
  double mass = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // Σ m x
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    const RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d I = body.world_inertia(poses[i].rotation());
    e.kinetic += 0.5 * body.mass * body.velocity.squaredNorm() +
                 0.5 * body.angular_velocity.dot(I * body.angular_velocity);
    e.linear_momentum += body.mass * body.velocity;
    mass += body.mass;
    moment += body.mass * body.position;
    e.angular_momentum +=
        body.position.cross(body.mass * body.velocity) + I * body.angular_velocity;
  }
  e.angular_momentum_com = e.angular_momentum;
  if (mass > 0.0) e.angular_momentum_com -= (moment / mass).cross(e.linear_momentum);
  for (const GravityTerm& term : world_.terms.gravity) e.gravity += term.potential(poses);
  for (const SpringTerm& term : world_.terms.springs) e.spring += term.potential(poses);
  for (const ForceTerm& term : world_.terms.forces) e.force += term.force_potential(poses);
  e.force += world_.torque_work;
  for (const BarrierTerm& term : contacts_->barrier_terms(poses)) {
    e.contact += term.value(poses);
    ++e.contacts;
  }
  for (const JointSpringTerm& term : world_.terms.joint_springs) e.joint += term.potential(poses);
  e.joint_error = joint_error(poses);
  e.min_gap = collision_.min_distance(poses, std::max(10.0 * world_.contact.activation_distance,
                                                      world_.settings.newton.length_scale));
  return e;
}

std::vector<Vector6d> Simulation::stop_forces(const Poses& poses) const {
  std::vector<Vector6d> forces(world_.bodies.size(), Vector6d::Zero());
  auto add = [&](int body, const Eigen::Vector3d& point, const Eigen::Vector3d& force) {
    if (body == kWorld) return;
    Vector6d& f = forces[static_cast<size_t>(body)];
    f.head<3>() += force;
    f.tail<3>() += (point - poses[static_cast<size_t>(body)].x).cross(force);
  };
  for (const ContactForce& contact : contacts_->forces(poses, step_share_, world_.terms.friction)) {
    add(contact.body_a, contact.point, contact.force);
    add(contact.body_b, contact.point, -contact.force);
  }
  for (const JointLimitTerm& limit : world_.terms.joint_limits) {
    add_negative_gradient(limit.derivatives(poses, HessianKind::exact), forces);
  }
  return forces;
}

std::vector<ContactForce> Simulation::contact_forces() const {
  return contacts_->forces(current_poses(world_), step_share_, world_.terms.friction);
}

// -∇E over the two bodies' DOFs of each joint's constraint and limit terms with the multipliers
// of the step's last solve (before their update), λ·c + ½ k c²: the force that acted, which
// balances the other forces of that solve to its tolerance. Motors, drives and damping are
// actuation, not constraint: left out (as MuJoCo's efc_force leaves out qfrc_actuator).
// Slots 6-8 and 9-11 are the force on body_b and its torque about the centre of mass.
std::vector<JointForce> Simulation::joint_forces() const {
  const Poses poses = current_poses(world_);
  const EnergyTerms& terms = world_.terms;
  // Before the first step: the current terms (multipliers zero, so only penalty forces).
  const bool solved = solved_joints_.size() == terms.joints.size();
  const std::vector<JointConstraintTerm>& joints = solved ? solved_joints_ : terms.joints;
  const std::vector<JointLimitTerm>& limits = solved ? solved_limits_ : terms.joint_limits;
  std::vector<Vector12d> effort(joints.size(), Vector12d::Zero());
  for (size_t j = 0; j < joints.size(); ++j)
    effort[j] -= joints[j].derivatives(poses, HessianKind::exact).gradient;
  // Limits act in the trapezoidal rule's implicit half only (like contact): the step's mean is
  // τ/h of the stage's force (1 for a step made by implicit Euler).
  const double limit_mean = step_share_;
  for (const JointLimitTerm& limit : limits)
    if (limit.coordinate.joint >= 0)
      effort[static_cast<size_t>(limit.coordinate.joint)] -=
          limit_mean * limit.derivatives(poses, HessianKind::exact).gradient;

  std::vector<JointForce> out(terms.joints.size());
  for (size_t j = 0; j < terms.joints.size(); ++j) {
    const JointConstraintTerm& joint = joints[j];
    const Vector12d& g = effort[j];
    const Eigen::Vector3d anchor = anchor_pose(poses, joint.b).point;
    if (joint.b.body != kWorld) {
      out[j].force = g.segment<3>(6);
      out[j].torque = g.segment<3>(9) -
                      (anchor - poses[static_cast<size_t>(joint.b.body)].x).cross(out[j].force);
    } else {  // the reaction on the world: minus what body_a receives
      const Eigen::Vector3d force_a = g.head<3>();
      const Eigen::Vector3d torque_a =
          g.segment<3>(3) - (anchor - poses[static_cast<size_t>(joint.a.body)].x).cross(force_a);
      out[j].force = -force_a;
      out[j].torque = -torque_a;
    }
  }
  return out;
}

std::string Simulation::failure_message(const StepReport& report) const {
  std::string message = failure_reason(report);
  // A step that failed after splits failed in a part of the deepest split (advance_implicit_euler);
  // step_splits counts every split of the step, at all depths.
  if (!message.empty() && report.step_splits > 0) {
    const int depth = world_.settings.max_step_splits;
    const double parts = std::ldexp(1.0, depth);  // 2^depth, whatever depth a caller set
    std::ostringstream text;
    text << " (the step was made in parts down to h/" << parts << " = "
         << world_.settings.time_step / parts << " s, " << report.step_splits
         << " splits in all; solver.max_step_splits = " << depth << ")";
    message += text.str();
  }
  return message;
}

std::string Simulation::failure_reason(const StepReport& report) const {
  const IntegrationSettings& settings = world_.settings;
  char text[512];
  const double last_step = report.newton.step_sizes.empty() ? 0.0 : report.newton.step_sizes.back();
  switch (report.failure) {
    case StepFailure::none:
      return "";
    case StepFailure::joint_rounds:
      std::snprintf(text, sizeof text,
                    "the joint error %.3g stayed above its tolerance %.3g after %d multiplier "
                    "rounds; try a smaller time_step",
                    report.joint_error, report.joint_tolerance, report.joint_rounds);
      return text;
    case StepFailure::explicit_half_step:
      return "the trapezoidal rule's explicit half step has no solution (a large torque impulse "
             "for this time_step); try a smaller time_step or integrator \"implicit_euler\"";
    case StepFailure::invalid_state:
      return "the step ended in an invalid state (a non-positive gap or a non-finite value) and "
             "was undone; try a smaller time_step";
    case StepFailure::newton:
      break;
  }
  switch (report.newton.stop) {
    case NewtonStop::iteration_limit:
      std::snprintf(text, sizeof text,
                    "a Newton solve reached solver.max_iterations = %d with its last scaled step "
                    "%.3g above solver.tolerance = %.3g (|gradient| %.3g); try a smaller time_step "
                    "or a larger solver.max_iterations",
                    settings.newton.max_iterations, last_step, settings.newton.tolerance,
                    report.newton.gradient_norm);
      return text;
    case NewtonStop::no_descent:
      std::snprintf(text, sizeof text,
                    "the line search found no decrease along the Newton direction (last scaled "
                    "step %.3g, |gradient| %.3g); try a smaller time_step",
                    last_step, report.newton.gradient_norm);
      return text;
    case NewtonStop::at_separation_floor:
      return "every moving body was already at its time-of-impact floor, so no step was possible; "
             "try a smaller time_step";
    case NewtonStop::not_factorizable:
      return "the Newton matrix did not factorise even after projection and a diagonal shift; "
             "check for bodies with a tiny mass or inertia, or try a smaller time_step";
    case NewtonStop::invalid_system:
      return "the Newton system held a NaN or Inf; try a smaller time_step";
    case NewtonStop::converged:
      break;
  }
  return "a Newton solve did not converge";
}

}  // namespace tumble
