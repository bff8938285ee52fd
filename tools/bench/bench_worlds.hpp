// Worlds shared by the benchmarks (tools/bench/bench_*.cpp).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "tumble/body/mass_properties.hpp"
#include "tumble/sim/world.hpp"

namespace tumble_bench {

// A box of density 1000 kg/m³ with its mass properties.
inline tumble::RigidBody box_body(const std::string& name, const Eigen::Vector3d& size) {
  const tumble::MassProperties box = tumble::box_mass_properties(size, 1000.0);
  tumble::RigidBody body;
  body.name = name;
  body.shape = tumble::BoxShape{size};
  body.mass = box.mass;
  body.second_moment = box.second_moment;
  body.inertia = box.inertia;
  return body;
}

// A square grid of 0.1 m boxes joined by springs, its top row hung from world
// points.
inline tumble::World spring_grid(int bodies) {
  tumble::World world;
  world.gravity = Eigen::Vector3d(0, 0, -9.81);
  world.settings.time_step = 0.01;
  world.settings.newton.length_scale = 0.1;
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(bodies))));
  const double spacing = 0.3;
  for (int i = 0; i < bodies; ++i) {
    tumble::RigidBody body = box_body("b" + std::to_string(i), Eigen::Vector3d(0.1, 0.1, 0.1));
    body.position = Eigen::Vector3d(spacing * (i % side), 0.05 * (i % 3), -spacing * (i / side));
    world.bodies.push_back(body);
  }
  auto spring = [&](int a, int b, const Eigen::Vector3d& world_point) {
    tumble::SpringTerm s;
    s.a = {a, Eigen::Vector3d(0.05, 0.05, 0.05)};
    s.b = b == tumble::kWorld ? tumble::PointAttachment{tumble::kWorld, world_point}
                              : tumble::PointAttachment{b, Eigen::Vector3d(-0.05, -0.05, -0.05)};
    s.stiffness = 2000.0;
    s.rest_length = 0.15;
    s.damping = 1.0;
    world.terms.springs.push_back(s);
  };
  for (int i = 0; i < bodies; ++i) {
    if (i % side + 1 < side && i + 1 < bodies) spring(i, i + 1, Eigen::Vector3d::Zero());
    if (i + side < bodies) spring(i, i + side, Eigen::Vector3d::Zero());
    if (i < side)
      spring(i, tumble::kWorld,
             world.bodies[static_cast<size_t>(i)].position + Eigen::Vector3d(0, 0, 0.3));
  }
  tumble::add_gravity_terms(world);
  return world;
}

}  // namespace tumble_bench
