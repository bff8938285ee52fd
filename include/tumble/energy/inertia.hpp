// The inertial part of the implicit-Euler incremental potential for one body:
//   E = m/(2h²) |x - x̃|² + 1/(2h²) tr((R - Q̃) J (R - Q̃)ᵀ)
// with J = ∫ρ X Xᵀ dV (shape frame), x̃ = x_t + h v_t and Q̃ = R_t + (I - exp(-h ω_t)) R_t. With
// the velocity update ω_t = log(R_t R_{t-1}ᵀ)/h, Q̃ = 2 R_t - R_{t-1}: implicit Euler for the
// rotation matrix as a point of R⁹ with the constant mass matrix J, constrained to SO(3)
// (docs/integrators.md). Since tr(R J Rᵀ) = tr J for a rotation, the rotational part equals
// -tr(R J Q̃ᵀ)/h² + const, a term linear in R (see rotation_linear_derivatives). The full square
// is used for the value: it is non-negative and loses fewer digits in the line search.
#pragma once

#include <Eigen/Core>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

// Q̃ = R + (I - exp(-h ω)) R: the rotation one step back along ω, reflected through R. The
// tangent prediction R + h [ω]x R would differ by h² [ω]x² R / 2, a symmetric part that the
// stationarity of an anisotropic J does not ignore: it halves the gyroscopic term of Euler's
// equations (body-frame precession at half its rate; docs/integrators.md, "Change from the
// first formulation").
Eigen::Matrix3d predicted_rotation(const Eigen::Matrix3d& rotation,
                                   const Eigen::Vector3d& angular_velocity, double time_step);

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
