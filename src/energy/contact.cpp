#include "tumble/energy/contact.hpp"

#include <cmath>
#include <limits>

#include "math/psd_projection.hpp"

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

Mollifier edge_mollifier(double x, double threshold) {
  if (x >= threshold) return {};
  const double r = x / threshold;
  return {(2.0 - r) * r, (2.0 - 2.0 * r) / threshold, -2.0 / (threshold * threshold)};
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

namespace {

// c = e_a · e_b of the world edge vectors, with its gradient and Hessian over the rotations of
// both bodies (slots 3-5 and 9-11). |e_a| and |e_b| are fixed, so the mollifier's
// x = |e_a × e_b|² = |e_a|²|e_b|² - c² depends on the configuration through c alone.
struct EdgeCosine {
  double value = 0.0;
  Eigen::Matrix<double, 12, 1> gradient = Eigen::Matrix<double, 12, 1>::Zero();
  Eigen::Matrix<double, 12, 12> hessian = Eigen::Matrix<double, 12, 12>::Zero();
};

EdgeCosine edge_cosine(const Poses& poses, const BarrierTerm& t) {
  struct Side {
    bool moves = false;
    RotationKinematics k;
    Eigen::Vector3d local = Eigen::Vector3d::Zero();
    Eigen::Vector3d world = Eigen::Vector3d::Zero();
  };
  auto side = [&](int body, const Eigen::Vector3d& edge) {
    Side s;
    s.local = edge;
    s.world = edge;
    if (body == kWorld) return s;
    s.moves = true;
    s.k = rotation_kinematics(poses[static_cast<size_t>(body)]);
    s.world = s.k.rotation * edge;
    return s;
  };
  const Side A = side(t.bodies[0], t.edge_a);
  const Side B = side(t.bodies[1], t.edge_b);
  EdgeCosine c;
  c.value = A.world.dot(B.world);
  for (size_t j = 0; j < 3; ++j) {
    const int aj = 3 + static_cast<int>(j);
    const int bj = 9 + static_cast<int>(j);
    if (A.moves) c.gradient[aj] = (A.k.gradient[j] * A.local).dot(B.world);
    if (B.moves) c.gradient[bj] = (B.k.gradient[j] * B.local).dot(A.world);
    for (size_t k = 0; k < 3; ++k) {
      const int ak = 3 + static_cast<int>(k);
      const int bk = 9 + static_cast<int>(k);
      if (A.moves) c.hessian(aj, ak) = (A.k.hessian[j][k] * A.local).dot(B.world);
      if (B.moves) c.hessian(bj, bk) = (B.k.hessian[j][k] * B.local).dot(A.world);
      if (A.moves && B.moves) {
        c.hessian(aj, bk) = (A.k.gradient[j] * A.local).dot(B.k.gradient[k] * B.local);
        c.hessian(bk, aj) = c.hessian(aj, bk);
      }
    }
  }
  return c;
}

double edge_cross_squared(const Poses& poses, const BarrierTerm& t) {
  auto world = [&](int body, const Eigen::Vector3d& edge) {
    return body == kWorld ? edge
                          : Eigen::Vector3d(poses[static_cast<size_t>(body)].rotation() * edge);
  };
  return world(t.bodies[0], t.edge_a).cross(world(t.bodies[1], t.edge_b)).squaredNorm();
}

}  // namespace

double BarrierTerm::value(const Poses& poses) const {
  const double v = multiplicity * log_barrier(gap(poses), barrier);
  if (mollifier_threshold <= 0.0 || v == 0.0) return v;
  return edge_mollifier(edge_cross_squared(poses, *this), mollifier_threshold).value * v;
}

double BarrierTerm::normal_force(const Poses& poses) const {
  const double f = -multiplicity * log_barrier_derivative(gap(poses), barrier);
  if (mollifier_threshold <= 0.0) return f;
  return edge_mollifier(edge_cross_squared(poses, *this), mollifier_threshold).value * f;
}

TermDerivatives BarrierTerm::derivatives(const Poses& poses, HessianKind kind) const {
  // b(d(q)): ∇b = b' ∇d, ∇²b = b'' ∇d ∇dᵀ + b' ∇²d.
  const double d = gap(poses);
  const double b1 = multiplicity * log_barrier_derivative(d, barrier);
  const double b2 = multiplicity * log_barrier_second_derivative(d, barrier);
  TermDerivatives out = distance.derivatives(poses, bodies);
  const Eigen::Matrix<double, 12, 1> gd = out.gradient;
  out.gradient = b1 * gd;
  out.hessian = b2 * gd * gd.transpose() + b1 * out.hessian;
  // Beyond its band the mollifier is 1 with zero derivatives: m b(d) = b(d) there, to the bit
  // (x is measured for edge–edge pairs only; 0 < 0 skips every other pair).
  const double x = mollifier_threshold > 0.0 ? edge_cross_squared(poses, *this) : 0.0;
  if (x < mollifier_threshold) {
    // m(x) b(d): g = m g_b + b m' ∇x,
    // H = m H_b + m' (g_b ∇xᵀ + ∇x g_bᵀ) + b (m'' ∇x ∇xᵀ + m' ∇²x), with x = |e_a|²|e_b|² - c²,
    // ∇x = -2c ∇c and ∇²x = -2 (∇c ∇cᵀ + c ∇²c).
    const EdgeCosine c = edge_cosine(poses, *this);
    const Mollifier m = edge_mollifier(x, mollifier_threshold);
    const double bv = multiplicity * log_barrier(d, barrier);
    const Eigen::Matrix<double, 12, 1> gx = -2.0 * c.value * c.gradient;
    const Eigen::Matrix<double, 12, 12> Hx =
        -2.0 * (c.gradient * c.gradient.transpose() + c.value * c.hessian);
    const Eigen::Matrix<double, 12, 1> gb = out.gradient;
    out.gradient = m.value * gb + bv * m.first * gx;
    out.hessian = m.value * out.hessian + m.first * (gb * gx.transpose() + gx * gb.transpose()) +
                  bv * (m.second * gx * gx.transpose() + m.first * Hx);
  }
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  // b' ∇²d is indefinite wherever the distance is not convex in the DOFs (rotations): the whole
  // 12x12 block is projected.
  if (kind == HessianKind::projected) out.hessian = project_psd<12>(out.hessian);
  return out;  // kWorld slots stay zero: neither the distance nor the mollifier moves them
}

Eigen::Vector2d FrictionTerm::slip(const Poses& poses) const {
  const Eigen::Vector3d separation = attachment_position(poses, a) - attachment_position(poses, b);
  return tangent.transpose() * (separation - start_separation);
}

Eigen::Matrix<double, 2, 12> FrictionTerm::slip_jacobian(const Poses& poses) const {
  Eigen::Matrix<double, 2, 12> J = Eigen::Matrix<double, 2, 12>::Zero();
  const std::array<const PointAttachment*, 2> sides{&a, &b};
  for (int side = 0; side < 2; ++side) {
    const PointAttachment& attachment = *sides[static_cast<size_t>(side)];
    if (attachment.body == kWorld) continue;
    const double sign = side == 0 ? 1.0 : -1.0;  // u grows with p_a - p_b
    J.middleCols<6>(6 * side) =
        sign * tangent.transpose() *
        point_jacobian(poses[static_cast<size_t>(attachment.body)], attachment.point);
  }
  return J;
}

namespace {

// f0 of IPC eq. 16, with f0(0) = ε/3 so that f0 is C¹ at y = ε (f0(ε) = ε).
double friction_potential(double y, double eps) {
  if (y >= eps) return y;
  return -y * y * y / (3.0 * eps * eps) + y * y / eps + eps / 3.0;
}

}  // namespace

double FrictionTerm::value(const Poses& poses) const {
  if (!active()) return 0.0;
  return bound() * friction_potential(slip(poses).norm(), slip_distance);
}

namespace {

// ∇_u D and ∇²_u D of D(u) = μλ f0(|u|) (`scale` = μλ). For y = |u| < ε, ∇_u D = μλ (f1/y) u with
// f1/y = 2/ε - y/ε², and ∇²_u D = μλ [(f1/y) I - (y/ε²) û ûᵀ] (eigenvalues 2/ε - 2y/ε² and
// 2/ε - y/ε², both >= 0); for y >= ε, ∇_u D = μλ û and ∇²_u D = μλ/y (I - û ûᵀ). Convex in u.
Eigen::Vector2d slip_gradient(const Eigen::Vector2d& u, double scale, double eps,
                              Eigen::Matrix2d* hessian) {
  const double y = u.norm();
  if (y < eps) {
    const double eps2 = eps * eps;
    const double f1_over_y = 2.0 / eps - y / eps2;
    if (hessian != nullptr) {
      *hessian = scale * f1_over_y * Eigen::Matrix2d::Identity();
      if (y > 0.0) *hessian -= scale / (y * eps2) * u * u.transpose();
    }
    return scale * f1_over_y * u;
  }
  const Eigen::Vector2d direction = u / y;
  if (hessian != nullptr)
    *hessian = scale / y * (Eigen::Matrix2d::Identity() - direction * direction.transpose());
  return scale * direction;
}

}  // namespace

TermDerivatives FrictionTerm::derivatives(const Poses& poses, HessianKind kind) const {
  if (!active()) return {};
  Eigen::Matrix2d H_u;
  const Eigen::Vector2d g_u = slip_gradient(slip(poses), bound(), slip_distance, &H_u);
  return point_pair_derivatives(poses, a, b, tangent * g_u, tangent * H_u * tangent.transpose(),
                                kind);
}

TermDerivatives FrictionTerm::slip_curvature(const Poses& poses, HessianKind kind) const {
  if (!active()) return {};
  const Eigen::Vector2d g_u = slip_gradient(slip(poses), bound(), slip_distance, nullptr);
  TermDerivatives d =
      point_pair_derivatives(poses, a, b, tangent * g_u, Eigen::Matrix3d::Zero(), kind);
  d.gradient.setZero();
  return d;
}

TermDerivatives FrictionTerm::slip_hessian(const Poses& poses) const {
  if (!active()) return {};
  Eigen::Matrix2d H_u;
  slip_gradient(slip(poses), bound(), slip_distance, &H_u);
  // No force: point_pair_derivatives' second-order kinematics term vanishes, leaving Jᵀ H_u J.
  return point_pair_derivatives(poses, a, b, Eigen::Vector3d::Zero(),
                                tangent * H_u * tangent.transpose(), HessianKind::exact);
}

TermDerivatives FrictionTerm::gradient(const Poses& poses) const {
  if (!active()) return {};
  return point_pair_gradient(poses, a, b, -force(poses));
}

Eigen::Vector3d FrictionTerm::force(const Poses& poses) const {
  if (!active()) return Eigen::Vector3d::Zero();
  return -tangent * slip_gradient(slip(poses), bound(), slip_distance, nullptr);
}

}  // namespace tumble
