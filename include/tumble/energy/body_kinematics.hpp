// Body kinematics shared by every energy term: the pose of a body as a function of its six
// degrees of freedom q = (δx, w), and the first and second derivatives of
//   - a body-attached point   p(q) = x + δx + exp(w) R0 r                 (point terms)
//   - the rotation matrix     R(w) = exp(w) R0                             (rotation terms)
//
// Re-centred Newton (the default) evaluates every derivative at w = 0, where Panetta's Sec. 4
// identity forms apply: dp/dw = -[R0 r]x, d²p/dw² = rotate_hessian_at_identity(R0 r),
// dR/dw_j = [e_j]x R0. The fixed-reference parametrization (Sec. 1 alternative) keeps R0 for the
// whole step and needs the general Sec. 2 and Sec. 5 formulas at w != 0. Evaluating the identity
// forms only when w is exactly zero is exact: they are the general formulas at w = 0.
#pragma once

#include <Eigen/Core>
#include <array>

#include "tumble/so3.hpp"

namespace tumble {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix36d = Eigen::Matrix<double, 3, 6>;

// The configuration of one body during a step: centre of mass x, reference rotation R0, and the
// rotation vector w in the tangent space at R0.
struct BodyPose {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();

  bool at_identity() const { return omega.isZero(0.0); }
  Eigen::Matrix3d rotation() const {
    return at_identity() ? R0 : Eigen::Matrix3d(so3::exp(omega) * R0);
  }
};

// p(q) for a point r (shape frame, relative to the centre of mass) and its derivatives.
struct PointKinematics {
  Eigen::Vector3d position;
  Matrix36d jacobian;                      // dp/dq = [I | d(R r)/dw]
  std::array<Eigen::Matrix3d, 3> hessian;  // [a](j, k) = d²p_a / dw_j dw_k; zero in δx
};

PointKinematics point_kinematics(const BodyPose& pose, const Eigen::Vector3d& r);
// Its Jacobian alone, dp/dq = [I | d(R r)/dw] (no second derivatives computed).
Matrix36d point_jacobian(const BodyPose& pose, const Eigen::Vector3d& r);

// R(w) = exp(w) R0 and its derivatives in w.
struct RotationKinematics {
  Eigen::Matrix3d rotation;
  std::array<Eigen::Matrix3d, 3> gradient;                // [j] = dR/dw_j
  std::array<std::array<Eigen::Matrix3d, 3>, 3> hessian;  // [j][k] = d²R/dw_j dw_k
};

RotationKinematics rotation_kinematics(const BodyPose& pose);

// A term linear in the rotation, V(w) = tr(R(w) A): the rotational inertia of the incremental
// potential (A = -J Q̃ᵀ/h²) and a constant torque (A = ½ R_tᵀ [τ]x) both have this form.
// Returns the gradient and Hessian in w.
struct RotationLinearDerivatives {
  Eigen::Vector3d gradient;
  Eigen::Matrix3d hessian;
};
RotationLinearDerivatives rotation_linear_derivatives(const RotationKinematics& kinematics,
                                                      const Eigen::Matrix3d& A);

}  // namespace tumble
