// Force output (Simulation::contact_forces, joint_forces; docs/scenes.md, output.forces) checked
// by equilibrium, the independent truth of a body at rest: the contact and joint forces on each
// body balance its weight, and their torques the weight's torque.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

using nlohmann::json;
constexpr double kGravity = 9.81;

// Steps until done; false if a step did not converge.
bool run(Simulation& sim, int steps) {
  for (int n = 0; n < steps; ++n)
    if (!sim.step().newton.converged) return false;
  return true;
}

// Net contact force on every body (body_a receives the row's force, body_b its reaction).
std::vector<Eigen::Vector3d> net_contact_forces(const Simulation& sim) {
  std::vector<Eigen::Vector3d> net(sim.world().bodies.size(), Eigen::Vector3d::Zero());
  for (const ContactForce& c : sim.contact_forces()) {
    EXPECT_GE(c.normal_force, 0.0);
    EXPECT_NEAR(c.normal.norm(), 1.0, 1e-12);
    if (c.body_a != kWorld) net[static_cast<size_t>(c.body_a)] += c.force;
    if (c.body_b != kWorld) net[static_cast<size_t>(c.body_b)] -= c.force;
  }
  return net;
}

json box_shape(const Eigen::Vector3d& size) {
  return {{"type", "box"}, {"size", {size.x(), size.y(), size.z()}}};
}

// A random box on the ground with a random sphere resting on its top face: once settled, the
// ground carries both weights and the box–sphere pair the sphere's, whichever side each pair
// names body_a. Several seeds, both integrators. The truth is the impulse balance of the last
// step, m (v' - v) = h (F + m g), which holds for a stack still vibrating (the trapezoidal rule
// does not damp it: there F is 1e-3 of the weight away from it, whereas implicit Euler settles).
TEST(Forces, ContactForcesOfARestingStackBalanceTheWeights) {
  for (const char* integrator : {"implicit_euler", "trapezoidal"})
    for (unsigned seed = 1; seed <= 3; ++seed) {
      std::mt19937 rng(seed);
      std::uniform_real_distribution<double> side(0.1, 0.4), density(300.0, 3000.0), yaw(-3.0, 3.0),
          unit(-1.0, 1.0);
      const Eigen::Vector3d size(side(rng), side(rng), side(rng));
      const double radius = 0.25 * std::min(size.x(), size.y());
      const double offset_x = 0.2 * unit(rng) * size.x(), offset_y = 0.2 * unit(rng) * size.y();
      const double box_yaw = yaw(rng);
      const Eigen::Vector3d offset = Eigen::AngleAxisd(box_yaw, Eigen::Vector3d::UnitZ()) *
                                     Eigen::Vector3d(offset_x, offset_y, 0.0);
      const json scene = {
          {"time_step", 0.01},
          {"steps", 1},
          {"integrator", integrator},
          {"ground", {{"height", 0.0}}},
          {"bodies",
           json::array({{{"name", "box"},
                         {"shape", box_shape(size)},
                         {"density", density(rng)},
                         {"position", {0.0, 0.0, 0.5 * size.z() + 2e-4}},
                         {"orientation", {{"axis", {0, 0, 1}}, {"angle", box_yaw}}}},
                        {{"name", "ball"},
                         {"shape", {{"type", "sphere"}, {"radius", radius}}},
                         {"density", density(rng)},
                         {"position", {offset.x(), offset.y(), size.z() + radius + 4e-4}}}})}};
      Simulation sim(testing::scene_from_json(scene).world);
      ASSERT_TRUE(run(sim, 150)) << integrator << " seed " << seed;
      std::vector<Eigen::Vector3d> before;
      for (const RigidBody& body : sim.world().bodies) before.push_back(body.velocity);
      ASSERT_TRUE(run(sim, 1));
      const std::vector<Eigen::Vector3d> net = net_contact_forces(sim);
      for (size_t i = 0; i < 2; ++i) {
        const RigidBody& body = sim.world().bodies[i];
        const double weight = body.mass * kGravity;
        const Eigen::Vector3d expected =
            body.mass * (body.velocity - before[i]) / 0.01 + Eigen::Vector3d(0.0, 0.0, weight);
        std::printf(
            "%s seed %u %s: net contact force %.9g %.9g %.9g, m dv/h - m g %.9g %.9g %.9g\n",
            integrator, seed, body.name.c_str(), net[i].x(), net[i].y(), net[i].z(), expected.x(),
            expected.y(), expected.z());
        EXPECT_LT((net[i] - expected).norm(), 1e-6 * weight) << integrator << " seed " << seed;
      }
    }
}

// A box resting on a fixed slope (tan θ = 0.3, μ = 0.9): friction holds it, so the contact
// force on it, normal and tangential together, is minus its weight. Random slope directions and
// box sizes; also with the friction lag capped at one solve per step (the rows are then the lag
// that solve used).
TEST(Forces, FrictionOnASlopeHoldsTheWeight) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const int max_solves = seed == 4 ? 1 : 30;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> side(0.1, 0.3), heading(-3.0, 3.0);
    const double slope = std::atan(0.3), azimuth = heading(rng);
    const Eigen::Quaterniond tilt(Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(slope, Eigen::Vector3d::UnitX()));
    const Eigen::Vector3d normal = tilt * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d size(side(rng), side(rng), side(rng));
    const Eigen::Vector3d ramp_centre(0.0, 0.0, 0.0);
    const Eigen::Vector3d box_centre = ramp_centre + (0.05 + 0.5 * size.z() + 2e-4) * normal;
    const Eigen::AngleAxisd axis_angle(tilt);
    const json orientation = {
        {"axis", {axis_angle.axis().x(), axis_angle.axis().y(), axis_angle.axis().z()}},
        {"angle", axis_angle.angle()}};
    const json scene = {
        {"time_step", 0.01},
        {"steps", 1},
        {"materials", {{"grippy", {{"friction", 0.9}}}}},
        {"contact", {{"max_solves", max_solves}}},
        {"bodies", json::array({{{"name", "ramp"},
                                 {"shape", box_shape(Eigen::Vector3d(2.0, 2.0, 0.1))},
                                 {"fixed", true},
                                 {"material", "grippy"},
                                 {"orientation", orientation}},
                                {{"name", "box"},
                                 {"shape", box_shape(size)},
                                 {"density", 1000.0},
                                 {"material", "grippy"},
                                 {"position", {box_centre.x(), box_centre.y(), box_centre.z()}},
                                 {"orientation", orientation}}})}};
    Simulation sim(testing::scene_from_json(scene).world);
    ASSERT_TRUE(run(sim, 100)) << "seed " << seed;
    const Eigen::Vector3d net = net_contact_forces(sim)[1];
    const double weight = sim.world().bodies[1].mass * kGravity;
    const double tangential = (net - net.dot(normal) * normal).norm();
    std::printf("slope seed %u: net %.9g %.9g %.9g (tangential %.6g = weight sin θ %.6g)\n", seed,
                net.x(), net.y(), net.z(), tangential, weight * std::sin(slope));
    EXPECT_LT((net - Eigen::Vector3d(0.0, 0.0, weight)).norm(), 1e-4 * weight) << "seed " << seed;
    EXPECT_NEAR(tangential, weight * std::sin(slope), 1e-4 * weight);
  }
}

// A body hanging at rest from the world by each joint type, with a random anchor offset (a fixed
// joint holds it off-centre, so its torque is not zero): the joint's force on the body is its
// weight upwards, and its torque about the anchor balances the weight's, r × m g.
TEST(Forces, JointForceOfAHangingBodyIsItsWeight) {
  for (const char* integrator : {"implicit_euler", "trapezoidal"})
    for (const char* type : {"ball", "hinge", "fixed"}) {
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> unit(-1.0, 1.0);
      // A ball or hinge body hangs below its anchor (no torque at rest); a fixed one anywhere.
      const bool fixed = std::string(type) == "fixed";
      const Eigen::Vector3d anchor_from_com(fixed ? 0.3 * unit(rng) : 0.0,
                                            fixed ? 0.3 * unit(rng) : 0.0, 0.25);
      const json scene = {
          {"time_step", 0.01},
          {"steps", 1},
          {"integrator", integrator},
          {"bodies", json::array({{{"name", "bob"},
                                   {"shape", box_shape(Eigen::Vector3d(0.1, 0.15, 0.2))},
                                   {"mass", 3.0},
                                   {"position", {0.0, 0.0, 1.0}}}})},
          {"joints",
           json::array(
               {{{"type", type},
                 {"body_a", "bob"},
                 {"body_b", "world"},
                 {"point_a", {anchor_from_com.x(), anchor_from_com.y(), anchor_from_com.z()}}}})}};
      // body_a is the bob, body_b the world: the row is the reaction on the world, minus the
      // force on the bob. Swapping the sides gives the force on the bob itself.
      json swapped = scene;
      swapped["joints"][0] = {
          {"type", type},
          {"body_a", "world"},
          {"point_a", {anchor_from_com.x(), anchor_from_com.y(), 1.0 + anchor_from_com.z()}},
          {"body_b", "bob"}};
      for (const json& document : {scene, swapped}) {
        Simulation sim(testing::scene_from_json(document).world);
        ASSERT_TRUE(run(sim, 50)) << integrator << " " << type;
        const bool on_world = document["joints"][0]["body_b"] == "world";
        const JointForce joint = sim.joint_forces().at(0);
        const double sign = on_world ? -1.0 : 1.0;  // to the force on the bob
        const Eigen::Vector3d weight(0.0, 0.0, -3.0 * kGravity);
        const Eigen::Vector3d lever = -anchor_from_com;  // anchor -> centre of mass
        std::printf("%s %s (body_b %s): force %.9g %.9g %.9g, torque %.3g %.3g %.3g\n", integrator,
                    type, on_world ? "world" : "bob", joint.force.x(), joint.force.y(),
                    joint.force.z(), joint.torque.x(), joint.torque.y(), joint.torque.z());
        EXPECT_LT((sign * joint.force + weight).norm(), 1e-6 * weight.norm());
        EXPECT_LT((sign * joint.torque + lever.cross(weight)).norm(), 1e-6 * weight.norm());
      }
    }
}

// A chain of three random bodies hanging straight down on ball joints (the second and third
// between two moving bodies): each joint carries the weight of everything below it.
TEST(Forces, EachJointOfAHangingChainCarriesTheWeightBelowIt) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> length(0.1, 0.4), density(100.0, 8000.0);
  json bodies = json::array(), joints = json::array();
  double top = 2.0;
  for (int i = 0; i < 3; ++i) {
    const double l = length(rng);
    const std::string name = "link" + std::to_string(i);
    bodies.push_back({{"name", name},
                      {"shape", {{"type", "capsule"}, {"radius", 0.03}, {"length", l}}},
                      {"density", density(rng)},
                      {"position", {0.0, 0.0, top - 0.5 * l - 0.03}}});
    joints.push_back(
        {{"type", "ball"},
         {"body_a", i == 0 ? "world" : "link" + std::to_string(i - 1)},
         {"point_a",
          {0.0, 0.0, i == 0 ? top : -0.5 * bodies[i - 1]["shape"]["length"].get<double>() - 0.03}},
         {"body_b", name}});
    top -= l + 0.06;
  }
  Simulation sim(testing::scene_from_json(
                     {{"time_step", 0.01}, {"steps", 1}, {"bodies", bodies}, {"joints", joints}})
                     .world);
  ASSERT_TRUE(run(sim, 50));
  const std::vector<JointForce> forces = sim.joint_forces();
  double below = 0.0;
  for (int j = 2; j >= 0; --j) {
    below += sim.world().bodies[static_cast<size_t>(j)].mass * kGravity;
    std::printf("joint %d: force z %.9g, weight below %.9g\n", j, forces[j].force.z(), below);
    EXPECT_LT((forces[j].force - Eigen::Vector3d(0.0, 0.0, below)).norm(), 1e-6 * below);
  }
}

// A door on a vertical hinge, driven towards 1 rad by a PD drive, rests against its upper limit
// at 0.5 rad: the limit's torque about the hinge axis is minus the drive's, k_p (1 - 0.5). The
// drive is actuation, not constraint, so it is not in the joint's row. Both integrators (the
// trapezoidal rule's limit acts in its implicit half: the row is the step's mean).
TEST(Forces, DoorAgainstItsLimitCarriesTheDriveTorque) {
  const double kp = 40.0, target = 1.0, upper = 0.5;
  for (const char* integrator : {"implicit_euler", "trapezoidal"}) {
    const json scene = {
        {"time_step", 0.01},
        {"steps", 1},
        {"integrator", integrator},
        {"bodies", json::array({{{"name", "door"},
                                 {"shape", box_shape(Eigen::Vector3d(0.8, 0.04, 2.0))},
                                 {"mass", 20.0},
                                 {"position", {0.4, 0.0, 1.0}}}})},
        {"joints", json::array({{{"type", "hinge"},
                                 {"body_a", "world"},
                                 {"point_a", {0.0, 0.0, 1.0}},
                                 {"body_b", "door"},
                                 {"damping", 20.0},
                                 {"limit", {{"lower", -1.0}, {"upper", upper}}},
                                 {"drive", {{"target", target}, {"stiffness", kp}}}}})}};
    Simulation sim(testing::scene_from_json(scene).world);
    ASSERT_TRUE(run(sim, 300)) << integrator;
    // The trapezoidal rule does not damp the stiff limit: its force alternates from step to step
    // about the mean (-1.57 and -38.43 N m here), so two steps are averaged.
    JointForce joint = sim.joint_forces().at(0);
    ASSERT_TRUE(run(sim, 1)) << integrator;
    joint.force = 0.5 * (joint.force + sim.joint_forces().at(0).force);
    joint.torque = 0.5 * (joint.torque + sim.joint_forces().at(0).torque);
    std::printf("door, %s: torque z %.9g, -k_p (target - upper) %.9g; force %.9g %.9g %.9g\n",
                integrator, joint.torque.z(), -kp * (target - upper), joint.force.x(),
                joint.force.y(), joint.force.z());
    EXPECT_NEAR(joint.torque.z(), -kp * (target - upper), 1e-6 * kp) << integrator;
    EXPECT_LT((joint.force - Eigen::Vector3d(0.0, 0.0, 20.0 * kGravity)).norm(), 1e-6 * 200.0)
        << integrator;
  }
}

}  // namespace
}  // namespace tumble
