// Springs in the Newton step: energy behaviour, agreement of the two parametrizations, and
// Newton's quadratic convergence.
#include <gtest/gtest.h>

#include <cmath>

#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace tumble {
namespace {

using nlohmann::json;

Scene shipped_scene(const std::string& name, const SceneOverrides& overrides = {}) {
  return load_scene(std::string(TUMBLE_SCENES_DIR) + "/" + name, overrides);
}

Scene under_implicit_euler(const std::string& name) {
  SceneOverrides overrides;
  overrides.assignments = {"integrator=implicit_euler"};
  return shipped_scene(name, overrides);
}

// Implicit Euler on a conservative (or damped) system never gains energy: the total energy after
// each step is at most the one before, up to the solver tolerance.
void expect_energy_never_rises(Scene scene, long steps) {
  Simulation sim(std::move(scene.world));
  double previous = sim.energies().total();
  const double scale = std::abs(previous) + sim.energies().kinetic + 1.0;
  for (long n = 1; n <= steps; ++n) {
    ASSERT_TRUE(sim.step().newton.converged) << "step " << n;
    const double total = sim.energies().total();
    ASSERT_LE(total, previous + 1e-10 * scale) << "step " << n;
    previous = total;
  }
}

TEST(Springs, SpringPendulumEnergyNeverRises) {
  expect_energy_never_rises(under_implicit_euler("spring_pendulum.json"), 1000);
}

TEST(Springs, DampedChainEnergyNeverRises) {
  expect_energy_never_rises(under_implicit_euler("spring_chain.json"), 500);
}

// The Sec. 1 alternative (R0 fixed for the step, full formulas at w != 0, bounded |w|) must reach
// the same states as re-centred Newton. Under implicit Euler, whose bound below was measured
// (under BDF2 the chain differs by 2.3e-12 after 200 steps: its two-step history carries the
// differences of both parametrizations' last two solutions).
TEST(Springs, BothParametrizationsReachTheSameState) {
  for (const char* name : {"spring_pendulum.json", "spring_chain.json", "tumbling_box.json"}) {
    SceneOverrides recentered, fixed;
    recentered.steps = fixed.steps = 200;
    recentered.assignments = {"solver.parametrization=recentered", "solver.tolerance=1e-12",
                              "integrator=implicit_euler"};
    fixed.assignments = {"solver.parametrization=fixed_reference", "solver.tolerance=1e-12",
                         "integrator=implicit_euler"};
    Simulation a(shipped_scene(name, recentered).world);
    Simulation b(shipped_scene(name, fixed).world);
    long iterations_a = 0, iterations_b = 0;
    for (int n = 0; n < 200; ++n) {
      const StepReport ra = a.step(), rb = b.step();
      ASSERT_TRUE(ra.newton.converged && rb.newton.converged);
      iterations_a += ra.newton.iterations;
      iterations_b += rb.newton.iterations;
    }
    double worst = 0.0;
    for (size_t i = 0; i < a.world().bodies.size(); ++i) {
      const RigidBody& p = a.world().bodies[i];
      const RigidBody& q = b.world().bodies[i];
      worst = std::max(
          {worst, (p.position - q.position).norm(), so3::log(p.R0 * q.R0.transpose()).norm(),
           (p.velocity - q.velocity).norm() * a.world().settings.time_step,
           (p.angular_velocity - q.angular_velocity).norm() * a.world().settings.time_step});
    }
    std::printf(
        "%s: 200 steps, Newton iterations recentered %ld, fixed_reference %ld; max difference "
        "%.3g\n",
        name, iterations_a, iterations_b, worst);
    EXPECT_LT(worst, 1e-12) << name;  // measured 9.2e-14
  }
}

// On a hard free-body step (fast asymmetric spin, large h) Newton converges quadratically:
// once the scaled step is small, the next one is at most C times its square. One implicit Euler
// step: one Newton solve (BDF2 may solve a step twice, and step_sizes has both).
TEST(Newton, ConvergesQuadraticallyOnAFreeBodyStep) {
  Simulation sim(testing::scene_from_json(json::parse(R"({
    "time_step": 0.2, "steps": 1, "gravity": [0, 0, 0], "integrator": "implicit_euler",
    "solver": {"tolerance": 1e-14},
    "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1,
                "angular_velocity": [5, 10, 15]}]})"))
                     .world);
  const StepReport report = sim.step();
  ASSERT_TRUE(report.newton.converged);
  const std::vector<double>& s = report.newton.step_sizes;
  ASSERT_GE(s.size(), 4u) << "the step should need several Newton iterations";
  int quadratic_checks = 0;
  for (size_t k = 0; k + 1 < s.size(); ++k) {
    std::printf("iteration %zu: scaled step %.3e\n", k, s[k]);
    if (s[k] < 5e-2 && s[k + 1] > 1e-15) {
      EXPECT_LT(s[k + 1], 10.0 * s[k] * s[k]) << "iteration " << k;
      ++quadratic_checks;
    }
  }
  EXPECT_GE(quadratic_checks, 1);
}

}  // namespace
}  // namespace tumble
