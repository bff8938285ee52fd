// `tumble view DIR` and `tumble export DIR --gltf`: a finished (or running) run drawn from its
// files, run.json's settings for the shapes and trajectory.csv for the motion (docs/viewer.md).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tumble/body/surface_mesh.hpp"
#include "tumble/io/energy_report.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/io/trajectory_csv.hpp"

namespace tumble::cli {

// What both commands read from DIR.
struct RunView {
  Scene scene;     // from run.json's settings (load_run_scene)
  RunFacts facts;  // run.json's status, failures, totals
  Trajectory trajectory;
};

// Distinct surfaces: add() returns the index of a bit-identical surface added before, or appends
// this one (bodies of equal shapes share one mesh in the page and one set of accessors in glTF).
class SurfaceSet {
 public:
  std::size_t add(SurfaceMesh surface);
  const std::vector<SurfaceMesh>& surfaces() const { return surfaces_; }

 private:
  std::vector<SurfaceMesh> surfaces_;
  std::map<std::string, std::size_t> index_of_;  // a surface's bytes -> its index
};

// Throws SceneError (exit code 2) for a run.json that is missing or not tumble's, RunOutputError
// (exit code 2) for a malformed trajectory.csv, std::runtime_error when a file cannot be read.
RunView read_run_view(const std::filesystem::path& directory);

// Writes DIR/view.html (or `output`): one self-contained page, replaced atomically. Returns 0.
int view(const std::filesystem::path& directory,
         const std::optional<std::filesystem::path>& output);

// Writes DIR/trajectory.glb (or `output`): binary glTF 2.0, a node and mesh per body and one
// animation sampled at trajectory.csv's output steps. Returns 0.
int export_gltf(const std::filesystem::path& directory,
                const std::optional<std::filesystem::path>& output);

}  // namespace tumble::cli
