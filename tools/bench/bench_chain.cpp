// Steps per second of a chain of N links (1 cm spheres, 5 cm apart, ball joints; the first hung
// from a world point) released 30 degrees from vertical under gravity at h = 0.01: Newton
// iterations and augmented-Lagrangian rounds per step, and the largest joint error. The same for
// random articulations (BM_RandomArticulation: tools/scenegen, chains or trees of N links, all
// joint types, densities 100-8000 kg/m³, random axes and tilts; 1 s at h = 0.01).
//
//   build/tools/bench/bench_chain --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "random_scenes.hpp"
#include "tumble/io/scene.hpp"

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

// range(0) links, range(1) seed, range(2) 1 for a tree; implicit Euler.
void BM_RandomArticulation(benchmark::State& state) {
  tumble::scenegen::ArticulationSettings settings;
  settings.links = static_cast<int>(state.range(0));
  settings.seed = static_cast<std::uint64_t>(state.range(1));
  settings.tree = state.range(2) != 0;
  settings.duration = 1.0;
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("tumble_bench_articulation_" + std::to_string(settings.seed) + ".json");
  std::ofstream(path) << tumble::scenegen::random_articulation(settings).dump();
  long iterations = 0, rounds = 0, multiplier = 0, total_steps = 0, nonconverged = 0;
  double joint_error = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    tumble::Scene scene = tumble::load_scene(path.string());
    tumble::Simulation sim(std::move(scene.world));
    state.ResumeTiming();
    for (long n = 0; n < scene.steps; ++n) {
      const tumble::StepReport report = sim.step();
      iterations += report.newton.iterations;
      rounds += report.joint_iterations;
      multiplier += report.multiplier_iterations;
      nonconverged += report.newton.converged ? 0 : 1;
      state.PauseTiming();
      joint_error = std::max(joint_error, sim.energies().joint_error);
      state.ResumeTiming();
    }
    total_steps += scene.steps;
  }
  std::filesystem::remove(path);
  const auto per_step = [&](long n) {
    return static_cast<double>(n) / static_cast<double>(total_steps);
  };
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(total_steps), benchmark::Counter::kIsRate);
  state.counters["newton_per_step"] = per_step(iterations);
  state.counters["al_rounds_per_step"] = per_step(rounds);
  state.counters["cg_per_step"] = per_step(multiplier);
  state.counters["joint_error"] = joint_error;
  state.counters["nonconverged"] = static_cast<double>(nonconverged);
}
BENCHMARK(BM_RandomArticulation)
    ->Args({8, 1, 0})
    ->Args({8, 3, 0})
    ->Args({50, 1, 0})
    ->Args({50, 2, 0})
    ->Args({20, 5, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
