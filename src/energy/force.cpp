#include "tumble/energy/force.hpp"

#include "math/psd_projection.hpp"

namespace tumble {

double ForceTerm::force_potential(const Poses& poses) const {
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  return -force.dot(pose.x + pose.rotation() * point);
}

namespace {
double torque_work_between(const Eigen::Vector3d& torque, const Eigen::Matrix3d& from,
                           const Eigen::Matrix3d& to) {
  return 0.5 * (to * from.transpose() * so3::cross(torque)).trace();
}
}  // namespace

double ForceTerm::torque_work_potential(const Poses& poses) const {
  return torque_work_between(torque, data.start_rotation,
                             poses[static_cast<size_t>(body)].rotation());
}

double ForceTerm::torque_work(const Poses& from, const Poses& to) const {
  const size_t i = static_cast<size_t>(body);
  return torque_work_between(torque, from[i].rotation(), to[i].rotation());
}

TermDerivatives ForceTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  TermDerivatives out;
  out.bodies[0] = body;

  const PointKinematics k = point_kinematics(pose, point);
  out.gradient.head<6>() = -k.jacobian.transpose() * force;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 3; ++a) H -= force[a] * k.hessian[static_cast<size_t>(a)];

  // ½ tr(R R_tᵀ [τ]x) = tr(R A) with A = ½ R_tᵀ [τ]x.
  const Eigen::Matrix3d A = 0.5 * data.start_rotation.transpose() * so3::cross(torque);
  const RotationLinearDerivatives d = rotation_linear_derivatives(rotation_kinematics(pose), A);
  out.gradient.segment<3>(3) += d.gradient;
  H += d.hessian;

  H = 0.5 * (H + H.transpose());
  out.hessian.block<3, 3>(3, 3) = kind == HessianKind::projected ? project_psd<3>(H) : H;
  return out;
}

}  // namespace tumble
