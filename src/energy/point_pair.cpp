#include "tumble/energy/point_pair.hpp"

#include "math/psd_projection.hpp"

namespace tumble {

Eigen::Vector3d attachment_position(const Poses& poses, const PointAttachment& attachment) {
  if (attachment.body == kWorld) return attachment.point;
  const BodyPose& pose = poses[static_cast<size_t>(attachment.body)];
  return pose.x + pose.rotation() * attachment.point;
}

TermDerivatives point_pair_derivatives(const Poses& poses, const PointAttachment& a,
                                       const PointAttachment& b, const Eigen::Vector3d& g,
                                       const Eigen::Matrix3d& H, HessianKind kind) {
  const bool project = kind == HessianKind::projected;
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
    // Geometric stiffness of this body's rotation: Σ_i g_i ∂²(±p)_i/∂w². It is stabilising for
    // a point pulled away from its centre of mass and destabilising when pushed towards it.
    Eigen::Matrix3d geometric = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 3; ++i) geometric += sign * g[i] * k.hessian[static_cast<size_t>(i)];
    geometric = 0.5 * (geometric + geometric.transpose());
    out.hessian.block<3, 3>(6 * side + 3, 6 * side + 3) =
        project ? project_psd<3>(geometric) : geometric;
  }
  out.gradient = J.transpose() * g;
  // The two non-convex pieces are projected separately, each as a small 3x3 matrix: the
  // Hessian in d (negative across the axis of a compressed spring) and each body's geometric
  // stiffness. Where both are PSD the projected Hessian is the exact one, so Newton keeps its
  // quadratic convergence; projecting the whole 12x12 block instead slowed Newton to a linear
  // rate on a stretched spring grid.
  const Eigen::Matrix3d Hs = 0.5 * (H + H.transpose());
  const Eigen::Matrix<double, 3, 12> HJ = (project ? project_psd<3>(Hs) : Hs).lazyProduct(J);
  out.hessian += J.transpose().lazyProduct(HJ);  // fixed-size, not Eigen's blocked GEMM
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  return out;
}

TermDerivatives point_pair_gradient(const Poses& poses, const PointAttachment& a,
                                    const PointAttachment& b, const Eigen::Vector3d& g) {
  TermDerivatives out;
  const std::array<const PointAttachment*, 2> sides{&a, &b};
  for (int side = 0; side < 2; ++side) {
    const PointAttachment& attachment = *sides[static_cast<size_t>(side)];
    if (attachment.body == kWorld) continue;
    const double sign = side == 0 ? 1.0 : -1.0;  // d = p_a - p_b
    out.bodies[static_cast<size_t>(side)] = attachment.body;
    out.gradient.segment<6>(6 * side) =
        sign *
        (point_jacobian(poses[static_cast<size_t>(attachment.body)], attachment.point).transpose() *
         g);
  }
  return out;
}

}  // namespace tumble
