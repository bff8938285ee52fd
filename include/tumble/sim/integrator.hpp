// The three time integrators as stages around one implicit Euler solve (docs/integrators.md).
//
//   implicit Euler:  S_t ──IE(h)──> S_{t+1}
//   trapezoidal:     S_t ──IE*(h/2)──> S_½ ──IE(h/2)──> S_{t+1}
//   BDF2:            (S_{t-1}, S_t) ──extrapolate──> Ŝ ──IE(2h/3)──> S_{t+1}
//
// IE(τ) is the minimised incremental potential of length τ (energy/inertia.hpp) followed by the
// velocity update v = (x - x_s)/τ, ω = log(R R_sᵀ)/τ. IE*(τ) = IE(-τ)⁻¹ is its adjoint: the state
// from which implicit Euler with step -τ arrives at S_t. It is explicit. The composition of a
// consistent method with its adjoint is symmetric, hence of order 2 (Hairer, Lubich, Wanner,
// Geometric Numerical Integration, Sec. II.3); in translation it is exactly the trapezoidal rule
// x_{t+1} = x_t + h (v_t + v_{t+1})/2, v_{t+1} = v_t + h (f_t + f_{t+1})/(2m).
#pragma once

#include <Eigen/Core>
#include <type_traits>
#include <vector>

#include "tumble/energy/body_kinematics.hpp"
#include "tumble/energy/energy_terms.hpp"

namespace tumble {

struct World;

// The state an implicit Euler stage starts from, by body (fixed bodies: their pose, zero
// velocity). For implicit Euler it is the current state; for the trapezoidal rule it is the
// explicit half step, a virtual state that may overlap other bodies: it is only the reference of
// the stage's inertia and dissipation terms, while Newton starts from the current poses.
struct StageState {
  Poses poses;
  std::vector<Eigen::Vector3d> velocity;          // m/s
  std::vector<Eigen::Vector3d> angular_velocity;  // rad/s, world frame
  double tau = 0.0;                               // the stage step τ, s
  // BDF2: the stage start is a combination Σ w_k S_k of the current and the previous state
  // (weights 4/3 and -1/3). The dissipation potentials' references (a damper's length, a joint
  // coordinate, a friction contact's separation) are then that combination of their values at
  // each state, and the inertia term's prediction is given by rotation_prediction (Q̃ per body,
  // identity for fixed ones) instead of being derived from angular_velocity. Empty: the stage
  // start is `poses` itself.
  struct Weighted {
    double weight = 0.0;
    Poses poses;
  };
  std::vector<Weighted> combination;
  std::vector<Eigen::Matrix3d> rotation_start;       // BDF2: R̂ = Σ w_k R_k (not a rotation)
  std::vector<Eigen::Matrix3d> rotation_prediction;  // BDF2: Q̃ = R̂ + τ Σ w_k Ṙ_k
  // False when the explicit half step of some body has no exact solution (see (T2)): the step
  // is then reported as not converged.
  bool exact = true;

  // The stage-start value of a quantity f(poses): f at `poses`, or Σ w_k f(S_k).
  template <typename F>
  auto start_value(F&& f) const -> std::decay_t<decltype(f(poses))> {
    if (combination.empty()) return f(poses);
    std::decay_t<decltype(f(poses))> value = combination[0].weight * f(combination[0].poses);
    for (size_t k = 1; k < combination.size(); ++k)
      value += combination[k].weight * f(combination[k].poses);
    return value;
  }
};

// What BDF2 keeps between steps, by body (fixed bodies: their pose, zero rates). The rotation is
// integrated as a point R of R⁹ with the constant mass matrix J (the kinetic energy
// ½ tr(Ṙ J Ṙᵀ)), so its velocity is the 3×3 matrix Ṙ = (R_{t+1} - R̂)/τ, not a tangent vector:
// its normal part carries the centripetal term (docs/integrators.md, "BDF2").
struct Bdf2History {
  struct Body {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();               // x_{t-1}, m
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();               // v_{t-1}, m/s
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();           // R_{t-1}
    Eigen::Matrix3d rotation_rate = Eigen::Matrix3d::Zero();          // Ṙ_{t-1}, 1/s
    Eigen::Matrix3d current_rotation_rate = Eigen::Matrix3d::Zero();  // Ṙ_t, 1/s
    // The force (f, T) of the one-sided terms (contact, friction, joint limits) on the body at
    // the end of the last step, N and N m (bdf2_impulses); Simulation keeps it up to date.
    Vector6d stop_force = Vector6d::Zero();
  };
  // False before the first step and after a state was set from outside or a step was undone:
  // the next step starts the method again (bdf2_starting_history).
  bool started = false;
  // The last step had an impulse: the next is solved by implicit Euler too (bdf2_impulses).
  bool euler_next = false;
  std::vector<Body> bodies;
};

// The starter: a history one step back, to second order, from the current state and the
// accelerations (a, α) of every body (world frame; empty: zero):
//   x_{t-1} = x - h v + ½ h² a,  v_{t-1} = v - h a,  R_{t-1} = exp(-h ω + ½ h² α) R,
//   Ṙ_{t-1} = [ω - h α]x R_{t-1},  Ṙ_t = [ω]x R.
// BDF2's starting values need errors of O(h²) in positions and velocities alike, so the
// accelerations are needed to O(h): Simulation takes them from a trial step on the history of
// zero accelerations (bdf2_accelerations). Starting with one implicit Euler step instead (local
// error O(h²), a documented option of the method) kept the order but dissipated 4e-5 of the
// torque-free body's energy in that step, 100 times BDF2's own error at h = 1e-3 over 1 s.
Bdf2History bdf2_starting_history(const World& world, const std::vector<Vector6d>& accelerations);

// The accelerations of a BDF2 stage that ended at `end`: (v - v̂)/τ and (ω - ω̂)/τ.
std::vector<Vector6d> bdf2_accelerations(const World& world, const StageState& stage,
                                         const Poses& end);

// The BDF2 stage from the current state and a started history, τ = 2h/3:
//   x̂ = (4 x_t - x_{t-1})/3,  v̂ = (4 v_t - v_{t-1})/3,  x̃ = x̂ + τ v̂,
//   R̂ = (4 R_t - R_{t-1})/3,  Q̃ = R̂ + τ (4 Ṙ_t - Ṙ_{t-1})/3,
// `poses` holding x̂ and the geodesic extrapolation exp(log(R_t R_{t-1}ᵀ)/3) R_t (a rotation, the
// reference of the hinge angles' unwrapping), angular_velocity ω̂ = (4 ω_t - ω_{t-1})/3.
StageState bdf2_stage(const World& world, const Bdf2History& history);

// The BDF2 velocity update v = (x - x̂)/τ, Ṙ = (R - R̂)/τ, ω = vee(skew(Ṙ Rᵀ)) (world frame), the
// history moved on by one step. `end` holds the step's final poses; the bodies' velocities are
// written to `world`, whose poses must still be the step's start.
void bdf2_update(World& world, const StageState& stage, const Poses& end, Bdf2History& history);

// Impulses: a multistep method must not extrapolate across a velocity jump, and BDF2's velocity
// (x_{t+1} - x̂)/τ points backwards whenever a stop (contact, limit) holds the body short of
// x̂ = x_t + (x_t - x_{t-1})/3: a door reaching its hinge limit at 2 rad/s left it at -0.97 rad/s
// (up to -ω/2: a restitution of 1/2 that nothing in the scene has); a 50 m/s sphere stopped by a
// wall, extrapolated across the impact with no force, flew back at up to
// (3 v_t - v_{t-1})/2 = -21 m/s. So Simulation tests every BDF2 step: a body on which the force
// of the one-sided terms (`stop_forces` at `end`, against history's stop_force) changed by a
// velocity's worth comparable with its speed took an impulse (a contact or limit that engages or
// lets go, a friction contact that sticks). That step is solved again by implicit Euler (whose
// velocity (x_{t+1} - x_t)/h never reverses at a stop) from the same start, and so is the next
// (Bdf2History::euler_next), so that BDF2 resumes from two states after the impulse: a history
// of constant velocities through the first (v_{t-1} = v_t, wrong by h a) left an O(h) velocity
// error on the principal root, -0.64 % of a rolling sphere's distance at h = 0.005 after it
// landed. True for the bodies so flagged; `start` is the step's start.
std::vector<bool> bdf2_impulses(const World& world, const Poses& start, const Poses& end,
                                const std::vector<Vector6d>& stop_forces,
                                const Bdf2History& history);

// The history after a step solved by implicit Euler from `start` (the state at the step's start,
// with its velocities; `world` already at the step's end): S_{t-1} = start, S_t = the new state.
void bdf2_history_after_implicit_euler(const World& world, const StageState& start,
                                       Bdf2History& history);

// The implicit Euler stage: the current state, τ = h (a split step's part: its own length).
StageState implicit_euler_stage(const World& world, double tau);

StageState current_state(const World& world);

// The current state moved back by one stage step τ along each body's velocities,
// (x - τ v, exp(-τ ω) R): the reference of the dissipation potentials when the trapezoidal rule
// evaluates its first forces, so that a damper's force is -c l̇ there too.
StageState state_one_stage_back(const World& world, double tau);

// IE*(τ) from the current state, given the generalized force F = (f, T) on every body at the
// current state (force and world torque, N and N·m; smooth_forces below):
//   x_½ = x + τ v,  v_½ = v + τ f/m,  R_½ = exp(τ ω) R,  ω_½ from (T2) below.
StageState explicit_half_step(const World& world, const std::vector<Vector6d>& forces, double tau);

// ω_½ of the explicit half step: the backward stage IE(-τ) from (R_½, ω_½) has the prediction
// Q̃' = (2I - exp(τ ω_½)) R_½ (energy/inertia.hpp with step -τ), and its stationarity at R says
// that its inertia gradient equals the torque T acting at R:
//   (T2)  tr([e_j]x M (2I - exp(-τ ω_½))) = -τ² T_j,   M = R J R_½ᵀ,   j = 1, 2, 3,
// three equations for the three components of ω_½, solved by Newton's method. For an isotropic
// free body it gives tan-like growth of |ω_½| so that the following implicit stage turns by
// exactly τ|ω|: the trapezoidal rule turns such a body by exactly h|ω| per step. The left side
// is bounded by |M|, so a torque impulse τ²|T| much beyond tr J has no solution (a time step too
// large for the torque): the result is then the least-squares point, with exact = false.
struct HalfStepVelocity {
  Eigen::Vector3d angular_velocity;
  bool exact = true;
};
HalfStepVelocity explicit_half_step_angular_velocity(const Eigen::Matrix3d& rotation,
                                                     const Eigen::Matrix3d& half_rotation,
                                                     const Eigen::Matrix3d& second_moment,
                                                     const Eigen::Vector3d& torque, double tau);

// forces[b] -= the term's gradient block of each dynamic body b it acts on: the generalized force
// (f, T) of a potential term.
void add_negative_gradient(const TermDerivatives& d, std::vector<Vector6d>& forces);

// The generalized force (f, T) on every body at `poses` from the smooth potentials: gravity,
// constant forces and torques (T exactly the applied torque), springs with their dampers and
// joint drives. These are the forces the trapezoidal rule averages over the step. Left out:
// contact (barrier and friction), joint limits and motors, which act only in the implicit stage
// (the trapezoidal rule does not damp stiff modes: a barrier in both halves rings and gains
// energy), and the joints' constraints, which joint_constraint_forces adds with the multipliers
// of the current step. Dampers and drives are evaluated with the references of the last implicit
// stage, so at the end of a step they give the damping force of that stage.
std::vector<Vector6d> smooth_forces(const EnergyTerms& terms, const Poses& poses);

// The joints' constraint forces -∇c(q)ᵀ λ at `poses` for their current multipliers λ: the
// trapezoidal rule applies them in the explicit half step with the direction at the step's start
// and the multipliers of the step's own augmented-Lagrangian solve, so that the constraint
// impulse is split evenly between the directions at both ends, as in RATTLE.
std::vector<Vector6d> joint_constraint_forces(const EnergyTerms& terms, const Poses& poses);

}  // namespace tumble
