#include "tumble/sim/integrator.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <array>

#include "tumble/sim/world.hpp"
#include "tumble/so3.hpp"

namespace tumble {

StageState current_state(const World& world) {
  StageState state{current_poses(world), {}, {}};
  for (const RigidBody& body : world.bodies) {
    state.velocity.push_back(body.fixed ? Eigen::Vector3d::Zero() : body.velocity);
    state.angular_velocity.push_back(body.fixed ? Eigen::Vector3d::Zero() : body.angular_velocity);
  }
  return state;
}

StageState state_one_stage_back(const World& world, double tau) {
  StageState back = current_state(world);
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    if (body.fixed) continue;
    back.poses[i] = {body.position - tau * body.velocity,
                     so3::exp(-tau * body.angular_velocity) * back.poses[i].rotation(),
                     Eigen::Vector3d::Zero()};
  }
  return back;
}

StageState explicit_half_step(const World& world, const std::vector<Vector6d>& forces, double tau) {
  StageState half = current_state(world);
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d R = half.poses[i].rotation();
    const Eigen::Matrix3d R_half = so3::exp(tau * body.angular_velocity) * R;
    half.poses[i] = {body.position + tau * body.velocity, R_half, Eigen::Vector3d::Zero()};
    half.velocity[i] = body.velocity + tau / body.mass * forces[i].head<3>();
    const HalfStepVelocity spin = explicit_half_step_angular_velocity(R, R_half, body.second_moment,
                                                                      forces[i].tail<3>(), tau);
    half.angular_velocity[i] = spin.angular_velocity;
    half.exact = half.exact && spin.exact;
  }
  return half;
}

HalfStepVelocity explicit_half_step_angular_velocity(const Eigen::Matrix3d& rotation,
                                                     const Eigen::Matrix3d& half_rotation,
                                                     const Eigen::Matrix3d& second_moment,
                                                     const Eigen::Vector3d& torque, double tau) {
  // (T2) in ψ = -τ ω_½:  tr([e_j]x M exp(ψ)) = 2 tr([e_j]x M) + τ² T_j, solved by Newton's method
  // on the three components of ψ (Sec. 5 derivatives of exp), from the guess ψ = -τ ω, which the
  // linearisation of (T2) gives up to O(τ²). The left side is bounded by the size of M, so for a
  // torque impulse τ² |T| beyond about tr J there is no root: the steps then backtrack on |r|
  // and end at the least-squares point, reported as not converged.
  const Eigen::Matrix3d M = rotation * second_moment * half_rotation.transpose();
  std::array<Eigen::Matrix3d, 3> ej_M;
  Eigen::Vector3d rhs;
  for (int j = 0; j < 3; ++j) {
    ej_M[static_cast<size_t>(j)] = so3::cross(Eigen::Vector3d::Unit(j)) * M;
    rhs[j] = 2.0 * ej_M[static_cast<size_t>(j)].trace() + tau * tau * torque[j];
  }
  auto residual_at = [&](const Eigen::Vector3d& psi) {
    const Eigen::Matrix3d E = so3::exp(psi);
    Eigen::Vector3d r;
    for (int j = 0; j < 3; ++j) r[j] = (ej_M[static_cast<size_t>(j)] * E).trace() - rhs[j];
    return r;
  };
  const double scale = std::max(M.norm(), tau * tau * torque.norm());
  Eigen::Vector3d psi = -so3::log(half_rotation * rotation.transpose());
  Eigen::Vector3d residual = residual_at(psi);
  constexpr int kMaxIterations = 50;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    if (residual.norm() <= 1e-14 * scale) return {-psi / tau, true};
    const so3::Mat3Array dE = so3::exp_gradient(psi);
    Eigen::Matrix3d jacobian;
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        jacobian(j, k) = (ej_M[static_cast<size_t>(j)] * dE[static_cast<size_t>(k)]).trace();
    const Eigen::Vector3d step = jacobian.completeOrthogonalDecomposition().solve(-residual);
    double length = 1.0;
    Eigen::Vector3d next = psi + step, next_residual = residual_at(next);
    for (int halvings = 0; next_residual.norm() >= residual.norm() && halvings < 30; ++halvings) {
      length *= 0.5;
      next = psi + length * step;
      next_residual = residual_at(next);
    }
    if (next_residual.norm() >= residual.norm()) break;  // no descent: a least-squares point
    psi = next;
    residual = next_residual;
  }
  return {-psi / tau, residual.norm() <= 1e-12 * scale};
}

std::vector<Vector6d> smooth_forces(const EnergyTerms& terms, const Poses& poses) {
  std::vector<Vector6d> forces(poses.size(), Vector6d::Zero());
  auto add_negative_gradient = [&](const TermDerivatives& d) {
    for (int side = 0; side < 2; ++side) {
      const int body = d.bodies[static_cast<size_t>(side)];
      if (body != kWorld) forces[static_cast<size_t>(body)] -= d.gradient.segment<6>(6 * side);
    }
  };
  for (const GravityTerm& term : terms.gravity)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact));
  for (const SpringTerm& term : terms.springs)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact));
  for (const JointSpringTerm& term : terms.joint_springs)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact));
  // A constant torque has no potential; its per-step work potential's gradient is the torque
  // only at the stage start, so the force is taken directly: F at p = x + R r, and T.
  for (const ForceTerm& term : terms.forces) {
    const BodyPose& pose = poses[static_cast<size_t>(term.body)];
    Vector6d& force = forces[static_cast<size_t>(term.body)];
    force.head<3>() += term.force;
    force.tail<3>() += (pose.rotation() * term.point).cross(term.force) + term.torque;
  }
  return forces;
}

std::vector<Vector6d> joint_constraint_forces(const EnergyTerms& terms, const Poses& poses) {
  std::vector<Vector6d> forces(poses.size(), Vector6d::Zero());
  for (JointConstraintTerm term : terms.joints) {
    // Without the penalty the term's energy is λ·c(q): its gradient is ∇c(q)ᵀ λ.
    term.linear_stiffness = 0.0;
    term.angular_stiffness = 0.0;
    const TermDerivatives d = term.derivatives(poses, HessianKind::exact);
    for (int side = 0; side < 2; ++side) {
      const int body = d.bodies[static_cast<size_t>(side)];
      if (body != kWorld) forces[static_cast<size_t>(body)] -= d.gradient.segment<6>(6 * side);
    }
  }
  return forces;
}

}  // namespace tumble
