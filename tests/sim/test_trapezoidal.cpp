// The trapezoidal integrator (sim/integrator.hpp, docs/integrators.md) and the energy behaviour
// of both integrators: the torque-free body on its intermediate axis against 30-digit reference
// data, order of accuracy, MuJoCo's free-body case, long undamped spring runs, and passive
// contact and joint scenes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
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
  const Eigen::Vector3d omega_half = explicit_half_step_angular_velocity(R, R_half, J, torque, tau);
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

// For an isotropic free body the trapezoidal rule is exact: the half step's ω_½ is the velocity
// from which the backward implicit-Euler stage turns by exactly τ|ω| (tan θ = sin φ/(2 - cos φ)
// with θ = τ|ω|, φ = τ|ω_½|, the closed form of test_free_motion.cpp), and so does the forward
// stage: every step turns by exactly h|ω| and keeps ω.
TEST(Trapezoidal, IsotropicFreeBodyTurnsExactly) {
  const Eigen::Vector3d omega(0.0, 3.0, 4.0);
  const double tau = 0.05;
  const Eigen::Matrix3d R = so3::exp(Eigen::Vector3d(0.2, 0.1, -0.4));
  const Eigen::Vector3d half = explicit_half_step_angular_velocity(
      R, so3::exp(tau * omega) * R, 0.2 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(),
      tau);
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

// At h = 1e-3 over 10 s, through the flips: ω within 1% of 4 rad/s of the reference, kinetic
// energy and |L| within 1e-4.
TEST(Trapezoidal, TorqueFreeTumblingFollowsTheReferenceThroughTheFlips) {
  const TumblingRun run = run_tumbling("trapezoidal", 1e-3, 10.0);
  std::printf(
      "trapezoidal, h = 1e-3, 10 s: |ω - ω_ref| <= %.3g rad/s, T drift %.3g, |L| drift %.3g\n",
      run.omega_error, run.kinetic_drift, run.momentum_drift);
  EXPECT_LT(run.omega_error, 0.04);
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
