#include "tumble/sim/world.hpp"

#include <algorithm>

namespace tumble {

int World::body_index(const std::string& name) const {
  for (size_t i = 0; i < bodies.size(); ++i)
    if (bodies[i].name == name) return static_cast<int>(i);
  return kWorld;
}

Poses current_poses(const World& world) {
  Poses poses(world.bodies.size());
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    poses[i].x = world.bodies[i].position;
    poses[i].R0 = world.bodies[i].R0;
    poses[i].omega = world.bodies[i].omega;
  }
  return poses;
}

std::vector<std::pair<int, int>> jointed_body_pairs(const World& world) {
  std::vector<std::pair<int, int>> pairs;
  for (const JointConstraintTerm& joint : world.terms.joints)
    pairs.emplace_back(joint.a.body, joint.b.body);
  return pairs;
}

void add_gravity_terms(World& world) {
  for (size_t i = 0; i < world.bodies.size(); ++i) {
    if (world.bodies[i].fixed || world.gravity.isZero(0.0)) continue;
    world.terms.gravity.push_back({static_cast<int>(i), world.bodies[i].mass, world.gravity});
  }
}

namespace {
double max_vertex_distance(const TriangleMesh& mesh, const Eigen::Vector3d& com) {
  double r = 0.0;
  for (const Eigen::Vector3d& v : mesh.vertices) r = std::max(r, (v - com).norm());
  return r;
}
}  // namespace

double bounding_radius(const RigidBody& body) {
  struct Radius {
    const Eigen::Vector3d& com;
    double operator()(const SphereShape& s) const { return s.radius + com.norm(); }
    double operator()(const BoxShape& s) const { return 0.5 * s.size.norm() + com.norm(); }
    double operator()(const CapsuleShape& s) const {
      return s.radius + 0.5 * s.length + com.norm();
    }
    double operator()(const CylinderShape& s) const {
      return Eigen::Vector2d(s.radius, 0.5 * s.height).norm() + com.norm();
    }
    double operator()(const ConvexHullShape& s) const { return max_vertex_distance(s.hull, com); }
    double operator()(const MeshShape& s) const { return max_vertex_distance(s.mesh, com); }
  };
  return std::visit(Radius{body.center_of_mass}, body.shape);
}

}  // namespace tumble
