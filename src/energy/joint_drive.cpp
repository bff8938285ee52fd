// Terms on the joint coordinate (hinge angle or slider displacement): limits, motors, PD drives
// and damping. Each is a function φ(q) of the coordinate, so its derivatives are
//   ∇φ = φ' ∇q,   ∇²φ = φ'' ∇q ∇qᵀ + φ' ∇²q
// with ∇q, ∇²q from JointCoordinate::evaluate.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "math/psd_projection.hpp"
#include "tumble/energy/joint.hpp"

namespace tumble {

namespace {

// The coordinate unwrapped to the turn nearest `reference`.
double unwrap(double angle, double reference) {
  return reference + std::remainder(angle - reference, 2.0 * std::numbers::pi);
}

TermDerivatives coordinate_derivatives(const JointCoordinate& coordinate, const JointScalar& q,
                                       double first, double second, HessianKind kind) {
  TermDerivatives out;
  out.bodies = {coordinate.a.body, coordinate.b.body};
  out.gradient = first * q.gradient;
  // φ'' >= 0 for every term here; φ' ∇²q (the curvature of the coordinate) is indefinite.
  const Matrix12d curvature = first * 0.5 * (q.hessian + q.hessian.transpose());
  out.hessian =
      second * q.gradient * q.gradient.transpose() +
      (kind == HessianKind::projected ? Matrix12d(project_psd<12>(curvature)) : curvature);
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  return out;
}

}  // namespace

double JointCoordinate::value(const Poses& poses, double reference) const {
  const AnchorPose pa = anchor_pose(poses, a);
  const AnchorPose pb = anchor_pose(poses, b);
  if (type == JointType::slider) return (pb.point - pa.point).dot(pa.frame.col(2));
  const Eigen::Vector3d bx = pb.frame.col(0);
  return unwrap(std::atan2(pa.frame.col(1).dot(bx), pa.frame.col(0).dot(bx)), reference);
}

JointScalar JointCoordinate::evaluate(const Poses& poses, double reference) const {
  if (type == JointType::slider)
    return dot(difference(anchor_point(poses, b, 1), anchor_point(poses, a, 0)),
               anchor_axis(poses, a, 0, 2));
  // θ = atan2(s, c), s = A_y·B_x, c = A_x·B_x (J3); with r² = s² + c²:
  //   θ_s = c/r², θ_c = -s/r², θ_ss = -2sc/r⁴ = -θ_cc, θ_sc = (s² - c²)/r⁴.
  const JointVector bx = anchor_axis(poses, b, 1, 0);
  const JointScalar s = dot(anchor_axis(poses, a, 0, 1), bx);
  const JointScalar c = dot(anchor_axis(poses, a, 0, 0), bx);
  const double r2 = s.value * s.value + c.value * c.value;
  const double ts = c.value / r2, tc = -s.value / r2;
  const double tss = -2.0 * s.value * c.value / (r2 * r2);
  const double tsc = (s.value * s.value - c.value * c.value) / (r2 * r2);
  JointScalar out;
  out.value = unwrap(std::atan2(s.value, c.value), reference);
  out.gradient = ts * s.gradient + tc * c.gradient;
  const Matrix12d mixed = s.gradient * c.gradient.transpose();
  out.hessian = ts * s.hessian + tc * c.hessian + tss * (s.gradient * s.gradient.transpose()) -
                tss * (c.gradient * c.gradient.transpose()) + tsc * (mixed + mixed.transpose());
  return out;
}

double JointLimitTerm::error(const Poses& poses) const {
  const double q = coordinate.value(poses, data.reference);
  return std::max({0.0, lower - q, q - upper});
}

void JointLimitTerm::update_multipliers(const Poses& poses) {
  const double q = coordinate.value(poses, data.reference);
  data.lower_multiplier = std::max(0.0, data.lower_multiplier - data.stiffness * (q - lower));
  data.upper_multiplier = std::max(0.0, data.upper_multiplier - data.stiffness * (upper - q));
}

namespace {
// ψ(g) of (J4) and its derivatives in g.
struct InequalityEnergy {
  double value = 0.0, first = 0.0, second = 0.0;
};
InequalityEnergy inequality(double g, double multiplier, double k) {
  const double active = multiplier - k * g;
  if (active <= 0.0) return {-0.5 * multiplier * multiplier / k, 0.0, 0.0};
  return {0.5 * (active * active - multiplier * multiplier) / k, -active, k};
}
}  // namespace

double JointLimitTerm::value(const Poses& poses) const {
  const double q = coordinate.value(poses, data.reference);
  return inequality(q - lower, data.lower_multiplier, data.stiffness).value +
         inequality(upper - q, data.upper_multiplier, data.stiffness).value;
}

TermDerivatives JointLimitTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const JointScalar q = coordinate.evaluate(poses, data.reference);
  const InequalityEnergy low = inequality(q.value - lower, data.lower_multiplier, data.stiffness);
  const InequalityEnergy high = inequality(upper - q.value, data.upper_multiplier, data.stiffness);
  // dg/dq = +1 for the lower limit, -1 for the upper one.
  return coordinate_derivatives(coordinate, q, low.first - high.first, low.second + high.second,
                                kind);
}

namespace {
// f0 of (J5) (IPC eq. 16, with f0(ε) = ε so that f0 is C¹) and f1 = f0', f1'.
struct SlipEnergy {
  double value = 0.0, first = 0.0, second = 0.0;
};
SlipEnergy slip_energy(double y, double eps) {
  const double u = std::abs(y);
  const double sign = y < 0.0 ? -1.0 : 1.0;
  if (u >= eps) return {u, sign, 0.0};
  return {u * u / eps - u * u * u / (3.0 * eps * eps) + eps / 3.0,
          sign * (2.0 * u / eps - u * u / (eps * eps)), 2.0 / eps - 2.0 * u / (eps * eps)};
}
}  // namespace

double JointMotorTerm::value(const Poses& poses) const {
  return effort_bound() *
         slip_energy(target_slip(coordinate.value(poses, data.reference)), data.slip).value;
}

TermDerivatives JointMotorTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const JointScalar q = coordinate.evaluate(poses, data.reference);
  const SlipEnergy f = slip_energy(target_slip(q.value), data.slip);
  const double bound = effort_bound();
  return coordinate_derivatives(coordinate, q, bound * f.first, bound * f.second, kind);
}

double JointSpringTerm::potential(const Poses& poses) const {
  const double e = coordinate.value(poses, data.reference) - target;
  return 0.5 * stiffness * e * e;
}

double JointSpringTerm::value(const Poses& poses) const {
  const double q = coordinate.value(poses, data.reference);
  const double rate = q - data.reference;
  return 0.5 * stiffness * (q - target) * (q - target) +
         0.5 * damping / data.time_step * rate * rate;
}

TermDerivatives JointSpringTerm::derivatives(const Poses& poses, HessianKind kind) const {
  const JointScalar q = coordinate.evaluate(poses, data.reference);
  const double c_over_h = damping / data.time_step;
  return coordinate_derivatives(
      coordinate, q, stiffness * (q.value - target) + c_over_h * (q.value - data.reference),
      stiffness + c_over_h, kind);
}

}  // namespace tumble
