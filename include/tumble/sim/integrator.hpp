// The two time integrators as stages around one implicit Euler solve (docs/integrators.md).
//
//   implicit Euler:  S_t ──IE(h)──> S_{t+1}
//   trapezoidal:     S_t ──IE*(h/2)──> S_½ ──IE(h/2)──> S_{t+1}
//
// IE(τ) is the minimised incremental potential of length τ (energy/inertia.hpp) followed by the
// velocity update v = (x - x_s)/τ, ω = log(R R_sᵀ)/τ. IE*(τ) = IE(-τ)⁻¹ is its adjoint: the state
// from which implicit Euler with step -τ arrives at S_t. It is explicit. The composition of a
// consistent method with its adjoint is symmetric, hence of order 2 (Hairer, Lubich, Wanner,
// Geometric Numerical Integration, Sec. II.3); in translation it is exactly the trapezoidal rule
// x_{t+1} = x_t + h (v_t + v_{t+1})/2, v_{t+1} = v_t + h (f_t + f_{t+1})/(2m).
#pragma once

#include <Eigen/Core>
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
  // False when the explicit half step of some body has no exact solution (see (T2)): the step
  // is then reported as not converged.
  bool exact = true;
};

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
