// Steps per second of N free boxes joined by springs into a square grid (its top row hung from
// world points), under gravity at h = 0.01: Newton iterations per step, the time split between
// assembly, factorisation, solve and line search, and the number of symbolic analyses.
//
//   build/tools/bench/bench_springs --benchmark_repetitions=3
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_worlds.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/io/output_writer.hpp"
#include "tumble/sim/simulation.hpp"

namespace {

using tumble_bench::spring_grid;

void BM_SpringGrid(benchmark::State& state) {
  const int bodies = static_cast<int>(state.range(0));
  const int steps = bodies >= 10000 ? 3 : bodies >= 1000 ? 10 : 50;
  long iterations = 0, total_steps = 0, nonconverged = 0;
  tumble::RunTotals::StageSeconds seconds;
  int analyses = 0;
  for (auto _ : state) {
    state.PauseTiming();
    tumble::Simulation sim(spring_grid(bodies));
    state.ResumeTiming();
    for (int n = 0; n < steps; ++n) {
      const tumble::StepReport report = sim.step();
      iterations += report.newton.iterations;
      nonconverged += report.newton.converged ? 0 : 1;
      seconds.add(report);
    }
    total_steps += steps;
    analyses = sim.symbolic_analyses();
  }
  const double per_step = 1e3 / static_cast<double>(total_steps);  // ms per step
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(total_steps), benchmark::Counter::kIsRate);
  state.counters["newton_per_step"] =
      static_cast<double>(iterations) / static_cast<double>(total_steps);
  state.counters["assembly_ms"] = seconds.assembly * per_step;
  state.counters["factor_ms"] = seconds.factorization * per_step;
  state.counters["solve_ms"] = seconds.solve * per_step;
  state.counters["line_search_ms"] = seconds.line_search * per_step;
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
