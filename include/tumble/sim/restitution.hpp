// Restitution (docs/contact.md, "Restitution"): the velocity stage that follows the Newton solve
// of a step in which a contact struck.
//
// The barrier under a dissipative integrator stops an approach within the step (the CCD line
// search keeps the gap positive): every impact it resolves is fully inelastic. With a coefficient
// e > 0 the stage then sets the velocities of the bodies that struck, and of every body in
// contact with them, from their velocities before the step's contact impulses by Poisson's
// impact law (compression impulses that stop the approach, then e times them), treating the
// impacts pair by pair in sequence (Guendelman, Bridson & Fedkiw 2003, "Nonconvex rigid bodies
// with stacking", Sec. 5: collisions processed pair after pair, so that a Newton's cradle passes
// its impulse down the row) and the contact points of one pair together (a box landing flat
// rebounds without turning). Positions stay the solve's, so every state keeps its positive gaps.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "tumble/energy/body_kinematics.hpp"
#include "tumble/sim/contact_stage.hpp"

namespace tumble {

struct World;

// Coefficient of restitution of a contact between bodies a and b (kWorld: the ground): the
// larger of their materials' (as Box2D's b2MixRestitution and Jolt's default), so that a ball
// of e = 0.8 bounces with 0.8 on any floor and a scene that gives no material an e keeps today's
// inelastic contacts.
double pair_restitution(const World& world, int body_a, int body_b);
// Whether any material of the world (bodies, ground) has e > 0: only then does the stage run.
bool has_restitution(const World& world);

// The state of a body at the start of the step, as the stage needs it.
struct BodyMotion {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // centre of mass, m
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();          // m/s
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // rad/s, world
};
std::vector<BodyMotion> body_motions(const World& world);

// Adds the barrier's generalized impulse (f, τ about the centre of mass, N s and N m s) of the
// pushing rows of `contacts` to each body's entry of `impulses` (resized to one per body):
// normal force × `impulse_time`, the impulse over the solve per newton of reported force (h for
// implicit Euler and for the trapezoidal rule's mean force, 2h/3 for a BDF2 stage). Summed over
// the parts of a split step, it is what the stage takes out before it treats the impacts.
void add_barrier_impulses(const World& world, const std::vector<ContactForce>& contacts,
                          double impulse_time, std::vector<Vector6d>& impulses);

// Passes over the contact pairs of the struck groups allowed per contact row, beyond a base of
// kRestitutionBasePasses: an elastic row of n bodies needs n - 1 passes, an inelastic stack
// converges linearly; at the cap the stage stops with what it has (RestitutionReport::converged).
inline constexpr int kRestitutionBasePasses = 50;
inline constexpr int kRestitutionPassesPerRow = 4;
// A pair is treated (again) while one of its rows approaches faster than this, m/s: the rounding
// of the velocity updates, not an approach.
inline constexpr double kRestitutionSpeedTolerance = 1e-12;

struct RestitutionReport {
  int impacts = 0;          // contact rows that struck faster than contact.restitution_threshold
  std::vector<int> bodies;  // the bodies whose velocities the stage set
  int passes = 0;           // passes over the pairs
  bool converged = true;    // false: stopped at the pass cap with a pair still approaching
};

// Sets the velocities of `world`'s bodies (at the step's end, with the solve's velocities) where
// a contact of `contacts` (the step's end, ContactStage::forces) struck. `start`: the bodies at
// the step's start; `barrier_impulses`: the barrier's impulse on each body over the step
// (add_barrier_impulses over its solves' parts).
RestitutionReport apply_restitution(World& world, const std::vector<BodyMotion>& start,
                                    const std::vector<ContactForce>& contacts,
                                    const std::vector<Vector6d>& barrier_impulses);

}  // namespace tumble
