#include "tumble/energy/contact.hpp"

#include <cmath>
#include <limits>

namespace tumble {

double log_barrier(double d, const BarrierParameters& p) {
  if (d <= 0.0) return std::numeric_limits<double>::infinity();
  if (d >= p.activation_distance) return 0.0;
  const double s = d - p.activation_distance;
  return -p.stiffness * s * s * std::log(d / p.activation_distance);
}

double log_barrier_derivative(double d, const BarrierParameters& p) {
  if (d >= p.activation_distance) return 0.0;
  if (d <= 0.0) return -std::numeric_limits<double>::infinity();  // as the value: no finite force
  const double s = d - p.activation_distance;
  return -p.stiffness * (2.0 * s * std::log(d / p.activation_distance) + s * s / d);
}

double log_barrier_second_derivative(double d, const BarrierParameters& p) {
  if (d >= p.activation_distance) return 0.0;
  if (d <= 0.0) return std::numeric_limits<double>::infinity();
  const double s = d - p.activation_distance;
  return -p.stiffness * (2.0 * std::log(d / p.activation_distance) + 4.0 * s / d - s * s / (d * d));
}

Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& n) {
  // Start from the world axis least aligned with n, so the basis is well conditioned.
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d t1 = n.cross(Eigen::Vector3d::Unit(axis)).normalized();
  Eigen::Matrix<double, 3, 2> T;
  T.col(0) = t1;
  T.col(1) = n.cross(t1);
  return T;
}

double ContactTerm::gap(const Poses& poses) const {
  return normal.dot(attachment_position(poses, a) - attachment_position(poses, b)) - radius;
}

namespace {

// Tangential slip u of the material contact points during the step.
Eigen::Vector2d slip(const ContactTerm& c, const Poses& poses) {
  const Eigen::Vector3d separation =
      attachment_position(poses, c.friction_a) - attachment_position(poses, c.friction_b);
  return c.tangent.transpose() * (separation - c.start_separation);
}

// f0 of IPC eq. 16, with f0(0) = ε/3 so that f0 is C¹ at y = ε (f0(ε) = ε).
double friction_potential(double y, double eps) {
  if (y >= eps) return y;
  return -y * y * y / (3.0 * eps * eps) + y * y / eps + eps / 3.0;
}

}  // namespace

double ContactTerm::value(const Poses& poses) const {
  double v = log_barrier(gap(poses), barrier);
  if (friction_coefficient > 0.0 && normal_force > 0.0)
    v += friction_coefficient * normal_force *
         friction_potential(slip(*this, poses).norm(), slip_distance);
  return v;
}

TermDerivatives ContactTerm::derivatives(const Poses& poses, HessianKind kind) const {
  // Barrier: a function of d = p_a - p_b through n·d, convex in d (b'' > 0 below d̂).
  const double d = gap(poses);
  TermDerivatives out = point_pair_derivatives(
      poses, a, b, log_barrier_derivative(d, barrier) * normal,
      log_barrier_second_derivative(d, barrier) * normal * normal.transpose(), kind);
  if (friction_coefficient <= 0.0 || normal_force <= 0.0) return out;

  // Friction: D(u) = μλ f0(|u|), u = Tᵀ(s - s_t). For y = |u| < ε, ∇_u D = μλ (f1/y) u with
  // f1/y = 2/ε - y/ε², and ∇²_u D = μλ [(f1/y) I - (y/ε²) û ûᵀ] (eigenvalues 2/ε - 2y/ε² and
  // 2/ε - y/ε², both >= 0); for y >= ε, ∇_u D = μλ û and ∇²_u D = μλ/y (I - û ûᵀ). Convex in u.
  const Eigen::Vector2d u = slip(*this, poses);
  const double y = u.norm();
  const double scale = friction_coefficient * normal_force;
  Eigen::Vector2d g_u;
  Eigen::Matrix2d H_u;
  if (y < slip_distance) {
    const double eps2 = slip_distance * slip_distance;
    const double f1_over_y = 2.0 / slip_distance - y / eps2;
    g_u = scale * f1_over_y * u;
    H_u = scale * f1_over_y * Eigen::Matrix2d::Identity();
    if (y > 0.0) H_u -= scale / (y * eps2) * u * u.transpose();
  } else {
    const Eigen::Vector2d direction = u / y;
    g_u = scale * direction;
    H_u = scale / y * (Eigen::Matrix2d::Identity() - direction * direction.transpose());
  }
  const TermDerivatives friction = point_pair_derivatives(
      poses, friction_a, friction_b, tangent * g_u, tangent * H_u * tangent.transpose(), kind);
  // Both parts act on the same pair of bodies, in the same slots.
  out.gradient += friction.gradient;
  out.hessian += friction.hessian;
  for (int s = 0; s < 2; ++s)
    if (out.bodies[static_cast<size_t>(s)] == kWorld)
      out.bodies[static_cast<size_t>(s)] = friction.bodies[static_cast<size_t>(s)];
  return out;
}

}  // namespace tumble
