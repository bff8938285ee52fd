// Random scenes with fixed seeds, for the tests and the benchmarks (and `tools/gen_scene`): the
// scenes nobody hand-placed. Each returns a scene document in the format of docs/scenes.md.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace tumble::scenegen {

// Shape kinds of a pile: one kind, or a mix of all five.
enum class PileShapes { mixed, boxes, spheres, capsules, cylinders, hulls };

struct PileSettings {
  int bodies = 50;
  std::uint64_t seed = 1;
  PileShapes shapes = PileShapes::mixed;
  bool walls = true;              // a bin of four fixed walls on the ground
  double time_step = 1.0 / 60.0;  // s
  double duration = 3.0;          // s
  double max_spin = 2.0;          // rad/s, per component of the initial angular velocity
  bool restitution = false;       // materials with a random restitution in [0, 1] (else 0)
};

// A pile dropped from a jittered grid onto the ground (inside the bin): boxes of random sizes
// (0.04-0.18 m per side), spheres (radius 0.03-0.1 m), capsules (radius 0.02-0.06 m, length
// 0.05-0.2 m), cylinders (radius 0.03-0.1 m, height 0.04-0.2 m) and convex hulls of 10 random
// points (in an ellipsoid of semi-axes 0.04-0.1 m); uniformly random orientations, spins up to
// max_spin, densities 300-3000 kg/m³, friction materials 0.2-0.9; on_failure "continue".
nlohmann::json random_pile(const PileSettings& settings);

PileShapes parse_pile_shapes(const std::string& name);  // throws std::invalid_argument

struct ArticulationSettings {
  int links = 8;
  std::uint64_t seed = 1;
  bool tree =
      false;  // each link hangs from a random earlier link (or the world) instead of the last
  bool motors = true;  // a quarter of the hinges get a motor (false: a passive articulation)
  std::string integrator = "implicit_euler";
  double time_step = 0.01;  // s
  double duration = 5.0;    // s
};

// An articulation hung from the world under gravity at a random tilt: links that are boxes
// (square section 0.03-0.06 m) or capsules (radius 0.015-0.03 m) of random lengths 0.1-0.4 m,
// densities drawn from {100, 1000, 8000} kg/m³ (neighbouring mass ratios up to ~100 and more),
// each link bent up to 35° from its parent's direction; joints drawn in random order from ball,
// hinge about a random axis (half with a limit of [-0.3..-1.5, 0.3..1.5] rad, half with damping
// 0.01-0.1, a few with a motor), slider along a random axis with a ±5 cm limit, and fixed. A
// tree's links branch at 40-80° so that no two links start in contact. on_failure "continue".
nlohmann::json random_articulation(const ArticulationSettings& settings);

// A closed torus about the shape z axis through the origin, as Wavefront OBJ text: major radius
// `major` (m, to the tube's centre line), tube radius `minor`, `around` segments along the major
// circle and `tube` around the tube, vertices on the smooth torus, outward winding.
std::string torus_obj(double major, double minor, int around = 32, int tube = 12);

struct RingChainSettings {
  int links = 10;
  double major = 0.3;     // m
  double minor = 0.06;    // m
  double spacing = 0.45;  // m, between neighbouring centres
  // rad, the chain's line from the downward vertical, in the x-z plane: 0 hangs it straight down
  // (Rigid IPC's fixtures/3D/chain/10-links.json, which drops until its links pull taut and
  // settles), pi/2 lays it out horizontally (it falls and swings as a pendulum of 4 m).
  double tilt = 0.0;
  std::string mesh = "torus.obj";  // the torus_obj file, relative to the scene
  std::string integrator = "implicit_euler";
  double time_step = 0.01;  // s
  double duration = 10.0;   // s
};

// A chain of interlocking rings (Rigid IPC's fixtures/3D/chain): link 0 fixed at the origin, the
// others `spacing` apart along the line (sin tilt, 0, -cos tilt), every ring's plane containing
// the line and every other one turned 90° about it so that each passes through its neighbours'
// holes, hanging from link 0 under gravity; steel (7800 kg/m³), on_failure "continue", no ground.
nlohmann::json ring_chain(const RingChainSettings& settings);

// A closed L-shaped bar as OBJ text: the L of arms `a` (along x) and `b` (along y), both `t` thick,
// extruded by `depth` along z, centred on its bounding box; nonconvex along its inner corner.
std::string l_shape_obj(double a, double b, double t, double depth);

// A closed square block with a square hole through it, as OBJ text: outer side `outer`, hole side
// `hole`, height `height` along z, centred at the origin (the peg-in-hole fixture).
std::string holed_block_obj(double outer, double hole, double height);

// A closed hemispherical bowl as OBJ text: a shell between spheres of radius `outer` and
// `inner` about the origin, below the plane z = 0 (its rim), `rings` rings of latitude and
// `segments` around.
std::string bowl_obj(double outer, double inner, int rings = 8, int segments = 24);

// A spur gear as OBJ text: `teeth` trapezoidal teeth of module `module` (pitch radius
// module × teeth / 2, tips one module beyond it, roots 1.25 modules inside it; each tooth half the
// pitch wide at its root and a quarter at its tip, so that two gears of one module mesh with
// backlash), extruded by `thickness` along z, centred at the origin, tooth 0 along +x.
std::string gear_obj(int teeth, double module, double thickness);

struct MeshPileSettings {
  int bodies = 12;
  std::uint64_t seed = 1;
  double time_step = 1.0 / 60.0;  // s
  double duration = 1.0;          // s
};

// A pile of nonconvex bodies, each with its own mesh written to `directory` (mesh_<i>.obj, named
// in the scene by absolute path): rings (major radius 0.06-0.12 m, tube 0.015-0.035 m, 16 x 8
// segments) and L-shaped bars (arms 0.08-0.2 m, 0.03-0.06 m thick, 0.03-0.08 m deep), with every
// fourth body a box or a sphere as in random_pile; random orientations, spins up to 2 rad/s,
// densities 300-3000 kg/m³, friction 0.2-0.9, dropped from a jittered grid onto the ground;
// on_failure "continue".
nlohmann::json mesh_pile(const MeshPileSettings& settings, const std::string& directory);

}  // namespace tumble::scenegen
