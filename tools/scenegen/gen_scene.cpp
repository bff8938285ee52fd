// gen_scene: writes a random scene (tools/scenegen/random_scenes.hpp) to stdout.
//   gen_scene pile [--bodies N] [--seed S] [--shapes mixed|boxes|spheres|capsules|cylinders|hulls]
//                  [--no-walls] [--restitution] [--dt H] [--duration T]
//   gen_scene articulation [--links N] [--seed S] [--tree] [--no-motors] [--integrator I] [--dt H]
//                          [--duration T]
//   gen_scene ring_chain [--links N] [--tilt DEG] [--integrator I] [--dt H] [--duration T]
//                        (its mesh: torus.obj; --tilt from the downward vertical, default 0)
//   gen_scene torus [--major R] [--minor r] [--around N] [--tube M]   (OBJ text)
#include <cstdio>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>

#include "random_scenes.hpp"

namespace {

const char* const kUsage =
    "usage: gen_scene pile [--bodies N] [--seed S] "
    "[--shapes mixed|boxes|spheres|capsules|cylinders|hulls] [--no-walls] [--restitution] [--dt H] "
    "[--duration T]\n       gen_scene articulation [--links N] [--seed S] [--tree] "
    "[--no-motors] [--integrator I] [--dt H] [--duration T]\n       gen_scene ring_chain "
    "[--links N] [--tilt DEG] [--integrator I] [--dt H] [--duration T]\n       gen_scene torus "
    "[--major R] "
    "[--minor r] [--around N] [--tube M]";

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string kind = argc < 2 ? "" : argv[1];
    if (kind != "pile" && kind != "articulation" && kind != "ring_chain" && kind != "torus")
      throw std::invalid_argument(kUsage);
    tumble::scenegen::PileSettings pile;
    tumble::scenegen::ArticulationSettings articulation;
    tumble::scenegen::RingChainSettings chain;
    double major = chain.major, minor = chain.minor;
    int around = 32, tube = 12;
    for (int i = 2; i < argc; ++i) {
      const std::string flag = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(flag + ": expected a value");
        return argv[++i];
      };
      if (kind == "torus") {
        if (flag == "--major")
          major = std::stod(value());
        else if (flag == "--minor")
          minor = std::stod(value());
        else if (flag == "--around")
          around = std::stoi(value());
        else if (flag == "--tube")
          tube = std::stoi(value());
        else
          throw std::invalid_argument("unknown option " + flag + "\n" + kUsage);
        continue;
      }
      if (flag == "--seed" && kind != "ring_chain")
        pile.seed = articulation.seed = std::stoull(value());
      else if (flag == "--dt")
        pile.time_step = articulation.time_step = chain.time_step = std::stod(value());
      else if (flag == "--duration")
        pile.duration = articulation.duration = chain.duration = std::stod(value());
      else if (kind == "ring_chain" && flag == "--links")
        chain.links = std::stoi(value());
      else if (kind == "ring_chain" && flag == "--tilt")
        chain.tilt = std::stod(value()) * std::numbers::pi / 180.0;
      else if (kind == "ring_chain" && flag == "--integrator")
        chain.integrator = value();
      else if (kind == "pile" && flag == "--bodies")
        pile.bodies = std::stoi(value());
      else if (kind == "pile" && flag == "--shapes")
        pile.shapes = tumble::scenegen::parse_pile_shapes(value());
      else if (kind == "pile" && flag == "--no-walls")
        pile.walls = false;
      else if (kind == "pile" && flag == "--restitution")
        pile.restitution = true;
      else if (kind == "articulation" && flag == "--links")
        articulation.links = std::stoi(value());
      else if (kind == "articulation" && flag == "--tree")
        articulation.tree = true;
      else if (kind == "articulation" && flag == "--no-motors")
        articulation.motors = false;
      else if (kind == "articulation" && flag == "--integrator")
        articulation.integrator = value();
      else
        throw std::invalid_argument("unknown option " + flag + "\n" + kUsage);
    }
    if (kind == "torus") {
      if (!(major > minor && minor > 0.0 && around >= 3 && tube >= 3))
        throw std::invalid_argument("torus: expected major > minor > 0, around >= 3, tube >= 3");
      std::cout << tumble::scenegen::torus_obj(major, minor, around, tube);
      return 0;
    }
    const nlohmann::json scene = kind == "pile" ? tumble::scenegen::random_pile(pile)
                                 : kind == "ring_chain"
                                     ? tumble::scenegen::ring_chain(chain)
                                     : tumble::scenegen::random_articulation(articulation);
    std::cout << scene.dump(1) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gen_scene: %s\n", e.what());
    return 2;
  }
}
