// The world: bodies, the potentials acting on them, and the settings of the time integration.
// Built by io/scene from a scene file (or directly in code); stepped by Simulation.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumble/body/rigid_body.hpp"
#include "tumble/energy/energy_terms.hpp"
#include "tumble/solver/newton.hpp"

namespace tumble {

enum class FailurePolicy {
  stop,      // end the run with an error after the step that did not converge (default)
  continue_  // accept the last iterate, report it on stderr and in run.json, go on
};

struct IntegrationSettings {
  double time_step = 0.01;  // s
  NewtonSettings newton;
  FailurePolicy on_failure = FailurePolicy::stop;
};

struct World {
  std::vector<RigidBody> bodies;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  // Persistent potential terms (gravity, forces, springs); the inertia terms are rebuilt by the
  // prediction stage of every step.
  EnergyTerms terms;
  IntegrationSettings settings;
  double time = 0.0;
  long step = 0;
  double torque_work = 0.0;  // accumulated work potential of constant torques, J

  int body_index(const std::string& name) const;
};

// The bodies' configurations as the energy terms see them.
Poses current_poses(const World& world);

// Adds a gravity term for every dynamic body (call after the bodies are final).
void add_gravity_terms(World& world);

// Distance from the centre of mass to the farthest point of the body's shape.
double bounding_radius(const RigidBody& body);

}  // namespace tumble
