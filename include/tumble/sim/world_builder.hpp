// Building a World in code the way a scene file builds it (docs/scenes.md): the JSON reader
// (io/scene.cpp) maps a scene's keys onto these same calls, so a world holds the same bodies,
// terms and settings whichever way it was made (Jolt's BodyCreationSettings ->
// BodyInterface::CreateBody). What a hand-built World{} would otherwise skip lives here: mass
// properties from the density or mass, the inertia override, the shape origin -> centre of mass
// conversion of the state and of attachment points, the gravity terms, the Newton length scale
// and the check that no two bodies touch at the start.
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

#include "tumble/body/mass_properties.hpp"
#include "tumble/body/rigid_body.hpp"
#include "tumble/energy/point_pair.hpp"
#include "tumble/sim/world.hpp"

namespace tumble {

// One body as a scene gives it (docs/scenes.md, "Bodies"), in SI units.
struct BodySettings {
  std::string name;  // unique; not empty, not "world", no commas, double quotes or controls
  Shape shape = SphereShape{0.1};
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

// A setting the builder refuses. field() names it: a BodySettings member ("name", "mass",
// "density", "inertia"; "" for the body as a whole), a SpringSettings or ForceSettings member
// ("stiffness", "body"; "" for the term as a whole) or, from build(), "bodies[i]".
class BuildError : public std::invalid_argument {
 public:
  BuildError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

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

  // The Newton length scale when none is given: the largest bounding radius of a moving body
  // (1 m without one), so that the joint tolerance and the convergence test are relative to the
  // scene's size.
  double default_length_scale() const;

  // The world: gravity terms for every moving body, solver.length_scale (`length_scale`, else the
  // default above), and the check that no two bodies touch or overlap at the start (the barrier
  // is infinite at zero gap; jointed pairs are not checked). Throws BuildError ("bodies[i]") for
  // an overlap. The builder is empty afterwards.
  World build(std::optional<double> length_scale = std::nullopt);

 private:
  World world_;
};

}  // namespace tumble
