// Side-by-side benchmark of Tumble against Bullet's btDiscreteDynamicsWorld and MuJoCo
// (tools/bench/compare_engines.cpp; results in docs/benchmarks.md).
//
// A scene is described once, engine-neutrally (SceneSpec); every engine builds it through an
// adapter with the same small interface (Engine): step once at the fixed step h, report every
// body's pose and velocity. The quality criteria (compare_engines.cpp) only ever see those
// states, so every engine is judged by the same code.
#pragma once

#include "tumble/sim/world.hpp"

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace compare {

struct BodySpec {
  enum class Kind { box, sphere, capsule, cylinder, hull } kind = Kind::box;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box: full edge lengths
  double radius = 0.0;                             // sphere, capsule, cylinder
  double length = 0.0;  // capsule: its cylindrical part; cylinder: its height (shape z axis)
  std::vector<Eigen::Vector3d> points;  // hull: the vertices of its convex hull, shape frame
  double density = 1000.0;              // kg/m³
  double mass = 0.0;                    // from Tumble's mass properties
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  // shape frame (a hull's is not 0)
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the centre of mass, shape frame
  std::optional<double> friction;  // Coulomb coefficient of the body's material (else the scene's)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();          // centre of mass, world
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();      // shape frame -> world
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();          // initial, centre of mass, world
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // initial, world
};

// A ball joint: point_a on body a and point_b on body b (shape frame, relative to the centre of
// mass) coincide; b = -1 is the world (point_b in world coordinates).
struct BallJointSpec {
  int a = 0;
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();
  int b = -1;
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();
};

// mixed_pile: a pile of issue 11's generator (tools/scenegen), all shapes, in a bin of walls.
enum class SceneKind { stack, pile, mixed_pile, chain };

struct SceneSpec {
  std::string name;   // tower, pyramid, pile, pile1000, pile10000, mixed1000, chain, chain_accurate
  std::string title;  // for the table
  SceneKind kind = SceneKind::stack;
  std::vector<BodySpec> bodies;
  std::vector<BallJointSpec> joints;
  std::vector<BodySpec> walls;  // fixed boxes: not stepped, not judged (their contacts are)
  bool ground = false;          // the plane z = 0, solid below
  Eigen::Vector3d gravity = Eigen::Vector3d(0, 0, -9.81);
  double friction = 0.5;  // Coulomb coefficient of the ground and of bodies without their own
  double duration = 1.0;  // simulated seconds
  bool accurate = false;  // chain: also bound the energy lost (numerical damping)
  // A run takes minutes (compare_engines.cpp, kLargeSceneRules): of Tumble's integrators only
  // implicit Euler runs, and the sweep ends at the first passing step or the second time-out.
  bool large = false;
};

struct BodyState {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // centre of mass, world
  Eigen::Vector3d w = Eigen::Vector3d::Zero();  // angular velocity, world
};

class Engine {
 public:
  virtual ~Engine() = default;
  virtual void step() = 0;
  // Poses and velocities after the last step (may do bookkeeping work: not timed).
  virtual void state(std::vector<BodyState>& states) = 0;
  // Tumble: steps whose Newton solve did not converge; MuJoCo: contacts or constraint rows
  // dropped because the preallocated buffers were full.
  virtual long nonconverged() const { return 0; }
};

std::unique_ptr<Engine> make_tumble(const SceneSpec& scene, double h,
                                    tumble::Integrator integrator);
std::unique_ptr<Engine> make_bullet(const SceneSpec& scene, double h, int iterations);
std::string bullet_version();
#ifdef TUMBLE_COMPARE_MUJOCO
// timeconst: the contact solref time constant (MuJoCo's default 0.02 s; clamped to >= 2h).
std::unique_ptr<Engine> make_mujoco(const SceneSpec& scene, double h, double timeconst);
std::string mujoco_version();
#endif

// Tumble's exact geometry as the referee: smallest signed distance between any two bodies (or a
// body and the ground) over the given states, jointed pairs excluded; +inf if nothing is within
// 1 cm.
class Referee {
 public:
  explicit Referee(const SceneSpec& scene);
  ~Referee();
  double min_distance(const std::vector<BodyState>& states) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace compare
