// Tumble adapter of the engine comparison, and the referee (Tumble's exact distance queries).
#include <algorithm>
#include <cmath>
#include <limits>

#include "compare_engines.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/collision/collision_world.hpp"
#include "tumble/sim/simulation.hpp"

namespace compare {

namespace {

tumble::World tumble_world(const SceneSpec& scene, double h, tumble::Integrator integrator) {
  tumble::World world;
  world.gravity = scene.gravity;
  if (scene.ground) world.ground = tumble::GroundPlane{};
  world.ground_friction = scene.friction;
  world.settings.time_step = h;
  world.settings.integrator = integrator;
  double length_scale = 0.0;
  for (std::size_t i = 0; i < scene.bodies.size(); ++i) {
    const BodySpec& spec = scene.bodies[i];
    tumble::RigidBody body;
    body.name = "body" + std::to_string(i);
    tumble::MassProperties props;
    if (spec.kind == BodySpec::Kind::box) {
      body.shape = tumble::BoxShape{spec.size};
      props = tumble::box_mass_properties(spec.size, spec.density);
    } else {
      body.shape = tumble::SphereShape{spec.radius};
      props = tumble::sphere_mass_properties(spec.radius, spec.density);
    }
    body.friction = scene.friction;
    body.mass = props.mass;
    body.second_moment = props.second_moment;
    body.inertia = props.inertia;
    body.position = spec.position;
    body.R0 = spec.rotation;
    world.bodies.push_back(body);
    length_scale = std::max(length_scale, tumble::bounding_radius(world.bodies.back()));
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
      : sim_(tumble_world(scene, h, integrator)) {}

  void step() override {
    const tumble::StepReport report = sim_.step();
    if (!report.newton.converged) ++nonconverged_;
  }

  void state(std::vector<BodyState>& states) override {
    const auto& bodies = sim_.world().bodies;
    states.resize(bodies.size());
    for (std::size_t i = 0; i < bodies.size(); ++i) {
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
  long nonconverged_ = 0;
};

}  // namespace

std::unique_ptr<Engine> make_tumble(const SceneSpec& scene, double h,
                                    tumble::Integrator integrator) {
  return std::make_unique<TumbleEngine>(scene, h, integrator);
}

struct Referee::Impl {
  explicit Impl(const tumble::World& world)
      : collision(world.bodies, world.ground, tumble::jointed_body_pairs(world)) {}
  tumble::CollisionWorld collision;
};

Referee::Referee(const SceneSpec& scene)
    : impl_(std::make_unique<Impl>(tumble_world(scene, 0.01, tumble::Integrator::implicit_euler))) {
}
Referee::~Referee() = default;

double Referee::min_distance(const std::vector<BodyState>& states) const {
  tumble::Poses poses(states.size());
  for (std::size_t i = 0; i < states.size(); ++i) {
    poses[i].x = states[i].x;
    poses[i].R0 = states[i].R;
  }
  return impl_->collision.min_distance(poses, 0.01);
}

}  // namespace compare
