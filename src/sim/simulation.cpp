#include "tumble/sim/simulation.hpp"

#include <Eigen/Geometry>
#include <chrono>
#include <utility>

#include "tumble/so3.hpp"

namespace tumble {

Simulation::Simulation(World world) : world_(std::move(world)) {
  std::vector<int> dof_block(world_.bodies.size(), -1);
  int blocks = 0;
  for (size_t i = 0; i < world_.bodies.size(); ++i)
    if (!world_.bodies[i].fixed) dof_block[i] = blocks++;
  std::vector<std::pair<int, int>> couplings;
  for (const SpringTerm& spring : world_.terms.springs) couplings.emplace_back(spring.a.body, spring.b.body);
  system_.build(dof_block, couplings);
}

StepReport Simulation::step() {
  const auto start_time = std::chrono::steady_clock::now();
  const Poses start = current_poses(world_);

  predict(start);
  // Contacts: none yet (the contact stage joins here, before Newton).
  Poses poses = start;
  StepReport report;
  report.newton = minimize(world_.terms, world_.settings.newton, poses, system_, solver_);
  update_velocities(start, poses);

  for (const ForceTerm& force : world_.terms.forces) world_.torque_work += force.torque_work_potential(poses);
  ++world_.step;
  world_.time = static_cast<double>(world_.step) * world_.settings.time_step;  // no drift from summing h
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return report;
}

// x̃ = x_t + h v_t and Q̃ = R_t + h [ω_t]x R_t for the inertia terms; the start-of-step values
// that the damping and torque potentials are measured from.
void Simulation::predict(const Poses& start) {
  const double h = world_.settings.time_step;
  world_.terms.inertia.clear();
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    const RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d R = start[i].rotation();
    world_.terms.inertia.push_back({static_cast<int>(i), body.mass, body.second_moment,
                                    body.position + h * body.velocity,
                                    R + h * so3::cross(body.angular_velocity) * R, h});
  }
  for (ForceTerm& force : world_.terms.forces)
    force.start_rotation = start[static_cast<size_t>(force.body)].rotation();
  for (SpringTerm& spring : world_.terms.springs) {
    spring.start_length = spring.length(start);
    spring.time_step = h;
  }
}

// v = (x_{t+1} - x_t)/h and ω = log(R_{t+1} R_tᵀ)/h (world frame): the velocities implicit
// Euler's incremental potential is built on (see docs/integrators.md).
void Simulation::update_velocities(const Poses& start, const Poses& end) {
  const double h = world_.settings.time_step;
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    // Re-orthonormalise through the quaternion: products of exp() drift by rounding over many
    // steps; this moves R by O(1e-16) per step.
    const Eigen::Matrix3d R = Eigen::Quaterniond(end[i].rotation()).normalized().toRotationMatrix();
    body.velocity = (end[i].x - start[i].x) / h;
    body.angular_velocity = so3::log(R * start[i].rotation().transpose()) / h;
    body.position = end[i].x;
    body.R0 = R;
    body.omega.setZero();
  }
}

EnergyReport Simulation::energies() const {
  EnergyReport e;
  const Poses poses = current_poses(world_);
  for (size_t i = 0; i < world_.bodies.size(); ++i) {
    const RigidBody& body = world_.bodies[i];
    if (body.fixed) continue;
    const Eigen::Matrix3d I = body.world_inertia(poses[i].rotation());
    e.kinetic += 0.5 * body.mass * body.velocity.squaredNorm() +
                 0.5 * body.angular_velocity.dot(I * body.angular_velocity);
    e.linear_momentum += body.mass * body.velocity;
    e.angular_momentum +=
        body.position.cross(body.mass * body.velocity) + I * body.angular_velocity;
  }
  for (const GravityTerm& term : world_.terms.gravity) e.gravity += term.potential(poses);
  for (const SpringTerm& term : world_.terms.springs) e.spring += term.potential(poses);
  for (const ForceTerm& term : world_.terms.forces) e.force += term.force_potential(poses);
  e.force += world_.torque_work;
  return e;
}

}  // namespace tumble
