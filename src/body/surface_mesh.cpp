#include "tumble/body/surface_mesh.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <map>
#include <numbers>
#include <utility>

#include "collision/collision_shape.hpp"
#include "tumble/assert.hpp"

namespace tumble {

namespace {

// A surface of revolution about z from a profile of (radius, z) points running from the top of
// the axis (radius 0) to its bottom (radius 0), `segments` around. The axis points are one vertex
// each (a fan); every other profile point is a ring whose first vertex lies on +x, as the
// collision prism's (collision_shape.cpp). Winding: (v1 - v0) × (v2 - v0) points out.
TriangleMesh revolved(const std::vector<Eigen::Vector2d>& profile, int segments) {
  TUMBLE_ASSERT(profile.size() >= 3 && profile.front().x() == 0.0 && profile.back().x() == 0.0,
                "a profile runs from the axis to the axis");
  TriangleMesh mesh;
  mesh.vertices.emplace_back(0.0, 0.0, profile.front().y());
  const int rings = static_cast<int>(profile.size()) - 2;
  for (int j = 1; j <= rings; ++j)
    for (int k = 0; k < segments; ++k) {
      const double angle = 2.0 * std::numbers::pi * k / segments;
      mesh.vertices.emplace_back(profile[j].x() * std::cos(angle), profile[j].x() * std::sin(angle),
                                 profile[j].y());
    }
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.emplace_back(0.0, 0.0, profile.back().y());
  auto ring = [segments](int j, int k) { return 1 + (j - 1) * segments + k % segments; };
  for (int k = 0; k < segments; ++k) {
    mesh.triangles.push_back({0, ring(1, k), ring(1, k + 1)});
    for (int j = 1; j < rings; ++j) {
      mesh.triangles.push_back({ring(j, k), ring(j + 1, k), ring(j + 1, k + 1)});
      mesh.triangles.push_back({ring(j, k), ring(j + 1, k + 1), ring(j, k + 1)});
    }
    mesh.triangles.push_back({ring(rings, k), bottom, ring(rings, k + 1)});
  }
  return mesh;
}

// A sphere of `radius` whose upper half is raised by `half_length` and lower half lowered by it
// (a capsule; 0: a sphere), `segments` around and segments / 2 latitude steps from pole to pole.
TriangleMesh rounded(double radius, double half_length, int segments) {
  const int latitudes = segments / 2;
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i <= latitudes; ++i) {
    const double polar = std::numbers::pi * i / latitudes;  // from the +z pole
    const double z = radius * std::cos(polar);
    const double r = i == 0 || i == latitudes ? 0.0 : radius * std::sin(polar);
    if (2 * i == latitudes) {  // the equator: the two ends of the capsule's straight part
      profile.emplace_back(r, half_length);
      if (half_length > 0.0) profile.emplace_back(r, -half_length);
      continue;
    }
    profile.emplace_back(r, z + (2 * i < latitudes ? half_length : -half_length));
  }
  return revolved(profile, segments);
}

Eigen::Vector3d face_normal(const TriangleMesh& mesh, const std::array<int, 3>& t) {
  const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(t[0])];
  return (mesh.vertices[static_cast<size_t>(t[1])] - a)
      .cross(mesh.vertices[static_cast<size_t>(t[2])] - a);  // twice the area, outward
}

}  // namespace

TriangleMesh shape_triangles(const Shape& shape, int round_segments) {
  TUMBLE_ASSERT(round_segments >= 4 && round_segments % 4 == 0,
                "a multiple of 4 (an equator between two halves)");
  struct Visitor {
    int segments;
    TriangleMesh operator()(const SphereShape& s) const { return rounded(s.radius, 0.0, segments); }
    TriangleMesh operator()(const CapsuleShape& s) const {
      return rounded(s.radius, 0.5 * s.length, segments);
    }
    TriangleMesh operator()(const CylinderShape& s) const {
      const double r = s.radius, z = 0.5 * s.height;
      return revolved({{0.0, z}, {r, z}, {r, -z}, {0.0, -z}}, kCylinderSides);
    }
    TriangleMesh operator()(const BoxShape& s) const {
      std::vector<Eigen::Vector3d> corners;
      for (int i = 0; i < 8; ++i)
        corners.push_back(0.5 * Eigen::Vector3d((i & 1) ? s.size.x() : -s.size.x(),
                                                (i & 2) ? s.size.y() : -s.size.y(),
                                                (i & 4) ? s.size.z() : -s.size.z()));
      return convex_hull(corners);
    }
    TriangleMesh operator()(const ConvexHullShape& s) const { return s.hull; }
    TriangleMesh operator()(const MeshShape& s) const { return s.mesh; }
  };
  return std::visit(Visitor{round_segments}, shape);
}

SurfaceMesh with_crease_normals(const TriangleMesh& mesh, double crease_angle) {
  std::vector<Eigen::Vector3d> area_normals;  // per face, length twice the area
  std::vector<std::vector<size_t>> faces_at(mesh.vertices.size());
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    area_normals.push_back(face_normal(mesh, mesh.triangles[f]));
    for (const int v : mesh.triangles[f]) faces_at[static_cast<size_t>(v)].push_back(f);
  }
  const double cos_crease = std::cos(crease_angle);
  SurfaceMesh surface;
  // (vertex, normal's bits) -> index: corners that gathered the same faces (in the same order,
  // faces_at's) have bit-identical normals.
  std::map<std::pair<int, std::array<float, 3>>, std::uint32_t> index_of;
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Eigen::Vector3d own = area_normals[f].normalized();
    std::array<std::uint32_t, 3> triangle{};
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles[f][static_cast<size_t>(c)];
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const size_t g : faces_at[static_cast<size_t>(v)])
        if (area_normals[g].normalized().dot(own) >= cos_crease) sum += area_normals[g];
      const Eigen::Vector3f normal = sum.normalized().cast<float>();
      const std::pair<int, std::array<float, 3>> key{v, {normal.x(), normal.y(), normal.z()}};
      auto [it, inserted] =
          index_of.try_emplace(key, static_cast<std::uint32_t>(surface.positions.size()));
      if (inserted) {
        surface.positions.push_back(mesh.vertices[static_cast<size_t>(v)].cast<float>());
        surface.normals.push_back(normal);
      }
      triangle[static_cast<size_t>(c)] = it->second;
    }
    surface.triangles.push_back(triangle);
  }
  return surface;
}

}  // namespace tumble
