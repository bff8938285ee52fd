// A convex polytope as the contact generator needs it: vertices, planar faces and edges, with the
// incidences between them, in the shape frame.
//
// Hull meshes come fan-triangulated (tumble::convex_hull), so coplanar triangles are merged back
// into one polygonal face: a box face must be one quad, or a box resting on it would get three
// of its four corners from the triangle under the support vertex.
//
// Degenerate polytopes are used for the cores of rounded shapes and for mesh triangles:
//   point     1 vertex, no edges, no faces          (sphere core)
//   segment   2 vertices, 1 edge, no faces          (capsule core)
//   triangle  3 vertices, 3 edges, 2 faces (front and back), flat = true
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "tumble/body/mesh.hpp"

namespace tumble {

struct PolytopeFace {
  Eigen::Vector3d normal;     // outward unit normal
  std::vector<int> vertices;  // counter-clockwise seen from outside (right-hand rule about normal)
  std::vector<int> edges;     // edges[k] joins vertices[k] and vertices[k + 1] (cyclically)
};

struct ConvexPolytope {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<PolytopeFace> faces;
  std::vector<std::array<int, 2>> edges;       // vertex indices
  std::vector<std::array<int, 2>> edge_faces;  // the two faces meeting at each edge (if any)
  std::vector<std::vector<int>> vertex_faces;  // faces around each vertex
  // Whether a vertex / edge may generate a contact. Static meshes switch off the features inside
  // flat regions and along concave edges (see collision_mesh.hpp); everything else keeps them on.
  std::vector<bool> vertex_active;
  std::vector<bool> edge_active;
  // A two-faced flat polytope (a mesh triangle): its edges' Gauss-map arcs join antipodal
  // normals, so the Gauss-map pruning of the separating-axis test does not apply.
  bool flat = false;
};

// The polytope bounded by a closed, convex triangle mesh: triangles whose normals agree to
// 1e-10 (in 1 - cos) are merged into one face. The mesh must be convex and closed.
ConvexPolytope polytope_from_convex_mesh(const TriangleMesh& convex);

// Axis-aligned box with full edge lengths `size`, centred at the origin.
ConvexPolytope box_polytope(const Eigen::Vector3d& size);

// A single point / a segment (degenerate polytopes without faces).
ConvexPolytope point_polytope(const Eigen::Vector3d& p);
ConvexPolytope segment_polytope(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1);

// A triangle with vertices counter-clockwise about its front normal; two faces (front, back).
ConvexPolytope triangle_polytope(const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
                                 const Eigen::Vector3d& v2);

// Index of the vertex maximising direction · v (the lowest index among exact ties, so that the
// result is a function of the input only).
int support_vertex(const ConvexPolytope& polytope, const Eigen::Vector3d& direction);

}  // namespace tumble
