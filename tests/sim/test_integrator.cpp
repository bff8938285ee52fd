// The integrators (sim/integrator.hpp, docs/integrators.md): implicit Euler, the trapezoidal rule
// and BDF2 on SO(3). The torque-free body on its intermediate axis against 30-digit reference
// data, orders of accuracy, MuJoCo's free-body case, long undamped spring and pendulum runs,
// passive contact and joint scenes, BDF2 on inclines, at stops and on the shipped stacks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "scene_fixture.hpp"
#include "tumble/energy/inertia.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/integrator.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// The explicit half step is the adjoint of implicit Euler: implicit Euler with step -τ from the
// half-step state (R_½, ω_½) must arrive at (R, ω). Its velocity update log(R R_½ᵀ)/(-τ) = ω holds
// by R_½ = exp(τω) R; here the stationarity: the inertia gradient of the backward stage at R
// (InertiaTerm, independent of the half-step code) equals the torque acting at R.
TEST(Trapezoidal, ExplicitHalfStepIsTheAdjointOfImplicitEuler) {
  const double tau = 0.05;
  const Eigen::Matrix3d J = Eigen::Vector3d(0.7, 0.3, 0.1).asDiagonal();
  const Eigen::Matrix3d R = so3::exp(Eigen::Vector3d(0.3, -0.8, 0.5));
  const Eigen::Vector3d omega(2.0, -1.0, 3.0), torque(0.4, 0.1, -0.3);
  const Eigen::Matrix3d R_half = so3::exp(tau * omega) * R;
  const HalfStepVelocity half = explicit_half_step_angular_velocity(R, R_half, J, torque, tau);
  ASSERT_TRUE(half.exact);
  const Eigen::Vector3d omega_half = half.angular_velocity;
  InertiaTerm backward;
  backward.mass = 1.0;
  backward.second_moment = J;
  backward.predicted_rotation = predicted_rotation(R_half, omega_half, -tau);
  backward.time_step = tau;
  const Poses at_start{BodyPose{Eigen::Vector3d::Zero(), R, Eigen::Vector3d::Zero()}};
  const Eigen::Vector3d gradient =
      backward.derivatives(at_start, HessianKind::exact).gradient.segment<3>(3);
  EXPECT_LT((gradient - torque).norm(), 1e-12 * (1.0 + torque.norm())) << gradient.transpose();
}

// A torque impulse far beyond what the backward stage's inertia term can balance has no exact
// half step: the result is flagged, not thrown or silently accepted.
TEST(Trapezoidal, ExplicitHalfStepFlagsATorqueImpulseItCannotBalance) {
  const Eigen::Matrix3d J = Eigen::Vector3d(0.7, 0.3, 0.1).asDiagonal();
  const HalfStepVelocity half = explicit_half_step_angular_velocity(
      Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity(), J, Eigen::Vector3d(0.0, 0.0, 1e4),
      0.05);  // τ²|T| = 25 against tr J = 1.1
  EXPECT_FALSE(half.exact);
  EXPECT_TRUE(half.angular_velocity.allFinite());
}

// For an isotropic free body the trapezoidal rule is exact: the half step's ω_½ is the velocity
// from which the backward implicit-Euler stage turns by exactly τ|ω| (tan θ = sin φ/(2 - cos φ)
// with θ = τ|ω|, φ = τ|ω_½|, the closed form of test_free_motion.cpp), and so does the forward
// stage: every step turns by exactly h|ω| and keeps ω.
TEST(Trapezoidal, IsotropicFreeBodyTurnsExactly) {
  const Eigen::Vector3d omega(0.0, 3.0, 4.0);
  const double tau = 0.05;
  const Eigen::Matrix3d R = so3::exp(Eigen::Vector3d(0.2, 0.1, -0.4));
  const HalfStepVelocity spin = explicit_half_step_angular_velocity(
      R, so3::exp(tau * omega) * R, 0.2 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(),
      tau);
  ASSERT_TRUE(spin.exact);
  const Eigen::Vector3d half = spin.angular_velocity;
  const double phi = tau * half.norm();
  EXPECT_NEAR(std::atan(std::sin(phi) / (2.0 - std::cos(phi))), tau * omega.norm(), 1e-14);
  EXPECT_NEAR(half.normalized().dot(omega.normalized()), 1.0, 1e-14);

  Scene scene = testing::scene_from_json(json::parse(R"({
    "time_step": 0.1, "steps": 30, "gravity": [0, 0, 0], "integrator": "trapezoidal",
    "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.2}, "density": 500,
                "orientation": {"axis": [1, 1, 0], "angle": 0.7},
                "angular_velocity": [0, 3, 4]}]})"));
  Simulation sim(scene.world);
  for (int n = 0; n < 30; ++n) {
    const Eigen::Matrix3d R_start = sim.world().bodies[0].R0;
    ASSERT_TRUE(sim.step().newton.converged);
    const Eigen::Vector3d turn = so3::log(sim.world().bodies[0].R0 * R_start.transpose());
    EXPECT_NEAR(turn.norm(), 0.1 * omega.norm(), 1e-12) << n;
    EXPECT_LT((sim.world().bodies[0].angular_velocity - omega).norm(), 1e-10) << n;
  }
}

// The torque-free body of ../shared/reference/torque_free_tumbling.json (copied to tests/data):
// inertia diag(1, 2, 3), body-frame ω₀ = (0.02, 4, 0.02), R(0) = I, samples every 0.1 s to 10 s.
struct Reference {
  std::vector<double> time;
  std::vector<Eigen::Vector3d> omega_body;
  double kinetic_energy = 0.0, momentum = 0.0;
};

const Reference& reference() {
  static const Reference data = [] {
    std::ifstream in(std::string(TUMBLE_TEST_DATA_DIR) + "/torque_free_tumbling.json");
    const json doc = json::parse(in);
    Reference r;
    for (const json& sample : doc["samples"]) {
      r.time.push_back(sample["t"].get<double>());
      r.omega_body.emplace_back(sample["omega_body"][0].get<double>(),
                                sample["omega_body"][1].get<double>(),
                                sample["omega_body"][2].get<double>());
    }
    r.kinetic_energy = doc["kinetic_energy"].get<double>();
    r.momentum = doc["angular_momentum_norm"].get<double>();
    return r;
  }();
  return data;
}

struct TumblingRun {
  double omega_error = 0.0;     // max over the samples up to `duration` of |ω_body - reference|
  double kinetic_drift = 0.0;   // max |T - T₀| / T₀
  double momentum_drift = 0.0;  // max ||L| - |L₀|| / |L₀|
};

TumblingRun run_tumbling(const std::string& integrator, double h, double duration) {
  SceneOverrides overrides;
  overrides.time_step = h;
  overrides.duration = duration;
  overrides.assignments = {"integrator=" + integrator};
  const Scene scene = testing::scene_from_json(json::parse(R"({
    "gravity": [0, 0, 0],
    "bodies": [{"name": "plate", "shape": {"type": "box", "size": [0.2, 0.1, 0.01]}, "mass": 1,
                "inertia": [1, 2, 3], "angular_velocity": [0.02, 4, 0.02]}]})"),
                                               overrides);
  Simulation sim(scene.world);
  const Reference& ref = reference();
  TumblingRun run;
  size_t sample = 0;
  for (long n = 0; n <= scene.steps; ++n) {
    if (n > 0) {
      EXPECT_TRUE(sim.step().newton.converged) << "step " << n;
    }
    const RigidBody& body = sim.world().bodies[0];
    const EnergyReport e = sim.energies();
    run.kinetic_drift =
        std::max(run.kinetic_drift, std::abs(e.kinetic - ref.kinetic_energy) / ref.kinetic_energy);
    run.momentum_drift = std::max(
        run.momentum_drift, std::abs(e.angular_momentum.norm() - ref.momentum) / ref.momentum);
    const double t = static_cast<double>(n) * h;
    if (sample < ref.time.size() && std::abs(t - ref.time[sample]) < 1e-9) {
      const Eigen::Vector3d omega_body = body.R0.transpose() * body.angular_velocity;
      run.omega_error = std::max(run.omega_error, (omega_body - ref.omega_body[sample]).norm());
      ++sample;
    }
  }
  EXPECT_EQ(sample, static_cast<size_t>(std::lround(duration / 0.1)) + 1);
  return run;
}

// At h = 1e-3 over 10 s, through the flips: ω within 1e-3 rad/s of the reference, kinetic
// energy and |L| within 1e-4.
TEST(Trapezoidal, TorqueFreeTumblingFollowsTheReferenceThroughTheFlips) {
  const TumblingRun run = run_tumbling("trapezoidal", 1e-3, 10.0);
  std::printf(
      "trapezoidal, h = 1e-3, 10 s: |ω - ω_ref| <= %.3g rad/s, T drift %.3g, |L| drift %.3g\n",
      run.omega_error, run.kinetic_drift, run.momentum_drift);
  EXPECT_LT(run.omega_error, 1e-3);  // measured 2.8e-4
  EXPECT_LT(run.kinetic_drift, 1e-4);
  EXPECT_LT(run.momentum_drift, 1e-4);
}

// Order of accuracy: least-squares slope of log(error) against log(h), error the largest
// deviation of ω from the reference over the first second (long before the first flip, whose
// timing error would saturate the comparison for implicit Euler's larger steps).
double measured_order(const std::string& integrator, const std::vector<double>& steps,
                      double duration) {
  std::vector<double> x, y;
  std::printf("%s errors:", integrator.c_str());
  for (double h : steps) {
    const TumblingRun run = run_tumbling(integrator, h, duration);
    std::printf(" h=%g: %.4g", h, run.omega_error);
    x.push_back(std::log(h));
    y.push_back(std::log(run.omega_error));
  }
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (size_t i = 0; i < x.size(); ++i) mx += x[i] / n, my += y[i] / n;
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < x.size(); ++i)
    sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  std::printf("; order %.3f\n", sxy / sxx);
  return sxy / sxx;
}

TEST(Trapezoidal, OrderOfAccuracyIsTwoAndImplicitEulersIsOne) {
  EXPECT_NEAR(measured_order("trapezoidal", {0.01, 0.005, 0.0025, 0.00125}, 1.0), 2.0, 0.15);
  EXPECT_NEAR(measured_order("implicit_euler", {0.0025, 0.00125, 0.000625, 0.0003125}, 1.0), 1.0,
              0.15);
}

std::vector<double> kinetic_history(const std::string& integrator, long steps) {
  SceneOverrides overrides;
  overrides.steps = steps;
  overrides.assignments = {"integrator=" + integrator};
  const Scene scene = testing::scene_from_json(json::parse(R"({
    "time_step": 0.01, "gravity": [0, 0, 0],
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1,
                "angular_velocity": [1, 2, 3]}]})"),
                                               overrides);
  Simulation sim(scene.world);
  std::vector<double> kinetic{sim.energies().kinetic};
  for (long n = 0; n < steps; ++n) {
    EXPECT_TRUE(sim.step().newton.converged) << n;
    kinetic.push_back(sim.energies().kinetic);
  }
  return kinetic;
}

// MuJoCo's free-body case (box 0.1 x 0.2 x 0.3 m, 1 kg, ω = (1, 2, 3) rad/s, h = 0.01): implicit
// Euler loses energy at every step (45% kept after 500 steps; the tangent prediction of issue 3
// kept 71%, but with the gyroscopic term halved), the trapezoidal rule keeps at least 99%, and
// over 20,000 steps its energy oscillates without drift.
TEST(Trapezoidal, MujocoFreeBoxKeepsItsEnergyWithoutDrift) {
  const std::vector<double> euler = kinetic_history("implicit_euler", 500);
  for (size_t n = 1; n < euler.size(); ++n) EXPECT_LE(euler[n], euler[n - 1] * (1 + 1e-12));
  EXPECT_LT(euler.back() / euler.front(), 0.6);
  const std::vector<double> kinetic = kinetic_history("trapezoidal", 20000);
  const double kept = kinetic[500] / kinetic.front();
  double largest = 0.0;
  for (double k : kinetic) largest = std::max(largest, std::abs(k / kinetic.front() - 1.0));
  // Drift: mean over the last 2,000 steps against the mean over the first 2,000.
  double first = 0.0, last = 0.0;
  for (size_t n = 0; n < 2000; ++n) {
    first += kinetic[n] / 2000.0;
    last += kinetic[kinetic.size() - 1 - n] / 2000.0;
  }
  const double drift = (last - first) / kinetic.front();
  std::printf(
      "500 steps: implicit Euler keeps %.4f, trapezoidal %.7f; 20,000 steps: largest "
      "deviation %.3g, drift %.3g\n",
      euler.back() / euler.front(), kept, largest, drift);
  EXPECT_GE(kept, 0.99);
  EXPECT_LT(largest, 1e-4);
  EXPECT_LT(std::abs(drift), 1e-6);
}

}  // namespace
}  // namespace tumble

namespace tumble {
namespace {

struct EnergyRun {
  double initial = 0.0;
  double scale = 0.0;           // max(|E₀|, largest kinetic energy)
  double largest_gain = 0.0;    // max (E - E₀) / scale
  double largest_change = 0.0;  // max |E - E₀| / scale
  double drift = 0.0;           // (mean over the last tenth - mean over the first tenth) / scale
  double max_joint_error = 0.0;
  double largest_step_rise = 0.0;  // max (E_n - E_{n-1}) / scale
  double min_gap = INFINITY;       // over every step, m
  int nonconverged = 0;            // steps whose Newton solve did not converge
  bool converged() const { return nonconverged == 0; }
};

EnergyRun run_energy(Simulation& sim, long steps) {
  std::vector<double> total{sim.energies().total()};
  double largest_kinetic = sim.energies().kinetic;
  EnergyRun run;
  for (long n = 0; n < steps; ++n) {
    if (!sim.step().newton.converged) ++run.nonconverged;
    const EnergyReport e = sim.energies();
    total.push_back(e.total());
    largest_kinetic = std::max(largest_kinetic, e.kinetic);
    run.max_joint_error = std::max(run.max_joint_error, e.joint_error);
    run.min_gap = std::min(run.min_gap, e.min_gap);
  }
  run.initial = total.front();
  run.scale = std::max(std::abs(run.initial), largest_kinetic);
  const size_t window = total.size() / 10;
  double first = 0.0, last = 0.0;
  for (size_t n = 0; n < total.size(); ++n) {
    run.largest_gain = std::max(run.largest_gain, (total[n] - run.initial) / run.scale);
    run.largest_change = std::max(run.largest_change, std::abs(total[n] - run.initial) / run.scale);
    if (n > 0)
      run.largest_step_rise =
          std::max(run.largest_step_rise, (total[n] - total[n - 1]) / run.scale);
    if (n < window) first += total[n] / static_cast<double>(window);
    if (n >= total.size() - window) last += total[n] / static_cast<double>(window);
  }
  run.drift = (last - first) / run.scale;
  return run;
}

Scene scene_with(const std::string& path, const std::string& integrator) {
  SceneOverrides overrides;
  overrides.assignments = {"integrator=" + integrator};
  return load_scene(path, overrides);
}

// An undamped spring attached at the centre of mass of a tumbling box (no gravity): a central
// force plus torque-free rotation, both integrable, so a symmetric method's energy error stays
// bounded. 10^5 steps at h = 0.01 (1000 s, about 1,600 radial oscillations).
TEST(Trapezoidal, SpringEnergyOscillatesWithoutDriftOver100000Steps) {
  SceneOverrides overrides;
  overrides.steps = 100000;
  overrides.assignments = {"integrator=trapezoidal"};
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.01, "gravity": [0, 0, 0],
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1,
                "position": [0.5, 0, 0], "velocity": [0, 1.5, 0.3],
                "angular_velocity": [1, 2, 3]}],
    "springs": [{"body_a": "box", "point_a": [0, 0, 0], "body_b": "world", "point_b": [0, 0, 0],
                 "stiffness": 100, "rest_length": 0.3}]})"),
                                          overrides)
                     .world);
  const EnergyRun run = run_energy(sim, 100000);
  std::printf("spring, trapezoidal, 1e5 steps: largest |E - E0| %.3g, drift %.3g (of %.4g J)\n",
              run.largest_change, run.drift, run.scale);
  EXPECT_TRUE(run.converged());
  // The energy error of a second-order method oscillates with amplitude O((hω)²), ω = √(k/m) =
  // 10 rad/s here; the drift is what must vanish.
  EXPECT_LT(run.largest_change, 1e-2);
  EXPECT_LT(std::abs(run.drift), 1e-5);
}

// A damped spring along x, starting moving (m = 1, k = 100, c = 2, rest length 0.3, from
// x = 0.5 with v = 1 m/s; no gravity): m ẍ = -k (x - L) - c ẋ has the closed form
// x = L + e^{-γt} (A cos ω_d t + B sin ω_d t). The largest error over 1 s shrinks as h² for the
// trapezoidal rule (the damper's force is in the first explicit half step too) and as h for
// implicit Euler.
double damped_spring_error(const std::string& integrator, double h) {
  SceneOverrides overrides;
  overrides.time_step = h;
  overrides.duration = 1.0;
  overrides.assignments = {"integrator=" + integrator};
  const Scene scene = testing::scene_from_json(json::parse(R"({
    "gravity": [0, 0, 0],
    "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.05}, "mass": 1,
                "position": [0.5, 0, 0], "velocity": [1, 0, 0]}],
    "springs": [{"body_a": "ball", "point_a": [0, 0, 0], "body_b": "world", "point_b": [0, 0, 0],
                 "stiffness": 100, "rest_length": 0.3, "damping": 2}]})"),
                                               overrides);
  Simulation sim(scene.world);
  const double gamma = 1.0, omega_d = std::sqrt(100.0 - gamma * gamma);
  const double A = 0.2, B = (1.0 + gamma * A) / omega_d;
  double error = 0.0;
  for (long n = 1; n <= scene.steps; ++n) {
    EXPECT_TRUE(sim.step().newton.converged);
    const double t = static_cast<double>(n) * h;
    const double exact =
        0.3 + std::exp(-gamma * t) * (A * std::cos(omega_d * t) + B * std::sin(omega_d * t));
    error = std::max(error, std::abs(sim.world().bodies[0].position.x() - exact));
  }
  return error;
}

TEST(Trapezoidal, DampedSpringIsSecondOrderFromAMovingStart) {
  for (const std::string integrator : {"trapezoidal", "implicit_euler"}) {
    const double coarse = damped_spring_error(integrator, 0.0025);
    const double fine = damped_spring_error(integrator, 0.00125);
    const double order = std::log2(coarse / fine);
    std::printf("damped spring, %s: errors %.3g, %.3g; order %.3f\n", integrator.c_str(), coarse,
                fine, order);
    EXPECT_NEAR(order, integrator == "trapezoidal" ? 2.0 : 1.0, 0.15) << integrator;
  }
}

// A joint is conservative too: the 1 m pendulum (ball joint to the world) over 10^5 steps of
// h = 0.001, and the chaotic double pendulum over 2 x 10^4 (its energy error is not protected by
// integrability, but stays small and shows no trend beyond it).
TEST(Trapezoidal, JointEnergyOscillatesWithoutDrift) {
  Simulation pendulum(
      scene_with(std::string(TUMBLE_SCENES_DIR) + "/pendulum.json", "trapezoidal").world);
  const EnergyRun single = run_energy(pendulum, 100000);
  Simulation double_pendulum(
      scene_with(std::string(TUMBLE_SCENES_DIR) + "/double_pendulum.json", "trapezoidal").world);
  const EnergyRun chaotic = run_energy(double_pendulum, 20000);
  std::printf(
      "pendulum, 1e5 steps: largest |E - E0| %.3g, drift %.3g, joint error %.2g\n"
      "double pendulum, 2e4 steps: largest |E - E0| %.3g, drift %.3g, joint error %.2g\n",
      single.largest_change, single.drift, single.max_joint_error, chaotic.largest_change,
      chaotic.drift, chaotic.max_joint_error);
  EXPECT_TRUE(single.converged());
  EXPECT_LT(single.largest_change, 1e-6);
  EXPECT_LT(std::abs(single.drift), 1e-7);
  EXPECT_TRUE(chaotic.converged());
  EXPECT_LT(chaotic.largest_change, 1e-3);
  EXPECT_LT(std::abs(chaotic.drift), 1e-4);
  EXPECT_LT(chaotic.max_joint_error, 1e-10);
  EXPECT_LT(single.max_joint_error, 1e-10);
}

// Passive contact scenes (resting, sliding with friction, rolling, stacks, a mass ratio of 1000
// and an impact): neither integrator gains energy over E₀, every gap stays positive and the
// scenes at rest stay where they are. Implicit Euler, whose minimised incremental potential makes
// E fall at every step (E(q') + ½|v' - v|²_M <= E(q) for a passive system), never rises from one
// step to the next beyond rounding. The trapezoidal rule exchanges energy with the barrier, whose
// contact acts in its implicit half only: E rises from one step to the next after a loss (by at
// most 9.6e-5 of the energy scale on these scenes, 1.5e-2 after the dropped box's impacts; a
// method property, not a gain over E₀), bounded at about 3 times those figures.
constexpr double kTrapezoidalStepRise = 3e-4;
constexpr double kTrapezoidalImpactStepRise = 0.05;
class PassiveContact : public ::testing::TestWithParam<std::string> {};

TEST_P(PassiveContact, NeitherIntegratorGainsEnergy) {
  for (const std::string integrator : {"implicit_euler", "trapezoidal"}) {
    Scene scene = scene_with(std::string(TUMBLE_SCENES_DIR) + "/" + GetParam(), integrator);
    const long steps = std::min(scene.steps, 300L);
    Simulation sim(scene.world);
    const EnergyRun run = run_energy(sim, steps);
    std::printf("%s, %s, %ld steps: largest gain %.3g, step rise %.3g, change %.3g, min gap %.3g\n",
                GetParam().c_str(), integrator.c_str(), steps, run.largest_gain,
                run.largest_step_rise, run.largest_change, run.min_gap);
    EXPECT_TRUE(run.converged()) << integrator;
    EXPECT_LE(run.largest_gain, 1e-12) << integrator;
    EXPECT_LE(run.largest_step_rise, integrator == "trapezoidal" ? kTrapezoidalStepRise : 1e-12)
        << integrator;
    EXPECT_GT(run.min_gap, 0.0) << integrator;
    const bool at_rest = GetParam() == "box_on_ground.json" || GetParam() == "incline_block.json" ||
                         GetParam() == "tower_10.json" || GetParam() == "mass_ratio_stack.json";
    for (size_t i = 0; at_rest && i < scene.world.bodies.size(); ++i) {
      const double moved = (sim.world().bodies[i].position - scene.world.bodies[i].position).norm();
      EXPECT_LT(moved, 1e-3) << integrator << ": " << scene.world.bodies[i].name << " moved";
    }
    // The box rests on its four bottom corners under both integrators.
    if (GetParam() == "box_on_ground.json") {
      EXPECT_EQ(sim.energies().contacts, 4) << integrator;
    }
    if (GetParam() == "bullet_wall.json") {
      const RigidBody& bullet = sim.world().bodies[1];
      std::printf("bullet, %s: x = %.5f m, v = (%.3g, %.3g, %.3g) m/s, %d contacts\n",
                  integrator.c_str(), bullet.position.x(), bullet.velocity.x(), bullet.velocity.y(),
                  bullet.velocity.z(), sim.energies().contacts);
      // On the near side of the wall (face at x = 0.995, radius 5 mm) under both. Implicit Euler
      // stops it there (measured |v| 4.2e-3 m/s of 50); the trapezoidal rule, whose barrier acts
      // in its implicit half only, sends it back with 6.8 % of its kinetic energy (13 m/s).
      EXPECT_LT(bullet.position.x(), 1.0 - 0.005 - 0.005) << integrator;
      const double kept = bullet.velocity.squaredNorm() / (50.0 * 50.0);
      EXPECT_LT(kept, integrator == "trapezoidal" ? 0.2 : 2e-8) << integrator;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, PassiveContact,
                         ::testing::Values("box_on_ground.json", "incline_block.json",
                                           "rolling_sphere.json", "tower_10.json",
                                           "mass_ratio_stack.json", "bullet_wall.json"));

// A box dropped from 0.4 m onto the ground, spinning: it bounces and settles.
TEST(Trapezoidal, DroppedBoxGainsNoEnergyOnImpact) {
  for (const std::string integrator : {"implicit_euler", "trapezoidal"}) {
    SceneOverrides overrides;
    overrides.assignments = {"integrator=" + integrator};
    Simulation sim(testing::scene_from_json(json::parse(R"({
      "time_step": 0.01, "steps": 150, "ground": {},
      "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.2, 0.3, 0.1]}, "mass": 2,
                  "position": [0, 0, 0.4], "orientation": {"axis": [1, 2, 0], "angle": 0.4},
                  "angular_velocity": [1, -2, 0.5]}]})"),
                                            overrides)
                       .world);
    const EnergyRun run = run_energy(sim, 150);
    std::printf(
        "dropped box, %s: largest gain %.3g, step rise %.3g, min gap %.3g, %d of 150 steps "
        "not converged\n",
        integrator.c_str(), run.largest_gain, run.largest_step_rise, run.min_gap, run.nonconverged);
    // Both converge at every step since the barrier acts on the true geometry (issue 11; before,
    // the trapezoidal rule's impacts ended 5 steps at contact.max_solves).
    EXPECT_TRUE(run.converged()) << integrator;
    EXPECT_LE(run.largest_gain, 1e-12) << integrator;
    EXPECT_LE(run.largest_step_rise,
              integrator == "trapezoidal" ? kTrapezoidalImpactStepRise : 1e-12)
        << integrator;
    EXPECT_GT(run.min_gap, 0.0) << integrator;
    // It has settled on the ground, its lowest point within the barrier's reach: at rest under
    // implicit Euler; under the trapezoidal rule, which does not damp it, still vibrating with a
    // kinetic energy of 2e-7 of the energy scale (bound 1e-6).
    if (integrator == "implicit_euler")
      EXPECT_LT(sim.world().bodies[0].velocity.norm(), 1e-3);
    else
      EXPECT_LT(sim.energies().kinetic, 1e-6 * run.scale);
    EXPECT_LT(sim.energies().min_gap, 1e-3) << integrator;
  }
}

}  // namespace
}  // namespace tumble

namespace tumble {
namespace {

// BDF2 (sim/integrator.hpp): order 2 against the 30-digit reference over the first second, and
// the error at h = 1e-3 through the first flip (6 s). Over the full 10 s the second flip comes
// late: BDF2 is not symmetric, so |L| and T drift at O(h²) (4.9e-6 and 4.4e-6 at h = 1e-3, 1.3e-6
// at h/2), and near the separatrix the time between flips is sensitive to them (the printed
// figure; the trapezoidal rule, symmetric, keeps them within 1.1e-7).
TEST(Bdf2, OrderOfAccuracyIsTwoThroughTheFirstFlip) {
  EXPECT_NEAR(measured_order("bdf2", {0.005, 0.0025, 0.00125, 0.000625}, 1.0), 2.0, 0.15);
  const TumblingRun first_flip = run_tumbling("bdf2", 1e-3, 6.0);
  const TumblingRun full = run_tumbling("bdf2", 1e-3, 10.0);
  std::printf(
      "bdf2, h = 1e-3: |ω - ω_ref| <= %.3g rad/s over 6 s, %.3g over 10 s; T drift %.3g, |L| "
      "drift %.3g\n",
      first_flip.omega_error, full.omega_error, full.kinetic_drift, full.momentum_drift);
  EXPECT_LT(first_flip.omega_error, 1e-3);  // measured 5.3e-4
  EXPECT_LT(full.kinetic_drift, 1e-5);
  EXPECT_LT(full.momentum_drift, 1e-5);
}

// Spin rate lost per step by an isotropic free body under BDF2, measured over 10^4 steps from the
// 100th on, at h|ω| = φ.
double bdf2_spin_loss(double phi, double* total_loss) {
  const double h = 1e-3, rate = phi / h;
  Scene scene = testing::scene_from_json(json::parse(R"({
    "time_step": 0.001, "gravity": [0, 0, 0], "integrator": "bdf2",
    "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.2}, "density": 500,
                "orientation": {"axis": [1, 1, 0], "angle": 0.7},
                "angular_velocity": [0, 0.6, 0.8]}]})"));
  scene.world.bodies[0].angular_velocity *= rate;
  Simulation sim(scene.world);
  const double initial = sim.world().bodies[0].angular_velocity.norm();
  double at_100 = 0.0;
  for (int n = 1; n <= 10000; ++n) {
    EXPECT_TRUE(sim.step().newton.converged) << n;
    if (n == 100) at_100 = sim.world().bodies[0].angular_velocity.norm();
  }
  const double final_rate = sim.world().bodies[0].angular_velocity.norm();
  *total_loss = 1.0 - final_rate / initial;
  return (at_100 - final_rate) / at_100 / 9900.0;
}

// Implicit Euler loses φ² of the rate per step (θ = φ - φ³); BDF2 loses O(φ⁴): measured 0.50 φ⁴.
TEST(Bdf2, IsotropicSpinDecaysAtFourthOrder) {
  double loss = 0.0, loss_2 = 0.0;
  const double rate = bdf2_spin_loss(0.01, &loss);
  const double rate_2 = bdf2_spin_loss(0.02, &loss_2);
  const double order = std::log2(rate_2 / rate);
  std::printf(
      "bdf2, isotropic spin: h|ω| = 0.01 loses %.3g over 1e4 steps (%.3g = %.2f φ⁴ per step); "
      "h|ω| = 0.02: %.3g per step; order %.2f in h|ω|\n",
      loss, rate, rate / 1e-8, rate_2, order);
  EXPECT_LT(loss, 1e-3);
  EXPECT_GT(rate, 0.0);  // dissipative, not growing
  EXPECT_NEAR(order, 4.0, 0.3);
}

TEST(Bdf2, MujocoFreeBoxKeepsItsEnergy) {
  const std::vector<double> kinetic = kinetic_history("bdf2", 500);
  const double kept = kinetic.back() / kinetic.front();
  std::printf("MuJoCo's free box, bdf2, 500 steps: keeps %.5f of its kinetic energy\n", kept);
  EXPECT_GE(kept, 0.99);
  EXPECT_LE(kept, 1.0 + 1e-9);
}

TEST(Bdf2, DampedSpringIsSecondOrderFromAMovingStart) {
  const double coarse = damped_spring_error("bdf2", 0.0025);
  const double fine = damped_spring_error("bdf2", 0.00125);
  const double order = std::log2(coarse / fine);
  std::printf("damped spring, bdf2: errors %.3g, %.3g; order %.3f\n", coarse, fine, order);
  EXPECT_NEAR(order, 2.0, 0.15);
}

// Undamped pendulum (10^5 steps, h = 1e-3) and double pendulum (h = 1e-3, 100 s): the energy
// never exceeds its initial value by more than 1e-6 of the energy scale, and loses at most 1 %.
TEST(Bdf2, PendulumEnergyNeverRisesAndLosesLittle) {
  for (const char* name : {"pendulum.json", "double_pendulum.json"}) {
    SceneOverrides overrides;
    overrides.time_step = 1e-3;
    overrides.assignments = {"integrator=bdf2"};
    Simulation sim(load_scene(std::string(TUMBLE_SCENES_DIR) + "/" + name, overrides).world);
    const EnergyRun run = run_energy(sim, 100000);
    double loss = 0.0;
    const double final_energy = sim.energies().total();
    loss = (run.initial - final_energy) / run.scale;
    std::printf(
        "%s, bdf2, h = 1e-3, 1e5 steps: largest gain %.3g, loss %.3g of the energy scale, joint "
        "error %.2g\n",
        name, run.largest_gain, loss, run.max_joint_error);
    EXPECT_TRUE(run.converged()) << name;
    EXPECT_LT(run.largest_gain, 1e-6) << name;
    EXPECT_LT(loss, 0.01) << name;
    EXPECT_LT(run.max_joint_error, 1e-8) << name;
  }
}

// A sphere rolling from rest down an incline given as the ground plane, tan θ = slope, h, 1 s:
// the distance travelled against (5/7) g sin θ t²/2 (rolling, μ = 0.9); a box of the same half
// size against g (sin θ - μ cos θ) t²/2 (sliding, μ = slope/2), and sticking (μ = slope + 0.01).
json incline_scene(const std::string& shape, double size, double slope, double mu, double h,
                   double duration) {
  const double theta = std::atan(slope);
  const Eigen::Vector3d normal(-std::sin(theta), 0, std::cos(theta));
  const double gap = 2e-5;
  const json body_shape = shape == "sphere"
                              ? json{{"type", "sphere"}, {"radius", size}}
                              : json{{"type", "box"}, {"size", {2 * size, 2 * size, 2 * size}}};
  const Eigen::Vector3d position = (size + gap) * normal;
  json body = {{"name", "body"},
               {"shape", body_shape},
               {"density", 1000},
               {"material", "m"},
               {"position", {position.x(), position.y(), position.z()}}};
  if (shape == "box") body["orientation"] = {{"axis", {0, 1, 0}}, {"angle", -theta}};
  return {{"time_step", h},
          {"duration", duration},
          {"integrator", "bdf2"},
          {"materials", {{"m", {{"friction", mu}}}}},
          {"ground", {{"normal", {normal.x(), normal.y(), normal.z()}}, {"material", "m"}}},
          {"bodies", {body}}};
}

double distance_down_slope(const json& scene_json, double slope) {
  const Scene scene = testing::scene_from_json(scene_json);
  Simulation sim(scene.world);
  const Eigen::Vector3d start = sim.world().bodies[0].position;
  for (long n = 1; n <= scene.steps; ++n) {
    const StepReport report = sim.step();
    EXPECT_TRUE(report.newton.converged) << "step " << n;
    EXPECT_GT(sim.energies().min_gap, 0.0) << "step " << n;
    if (::testing::Test::HasFailure()) break;
  }
  const double theta = std::atan(slope);
  const Eigen::Vector3d down = -Eigen::Vector3d(std::cos(theta), 0, std::sin(theta));
  return (sim.world().bodies[0].position - start).dot(down);
}

TEST(Bdf2, SphereRollsSlidesAndSticksOnAnIncline) {
  double worst_rolling = 0.0, worst_sliding = 0.0, worst_stuck = 0.0;
  for (double radius : {0.1, 0.25})
    for (double slope : {0.3, 0.5})
      for (double h : {0.001, 0.005}) {
        const double g_sin = 9.81 * std::sin(std::atan(slope));
        const double rolled =
            distance_down_slope(incline_scene("sphere", radius, slope, 0.9, h, 1.0), slope);
        const double rolling_error = rolled / (5.0 / 7.0 * g_sin * 0.5) - 1.0;
        const double mu = 0.5 * slope;
        const double slid =
            distance_down_slope(incline_scene("box", radius, slope, mu, h, 1.0), slope);
        const double sliding_expected =
            0.5 * 9.81 * (std::sin(std::atan(slope)) - mu * std::cos(std::atan(slope)));
        const double sliding_error = slid / sliding_expected - 1.0;
        std::printf("bdf2 incline r = %g, tan θ = %g, h = %g: rolling %+.3f %%, sliding %+.3f %%\n",
                    radius, slope, h, 100 * rolling_error, 100 * sliding_error);
        worst_rolling = std::max(worst_rolling, std::abs(rolling_error));
        worst_sliding = std::max(worst_sliding, std::abs(sliding_error));
        EXPECT_LT(std::abs(rolling_error), 0.005) << radius << " " << slope << " " << h;
        EXPECT_LT(std::abs(sliding_error), 0.01) << radius << " " << slope << " " << h;
      }
  for (double slope : {0.3, 0.5}) {
    const double stuck =
        distance_down_slope(incline_scene("box", 0.1, slope, slope + 0.01, 0.01, 2.0), slope);
    worst_stuck = std::max(worst_stuck, std::abs(stuck));
    EXPECT_LT(std::abs(stuck), 1e-4) << slope;
  }
  std::printf(
      "bdf2 incline: worst rolling error %.3f %%, sliding %.3f %%, sticking box moved %.3g m\n",
      100 * worst_rolling, 100 * worst_sliding, worst_stuck);
}

// Stops are inelastic under BDF2 too: its velocity (x_{t+1} - x̂)/τ would point backwards after
// a stop (sim/integrator.hpp, bdf2_impulses): the door at its hinge limit left at -0.97 rad/s,
// the 50 m/s sphere at the thin wall at -21 m/s, before the step with an impulse was solved again
// by implicit Euler.
TEST(Bdf2, StopsDoNotBounce) {
  SceneOverrides overrides;
  overrides.assignments = {"integrator=bdf2"};
  {
    Simulation door(
        load_scene(std::string(TUMBLE_SCENES_DIR) + "/door_limit.json", overrides).world);
    double slowest = 0.0;
    int restarts = 0;
    for (int n = 0; n < 100; ++n) {
      const StepReport report = door.step();
      EXPECT_TRUE(report.newton.converged) << "step " << n;
      restarts += report.bdf2_restarts;
      slowest = std::min(slowest, door.world().bodies[0].angular_velocity.z());
    }
    std::printf("bdf2 door: %d steps solved again, slowest ω_z %.3g rad/s, final %.3g rad/s\n",
                restarts, slowest, door.world().bodies[0].angular_velocity.z());
    EXPECT_GT(restarts, 0);
    EXPECT_GT(slowest, -1e-2);
    EXPECT_LT(std::abs(door.world().bodies[0].angular_velocity.z()), 1e-2);
  }
  {
    Simulation wall(
        load_scene(std::string(TUMBLE_SCENES_DIR) + "/bullet_wall.json", overrides).world);
    double slowest = 0.0;
    for (int n = 0; n < 20; ++n) {
      wall.step();
      slowest = std::min(slowest, wall.world().bodies[1].velocity.x());
    }
    std::printf("bdf2 bullet: slowest v_x %.3g m/s, final x %.5f m\n", slowest,
                wall.world().bodies[1].position.x());
    EXPECT_GT(slowest, -0.5);  // 1 % of the impact speed
    EXPECT_LT(wall.world().bodies[1].position.x(), 1.0 - 0.005 - 0.01);
  }
}

// The contact and chain scenes that hold under implicit Euler hold under BDF2 (issue 12): the
// 1000:1 stack and the box on the ground keep every body within 1 mm of its start, the 50-link
// chain converges at every step at h = 1/60 (no explicit half to lack a solution), every step
// converged with every gap positive. (Tower and pyramid: Contact.TowerOfTenBoxesStands and
// Contact.PyramidOfFiftyFiveBoxesStands run them under the default integrator, BDF2.)
// Issue 12: a box dropped on a corner converges at every step under BDF2 and comes to rest. Boxes
// of random sizes (0.05-0.3 m per side) and densities (300-3000 kg/m³), turned at random (a
// corner or an edge lands first), spinning at up to 3 rad/s, dropped from 0.3 m at h = 1/60;
// 3 s, four seeds.
TEST(Bdf2, BoxDroppedOnACornerConvergesAndComesToRest) {
  std::mt19937_64 random(12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int seed = 0; seed < 4; ++seed) {
    const Eigen::Vector3d size(0.05 + 0.25 * unit(random), 0.05 + 0.25 * unit(random),
                               0.05 + 0.25 * unit(random));
    const Eigen::Vector3d turn =
        Eigen::Vector3d(unit(random), unit(random), unit(random)) - 0.5 * Eigen::Vector3d::Ones();
    const Eigen::Vector3d rotation = (0.3 + 2.5 * unit(random)) * turn.normalized();
    const Eigen::Vector3d spin = 6.0 * (Eigen::Vector3d(unit(random), unit(random), unit(random)) -
                                        0.5 * Eigen::Vector3d::Ones());
    const double density = 300.0 + 2700.0 * unit(random);
    const json scene = {
        {"time_step", 1.0 / 60.0},
        {"duration", 3.0},
        {"ground", json::object()},
        {"bodies",
         {{{"name", "box"},
           {"shape", {{"type", "box"}, {"size", {size.x(), size.y(), size.z()}}}},
           {"density", density},
           {"position", {0.0, 0.0, 0.3 + 0.5 * size.norm()}},
           {"orientation", {{"rotation_vector", {rotation.x(), rotation.y(), rotation.z()}}}},
           {"angular_velocity", {spin.x(), spin.y(), spin.z()}}}}}};
    Scene loaded = testing::scene_from_json(scene);
    ASSERT_EQ(loaded.world.settings.integrator, Integrator::bdf2);
    Simulation sim(std::move(loaded.world));
    const double initial = sim.energies().total();
    double peak = 0.0, min_gap = 1e9, highest = -1e300;
    int nonconverged = 0;
    for (long n = 0; n < loaded.steps; ++n) {
      nonconverged += sim.step().newton.converged ? 0 : 1;
      const EnergyReport e = sim.energies();
      peak = std::max(peak, e.kinetic);
      min_gap = std::min(min_gap, e.min_gap);
      highest = std::max(highest, e.total() - initial);
    }
    const double last = sim.energies().kinetic;
    std::printf(
        "box %.3f x %.3f x %.3f m on a corner, BDF2: %d of %ld steps not converged, min "
        "gap %.3g m, energy at most %.3g J above its start (%.2g of it), kinetic energy at 3 s "
        "%.3g of its peak\n",
        size.x(), size.y(), size.z(), nonconverged, loaded.steps, min_gap, highest,
        highest / initial, last / peak);
    EXPECT_EQ(nonconverged, 0) << "seed " << seed;
    EXPECT_GT(min_gap, 0.0) << "seed " << seed;
    // BDF2 is not monotone: its energy rises in the first two or three steps of the free flight,
    // after the synthesised starting history (docs/integrators.md, "Starter"), by 1.3e-7 to
    // 4.4e-6 of the initial energy (measured; the energy above the ground at rest to within the
    // resting box's own), and never above that at the impacts.
    EXPECT_LE(highest, 3e-5 * std::abs(initial)) << "seed " << seed;
    EXPECT_LT(last, 1e-4 * peak) << "seed " << seed;
  }
}

// A first step in which a body lands is an impulse (bdf2_impulses): BDF2's starter trial step
// shows it, so the step is solved once more, by implicit Euler, and not also by BDF2 first (which
// an impulse would send back to implicit Euler anyway). A frictionless box dropped from 0.5 m
// lands within a step of 0.4 s; each stage is one Newton solve (no friction to lag again).
TEST(Bdf2, FirstStepThatLandsIsSolvedByTheTrialAndImplicitEulerOnly) {
  auto scene_with = [](const char* integrator) {
    const json scene = {{"time_step", 0.4},
                        {"steps", 1},
                        {"integrator", integrator},
                        {"materials", {{"ice", {{"friction", 0.0}}}}},
                        {"ground", {{"material", "ice"}}},
                        {"bodies",
                         {{{"name", "box"},
                           {"shape", {{"type", "box"}, {"size", {0.2, 0.2, 0.2}}}},
                           {"material", "ice"},
                           {"position", {0.0, 0.0, 0.6}},
                           {"orientation", {{"rotation_vector", {0.0, 0.0, 0.3}}}}}}}};
    return testing::scene_from_json(scene).world;
  };
  Simulation bdf2(scene_with("bdf2")), euler(scene_with("implicit_euler"));
  const StepReport report = bdf2.step();
  ASSERT_TRUE(report.newton.converged);
  ASSERT_TRUE(euler.step().newton.converged);
  const Eigen::Vector3d x = bdf2.world().bodies[0].position;
  const Eigen::Vector3d v = bdf2.world().bodies[0].velocity;
  std::printf(
      "landing in BDF2's first step: %d solves, %d bdf2 restarts, z %.9f m (implicit "
      "Euler %.9f), v_z %.6f m/s\n",
      report.solves, report.bdf2_restarts, x.z(), euler.world().bodies[0].position.z(), v.z());
  EXPECT_GT(report.bdf2_restarts, 0);
  EXPECT_EQ(report.solves, 2);  // the trial and implicit Euler's
  EXPECT_LT((x - euler.world().bodies[0].position).norm(), 1e-12);
  EXPECT_LT((v - euler.world().bodies[0].velocity).norm(), 1e-10);
  EXPECT_LT(x.z(), 0.2);  // it landed: the box's centre is within reach of the ground
}

TEST(Bdf2, ShippedStacksAndChainHold) {
  for (const char* name :
       {"mass_ratio_stack.json", "box_on_ground.json", "hanging_chain_50.json"}) {
    SceneOverrides overrides;
    overrides.assignments = {"integrator=bdf2"};
    const bool chain = std::string(name) == "hanging_chain_50.json";
    if (chain) overrides.time_step = 1.0 / 60.0;
    Simulation sim(load_scene(std::string(TUMBLE_SCENES_DIR) + "/" + name, overrides).world);
    std::vector<Eigen::Vector3d> start;
    for (const RigidBody& body : sim.world().bodies) start.push_back(body.position);
    int nonconverged = 0;
    double min_gap = 1e300;
    const long steps = chain ? 120 : 300;
    for (long n = 0; n < steps; ++n) {
      nonconverged += sim.step().newton.converged ? 0 : 1;
      min_gap = std::min(min_gap, sim.energies().min_gap);
    }
    double moved = 0.0;
    for (size_t i = 0; i < start.size(); ++i)
      moved = std::max(moved, (sim.world().bodies[i].position - start[i]).norm());
    std::printf("bdf2 %s: %d of %ld steps not converged, min gap %.3g m, largest move %.3g m\n",
                name, nonconverged, steps, min_gap, moved);
    EXPECT_EQ(nonconverged, 0) << name;
    EXPECT_GT(min_gap, 0.0) << name;
    if (!chain) {
      EXPECT_LT(moved, 1e-3) << name;
    }
  }
}

}  // namespace
}  // namespace tumble
