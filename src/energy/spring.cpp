#include "tumble/energy/spring.hpp"

namespace tumble {

namespace {
// Below this length (relative to the rest length, or absolute for L = 0) the axis n = d/l is
// numerically undefined; the terms that need it are dropped there.
constexpr double kDegenerateLength = 1e-12;
}  // namespace

double SpringTerm::length(const Poses& poses) const {
  return (attachment_position(poses, a) - attachment_position(poses, b)).norm();
}

double SpringTerm::potential(const Poses& poses) const {
  const double stretch = length(poses) - rest_length;
  return 0.5 * stiffness * stretch * stretch;
}

double SpringTerm::value(const Poses& poses) const {
  const double l = length(poses);
  const double rate = l - data.start_length;
  const double damping_part =
      l > kDegenerateLength ? 0.5 * damping / data.time_step * rate * rate : 0.0;
  return 0.5 * stiffness * (l - rest_length) * (l - rest_length) + damping_part;
}

TermDerivatives SpringTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const Eigen::Vector3d d = attachment_position(poses, a) - attachment_position(poses, b);
  const double l = d.norm();
  Eigen::Vector3d g;
  Eigen::Matrix3d H;
  if (l <= kDegenerateLength * std::max(1.0, rest_length)) {
    // ½ k (l - L)² near l = 0: for L = 0 it is ½ k |d|²; for L > 0 the point l = 0 is a cusp
    // where no direction is preferred, so the isotropic ½ k |d|² curvature is used.
    g = stiffness * d;
    H = stiffness * Eigen::Matrix3d::Identity();
  } else {
    const Eigen::Vector3d n = d / l;
    // df/dl and d²f/dl² of f(l) = ½ k (l - L)² + c/(2h) (l - l_t)²
    const double c_over_h = damping / data.time_step;
    const double df = stiffness * (l - rest_length) + c_over_h * (l - data.start_length);
    const double d2f = stiffness + c_over_h;
    g = df * n;
    // d²f/dd² = f'' n nᵀ + f'/l (I - n nᵀ); the second part is negative for a compressed spring.
    H = d2f * n * n.transpose() + df / l * (Eigen::Matrix3d::Identity() - n * n.transpose());
  }
  return point_pair_derivatives(poses, a, b, g, H, kind);
}

}  // namespace tumble
