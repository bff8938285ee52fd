// Simulation::failure_message: every way a step can fail is named with its figure against its
// bound and a hint (the CLI prints it and run.json lists it; tests/cli covers two real failures).
#include <gtest/gtest.h>

#include <string>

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
  report.joint_iterations = 20;
  const std::string m = sim->failure_message(report);
  EXPECT_TRUE(contains(m, "joint error 0.025 stayed above its tolerance")) << m;
  EXPECT_TRUE(contains(m, "after 20 multiplier rounds")) << m;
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
                                      {"angular_velocity", {0.5, 20, 0.5}}}}}};
  Simulation sim(testing::scene_from_json(document).world);
  const StepReport report = sim.step();
  ASSERT_FALSE(report.newton.converged);
  EXPECT_EQ(report.failure, StepFailure::newton);
  EXPECT_EQ(report.newton.stop, NewtonStop::iteration_limit);
  EXPECT_TRUE(contains(sim.failure_message(report), "solver.max_iterations = 1"));
}

}  // namespace
}  // namespace tumble
