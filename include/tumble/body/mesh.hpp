// Closed triangle meshes: the type, loading from Wavefront OBJ, validation, and the convex hull of
// a point set.
//
// A TriangleMesh describes the boundary of a solid. Triangles are wound counter-clockwise when
// seen from outside (right-hand rule: (v1 - v0) × (v2 - v0) points out of the solid), so the
// signed volume (divergence theorem) is positive.
//
// "Closed" means: every edge is shared by exactly two triangles, which traverse it in opposite
// directions (an oriented 2-manifold without boundary). This is the condition under which the
// divergence-theorem integrals of mass_properties.hpp are the integrals over the enclosed solid.
// Self-intersections are not detected.
#pragma once

#include <Eigen/Core>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace tumble {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  // indices into vertices, outward CCW winding
};

// A mesh that cannot be used as the boundary of a solid (unreadable file, bad syntax, open or
// degenerate surface, ...). The message names the file (or "mesh" for in-memory meshes) and the
// problem.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A closed mesh whose |signed volume| is at most kDegenerateVolumeRatio * L^3, L the largest edge
// of its bounding box, is treated as degenerate (flat): no solid to integrate over.
inline constexpr double kDegenerateVolumeRatio = 1e-10;

// Loads an OBJ file as a closed solid.
//  * Faces are triangulated by tinyobjloader; all objects/groups of the file form one mesh.
//  * Vertex records (`v x y z [...]`) are re-read strictly with std::from_chars (correctly rounded
//    doubles): the packaged tinyobjloader stores floats and turns unparsable numbers into 0.
//  * Vertices no face refers to are dropped. If the faces as written do not form a closed
//    surface, vertices with bit-identical positions are merged and the check is repeated (files
//    that repeat a vertex per face are accepted; parts that merely touch stay separate); faces
//    that then repeat a vertex (zero area) are dropped. Vertex numbers in error messages are the
//    1-based numbers of the file.
//  * Orientation: the triangles must be consistently oriented (see "closed" above). If the total
//    signed volume is negative (the whole surface is inside-out), every triangle is flipped and
//    the mesh is accepted; if it is degenerate (see kDegenerateVolumeRatio) it is an error.
// Throws MeshError, whose message contains `path`, when the file is unreadable, malformed, has no
// faces, refers to a vertex that does not exist, has a non-finite coordinate, a triangle with a
// repeated vertex, is not closed or is degenerate.
TriangleMesh load_obj(const std::string& path);

// Convex hull of a point set (Bullet's btConvexHullComputer for the combinatorics; the hull's
// vertices are the input points themselves, bit for bit). Planar hull faces are fan-triangulated;
// the result is closed with outward winding. Throws MeshError if there are fewer than 4 points, a
// point is not finite, or all points are (numerically) coplanar.
TriangleMesh convex_hull(const std::vector<Eigen::Vector3d>& points);

// Signed volume enclosed by the triangles (divergence theorem: sum of the signed volumes of the
// tetrahedra (c, v0, v1, v2), c the vertex centroid). Positive for a closed, outward mesh.
// Indices are assumed valid.
double signed_volume(const TriangleMesh& mesh);

// Checks that the indices are in range, no triangle repeats a vertex, and the mesh is closed and
// consistently oriented; throws MeshError with a message starting with `name` otherwise. Does not
// check the sign of the volume.
void check_closed(const TriangleMesh& mesh, const std::string& name = "mesh");

}  // namespace tumble
