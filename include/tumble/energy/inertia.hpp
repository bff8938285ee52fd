// The inertial part of the implicit-Euler incremental potential for one body:
//   E = m/(2h²) |x - x̃|² + 1/(2h²) tr((R - Q̃) J (R - Q̃)ᵀ)
// with x̃ = x_t + h v_t, Q̃ = R_t + h [ω_t]x R_t and J = ∫ρ X Xᵀ dV (shape frame). Since
// tr(R J Rᵀ) = tr J for a rotation, the rotational part equals -tr(R J Q̃ᵀ)/h² + const, a term
// linear in R (see rotation_linear_derivatives). The full square is used for the value: it is
// non-negative and loses fewer digits in the line search.
//
// Its minimiser without potentials is the free motion of implicit Euler: Ṙ = (R - R_t)/h makes
// the kinetic energy ½ tr(Ṙ J Ṙᵀ), and the discrete Euler-Lagrange equation of
// E + V is the backward-Euler step (docs/integrators.md).
#pragma once

#include <Eigen/Core>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

struct InertiaTerm {
  int body = 0;
  double mass = 0.0;
  Eigen::Matrix3d second_moment = Eigen::Matrix3d::Zero();           // J, shape frame
  Eigen::Vector3d predicted_position = Eigen::Vector3d::Zero();      // x̃
  Eigen::Matrix3d predicted_rotation = Eigen::Matrix3d::Identity();  // Q̃
  double time_step = 0.0;

  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
};

}  // namespace tumble
