#include "tumble/energy/point_pair.hpp"

#include "tumble/math/psd_projection.hpp"

namespace tumble {

Eigen::Vector3d attachment_position(const Poses& poses, const PointAttachment& attachment) {
  if (attachment.body == kWorld) return attachment.point;
  const BodyPose& pose = poses[static_cast<size_t>(attachment.body)];
  return pose.x + pose.rotation() * attachment.point;
}

TermDerivatives point_pair_derivatives(const Poses& poses, const PointAttachment& a,
                                       const PointAttachment& b, const Eigen::Vector3d& g,
                                       const Eigen::Matrix3d& H, HessianKind kind) {
  TermDerivatives out;
  Eigen::Matrix<double, 3, 12> J = Eigen::Matrix<double, 3, 12>::Zero();
  const std::array<const PointAttachment*, 2> sides{&a, &b};
  for (int side = 0; side < 2; ++side) {
    const PointAttachment& attachment = *sides[static_cast<size_t>(side)];
    if (attachment.body == kWorld) continue;
    const double sign = side == 0 ? 1.0 : -1.0;  // d = p_a - p_b
    const PointKinematics k =
        point_kinematics(poses[static_cast<size_t>(attachment.body)], attachment.point);
    out.bodies[static_cast<size_t>(side)] = attachment.body;
    J.middleCols<6>(6 * side) = sign * k.jacobian;
    for (int i = 0; i < 3; ++i)
      out.hessian.block<3, 3>(6 * side + 3, 6 * side + 3) += sign * g[i] * k.hessian[static_cast<size_t>(i)];
  }
  out.gradient = J.transpose() * g;
  out.hessian += J.transpose() * H * J;
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  if (kind == HessianKind::projected) out.hessian = project_psd<12>(out.hessian);
  return out;
}

}  // namespace tumble
