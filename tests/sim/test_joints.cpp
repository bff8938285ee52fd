// Joints in the Newton step: pendulum periods against theory, energy behaviour, joint error over
// long runs, a 50-link chain, a hinge limit, a motor, a PD drive, damping, a slider and a weld,
// and a closed-loop four-bar linkage.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// A step ends only once the joint error is at most this (implicit Euler; docs/joints.md), so no
// step of a converged run may exceed it.
constexpr double kJointTolerance = 1e-8;

Scene shipped_scene(const std::string& name, const SceneOverrides& overrides = {}) {
  return load_scene(std::string(TUMBLE_SCENES_DIR) + "/" + name, overrides);
}

// K(m) = π / (2 AGM(1, √(1 - m))), the complete elliptic integral of the first kind.
double elliptic_k(double m) {
  double a = 1.0, b = std::sqrt(1.0 - m);
  for (int i = 0; i < 30; ++i) {
    const double next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = next;
  }
  return std::numbers::pi / (2.0 * a);
}

struct RunStats {
  double max_joint_error = 0.0;
  double max_energy_rise = 0.0;  // largest E_{n+1} - E_n
  long newton_iterations = 0;
  long joint_iterations = 0;
  long steps = 0;
  int max_newton_per_step = 0;
  bool converged = true;
};

// Steps the simulation, calling observe(sim) after every step.
template <class Observe>
RunStats run(Simulation& sim, long steps, Observe&& observe) {
  RunStats stats;
  double previous = sim.energies().total();
  for (long n = 0; n < steps; ++n) {
    const StepReport report = sim.step();
    stats.converged = stats.converged && report.newton.converged;
    stats.newton_iterations += report.newton.iterations;
    stats.joint_iterations += report.joint_iterations;
    stats.max_newton_per_step = std::max(stats.max_newton_per_step, report.newton.iterations);
    ++stats.steps;
    const EnergyReport e = sim.energies();
    stats.max_joint_error = std::max(stats.max_joint_error, e.joint_error);
    stats.max_energy_rise = std::max(stats.max_energy_rise, e.total() - previous);
    previous = e.total();
    observe(sim);
  }
  return stats;
}
RunStats run(Simulation& sim, long steps) {
  return run(sim, steps, [](const Simulation&) {});
}

void print(const char* name, const RunStats& s) {
  std::printf(
      "%s: %ld steps, Newton %.2f/step (max %d), AL rounds %.2f/step, max joint error %.3g\n", name,
      s.steps, static_cast<double>(s.newton_iterations) / static_cast<double>(s.steps),
      s.max_newton_per_step, static_cast<double>(s.joint_iterations) / static_cast<double>(s.steps),
      s.max_joint_error);
}

// The pendulum of scenes/pendulum.json released from θ0: the period from the first and third
// zero crossings of x (T/4 and 5T/4), linearly interpolated between steps.
double pendulum_period(double theta0, double h, RunStats* stats = nullptr,
                       const std::string& integrator = "bdf2") {
  const double L = 1.0;
  SceneOverrides overrides;
  overrides.time_step = h;
  overrides.steps = 0;
  const json position = {L * std::sin(theta0), 0.0, -L * std::cos(theta0)};
  const json anchor = {-L * std::sin(theta0), 0.0, L * std::cos(theta0)};
  overrides.assignments = {"bodies[0].position=" + position.dump(),
                           "joints[0].point_a=" + anchor.dump(), "integrator=" + integrator};
  Simulation sim(shipped_scene("pendulum.json", overrides).world);
  std::vector<double> crossings;
  double previous_x = sim.world().bodies[0].position.x();
  const RunStats s = run(sim, static_cast<long>(3.2 / h), [&](const Simulation& s2) {
    const double x = s2.world().bodies[0].position.x();
    if ((previous_x > 0.0) != (x > 0.0) && crossings.size() < 3)
      crossings.push_back(s2.world().time - h * x / (x - previous_x));
    previous_x = x;
  });
  if (stats != nullptr) *stats = s;
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(crossings.size(), 3u);
  return crossings.size() == 3 ? crossings[2] - crossings[0] : 0.0;
}

// Effective length of the compound pendulum: a sphere (I = 2/5 m r²) at distance L.
double effective_length() {
  return (1.0 + 0.4 * 0.01 * 0.01) / 1.0;
}

TEST(Joints, PendulumSmallOscillationPeriod) {
  RunStats stats;
  const double T = pendulum_period(0.05, 5e-4, &stats);
  const double theory_small = 2.0 * std::numbers::pi * std::sqrt(effective_length() / 9.81);
  // At 0.05 rad the finite-amplitude period is longer by K: compare with the exact value and
  // with the small-angle formula (which it matches to 0.02%).
  const double exact =
      4.0 * std::sqrt(effective_length() / 9.81) * elliptic_k(std::pow(std::sin(0.025), 2));
  std::printf("small swing: T = %.9f s, exact %.9f s (%.2e), 2π√(L/g) %.9f s\n", T, exact,
              T / exact - 1.0, theory_small);
  print("pendulum 0.05 rad, h = 5e-4", stats);
  EXPECT_NEAR(T, theory_small, 5e-3 * theory_small);
  EXPECT_NEAR(T, exact, 3e-6 * exact);  // measured -3.3e-7
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

TEST(Joints, PendulumNinetyDegreePeriod) {
  RunStats stats;
  const double T = pendulum_period(0.5 * std::numbers::pi, 5e-4, &stats, "implicit_euler");
  const double exact = 4.0 * std::sqrt(effective_length() / 9.81) * elliptic_k(0.5);  // sin²(45°)
  std::printf("90 degree swing: T = %.6f s, theory 4√(L/g) K(1/2) = %.6f s\n", T, exact);
  print("pendulum 90 degrees, h = 5e-4", stats);
  EXPECT_NEAR(T, exact, 5e-3 * exact);
  // The residual (-0.39 %) is implicit Euler's first-order error: it halves with h.
  const double T_half = pendulum_period(0.5 * std::numbers::pi, 2.5e-4, nullptr, "implicit_euler");
  const double ratio = (T - exact) / (T_half - exact);
  std::printf("90 degree swing: error %.4g %% at h = 5e-4, %.4g %% at 2.5e-4 (ratio %.2f)\n",
              100 * (T / exact - 1), 100 * (T_half / exact - 1), ratio);
  EXPECT_NEAR(ratio, 2.0, 0.3) << "first order";
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

// Implicit Euler never gains energy, and its loss over a fixed time is first order in h.
TEST(Joints, PendulumEnergyLossIsFirstOrderInH) {
  std::vector<double> losses;
  for (double h : {4e-3, 2e-3, 1e-3}) {
    SceneOverrides overrides;
    overrides.time_step = h;
    overrides.assignments = {"integrator=implicit_euler"};
    Simulation sim(shipped_scene("pendulum.json", overrides).world);
    const double initial = sim.energies().total();
    const RunStats stats = run(sim, std::lround(1.0 / h));
    ASSERT_TRUE(stats.converged);
    EXPECT_LE(stats.max_energy_rise, 1e-9 * 9.81) << "h = " << h;
    losses.push_back(initial - sim.energies().total());
    std::printf("h = %g: energy loss over 1 s %.6g J, max rise %.3g J\n", h, losses.back(),
                stats.max_energy_rise);
  }
  for (size_t i = 0; i + 1 < losses.size(); ++i) {
    const double ratio = losses[i] / losses[i + 1];
    EXPECT_GT(ratio, 1.8);
    EXPECT_LT(ratio, 2.2);
  }
}

// Implicit Euler (BDF2's own energy bound is Bdf2.PendulumEnergyNeverRisesAndLosesLittle).
TEST(Joints, DoublePendulumEnergyAndJointErrorOverTwentySeconds) {
  SceneOverrides implicit_euler;
  implicit_euler.assignments = {"integrator=implicit_euler"};
  Simulation sim(shipped_scene("double_pendulum.json", implicit_euler).world);
  const double scale = std::abs(sim.energies().total()) + 1.0;
  const RunStats stats = run(sim, 2000);
  print("double pendulum 20 s", stats);
  EXPECT_TRUE(stats.converged);
  EXPECT_LE(stats.max_energy_rise, 1e-9 * scale);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

TEST(Joints, HangingChainOfFiftyLinksConvergesWithoutDrift) {
  Simulation sim(shipped_scene("hanging_chain_50.json").world);
  const RunStats stats = run(sim, 200);
  print("chain of 50, 2 s", stats);
  EXPECT_TRUE(stats.converged);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
  EXPECT_LE(stats.max_newton_per_step, 25);
  // The chain hangs from the origin: the last link's anchor stays within 2.5 m of it.
  const RigidBody& last = sim.world().bodies.back();
  EXPECT_LE(last.position.norm(), 2.5 - 0.025 + 1e-6);
}

// Hinge angle of a body about world z (the door and the wheel start at angle 0).
double angle_about_z(const RigidBody& body) {
  return std::atan2(body.R0(1, 0), body.R0(0, 0));
}

TEST(Joints, DoorStopsAtItsHingeLimit) {
  Simulation sim(shipped_scene("door_limit.json").world);
  double max_angle = 0.0, hit_time = -1.0;
  const RunStats stats = run(sim, 100, [&](const Simulation& s) {
    const double angle = angle_about_z(s.world().bodies[0]);
    max_angle = std::max(max_angle, angle);
    if (hit_time < 0.0 && angle > 0.5 - 1e-6) hit_time = s.world().time;
  });
  print("door", stats);
  std::printf("door: limit reached at t = %.3f s, max angle %.9f rad, final ω_z %.3g rad/s\n",
              hit_time, max_angle, sim.world().bodies[0].angular_velocity.z());
  EXPECT_TRUE(stats.converged);
  EXPECT_LT(max_angle, 0.5 + 1e-6);
  // Free swing at 2 rad/s reaches 0.5 rad at t = 0.25 s (implicit Euler slows it slightly).
  EXPECT_GE(hit_time, 0.25 - 1e-9);
  EXPECT_LE(hit_time, 0.27);
  // The limit stops it inelastically and keeps it there.
  EXPECT_NEAR(angle_about_z(sim.world().bodies[0]), 0.5, 1e-3);
  EXPECT_LT(std::abs(sim.world().bodies[0].angular_velocity.z()), 1e-2);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

// The discrete rate of a wheel on a hinge through its centre of mass (in-plane isotropic, I the
// moment about the axis): each implicit-Euler step turns by the θ that makes the incremental
// potential
//   (I/h²)(cos(θ + φ) - 2 cos θ) + f(θ),   φ = hω
// stationary (docs/integrators.md, the isotropic closed form), f' the joint effort term; the new
// rate is θ/h. Without f this is tan θ = sin φ / (2 - cos φ), the documented numerical
// dissipation.
double next_rate(double omega, double h, double inertia, double effort_slope, double effort) {
  const double phi = h * omega;
  double theta = std::atan(std::sin(phi) / (2.0 - std::cos(phi)));
  for (int i = 0; i < 50; ++i) {
    const double g = inertia / (h * h) * (2.0 * std::sin(theta) - std::sin(theta + phi)) +
                     effort_slope * theta - effort;
    const double dg =
        inertia / (h * h) * (2.0 * std::cos(theta) - std::cos(theta + phi)) + effort_slope;
    theta -= g / dg;
  }
  return theta / h;
}

TEST(Joints, MotorSpinsTheWheelUpToItsTargetSpeed) {
  SceneOverrides implicit_euler;
  implicit_euler.assignments = {"integrator=implicit_euler"};
  Simulation sim(shipped_scene("motor_wheel.json", implicit_euler).world);
  const double inertia = 0.5 * 2.0 * 0.2 * 0.2, h = 0.01;  // ½ m r²
  // Saturated (the rate is more than ε_v below the target): a constant torque τ_max = 0.2 N m.
  double expected = 0.0;
  for (int n = 0; n < 100; ++n) expected = next_rate(expected, h, inertia, 0.0, 0.2);
  run(sim, 100);
  const double at_one_second = sim.world().bodies[0].angular_velocity.z();
  const RunStats stats = run(sim, 200);
  const double final_speed = sim.world().bodies[0].angular_velocity.z();
  std::printf(
      "wheel: ω(1 s) = %.9f rad/s (discrete constant torque %.9f, τ/I t = %.6f), ω(3 s) = %.6f "
      "rad/s\n",
      at_one_second, expected, 0.2 / inertia, final_speed);
  print("wheel", stats);
  EXPECT_TRUE(stats.converged);
  EXPECT_NEAR(at_one_second, expected, 1e-6 * expected);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
  // Implicit Euler's own spin-down at 10 rad/s (relative (hω)² per step, 0.4 N m here) exceeds
  // the motor's 0.2 N m, so it settles below the target; the trapezoidal rule keeps a free spin
  // exactly, and the motor holds the target within its slip speed.
  EXPECT_LT(final_speed, 9.0);
  SceneOverrides trapezoidal;
  trapezoidal.assignments = {"integrator=trapezoidal"};
  Simulation second_order(shipped_scene("motor_wheel.json", trapezoidal).world);
  const RunStats second_order_stats = run(second_order, 300);
  std::printf("wheel, trapezoidal: ω(3 s) = %.6f rad/s\n",
              second_order.world().bodies[0].angular_velocity.z());
  EXPECT_TRUE(second_order_stats.converged);
  EXPECT_NEAR(second_order.world().bodies[0].angular_velocity.z(), 10.0, 2e-3);
}

// A wheel on a hinge about z, given by inline JSON with `extra` merged into the joint.
Scene wheel_scene(const json& extra, double h, double spin,
                  const std::string& integrator = "bdf2") {
  json joint = {{"type", "hinge"}, {"body_a", "world"}, {"body_b", "wheel"}};
  joint.update(extra);
  return testing::scene_from_json(
      {{"time_step", h},
       {"steps", 1},
       {"integrator", integrator},
       {"bodies",
        json::array({{{"name", "wheel"},
                      {"shape", {{"type", "cylinder"}, {"radius", 0.2}, {"height", 0.05}}},
                      {"mass", 2.0},
                      {"angular_velocity", {0, 0, spin}}}})},
       {"joints", json::array({joint})}});
}

// Joint damping c: the damping potential c/(2h) θ² adds the effort slope c/h to the step's
// stationarity condition (next_rate); the decay is faster than free spin by the factor ~(1 + hc/I).
TEST(Joints, DampingDecaysTheRateAsImplicitEuler) {
  const double h = 0.01, c = 0.04, inertia = 0.04;
  Simulation sim(wheel_scene({{"damping", c}}, h, 5.0, "implicit_euler").world);
  const RunStats stats = run(sim, 100);
  double expected = 5.0, undamped = 5.0;
  for (int n = 0; n < 100; ++n) {
    expected = next_rate(expected, h, inertia, c / h, 0.0);
    undamped = next_rate(undamped, h, inertia, 0.0, 0.0);
  }
  std::printf("damped wheel: ω(1 s) = %.9f, discrete %.9f, undamped %.9f, exact exp %.9f\n",
              sim.world().bodies[0].angular_velocity.z(), expected, undamped, 5.0 * std::exp(-1.0));
  EXPECT_TRUE(stats.converged);
  EXPECT_NEAR(sim.world().bodies[0].angular_velocity.z(), expected, 1e-6 * expected);
  // Against the exact decay ω0 exp(-c t / I) (c/I = 1/s): implicit Euler also damps the spin
  // itself (about (h ω)² per step, docs/integrators.md), so at h = 0.01 it is 9 % below; the
  // error is first order, so at h = 1e-3 it is ten times smaller.
  const double exact = 5.0 * std::exp(-c / inertia * 1.0);
  Simulation fine(wheel_scene({{"damping", c}}, 1e-3, 5.0, "implicit_euler").world);
  ASSERT_TRUE(run(fine, 1000).converged);
  const double coarse_error = exact - sim.world().bodies[0].angular_velocity.z();
  const double fine_error = exact - fine.world().bodies[0].angular_velocity.z();
  std::printf("damped wheel against exp: error %.4g at h = 0.01, %.4g at h = 1e-3 (ratio %.2f)\n",
              coarse_error, fine_error, coarse_error / fine_error);
  EXPECT_NEAR(coarse_error / fine_error, 10.0, 3.0) << "first order (second would be 100)";
  EXPECT_LT(std::abs(fine_error), 0.02 * exact);  // measured 1.0 %
}

// PD drive: a torsional spring k_p about the target; period 2π√(I/k_p) about θ* = 0.3 rad.
TEST(Joints, DriveOscillatesAboutItsTarget) {
  const double h = 1e-3, kp = 0.4, inertia = 0.04, target = 0.3;
  Simulation sim(wheel_scene({{"drive", {{"target", target}, {"stiffness", kp}}}}, h, 0.0).world);
  // The drive's stored energy, reported in energy.csv's potential: ½ k_p (θ - θ*)² at θ = 0.
  EXPECT_NEAR(sim.energies().joint, 0.5 * kp * target * target, 1e-15);
  EXPECT_NEAR(sim.energies().potential(), 0.5 * kp * target * target, 1e-15);
  std::vector<double> crossings;
  double previous = -target;
  const RunStats stats = run(sim, 2600, [&](const Simulation& s) {
    const double e = angle_about_z(s.world().bodies[0]) - target;
    if ((previous > 0.0) != (e > 0.0) && crossings.size() < 3)
      crossings.push_back(s.world().time - h * e / (e - previous));
    previous = e;
  });
  ASSERT_TRUE(stats.converged);
  ASSERT_EQ(crossings.size(), 3u);
  const double theory = 2.0 * std::numbers::pi * std::sqrt(inertia / kp);
  std::printf("drive: T = %.9f s, theory %.9f s (%.2e)\n", crossings[2] - crossings[0], theory,
              (crossings[2] - crossings[0]) / theory - 1.0);
  EXPECT_NEAR(crossings[2] - crossings[0], theory, 2e-5 * theory);  // measured 3.3e-6
}

// A box on a vertical slider falls under gravity to the slider's lower limit, without turning or
// leaving the axis.
TEST(Joints, SliderFallsToItsLimit) {
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.01, "steps": 1,
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1}],
    "joints": [{"type": "slider", "body_a": "world", "body_b": "box", "limit": {"lower": -0.5, "upper": 0.5}}]})"))
                     .world);
  const RunStats stats = run(sim, 100);
  const RigidBody& box = sim.world().bodies[0];
  print("slider", stats);
  EXPECT_TRUE(stats.converged);
  EXPECT_NEAR(box.position.z(), -0.5, 1e-6 * 0.19);
  EXPECT_LT(box.position.head<2>().norm(), 1e-9);
  EXPECT_LT(so3::log(box.R0).norm(), 1e-9);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

// `axis` (docs/scenes.md) is the frame_a of the smallest rotation taking z to it: for the axis
// (1, 0, -1), any length, that is the rotation about y by 3π/4, given here as frame_a. A box on
// that slider slides down the axis and stays on its line.
TEST(Joints, AxisKeyIsTheSmallestRotationOfZ) {
  const std::string bodies =
      R"("bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1}],)";
  const Scene by_axis = testing::scene_from_json(json::parse(
      R"({"time_step": 0.01, "steps": 1, )" + bodies +
      R"("joints": [{"type": "slider", "body_a": "world", "body_b": "box", "axis": [2, 0, -2]}]})"));
  const Scene by_frame = testing::scene_from_json(
      json::parse(R"({"time_step": 0.01, "steps": 1, )" + bodies +
                  R"("joints": [{"type": "slider", "body_a": "world", "body_b": "box",
                     "frame_a": {"axis": [0, 1, 0], "angle": 2.356194490192345}}]})"));
  EXPECT_LT((by_axis.world.terms.joints[0].a.frame - by_frame.world.terms.joints[0].a.frame)
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  Simulation sim(by_axis.world);
  const RunStats stats = run(sim, 30);
  EXPECT_TRUE(stats.converged);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 0, -1).normalized();
  const Eigen::Vector3d p = sim.world().bodies[0].position;
  EXPECT_GT(p.dot(axis), 0.1);                              // slid down the axis
  EXPECT_LT((p - p.dot(axis) * axis).norm(), 1e-6 * 0.19);  // on its line
}

// `initial` places a chain by its joint coordinates: three 0.3 m links laid out along x, hinged
// about y at their ends, with initial angles θ1, θ2, θ3, end up where forward kinematics puts
// them: link i turned about y by φ_i = θ1 + ... + θi, its centre at the end of link i-1 plus
// R_y(φ_i) (0.15, 0, 0).
TEST(Joints, InitialCoordinatesPlaceAChainLikeForwardKinematics) {
  const double theta[3] = {0.4, -1.1, 2.3};
  json document = json::parse(R"({"time_step": 0.01, "steps": 1, "gravity": [0, 0, -9.81],
    "bodies": [
      {"name": "l1", "shape": {"type": "box", "size": [0.3, 0.05, 0.05]}, "mass": 1, "position": [0.15, 0, 0]},
      {"name": "l2", "shape": {"type": "box", "size": [0.3, 0.05, 0.05]}, "mass": 2, "position": [0.45, 0, 0]},
      {"name": "l3", "shape": {"type": "box", "size": [0.3, 0.05, 0.05]}, "mass": 3, "position": [0.75, 0, 0]}],
    "joints": [
      {"type": "hinge", "body_a": "world", "body_b": "l1", "axis": [0, 1, 0]},
      {"type": "hinge", "body_a": "l1", "point_a": [0.15, 0, 0], "body_b": "l2", "axis": [0, 1, 0]},
      {"type": "hinge", "body_a": "l2", "point_a": [0.15, 0, 0], "body_b": "l3", "axis": [0, 1, 0]}]})");
  for (int i = 0; i < 3; ++i) document["joints"][i]["initial"] = theta[i];
  const Scene scene = testing::scene_from_json(document);
  double phi = 0.0;
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    phi += theta[i];
    const Eigen::Matrix3d R = Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const RigidBody& link = scene.world.bodies[static_cast<size_t>(i)];
    EXPECT_LT((link.position - (end + R * Eigen::Vector3d(0.15, 0, 0))).norm(), 1e-12) << i;
    EXPECT_LT((link.R0 - R).cwiseAbs().maxCoeff(), 1e-12) << i;
    end += R * Eigen::Vector3d(0.3, 0, 0);
  }
  // The placed chain is closed: it steps with a joint error at the solver's level.
  Simulation sim(scene.world);
  const RunStats stats = run(sim, 10);
  EXPECT_TRUE(stats.converged);
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

// A weld to the world holds a box still against gravity and an applied torque.
TEST(Joints, FixedJointHoldsAgainstForces) {
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.01, "steps": 1,
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1}],
    "forces": [{"body": "box", "torque": [0.3, -0.2, 0.5]}],
    "joints": [{"type": "fixed", "body_a": "box", "point_a": [0.05, 0, 0]}]})"))
                     .world);
  const RunStats stats = run(sim, 100);
  EXPECT_TRUE(stats.converged);
  EXPECT_LT(sim.world().bodies[0].position.norm(), 1e-6 * 0.19);
  EXPECT_LT(so3::log(sim.world().bodies[0].R0).norm(), 1e-6);
}

// The crank-rocker of scenes/four_bar.json: over one crank turn the rocker sweeps between the
// angles where crank and coupler are folded and extended, cos ∠ODB = (d² + c² - r²)/(2dc) with
// r = b - a and b + a.
TEST(Joints, FourBarRockerSweepsItsRange) {
  Simulation sim(shipped_scene("four_bar.json").world);
  const double a = 0.1, b = 0.35, c = 0.3, d = 0.4;
  auto angle_odb = [&](double r) { return std::acos((d * d + c * c - r * r) / (2 * d * c)); };
  const double sweep_theory = angle_odb(b + a) - angle_odb(b - a);
  double low = 1e9, high = -1e9;
  const RunStats stats = run(sim, 700, [&](const Simulation& s) {
    const Eigen::Matrix3d& R = s.world().bodies[2].R0;
    const double angle = std::atan2(-R(2, 0), R(0, 0));  // rocker direction in the x-z plane
    low = std::min(low, angle);
    high = std::max(high, angle);
  });
  print("four-bar 3.5 s", stats);
  std::printf("four-bar: rocker sweep %.9f rad, theory %.9f rad (%.2e rad)\n", high - low,
              sweep_theory, high - low - sweep_theory);
  EXPECT_TRUE(stats.converged);
  EXPECT_NEAR(high - low, sweep_theory, 2e-5);  // rad, measured -2.6e-6
  EXPECT_LE(stats.max_joint_error, kJointTolerance);
}

// Slider drive along world x (frame_a turns z onto x) and a slider motor: the period
// 2π√(m/k) of the drive, the motor's bounded force.
TEST(Joints, SliderDriveAndMotor) {
  const double h = 1e-3;
  auto slider = [&](const json& extra) {
    json joint = {{"type", "slider"},
                  {"body_a", "world"},
                  {"body_b", "box"},
                  {"frame_a", {{"axis", {0, 1, 0}}, {"angle", std::numbers::pi / 2}}}};
    joint.update(extra);
    return testing::scene_from_json(
        {{"time_step", h},
         {"steps", 1},
         {"bodies", json::array({{{"name", "box"},
                                  {"shape", {{"type", "box"}, {"size", {0.1, 0.1, 0.1}}}},
                                  {"mass", 1.0}}})},
         {"joints", json::array({joint})}});
  };
  Simulation drive(slider({{"drive", {{"target", 0.1}, {"stiffness", 50.0}}}}).world);
  std::vector<double> crossings;
  double previous = -0.1;
  run(drive, 2000, [&](const Simulation& s) {
    const double e = s.world().bodies[0].position.x() - 0.1;
    if ((previous > 0.0) != (e > 0.0) && crossings.size() < 3)
      crossings.push_back(s.world().time - h * e / (e - previous));
    previous = e;
  });
  ASSERT_EQ(crossings.size(), 3u);
  const double theory = 2.0 * std::numbers::pi * std::sqrt(1.0 / 50.0);
  std::printf("slider drive: T = %.9f s, theory %.9f s (%.2e)\n", crossings[2] - crossings[0],
              theory, (crossings[2] - crossings[0]) / theory - 1.0);
  EXPECT_NEAR(crossings[2] - crossings[0], theory, 1e-4 * theory);        // measured 1.7e-5
  EXPECT_LT(std::abs(drive.world().bodies[0].position.z()), 1e-6 * 0.1);  // held against gravity
  // A motor with F = 2 N accelerates the 1 kg box at 2 m/s² towards 1 m/s.
  Simulation motor(slider({{"motor", {{"speed", 1.0}, {"max_force", 2.0}}}}).world);
  const RunStats stats = run(motor, 250);
  EXPECT_TRUE(stats.converged);
  const double at_half = motor.world().bodies[0].velocity.x();
  EXPECT_NEAR(at_half, 0.5, 1e-8);  // implicit Euler is exact under a constant force
  run(motor, 500);
  std::printf("slider motor: %.9f m/s at 0.25 s (0.5), %.9f m/s at 0.75 s (1)\n", at_half,
              motor.world().bodies[0].velocity.x());
  EXPECT_NEAR(motor.world().bodies[0].velocity.x(), 1.0, 1e-6);  // measured below 5e-10
}

// Scene errors name the joint key.
// Every joint type and option between two moving bodies, under every integrator: two random
// boxes with random velocities and spins that the joint admits, joined at a random point, in zero
// gravity. The joint's forces are internal, so the total linear momentum stays what it was (to
// rounding), the joint error stays within the integrator's tolerance at every step, and a passive
// joint (no motor or drive) never raises the energy under implicit Euler, nor above E0 by more
// than BDF2's O(h²) error. (With velocities the joint does not admit, the first step is an impulse:
// BDF2 then overshoots E0 by up to 6.5 % on these pairs, measured.)
struct MovingPairCase {
  const char* type;
  const char* option;
};

void check_joint_between_moving_bodies(const char* integrator, const MovingPairCase& k,
                                       unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> side(0.1, 0.3), unit(-1.0, 1.0), mass(0.5, 20.0);
  const bool hinge = std::string(k.type) == "hinge";
  const Eigen::Vector3d axis = Eigen::Vector3d(unit(rng), unit(rng), 1.0).normalized();
  json joint = {{"type", k.type},
                {"body_a", "a"},
                {"body_b", "b"},
                {"point_a", {0.0, 0.0, 0.2}},
                {"axis", {axis.x(), axis.y(), axis.z()}}};
  if (std::string(k.type) == "ball" || std::string(k.type) == "fixed") joint.erase("axis");
  const std::string option = k.option;
  if (option == "limit")
    joint["limit"] =
        hinge ? json{{"lower", -0.3}, {"upper", 0.4}} : json{{"lower", -0.05}, {"upper", 0.05}};
  if (option == "drive") {
    joint["drive"] = {{"target", hinge ? 0.5 : 0.03}, {"stiffness", hinge ? 5.0 : 200.0}};
    joint["damping"] = hinge ? 0.5 : 5.0;
  }
  if (option == "motor")
    joint["motor"] = hinge ? json{{"speed", 3.0}, {"max_torque", 2.0}}
                           : json{{"speed", 0.2}, {"max_force", 20.0}};
  // Velocities the joint admits (an inadmissible start is an impulse at the first step, which
  // loses energy under every integrator and which BDF2 overshoots): body b moves with body
  // a's rigid motion plus the relative motion its joint allows about the anchor p.
  auto random_vector = [&](double scale) {
    return Eigen::Vector3d(scale * unit(rng), scale * unit(rng), scale * unit(rng));
  };
  const Eigen::Vector3d anchor(0.0, 0.0, 0.2);
  const Eigen::Vector3d x_b(0.05 * unit(rng), 0.05 * unit(rng), 0.4);
  const Eigen::Vector3d v_a = random_vector(0.5), w_a = random_vector(2.0);
  Eigen::Vector3d w_b = w_a, v_b = v_a + w_a.cross(x_b);
  const std::string type = k.type;
  const Eigen::Vector3d relative_spin = type == "ball"    ? random_vector(2.0)
                                        : type == "hinge" ? Eigen::Vector3d(2.0 * unit(rng) * axis)
                                                          : Eigen::Vector3d::Zero();
  w_b += relative_spin;
  v_b += relative_spin.cross(x_b - anchor);
  if (type == "slider") v_b += 0.3 * unit(rng) * axis;
  auto array = [](const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  const json scene = {
      {"time_step", 0.01},
      {"steps", 1},
      {"integrator", integrator},
      {"gravity", {0, 0, 0}},
      {"bodies",
       json::array({{{"name", "a"},
                     {"shape", {{"type", "box"}, {"size", {side(rng), side(rng), side(rng)}}}},
                     {"mass", mass(rng)},
                     {"position", {0, 0, 0}},
                     {"velocity", array(v_a)},
                     {"angular_velocity", array(w_a)}},
                    {{"name", "b"},
                     {"shape", {{"type", "box"}, {"size", {side(rng), side(rng), side(rng)}}}},
                     {"mass", mass(rng)},
                     {"position", array(x_b)},
                     {"velocity", array(v_b)},
                     {"angular_velocity", array(w_b)}}})},
      {"joints", json::array({joint})}};
  Simulation sim(testing::scene_from_json(scene).world);
  const Eigen::Vector3d p0 = sim.energies().linear_momentum;
  const double e0 = sim.energies().total();
  double momentum_error = 0.0, largest_gain = 0.0;
  const RunStats stats = run(sim, 200, [&](const Simulation& s) {
    momentum_error = std::max(momentum_error, (s.energies().linear_momentum - p0).norm());
    largest_gain = std::max(largest_gain, s.energies().total() - e0);
  });
  const bool trapezoidal = std::string(integrator) == "trapezoidal";
  const double tolerance = trapezoidal ? 1e-11 : kJointTolerance;
  const double scale = p0.norm() + 1.0;
  std::printf(
      "%s %s %s: max joint error %.3g, |p - p0| %.3g, largest energy rise %.3g J, largest "
      "gain over E0 %.3g of %.3g J\n",
      integrator, k.type, k.option, stats.max_joint_error, momentum_error, stats.max_energy_rise,
      largest_gain, e0);
  EXPECT_TRUE(stats.converged) << integrator << " " << k.type << " " << k.option;
  EXPECT_LE(stats.max_joint_error, tolerance) << integrator << " " << k.type << " " << k.option;
  // Measured at most 4e-12 (rounding and the Newton tolerance).
  EXPECT_LT(momentum_error, 5e-11 * scale) << integrator << " " << k.type << " " << k.option;
  const bool passive = option != "motor" && option != "drive";
  if (std::string(integrator) == "implicit_euler" && passive) {
    EXPECT_LE(stats.max_energy_rise, 1e-9) << integrator << " " << k.type << " " << k.option;
  }
  // BDF2 is G-stable, not energy-decreasing: its energy may exceed E0 by the method's O(h²)
  // error (as in test_random_articulations.cpp), never grow.
  if (std::string(integrator) == "bdf2" && passive) {
    EXPECT_LE(largest_gain, 1e-3 * e0) << integrator << " " << k.type << " " << k.option;
  }
}

TEST(Joints, EveryTypeAndOptionBetweenTwoMovingBodies) {
  const std::vector<MovingPairCase> cases = {
      {"ball", ""},        {"fixed", ""},      {"hinge", ""},  {"hinge", "limit"},
      {"hinge", "drive"},  {"hinge", "motor"}, {"slider", ""}, {"slider", "limit"},
      {"slider", "drive"}, {"slider", "motor"}};
  for (const char* integrator : {"implicit_euler", "trapezoidal", "bdf2"})
    for (size_t c = 0; c < cases.size(); ++c)
      check_joint_between_moving_bodies(integrator, cases[c], static_cast<unsigned>(17 + c));
}

// What a drive, a damper and a motor do between two free bodies, against the closed forms of the
// relative motion: two boxes joined by a hinge (or slider) along z through both centres of mass,
// principal axes along the world's, zero total momentum, zero gravity. The relative coordinate q
// then obeys μ q̈ = -k (q - q*) - c q̇ + F with the reduced inertia μ = I_a I_b / (I_a + I_b)
// (hinge, I = m (a² + b²)/12 of each box about z) or the reduced mass m_a m_b / (m_a + m_b)
// (slider): the drive oscillates with the period 2π √(μ/k), the damper makes q̇ decay as
// exp(-c t/μ), the saturated motor accelerates at F/μ. Under every integrator at h = 1e-3.
TEST(Joints, DrivesDampersAndMotorsBetweenFreeBodiesFollowTheReducedInertia) {
  const double h = 1e-3;
  const double mass_a = 3.0, mass_b = 0.7;
  const Eigen::Vector3d size_a(0.3, 0.2, 0.25), size_b(0.12, 0.18, 0.1);
  const double inertia_a = mass_a * (size_a.x() * size_a.x() + size_a.y() * size_a.y()) / 12.0;
  const double inertia_b = mass_b * (size_b.x() * size_b.x() + size_b.y() * size_b.y()) / 12.0;
  for (const char* integrator : {"implicit_euler", "trapezoidal", "bdf2"})
    for (const char* type : {"hinge", "slider"})
      for (const std::string option : {"drive", "damping", "motor"}) {
        const bool hinge = std::string(type) == "hinge";
        const double a = hinge ? inertia_a : mass_a, b = hinge ? inertia_b : mass_b;
        const double reduced = a * b / (a + b);
        const double rate = option == "motor" ? 0.0 : (hinge ? 1.0 : 0.1);  // initial q̇
        json joint = {{"type", type},
                      {"body_a", "a"},
                      {"body_b", "b"},
                      {"point_a", {0, 0, 0.2}},
                      {"axis", {0, 0, 1}}};
        // Coefficients chosen so that the motion takes about a second: μ/k = (0.2 s)², c/μ = 1/s,
        // F/μ = 2 per s².
        const double stiffness = reduced / 0.04, damping = reduced, effort = 2.0 * reduced;
        if (option == "drive") joint["drive"] = {{"target", 0.0}, {"stiffness", stiffness}};
        if (option == "damping") joint["damping"] = damping;
        if (option == "motor")
          joint["motor"] = {{"speed", 100.0}, {hinge ? "max_torque" : "max_force", effort}};
        // Zero total momentum: body a moves at -q̇ b/(a+b), body b at q̇ a/(a+b).
        const double rate_a = -rate * b / (a + b), rate_b = rate * a / (a + b);
        const json zero = {0, 0, 0}, along_a = {0, 0, rate_a}, along_b = {0, 0, rate_b};
        auto body = [&](const char* name, double m, const Eigen::Vector3d& size, double z,
                        const json& spin_or_velocity) {
          return json{{"name", name},
                      {"shape", {{"type", "box"}, {"size", {size.x(), size.y(), size.z()}}}},
                      {"mass", m},
                      {"position", {0, 0, z}},
                      {"velocity", hinge ? zero : spin_or_velocity},
                      {"angular_velocity", hinge ? spin_or_velocity : zero}};
        };
        const json scene = {{"time_step", h},
                            {"steps", 1},
                            {"integrator", integrator},
                            {"gravity", {0, 0, 0}},
                            {"bodies", json::array({body("a", mass_a, size_a, 0.0, along_a),
                                                    body("b", mass_b, size_b, 0.4, along_b)})},
                            {"joints", json::array({joint})}};
        Simulation sim(testing::scene_from_json(scene).world);
        // q: the angle of b about z relative to a (unwrapped), or the change of their distance.
        double q = 0.0, previous_angle = 0.0;
        auto coordinate = [&](const Simulation& s) {
          const std::vector<BodyState> states = s.body_states();
          if (!hinge) return states[1].position.z() - states[0].position.z() - 0.4;
          const Eigen::Matrix3d relative = states[0].rotation.transpose() * states[1].rotation;
          const double angle = std::atan2(relative(1, 0), relative(0, 0));
          q += std::remainder(angle - previous_angle, 2.0 * std::numbers::pi);
          previous_angle = angle;
          return q;
        };
        std::vector<double> crossings;  // drive: the times at which q passes 0
        double last = 0.0;
        long step = 0;
        const long steps = option == "drive" ? 1600 : 1000;  // 1.27 periods (period 1.26 s); 1 s
        const RunStats stats = run(sim, steps, [&](const Simulation& s) {
          ++step;
          const double now = coordinate(s);
          if (step > 1 && (last < 0.0) != (now < 0.0))
            crossings.push_back(h * (static_cast<double>(step) - 1.0 + last / (last - now)));
          last = now;
        });
        const std::vector<BodyState> end = sim.body_states();
        const double end_rate = hinge ? end[1].angular_velocity.z() - end[0].angular_velocity.z()
                                      : end[1].velocity.z() - end[0].velocity.z();
        const double t = h * static_cast<double>(steps);
        double measured = 0.0, expected = 0.0;
        if (option == "drive") {
          ASSERT_GE(crossings.size(), 2u) << integrator << " " << type;  // T/2 and T
          measured = 2.0 * (crossings[1] - crossings[0]);
          expected = 2.0 * std::numbers::pi * std::sqrt(reduced / stiffness);
        } else if (option == "damping") {
          measured = end_rate;
          expected = rate * std::exp(-damping * t / reduced);
        } else {
          measured = end_rate;
          expected = effort / reduced * t;
        }
        const double error = measured / expected - 1.0;
        std::printf("%s %s %s: %s %.7g, closed form %.7g, relative error %.2e\n", integrator, type,
                    option.c_str(), option == "drive" ? "period" : "relative rate at 1 s", measured,
                    expected, error);
        EXPECT_TRUE(stats.converged) << integrator << " " << type << " " << option;
        // Measured: implicit Euler (first order; its damping of spin) up to 7.8e-4, the
        // second-order methods up to 8.7e-6 (the drive's period under BDF2).
        const double bound = std::string(integrator) == "implicit_euler" ? 3e-3 : 5e-5;
        EXPECT_LT(std::abs(error), bound) << integrator << " " << type << " " << option;
      }
}

TEST(Joints, SceneErrors) {
  auto error_of = [](const json& joint) {
    try {
      testing::scene_from_json(
          {{"bodies",
            json::array({{{"name", "b"}, {"shape", {{"type", "sphere"}, {"radius", 0.1}}}}})},
           {"joints", json::array({joint})}});
    } catch (const SceneError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of({{"type", "ball"}, {"body_a", "b"}, {"limit", {{"lower", 0}, {"upper", 1}}}})
                .find("joints[0].limit: only a hinge"),
            std::string::npos);
  EXPECT_NE(
      error_of({{"type", "hinge"}, {"body_a", "b"}, {"limit", {{"lower", 0.2}, {"upper", 1}}}})
          .find("within the limit"),
      std::string::npos);
  EXPECT_NE(error_of({{"type", "hinge"}, {"body_a", "b"}, {"motor", {{"max_force", 1}}}})
                .find("joints[0].motor.max_force: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of({{"type", "slider"}, {"body_a", "b"}, {"drive", {{"target", 1}}}})
                .find("joints[0].drive.stiffness: missing"),
            std::string::npos);
  EXPECT_NE(
      error_of({{"type", "hinge"}, {"body_a", "b"}, {"body_b", "b"}}).find("two different bodies"),
      std::string::npos);
  EXPECT_NE(error_of({{"type", "weld"}, {"body_a", "b"}}).find("joints[0].type: expected one of"),
            std::string::npos);
  EXPECT_NE(error_of({{"type", "ball"}, {"body_a", "b"}, {"damping", 1}})
                .find("joints[0].damping: only a hinge"),
            std::string::npos);
}

}  // namespace
}  // namespace tumble
