// Random articulations nobody placed by hand (tools/scenegen/random_scenes.hpp): chains and trees
// of boxes and capsules with densities 100, 1000 or 8000 kg/m³, ball, hinge (limits, damping,
// motors), slider (±5 cm limits) and fixed joints in random order, random axes and tilts, under
// every integrator at h = 0.01 and 1/60. What must hold at every step: the step converges, the
// joint error is within the integrator's joint tolerance, and, for a passive articulation under
// implicit Euler, the total energy never rises.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

using scenegen::ArticulationSettings;

struct ArticulationCase {
  bool tree;
  int links;
  const char* integrator;
  double time_step;
  std::uint64_t seed;
  bool motors;
};

std::string case_name(const ::testing::TestParamInfo<ArticulationCase>& info) {
  const ArticulationCase& c = info.param;
  return std::string(c.tree ? "tree" : "chain") + std::to_string(c.links) + "_" +
         (std::string(c.integrator) == "trapezoidal" ? "trap"
          : std::string(c.integrator) == "bdf2"      ? "bdf2"
                                                     : "ie") +
         "_h" + std::to_string(static_cast<int>(std::lround(1.0 / c.time_step))) + "_seed" +
         std::to_string(c.seed) + (c.motors ? "" : "_passive");
}

class RandomArticulation : public ::testing::TestWithParam<ArticulationCase> {};

TEST_P(RandomArticulation, EveryStepConvergesWithinTheJointTolerance) {
  const ArticulationCase& c = GetParam();
  ArticulationSettings settings;
  settings.tree = c.tree;
  settings.links = c.links;
  settings.integrator = c.integrator;
  settings.time_step = c.time_step;
  settings.seed = c.seed;
  settings.motors = c.motors;
  settings.duration = 3.0;
  Scene scene = testing::scene_from_json(scenegen::random_articulation(settings));
  // The integrators' joint tolerances (sim/simulation.cpp, docs/joints.md): a trapezoidal step
  // made again by implicit Euler (StepReport::euler_fallbacks) ends within implicit Euler's.
  const bool trapezoidal = std::string(c.integrator) == "trapezoidal";
  const double tolerance = trapezoidal ? 1e-11 : 1e-8;
  Simulation sim(std::move(scene.world));
  int nonconverged = 0, rounds = 0, iterations = 0, fallbacks = 0;
  double worst_excess = 0.0, worst_error = 0.0, worst_rise = -1e300, worst_gain = -1e300;
  const double initial = sim.energies().total();
  double previous = initial;
  const double scale = std::max(1.0, std::abs(previous));
  for (long n = 0; n < scene.steps; ++n) {
    const StepReport report = sim.step();
    const EnergyReport e = sim.energies();
    nonconverged += report.newton.converged ? 0 : 1;
    fallbacks += report.euler_fallbacks;
    rounds = std::max(rounds, report.joint_iterations);
    iterations += report.newton.iterations;
    const double bound = report.euler_fallbacks > 0 ? 1e-8 : tolerance;
    worst_excess = std::max(worst_excess, e.joint_error / bound);
    worst_error = std::max(worst_error, e.joint_error);
    worst_rise = std::max(worst_rise, (e.total() - previous) / scale);
    worst_gain = std::max(worst_gain, (e.total() - initial) / scale);
    previous = e.total();
  }
  std::printf(
      "%s: %d of %ld steps not converged, %d made again by implicit Euler, %.1f Newton "
      "iterations/step, at most %d rounds, largest joint error %.3g (%.3g of the step's "
      "tolerance), largest relative energy rise %.3g (over E0 %.3g)\n",
      case_name({c, 0}).c_str(), nonconverged, scene.steps, fallbacks,
      static_cast<double>(iterations) / static_cast<double>(scene.steps), rounds, worst_error,
      worst_excess, worst_rise, worst_gain);
  EXPECT_EQ(nonconverged, 0);
  EXPECT_LE(worst_excess, 1.0);
  // Implicit Euler dissipates: without motors (which do work) the energy may only rise by
  // rounding in the energy itself.
  if (std::string(c.integrator) == "implicit_euler" && !c.motors) {
    EXPECT_LE(worst_rise, 1e-12);
  }
  // BDF2 is G-stable, not energy-decreasing: what never grows is a norm of two consecutive
  // states, so the energy itself may exceed E0 by the method's O(h²) error (measured up to
  // 1.1e-4 of the scale at h = 1/60, 6e-5 at h = 0.01; never above E0 for the pendulums at
  // h = 1e-3, test_integrator.cpp).
  if (std::string(c.integrator) == "bdf2" && !c.motors) {
    EXPECT_LE(worst_gain, 1e-3);
  }
  // The trapezoidal rule is symmetric: its energy error stays bounded (measured up to 3.6e-5 of
  // the scale over E0), and its steps made by implicit Euler, and limits engaging, dissipate.
  if (trapezoidal && !c.motors) {
    EXPECT_LE(worst_gain, 1e-3);
  }
}

constexpr double kH60 = 1.0 / 60.0;
INSTANTIATE_TEST_SUITE_P(
    Seeds, RandomArticulation,
    ::testing::Values(ArticulationCase{false, 8, "implicit_euler", 0.01, 1, true},
                      ArticulationCase{false, 8, "implicit_euler", 0.01, 2, false},
                      ArticulationCase{false, 8, "implicit_euler", 0.01, 3, true},
                      ArticulationCase{false, 8, "implicit_euler", kH60, 4, false},
                      ArticulationCase{false, 8, "bdf2", 0.01, 1, true},
                      ArticulationCase{false, 8, "bdf2", 0.01, 2, false},
                      ArticulationCase{false, 8, "bdf2", 0.01, 3, true},
                      ArticulationCase{false, 8, "bdf2", kH60, 4, false},
                      ArticulationCase{false, 8, "bdf2", kH60, 7, true},
                      ArticulationCase{false, 20, "bdf2", kH60, 9, false},
                      ArticulationCase{true, 20, "implicit_euler", kH60, 6, true},
                      ArticulationCase{true, 20, "implicit_euler", 0.01, 5, false},
                      // The trapezoidal rule, whose steps the multiplier rounds do not converge
                      // (while a joint limit engages or pushes, docs/joints.md) are made again by
                      // implicit Euler: from 1 to 290 of 300 steps on these.
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 1, true},
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 2, false},
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 3, false},
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 4, true},
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 5, false},
                      ArticulationCase{false, 8, "trapezoidal", 0.01, 6, true},
                      ArticulationCase{false, 8, "trapezoidal", kH60, 1, false},
                      ArticulationCase{false, 8, "trapezoidal", kH60, 2, true},
                      ArticulationCase{false, 8, "trapezoidal", kH60, 3, false},
                      ArticulationCase{false, 8, "trapezoidal", kH60, 5, false},
                      ArticulationCase{false, 8, "trapezoidal", kH60, 7, true},
                      ArticulationCase{false, 20, "trapezoidal", 0.01, 1, false},
                      ArticulationCase{false, 20, "trapezoidal", kH60, 2, true},
                      ArticulationCase{true, 20, "trapezoidal", kH60, 4, false}),
    case_name);

}  // namespace
}  // namespace tumble
