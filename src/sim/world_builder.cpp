#include "tumble/sim/world_builder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include "tumble/collision/collision_world.hpp"

namespace tumble {

namespace {

// Shortest round-trip text of the numbers ("[1,2,4]"), as the scene file would show them.
std::string vector_text(const Eigen::Vector3d& v) {
  std::string text = "[";
  for (int i = 0; i < 3; ++i) {
    char number[32];
    const auto result = std::to_chars(number, number + sizeof number, v[i]);
    text.append(number, result.ptr);
    text += i < 2 ? "," : "]";
  }
  return text;
}

}  // namespace

MassProperties unit_mass_properties(const Shape& shape) {
  struct Visitor {
    MassProperties operator()(const SphereShape& s) const {
      return sphere_mass_properties(s.radius, 1.0);
    }
    MassProperties operator()(const BoxShape& s) const { return box_mass_properties(s.size, 1.0); }
    MassProperties operator()(const CapsuleShape& s) const {
      return capsule_mass_properties(s.radius, s.length, 1.0);
    }
    MassProperties operator()(const CylinderShape& s) const {
      return cylinder_mass_properties(s.radius, s.height, 1.0);
    }
    MassProperties operator()(const ConvexHullShape& s) const {
      return mesh_mass_properties(s.hull, 1.0);
    }
    MassProperties operator()(const MeshShape& s) const {
      return mesh_mass_properties(s.mesh, 1.0);
    }
  };
  return std::visit(Visitor{}, shape);
}

void check_body_name(const std::string& name) {
  if (name.empty() || name == "world")
    throw BuildError("name", "expected a non-empty name other than \"world\" (reserved)");
  // The name is a field of trajectory.csv: no separators, quotes or control characters.
  if (std::any_of(name.begin(), name.end(), [](char c) {
        return c == ',' || c == '"' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
      }))
    throw BuildError("name", "expected a name without commas, double quotes or control characters");
}

RigidBody make_body(const BodySettings& settings) {
  RigidBody body;
  body.name = settings.name;
  check_body_name(body.name);
  if (settings.density && settings.mass)
    throw BuildError("", "expected either \"density\" or \"mass\", not both");
  body.shape = settings.shape;
  MassProperties unit;
  try {
    unit = unit_mass_properties(settings.shape);
  } catch (const std::exception& e) {  // a mesh that is not a closed solid
    throw BuildError("shape", std::string("expected a solid: ") + e.what());
  }
  const std::string mass_field = settings.mass ? "mass" : "density";
  const double value = settings.mass ? *settings.mass : settings.density.value_or(kDefaultDensity);
  if (!(value > 0.0) || !std::isfinite(value))
    throw BuildError(mass_field, std::string("expected a positive number (") +
                                     (settings.mass ? "kg" : "kg/m^3") + ")");
  const double mass = settings.mass ? *settings.mass : value * unit.mass;
  // A huge density or mass overflows the mass or the inertia (a size of 1e308 m gave "with_mass:
  // mass must be positive and finite, got inf"); a tiny one underflows them.
  const auto mass_failure = [&](const std::string& what) {
    return BuildError(mass_field,
                      "expected a value giving a finite, positive mass and inertia with this "
                      "shape, got " +
                          what);
  };
  if (!(std::isfinite(mass) && mass > 0.0)) {
    char text[48];
    std::snprintf(text, sizeof text, "a mass of %g kg", mass);
    throw mass_failure(text);
  }
  const MassProperties props = with_mass(unit, mass);
  const Eigen::Vector3d principal = props.principal_moments;
  if (!settings.inertia && !(props.inertia.allFinite() && principal.minCoeff() > 0.0))
    throw mass_failure("principal moments " + vector_text(principal) +
                       " kg m^2 (a shape too thin for its length loses its small moments)");
  body.fixed = settings.fixed;
  body.friction = settings.friction;
  body.restitution = settings.restitution;
  body.mass = props.mass;
  body.center_of_mass = props.center_of_mass;
  body.second_moment = props.second_moment;
  body.inertia = props.inertia;
  if (settings.inertia) {
    // Principal moments along the shape axes replace the shape's inertia (a measured body, or a
    // reference case such as the torque-free tumbling test). A rigid mass distribution has
    // J = ½ tr(I) 1 - I ⪰ 0, which is the triangle inequality I_i ≤ I_j + I_k.
    const Eigen::Vector3d moments = *settings.inertia;
    if (!moments.allFinite() || !(moments.minCoeff() > 0.0))
      throw BuildError("inertia",
                       "expected 3 positive numbers (kg m^2), got " + vector_text(moments));
    const Eigen::Vector3d second_moments = Eigen::Vector3d::Constant(0.5 * moments.sum()) - moments;
    if (second_moments.minCoeff() < -1e-12 * moments.sum())
      throw BuildError("inertia",
                       "expected principal moments with each at most the sum of the other two "
                       "(triangle inequality of a rigid body), got " +
                           vector_text(moments));
    body.inertia = moments.asDiagonal();
    body.second_moment = second_moments.cwiseMax(0.0).asDiagonal();
  }
  body.R0 = settings.orientation;
  body.angular_velocity = settings.angular_velocity;
  if (body.fixed && (!settings.velocity.isZero(0.0) || !body.angular_velocity.isZero(0.0)))
    throw BuildError("", "a fixed body cannot have a velocity or angular_velocity");
  // The scene gives the shape origin and its velocity; the state is the centre of mass.
  const Eigen::Vector3d com_offset = body.R0 * body.center_of_mass;
  body.position = settings.position + com_offset;
  body.velocity = settings.velocity + body.angular_velocity.cross(com_offset);
  return body;
}

int WorldBuilder::add_body(const BodySettings& settings) {
  RigidBody body = make_body(settings);
  if (world_.body_index(body.name) != kWorld)
    throw BuildError("name", "duplicate body name \"" + body.name + "\"");
  world_.bodies.push_back(std::move(body));
  return static_cast<int>(world_.bodies.size()) - 1;
}

void WorldBuilder::check_body(int body, const char* field) const {
  if (body != kWorld && (body < 0 || static_cast<size_t>(body) >= world_.bodies.size()))
    throw BuildError(field, "expected the index of a body or kWorld, got " + std::to_string(body));
}

PointAttachment WorldBuilder::attachment(int body, const Eigen::Vector3d& point) const {
  check_body(body, "body");
  if (body == kWorld) return {kWorld, point};
  return {body, point - world_.bodies.at(static_cast<size_t>(body)).center_of_mass};
}

namespace {

SpringTerm spring_term(const WorldBuilder& builder, const SpringSettings& settings) {
  SpringTerm spring;
  spring.a = builder.attachment(settings.body_a, settings.point_a);
  spring.b = builder.attachment(settings.body_b, settings.point_b);
  return spring;
}

bool moves(const World& world, int body) {
  return body != kWorld && !world.bodies.at(static_cast<size_t>(body)).fixed;
}

}  // namespace

double WorldBuilder::initial_length(const SpringSettings& settings) const {
  check_body(settings.body_a, "body_a");
  check_body(settings.body_b, "body_b");
  return spring_term(*this, settings).length(current_poses(world_));
}

void WorldBuilder::add_spring(const SpringSettings& settings) {
  check_body(settings.body_a, "body_a");
  check_body(settings.body_b, "body_b");
  if (settings.body_a == settings.body_b)
    throw BuildError("",
                     "expected a spring between two different bodies (or a body and \"world\")");
  if (!moves(world_, settings.body_a) && !moves(world_, settings.body_b))
    throw BuildError("", "expected at least one non-fixed body");
  if (!(settings.stiffness > 0.0) || !std::isfinite(settings.stiffness))
    throw BuildError("stiffness", "expected a positive number (N/m)");
  SpringTerm spring = spring_term(*this, settings);
  spring.stiffness = settings.stiffness;
  spring.rest_length =
      settings.rest_length ? *settings.rest_length : spring.length(current_poses(world_));
  if (!(spring.rest_length >= 0.0) || !std::isfinite(spring.rest_length))
    throw BuildError("rest_length", "expected a non-negative number (m)");
  spring.damping = settings.damping;
  if (!(spring.damping >= 0.0) || !std::isfinite(spring.damping))
    throw BuildError("damping", "expected a non-negative number (N s/m)");
  world_.terms.springs.push_back(spring);
}

void WorldBuilder::add_force(const ForceSettings& settings) {
  if (settings.body == kWorld || settings.body < 0 ||
      static_cast<size_t>(settings.body) >= world_.bodies.size())
    throw BuildError("body", "expected the index of a body");
  const RigidBody& body = world_.bodies[static_cast<size_t>(settings.body)];
  if (body.fixed)
    throw BuildError("body", "expected a non-fixed body, \"" + body.name + "\" is fixed");
  ForceTerm force;
  force.body = settings.body;
  force.force = settings.force;
  force.torque = settings.torque;
  force.point =
      settings.point ? attachment(settings.body, *settings.point).point : Eigen::Vector3d::Zero();
  world_.terms.forces.push_back(force);
}

namespace {

// A joint side's anchor in the world: its point (shape frame from the shape origin, or world) and
// its frame (shape frame -> anchor axes, or world).
Eigen::Vector3d anchor_world_point(const World& world, int body, const Eigen::Vector3d& point) {
  if (body == kWorld) return point;
  const RigidBody& rb = world.bodies.at(static_cast<size_t>(body));
  return rb.position + rb.R0 * (point - rb.center_of_mass);
}
Eigen::Matrix3d anchor_world_frame(const World& world, int body, const Eigen::Matrix3d& frame) {
  return body == kWorld ? frame
                        : Eigen::Matrix3d(world.bodies.at(static_cast<size_t>(body)).R0 * frame);
}

}  // namespace

std::pair<Eigen::Vector3d, Eigen::Matrix3d> WorldBuilder::default_side_b(
    const JointSettings& settings) const {
  check_body(settings.body_a, "body_a");
  check_body(settings.body_b, "body_b");
  const Eigen::Vector3d world_point = anchor_world_point(world_, settings.body_a, settings.point_a);
  const Eigen::Matrix3d world_frame = anchor_world_frame(world_, settings.body_a, settings.frame_a);
  if (settings.body_b == kWorld) return {world_point, world_frame};
  const RigidBody& rb = world_.bodies.at(static_cast<size_t>(settings.body_b));
  return {rb.R0.transpose() * (world_point - rb.position) + rb.center_of_mass,
          rb.R0.transpose() * world_frame};
}

void WorldBuilder::add_joint(const JointSettings& settings) {
  check_body(settings.body_a, "body_a");
  check_body(settings.body_b, "body_b");
  if (settings.body_a == settings.body_b)
    throw BuildError("", "expected a joint between two different bodies (or a body and \"world\")");
  if (!moves(world_, settings.body_a) && !moves(world_, settings.body_b))
    throw BuildError("", "expected at least one non-fixed body");
  const JointType type = settings.type;
  const bool has_coordinate = type == JointType::hinge || type == JointType::slider;
  if (!has_coordinate) {
    if (settings.initial) throw BuildError("initial", "only a hinge or a slider has an initial");
    if (settings.limit) throw BuildError("limit", "only a hinge or a slider has a limit");
    if (settings.motor) throw BuildError("motor", "only a hinge or a slider has a motor");
    if (settings.drive) throw BuildError("drive", "only a hinge or a slider has a drive");
    if (settings.damping != 0.0)
      throw BuildError("damping", "only a hinge or a slider has a damping");
  }
  const auto [default_point_b, default_frame_b] = default_side_b(settings);
  JointConstraintTerm joint;
  joint.type = type;
  joint.a = {settings.body_a, attachment(settings.body_a, settings.point_a).point,
             settings.frame_a};
  joint.b = {settings.body_b,
             attachment(settings.body_b, settings.point_b.value_or(default_point_b)).point,
             settings.frame_b.value_or(default_frame_b)};
  world_.terms.joints.push_back(joint);
  if (!has_coordinate) return;

  const bool hinge = type == JointType::hinge;
  const std::string unit = hinge ? "rad" : "m";
  const JointCoordinate coordinate{type, joint.a, joint.b,
                                   static_cast<int>(world_.terms.joints.size()) - 1};
  // The coordinate at the start (each coordinate term's Data::reference), once placed.
  double reference = coordinate.value(current_poses(world_), 0.0);
  if (settings.initial) {
    if (!moves(world_, joint.b.body))
      throw BuildError("initial", "expected body_b to be a non-fixed body (initial moves it)");
    placements_.push_back({world_.terms.joints.size() - 1, *settings.initial - reference});
    reference = *settings.initial;
  }
  if (settings.limit) {
    JointLimitTerm limit;
    limit.coordinate = coordinate;
    limit.lower = settings.limit->lower;
    limit.upper = settings.limit->upper;
    limit.data.reference = reference;
    if (!(limit.lower <= limit.upper)) throw BuildError("limit", "expected lower <= upper");
    if (reference < limit.lower || reference > limit.upper)
      throw BuildError("limit", "expected the initial joint " +
                                    std::string(hinge ? "angle" : "position") + " (" +
                                    std::to_string(reference) + " " + unit + ") within the limit");
    world_.terms.joint_limits.push_back(limit);
  }
  if (settings.motor) {
    if (!(settings.motor->max_effort > 0.0))
      throw BuildError(hinge ? "motor.max_torque" : "motor.max_force",
                       std::string("expected a positive number (") + (hinge ? "N m" : "N") + ")");
    JointMotorTerm motor;
    motor.coordinate = coordinate;
    motor.speed = settings.motor->speed;
    motor.max_effort = settings.motor->max_effort;
    motor.data.reference = reference;
    world_.terms.joint_motors.push_back(motor);
  }
  JointSpringTerm spring;
  spring.coordinate = coordinate;
  spring.data.reference = reference;
  if (settings.drive) {
    if (!(settings.drive->stiffness > 0.0))
      throw BuildError("drive.stiffness", std::string("expected a positive number (") +
                                              (hinge ? "N m/rad" : "N/m") + ")");
    spring.target = settings.drive->target;
    spring.stiffness = settings.drive->stiffness;
  }
  if (!(settings.damping >= 0.0))
    throw BuildError("damping", std::string("expected a non-negative number (") +
                                    (hinge ? "N m s/rad" : "N s/m") + ")");
  spring.damping = settings.damping;
  if (spring.stiffness > 0.0 || spring.damping > 0.0) world_.terms.joint_springs.push_back(spring);
}

// Places each joint with an `initial` coordinate, in the order added: body_b and every body
// beyond it (reachable from body_b through the other joints, not through body_a) turn about the
// hinge axis through side a's anchor, or move along the slider axis, by the change of
// coordinate. Joints within the moved bodies move rigidly with them, so they stay closed;
// velocities stay as given.
void WorldBuilder::place_joints(World& world, const std::vector<Placement>& placements) {
  const std::vector<JointConstraintTerm>& joints = world.terms.joints;
  for (const Placement& placement : placements) {
    const JointConstraintTerm& joint = joints[placement.joint];
    std::vector<char> beyond(world.bodies.size(), 0);
    std::vector<int> open{joint.b.body};
    beyond[static_cast<size_t>(joint.b.body)] = 1;
    while (!open.empty()) {
      const int body = open.back();
      open.pop_back();
      for (size_t k = 0; k < joints.size(); ++k) {
        if (k == placement.joint) continue;
        const int next = joints[k].a.body == body   ? joints[k].b.body
                         : joints[k].b.body == body ? joints[k].a.body
                                                    : body;
        if (next == body || (next != kWorld && beyond[static_cast<size_t>(next)] != 0)) continue;
        if (next == joint.a.body || next == kWorld || world.bodies[static_cast<size_t>(next)].fixed)
          throw BuildError("joints[" + std::to_string(placement.joint) + "].initial",
                           "expected the bodies beyond body_b to be free of body_a, the world and "
                           "fixed bodies, but joints[" +
                               std::to_string(k) +
                               "] joins them (a closed loop cannot be placed by one coordinate)");
        beyond[static_cast<size_t>(next)] = 1;
        open.push_back(next);
      }
    }
    Eigen::Vector3d anchor = joint.a.point;
    Eigen::Vector3d axis = joint.a.frame.col(2);
    if (joint.a.body != kWorld) {
      const RigidBody& a = world.bodies[static_cast<size_t>(joint.a.body)];
      anchor = a.position + a.R0 * joint.a.point;
      axis = a.R0 * joint.a.frame.col(2);
    }
    const Eigen::Matrix3d turn =
        joint.type == JointType::hinge
            ? Eigen::Matrix3d(Eigen::AngleAxisd(placement.change, axis.normalized()))
            : Eigen::Matrix3d::Identity();
    const Eigen::Vector3d shift = joint.type == JointType::slider
                                      ? Eigen::Vector3d(placement.change * axis.normalized())
                                      : Eigen::Vector3d::Zero();
    for (size_t i = 0; i < world.bodies.size(); ++i) {
      if (beyond[i] == 0) continue;
      RigidBody& body = world.bodies[i];
      body.position = anchor + turn * (body.position - anchor) + shift;
      body.R0 = turn * body.R0;
    }
  }
}

double WorldBuilder::default_length_scale() const {
  double length_scale = 0.0;
  for (const RigidBody& body : world_.bodies)
    if (!body.fixed) length_scale = std::max(length_scale, bounding_radius(body));
  return length_scale == 0.0 ? 1.0 : length_scale;
}

World WorldBuilder::build(std::optional<double> length_scale) {
  World world = world_;  // the builder stays as it was if this throws
  place_joints(world, placements_);
  add_gravity_terms(world);
  world.settings.newton.length_scale = length_scale ? *length_scale : default_length_scale();
  // The contact barrier is infinite at zero gap: a world whose bodies touch or interpenetrate at
  // the start has no finite energy, so it is refused here rather than failing in the first step.
  const CollisionWorld collision(world.bodies, world.ground, jointed_body_pairs(world));
  for (const Contact& contact :
       collision.contacts(current_poses(world), world.contact.activation_distance)) {
    if (contact.gap > 0.0) continue;
    auto side = [&](int body) {
      return body == kWorld ? std::string("the ground")
                            : "bodies[" + std::to_string(body) + "] (\"" +
                                  world.bodies[static_cast<size_t>(body)].name + "\")";
    };
    char gap[32];
    std::snprintf(gap, sizeof gap, "%.3g", contact.gap);
    throw BuildError("bodies[" + std::to_string(contact.body_a) + "]",
                     "expected bodies apart at the start, but it overlaps " + side(contact.body_b) +
                         " (gap " + gap + " m)");
  }
  world_ = World{};
  placements_.clear();
  return world;
}

}  // namespace tumble
