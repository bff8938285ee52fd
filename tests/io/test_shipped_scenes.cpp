// Every scene shipped in scenes/ loads and takes its first steps with converged Newton solves,
// so that a change to the format or the solver cannot silently break the examples users start
// from.
#include <gtest/gtest.h>

#include <filesystem>

#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {
namespace {

TEST(ShippedScenes, EveryOneLoadsAndSteps) {
  int scenes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TUMBLE_SCENES_DIR)) {
    if (entry.path().extension() != ".json") continue;
    ++scenes;
    SCOPED_TRACE(entry.path().filename().string());
    Scene scene = load_scene(entry.path().string());
    EXPECT_GT(scene.steps, 0);
    Simulation sim(std::move(scene.world));
    for (int n = 0; n < 3; ++n) EXPECT_TRUE(sim.step().newton.converged) << "step " << n + 1;
  }
  EXPECT_GE(scenes, 15);
}

}  // namespace
}  // namespace tumble
