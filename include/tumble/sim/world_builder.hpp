// Building a World in code the way a scene file builds it (docs/scenes.md): the JSON reader
// (io/scene.cpp) checks each key's type and range, then maps a scene onto these same calls, so a
// world holds the same bodies, terms and settings whichever way it was made (Jolt's
// BodyCreationSettings -> BodyInterface::CreateBody). What a hand-built World{} would otherwise
// skip lives here: mass properties from the density or mass, the inertia override, the shape
// origin -> centre of mass conversion of the state and of attachment points, default spring
// lengths and joint anchors, the placement of joints by their initial coordinate, the gravity
// terms, the Newton length scale and the check that no two bodies touch at the start.
//
//   tumble::WorldBuilder builder;
//   builder.world().ground = tumble::GroundPlane{};
//   tumble::BodySettings box;
//   box.name = "box";
//   box.shape = tumble::BoxShape{{0.2, 0.2, 0.2}};
//   box.position = {0, 0, 0.5};
//   builder.add_body(box);
//   tumble::Simulation simulation(builder.build());
//
// Defaults are the settings structs' (World, IntegrationSettings, ContactSettings,
// kDefaultDensity, kDefaultFriction...), which the scene reader and docs/scenes.md use too.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tumble/body/mass_properties.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/energy/joint.hpp"
#include "tumble/energy/point_pair.hpp"
#include "tumble/sim/world.hpp"

namespace tumble {

// One body as a scene gives it (docs/scenes.md, "Bodies"), in SI units.
struct BodySettings {
  std::string name;  // unique; not empty, not "world", no commas, double quotes or controls
  Shape shape = SphereShape{0.1};  // a scene must give one; this default only makes the struct
                                   // usable as it is
  std::optional<double> density;           // kg/m³; kDefaultDensity when neither it nor mass
  std::optional<double> mass;              // kg; excludes density
  std::optional<Eigen::Vector3d> inertia;  // principal moments about the centre of mass along
                                           // the shape axes (kg m²), replacing the shape's
  Eigen::Vector3d position = Eigen::Vector3d::Zero();          // of the shape origin, world (m)
  Eigen::Matrix3d orientation = Eigen::Matrix3d::Identity();   // shape frame -> world
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();          // of the shape origin, world (m/s)
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // world (rad/s)
  bool fixed = false;                        // never moves: no velocity, no gravity
  double friction = kDefaultFriction;        // Coulomb coefficient of its material
  double restitution = kDefaultRestitution;  // of its material, in [0, 1]
};

// A spring between two body points (docs/scenes.md, "Springs"): E = ½ k (l - L)², damping c.
struct SpringSettings {
  int body_a = kWorld;  // body indices (WorldBuilder::add_body) or kWorld
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();  // shape frame from the shape origin (m)
  int body_b = kWorld;
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();
  double stiffness = 0.0;             // k, N/m (> 0)
  std::optional<double> rest_length;  // L, m; the initial distance of the points when absent
  double damping = 0.0;               // c, N s/m
};

// A constant world-frame force at a body point and a constant world-frame torque (docs/scenes.md,
// "Forces").
struct ForceSettings {
  int body = kWorld;                                 // a non-fixed body
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // N m
  std::optional<Eigen::Vector3d> point;  // shape frame from the origin (m); the centre of mass
};

// A joint between two bodies (docs/scenes.md, "Joints"; docs/joints.md). Points are in a body's
// shape frame from its shape origin (world coordinates for kWorld); frames map the shape frame to
// the anchor frame's axes (z: a hinge's or slider's axis).
struct JointSettings {
  JointType type = JointType::ball;
  int body_a = kWorld;
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();
  Eigen::Matrix3d frame_a = Eigen::Matrix3d::Identity();
  int body_b = kWorld;
  // Side a's anchor at the initial configuration when absent (the joint starts closed).
  std::optional<Eigen::Vector3d> point_b;
  std::optional<Eigen::Matrix3d> frame_b;
  // Hinge and slider only: the coordinate at the start (rad or m; body_b and the bodies beyond it
  // are turned or moved there by build()), a limit, a motor, a PD drive and damping.
  std::optional<double> initial;
  struct Limit {
    double lower = 0.0, upper = 0.0;  // rad or m
  };
  std::optional<Limit> limit;
  struct Motor {
    double speed = 0.0;       // rad/s or m/s
    double max_effort = 0.0;  // N m or N (> 0)
  };
  std::optional<Motor> motor;
  struct Drive {
    double target = 0.0;     // rad or m
    double stiffness = 0.0;  // N m/rad or N/m (> 0)
  };
  std::optional<Drive> drive;
  double damping = 0.0;  // N m s/rad or N s/m
};

// A setting the builder refuses. field() names it: a BodySettings member ("name", "shape", "mass",
// "density", "inertia"; "" for the body as a whole), a SpringSettings or ForceSettings member
// ("body_a", "body_b", "stiffness", "rest_length", "damping", "body"; "" for the term as a whole),
// a JointSettings member ("body_a", "body_b", "initial", "limit", "motor.max_torque", ...; "" for
// the joint as a whole) or, from build(), "bodies[i]" or "joints[i].initial". The builder checks
// what a scene file implies beyond its keys' types and ranges (which the scene reader checks with
// their JSON paths first): a hand-built shape must itself be a valid solid (positive lengths,
// docs/scenes.md "shape").
class BuildError : public std::invalid_argument {
 public:
  BuildError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

// A body name's rules (not empty, not "world", no commas, double quotes or control characters:
// it is a field of trajectory.csv). Throws BuildError ("name").
void check_body_name(const std::string& name);

// The shape's mass properties at density 1 kg/m³.
MassProperties unit_mass_properties(const Shape& shape);

// The body the settings describe: its mass properties (the shape's at `density`, kDefaultDensity
// when neither density nor mass is given, or scaled to `mass`; `inertia` replaces the moments,
// which must satisfy the triangle inequality of a rigid body) and its state at the centre of
// mass: x_com = position + R c, v_com = velocity + ω × (R c). Throws BuildError.
RigidBody make_body(const BodySettings& settings);

class WorldBuilder {
 public:
  // Gravity, ground, materials of the ground, contact and integration settings: set here before
  // build(). Bodies and terms go through the calls below.
  World& world() { return world_; }
  const World& world() const { return world_; }

  // Adds make_body(settings); returns its index. Throws BuildError ("name") for a name already
  // taken.
  int add_body(const BodySettings& settings);

  // A point given in body's shape frame from its shape origin (world coordinates for kWorld), as
  // the terms store it: from the centre of mass.
  PointAttachment attachment(int body, const Eigen::Vector3d& point) const;

  // Adds the spring's term (its points from the centre of mass). Throws BuildError: two ends on
  // one body, no moving end, k not positive, L or c negative.
  void add_spring(const SpringSettings& settings);
  // The distance between the spring's points in the current configuration: its rest length when
  // none is given.
  double initial_length(const SpringSettings& settings) const;
  // Adds the force's term. Throws BuildError ("body") unless it acts on a moving body.
  void add_force(const ForceSettings& settings);

  // Adds the joint's constraint and, for a hinge or slider, its limit, motor and drive/damping
  // terms (stiffness and motor smoothing are set by Simulation). Throws BuildError: both sides on
  // one body, no moving side, a coordinate option on a ball or fixed joint, `initial` moving a
  // fixed body_b, a limit with lower > upper or not holding the initial coordinate, a motor's
  // effort or a drive's stiffness not positive, negative damping.
  void add_joint(const JointSettings& settings);
  // Side b's anchor point and frame when the settings give none: side a's at the current
  // configuration, in body_b's shape frame (from its origin) or the world's.
  std::pair<Eigen::Vector3d, Eigen::Matrix3d> default_side_b(const JointSettings& settings) const;

  // The Newton length scale when none is given: the largest bounding radius of a moving body
  // (1 m without one), so that the joint tolerance and the convergence test are relative to the
  // scene's size.
  double default_length_scale() const;

  // The world: the joints with an `initial` coordinate placed (in the order added: body_b and
  // every body beyond it, reachable through the other joints but not through body_a, turned about
  // the hinge axis through side a's anchor or moved along the slider axis; a closed loop cannot
  // be placed), gravity terms for every moving body, solver.length_scale (`length_scale`, else the
  // default above), and the check that no two bodies touch or overlap at the start (the barrier
  // is infinite at zero gap; jointed pairs are not checked). Throws BuildError ("bodies[i]") for
  // an overlap and ("joints[i].initial") for a placement through a closed loop; the builder is
  // then as it was, so that the settings can be corrected and build() called again. After a
  // successful build() the builder is empty.
  World build(std::optional<double> length_scale = std::nullopt);

 private:
  World world_;
  struct Placement {
    std::size_t joint;
    double change;  // initial - the coordinate as added, rad or m
  };
  std::vector<Placement> placements_;
  static void place_joints(World& world, const std::vector<Placement>& placements);
  // Throws BuildError (`field`) unless `body` is kWorld or a body's index.
  void check_body(int body, const char* field) const;
};

}  // namespace tumble
