// Tumble adapter of the engine comparison, and the referee (Tumble's exact distance queries).
#include <algorithm>
#include <cmath>
#include <limits>

#include "compare_engines.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/body/mesh.hpp"
#include "tumble/collision/collision_world.hpp"
#include "tumble/sim/simulation.hpp"

namespace compare {

namespace {

tumble::RigidBody tumble_body(const BodySpec& spec, const std::string& name, double friction) {
  tumble::RigidBody body;
  body.name = name;
  tumble::MassProperties props;
  switch (spec.kind) {
    case BodySpec::Kind::box:
      body.shape = tumble::BoxShape{spec.size};
      props = tumble::box_mass_properties(spec.size, spec.density);
      break;
    case BodySpec::Kind::sphere:
      body.shape = tumble::SphereShape{spec.radius};
      props = tumble::sphere_mass_properties(spec.radius, spec.density);
      break;
    case BodySpec::Kind::capsule:
      body.shape = tumble::CapsuleShape{spec.radius, spec.length};
      props = tumble::capsule_mass_properties(spec.radius, spec.length, spec.density);
      break;
    case BodySpec::Kind::cylinder:
      body.shape = tumble::CylinderShape{spec.radius, spec.length};
      props = tumble::cylinder_mass_properties(spec.radius, spec.length, spec.density);
      break;
    case BodySpec::Kind::hull: {
      tumble::ConvexHullShape hull{tumble::convex_hull(spec.points)};
      props = tumble::mesh_mass_properties(hull.hull, spec.density);
      body.shape = std::move(hull);
      break;
    }
  }
  body.friction = spec.friction.value_or(friction);
  body.mass = props.mass;
  body.center_of_mass = props.center_of_mass;
  body.second_moment = props.second_moment;
  body.inertia = props.inertia;
  body.position = spec.position;
  body.R0 = spec.rotation;
  body.velocity = spec.velocity;
  body.angular_velocity = spec.angular_velocity;
  return body;
}

// The dynamic bodies first (their indices are the scene's), then the walls, fixed.
tumble::World tumble_world(const SceneSpec& scene, double h, tumble::Integrator integrator) {
  tumble::World world;
  world.gravity = scene.gravity;
  if (scene.ground) world.ground = tumble::GroundPlane{};
  world.ground_friction = scene.friction;
  world.settings.time_step = h;
  world.settings.integrator = integrator;
  double length_scale = 0.0;
  for (std::size_t i = 0; i < scene.bodies.size(); ++i) {
    world.bodies.push_back(
        tumble_body(scene.bodies[i], "body" + std::to_string(i), scene.friction));
    length_scale = std::max(length_scale, tumble::bounding_radius(world.bodies.back()));
  }
  for (std::size_t i = 0; i < scene.walls.size(); ++i) {
    world.bodies.push_back(tumble_body(scene.walls[i], "wall" + std::to_string(i), scene.friction));
    world.bodies.back().fixed = true;
  }
  for (const BallJointSpec& spec : scene.joints) {
    tumble::JointConstraintTerm joint;
    joint.type = tumble::JointType::ball;
    joint.a = {spec.a, spec.point_a, Eigen::Matrix3d::Identity()};
    joint.b = {spec.b < 0 ? tumble::kWorld : spec.b, spec.point_b, Eigen::Matrix3d::Identity()};
    world.terms.joints.push_back(joint);
  }
  tumble::add_gravity_terms(world);
  // As the scene loader's default: the largest bounding radius of the dynamic bodies.
  world.settings.newton.length_scale = length_scale > 0.0 ? length_scale : 1.0;
  world.settings.on_failure = tumble::FailurePolicy::continue_;
  return world;
}

class TumbleEngine final : public Engine {
 public:
  TumbleEngine(const SceneSpec& scene, double h, tumble::Integrator integrator)
      : sim_(tumble_world(scene, h, integrator)), dynamic_(scene.bodies.size()) {}

  void step() override {
    const tumble::StepReport report = sim_.step();
    if (!report.newton.converged) ++nonconverged_;
  }

  void state(std::vector<BodyState>& states) override {
    const auto& bodies = sim_.world().bodies;
    states.resize(dynamic_);
    for (std::size_t i = 0; i < dynamic_; ++i) {
      const tumble::RigidBody& body = bodies[i];
      states[i].x = body.position;
      states[i].R = tumble::BodyPose{body.position, body.R0, body.omega}.rotation();
      states[i].v = body.velocity;
      states[i].w = body.angular_velocity;
    }
  }

  long nonconverged() const override { return nonconverged_; }

 private:
  tumble::Simulation sim_;
  std::size_t dynamic_;  // the scene's bodies, before the walls
  long nonconverged_ = 0;
};

}  // namespace

std::unique_ptr<Engine> make_tumble(const SceneSpec& scene, double h,
                                    tumble::Integrator integrator) {
  return std::make_unique<TumbleEngine>(scene, h, integrator);
}

struct Referee::Impl {
  explicit Impl(const tumble::World& world)
      : collision(world.bodies, world.ground, tumble::jointed_body_pairs(world)) {
    for (const tumble::RigidBody& body : world.bodies)
      if (body.fixed) walls.push_back({body.position, body.R0});
  }
  tumble::CollisionWorld collision;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Matrix3d>> walls;  // after the scene's bodies
};

Referee::Referee(const SceneSpec& scene)
    : impl_(std::make_unique<Impl>(tumble_world(scene, 0.01, tumble::Integrator::implicit_euler))) {
}
Referee::~Referee() = default;

double Referee::min_distance(const std::vector<BodyState>& states) const {
  tumble::Poses poses(states.size() + impl_->walls.size());
  for (std::size_t i = 0; i < states.size(); ++i) {
    poses[i].x = states[i].x;
    poses[i].R0 = states[i].R;
  }
  for (std::size_t i = 0; i < impl_->walls.size(); ++i) {
    poses[states.size() + i].x = impl_->walls[i].first;
    poses[states.size() + i].R0 = impl_->walls[i].second;
  }
  return impl_->collision.min_distance(poses, 0.01);
}

}  // namespace compare
