// libFuzzer target for the scene reader (tools/fuzz): any text must either load (and give a world
// that a Simulation accepts) or be refused with a SceneError, whose one-line message names the
// file and the JSON path (docs/scenes.md). Any other exception, a crash, a sanitizer report or a
// hang is a finding; libFuzzer writes the input to the artifact directory.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Relative mesh paths resolve against the shipped scenes, as the seed corpus expects.
    tumble::Scene scene = tumble::parse_scene(text, "fuzz.json", TUMBLE_SCENES_DIR);
    tumble::Simulation simulation(std::move(scene.world));
  } catch (const tumble::SceneError&) {
    // The documented outcome for bad input (the CLI's exit code 2).
  } catch (const std::exception& e) {
    // What the CLI would print as the whole message with exit code 1: not a clear error.
    std::fprintf(stderr, "fuzz_scene: not a SceneError: %s\n", e.what());
    std::abort();
  }
  return 0;
}
