// Terms that act on the separation d = p_a - p_b of two body-attached points (springs now;
// joints and contacts later). The term supplies f(d) through its gradient g = df/dd and Hessian
// H = d²f/dd²; the chain rule through the body-point kinematics gives the derivatives over the
// bodies' DOFs:
//   ∇_q f  = Jᵀ g,                      J = [J_a, -J_b]
//   ∇²_q f = Jᵀ H J + Σ_a g_a (∂²p_a,a/∂w_a² - ∂²p_b,a/∂w_b²)   (second-order kinematics)
// With HessianKind::projected, H and each body's second-order (geometric stiffness) block are
// projected to PSD separately, which keeps the result PSD and exact wherever both are already PSD.
#pragma once

#include <Eigen/Core>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

// A point attached to a body (point in the shape frame, relative to the centre of mass) or, with
// body == kWorld, a fixed point in world coordinates.
struct PointAttachment {
  int body = kWorld;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  bool operator==(const PointAttachment&) const = default;
};

Eigen::Vector3d attachment_position(const Poses& poses, const PointAttachment& attachment);

TermDerivatives point_pair_derivatives(const Poses& poses, const PointAttachment& a,
                                       const PointAttachment& b, const Eigen::Vector3d& g,
                                       const Eigen::Matrix3d& H, HessianKind kind);
// The gradient of point_pair_derivatives alone (its Hessian left zero): Jᵀ g.
TermDerivatives point_pair_gradient(const Poses& poses, const PointAttachment& a,
                                    const PointAttachment& b, const Eigen::Vector3d& g);

}  // namespace tumble
