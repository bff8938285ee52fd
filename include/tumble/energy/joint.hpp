// Joints between two bodies (or a body and the world), enforced inside the Newton solve of the
// step by augmented-Lagrangian penalty terms (docs/joints.md).
//
// Each side carries an anchor frame: a point and an orthonormal frame F (columns x, y, z; z is
// the hinge or slider axis), in the body's shape frame relative to the centre of mass, or in
// world coordinates for kWorld. In the world the frames are A = R_a F_a and B = R_b F_b and the
// anchor points p_a, p_b. The joint types and their constraint residuals c(q):
//   ball    p_a - p_b                                   (3, m)
//   hinge   p_a - p_b, A_z·B_x, A_z·B_y                 (3 m + 2: the axes stay parallel)
//   slider  (p_b - p_a)·A_x, (p_b - p_a)·A_y, A_y·B_z, A_z·B_x, A_x·B_y
//                                                       (2 m + 3: no relative rotation)
//   fixed   p_a - p_b, A_y·B_z, A_z·B_x, A_x·B_y         (3 m + 3)
// The angular residuals are sines of the small misalignment angles, so |c| is an angle to first
// order. Every residual is a difference of body points or a dot product of two body-attached
// vectors: its derivatives come from the point kinematics (dp/dw = -[R0 r]x, d²p/dw² =
// rotate_hessian_at_identity at w = 0) through the product rule, eq. (J2) below.
//
// Augmented Lagrangian (Nocedal & Wright, Numerical Optimization, eq. 17.36): the term adds
//   E_c = Σ_i λ_i c_i + ½ k_i c_i²                                              (J1)
// to the incremental potential, and after each Newton solve λ_i <- λ_i + k_i c_i (17.39). The
// stationarity condition of E + E_c is the one of the constrained step with multiplier
// λ + k c, so as the update converges c -> 0 exactly while k stays moderate (k ≈ κ m/h²).
#pragma once

#include <Eigen/Core>
#include <array>

#include "tumble/energy/point_pair.hpp"

namespace tumble {

using Vector12d = Eigen::Matrix<double, 12, 1>;
using Matrix12d = Eigen::Matrix<double, 12, 12>;

enum class JointType { ball, hinge, slider, fixed };

struct JointAnchor {
  int body = kWorld;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();      // shape frame from the com, or world
  Eigen::Matrix3d frame = Eigen::Matrix3d::Identity();  // columns x, y, z; z = joint axis
  bool operator==(const JointAnchor&) const = default;
};

// A scalar function of the two bodies' DOFs (slot 0 = side a, slot 1 = side b) with its gradient
// and Hessian over the 12 DOFs (δx_a, w_a, δx_b, w_b).
struct JointScalar {
  double value = 0.0;
  Vector12d gradient = Vector12d::Zero();
  Matrix12d hessian = Matrix12d::Zero();
};

// A world vector attached to one side: an anchor point p = x + R r or a frame axis R F e_j, with
// its Jacobian (3 x 12) and the Hessian of each component (12 x 12).
struct JointVector {
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 12> jacobian = Eigen::Matrix<double, 3, 12>::Zero();
  std::array<Matrix12d, 3> hessian{Matrix12d::Zero(), Matrix12d::Zero(), Matrix12d::Zero()};
};

JointVector anchor_point(const Poses& poses, const JointAnchor& anchor, int side);
JointVector anchor_axis(const Poses& poses, const JointAnchor& anchor, int side, int column);
JointVector difference(const JointVector& u, const JointVector& v);  // u - v
// f = u·v:  ∇f = J_uᵀ v + J_vᵀ u,  ∇²f = J_uᵀ J_v + J_vᵀ J_u + Σ_i (v_i ∇²u_i + u_i ∇²v_i)   (J2)
JointScalar dot(const JointVector& u, const JointVector& v);

// World position and frame of an anchor (no derivatives: energy values and residuals).
struct AnchorPose {
  Eigen::Vector3d point;
  Eigen::Matrix3d frame;
};
AnchorPose anchor_pose(const Poses& poses, const JointAnchor& anchor);

// The constraint part of a joint: the residuals above with the energy (J1).
struct JointConstraintTerm {
  JointType type = JointType::ball;
  JointAnchor a;
  JointAnchor b;
  // What the steps write (Simulation; the model fields above are never written by a step).
  struct Data {
    double linear_stiffness = 0.0;   // k of the positional residuals, N/m (from the stage step)
    double angular_stiffness = 0.0;  // k of the angular residuals, N m
    // λ, positional residuals first (see positional_count / angular_count); carried across steps.
    Eigen::Matrix<double, 6, 1> multipliers = Eigen::Matrix<double, 6, 1>::Zero();
    bool operator==(const Data&) const = default;
  } data;

  int positional_count() const { return type == JointType::slider ? 2 : 3; }
  int angular_count() const;
  int count() const { return positional_count() + angular_count(); }
  // c(q) in slots [0, count()); the rest are zero.
  Eigen::Matrix<double, 6, 1> residuals(const Poses& poses) const;
  // ∇c_i over the 12 DOFs (slots as in TermDerivatives) in rows [0, count()); the rest are zero.
  Eigen::Matrix<double, 6, 12> jacobian(const Poses& poses) const;
  // max(|positional|/length_scale, |angular|): the joint error reported in energy.csv.
  double error(const Poses& poses, double length_scale) const;
  // λ <- λ + β k c, the classic update (the step's fallback; Simulation takes the Newton step of
  // solver/constraint_space.hpp); β = 1 for implicit Euler, ½ for the trapezoidal rule, where λ
  // also acts in the explicit half step (sim/integrator.hpp).
  void update_multipliers(const Poses& poses, double fraction = 1.0);

  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const JointConstraintTerm&) const = default;
};

// The joint coordinate that limits, motors and drives act on: the hinge angle of B about A_z,
//   θ = atan2(A_y·B_x, A_x·B_x)       (unwrapped about `reference`)                     (J3)
// or the slider displacement t = (p_b - p_a)·A_z. `reference` is the coordinate at the start of
// the step (each term's Data): θ is continued from it by the nearest 2π turn, so a motor can
// spin the hinge through any number of turns. A slider ignores it.
struct JointCoordinate {
  JointType type = JointType::hinge;  // hinge or slider
  JointAnchor a;
  JointAnchor b;
  // The joint (index into EnergyTerms::joints) whose constraint force a limit on this coordinate
  // adds to in the force output (Simulation::joint_forces); -1: none.
  int joint = -1;

  double value(const Poses& poses, double reference) const;
  JointScalar evaluate(const Poses& poses, double reference) const;
  bool operator==(const JointCoordinate&) const = default;
};

// A hinge-angle or slider-distance limit lower <= q <= upper as two inequality constraints
// g >= 0 (g = q - lower, upper - q), each with the augmented-Lagrangian energy
//   ψ(g) = (max(0, μ - k g)² - μ²) / (2k),   μ <- max(0, μ - k g)                     (J4)
// (Nocedal & Wright, eq. 17.65): zero force while g > μ/k, a penalty spring that the multiplier
// update drives to g = 0 when the limit is hit.
struct JointLimitTerm {
  JointCoordinate coordinate;
  double lower = 0.0;  // rad or m
  double upper = 0.0;
  struct Data {
    double reference = 0.0;         // q_t, rad or m
    double stiffness = 0.0;         // k, N m/rad² or N/m (from the stage step)
    double lower_multiplier = 0.0;  // μ of each side, carried across steps
    double upper_multiplier = 0.0;
    bool operator==(const Data&) const = default;
  } data;

  double error(const Poses& poses) const;  // max(0, lower - q, q - upper)
  void update_multipliers(const Poses& poses);

  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const JointLimitTerm&) const = default;
};

// A velocity motor: drives the joint rate towards `speed` with an effort bounded by
// `max_effort`, as the IPC friction potential bounds the friction force (contact.hpp). With
// y = q - q_t - h v* the slip of the joint against the target motion during the step,
//   D = F f0(|y|),  f0' = f1,  f1(y) = 2y/ε - y²/ε² (y < ε), 1 (y >= ε),  ε = ε_v h      (J5)
// so the motor effort -F f1(|y|) sign(y) reaches F once the rate misses the target by ε_v and is
// a stiff spring (2F/ε) below it.
struct JointMotorTerm {
  JointCoordinate coordinate;
  double speed = 0.0;       // v*, rad/s or m/s
  double max_effort = 0.0;  // F, N m or N
  struct Data {
    double reference = 0.0;  // q_t, rad or m
    double slip = 1e-5;      // ε, rad or m
    double time_step = 0.0;  // the stage step, s
    // The effort bound acts with F times this: the whole step's bounded impulse h F is delivered
    // in the stage, h/τ = 2 for the trapezoidal rule, whose motors act in its implicit half only.
    double effort_scale = 1.0;
    bool operator==(const Data&) const = default;
  } data;

  // y of (J5) at the coordinate value q, and the stage's effort bound F × effort_scale.
  double target_slip(double q) const { return q - data.reference - data.time_step * speed; }
  double effort_bound() const { return data.effort_scale * max_effort; }

  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const JointMotorTerm&) const = default;
};

// A PD drive and joint damping on the coordinate:
//   E = ½ k_p (q - q*)² + c/(2h) (q - q_t)²                                             (J6)
// the second part being the implicit-Euler dissipation potential of the damping effort -c q̇.
struct JointSpringTerm {
  JointCoordinate coordinate;
  double stiffness = 0.0;  // k_p, N m/rad or N/m
  double target = 0.0;     // q*, rad or m
  double damping = 0.0;    // c, N m s/rad or N s/m
  struct Data {
    double reference = 0.0;  // q_t, rad or m
    double time_step = 0.0;  // the stage step, s
    bool operator==(const Data&) const = default;
  } data;

  double potential(const Poses& poses) const;  // ½ k_p (q - q*)², stored energy
  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const JointSpringTerm&) const = default;
};

}  // namespace tumble
