// The surfaces `tumble view` and `tumble export --gltf` draw (body/surface_mesh.hpp), for every
// shape type at random sizes: closed and outward (mesh.hpp's check), on the shape's surface,
// enclosing its volume (exactly for polytopes, within the facets' chord error for round shapes),
// with unit outward normals that are flat on a box and smooth on a sphere.
#include "tumble/body/surface_mesh.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "collision/collision_shape.hpp"

namespace tumble {
namespace {

constexpr double kPi = std::numbers::pi;

// How far a vertex of the drawn surface is from where it belongs on the shape (0 there), for the
// shapes with a formula.
double off_surface(const Shape& shape, const Eigen::Vector3d& p) {
  if (const auto* s = std::get_if<SphereShape>(&shape)) return std::abs(p.norm() - s->radius);
  if (const auto* c = std::get_if<CapsuleShape>(&shape)) {
    const double z = std::clamp(p.z(), -0.5 * c->length, 0.5 * c->length);
    return std::abs((p - Eigen::Vector3d(0, 0, z)).norm() - c->radius);
  }
  if (const auto* c = std::get_if<CylinderShape>(&shape)) {
    // The collision prism's vertices: on a cap plane, at its centre or at a corner (radius r).
    const double rho = p.head<2>().norm();
    return std::abs(std::abs(p.z()) - 0.5 * c->height) + std::min(rho, std::abs(rho - c->radius));
  }
  if (const auto* b = std::get_if<BoxShape>(&shape)) {
    return (p.cwiseAbs() - 0.5 * b->size).cwiseAbs().maxCoeff();  // its corners
  }
  return 0.0;
}

TEST(SurfaceMesh, EveryShapeIsClosedOnItsSurfaceAndEnclosesItsVolume) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> size(0.01, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    const double r = size(rng), l = size(rng), h = size(rng);
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 10; ++i) points.push_back(Eigen::Vector3d::Random() * size(rng));
    const std::vector<std::pair<Shape, double>> shapes = {
        {SphereShape{r}, 4.0 / 3 * kPi * r * r * r},
        {CapsuleShape{r, l}, 4.0 / 3 * kPi * r * r * r + kPi * r * r * l},
        {CylinderShape{r, h},
         0.5 * kCylinderSides * r * r * std::sin(2 * kPi / kCylinderSides) * h},
        {BoxShape{Eigen::Vector3d(r, l, h)}, r * l * h},
        {ConvexHullShape{convex_hull(points)}, signed_volume(convex_hull(points))},
    };
    for (const auto& [shape, volume] : shapes) {
      SCOPED_TRACE("trial " + std::to_string(trial) + ", shape " + std::to_string(shape.index()));
      const TriangleMesh mesh = shape_triangles(shape);
      EXPECT_NO_THROW(check_closed(mesh));
      double worst = 0.0;
      for (const Eigen::Vector3d& v : mesh.vertices) worst = std::max(worst, off_surface(shape, v));
      EXPECT_LT(worst, 1e-12 * (r + l + h));
      const bool round = std::holds_alternative<SphereShape>(shape) ||
                         std::holds_alternative<CapsuleShape>(shape);  // facets inside the surface
      const double enclosed = signed_volume(mesh);
      if (round) {
        EXPECT_LT(enclosed, volume);
        // Every facet's plane is at least r cos²(π/n) from the centre (half the latitude and the
        // longitude step): the mesh holds the shape shrunk to that radius.
        const double c2 = std::pow(std::cos(kPi / kRoundSegments), 2);
        const double shrunk =
            std::holds_alternative<SphereShape>(shape)
                ? 4.0 / 3 * kPi * std::pow(r * c2, 3)
                : 4.0 / 3 * kPi * std::pow(r * c2, 3) + kPi * std::pow(r * c2, 2) * l;
        EXPECT_GT(enclosed, shrunk);
      } else {
        EXPECT_NEAR(enclosed, volume, 1e-12 * volume);
      }
    }
  }
}

TEST(SurfaceMesh, HullsAndMeshesAreTheirOwnTriangles) {
  // A hull's vertices are the points it was made of; a mesh file's solid keeps its volume (the
  // regular hexagonal prism of tests/data: circumradius 1, height 2, volume 3√3).
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> coordinate(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 30; ++i)
    points.emplace_back(coordinate(rng), coordinate(rng), coordinate(rng));
  const TriangleMesh hull = shape_triangles(ConvexHullShape{convex_hull(points)});
  EXPECT_NO_THROW(check_closed(hull));
  for (const Eigen::Vector3d& v : hull.vertices)
    EXPECT_NE(std::find(points.begin(), points.end(), v), points.end());
  const std::string file = std::string(TUMBLE_TEST_DATA_DIR) + "/meshes/hexagonal_prism.obj";
  const TriangleMesh prism = shape_triangles(MeshShape{file, load_obj(file)});
  EXPECT_NO_THROW(check_closed(prism));
  EXPECT_NEAR(signed_volume(prism), 3.0 * std::sqrt(3.0), 1e-12);
  const SurfaceMesh surface = with_crease_normals(prism);
  EXPECT_EQ(surface.positions.size(), 2u * 6 + 4u * 6);  // hexagons flat, sides split at 60°
}

TEST(SurfaceMesh, NormalsAreUnitOutwardFlatOnABoxAndSmoothOnASphere) {
  const std::vector<Shape> shapes = {SphereShape{0.3}, CapsuleShape{0.1, 0.5},
                                     CylinderShape{0.2, 0.1}, BoxShape{Eigen::Vector3d(1, 2, 3)}};
  for (const Shape& shape : shapes) {
    SCOPED_TRACE("shape " + std::to_string(shape.index()));
    const SurfaceMesh surface = surface_mesh(shape);
    ASSERT_EQ(surface.positions.size(), surface.normals.size());
    for (const auto& t : surface.triangles) {
      for (const std::uint32_t i : t) ASSERT_LT(i, surface.positions.size());
      const Eigen::Vector3f a = surface.positions[t[0]];
      const Eigen::Vector3f face =
          (surface.positions[t[1]] - a).cross(surface.positions[t[2]] - a).normalized();
      // Each corner's normal leans towards its face's outward side (convex shapes: and away
      // from the centre).
      for (const std::uint32_t i : t) {
        EXPECT_NEAR(surface.normals[i].norm(), 1.0f, 1e-6f);
        EXPECT_GT(surface.normals[i].dot(face), std::cos(kCreaseAngle) - 1e-6);
        EXPECT_GT(surface.normals[i].dot(surface.positions[i]), 0.0f);
      }
    }
  }
  // A box: 24 vertices (3 per corner), normals along the axes.
  const SurfaceMesh box = surface_mesh(BoxShape{Eigen::Vector3d(1, 2, 3)});
  EXPECT_EQ(box.positions.size(), 24u);
  for (const Eigen::Vector3f& n : box.normals) EXPECT_NEAR(n.cwiseAbs().maxCoeff(), 1.0f, 1e-6f);
  // A sphere: one vertex per point, its normal within the facet angle of the radial direction.
  const SurfaceMesh sphere = surface_mesh(SphereShape{0.3});
  EXPECT_EQ(sphere.positions.size(), shape_triangles(SphereShape{0.3}).vertices.size());
  for (size_t i = 0; i < sphere.positions.size(); ++i)
    EXPECT_GT(sphere.normals[i].dot(sphere.positions[i].normalized()),
              std::cos(2 * kPi / kRoundSegments));
  // A cylinder: its rims split (cap normals and side normals), its sides smooth.
  const SurfaceMesh cylinder = surface_mesh(CylinderShape{0.2, 0.1});
  EXPECT_EQ(cylinder.positions.size(), 2u * (1 + 2 * kCylinderSides));
}

}  // namespace
}  // namespace tumble
