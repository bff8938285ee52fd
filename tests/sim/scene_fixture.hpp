// Builds a Scene from an inline JSON document, through the real scene loader (via a temporary
// file), so that tests exercise the same path as users.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tumble/io/scene.hpp"

namespace tumble::testing {

inline Scene scene_from_json(const nlohmann::json& document, const SceneOverrides& overrides = {}) {
  static int counter = 0;
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) /
      ("tumble_scene_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".json");
  {
    std::ofstream out(path);
    out << document.dump(2);
  }
  Scene scene = load_scene(path.string(), overrides);
  std::filesystem::remove(path);
  return scene;
}

}  // namespace tumble::testing
