#include "random_scenes.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tumble::scenegen {
namespace {

using json = nlohmann::json;

// The grid's cell: every generated shape fits in a ball of radius 0.16 m about its centre (a box
// of 0.18 m sides reaches 0.156 m), so neighbours start at least 2 cm apart, and 1 cm from a wall.
constexpr double kCell = 0.4;     // m
constexpr double kJitter = 0.03;  // m, per axis
constexpr double kWallThickness = 0.1;
// Links are at most 0.06 m wide (a box's half diagonal 0.042 m): siblings 40° apart whose links
// start 0.15 m beyond their common joint are 0.1 m apart there.
constexpr double kBranchOffset = 0.15;    // m
constexpr double kBranchClearance = 0.1;  // m, between the axes of a tree's links at the start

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
  Eigen::Vector3d unit() {
    for (;;) {
      const Eigen::Vector3d v(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
      if (v.squaredNorm() > 1e-4 && v.squaredNorm() <= 1.0) return v.normalized();
    }
  }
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

namespace {

// The four materials m0-m3 of a pile: friction 0.2-0.9, and with `restitution` a coefficient in
// [0, 1] each.
json pile_materials(Random& r, bool restitution) {
  json materials = json::object();
  for (int m = 0; m < 4; ++m) {
    materials["m" + std::to_string(m)] = {{"friction", r.uniform(0.2, 0.9)}};
    if (restitution) materials["m" + std::to_string(m)]["restitution"] = r.uniform(0.0, 1.0);
  }
  return materials;
}

// Where body i of a pile drops from: its column of a `side` x `side` grid of kCell cells centred
// on the origin, layer above layer, jittered.
json grid_position(int i, int side, Random& r) {
  const double half = 0.5 * side * kCell;
  const int layer = i / (side * side);
  const int column = i % (side * side);
  const double x = -half + (column % side + 0.5) * kCell + r.uniform(-kJitter, kJitter);
  const double y = -half + (column / side + 0.5) * kCell + r.uniform(-kJitter, kJitter);
  const double z = 0.2 + layer * kCell + r.uniform(0, kJitter);
  return json::array({x, y, z});
}

}  // namespace

json random_pile(const PileSettings& s) {
  Random r(s.seed);
  const int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(s.bodies / 4.0))));
  const double half = 0.5 * side * kCell;  // half the footprint
  json scene = {{"description", "random pile, seed " + std::to_string(s.seed)},
                {"time_step", s.time_step},
                {"duration", s.duration},
                {"solver", {{"on_failure", "continue"}}},
                {"ground", {{"material", "m0"}}}};
  scene["materials"] = pile_materials(r, s.restitution);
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
    const json position = grid_position(i, side, r);
    const PileShapes kind =
        s.shapes == PileShapes::mixed ? static_cast<PileShapes>(1 + r.index(5)) : s.shapes;
    bodies.push_back({{"name", "b" + std::to_string(i)},
                      {"shape", shape_of(kind, r)},
                      {"density", r.uniform(300, 3000)},
                      {"position", position},
                      {"orientation", {{"quaternion", r.quaternion()}}},
                      {"angular_velocity", r.vector(-s.max_spin, s.max_spin)},
                      {"material", "m" + std::to_string(r.index(4))}});
  }
  scene["bodies"] = bodies;
  return scene;
}

namespace {

json array(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// Whether the segment [start, start + length·direction] stays kBranchClearance from every link's
// (sampled every 1/20 of each).
template <class Link>
bool clear_of(const Eigen::Vector3d& start, const Eigen::Vector3d& direction, double length,
              const std::vector<Link>& links) {
  for (const Link& other : links)
    for (int i = 0; i <= 20; ++i)
      for (int j = 0; j <= 20; ++j) {
        const Eigen::Vector3d p = start + (length * i / 20.0) * direction;
        const Eigen::Vector3d q = other.start + (other.length * j / 20.0) * other.direction;
        if ((p - q).norm() < kBranchClearance) return false;
      }
  return true;
}

// The rotation taking z to the unit vector d, as a rotation vector.
Eigen::Vector3d z_to(const Eigen::Vector3d& d) {
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(d);
  const double s = axis.norm(), c = d.z();
  if (s < 1e-12) return c > 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(std::numbers::pi, 0, 0);
  return std::atan2(s, c) * axis / s;
}

// d turned by `angle` about a random axis orthogonal to it.
Eigen::Vector3d bend(const Eigen::Vector3d& d, double angle, Random& r) {
  const Eigen::Vector3d axis = d.cross(r.unit()).normalized();
  return Eigen::AngleAxisd(angle, axis) * d;
}

}  // namespace

json random_articulation(const ArticulationSettings& s) {
  Random r(s.seed);
  json scene = {{"description", std::string(s.tree ? "random tree" : "random chain") + ", seed " +
                                    std::to_string(s.seed)},
                {"time_step", s.time_step},
                {"duration", s.duration},
                {"integrator", s.integrator},
                {"solver", {{"on_failure", "continue"}}}};
  struct Link {
    Eigen::Vector3d start, direction;
    double length;
  };
  std::vector<Link> links;
  json bodies = json::array(), joints = json::array();
  // Hung from the world at the origin, the first link tilted up to 60° from straight down.
  const Eigen::Vector3d down = bend(-Eigen::Vector3d::UnitZ(), r.uniform(0, 1.05), r);
  constexpr std::array<double, 3> kDensities{100.0, 1000.0, 8000.0};
  // A tree's links start this far beyond their joint, along their own direction, so that siblings
  // (at least 40° apart) start apart; a chain's links start at their joint.
  const double offset = s.tree ? kBranchOffset : 0.0;
  for (int i = 0; i < s.links; ++i) {
    const int parent = i == 0 ? -1 : (s.tree ? r.index(i + 1) - 1 : i - 1);
    Link link;
    link.length = r.uniform(0.1, 0.4);
    Eigen::Vector3d joint_point = Eigen::Vector3d::Zero();
    Eigen::Vector3d base = down;
    if (parent >= 0) {
      const Link& p = links[static_cast<size_t>(parent)];
      joint_point = p.start + p.length * p.direction;
      base = p.direction;
    }
    // A tree's branch is drawn again until it starts clear of every other link.
    for (int attempt = 0;; ++attempt) {
      link.direction = i == 0                 ? down
                       : s.tree || parent < 0 ? bend(base, r.uniform(0.7, 1.4), r)
                                              : bend(base, r.uniform(0, 0.6), r);
      link.start = joint_point + offset * link.direction;
      if (!s.tree || attempt == 1000 || clear_of(link.start, link.direction, link.length, links))
        break;
    }
    const bool capsule = r.index(2) == 0;
    const double width = r.uniform(0.03, 0.06), radius = r.uniform(0.015, 0.03);
    // The link spans [start, start + length·direction]; a capsule's caps are inside it.
    json shape = capsule ? json{{"type", "capsule"},
                                {"radius", radius},
                                {"length", std::max(0.02, link.length - 2 * radius)}}
                         : json{{"type", "box"}, {"size", {width, width, link.length}}};
    const std::string name = "link" + std::to_string(i);
    bodies.push_back({{"name", name},
                      {"shape", shape},
                      {"density", kDensities[static_cast<size_t>(r.index(3))]},
                      {"position", array(link.start + 0.5 * link.length * link.direction)},
                      {"orientation", {{"rotation_vector", array(z_to(link.direction))}}},
                      {"angular_velocity", r.vector(-1, 1)}});
    json joint = {{"body_b", name}};
    if (parent < 0) {
      joint["body_a"] = "world";
      joint["point_a"] = array(joint_point);
    } else {
      const Link& p = links[static_cast<size_t>(parent)];
      joint["body_a"] = "link" + std::to_string(parent);
      joint["point_a"] = json::array({0, 0, 0.5 * p.length});
    }
    switch (r.index(4)) {
      case 0:
        joint["type"] = "ball";
        break;
      case 1:
        joint["type"] = "hinge";
        joint["frame_a"] = {{"rotation_vector", array(z_to(r.unit()))}};
        if (r.index(2) == 0)
          joint["limit"] = {{"lower", -r.uniform(0.3, 1.5)}, {"upper", r.uniform(0.3, 1.5)}};
        else
          joint["damping"] = r.uniform(0.01, 0.1);
        if (r.index(4) == 0 && s.motors)
          joint["motor"] = {{"speed", r.uniform(-2, 2)}, {"max_torque", 0.5}};
        break;
      case 2:
        joint["type"] = "slider";
        joint["frame_a"] = {{"rotation_vector", array(z_to(r.unit()))}};
        joint["limit"] = {{"lower", -0.05}, {"upper", 0.05}};
        break;
      default:
        joint["type"] = "fixed";
        break;
    }
    joints.push_back(joint);
    links.push_back(link);
  }
  scene["bodies"] = bodies;
  scene["joints"] = joints;
  return scene;
}

std::string torus_obj(double major, double minor, int around, int tube) {
  std::string out = "# torus: major radius " + std::to_string(major) + " m, tube radius " +
                    std::to_string(minor) + " m, " + std::to_string(around) + " x " +
                    std::to_string(tube) + " segments\n";
  char line[128];
  for (int i = 0; i < around; ++i) {
    const double u = 2.0 * std::numbers::pi * i / around;
    for (int j = 0; j < tube; ++j) {
      const double v = 2.0 * std::numbers::pi * j / tube;
      const double rho = major + minor * std::cos(v);
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", rho * std::cos(u),
                    rho * std::sin(u), minor * std::sin(v));
      out += line;
    }
  }
  // Quad (i, j) -> (i+1, j) -> (i+1, j+1) -> (i, j+1) winds counter-clockwise seen from outside:
  // d/du points along the major circle, d/dv around the tube, and (d/du × d/dv) points outward.
  auto index = [&](int i, int j) { return 1 + (i % around) * tube + (j % tube); };
  for (int i = 0; i < around; ++i)
    for (int j = 0; j < tube; ++j) {
      const int a = index(i, j), b = index(i + 1, j), c = index(i + 1, j + 1), d = index(i, j + 1);
      std::snprintf(line, sizeof line, "f %d %d %d\nf %d %d %d\n", a, b, c, a, c, d);
      out += line;
    }
  return out;
}

json ring_chain(const RingChainSettings& s) {
  // The torus lies in its x-y plane. Laid along x, link i is the identity (even) or turned 90°
  // about x (odd); the turn about y by pi/2 - tilt then takes x onto the chain's line.
  const Eigen::AngleAxisd onto_line(0.5 * std::numbers::pi - s.tilt, Eigen::Vector3d::UnitY());
  const Eigen::Vector3d line = onto_line * Eigen::Vector3d::UnitX();
  json bodies = json::array();
  for (int i = 0; i < s.links; ++i) {
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(onto_line) *
        Eigen::Quaterniond(
            Eigen::AngleAxisd(i % 2 == 1 ? 0.5 * std::numbers::pi : 0.0, Eigen::Vector3d::UnitX()));
    const Eigen::Vector3d position = s.spacing * i * line;
    json body = {{"name", "link" + std::to_string(i)},
                 {"shape", {{"type", "mesh"}, {"file", s.mesh}}},
                 {"density", 7800},
                 {"position", {position.x(), position.y(), position.z()}},
                 {"orientation", {{"quaternion", {q.w(), q.x(), q.y(), q.z()}}}}};
    if (i == 0) body["fixed"] = true;
    bodies.push_back(body);
  }
  return {{"time_step", s.time_step},
          {"duration", s.duration},
          {"integrator", s.integrator},
          {"solver", {{"on_failure", "continue"}}},
          {"bodies", bodies}};
}

std::string l_shape_obj(double a, double b, double t, double depth) {
  // The L counter-clockwise about +z, shifted so that its bounding box is centred at the origin.
  const double xy[6][2] = {{0, 0}, {a, 0}, {a, t}, {t, t}, {t, b}, {0, b}};
  std::string out = "# L-shaped bar: arms " + std::to_string(a) + " and " + std::to_string(b) +
                    " m, " + std::to_string(t) + " m thick, " + std::to_string(depth) + " m deep\n";
  char line[128];
  for (double z : {-0.5 * depth, 0.5 * depth})
    for (const auto& p : xy) {
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", p[0] - 0.5 * a, p[1] - 0.5 * b, z);
      out += line;
    }
  // Caps: a fan from the corner (0, 0), which sees the whole L; the bottom one reversed (-z).
  for (int k = 1; k < 5; ++k) {
    std::snprintf(line, sizeof line, "f %d %d %d\nf %d %d %d\n", 1, k + 2, k + 1, 7, k + 7, k + 8);
    out += line;
  }
  // Sides: bottom i, bottom i+1, top i+1, top i face outwards for a counter-clockwise outline.
  for (int i = 0; i < 6; ++i) {
    const int j = (i + 1) % 6;
    std::snprintf(line, sizeof line, "f %d %d %d %d\n", 1 + i, 1 + j, 7 + j, 7 + i);
    out += line;
  }
  return out;
}

std::string holed_block_obj(double outer, double hole, double height) {
  // Vertices: outer corners 1-4 and hole corners 5-8 at the bottom, 9-16 the same at the top,
  // both squares counter-clockwise about +z.
  const double square[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  std::string out = "# block " + std::to_string(outer) + " m with a hole of " +
                    std::to_string(hole) + " m, " + std::to_string(height) + " m high\n";
  char line[128];
  for (double z : {-0.5 * height, 0.5 * height})
    for (double side : {outer, hole})
      for (const auto& c : square) {
        std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", 0.5 * side * c[0],
                      0.5 * side * c[1], z);
        out += line;
      }
  auto outer_at = [](int k, bool top) { return 1 + (k % 4) + (top ? 8 : 0); };
  auto hole_at = [](int k, bool top) { return 5 + (k % 4) + (top ? 8 : 0); };
  for (int k = 0; k < 4; ++k) {
    const int faces[4][4] = {
        // top ring (+z), bottom ring (-z), outer side, hole side (facing into the hole)
        {outer_at(k, true), outer_at(k + 1, true), hole_at(k + 1, true), hole_at(k, true)},
        {outer_at(k, false), hole_at(k, false), hole_at(k + 1, false), outer_at(k + 1, false)},
        {outer_at(k, false), outer_at(k + 1, false), outer_at(k + 1, true), outer_at(k, true)},
        {hole_at(k + 1, false), hole_at(k, false), hole_at(k, true), hole_at(k + 1, true)}};
    for (const auto& f : faces) {
      std::snprintf(line, sizeof line, "f %d %d %d %d\n", f[0], f[1], f[2], f[3]);
      out += line;
    }
  }
  return out;
}

std::string bowl_obj(double outer, double inner, int rings, int segments) {
  std::string out = "# bowl: radii " + std::to_string(outer) + " and " + std::to_string(inner) +
                    " m, rim at z = 0\n";
  char line[160];
  // Vertex numbers (OBJ, from 1): each surface's pole, then its rings k = 1..rings of `segments`.
  const int per_surface = 1 + rings * segments;
  for (double radius : {outer, inner}) {
    std::snprintf(line, sizeof line, "v 0 0 %.17g\n", -radius);
    out += line;
    for (int k = 1; k <= rings; ++k) {
      const double theta = 0.5 * std::numbers::pi * k / rings;  // from the bottom
      for (int j = 0; j < segments; ++j) {
        const double phi = 2.0 * std::numbers::pi * j / segments;
        std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n",
                      radius * std::sin(theta) * std::cos(phi),
                      radius * std::sin(theta) * std::sin(phi), -radius * std::cos(theta));
        out += line;
      }
    }
  }
  auto vertex = [&](int surface, int k, int j) {  // k = 0: the pole
    return 1 + surface * per_surface + (k == 0 ? 0 : 1 + (k - 1) * segments + j % segments);
  };
  auto face = [&](std::initializer_list<int> v) {
    out += "f";
    for (int i : v) out += " " + std::to_string(i);
    out += "\n";
  };
  // Increasing φ then increasing θ faces outwards on the outer sphere (∂φ × ∂θ points away from
  // the centre); the inner sphere faces the cavity, the other way round; the rim faces +z.
  for (int j = 0; j < segments; ++j) {
    face({vertex(0, 0, 0), vertex(0, 1, j + 1), vertex(0, 1, j)});
    face({vertex(1, 0, 0), vertex(1, 1, j), vertex(1, 1, j + 1)});
    for (int k = 1; k < rings; ++k) {
      face({vertex(0, k, j), vertex(0, k, j + 1), vertex(0, k + 1, j + 1), vertex(0, k + 1, j)});
      face({vertex(1, k, j), vertex(1, k + 1, j), vertex(1, k + 1, j + 1), vertex(1, k, j + 1)});
    }
    face({vertex(0, rings, j), vertex(0, rings, j + 1), vertex(1, rings, j + 1),
          vertex(1, rings, j)});
  }
  return out;
}

std::string gear_obj(int teeth, double module, double thickness) {
  const double pitch = 2.0 * std::numbers::pi / teeth;
  const double pitch_radius = 0.5 * module * teeth;
  const double tip = pitch_radius + module, root = pitch_radius - 1.25 * module;
  // The outline, counter-clockwise: per tooth root, tip, tip, root.
  std::vector<std::array<double, 2>> outline;
  for (int k = 0; k < teeth; ++k)
    for (const auto& [radius, offset] : {std::pair{root, -0.25}, std::pair{tip, -0.125},
                                         std::pair{tip, 0.125}, std::pair{root, 0.25}}) {
      const double angle = (k + offset) * pitch;
      outline.push_back({radius * std::cos(angle), radius * std::sin(angle)});
    }
  const int n = static_cast<int>(outline.size());
  std::string out = "# gear: " + std::to_string(teeth) + " teeth, module " +
                    std::to_string(module) + " m, " + std::to_string(thickness) + " m thick\n";
  char line[128];
  // Vertices: the bottom centre (1), the bottom outline (2..n+1), the top centre (n+2), the top
  // outline (n+3..2n+2). The outline is star-shaped about the centre, so the caps are fans.
  for (double z : {-0.5 * thickness, 0.5 * thickness}) {
    std::snprintf(line, sizeof line, "v 0 0 %.17g\n", z);
    out += line;
    for (const auto& p : outline) {
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", p[0], p[1], z);
      out += line;
    }
  }
  auto bottom = [&](int i) { return 2 + i % n; };
  auto top = [&](int i) { return n + 3 + i % n; };
  for (int i = 0; i < n; ++i) {
    std::snprintf(line, sizeof line, "f %d %d %d\nf %d %d %d\nf %d %d %d %d\n", 1, bottom(i + 1),
                  bottom(i), n + 2, top(i), top(i + 1), bottom(i), bottom(i + 1), top(i + 1),
                  top(i));
    out += line;
  }
  return out;
}

json mesh_pile(const MeshPileSettings& s, const std::string& directory) {
  Random r(s.seed);
  const int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(s.bodies / 2.0))));
  json scene = {{"description", "random pile of nonconvex meshes, seed " + std::to_string(s.seed)},
                {"time_step", s.time_step},
                {"duration", s.duration},
                {"solver", {{"on_failure", "continue"}}},
                {"ground", {{"material", "m0"}}}};
  scene["materials"] = pile_materials(r, false);
  json bodies = json::array();
  for (int i = 0; i < s.bodies; ++i) {
    const json position = grid_position(i, side, r);
    json shape;
    const int kind = r.index(4);
    if (i % 4 == 3) {
      shape = shape_of(kind % 2 == 0 ? PileShapes::boxes : PileShapes::spheres, r);
    } else {
      const std::string file = directory + "/mesh_" + std::to_string(i) + ".obj";
      std::ofstream out(file);
      if (kind % 2 == 0)
        out << torus_obj(r.uniform(0.06, 0.12), r.uniform(0.015, 0.035), 16, 8);
      else
        out << l_shape_obj(r.uniform(0.08, 0.2), r.uniform(0.08, 0.2), r.uniform(0.03, 0.06),
                           r.uniform(0.03, 0.08));
      if (!out) throw std::runtime_error("mesh_pile: cannot write " + file);
      shape = {{"type", "mesh"}, {"file", file}};
    }
    bodies.push_back({{"name", "b" + std::to_string(i)},
                      {"shape", shape},
                      {"density", r.uniform(300, 3000)},
                      {"position", position},
                      {"orientation", {{"quaternion", r.quaternion()}}},
                      {"angular_velocity", r.vector(-2.0, 2.0)},
                      {"material", "m" + std::to_string(r.index(4))}});
  }
  scene["bodies"] = bodies;
  return scene;
}

}  // namespace tumble::scenegen
