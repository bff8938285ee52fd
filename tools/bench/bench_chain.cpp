// Steps per second of a chain of N links (1 cm spheres, 5 cm apart, ball joints; the first hung
// from a world point) released 30 degrees from vertical under gravity at h = 0.01: Newton
// iterations and augmented-Lagrangian rounds per step, and the largest joint error.
//
//   build/tools/bench/bench_chain --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "tumble/body/mass_properties.hpp"
#include "tumble/sim/simulation.hpp"

namespace {

tumble::World chain(int links) {
  tumble::World world;
  world.gravity = Eigen::Vector3d(0, 0, -9.81);
  world.settings.time_step = 0.01;
  const double spacing = 0.05, radius = 0.01;
  const Eigen::Vector3d down = Eigen::Vector3d(std::sin(0.5236), 0.0, -std::cos(0.5236));
  const tumble::MassProperties sphere = tumble::sphere_mass_properties(radius, 1000.0);
  for (int i = 0; i < links; ++i) {
    tumble::RigidBody body;
    body.name = "link" + std::to_string(i);
    body.shape = tumble::SphereShape{radius};
    body.mass = sphere.mass;
    body.second_moment = sphere.second_moment;
    body.inertia = sphere.inertia;
    body.position = (i + 0.5) * spacing * down;
    world.bodies.push_back(body);
    tumble::JointConstraintTerm joint;
    joint.type = tumble::JointType::ball;
    joint.a = {i, -0.5 * spacing * down, Eigen::Matrix3d::Identity()};
    joint.b = i == 0
                  ? tumble::JointAnchor{tumble::kWorld, Eigen::Vector3d::Zero(),
                                        Eigen::Matrix3d::Identity()}
                  : tumble::JointAnchor{i - 1, 0.5 * spacing * down, Eigen::Matrix3d::Identity()};
    world.terms.joints.push_back(joint);
  }
  tumble::add_gravity_terms(world);
  world.settings.newton.length_scale = radius;
  return world;
}

void BM_Chain(benchmark::State& state) {
  const int links = static_cast<int>(state.range(0));
  const int steps = links >= 1000 ? 5 : links >= 100 ? 20 : 100;
  long iterations = 0, rounds = 0, total_steps = 0, nonconverged = 0;
  double joint_error = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    tumble::Simulation sim(chain(links));
    state.ResumeTiming();
    for (int n = 0; n < steps; ++n) {
      const tumble::StepReport report = sim.step();
      iterations += report.newton.iterations;
      rounds += report.joint_iterations;
      nonconverged += report.newton.converged ? 0 : 1;
    }
    total_steps += steps;
    state.PauseTiming();
    joint_error = std::max(joint_error, sim.energies().joint_error);
    state.ResumeTiming();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(total_steps), benchmark::Counter::kIsRate);
  state.counters["newton_per_step"] =
      static_cast<double>(iterations) / static_cast<double>(total_steps);
  state.counters["al_rounds_per_step"] =
      static_cast<double>(rounds) / static_cast<double>(total_steps);
  state.counters["joint_error"] = joint_error;
  state.counters["nonconverged"] = static_cast<double>(nonconverged);
}
BENCHMARK(BM_Chain)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
