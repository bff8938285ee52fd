// Cost per time step from N = 100 to 10,000 bodies, and how it grows with N, for two scenes:
//   RestingStacks  N/2 stacks of two 0.2 m boxes (the top one turned 0.1 rad about z) resting on
//                  the ground, 0.3 m apart, each a copy of one stack settled beforehand:
//                  contacts box-ground and box-box, h = 1/60 s; a step converges in one Newton
//                  iteration, so the figures are the cost of an iteration, not of a hard step;
//   SpringGrid     the spring grid of bench_springs (and the contacts of the boxes its springs
//                  pull together), h = 0.01 s; 6 to 25 Newton iterations per step, so compare
//                  per_newton_ms across sizes;
//   RestingColumns the same with N/5 columns of five boxes each (piled: every box but the top
//                  one carries the weight of those above it), settled beforehand the same way.
// The first steps, while the contacts settle, are not timed. Counters are per timed step (ms):
// collision (contact queries, time of impact), assembly, factorisation, solve, line search
// (without its collision filter, which is in collision), and the rest of the step (`other`:
// contact terms, prediction, velocity update), so that the six add up to `step_ms`.
//
// BM_Factorization* time the linear algebra alone (analysis once, factorisation and solve
// repeated) on the same scenes, for comparing BLAS libraries and thread counts.
//
// After the runs the growth exponent p of step_ms ~ N^p (and of each part) is fitted by least
// squares on log-log axes over the medians for N >= 300 and printed.
//
//   build/tools/bench/bench_scaling --benchmark_repetitions=3 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "bench_worlds.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"
#include "tumble/solver/cholmod_solver.hpp"
#include "tumble/solver/newton.hpp"
#include "tumble/solver/newton_system.hpp"

namespace {

using tumble_bench::box_body;
using tumble_bench::spring_grid;

// The parts of a step (wall clock, as the simulation times them), then the step divided by its
// Newton iterations: the cost per iteration, which does not depend on how many iterations a size
// happens to need; and the process CPU time per step, which, unlike the wall clock, does not grow
// when other processes compete for the cores (single-threaded BLAS assumed).
constexpr std::array<const char*, 9> kParts = {"step_ms",   "collision_ms",  "assembly_ms",
                                               "factor_ms", "solve_ms",      "line_search_ms",
                                               "other_ms",  "per_newton_ms", "cpu_ms"};
constexpr size_t kPerNewton = 7;
constexpr size_t kCpu = 8;
using PartTimes = std::array<double, kParts.size()>;
// scene -> N -> one entry per repetition.
std::map<std::string, std::map<int, std::vector<PartTimes>>> g_results;

// `origin` is the position of a stack's bottom box's centre of mass.
// One stack of `levels` boxes, each turned 0.1 rad about z from the one below.
void add_stack(tumble::World& world, const Eigen::Vector3d& origin, int levels) {
  const double size = 0.2;
  const double gap = 5e-4;  // within the 1 mm activation distance: in contact from the start
  for (int level = 0; level < levels; ++level) {
    tumble::RigidBody body =
        box_body("box" + std::to_string(world.bodies.size()), Eigen::Vector3d(size, size, size));
    body.position = origin + Eigen::Vector3d(0.0, 0.0, level * (size + gap));
    body.R0 = tumble::so3::exp(Eigen::Vector3d(0.0, 0.0, 0.1 * level));
    world.bodies.push_back(body);
  }
}

tumble::World contact_world() {
  tumble::World world;
  world.gravity = Eigen::Vector3d(0, 0, -9.81);
  world.ground = tumble::GroundPlane{};
  world.settings.time_step = 1.0 / 60.0;
  world.settings.newton.length_scale = 0.17;
  return world;
}

// The boxes of one stack of `levels` after it has settled on its barriers' equilibrium gaps (far
// below the initial 0.5 mm): every stack of the scene starts from this state, so that the timed
// steps are resting steps and not the landing.
std::vector<tumble::RigidBody> settle_stack(int levels) {
  tumble::World world = contact_world();
  add_stack(world, Eigen::Vector3d(0.0, 0.0, 0.1005), levels);
  tumble::add_gravity_terms(world);
  tumble::Simulation sim(std::move(world));
  for (int n = 0; n < 120; ++n) sim.step();
  return sim.world().bodies;
}

// N / levels copies of the settled stack, 0.3 m apart on a square grid.
tumble::World stacks_of(int bodies, const std::vector<tumble::RigidBody>& stack) {
  tumble::World world = contact_world();
  const int levels = static_cast<int>(stack.size());
  const int stacks = std::max(1, bodies / levels);
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(stacks))));
  for (int i = 0; i < stacks; ++i) {
    const Eigen::Vector3d offset(0.3 * (i % side), 0.3 * (i / side), 0.0);
    for (tumble::RigidBody body : stack) {
      body.name = "box" + std::to_string(world.bodies.size());
      body.position += offset;
      world.bodies.push_back(body);
    }
  }
  tumble::add_gravity_terms(world);
  return world;
}

tumble::World resting_stacks(int bodies) {
  static const std::vector<tumble::RigidBody> stack = settle_stack(2);
  return stacks_of(bodies, stack);
}

tumble::World resting_columns(int bodies) {
  static const std::vector<tumble::RigidBody> stack = settle_stack(5);
  return stacks_of(bodies, stack);
}

// Few timed steps at large N keep N = 10,000 affordable; each step is already 10^4 bodies' work.
int timed_steps(int bodies) {
  return bodies >= 3000 ? 3 : bodies >= 1000 ? 5 : 15;
}

template <tumble::World (*make_world)(int)>
void run_scene(benchmark::State& state, const std::string& scene, int warmup_steps) {
  using Clock = std::chrono::steady_clock;
  const int bodies = static_cast<int>(state.range(0));
  const int steps = timed_steps(bodies);
  long iterations = 0, nonconverged = 0;
  PartTimes parts{};
  for (auto _ : state) {
    tumble::Simulation sim(make_world(bodies));
    for (int n = 0; n < warmup_steps; ++n) sim.step();
    double elapsed = 0.0;
    const std::clock_t cpu_start = std::clock();
    for (int n = 0; n < steps; ++n) {
      const auto start = Clock::now();
      const tumble::StepReport report = sim.step();
      elapsed += std::chrono::duration<double>(Clock::now() - start).count();
      iterations += report.newton.iterations;
      nonconverged += report.newton.converged ? 0 : 1;
      const tumble::NewtonTimings& t = report.newton.timings;
      const PartTimes step{report.seconds,
                           report.collision_seconds,
                           t.assembly,
                           t.factorization,
                           t.solve,
                           t.line_search,
                           report.seconds - report.collision_seconds - t.assembly -
                               t.factorization - t.solve - t.line_search,
                           0.0,
                           0.0};
      for (size_t k = 0; k < parts.size(); ++k) parts[k] += step[k];
    }
    parts[kCpu] += static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    state.SetIterationTime(elapsed / steps);
  }
  const double per_step = 1e3 / static_cast<double>(steps * state.iterations());
  for (double& p : parts) p *= per_step;
  const double newton_per_step =
      static_cast<double>(iterations) / static_cast<double>(steps * state.iterations());
  parts[kPerNewton] = parts[0] / newton_per_step;
  for (size_t k = 0; k < parts.size(); ++k) state.counters[kParts[k]] = parts[k];
  state.counters["steps_per_s"] = 1e3 / parts[0];
  state.counters["newton_per_step"] = newton_per_step;
  state.counters["nonconverged"] = static_cast<double>(nonconverged);
  g_results[scene][bodies].push_back(parts);
}

void BM_RestingStacks(benchmark::State& state) {
  run_scene<resting_stacks>(state, "RestingStacks", 3);
}
void BM_RestingColumns(benchmark::State& state) {
  run_scene<resting_columns>(state, "RestingColumns", 3);
}
void BM_SpringGrid(benchmark::State& state) {
  run_scene<spring_grid>(state, "SpringGrid", 1);
}

void scaling_args(benchmark::internal::Benchmark* b) {
  for (int n : {100, 300, 1000, 3000, 10000}) b->Arg(n);
  b->Unit(benchmark::kMillisecond)->Iterations(1)->UseManualTime();
}
BENCHMARK(BM_RestingStacks)->Apply(scaling_args);
BENCHMARK(BM_RestingColumns)->Apply(scaling_args);
BENCHMARK(BM_SpringGrid)->Apply(scaling_args);

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// The linear algebra alone, for comparing BLAS libraries and thread counts: the Newton system of
// the scene's first step (the contact set gathered, PSD-projected Hessian) is analysed once and
// factorised and solved repeatedly. The inertia terms are only added by a step; a diagonal shift
// of their size, m/h², stands in for them (the supernodal factorisation's work depends on the
// pattern, not on the values). The minimum over the repeats is reported besides the median: on a
// shared machine it is the figure least disturbed by other processes.
template <tumble::World (*make_world)(int)>
void run_factorization(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const int bodies = static_cast<int>(state.range(0));
  constexpr int kRepeats = 7;
  std::vector<double> factor_ms, solve_ms;
  double analysis_ms = 0.0;
  int dofs = 0;
  for (auto _ : state) {
    const tumble::Simulation sim(make_world(bodies));
    const tumble::World& world = sim.world();
    std::vector<int> blocks(world.bodies.size(), -1);
    int next = 0;
    for (size_t i = 0; i < blocks.size(); ++i)
      if (!world.bodies[i].fixed) blocks[i] = next++;
    std::vector<std::pair<int, int>> couplings;
    for (const tumble::SpringTerm& spring : world.terms.springs)
      couplings.emplace_back(spring.a.body, spring.b.body);
    for (const tumble::FrictionTerm& contact : world.terms.friction)
      couplings.emplace_back(contact.a.body, contact.b.body);
    // The springs' damping is measured from the start of a step, which the step sets.
    const tumble::Poses poses = tumble::current_poses(world);
    tumble::EnergyTerms terms = world.terms;
    for (tumble::SpringTerm& spring : terms.springs) {
      spring.data.start_length = spring.length(poses);
      spring.data.time_step = world.settings.time_step;
    }
    tumble::NewtonSystem system;
    system.build(blocks, couplings);
    tumble::assemble(terms, poses, tumble::HessianKind::projected, system);
    dofs = system.pattern().size;
    tumble::CholmodSolver solver;
    auto start = Clock::now();
    solver.set_pattern(system.pattern());
    analysis_ms = 1e3 * std::chrono::duration<double>(Clock::now() - start).count();
    const Eigen::VectorXd rhs = -system.gradient();
    const double h = world.settings.time_step;
    const double shift = world.bodies.front().mass / (h * h);
    for (int k = 0; k < kRepeats; ++k) {
      start = Clock::now();
      if (!solver.factorize(system.hessian_values(), shift)) state.SkipWithError("not definite");
      factor_ms.push_back(1e3 * std::chrono::duration<double>(Clock::now() - start).count());
      start = Clock::now();
      benchmark::DoNotOptimize(solver.solve(rhs));
      solve_ms.push_back(1e3 * std::chrono::duration<double>(Clock::now() - start).count());
    }
    state.SetIterationTime(*std::min_element(factor_ms.begin(), factor_ms.end()) / 1e3);
  }
  state.counters["dofs"] = dofs;
  state.counters["analysis_ms"] = analysis_ms;
  state.counters["factor_min_ms"] = *std::min_element(factor_ms.begin(), factor_ms.end());
  state.counters["factor_median_ms"] = median(factor_ms);
  state.counters["solve_min_ms"] = *std::min_element(solve_ms.begin(), solve_ms.end());
}

void BM_FactorizationRestingStacks(benchmark::State& state) {
  run_factorization<resting_stacks>(state);
}
void BM_FactorizationSpringGrid(benchmark::State& state) {
  run_factorization<spring_grid>(state);
}
BENCHMARK(BM_FactorizationRestingStacks)->Apply(scaling_args);
BENCHMARK(BM_FactorizationSpringGrid)->Apply(scaling_args);

// Least-squares slope of log(y) against log(N) over the points with N >= 300 and y > 0.
void print_exponents() {
  for (const auto& [scene, by_n] : g_results) {
    std::printf("growth exponent p (ms ~ N^p, N >= 300, medians), %s:\n", scene.c_str());
    for (size_t k = 0; k < kParts.size(); ++k) {
      double sx = 0, sy = 0, sxx = 0, sxy = 0;
      int count = 0;
      for (const auto& [n, runs] : by_n) {
        std::vector<double> values;
        for (const PartTimes& r : runs) values.push_back(r[k]);
        const double y = median(values);
        if (n < 300 || !(y > 0.0)) continue;
        const double lx = std::log(static_cast<double>(n));
        const double ly = std::log(y);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
        ++count;
      }
      if (count < 2) continue;
      const double slope = (count * sxy - sx * sy) / (count * sxx - sx * sx);
      std::printf("  %-15s %.2f  (%d sizes)\n", kParts[k], slope, count);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_exponents();
  return 0;
}
