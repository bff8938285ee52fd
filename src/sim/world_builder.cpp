#include "tumble/sim/world_builder.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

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

RigidBody make_body(const BodySettings& settings) {
  RigidBody body;
  body.name = settings.name;
  if (body.name.empty() || body.name == "world")
    throw BuildError("name", "expected a non-empty name other than \"world\" (reserved)");
  // The name is a field of trajectory.csv: no separators, quotes or control characters.
  if (std::any_of(body.name.begin(), body.name.end(), [](char c) {
        return c == ',' || c == '"' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
      }))
    throw BuildError("name", "expected a name without commas, double quotes or control characters");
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

PointAttachment WorldBuilder::attachment(int body, const Eigen::Vector3d& point) const {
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
  return spring_term(*this, settings).length(current_poses(world_));
}

void WorldBuilder::add_spring(const SpringSettings& settings) {
  if (settings.body_a == settings.body_b)
    throw BuildError("",
                     "expected a spring between two different bodies (or a body and \"world\")");
  if (!moves(world_, settings.body_a) && !moves(world_, settings.body_b))
    throw BuildError("", "expected at least one non-fixed body");
  if (!(settings.stiffness > 0.0) || !std::isfinite(settings.stiffness))
    throw BuildError("stiffness", "expected a positive number (N/m)");
  SpringTerm spring = spring_term(*this, settings);
  spring.stiffness = settings.stiffness;
  spring.rest_length = settings.rest_length ? *settings.rest_length : initial_length(settings);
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

double WorldBuilder::default_length_scale() const {
  double length_scale = 0.0;
  for (const RigidBody& body : world_.bodies)
    if (!body.fixed) length_scale = std::max(length_scale, bounding_radius(body));
  return length_scale == 0.0 ? 1.0 : length_scale;
}

World WorldBuilder::build(std::optional<double> length_scale) {
  add_gravity_terms(world_);
  world_.settings.newton.length_scale = length_scale ? *length_scale : default_length_scale();
  // The contact barrier is infinite at zero gap: a world whose bodies touch or interpenetrate at
  // the start has no finite energy, so it is refused here rather than failing in the first step.
  const CollisionWorld collision(world_.bodies, world_.ground, jointed_body_pairs(world_));
  for (const Contact& contact :
       collision.contacts(current_poses(world_), world_.contact.activation_distance)) {
    if (contact.gap > 0.0) continue;
    auto side = [&](int body) {
      return body == kWorld ? std::string("the ground")
                            : "bodies[" + std::to_string(body) + "] (\"" +
                                  world_.bodies[static_cast<size_t>(body)].name + "\")";
    };
    char gap[32];
    std::snprintf(gap, sizeof gap, "%.3g", contact.gap);
    throw BuildError("bodies[" + std::to_string(contact.body_a) + "]",
                     "expected bodies apart at the start, but it overlaps " + side(contact.body_b) +
                         " (gap " + gap + " m)");
  }
  World world = std::move(world_);
  world_ = World{};
  return world;
}

}  // namespace tumble
