// One time step as a readable sequence of stages (MuJoCo-style flat data flow):
//   [explicit half step (trapezoidal) | extrapolation of two states (BDF2)] -> predict ->
//   lagged friction -> Newton (primitive pairs at the iterate, assemble, factorise, solve,
//   time of impact, line search on the true geometry, re-centre), per joint multiplier round ->
//   update velocities
// Writing output is the caller's stage (io/output_writer), after each step.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <string>

#include "tumble/sim/contact_stage.hpp"
#include "tumble/sim/integrator.hpp"
#include "tumble/sim/restitution.hpp"
#include "tumble/sim/world.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

// Why a step did not converge (none when it did), in the order the step meets them.
enum class StepFailure {
  none,
  newton,              // a Newton solve ended unconverged: newton.stop says how
  joint_rounds,        // the joint error stayed above its tolerance for 20 multiplier rounds
  explicit_half_step,  // trapezoidal: the explicit half step has no exact solution
  invalid_state,       // the step ended non-finite or touching and was undone
};

struct StepReport {
  NewtonResult newton;  // summed over the step's Newton solves; converged: the step as a whole
  StepFailure failure = StepFailure::none;
  double joint_error = 0.0;  // joint_rounds: the error after the last round (joint_error's units)
  double joint_tolerance = 0.0;  // joint_rounds: the tolerance of the stage that missed it
  int joint_rounds = 0;          // joint_rounds: that stage's rounds (at most 20)
  int solves = 0;  // Newton solves in the step (friction updates and joint multiplier rounds)
  int joint_iterations =
      0;  // augmented-Lagrangian rounds (Newton solves with updated λ) for joints
  int multiplier_iterations = 0;  // conjugate-gradient iterations of the multiplier steps
  int multiplier_fallbacks = 0;   // multiplier steps replaced by the classic update
  // Newton solves whose friction lag was still changing after contact.max_solves solves (the
  // step goes on with the last lag; docs/contact.md, "Friction").
  int friction_lag_capped = 0;
  // Times the step's second solve started again at the first one's start (at most one per
  // stage): the first solution's friction lag carried over ten times the normal force of the one
  // it was solved with (a landing; Simulation::solve, docs/contact.md "Friction").
  int landing_restarts = 0;
  // BDF2: bodies that took an impulse in the step (an impact, a limit that engaged): a BDF2 step
  // is then solved again by implicit Euler, and the next step is implicit Euler's too
  // (sim/integrator.hpp, bdf2_impulses). Solves and iterations above add up over every attempt.
  int bdf2_restarts = 0;
  // Implicit Euler: times a step (or a part of it) that did not converge was taken back and split
  // into two of half its length (IntegrationSettings::max_step_splits); 0 when the step converged
  // as one. Solves and iterations above add up over every attempt.
  int step_splits = 0;
  // BDF2 and the trapezoidal rule: 1 when the step did not converge and was made again by
  // implicit Euler (split as that needs, step_splits); after BDF2's, the next step is implicit
  // Euler's too.
  int euler_fallbacks = 0;
  // Restitution (sim/restitution.hpp): contact rows that struck faster than
  // contact.restitution_threshold with e > 0, and the bodies whose velocities the restitution
  // stage set; restitution_converged false: its passes stopped at their cap.
  int restitution_impacts = 0;
  int restitution_bodies = 0;
  bool restitution_converged = true;
  double restitution_seconds = 0.0;  // the restitution stage (included in seconds)
  double seconds = 0.0;
  // Primitive pairs at the iterates, exact distances (the line search's check), time of impact,
  // the friction lag, and the pair queries of the gap-limited directions.
  double collision_seconds = 0.0;
};

struct EnergyReport {
  double kinetic = 0.0;
  double gravity = 0.0;
  double spring = 0.0;
  double force = 0.0;    // -F·p of constant forces plus the accumulated work of constant torques
  double contact = 0.0;  // barrier energy of the primitive pairs
  int contacts = 0;      // primitive pairs with gap below the activation distance
  double min_gap = 0.0;  // smallest signed distance between bodies/ground (inf: none nearby)
  double joint = 0.0;    // stored energy of the joints' PD drives, ½ k_p (q - q*)²
  // Largest joint violation: positional residuals divided by solver.length_scale, angular
  // residuals and hinge limits in rad, slider limits divided by solver.length_scale (0: no joints).
  double joint_error = 0.0;
  Eigen::Vector3d linear_momentum = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_momentum = Eigen::Vector3d::Zero();  // about the world origin
  // About the centre of mass of the non-fixed bodies, L - X × p: conserved under uniform gravity
  // (which has no torque about it) where nothing else acts from outside.
  Eigen::Vector3d angular_momentum_com = Eigen::Vector3d::Zero();

  double potential() const { return gravity + spring + force + contact + joint; }
  double total() const { return kinetic + potential(); }
};

// The constraint force of one joint at the end of a step (output.forces: joints.csv): what its
// constraint and its limit exert on body_b (motors, drives and damping are actuation, left out),
// world frame; the torque about side b's anchor point (for body_b "world": the reaction on the
// world, about the same point).
struct JointForce {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // N m
};

// A body's kinematic state in the frame trajectory.csv uses: the body frame's origin (the shape
// origin) and that point's velocity, the rotation body frame -> world, the angular velocity
// (world). World keeps the centre of mass instead (body/rigid_body.hpp).
struct BodyState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();          // m/s
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // rad/s
};

class Simulation {
 public:
  explicit Simulation(World world);
  Simulation(const Simulation&) = delete;  // the contact stage refers to the world
  Simulation& operator=(const Simulation&) = delete;

  StepReport step();
  // One line for a user: which limit a step that did not converge hit, its figure against the
  // bound, and what to try (empty for a converged step).
  std::string failure_message(const StepReport& report) const;
  const World& world() const { return world_; }
  const ContactStage& contacts() const { return *contacts_; }
  EnergyReport energies() const;
  // The forces of the current state, as the step that ended there solved them (friction of its
  // last lag, joints with their updated multipliers); one JointForce per joint, in scene order.
  std::vector<ContactForce> contact_forces() const;
  std::vector<JointForce> joint_forces() const;
  int symbolic_analyses() const { return solver_.symbolic_analyses(); }
  // One per body, in scene order.
  std::vector<BodyState> body_states() const;
  // Replaces the state of every body, as if the scene had started there (the trapezoidal rule's
  // force cache is rebuilt, BDF2 takes its starter step again; joint multipliers, the hinge angles'
  // unwrapping and the step count carry on). A fixed body's state cannot change. Throws
  // std::invalid_argument, naming the body, when a value is not finite, a rotation is not
  // orthonormal with determinant 1 (within 1e-9), or the configuration is not intersection-free;
  // the state is then unchanged.
  void set_body_states(const std::vector<BodyState>& states);
  // Everything the next step depends on, as bytes (a checkpoint's payload, io/checkpoint.hpp):
  // the bodies' poses and velocities, time, step count, the constant torques' accumulated work,
  // the joints' and limits' multipliers, the unwrapping references of the joint coordinates, and
  // the trapezoidal rule's forces at the current state, BDF2's history. Doubles are stored bit for
  // bit, so a simulation loaded from them steps exactly as the one saved. Everything else is
  // rebuilt by each step (the lagged friction, the predictions, the Newton system) or is the
  // scene's.
  std::string save_state() const;
  // Restores a save_state() of a simulation of the same scene. Throws std::invalid_argument,
  // leaving the state unchanged, when the bytes are not such a state (another scene's counts, a
  // truncated or foreign blob).
  void load_state(const std::string& bytes);

 private:
  std::string failure_reason(const StepReport& report) const;  // failure_message without splits
  StageState stage_start() const;
  void predict(const StageState& stage);
  // Predict, lag friction, and the joints' multiplier rounds of Newton solves from `poses`.
  void solve_stage(Poses& poses, StageState& stage, StepReport& report);
  void solve(Poses& poses, const StageState& stage, StepReport& report);
  // Newton's first iterate: the inertia terms' prediction where the whole way there from `poses`
  // is clear, else `poses` as they are.
  void start_from_prediction(Poses& poses) const;
  // The first Newton step of a solve with the re-lagged friction from its start `poses`, the
  // solution of the solve whose lag was `used`: the step of the change the re-lag makes to the
  // gradient there, through that solve's last factor (within the tolerance: the lag is consistent).
  Eigen::VectorXd relag_estimate(const Poses& poses, const std::vector<FrictionTerm>& used);
  // Takes that step when the way is clear and it is downhill; true if taken.
  bool take_relag_step(Poses& poses, const Eigen::VectorXd& step);
  bool valid_state(const Poses& poses) const;
  double joint_error(const Poses& poses) const;
  double joint_tolerance() const;  // of the integrator, in joint_error's units
  void couple_joints(std::vector<std::pair<int, int>>& couplings) const;
  void set_joint_stiffness(double h);  // h: the stage step
  // The multipliers' Newton step (solver/constraint_space.hpp); false: its conjugate gradients
  // failed and the classic update was made instead.
  bool update_joint_multipliers(const Poses& poses, StepReport& report);
  void classic_multiplier_update(const Poses& poses);  // λ <- λ + k c (½ k c: trapezoidal)
  // What a round needs to take a multiplier step back.
  struct MultiplierRestore {
    std::vector<JointConstraintTerm> joints;
    std::vector<JointLimitTerm> limits;
    Poses poses;
    bool newton_step = false;  // the last update was the Newton step
  };
  void update_velocities(const StageState& stage, const Poses& end);
  // One attempt at a step of length h by `method` (implicit Euler's stage; the others take their
  // own). Splitting is advance_implicit_euler's, the fallbacks step_or_fall_back's.
  void take_step(double h, Integrator method, StepReport& report);
  void advance_implicit_euler(double h, int splits, StepReport& report);
  bool step_or_fall_back(Integrator method, StepReport& report);
  void advance_bdf2(StepReport& report);
  void advance_trapezoidal(StepReport& report);
  // What a step changes besides what its stages rebuild: taken back when it is made again.
  struct StepStart {
    std::vector<RigidBody> bodies;
    EnergyTerms terms;
    std::vector<JointConstraintTerm> solved_joints;
    std::vector<JointLimitTerm> solved_limits;
    Bdf2History history;
    double torque_work = 0.0;
    std::vector<Vector6d> barrier_impulses;  // restitution's, of the parts before this one
  };
  StepStart step_start() const;
  void restore_step_start(StepStart&& start);
  void solve_bdf2_step(const Poses& start, Poses& poses, StageState& stage, StepReport& report);
  void end_bdf2_step(const StageState& stage, const StepReport& report);
  void restitute(const std::vector<BodyMotion>& start, StepReport& report);
  // The force (f, T) of the one-sided terms on every body at `poses`: contact (barrier and the
  // lagged friction) and joint limits (BDF2's impulse test, sim/integrator.hpp).
  std::vector<Vector6d> stop_forces(const Poses& poses) const;

  World world_;
  CollisionWorld collision_;
  std::unique_ptr<ContactStage> contacts_;
  std::vector<int> dof_block_;
  NewtonSystem system_;
  CholmodSolver solver_;
  // Trapezoidal rule: the smooth generalized forces (f, T) on each body at the current state.
  std::vector<Vector6d> forces_;
  // BDF2: the previous state and the matrix velocities (sim/integrator.hpp).
  Bdf2History history_;
  // Restitution's input within a step (sim/restitution.hpp): the barrier's impulse on each body
  // over the step's solves; empty when no material has restitution.
  std::vector<Vector6d> barrier_impulses_;
  // The contact rows at the end of the step's last part, as contact_forces() reports them with
  // that part's integrator: restitution's rows, gathered once (with barrier_impulses_).
  std::vector<ContactForce> step_contacts_;
  // IntegrationSettings::implicit_impulse_share of the stage the last step's last part solved
  // (implicit Euler's 1 for a trapezoidal step made again by it): what contact_forces() and
  // joint_forces() scale the stage's forces by.
  double step_share_ = 1.0;
  // BDF2: the bodies that took an impulse in the last step (bdf2_impulses), within the step.
  std::vector<bool> impulses_;
  // The joint and limit terms as the step's last converged solve had them (multipliers before
  // their update): what joint_forces() evaluates.
  std::vector<JointConstraintTerm> solved_joints_;
  std::vector<JointLimitTerm> solved_limits_;
};

}  // namespace tumble
