// Scene files: JSON (comments allowed), SI units, documented key by key in docs/scenes.md.
//
// Loading is all-or-nothing: the whole file is validated before anything is built, and the
// first problem is reported as a SceneError whose one-line message names the file, the JSON
// path and what was expected ("scene.json: bodies[0].mass: expected a positive number (kg), got
// -1"). Unknown keys are errors, with the nearest valid key suggested.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tumble/sim/world.hpp"

namespace tumble {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Command-line changes applied to the scene JSON before validation.
struct SceneOverrides {
  std::vector<std::string> assignments;  // "path=value", value parsed as JSON (else a string)
  std::optional<long> steps;
  std::optional<double> duration;
  std::optional<double> time_step;
};

// A scene without "steps" or "duration" runs this long.
inline constexpr double kDefaultDuration = 1.0;  // s

struct Scene {
  std::string path;
  std::string description;
  World world;
  long steps = 0;              // number of time steps to run
  long output_every = 1;       // trajectory rows every this many steps
  bool output_forces = false;  // contacts.csv and joints.csv at the output steps
  long checkpoint_every = 0;   // DIR/checkpoint every this many steps (0: none)
  nlohmann::json settings;     // the scene as run: file + overrides + defaults filled in
};

Scene load_scene(const std::string& path, const SceneOverrides& overrides = {});
// The same from the text of a scene: `path` names it in messages and in run.json, relative mesh
// files are looked up in `directory`.
Scene parse_scene(const std::string& text, const std::string& path,
                  const std::filesystem::path& directory, const SceneOverrides& overrides = {});

// The scene a run directory's run.json records: its `settings`, relative mesh files looked up
// beside its `scene` path (relative to the directory the run was started in), as `tumble resume`,
// `tumble view` and `tumble export` build it. Throws SceneError naming run.json when it cannot
// be read or is not what `tumble run` writes, and as parse_scene for its settings.
Scene load_run_scene(const std::filesystem::path& directory);

// The number of steps a scene's `duration` gives: duration / time_step rounded up, or the whole
// number it is within rounding of. Throws std::invalid_argument beyond 0 to 1e15 steps (and for
// NaN).
long steps_for_duration(double duration, double time_step);

// Applies one "path=value" assignment; the path uses dots and [i] or .i for array elements
// (solver.tolerance, bodies[0].velocity, bodies.0.mass). Throws SceneError.
void apply_assignment(nlohmann::json& scene, const std::string& assignment);

}  // namespace tumble
