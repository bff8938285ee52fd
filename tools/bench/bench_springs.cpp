// Steps per second of N free boxes joined by springs into a square grid (its top row hung from
// world points), under gravity at h = 0.01: Newton iterations per step, the time split between
// assembly, factorisation, solve and line search, and the number of symbolic analyses.
//
//   build/tools/bench/bench_springs --benchmark_repetitions=3
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "tumble/body/mass_properties.hpp"
#include "tumble/sim/simulation.hpp"

namespace {

tumble::World spring_grid(int bodies) {
  tumble::World world;
  world.gravity = Eigen::Vector3d(0, 0, -9.81);
  world.settings.time_step = 0.01;
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(bodies))));
  const double spacing = 0.3;
  const tumble::MassProperties box =
      tumble::box_mass_properties(Eigen::Vector3d(0.1, 0.1, 0.1), 1000.0);
  for (int i = 0; i < bodies; ++i) {
    tumble::RigidBody body;
    body.name = "b" + std::to_string(i);
    body.shape = tumble::BoxShape{Eigen::Vector3d(0.1, 0.1, 0.1)};
    body.mass = box.mass;
    body.second_moment = box.second_moment;
    body.inertia = box.inertia;
    body.position = Eigen::Vector3d(spacing * (i % side), 0.05 * (i % 3), -spacing * (i / side));
    world.bodies.push_back(body);
  }
  auto spring = [&](int a, int b, const Eigen::Vector3d& world_point) {
    tumble::SpringTerm s;
    s.a = {a, Eigen::Vector3d(0.05, 0.05, 0.05)};
    s.b = b == tumble::kWorld ? tumble::PointAttachment{tumble::kWorld, world_point}
                              : tumble::PointAttachment{b, Eigen::Vector3d(-0.05, -0.05, -0.05)};
    s.stiffness = 2000.0;
    s.rest_length = 0.15;
    s.damping = 1.0;
    world.terms.springs.push_back(s);
  };
  for (int i = 0; i < bodies; ++i) {
    if (i % side + 1 < side && i + 1 < bodies) spring(i, i + 1, Eigen::Vector3d::Zero());
    if (i + side < bodies) spring(i, i + side, Eigen::Vector3d::Zero());
    if (i < side)
      spring(i, tumble::kWorld,
             world.bodies[static_cast<size_t>(i)].position + Eigen::Vector3d(0, 0, 0.3));
  }
  tumble::add_gravity_terms(world);
  world.settings.newton.length_scale = 0.1;
  return world;
}

void BM_SpringGrid(benchmark::State& state) {
  const int bodies = static_cast<int>(state.range(0));
  const int steps = bodies >= 10000 ? 3 : bodies >= 1000 ? 10 : 50;
  long iterations = 0, total_steps = 0, nonconverged = 0;
  tumble::NewtonTimings timings;
  int analyses = 0;
  for (auto _ : state) {
    state.PauseTiming();
    tumble::Simulation sim(spring_grid(bodies));
    state.ResumeTiming();
    for (int n = 0; n < steps; ++n) {
      const tumble::StepReport report = sim.step();
      iterations += report.newton.iterations;
      nonconverged += report.newton.converged ? 0 : 1;
      timings.assembly += report.newton.timings.assembly;
      timings.factorization += report.newton.timings.factorization;
      timings.solve += report.newton.timings.solve;
      timings.line_search += report.newton.timings.line_search;
    }
    total_steps += steps;
    analyses = sim.symbolic_analyses();
  }
  const double per_step = 1e3 / static_cast<double>(total_steps);  // ms per step
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(total_steps), benchmark::Counter::kIsRate);
  state.counters["newton_per_step"] =
      static_cast<double>(iterations) / static_cast<double>(total_steps);
  state.counters["assembly_ms"] = timings.assembly * per_step;
  state.counters["factor_ms"] = timings.factorization * per_step;
  state.counters["solve_ms"] = timings.solve * per_step;
  state.counters["line_search_ms"] = timings.line_search * per_step;
  state.counters["symbolic_analyses"] = analyses;
  state.counters["nonconverged"] = static_cast<double>(nonconverged);
}
BENCHMARK(BM_SpringGrid)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
