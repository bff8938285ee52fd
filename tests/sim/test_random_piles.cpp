// Random piles nobody placed by hand (tools/scenegen/random_scenes.hpp): mixed shapes and each
// shape type alone, random sizes, orientations, spins, densities and materials, dropped into a
// bin, under the default integrator (BDF2 since 2026-12-21). What must hold at every step: the step
// is valid (every gap positive, the energy finite) and, with the step's Newton iterations, what the
// closing notes report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

using scenegen::PileSettings;
using scenegen::PileShapes;

struct PileRun {
  int steps = 0;
  int nonconverged = 0;
  double min_gap = 1e9;
  bool finite = true;
  double worst_rise = 0.0;  // largest step-to-step rise of the total energy, J
  std::vector<int> iterations;
};

PileRun run_pile(const PileSettings& settings) {
  Scene scene = testing::scene_from_json(scenegen::random_pile(settings));
  Simulation sim(std::move(scene.world));
  PileRun out;
  double previous = sim.energies().total();
  for (long n = 0; n < scene.steps; ++n) {
    const StepReport report = sim.step();
    const EnergyReport e = sim.energies();
    ++out.steps;
    out.nonconverged += report.newton.converged ? 0 : 1;
    out.iterations.push_back(report.newton.iterations);
    out.min_gap = std::min(out.min_gap, e.min_gap);
    out.finite = out.finite && std::isfinite(e.total());
    out.worst_rise = std::max(out.worst_rise, e.total() - previous);
    previous = e.total();
  }
  return out;
}

int median(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

struct PileCase {
  PileShapes shapes;
  std::uint64_t seed;
  int bodies;
};

class RandomPile : public ::testing::TestWithParam<PileCase> {};

// Every state is valid: the barrier on the true geometry and the time-of-impact bound keep every
// gap positive, and the energy finite; and every step converges. The other figures are printed
// for the closing notes.
TEST_P(RandomPile, EveryStateIsValid) {
  PileSettings settings;
  settings.shapes = GetParam().shapes;
  settings.seed = GetParam().seed;
  settings.bodies = GetParam().bodies;
  settings.duration = 0.6;
  const PileRun run = run_pile(settings);
  std::printf(
      "pile seed %llu: %d of %d steps not converged, median %d Newton iterations, min gap "
      "%.3g m, largest energy rise %.3g J\n",
      static_cast<unsigned long long>(settings.seed), run.nonconverged, run.steps,
      median(run.iterations), run.min_gap, run.worst_rise);
  EXPECT_GT(run.min_gap, 0.0);
  EXPECT_TRUE(run.finite);
  // Since the gap-limited Newton direction (docs/contact.md), every step converges on these
  // seeds (before it: 13 of the 540 steps of the nine scenes there did not).
  EXPECT_EQ(run.nonconverged, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Seeds, RandomPile,
    ::testing::Values(PileCase{PileShapes::mixed, 1, 12}, PileCase{PileShapes::mixed, 2, 12},
                      PileCase{PileShapes::boxes, 3, 8}, PileCase{PileShapes::spheres, 4, 8},
                      PileCase{PileShapes::capsules, 5, 8}, PileCase{PileShapes::cylinders, 6, 8},
                      PileCase{PileShapes::hulls, 7, 8}));

// A settled pile lags its friction to a fixed point: the normal forces of the re-lagged friction
// converge within contact.max_solves solves. Without the Aitken relaxation of the re-lag
// (ContactStage::relag), two boxes of this pile alternated between two lags 3 % apart from
// about 0.7 s on, so that every solve of every step was taken (measured: 60 of the 60 steps of
// the second second capped, 207 Newton iterations per step in the median; 0 and 21 with it).
Scene mixed_pile(std::uint64_t seed, int bodies, double duration) {
  PileSettings settings;
  settings.seed = seed;
  settings.bodies = bodies;
  settings.duration = duration;
  return testing::scene_from_json(scenegen::random_pile(settings));
}

TEST(RandomPile, SettledPileLagsItsFrictionToAFixedPoint) {
  Scene scene = mixed_pile(4, 12, 2.0);
  scene.world.settings.integrator = Integrator::bdf2;
  Simulation sim(std::move(scene.world));
  int capped = 0, late_steps = 0;
  std::vector<int> iterations;
  for (long n = 0; n < scene.steps; ++n) {
    const StepReport report = sim.step();
    ASSERT_TRUE(report.newton.converged) << "step " << n;
    if (2 * n < scene.steps) continue;
    ++late_steps;
    capped += report.friction_lag_capped > 0 ? 1 : 0;
    iterations.push_back(report.newton.iterations);
  }
  std::printf(
      "settled pile seed 4 (BDF2), second second: %d of %d steps capped the friction lag, "
      "median %d Newton iterations\n",
      capped, late_steps, median(iterations));
  EXPECT_LE(capped, late_steps / 10);
}

// A step ends on a consistent friction lag: each term's normal force is the barrier force of its
// pair at the step's end state (the lag is taken from the pairs in order, one term per pair that
// presses). Measured on seeds 1-4: within 0.7-1.5e-7 of the largest force while the step ended
// on the relaxed forces; 1.0e-9 and 7.1e-8 on seeds 1 and 2 since it ends on the lag itself
// (stop 45, Simulation::solve). Since the next solve may start at the re-lag's estimated step
// (Simulation::take_relag_step), a solve that converges at once from there has moved away from
// its lag's configuration and must lag again: ending the step there instead left seed 1's forces
// off by 1.9e-4 of the largest.
TEST(RandomPile, StepsEndOnAConsistentFrictionLag) {
  for (const std::uint64_t seed : {1, 2}) {
    Scene scene = mixed_pile(seed, 12, 1.0);
    Simulation sim(std::move(scene.world));
    double worst = 0.0;
    int checked = 0;
    for (long n = 0; n < scene.steps; ++n) {
      const StepReport report = sim.step();
      ASSERT_TRUE(report.newton.converged) << "seed " << seed << " step " << n;
      if (report.friction_lag_capped > 0) continue;  // the documented outer-loop bound
      const Poses poses = current_poses(sim.world());
      std::vector<double> forces;
      for (const BarrierTerm& term : sim.contacts().barrier_terms(poses)) {
        const double force = term.normal_force(poses);
        if (force > 0.0) forces.push_back(force);
      }
      const std::vector<FrictionTerm>& lag = sim.world().terms.friction;
      if (forces.empty() || forces.size() != lag.size()) continue;  // a pair entered or left
      const double largest = *std::max_element(forces.begin(), forces.end());
      for (size_t i = 0; i < forces.size(); ++i)
        worst = std::max(worst, std::abs(lag[i].normal_force - forces[i]) / largest);
      ++checked;
    }
    std::printf("seed %d: friction lag at the end of %d steps within %.2e of the largest force\n",
                static_cast<int>(seed), checked, worst);
    EXPECT_GT(checked, scene.steps / 2) << "seed " << seed;
    EXPECT_LT(worst, 1e-5) << "seed " << seed;
  }
}

// Two landings of generated piles of 20 under implicit Euler whose Newton solves ran out of
// iterations, each for its own reason: seed 17 (step 20) at a rate of 0.985 per iteration with
// seven contacts in the prox step, whose model lacked their slip's curvature; seed 20 (step 19)
// at 0.87 with every Hessian projected, the exact one barely indefinite (newton.hpp: assemble,
// kExactDampings). Each failed after four splits before both; every step converges with them.
// Seed 17 failed again once the contact duals were finished exactly (contact_dual.cpp; stop 50):
// a 4 g hull squeezed under heavier bodies, damped Hessians, 0.9985 per iteration, until the
// prox step's contacts' curvature across the slip regularised the indefinite model instead
// (newton.cpp, FrictionTerm::slip_hessian).
TEST(RandomPile, LandingsOfTwentyConvergeUnderImplicitEuler) {
  for (const std::uint64_t seed : {17, 20}) {
    Scene scene = mixed_pile(seed, 20, 0.4);
    scene.world.settings.integrator = Integrator::implicit_euler;
    Simulation sim(std::move(scene.world));
    int iterations = 0, curved = 0;
    for (long n = 0; n < scene.steps; ++n) {
      const StepReport report = sim.step();
      EXPECT_TRUE(report.newton.converged) << "seed " << seed << " step " << n;
      iterations += report.newton.iterations;
      curved += report.newton.curved_iterations;
    }
    std::printf(
        "pile of 20, seed %d: %ld steps, %d Newton iterations (%d with the prox contacts' "
        "curvature)\n",
        static_cast<int>(seed), scene.steps, iterations, curved);
  }
}

// Issue 12: a generated mixed pile settles under the default integrator (BDF2): every step
// converges, every gap stays positive, and the kinetic energy falls below 1e-4 of its peak.
// Measured over 5 s at 1/60 (docs/integrators.md, "BDF2 as the default"): seeds 1-4 settle at
// 2.4, 1.5, 3.4 and 4.2 s; this one, seed 2, ends its 2.5 s at 3.6e-5 of its peak (5.6e-6 before
// Newton started at the prediction: a chaotic pile, whose bodies settle in another order).
TEST(RandomPile, MixedPileSettlesUnderTheDefaultIntegrator) {
  Scene scene = mixed_pile(2, 12, 2.5);
  ASSERT_EQ(scene.world.settings.integrator, Integrator::bdf2);
  Simulation sim(std::move(scene.world));
  double peak = 0.0, min_gap = 1e9;
  for (long n = 0; n < scene.steps; ++n) {
    ASSERT_TRUE(sim.step().newton.converged) << "step " << n;
    const EnergyReport e = sim.energies();
    peak = std::max(peak, e.kinetic);
    min_gap = std::min(min_gap, e.min_gap);
  }
  const double last = sim.energies().kinetic;
  std::printf(
      "mixed pile seed 2, BDF2, 2.5 s: kinetic energy %.3g J at the end, %.3g of its peak "
      "%.3g J; min gap %.3g m\n",
      last, last / peak, peak, min_gap);
  EXPECT_GT(min_gap, 0.0);
  EXPECT_LT(last, 1e-4 * peak);
}

// The generator: the same seed gives the same scene; different seeds differ; every scene loads
// (bodies apart at the start) whatever the seed.
TEST(RandomPileGenerator, IsReproducibleAndLoads) {
  PileSettings a;
  a.seed = 11;
  EXPECT_EQ(scenegen::random_pile(a), scenegen::random_pile(a));
  PileSettings b = a;
  b.seed = 12;
  EXPECT_NE(scenegen::random_pile(a), scenegen::random_pile(b));
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    PileSettings s;
    s.seed = seed;
    s.bodies = 50;
    EXPECT_NO_THROW(testing::scene_from_json(scenegen::random_pile(s))) << "seed " << seed;
  }
}

}  // namespace
}  // namespace tumble
