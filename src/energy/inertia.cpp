#include "tumble/energy/inertia.hpp"

#include "math/psd_projection.hpp"
#include "tumble/so3.hpp"

namespace tumble {

Eigen::Matrix3d predicted_rotation(const Eigen::Matrix3d& rotation,
                                   const Eigen::Vector3d& angular_velocity, double time_step) {
  return 2.0 * rotation - so3::exp(-time_step * angular_velocity) * rotation;
}

double InertiaTerm::value(const Poses& poses) const {
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  const double inv_h2 = 1.0 / (time_step * time_step);
  const Eigen::Matrix3d dR = pose.rotation() - predicted_rotation;
  return 0.5 * inv_h2 *
         (mass * (pose.x - predicted_position).squaredNorm() +
          (dR * second_moment * dR.transpose()).trace());
}

TermDerivatives InertiaTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  const double inv_h2 = 1.0 / (time_step * time_step);
  TermDerivatives out;
  out.bodies[0] = body;
  out.gradient.head<3>() = mass * inv_h2 * (pose.x - predicted_position);
  out.hessian.topLeftCorner<3, 3>() = mass * inv_h2 * Eigen::Matrix3d::Identity();

  // -tr(R J Q̃ᵀ)/h² = tr(R A) with A = -J Q̃ᵀ/h².
  const Eigen::Matrix3d A = -inv_h2 * second_moment * predicted_rotation.transpose();
  const RotationLinearDerivatives d = rotation_linear_derivatives(rotation_kinematics(pose), A);
  out.gradient.segment<3>(3) = d.gradient;
  // At w = 0 the Hessian is (tr(M) I - sym M)/h² with M = R0 J Q̃ᵀ: the world inertia over h² when
  // R0 = Q̃, but indefinite far from it (Q̃ is not a rotation, R0 may be far from Q̃).
  const Eigen::Matrix3d H = 0.5 * (d.hessian + d.hessian.transpose());
  out.hessian.block<3, 3>(3, 3) = kind == HessianKind::projected ? project_psd<3>(H) : H;
  return out;
}

}  // namespace tumble
