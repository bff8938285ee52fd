// The proximal Newton step for joint motors outside their smooth zone.
//
// Why. A motor's energy D = F f0(|y|) (energy/joint.hpp, J5; y the slip of the joint coordinate
// against the target motion during the step) is smooth only within ε = ε_v h of y = 0. Outside,
// its Hessian has no curvature along y, so where the solution has the motor at its target speed
// the Newton model sees only the inertia about the joint, overshoots y = 0 by about F τ²/I and
// crosses back: measured on two free boxes joined by a hinge motor (the trapezoidal case of
// tests/sim/test_joints.cpp, seed 22, h = 0.01, 200 steps), median Newton iterations per step 21
// under implicit Euler and BDF2 and 27 under the trapezoidal rule, up to 187, and one trapezoidal
// solve at the iteration cap.
//
// What. The step for the motors outside their zone is the proximal Newton step, as for friction
// contacts at their kink (solver/friction_kinks.hpp, Lee, Sun & Saunders 2014): the quadratic
// model of the other terms plus the exact F_i |y_i + a_iᵀ d| of each such motor (a_i = ∇y_i),
// minimised exactly. With d0 = -H⁻¹ g the Newton step and s_i = sign(y_i), the efforts f solve
//     min_f ½ fᵀ W f - fᵀ b  subject to |f_i| <= F_i,   W = Aᵀ H⁻¹ A,  b = y + Aᵀ d0 + W (F s)
// (one-dimensional boxes: exact coordinate descent), and d = d0 + H⁻¹ A (F s - f). A motor whose
// effort saturates keeps f_i = F_i s_i (the Newton step); one that would cross its target lands
// on it up to the linearisation error of y, enters its zone, and the exact Hessian takes over.
// Outside the zone the exact term has D's value and gradient, so the fixed points are those of
// the energy, and d is a descent direction of it (Lee et al., Prop. 2.4).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "tumble/energy/joint.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

// Replaces the Newton step d (= -H⁻¹ g of the system factorised in `solver`) by the prox step of
// the motors outside their smooth zone at `poses`; false (d unchanged) when there are none.
bool motor_prox_step(const std::vector<JointMotorTerm>& motors, const Poses& poses,
                     const NewtonSystem& system, CholmodSolver& solver, Eigen::VectorXd& d);

}  // namespace tumble
