#include "tumble/sim/integrator.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <array>

#include "tumble/sim/world.hpp"
#include "tumble/so3.hpp"

namespace tumble {

StageState current_state(const World& world) {
  StageState state;
  state.poses = current_poses(world);
  for (const RigidBody& body : world.bodies) {
    state.velocity.push_back(body.fixed ? Eigen::Vector3d::Zero() : body.velocity);
    state.angular_velocity.push_back(body.fixed ? Eigen::Vector3d::Zero() : body.angular_velocity);
  }
  return state;
}

StageState implicit_euler_stage(const World& world, double tau) {
  StageState stage = current_state(world);
  stage.tau = tau;
  return stage;
}

StageState state_one_stage_back(const World& world, double tau) {
  StageState back = current_state(world);
  back.tau = tau;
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

namespace {

// BDF2's impulse test (bdf2_impulses): a body takes an impulse when the force of the one-sided
// terms on it (contact, friction, joint limits) changes within a step by more than this share of
// its largest speed, as the velocity change h ΔF/m that the change would make (its farthest
// point's, linear and angular). A contact or limit that engages or lets go, or a friction contact
// that sticks, gives about 1; a resting or rolling contact, whose force changes smoothly, O(h).
// (Tried first: the second difference of the velocity over three states. It restarted a spring at
// every zero of its acceleration when compared with the velocity's changes, and, compared with
// the speed, every body starting to move after a restart, whose history of constant velocities
// makes its acceleration a second difference: 0.6 % of a rolling sphere's distance at h = 0.005.)
constexpr double kBdf2ImpulseRatio = 0.2;
// ... and this share of the velocity that gravity (at least 1 m/s²) adds in a step, so that the
// rounding-level jitter of the forces on a body at rest never restarts it.
constexpr double kBdf2ImpulseFloor = 0.01;

// ṘRᵀ = [ω]x plus a symmetric part (the normal component of a chord velocity): ω is its skew part.
Eigen::Vector3d rate_angular_velocity(const Eigen::Matrix3d& rate, const Eigen::Matrix3d& R) {
  const Eigen::Matrix3d W = rate * R.transpose();
  return 0.5 * Eigen::Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1));
}

}  // namespace

Bdf2History bdf2_starting_history(const World& world, const std::vector<Vector6d>& accelerations) {
  const double h = world.settings.time_step;
  Bdf2History history;
  history.started = true;
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    const Eigen::Matrix3d R =
        body.omega.isZero(0.0) ? body.R0 : Eigen::Matrix3d(so3::exp(body.omega) * body.R0);
    Bdf2History::Body past;
    past.position = body.position;
    past.rotation = R;
    if (!body.fixed) {
      const Vector6d a = accelerations.empty() ? Vector6d::Zero() : accelerations[i];
      past.position = body.position - h * body.velocity + 0.5 * h * h * a.head<3>();
      past.velocity = body.velocity - h * a.head<3>();
      const Eigen::Vector3d omega_back = body.angular_velocity - h * a.tail<3>();
      past.rotation = so3::exp(-h * body.angular_velocity + 0.5 * h * h * a.tail<3>()) * R;
      past.rotation_rate = so3::cross(omega_back) * past.rotation;
      past.current_rotation_rate = so3::cross(body.angular_velocity) * R;
    }
    history.bodies.push_back(past);
  }
  return history;
}

std::vector<Vector6d> bdf2_accelerations(const World& world, const StageState& stage,
                                         const Poses& end) {
  std::vector<Vector6d> accelerations(world.bodies.size(), Vector6d::Zero());
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d R = end[i].rotation();
    const Eigen::Vector3d v = (end[i].x - stage.poses[i].x) / stage.tau;
    const Eigen::Vector3d omega =
        rate_angular_velocity((R - stage.rotation_start[i]) / stage.tau, R);
    accelerations[i] << (v - stage.velocity[i]) / stage.tau,
        (omega - stage.angular_velocity[i]) / stage.tau;
  }
  return accelerations;
}

StageState bdf2_stage(const World& world, const Bdf2History& history) {
  const double h = world.settings.time_step;
  StageState stage = current_state(world);
  const size_t n = world.bodies.size();
  stage.rotation_start.assign(n, Eigen::Matrix3d::Identity());
  stage.rotation_prediction.assign(n, Eigen::Matrix3d::Identity());
  constexpr double a = 4.0 / 3.0, b = -1.0 / 3.0;  // BDF2: y_{t+1} - (4 y_t - y_{t-1})/3 = τ ẏ
  stage.tau = 2.0 * h / 3.0;
  StageState::Weighted current{a, stage.poses}, previous{b, stage.poses};
  for (size_t i = 0; i < n; ++i) {
    const RigidBody& body = world.bodies[i];
    const Bdf2History::Body& past = history.bodies[i];
    const Eigen::Matrix3d R = stage.poses[i].rotation();
    if (body.fixed) {
      stage.rotation_start[i] = stage.rotation_prediction[i] = R;
      continue;
    }
    previous.poses[i] = {past.position, past.rotation, Eigen::Vector3d::Zero()};
    const Eigen::Matrix3d R_hat = a * R + b * past.rotation;
    stage.rotation_start[i] = R_hat;
    stage.rotation_prediction[i] =
        R_hat + stage.tau * (a * past.current_rotation_rate + b * past.rotation_rate);
    stage.poses[i] = {a * body.position + b * past.position,
                      so3::exp(-b * so3::log(R * past.rotation.transpose())) * R,
                      Eigen::Vector3d::Zero()};
    stage.velocity[i] = a * body.velocity + b * past.velocity;
    stage.angular_velocity[i] =
        a * body.angular_velocity + b * rate_angular_velocity(past.rotation_rate, past.rotation);
  }
  stage.combination = {std::move(current), std::move(previous)};
  return stage;
}

std::vector<bool> bdf2_impulses(const World& world, const Poses& start, const Poses& end,
                                const std::vector<Vector6d>& stop_forces,
                                const Bdf2History& history) {
  const double h = world.settings.time_step;
  const double velocity_floor = kBdf2ImpulseFloor * std::max(world.gravity.norm(), 1.0) * h;
  std::vector<bool> impulses(world.bodies.size(), false);
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d R = end[i].rotation();
    const Eigen::Vector3d v = (end[i].x - start[i].x) / h;  // the step's mean velocities
    const Eigen::Vector3d omega = rate_angular_velocity((R - start[i].rotation()) / h, R);
    const double radius = bounding_radius(body);
    const double moment = std::max(body.inertia.trace() / 3.0, 1e-300);
    const double speed =
        std::max(std::hypot(v.norm(), radius * omega.norm()),
                 std::hypot(body.velocity.norm(), radius * body.angular_velocity.norm()));
    const Vector6d change = stop_forces[i] - history.bodies[i].stop_force;
    const double jump = h * std::hypot(change.head<3>().norm() / body.mass,
                                       radius * change.tail<3>().norm() / moment);
    impulses[i] = jump > velocity_floor && jump > kBdf2ImpulseRatio * speed;
  }
  return impulses;
}

void bdf2_update(World& world, const StageState& stage, const Poses& end, Bdf2History& history) {
  history.bodies.resize(world.bodies.size());
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    RigidBody& body = world.bodies[i];
    Bdf2History::Body& past = history.bodies[i];
    const Eigen::Matrix3d R_t =
        body.omega.isZero(0.0) ? body.R0 : Eigen::Matrix3d(so3::exp(body.omega) * body.R0);
    if (body.fixed) {
      past = {body.position, Eigen::Vector3d::Zero(), R_t};  // at rest, no stop force
      continue;
    }
    const Eigen::Matrix3d R = end[i].rotation();
    const Eigen::Matrix3d rate = (R - stage.rotation_start[i]) / stage.tau;
    past = {body.position, body.velocity, R_t, past.current_rotation_rate, rate, past.stop_force};
    body.velocity = (end[i].x - stage.poses[i].x) / stage.tau;
    body.angular_velocity = rate_angular_velocity(rate, R);
  }
  history.started = true;
}

void bdf2_history_after_implicit_euler(const World& world, const StageState& start,
                                       Bdf2History& history) {
  history.bodies.resize(world.bodies.size());
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    const RigidBody& body = world.bodies[i];
    Bdf2History::Body& past = history.bodies[i];
    const Eigen::Matrix3d R_t = start.poses[i].rotation();
    if (body.fixed) {
      past = {body.position, Eigen::Vector3d::Zero(), R_t};  // at rest, no stop force
      continue;
    }
    past = {start.poses[i].x,
            start.velocity[i],
            R_t,
            so3::cross(start.angular_velocity[i]) * R_t,
            so3::cross(body.angular_velocity) * body.R0,  // the step's end (re-centred)
            past.stop_force};
  }
  history.started = true;
}

void add_negative_gradient(const TermDerivatives& d, std::vector<Vector6d>& forces) {
  for (int side = 0; side < 2; ++side) {
    const int body = d.bodies[static_cast<size_t>(side)];
    if (body != kWorld) forces[static_cast<size_t>(body)] -= d.gradient.segment<6>(6 * side);
  }
}

std::vector<Vector6d> smooth_forces(const EnergyTerms& terms, const Poses& poses) {
  std::vector<Vector6d> forces(poses.size(), Vector6d::Zero());
  for (const GravityTerm& term : terms.gravity)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact), forces);
  for (const SpringTerm& term : terms.springs)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact), forces);
  for (const JointSpringTerm& term : terms.joint_springs)
    add_negative_gradient(term.derivatives(poses, HessianKind::exact), forces);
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
    term.data.linear_stiffness = 0.0;
    term.data.angular_stiffness = 0.0;
    add_negative_gradient(term.derivatives(poses, HessianKind::exact), forces);
  }
  return forces;
}

}  // namespace tumble
