// The triangles a body's shape is drawn with (`tumble view`, `tumble export --gltf`).
//
// Every shape becomes a closed, outward-wound TriangleMesh in its shape frame (mesh.hpp's
// conventions), then a SurfaceMesh with one normal per vertex: vertices are shared across edges
// whose faces meet at less than kCreaseAngle and split where they meet more sharply, so a box
// shows flat faces and a sphere a smooth surface from the same rule (the "auto smooth" of Blender
// and three.js's toCreasedNormals).
//
// What is drawn is what collides: a cylinder is its 32-sided collision prism (contact.md,
// "Cylinders"), a hull its hull, a mesh its triangles. Spheres and capsules, whose collision
// geometry is exact, are drawn with kRoundSegments around and kRoundSegments / 2 from pole to pole.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "tumble/body/mesh.hpp"
#include "tumble/body/rigid_body.hpp"

namespace tumble {

// Segments around a sphere or capsule (11.25°: its facets are 0.5 % of the radius inside the true
// surface, below a pixel for a body that fills a tenth of a 1000-pixel view).
inline constexpr int kRoundSegments = 32;
// Faces meeting at more than this are drawn with a sharp edge (rad, 40°): above the 11.25° between
// a round shape's facets, below the 90° of a box or a cylinder's rim.
inline constexpr double kCreaseAngle = 40.0 * 3.14159265358979323846 / 180.0;

struct SurfaceMesh {
  std::vector<Eigen::Vector3f> positions;               // shape frame (m)
  std::vector<Eigen::Vector3f> normals;                 // unit, outward, one per position
  std::vector<std::array<std::uint32_t, 3>> triangles;  // outward CCW winding
};

// The shape's surface as a closed, outward mesh in the shape frame; spheres and capsules with
// `round_segments` around (a multiple of 4).
TriangleMesh shape_triangles(const Shape& shape, int round_segments = kRoundSegments);

// Vertices with normals: each triangle corner gets the area-weighted mean of the normals of the
// faces around its vertex that lie within `crease_angle` of its own face's; corners with the same
// vertex and normal are one vertex.
SurfaceMesh with_crease_normals(const TriangleMesh& mesh, double crease_angle = kCreaseAngle);

inline SurfaceMesh surface_mesh(const Shape& shape, int round_segments = kRoundSegments) {
  return with_crease_normals(shape_triangles(shape, round_segments));
}

}  // namespace tumble
