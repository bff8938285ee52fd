// The implicit-Euler step against closed forms: free fall, the isotropic body's per-step turn,
// and the dissipation of a torque-free asymmetric box.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// Implicit Euler under constant g: v_n = v_0 + n h g, x_n = x_0 + n h v_0 + h² g n(n+1)/2
// (x_{n+1} = x_n + h v_{n+1}).
TEST(FreeMotion, FreeFallMatchesClosedFormOfImplicitEuler) {
  const double h = 0.01;
  const Eigen::Vector3d g(0.3, 0.0, -9.81), x0(1, 2, 3), v0(1, 0, 2);
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.01, "steps": 200, "gravity": [0.3, 0, -9.81], "integrator": "implicit_euler",
    "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.1}, "mass": 2,
                "position": [1, 2, 3], "velocity": [1, 0, 2]}]})"))
                     .world);
  for (int n = 1; n <= 200; ++n) {
    const StepReport report = sim.step();
    ASSERT_TRUE(report.newton.converged);
    const double dn = n;
    const Eigen::Vector3d x = x0 + dn * h * v0 + h * h * g * dn * (dn + 1) / 2;
    const Eigen::Vector3d v = v0 + dn * h * g;
    EXPECT_LT((sim.world().bodies[0].position - x).norm(), 1e-11 * (1 + x.norm())) << n;
    EXPECT_LT((sim.world().bodies[0].velocity - v).norm(), 1e-9 * (1 + v.norm())) << n;
  }
}

// Isotropic J = j I: the rotational incremental potential is -j tr(R Q̃ᵀ)/h² with
// Q̃ = (2I - exp(-h[ω]x)) R_t. Writing R R_tᵀ as a rotation by θ about n = ω/|ω| and φ = h|ω|,
//   tr(R R_tᵀ (2I - exp(-h[ω]x))ᵀ) = 2 (1 + 2 cos θ) - (1 + 2 cos(θ + φ)),
// stationary where 2 sin θ = sin(θ + φ), i.e. tan θ = sin φ / (2 - cos φ). So each step turns by
// exactly θ = atan(sin φ / (2 - cos φ)) about ω (θ = φ - φ³ + O(φ⁵), slower than the exact
// φ), and the angular velocity becomes θ/h along the same axis.
TEST(FreeMotion, IsotropicBodyTurnsByTheClosedFormPerStep) {
  const double h = 0.1;
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.1, "steps": 30, "gravity": [0, 0, 0], "solver": {"tolerance": 1e-12},
    "integrator": "implicit_euler",
    "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.2}, "density": 500,
                "orientation": {"axis": [1, 1, 0], "angle": 0.7},
                "angular_velocity": [0, 3, 4]}]})"))
                     .world);
  const Eigen::Vector3d axis = Eigen::Vector3d(0, 3, 4).normalized();
  for (int n = 0; n < 30; ++n) {
    const Eigen::Matrix3d R_start = sim.world().bodies[0].R0;
    const double phi = h * sim.world().bodies[0].angular_velocity.norm();
    ASSERT_TRUE(sim.step().newton.converged);
    const Eigen::Vector3d turn = so3::log(sim.world().bodies[0].R0 * R_start.transpose());
    const double expected = std::atan(std::sin(phi) / (2.0 - std::cos(phi)));
    EXPECT_NEAR(turn.norm(), expected, 1e-12) << n;
    EXPECT_NEAR(turn.normalized().dot(axis), 1.0, 1e-12) << n;
    EXPECT_NEAR(sim.world().bodies[0].angular_velocity.norm(), expected / h, 1e-10) << n;
  }
}

struct TumbleRun {
  std::vector<double> kinetic;
  std::vector<double> momentum;  // |L|
};

TumbleRun run_torque_free_box(double h, double duration) {
  SceneOverrides overrides;
  overrides.time_step = h;
  overrides.duration = duration;
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "gravity": [0, 0, 0], "integrator": "implicit_euler",
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1,
                "angular_velocity": [1, 2, 3]}]})"),
                                          overrides)
                     .world);
  const long steps = std::lround(duration / h);
  TumbleRun run;
  for (long n = 0; n <= steps; ++n) {
    if (n > 0) {
      EXPECT_TRUE(sim.step().newton.converged);
    }
    const EnergyReport e = sim.energies();
    run.kinetic.push_back(e.kinetic);
    run.momentum.push_back(e.angular_momentum.norm());
  }
  return run;
}

// MuJoCo's free-body case: box 0.1 x 0.2 x 0.3 m, 1 kg, ω = (1, 2, 3) rad/s, h = 0.01, 500 steps.
TEST(FreeMotion, TorqueFreeBoxKineticEnergyNeverRises) {
  const TumbleRun run = run_torque_free_box(0.01, 5.0);
  ASSERT_EQ(run.kinetic.size(), 501u);
  for (size_t n = 1; n < run.kinetic.size(); ++n)
    EXPECT_LE(run.kinetic[n], run.kinetic[n - 1] * (1 + 1e-12)) << "step " << n;
  const double kept = run.kinetic.back() / run.kinetic.front();
  std::printf("implicit Euler keeps %.4f of the kinetic energy after 500 steps of h = 0.01\n",
              kept);
  EXPECT_LT(kept, 1.0);
}

// Implicit Euler is first order: the energy lost per unit time over a fixed interval shrinks
// linearly with h (log-log slope 1), and so does the drift of |L|.
TEST(FreeMotion, TorqueFreeBoxDissipationShrinksLinearlyWithStep) {
  const double duration = 2.0;
  // Over h = 0.004 .. 0.0005 the fitted slope is 0.92: the O(h²) part of the loss is still
  // visible there (55% of the energy goes in 5 s at h = 0.01). Fit in the asymptotic range.
  std::vector<double> steps{0.001, 0.0005, 0.00025, 0.000125};
  std::vector<double> loss_rate, momentum_drift;
  for (double h : steps) {
    const TumbleRun run = run_torque_free_box(h, duration);
    loss_rate.push_back((run.kinetic.front() - run.kinetic.back()) / duration);
    momentum_drift.push_back(std::abs(run.momentum.back() - run.momentum.front()));
  }
  // Least-squares slope of log(loss rate) against log(h).
  double mean_x = 0, mean_y = 0;
  for (size_t i = 0; i < steps.size(); ++i)
    mean_x += std::log(steps[i]) / 4, mean_y += std::log(loss_rate[i]) / 4;
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    sxy += (std::log(steps[i]) - mean_x) * (std::log(loss_rate[i]) - mean_y);
    sxx += (std::log(steps[i]) - mean_x) * (std::log(steps[i]) - mean_x);
  }
  const double slope = sxy / sxx;
  std::printf("energy loss rate vs h: slope %.4f; rates", slope);
  for (double r : loss_rate) std::printf(" %.6g", r);
  std::printf("\n|L| drift:");
  for (double d : momentum_drift) std::printf(" %.6g", d);
  std::printf("\n");
  EXPECT_NEAR(slope, 1.0, 0.05);
  for (size_t i = 1; i < steps.size(); ++i) EXPECT_LT(momentum_drift[i], momentum_drift[i - 1]);
}

}  // namespace
}  // namespace tumble
