// The multipliers' Newton step of the augmented Lagrangian (docs/joints.md, "Multiplier update").
//
// After a Newton solve has converged at x(λ) with constraint residuals c, changing the
// multipliers by Δλ moves the stationary point by Δx = -H⁻¹ Jᵀ Δλ (the gradient gains Jᵀ Δλ),
// so the residuals change by -J H⁻¹ Jᵀ Δλ to first order. The step that zeroes them solves
//   (J H⁻¹ Jᵀ) Δλ = c                                                            (C1)
// with H the Hessian of the step's energy including the penalties (the last matrix the Newton
// solve factorised) and J the constraint Jacobian. The Schur complement J H⁻¹ Jᵀ is symmetric
// positive definite and never formed: conjugate gradients apply it with one solve against the
// CHOLMOD factor per iteration, preconditioned by the penalties k (the classic update Δλ = k c
// is the preconditioner alone, exact only where k dominates the rest of H). Unlike Δλ = k c,
// whose contraction 1/(1 + k s) degrades in every soft constraint-space mode s (a heavy link
// hanging from a light one, a long chain), (C1) is independent of mass ratios and length.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton_system.hpp"

namespace tumble {

// One scalar constraint row: its gradient over the 12 DOFs of two bodies (slots as in
// TermDerivatives), its residual and its penalty stiffness.
struct ConstraintRow {
  std::array<int, 2> bodies{kWorld, kWorld};
  Eigen::Matrix<double, 12, 1> gradient = Eigen::Matrix<double, 12, 1>::Zero();
  double residual = 0.0;
  double stiffness = 0.0;  // k > 0
  double scale = 1.0;  // the residual's unit in the error norm (solver.length_scale for lengths)
};

struct ConstraintSpaceSettings {
  // Conjugate gradients stop when the predicted residual r = c - A Δλ is small enough:
  // max_r |r_r| / scale_r <= max(relative · that of c, absolute). The next round's residual is
  // then about `relative` times this one's (plus the constraints' curvature), so one or two rounds
  // reach the joint tolerance from a warm start. The absolute floor (set it below the joint
  // tolerance) stops the iteration on a residual already at rounding level, where CG would only
  // amplify noise: redundant constraints (a closed planar loop) make J H⁻¹ Jᵀ singular, and a
  // residual outside its range has no solution to converge to.
  double relative = 1e-6;
  double absolute = 1e-12;
  int max_iterations = 200;
};

struct ConstraintSpaceResult {
  bool ok = false;  // false: a non-positive or non-finite curvature (the caller falls back)
  int iterations = 0;
  Eigen::VectorXd step;  // Δλ, one entry per row
};

// Solves (C1) for the rows with the factor held by `solver` (the DOF layout of `system`).
ConstraintSpaceResult solve_constraint_space(const std::vector<ConstraintRow>& rows,
                                             const NewtonSystem& system, CholmodSolver& solver,
                                             const ConstraintSpaceSettings& settings = {});

}  // namespace tumble
