// Simulation::failure_message: every way a step can fail is named with its figure against its
// bound and a hint (the CLI prints it and run.json lists it; tests/cli covers two real failures).
#include <gtest/gtest.h>

#include <string>

#include "random_scenes.hpp"
#include "scene_fixture.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

std::unique_ptr<Simulation> small_simulation() {
  const nlohmann::json document = {
      {"time_step", 0.01},
      {"steps", 1},
      {"solver", {{"max_iterations", 7}, {"tolerance", 1e-10}}},
      {"bodies",
       {{{"name", "box"}, {"shape", {{"type", "box"}, {"size", {0.1, 0.1, 0.1}}}}, {"mass", 1}}}}};
  return std::make_unique<Simulation>(testing::scene_from_json(document).world);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(FailureMessage, ConvergedStepHasNone) {
  const auto sim = small_simulation();
  StepReport report;
  report.newton.converged = true;
  EXPECT_EQ(sim->failure_message(report), "");
}

TEST(FailureMessage, NamesEachNewtonLimit) {
  const auto sim = small_simulation();
  StepReport report;
  report.failure = StepFailure::newton;
  report.newton.step_sizes = {0.5, 0.0123};
  report.newton.gradient_norm = 4.5;
  report.newton.stop = NewtonStop::iteration_limit;
  std::string m = sim->failure_message(report);
  EXPECT_TRUE(contains(m, "solver.max_iterations = 7")) << m;
  EXPECT_TRUE(contains(m, "last scaled step 0.0123 above solver.tolerance = 1e-10")) << m;
  EXPECT_TRUE(contains(m, "|gradient| 4.5")) << m;
  report.newton.stop = NewtonStop::no_descent;
  m = sim->failure_message(report);
  EXPECT_TRUE(contains(m, "line search found no decrease")) << m;
  report.newton.stop = NewtonStop::at_separation_floor;
  EXPECT_TRUE(contains(sim->failure_message(report), "time-of-impact floor"));
  report.newton.stop = NewtonStop::not_factorizable;
  EXPECT_TRUE(contains(sim->failure_message(report), "did not factorise"));
  report.newton.stop = NewtonStop::invalid_system;
  EXPECT_TRUE(contains(sim->failure_message(report), "NaN or Inf"));
}

TEST(FailureMessage, NamesTheJointErrorAgainstItsTolerance) {
  const auto sim = small_simulation();
  StepReport report;
  report.failure = StepFailure::joint_rounds;
  report.joint_error = 0.025;
  report.joint_tolerance = 1e-8;
  report.joint_rounds = 7;       // the failing stage's own rounds (an early stop)
  report.joint_iterations = 27;  // summed over every attempt of the step
  const std::string m = sim->failure_message(report);
  EXPECT_TRUE(contains(m, "joint error 0.025 stayed above its tolerance 1e-08")) << m;
  EXPECT_TRUE(contains(m, "after 7 multiplier rounds")) << m;
}

TEST(FailureMessage, NamesAnUndoneInvalidState) {
  const auto sim = small_simulation();
  StepReport report;
  report.failure = StepFailure::invalid_state;
  EXPECT_TRUE(contains(sim->failure_message(report), "invalid state"));
}

// A real step that cannot converge within one iteration reports the iteration limit.
TEST(FailureMessage, RealStepAtTheIterationLimit) {
  const nlohmann::json document = {{"time_step", 0.01},
                                   {"steps", 1},
                                   {"gravity", {0, 0, 0}},
                                   {"solver", {{"max_iterations", 1}, {"tolerance", 1e-14}}},
                                   {"bodies",
                                    {{{"name", "box"},
                                      {"shape", {{"type", "box"}, {"size", {0.1, 0.2, 0.3}}}},
                                      {"mass", 1},
                                      {"angular_velocity", {0.5, 5, 0.5}}}}}};
  Simulation sim(testing::scene_from_json(document).world);
  const StepReport report = sim.step();
  ASSERT_FALSE(report.newton.converged);
  EXPECT_EQ(report.failure, StepFailure::newton);
  EXPECT_EQ(report.newton.stop, NewtonStop::iteration_limit);
  EXPECT_TRUE(contains(sim.failure_message(report), "solver.max_iterations = 1"));
}

constexpr int kSplitSceneIterations = 4;

// Split steps (IntegrationSettings::max_step_splits): a spinning box on a stiff spring beside a
// pendulum on a ball joint, with too few Newton iterations for a step of h but enough for h/2
// (found by a scan of iteration caps, tolerances, spins and spring stiffness).
nlohmann::json split_scene(double h, int steps, int max_step_splits) {
  return {
      {"time_step", h},
      {"steps", steps},
      {"integrator", "implicit_euler"},
      {"solver",
       {{"max_iterations", kSplitSceneIterations},
        {"tolerance", 1e-8},
        {"max_step_splits", max_step_splits}}},
      {"bodies",
       {{{"name", "box"},
         {"shape", {{"type", "box"}, {"size", {0.1, 0.2, 0.3}}}},
         {"mass", 1},
         {"angular_velocity", {0.5, 5, 0.5}}},
        {{"name", "link"},
         {"shape", {{"type", "capsule"}, {"radius", 0.02}, {"length", 0.3}}},
         {"position", {2, 0, -0.2}},
         {"velocity", {1, 0, 0}},
         {"density", 1000}}}},
      // A free box alone converges in two Newton iterations from its inertial prediction
      // (Simulation::start_from_prediction: one step for gravity, one to confirm); on a stiff
      // spring from its corner (ω h = 0.9 for 8000 N/m and 1 kg) each step's turn makes the
      // problem nonlinear. A scan of stiffness found 4000 to 6000 N/m giving every case below
      // until Newton stopped on its error estimate (stop 51, newton.cpp), which converges the
      // softer springs' steps at h within the 4 iterations; since then 7000 to at least
      // 12,000 N/m do (6000 does not), and 8000 is used (also in tests/data/cli/split_steps.json).
      {"springs",
       {{{"body_a", "box"},
         {"point_a", {0.05, 0.1, 0.15}},
         {"body_b", "world"},
         {"point_b", {0.4, 0, 0}},
         {"stiffness", 8000},
         {"rest_length", 0.1}}}},
      {"joints",
       {{{"type", "ball"},
         {"body_a", "link"},
         {"body_b", "world"},
         {"point_a", {0, 0, 0.2}},
         {"point_b", {2, 0, 0}}}}}};
}

// A step that does not converge at h is taken back and made as two steps of h/2, which end
// exactly (bit for bit) where a simulation at h/2 ends after two steps: the attempt at h leaves
// nothing behind (poses, velocities, joint multipliers, joint stiffness).
TEST(SplitSteps, AStepThatDoesNotConvergeIsMadeAsTwoExactHalves) {
  const double h = 0.01;
  Simulation unsplit(testing::scene_from_json(split_scene(h, 1, 0)).world);
  EXPECT_FALSE(unsplit.step().newton.converged);  // the split is what makes it converge

  Simulation split(testing::scene_from_json(split_scene(h, 2, 4)).world);
  Simulation halves(testing::scene_from_json(split_scene(0.5 * h, 4, 0)).world);
  for (int n = 1; n <= 2; ++n) {
    const StepReport report = split.step();
    ASSERT_TRUE(report.newton.converged) << "step " << n;
    EXPECT_EQ(report.step_splits, 1) << "step " << n;
    EXPECT_EQ(report.failure, StepFailure::none);
    for (int k = 0; k < 2; ++k) ASSERT_TRUE(halves.step().newton.converged);
    EXPECT_EQ(split.world().step, n);
    EXPECT_DOUBLE_EQ(split.world().time, n * h);
    const std::vector<BodyState> a = split.body_states(), b = halves.body_states();
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].position, b[i].position) << "step " << n << " body " << i;
      EXPECT_EQ(a[i].rotation, b[i].rotation) << "step " << n << " body " << i;
      EXPECT_EQ(a[i].velocity, b[i].velocity) << "step " << n << " body " << i;
      EXPECT_EQ(a[i].angular_velocity, b[i].angular_velocity) << "step " << n << " body " << i;
    }
    EXPECT_EQ(split.world().terms.joints[0].data.multipliers,
              halves.world().terms.joints[0].data.multipliers);
    // The next step's penalty is the one of h again (k = κ m/h²), not that of the halves.
    EXPECT_EQ(split.world().terms.joints[0].data.linear_stiffness,
              unsplit.world().terms.joints[0].data.linear_stiffness);
  }
}

// BDF2: a step that does not converge is made again by implicit Euler, split as that needs. The
// next step is implicit Euler's; its attempt at h fails here too, so it is made the same way.
TEST(SplitSteps, Bdf2FallsBackToSplitImplicitEuler) {
  nlohmann::json document = split_scene(0.01, 2, 4);
  document["integrator"] = "bdf2";
  Simulation sim(testing::scene_from_json(document).world);
  for (int n = 1; n <= 2; ++n) {
    const StepReport report = sim.step();
    EXPECT_TRUE(report.newton.converged) << "step " << n;
    EXPECT_GE(report.step_splits, 1) << "step " << n;
    EXPECT_EQ(report.euler_fallbacks, 1) << "step " << n;
  }
  // BDF2's penalty is that of its stage, 2h/3, again after the fallback's splits.
  Simulation fresh(testing::scene_from_json(document).world);
  EXPECT_EQ(sim.world().terms.joints[0].data.linear_stiffness,
            fresh.world().terms.joints[0].data.linear_stiffness);
  document["solver"]["max_step_splits"] = 0;
  Simulation unsplit(testing::scene_from_json(document).world);
  const StepReport report = unsplit.step();
  EXPECT_FALSE(report.newton.converged);
  EXPECT_EQ(report.euler_fallbacks, 0);
}

// The trapezoidal rule: a step that does not converge is made again by implicit Euler, split as
// that needs; it ends exactly (bit for bit) where an implicit Euler simulation's first step ends,
// and the next step is the rule's again, with the penalty of its own stage (h/2).
TEST(SplitSteps, TrapezoidalFallsBackToSplitImplicitEuler) {
  nlohmann::json document = split_scene(0.01, 2, 4);
  Simulation euler(testing::scene_from_json(document).world);
  document["integrator"] = "trapezoidal";
  Simulation sim(testing::scene_from_json(document).world);
  const StepReport report = sim.step();
  ASSERT_TRUE(report.newton.converged);
  EXPECT_EQ(report.euler_fallbacks, 1);
  EXPECT_GE(report.step_splits, 1);
  ASSERT_TRUE(euler.step().newton.converged);
  const std::vector<BodyState> a = sim.body_states(), b = euler.body_states();
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position, b[i].position) << "body " << i;
    EXPECT_EQ(a[i].rotation, b[i].rotation) << "body " << i;
    EXPECT_EQ(a[i].velocity, b[i].velocity) << "body " << i;
    EXPECT_EQ(a[i].angular_velocity, b[i].angular_velocity) << "body " << i;
  }
  Simulation fresh(testing::scene_from_json(document).world);
  EXPECT_EQ(sim.world().terms.joints[0].data.linear_stiffness,
            fresh.world().terms.joints[0].data.linear_stiffness);
  EXPECT_NE(sim.world().terms.joints[0].data.linear_stiffness,
            euler.world().terms.joints[0].data.linear_stiffness);
  document["solver"]["max_step_splits"] = 0;
  Simulation unsplit(testing::scene_from_json(document).world);
  const StepReport failed = unsplit.step();
  EXPECT_FALSE(failed.newton.converged);
  EXPECT_EQ(failed.euler_fallbacks, 0);
}

// The forces a step reports are its own integrator's: a sphere resting on the ground beside
// the pendulum of Cli.FailureMessageNamesTheExplicitHalfStep (trapezoidal, h = 0.02, whose
// explicit half step has no solution from step 16 on, so those steps are made by implicit Euler)
// pushes with m g in every such step, and with m g on average over two of the rule's own steps
// (its barrier rings between them). Reported with the rule's half share, the fallback steps said
// m g / 2.
TEST(SplitSteps, AFallbackStepReportsImplicitEulersContactForce) {
  const double mass = 2.0, g = 9.81;
  const nlohmann::json document = {{"time_step", 0.02},
                                   {"steps", 30},
                                   {"integrator", "trapezoidal"},
                                   {"gravity", {0, 0, -g}},
                                   {"ground", {{"height", -2}}},
                                   {"bodies",
                                    {{{"name", "bob"},
                                      {"shape", {{"type", "sphere"}, {"radius", 0.01}}},
                                      {"mass", 1},
                                      {"position", {1, 0, 0}}},
                                     {{"name", "rest"},
                                      {"shape", {{"type", "sphere"}, {"radius", 0.1}}},
                                      {"mass", mass},
                                      {"position", {5, 0, -2 + 0.1 + 5e-4}}}}},
                                   {"joints",
                                    {{{"type", "ball"},
                                      {"body_a", "bob"},
                                      {"point_a", {-1, 0, 0}},
                                      {"body_b", "world"},
                                      {"point_b", {0, 0, 0}}}}}};
  Simulation sim(testing::scene_from_json(document).world);
  int fallbacks = 0;
  double previous = 0.0;
  for (int n = 1; n <= 30; ++n) {
    const StepReport report = sim.step();
    ASSERT_TRUE(report.newton.converged) << "step " << n;
    double force = 0.0;
    for (const ContactForce& contact : sim.contact_forces())
      if (contact.body_a == 1 || contact.body_b == 1) force += contact.normal_force;
    if (report.euler_fallbacks > 0) {
      ++fallbacks;
      if (fallbacks > 2) {
        EXPECT_NEAR(force, mass * g, 1e-3 * mass * g) << "step " << n;
      }
    } else if (n > 2 && fallbacks == 0) {
      EXPECT_NEAR(0.5 * (force + previous), mass * g, 1e-2 * mass * g) << "step " << n;
    }
    previous = force;
  }
  EXPECT_GE(fallbacks, 10);
}

// A step that fails at the deepest split is reported as not converged, and the rest of it is
// not split again: with one Newton iteration nothing converges, and max_step_splits 3 makes
// the first attempt, the first part at each depth (h/2, h/4, h/8), and the remaining parts
// (h/8, h/4, h/2) once each: 7 attempts, 7 iterations, 3 splits.
TEST(SplitSteps, AFailureAtTheDeepestSplitEndsTheSplitting) {
  nlohmann::json document = split_scene(0.01, 1, 3);
  document["solver"]["max_iterations"] = 1;
  document["solver"]["tolerance"] = 1e-14;
  Simulation sim(testing::scene_from_json(document).world);
  const StepReport report = sim.step();
  EXPECT_FALSE(report.newton.converged);
  EXPECT_EQ(report.failure, StepFailure::newton);
  EXPECT_EQ(report.step_splits, 3);
  EXPECT_EQ(report.newton.iterations, 7);
  EXPECT_TRUE(contains(sim.failure_message(report), "solver.max_iterations = 1"));
  EXPECT_TRUE(contains(sim.failure_message(report),
                       "(the step was made in parts down to h/8 = 0.00125 s, 3 splits in "
                       "all; solver.max_step_splits = 3)"));
  EXPECT_DOUBLE_EQ(sim.world().time, 0.01);
}

// Model and per-step data (issue 14, as MuJoCo's mjModel/mjData): a step writes only the terms'
// Data (stage stiffness, start values, multipliers), never a parameter the world was built with.
// Random articulations with a damped spring, a force with a torque, and a drive on every hinge
// without a motor, stepped under each integrator; each term, with the Data it has now put into
// its copy from before the steps, must equal the term now.
template <class Term>
void expect_only_data_written(const std::vector<Term>& before, const std::vector<Term>& after,
                              const std::string& kind, int& data_changes) {
  ASSERT_EQ(before.size(), after.size()) << kind;
  for (size_t i = 0; i < before.size(); ++i) {
    Term model_only = before[i];
    model_only.data = after[i].data;
    EXPECT_TRUE(model_only == after[i]) << kind << " " << i << ": a step wrote a model field";
    if (!(before[i].data == after[i].data)) ++data_changes;
  }
}

TEST(ModelAndData, AStepWritesOnlyTheTermsData) {
  for (const char* integrator : {"implicit_euler", "trapezoidal", "bdf2"}) {
    for (std::uint64_t seed : {1, 2, 3}) {
      scenegen::ArticulationSettings settings;
      settings.links = 6;
      settings.seed = seed;
      settings.integrator = integrator;
      nlohmann::json document = scenegen::random_articulation(settings);
      for (nlohmann::json& joint : document["joints"])
        if (joint["type"] == "hinge" && !joint.contains("motor"))
          joint["drive"] = {{"target", 0.1 * static_cast<double>(seed)}, {"stiffness", 2.0}};
      document["springs"] = {
          {{"body_a", "link0"}, {"body_b", "link5"}, {"stiffness", 30.0}, {"damping", 0.2}}};
      document["forces"] = {{{"body", "link3"},
                             {"force", {0.5, 0.0, 1.0}},
                             {"point", {0.0, 0.01, 0.02}},
                             {"torque", {0.0, 0.0, 0.01}}}};
      Simulation sim(testing::scene_from_json(document).world);
      const EnergyTerms before = sim.world().terms;
      for (int n = 0; n < 20; ++n) sim.step();
      const EnergyTerms& after = sim.world().terms;
      int changes = 0;
      const std::string where = std::string(integrator) + " seed " + std::to_string(seed);
      expect_only_data_written(before.forces, after.forces, where + " force", changes);
      expect_only_data_written(before.springs, after.springs, where + " spring", changes);
      expect_only_data_written(before.joints, after.joints, where + " joint", changes);
      expect_only_data_written(before.joint_limits, after.joint_limits, where + " limit", changes);
      expect_only_data_written(before.joint_motors, after.joint_motors, where + " motor", changes);
      expect_only_data_written(before.joint_springs, after.joint_springs, where + " drive",
                               changes);
      EXPECT_TRUE(before.gravity == after.gravity) << where << ": a step wrote a gravity term";
      // The steps did write: the spring's start length, the force's start rotation, and the
      // data of the joints and their coordinate terms.
      EXPECT_FALSE(before.springs[0].data == after.springs[0].data) << where;
      EXPECT_FALSE(before.forces[0].data == after.forces[0].data) << where;
      EXPECT_GE(changes, static_cast<int>(after.joints.size()) + 2) << where;
    }
  }
}

}  // namespace
}  // namespace tumble
