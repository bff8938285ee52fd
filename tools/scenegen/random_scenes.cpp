#include "random_scenes.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace tumble::scenegen {
namespace {

using json = nlohmann::json;

// The grid's cell: every generated shape fits in a ball of radius 0.16 m about its centre (a box
// of 0.18 m sides reaches 0.156 m), so neighbours start at least 2 cm apart, and 1 cm from a wall.
constexpr double kCell = 0.4;     // m
constexpr double kJitter = 0.03;  // m, per axis
constexpr double kWallThickness = 0.1;

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform(double a, double b) {
    // Not std::uniform_real_distribution: its output is not specified across standard
    // libraries; the same seed must give the same scene everywhere.
    const double u = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    return a + (b - a) * u;
  }
  int index(int n) { return std::min(n - 1, static_cast<int>(uniform(0.0, n))); }
  json vector(double a, double b) {
    return json::array({uniform(a, b), uniform(a, b), uniform(a, b)});
  }
  // A uniformly random rotation (Shoemake), as a quaternion [w, x, y, z].
  json quaternion() {
    const double u1 = uniform(0, 1), u2 = uniform(0, 2 * std::numbers::pi),
                 u3 = uniform(0, 2 * std::numbers::pi);
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return json::array({b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3)});
  }

 private:
  std::mt19937_64 engine_;
};

json shape_of(PileShapes kind, Random& r) {
  switch (kind) {
    case PileShapes::boxes:
      return {{"type", "box"}, {"size", r.vector(0.04, 0.18)}};
    case PileShapes::spheres:
      return {{"type", "sphere"}, {"radius", r.uniform(0.03, 0.1)}};
    case PileShapes::capsules:
      return {
          {"type", "capsule"}, {"radius", r.uniform(0.02, 0.06)}, {"length", r.uniform(0.05, 0.2)}};
    case PileShapes::cylinders:
      return {
          {"type", "cylinder"}, {"radius", r.uniform(0.03, 0.1)}, {"height", r.uniform(0.04, 0.2)}};
    case PileShapes::hulls: {
      const double ax = r.uniform(0.04, 0.1), ay = r.uniform(0.04, 0.1), az = r.uniform(0.04, 0.1);
      json points = json::array();
      while (points.size() < 10) {
        const double x = r.uniform(-1, 1), y = r.uniform(-1, 1), z = r.uniform(-1, 1);
        if (x * x + y * y + z * z > 1.0) continue;
        points.push_back(json::array({ax * x, ay * y, az * z}));
      }
      return {{"type", "convex_hull"}, {"points", points}};
    }
    case PileShapes::mixed:
      break;
  }
  throw std::logic_error("shape_of: mixed");
}

}  // namespace

PileShapes parse_pile_shapes(const std::string& name) {
  if (name == "mixed") return PileShapes::mixed;
  if (name == "boxes") return PileShapes::boxes;
  if (name == "spheres") return PileShapes::spheres;
  if (name == "capsules") return PileShapes::capsules;
  if (name == "cylinders") return PileShapes::cylinders;
  if (name == "hulls") return PileShapes::hulls;
  throw std::invalid_argument("unknown pile shapes '" + name +
                              "' (mixed, boxes, spheres, capsules, cylinders, hulls)");
}

json random_pile(const PileSettings& s) {
  Random r(s.seed);
  const int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(s.bodies / 4.0))));
  const double half = 0.5 * side * kCell;  // half the footprint
  json scene = {{"description", "random pile, seed " + std::to_string(s.seed)},
                {"time_step", s.time_step},
                {"duration", s.duration},
                {"solver", {{"on_failure", "continue"}}},
                {"ground", {{"material", "m0"}}}};
  json materials = json::object();
  for (int m = 0; m < 4; ++m)
    materials["m" + std::to_string(m)] = {{"friction", r.uniform(0.2, 0.9)}};
  scene["materials"] = materials;
  json bodies = json::array();
  if (s.walls) {
    const double length = 2 * half + 2 * kWallThickness, height = 0.5;
    for (int w = 0; w < 4; ++w) {
      const bool along_x = w < 2;
      const double offset = (w % 2 == 0 ? -1 : 1) * (half + 0.5 * kWallThickness);
      bodies.push_back({{"name", "wall" + std::to_string(w)},
                        {"shape",
                         {{"type", "box"},
                          {"size", along_x ? json::array({length, kWallThickness, height})
                                           : json::array({kWallThickness, length, height})}}},
                        {"position", along_x ? json::array({0, offset, 0.5 * height + 1e-3})
                                             : json::array({offset, 0, 0.5 * height + 1e-3})},
                        {"fixed", true},
                        {"material", "m1"}});
    }
  }
  for (int i = 0; i < s.bodies; ++i) {
    const int layer = i / (side * side);
    const int column = i % (side * side);
    const double x = -half + (column % side + 0.5) * kCell + r.uniform(-kJitter, kJitter);
    const double y = -half + (column / side + 0.5) * kCell + r.uniform(-kJitter, kJitter);
    const double z = 0.2 + layer * kCell + r.uniform(0, kJitter);
    const PileShapes kind =
        s.shapes == PileShapes::mixed ? static_cast<PileShapes>(1 + r.index(5)) : s.shapes;
    bodies.push_back({{"name", "b" + std::to_string(i)},
                      {"shape", shape_of(kind, r)},
                      {"density", r.uniform(300, 3000)},
                      {"position", json::array({x, y, z})},
                      {"orientation", {{"quaternion", r.quaternion()}}},
                      {"angular_velocity", r.vector(-s.max_spin, s.max_spin)},
                      {"material", "m" + std::to_string(r.index(4))}});
  }
  scene["bodies"] = bodies;
  return scene;
}

}  // namespace tumble::scenegen
