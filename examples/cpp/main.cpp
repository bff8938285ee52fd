// Loads a scene, steps it for its duration and prints the energy every tenth of it: the smallest
// program against the installed library (examples/cpp/CMakeLists.txt).
#include <cstdio>
#include <exception>

#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: drop_and_print SCENE.json\n");
    return 2;
  }
  try {
    tumble::Scene scene = tumble::load_scene(argv[1]);
    const long steps = scene.steps;
    tumble::Simulation simulation(std::move(scene.world));
    std::printf("step time kinetic potential total\n");
    for (long step = 0; step <= steps; ++step) {
      if (step > 0 && !simulation.step().newton.converged) {
        std::fprintf(stderr, "step %ld did not converge\n", step);
        return 3;
      }
      if (step % (steps / 10 > 0 ? steps / 10 : 1) != 0 && step != steps) continue;
      const tumble::EnergyReport e = simulation.energies();
      std::printf("%ld %.6f %.9g %.9g %.9g\n", step, simulation.world().time, e.kinetic,
                  e.potential(), e.total());
    }
  } catch (const tumble::SceneError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
