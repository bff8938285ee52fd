#include "tumble/energy/joint.hpp"

#include <algorithm>

#include "math/psd_projection.hpp"

namespace tumble {

namespace {

// The rows/columns of side s in the 12-DOF layout of TermDerivatives.
int offset(int side) {
  return 6 * side;
}

// The world vector R v of a body-attached direction v (or v itself for the world), with its
// derivatives: the point kinematics of v without the translation.
JointVector attached_vector(const Poses& poses, int body, const Eigen::Vector3d& v, int side,
                            bool translates) {
  JointVector out;
  if (body == kWorld) {
    out.value = v;
    return out;
  }
  const BodyPose& pose = poses[static_cast<size_t>(body)];
  const PointKinematics k = point_kinematics(pose, v);
  out.value = translates ? k.position : Eigen::Vector3d(k.position - pose.x);
  out.jacobian.middleCols<6>(offset(side)) = k.jacobian;
  if (!translates) out.jacobian.middleCols<3>(offset(side)).setZero();
  for (int i = 0; i < 3; ++i)
    out.hessian[static_cast<size_t>(i)].block<3, 3>(offset(side) + 3, offset(side) + 3) =
        k.hessian[static_cast<size_t>(i)];
  return out;
}

// Accumulates the energy φ(c) of one residual: gradient φ' ∇c, Hessian φ'' ∇c ∇cᵀ, and the
// second-order part φ' ∇²c kept apart so that it can be projected on its own.
void add_scalar(const JointScalar& c, double first, double second, TermDerivatives& out,
                Matrix12d& curvature) {
  out.gradient += first * c.gradient;
  out.hessian += second * c.gradient * c.gradient.transpose();
  curvature += first * c.hessian;
}

}  // namespace

JointVector anchor_point(const Poses& poses, const JointAnchor& anchor, int side) {
  return attached_vector(poses, anchor.body, anchor.point, side, true);
}

JointVector anchor_axis(const Poses& poses, const JointAnchor& anchor, int side, int column) {
  return attached_vector(poses, anchor.body, anchor.frame.col(column), side, false);
}

JointVector difference(const JointVector& u, const JointVector& v) {
  JointVector out;
  out.value = u.value - v.value;
  out.jacobian = u.jacobian - v.jacobian;
  for (size_t i = 0; i < 3; ++i) out.hessian[i] = u.hessian[i] - v.hessian[i];
  return out;
}

JointScalar dot(const JointVector& u, const JointVector& v) {
  JointScalar out;
  out.value = u.value.dot(v.value);
  out.gradient = u.jacobian.transpose() * v.value + v.jacobian.transpose() * u.value;
  const Matrix12d cross_terms = u.jacobian.transpose() * v.jacobian;
  out.hessian = cross_terms + cross_terms.transpose();
  for (size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    out.hessian += v.value[e] * u.hessian[i] + u.value[e] * v.hessian[i];
  }
  return out;
}

AnchorPose anchor_pose(const Poses& poses, const JointAnchor& anchor) {
  if (anchor.body == kWorld) return {anchor.point, anchor.frame};
  const BodyPose& pose = poses[static_cast<size_t>(anchor.body)];
  const Eigen::Matrix3d R = pose.rotation();
  return {pose.x + R * anchor.point, R * anchor.frame};
}

int JointConstraintTerm::angular_count() const {
  switch (type) {
    case JointType::ball:
      return 0;
    case JointType::hinge:
      return 2;
    case JointType::slider:
    case JointType::fixed:
      return 3;
  }
  return 0;
}

// The angular residuals as (column of A, column of B) pairs: A_i·B_j.
namespace {
struct AxisPair {
  int a;
  int b;
};
constexpr std::array<AxisPair, 2> kHingeAxes{{{2, 0}, {2, 1}}};
constexpr std::array<AxisPair, 3> kWeldAxes{{{1, 2}, {2, 0}, {0, 1}}};
}  // namespace

Eigen::Matrix<double, 6, 1> JointConstraintTerm::residuals(const Poses& poses) const {
  Eigen::Matrix<double, 6, 1> c = Eigen::Matrix<double, 6, 1>::Zero();
  const AnchorPose pa = anchor_pose(poses, a);
  const AnchorPose pb = anchor_pose(poses, b);
  if (type == JointType::slider) {
    const Eigen::Vector3d d = pb.point - pa.point;
    c[0] = d.dot(pa.frame.col(0));
    c[1] = d.dot(pa.frame.col(1));
  } else {
    c.head<3>() = pa.point - pb.point;
  }
  const int first = positional_count();
  if (type == JointType::hinge) {
    for (size_t i = 0; i < kHingeAxes.size(); ++i)
      c[first + static_cast<int>(i)] =
          pa.frame.col(kHingeAxes[i].a).dot(pb.frame.col(kHingeAxes[i].b));
  } else if (type != JointType::ball) {
    for (size_t i = 0; i < kWeldAxes.size(); ++i)
      c[first + static_cast<int>(i)] =
          pa.frame.col(kWeldAxes[i].a).dot(pb.frame.col(kWeldAxes[i].b));
  }
  return c;
}

Eigen::Matrix<double, 6, 12> JointConstraintTerm::jacobian(const Poses& poses) const {
  Eigen::Matrix<double, 6, 12> J = Eigen::Matrix<double, 6, 12>::Zero();
  if (type == JointType::slider) {
    const JointVector d = difference(anchor_point(poses, b, 1), anchor_point(poses, a, 0));
    for (int i = 0; i < 2; ++i) J.row(i) = dot(d, anchor_axis(poses, a, 0, i)).gradient.transpose();
  } else {
    J.topRows<3>() = difference(anchor_point(poses, a, 0), anchor_point(poses, b, 1)).jacobian;
  }
  const int first = positional_count();
  for (int i = 0; i < angular_count(); ++i) {
    const AxisPair pair = type == JointType::hinge ? kHingeAxes[static_cast<size_t>(i)]
                                                   : kWeldAxes[static_cast<size_t>(i)];
    J.row(first + i) = dot(anchor_axis(poses, a, 0, pair.a), anchor_axis(poses, b, 1, pair.b))
                           .gradient.transpose();
  }
  return J;
}

double JointConstraintTerm::error(const Poses& poses, double length_scale) const {
  const Eigen::Matrix<double, 6, 1> c = residuals(poses);
  // A plain loop: GCC 12 sees head(n)/segment(n, m) of a fixed-size 6-vector as out of bounds
  // (-Warray-bounds, a false positive at -O2 -fPIC).
  const int n = positional_count();
  double positional = 0.0, angular = 0.0;
  for (int i = 0; i < count(); ++i) {
    double& part = i < n ? positional : angular;
    part = std::max(part, std::abs(c[i]));
  }
  return std::max(positional / length_scale, angular);
}

void JointConstraintTerm::update_multipliers(const Poses& poses, double fraction) {
  const Eigen::Matrix<double, 6, 1> c = residuals(poses);
  const int n = positional_count();
  for (int i = 0; i < count(); ++i)
    data.multipliers[i] +=
        fraction * (i < n ? data.linear_stiffness : data.angular_stiffness) * c[i];
}

double JointConstraintTerm::value(const Poses& poses) const {
  const Eigen::Matrix<double, 6, 1> c = residuals(poses);
  const int n = positional_count();
  double total = 0.0;
  for (int i = 0; i < count(); ++i) {
    const double k = i < n ? data.linear_stiffness : data.angular_stiffness;
    total += data.multipliers[i] * c[i] + 0.5 * k * c[i] * c[i];
  }
  return total;
}

TermDerivatives JointConstraintTerm::derivatives(const Poses& poses, HessianKind kind) const {
  TermDerivatives out;
  Matrix12d curvature = Matrix12d::Zero();
  if (type == JointType::slider) {
    out.bodies = {a.body, b.body};
    const JointVector d = difference(anchor_point(poses, b, 1), anchor_point(poses, a, 0));
    for (int i = 0; i < 2; ++i) {
      const JointScalar c = dot(d, anchor_axis(poses, a, 0, i));
      add_scalar(c, data.multipliers[i] + data.linear_stiffness * c.value, data.linear_stiffness,
                 out, curvature);
    }
  } else {
    // ½ k |d|² + λ·d in d = p_a - p_b: gradient λ + k d, Hessian k I, through the point-pair
    // chain rule (point_pair.hpp), which also projects the geometric stiffness per body.
    const Eigen::Vector3d d = anchor_pose(poses, a).point - anchor_pose(poses, b).point;
    out = point_pair_derivatives(poses, {a.body, a.point}, {b.body, b.point},
                                 data.multipliers.head<3>() + data.linear_stiffness * d,
                                 data.linear_stiffness * Eigen::Matrix3d::Identity(), kind);
  }
  if (type != JointType::ball) {
    const int first = positional_count();
    const bool hinge = type == JointType::hinge;
    const int n = angular_count();
    for (int i = 0; i < n; ++i) {
      const AxisPair pair =
          hinge ? kHingeAxes[static_cast<size_t>(i)] : kWeldAxes[static_cast<size_t>(i)];
      const JointScalar c = dot(anchor_axis(poses, a, 0, pair.a), anchor_axis(poses, b, 1, pair.b));
      add_scalar(c, data.multipliers[first + i] + data.angular_stiffness * c.value,
                 data.angular_stiffness, out, curvature);
    }
  }
  const Matrix12d symmetric = 0.5 * (curvature + curvature.transpose());
  out.hessian += kind == HessianKind::projected ? Matrix12d(project_psd<12>(symmetric)) : symmetric;
  out.hessian = 0.5 * (out.hessian + out.hessian.transpose());
  return out;
}

}  // namespace tumble
