#include "tumble/energy/body_kinematics.hpp"

namespace tumble {

PointKinematics point_kinematics(const BodyPose& pose, const Eigen::Vector3d& r) {
  // The rotated vector is taken about R0 first: R(w) R0 r = rotate(w, R0 r) (Panetta, Sec. 1).
  const Eigen::Vector3d r0 = pose.R0 * r;
  PointKinematics k;
  k.jacobian.leftCols<3>().setIdentity();
  if (pose.at_identity()) {
    k.position = pose.x + r0;
    k.jacobian.rightCols<3>() = so3::rotate_gradient_at_identity(r0);
    k.hessian = so3::rotate_hessian_at_identity(r0);
  } else {
    k.position = pose.x + so3::rotate(pose.omega, r0);
    k.jacobian.rightCols<3>() = so3::rotate_gradient(pose.omega, r0);
    k.hessian = so3::rotate_hessian(pose.omega, r0);
  }
  return k;
}

Matrix36d point_jacobian(const BodyPose& pose, const Eigen::Vector3d& r) {
  const Eigen::Vector3d r0 = pose.R0 * r;
  Matrix36d jacobian;
  jacobian.leftCols<3>().setIdentity();
  jacobian.rightCols<3>() = pose.at_identity() ? so3::rotate_gradient_at_identity(r0)
                                               : so3::rotate_gradient(pose.omega, r0);
  return jacobian;
}

RotationKinematics rotation_kinematics(const BodyPose& pose) {
  RotationKinematics k;
  const bool identity = pose.at_identity();
  const so3::Mat3Array dexp =
      identity ? so3::exp_gradient_at_identity() : so3::exp_gradient(pose.omega);
  const so3::Mat3Grid d2exp =
      identity ? so3::exp_hessian_at_identity() : so3::exp_hessian(pose.omega);
  k.rotation = identity ? pose.R0 : Eigen::Matrix3d(so3::exp(pose.omega) * pose.R0);
  for (int j = 0; j < 3; ++j) {
    k.gradient[j] = dexp[j] * pose.R0;
    for (int l = 0; l < 3; ++l) k.hessian[j][l] = d2exp[j][l] * pose.R0;
  }
  return k;
}

RotationLinearDerivatives rotation_linear_derivatives(const RotationKinematics& kinematics,
                                                      const Eigen::Matrix3d& A) {
  RotationLinearDerivatives d;
  // tr(X A) = Σ_ab X_ab A_ba, i.e. the Frobenius product of X with Aᵀ.
  const Eigen::Matrix3d At = A.transpose();
  for (int j = 0; j < 3; ++j) {
    d.gradient[j] = kinematics.gradient[j].cwiseProduct(At).sum();
    for (int l = 0; l < 3; ++l) d.hessian(j, l) = kinematics.hessian[j][l].cwiseProduct(At).sum();
  }
  return d;
}

}  // namespace tumble
