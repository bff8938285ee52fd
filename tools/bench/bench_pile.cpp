// A pile of N boxes (0.2 m, in layers 1 cm apart, slightly rotated) dropped on the ground at
// h = 1/60 s: steps per second, Newton iterations and solves per step, and the time split
// between collision detection (contact queries, time of impact), assembly, factorisation, solve
// and line search. The first steps are measured, while the layers land and settle. The same for
// random mixed piles of 50 and 300 bodies (BM_RandomPile), and the pile of 50 with random
// restitution per material beside it (range(2) = 1: the restitution stage's cost and impacts).
// Nonconvex moving meshes (issue 19): the chain of interlocking rings (BM_RingChain, range(0)
// links of 768 triangles, its line range(1) degrees from the downward vertical: 0 hung straight
// down, 90 released horizontally; h = 0.01, its first 100 steps) and a random pile of
// rings and L-shaped bars (BM_MeshPile, range(0) bodies, seed 1, its first 60 steps at 1/60).
//
//   build/tools/bench/bench_pile --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "random_scenes.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/io/output_writer.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace {

tumble::World box_pile(int bodies) {
  tumble::World world;
  world.gravity = Eigen::Vector3d(0, 0, -9.81);
  world.ground = tumble::GroundPlane{};
  world.settings.time_step = 1.0 / 60.0;
  const Eigen::Vector3d size(0.2, 0.2, 0.2);
  const tumble::MassProperties box = tumble::box_mass_properties(size, 1000.0);
  const int side = std::max(1, static_cast<int>(std::sqrt(bodies / 10.0)));  // about 10 layers
  for (int i = 0; i < bodies; ++i) {
    const int layer = i / (side * side);
    const int in_layer = i % (side * side);
    tumble::RigidBody body;
    body.name = "box" + std::to_string(i);
    body.shape = tumble::BoxShape{size};
    body.mass = box.mass;
    body.second_moment = box.second_moment;
    body.inertia = box.inertia;
    // Columns 0.3 m apart (a 0.2 m box turned about z needs up to 0.283 m); each layer shifted
    // and turned a little so the boxes land on edges and corners.
    body.position =
        Eigen::Vector3d(0.3 * (in_layer % side) + 0.05 * (layer % 2),
                        0.3 * (in_layer / side) + 0.03 * (layer % 3), 0.101 + 0.201 * layer);
    body.R0 = tumble::so3::exp(Eigen::Vector3d(0.0, 0.0, 0.2 * layer));
    world.bodies.push_back(body);
  }
  tumble::add_gravity_terms(world);
  world.settings.newton.length_scale = 0.17;
  return world;
}

// Steps `steps` of the world made by `make`, once per benchmark iteration; the counters are per
// simulated step.
template <class MakeWorld>
void measure(benchmark::State& state, const MakeWorld& make, int steps) {
  long iterations = 0, solves = 0, total_steps = 0, nonconverged = 0, split = 0, impacts = 0;
  tumble::RunTotals::StageSeconds seconds;
  for (auto _ : state) {
    state.PauseTiming();
    tumble::Simulation sim(make());
    state.ResumeTiming();
    for (int n = 0; n < steps; ++n) {
      const tumble::StepReport report = sim.step();
      iterations += report.newton.iterations;
      solves += report.solves;
      nonconverged += report.newton.converged ? 0 : 1;
      split += report.step_splits > 0 ? 1 : 0;
      impacts += report.restitution_impacts;
      seconds.add(report);
    }
    total_steps += steps;
  }
  const double per_step = 1e3 / static_cast<double>(total_steps);  // ms per step
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(total_steps), benchmark::Counter::kIsRate);
  state.counters["newton_per_step"] =
      static_cast<double>(iterations) / static_cast<double>(total_steps);
  state.counters["solves_per_step"] =
      static_cast<double>(solves) / static_cast<double>(total_steps);
  state.counters["collision_ms"] = seconds.collision * per_step;
  state.counters["assembly_ms"] = seconds.assembly * per_step;
  state.counters["analysis_ms"] = seconds.analysis * per_step;
  state.counters["factor_ms"] = seconds.factorization * per_step;
  state.counters["solve_ms"] = seconds.solve * per_step;
  state.counters["gap_limit_ms"] = seconds.gap_limit * per_step;
  state.counters["line_search_ms"] = seconds.line_search * per_step;
  state.counters["restitution_ms"] = seconds.restitution * per_step;
  state.counters["impacts"] = static_cast<double>(impacts);
  state.counters["nonconverged"] = static_cast<double>(nonconverged);
  state.counters["split_steps"] = static_cast<double>(split);
}

void BM_BoxPile(benchmark::State& state) {
  const int bodies = static_cast<int>(state.range(0));
  measure(
      state, [&] { return box_pile(bodies); },
      bodies >= 5000   ? 3
      : bodies >= 1000 ? 10
                       : 60);
}

// A random mixed pile (tools/scenegen: all shape types, random sizes, orientations, spins,
// densities, in a bin), seed range(1), loaded through the scene reader; its first 60 steps at
// h = 1/60 s, while it lands.
void BM_RandomPile(benchmark::State& state) {
  tumble::scenegen::PileSettings settings;
  settings.bodies = static_cast<int>(state.range(0));
  settings.seed = static_cast<std::uint64_t>(state.range(1));
  settings.restitution = state.range(2) != 0;
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("tumble_bench_pile_" + std::to_string(settings.seed) + "_" +
                                      std::to_string(state.range(2)) + ".json");
  std::ofstream(path) << tumble::scenegen::random_pile(settings).dump();
  measure(
      state, [&] { return tumble::load_scene(path.string()).world; }, 60);
  std::filesystem::remove(path);
}
BENCHMARK(BM_RandomPile)
    ->Args({50, 1, 0})
    ->Args({50, 1, 1})
    ->Args({300, 1, 0})
    ->Args({300, 2, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// A directory of its own for a generated scene and its meshes, removed at the end.
struct ScratchDirectory {
  std::filesystem::path path;
  explicit ScratchDirectory(const std::string& name)
      : path(std::filesystem::temp_directory_path() / name) {
    std::filesystem::create_directories(path);
  }
  ~ScratchDirectory() { std::filesystem::remove_all(path); }
};

void BM_RingChain(benchmark::State& state) {
  const ScratchDirectory scratch("tumble_bench_ring_chain");
  std::ofstream(scratch.path / "torus.obj") << tumble::scenegen::torus_obj(0.3, 0.06, 32, 12);
  tumble::scenegen::RingChainSettings settings;
  settings.links = static_cast<int>(state.range(0));
  settings.tilt = static_cast<double>(state.range(1)) * std::numbers::pi / 180.0;
  std::ofstream(scratch.path / "chain.json") << tumble::scenegen::ring_chain(settings).dump();
  measure(
      state, [&] { return tumble::load_scene((scratch.path / "chain.json").string()).world; }, 100);
}
// Links, tilt of the chain's line from the vertical in degrees: hung straight down (Rigid IPC's
// fixture) and released horizontally (it swings).
BENCHMARK(BM_RingChain)
    ->Args({10, 0})
    ->Args({10, 90})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

void BM_MeshPile(benchmark::State& state) {
  const ScratchDirectory scratch("tumble_bench_mesh_pile");
  tumble::scenegen::MeshPileSettings settings;
  settings.bodies = static_cast<int>(state.range(0));
  std::ofstream(scratch.path / "pile.json")
      << tumble::scenegen::mesh_pile(settings, scratch.path.string()).dump();
  measure(
      state, [&] { return tumble::load_scene((scratch.path / "pile.json").string()).world; }, 60);
}
BENCHMARK(BM_MeshPile)->Arg(50)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK(BM_BoxPile)->Arg(100)->Arg(1000)->Arg(5000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
