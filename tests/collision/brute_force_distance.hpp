// An oracle for distances that shares nothing with the library's closest-feature code: a shape as
// a convex core (a point, a segment or a triangulated polytope) in the world plus a rounding
// radius, and the distance of two cores by brute force over all their feature pairs (used by
// test_shape_pairs.cpp and test_time_of_impact.cpp).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "collision/collision_shape.hpp"
#include "collision_test_helpers.hpp"
#include "tumble/collision/ground_plane.hpp"

namespace tumble::collision_test {

// The shape as a convex core (a point, a segment or a triangulated polytope) in the world plus a
// rounding radius, for the brute-force distance below.
struct Core {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
  std::vector<std::pair<int, int>> edges;
  double radius = 0.0;
};

inline Core core_of(const RigidBody& body, const BodyPose& pose) {
  Core core;
  TriangleMesh mesh;
  if (const auto* sphere = std::get_if<SphereShape>(&body.shape)) {
    core.radius = sphere->radius;
    mesh.vertices = {Eigen::Vector3d::Zero()};
  } else if (const auto* capsule = std::get_if<CapsuleShape>(&body.shape)) {
    core.radius = capsule->radius;
    mesh.vertices = {Eigen::Vector3d(0, 0, -0.5 * capsule->length),
                     Eigen::Vector3d(0, 0, 0.5 * capsule->length)};
    core.edges = {{0, 1}};
  } else if (const auto* box = std::get_if<BoxShape>(&body.shape)) {
    mesh = box_mesh(box->size);
  } else if (const auto* cylinder = std::get_if<CylinderShape>(&body.shape)) {
    std::vector<Eigen::Vector3d> points;
    for (int k = 0; k < kCylinderSides; ++k) {
      const double angle = 2.0 * std::numbers::pi * k / kCylinderSides;
      for (double z : {-0.5 * cylinder->height, 0.5 * cylinder->height})
        points.emplace_back(cylinder->radius * std::cos(angle), cylinder->radius * std::sin(angle),
                            z);
    }
    mesh = convex_hull(points);
  } else if (const auto* hull = std::get_if<ConvexHullShape>(&body.shape)) {
    mesh = hull->hull;
  } else {
    mesh = std::get<MeshShape>(body.shape).mesh;
  }
  // The pose is the centre of mass's; the shape origin is at x - R c.
  for (const Eigen::Vector3d& v : mesh.vertices)
    core.vertices.push_back(pose.x + pose.rotation() * (v - body.center_of_mass));
  core.triangles = mesh.triangles;
  for (const auto& t : mesh.triangles)
    for (int e = 0; e < 3; ++e) {
      const int i = t[static_cast<size_t>(e)], j = t[static_cast<size_t>((e + 1) % 3)];
      if (i < j) core.edges.emplace_back(i, j);  // each edge of a closed mesh once
    }
  return core;
}

// The distance of two disjoint convex cores: the closest pair lies on a vertex against a
// vertex, edge or triangle of the other, or on two edges; all of them are tried.
inline double brute_force_distance(const Core& a, const Core& b) {
  double best = INFINITY;
  for (int side = 0; side < 2; ++side) {
    const Core& p = side == 0 ? a : b;
    const Core& q = side == 0 ? b : a;
    for (const Eigen::Vector3d& v : p.vertices) {
      for (const Eigen::Vector3d& w : q.vertices) best = std::min(best, (v - w).norm());
      for (const auto& [i, j] : q.edges)
        best = std::min(best, point_segment_distance(v, q.vertices[static_cast<size_t>(i)],
                                                     q.vertices[static_cast<size_t>(j)]));
      for (const auto& t : q.triangles)
        best = std::min(best, point_triangle_distance(v, q.vertices[static_cast<size_t>(t[0])],
                                                      q.vertices[static_cast<size_t>(t[1])],
                                                      q.vertices[static_cast<size_t>(t[2])]));
    }
  }
  for (const auto& [i, j] : a.edges)
    for (const auto& [k, l] : b.edges)
      best = std::min(best, segment_segment_distance(a.vertices[static_cast<size_t>(i)],
                                                     a.vertices[static_cast<size_t>(j)],
                                                     b.vertices[static_cast<size_t>(k)],
                                                     b.vertices[static_cast<size_t>(l)]));
  return best - a.radius - b.radius;
}

// The distance of a core from the ground plane: its lowest vertex (a linear function is least at
// a vertex of a convex core) less the rounding radius.
inline double ground_distance(const Core& core, const GroundPlane& ground) {
  double best = INFINITY;
  for (const Eigen::Vector3d& v : core.vertices)
    best = std::min(best, ground.normal.dot(v) - ground.height);
  return best - core.radius;
}

}  // namespace tumble::collision_test
