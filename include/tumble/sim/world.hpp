// The world: bodies, the potentials acting on them, and the settings of the time integration.
// Built by io/scene from a scene file (or directly in code); stepped by Simulation.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tumble/body/rigid_body.hpp"
#include "tumble/collision/collision_world.hpp"
#include "tumble/energy/energy_terms.hpp"
#include "tumble/solver/newton.hpp"

namespace tumble {

enum class FailurePolicy {
  stop,      // end the run with an error after the step that did not converge (default)
  continue_  // accept the last iterate, report it on stderr and in run.json, go on
};

// The time integrator (docs/integrators.md). All are minimised incremental potentials solved by
// the same Newton method; they differ in the stage they minimise and in the velocity update.
enum class Integrator {
  implicit_euler,  // first order, L-stable: one implicit Euler stage of length h (dissipative)
  trapezoidal,     // second order, symmetric: an explicit half step, then implicit Euler over h/2
  bdf2             // second order, A-stable, two-step: one implicit stage of length 2h/3 from the
                   // extrapolation of the last two states (every term implicit over the step)
};

// Largest IntegrationSettings::max_step_splits: parts of h/1024.
inline constexpr int kMaxStepSplits = 10;

struct IntegrationSettings {
  double time_step = 0.01;  // s
  // BDF2 since 2026-12-21 (docs/integrators.md, "BDF2 as the default").
  Integrator integrator = Integrator::bdf2;
  NewtonSettings newton;
  FailurePolicy on_failure = FailurePolicy::stop;
  // Implicit Euler: a step that does not converge is taken back and split in two of h/2, each
  // split again while it does not converge, down to h / 2^max_step_splits; 0: never split.
  int max_step_splits = 4;

  // Length of the implicit stage that Newton solves: h, h/2 for the trapezoidal rule, 2h/3 for
  // BDF2 (whose one-step starter has h).
  double stage_step() const {
    switch (integrator) {
      case Integrator::trapezoidal:
        return 0.5 * time_step;
      case Integrator::bdf2:
        return 2.0 * time_step / 3.0;
      case Integrator::implicit_euler:
        break;
    }
    return time_step;
  }
  // The share of the step's impulse that the terms acting in the implicit stage only (contact,
  // joint limits, motors) deliver through it: 1/2 for the trapezoidal rule, whose implicit half
  // alone sees them, so their mean force over the step is half the stage's; 1 otherwise.
  double implicit_impulse_share() const {
    return integrator == Integrator::trapezoidal ? 0.5 : 1.0;
  }
};

// Contact model (energy/contact.hpp): barrier activation distance, stiffness rule, friction.
struct ContactSettings {
  double activation_distance = 1e-3;  // d̂, m
  // κ in N/m; 0 selects the automatic rule: κ = 2.5e-3 (m_a + m_b) max(|g|, 1 m/s²) / d̂ over
  // the pair's dynamic masses, which lets a body resting on four points sit at a gap of about
  // 1e-2 d̂ whatever its mass (docs/contact.md).
  double barrier_stiffness = 0.0;
  double slip_speed = 1e-5;  // ε_v, m/s: friction is static below this relative speed
  // Newton solves per step while the lagged friction changes (its normal forces are taken again
  // at each solution, relaxed by Aitken's factor, until a solve starts at its own solution; the
  // fixed point converges linearly, at about 0.3 per update on a tumbling box landing).
  int max_solves = 30;
  // Restitution (sim/restitution.hpp) acts on impacts whose approach speed exceeds this, m/s.
  // Slower contacts are inelastic, so that a resting body or one settling after its bounces has
  // no restitution to jitter with (Jolt's mMinVelocityForRestitution and Box2D's
  // b2_velocityThreshold play this part at 1 m/s; 0.01 m/s keeps the bounces of a Newton's
  // cradle, whose balls strike at about 0.7 m/s, and of slow impacts in small scenes).
  double restitution_threshold = 0.01;
};

// Standard gravity (m/s²), along -z: the default of World::gravity and of a scene's "gravity".
inline const Eigen::Vector3d kDefaultGravity{0.0, 0.0, -9.81};

struct World {
  std::vector<RigidBody> bodies;
  Eigen::Vector3d gravity = kDefaultGravity;  // m/s², acts through add_gravity_terms
  std::optional<GroundPlane> ground;
  double ground_friction = kDefaultFriction;
  double ground_restitution = kDefaultRestitution;
  ContactSettings contact;
  // Persistent potential terms (gravity, forces, springs, joints), whose parameters a step never
  // writes (only each term's Data); the inertia and friction terms are rebuilt by every step.
  EnergyTerms terms;
  IntegrationSettings settings;
  double time = 0.0;
  long step = 0;
  double torque_work = 0.0;  // accumulated work potential of constant torques, J

  int body_index(const std::string& name) const;
};

// The bodies' configurations as the energy terms see them.
Poses current_poses(const World& world);

// Pairs of bodies connected by a joint (kWorld sides included): they are coupled in the Newton
// system and excluded from collision.
std::vector<std::pair<int, int>> jointed_body_pairs(const World& world);

// Adds a gravity term for every dynamic body (call after the bodies are final).
void add_gravity_terms(World& world);

// Distance from the centre of mass to the farthest point of the body's shape.
double bounding_radius(const RigidBody& body);

}  // namespace tumble
