// gen_scene: writes a random scene (tools/scenegen/random_scenes.hpp) to stdout.
//   gen_scene pile [--bodies N] [--seed S] [--shapes mixed|boxes|spheres|capsules|cylinders|hulls]
//                  [--no-walls] [--dt H] [--duration T]
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <string>

#include "random_scenes.hpp"

int main(int argc, char** argv) {
  try {
    if (argc < 2 || std::string(argv[1]) != "pile")
      throw std::invalid_argument(
          "usage: gen_scene pile [--bodies N] [--seed S] [--shapes K] "
          "[--no-walls] [--dt H] [--duration T]");
    tumble::scenegen::PileSettings s;
    for (int i = 2; i < argc; ++i) {
      const std::string flag = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(flag + ": expected a value");
        return argv[++i];
      };
      if (flag == "--bodies")
        s.bodies = std::stoi(value());
      else if (flag == "--seed")
        s.seed = std::stoull(value());
      else if (flag == "--shapes")
        s.shapes = tumble::scenegen::parse_pile_shapes(value());
      else if (flag == "--no-walls")
        s.walls = false;
      else if (flag == "--dt")
        s.time_step = std::stod(value());
      else if (flag == "--duration")
        s.duration = std::stod(value());
      else
        throw std::invalid_argument("unknown option " + flag);
    }
    std::cout << tumble::scenegen::random_pile(s).dump(1) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gen_scene: %s\n", e.what());
    return 2;
  }
}
