// Primitive pairs: the contact barrier's view of two convex cores (IPC, Li et al. 2020, Sec. 4).
//
// The barrier acts on the distance of every pair of boundary primitives closer than the
// activation distance d̂, measured on the geometry of the configuration asked about:
//   vertex–face   a vertex of one core and a face polygon of the other: distance from a point to a
//                 convex polygon (the plane inside it, its edges and corners outside: C¹, as the
//                 distance to a convex set is);
//   edge–edge     an edge of each core: distance between the segments (C¹ unless parallel), times
//                 IPC's mollifier m(x), x = |e_a × e_b|², which goes to zero (C¹) as the edges turn
//                 parallel, where their distance has a kink;
//   vertex–edge   a sphere centre or a capsule end against a capsule segment (cores without faces);
//   vertex–vertex two sphere centres;
//   vertex–plane  every core vertex against the ground.
// The smallest of these distances is the exact distance of the two cores, so the barrier sees
// every approach; pairs near a shared feature count it more than once (a vertex near an edge of a
// box is near both faces), which is continuous: every pair enters at d̂, where its barrier and its
// first two derivatives vanish. Such a pair is found once per face or edge that leads to it and is
// listed once, with that count as its multiplicity (the same energy, computed once: two face-
// to-face boxes meet corner to corner 40 times, as 4 pairs). Gaps subtract the rounding radius
// (sphere, capsule).
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "collision/collision_shape.hpp"
#include "collision/convex_polytope.hpp"
#include "tumble/collision/ground_plane.hpp"
#include "tumble/energy/contact.hpp"
#include "tumble/energy/primitive_distance.hpp"

namespace tumble {

struct PrimitivePair {
  Eigen::Vector3d pa;      // closest point on A's core, world
  Eigen::Vector3d pb;      // closest point on B's core (or the ground), world
  Eigen::Vector3d normal;  // unit, from B to A: (pa - pb) / |pa - pb|
  double gap = 0.0;        // |pa - pb| - radius
  // The distance function of the pair's closest-point region, its vectors in world coordinates
  // (side 0: A, side 1: B).
  PrimitiveDistance distance;
  // Edge–edge pairs: the edge vectors (world) and ε_x of the mollifier; threshold 0 otherwise.
  Eigen::Vector3d edge_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d edge_b = Eigen::Vector3d::Zero();
  double mollifier_threshold = 0.0;
  // The pair's features: its kind and side, then vertex, edge or face indices of the two
  // polytopes; a pair whose features match an earlier one is that pair found again and is merged
  // into it. -1 first: never merged (an edge–edge pair whose mollifier is below 1, which no other
  // pair's energy equals).
  std::array<int, 4> features{-1, -1, -1, -1};
  int multiplicity = 1;  // how many times the barrier counts the pair
};

// Every primitive pair of the cores of A and B (convex collision shapes at their placements)
// with gap < activation. `radius` is the sum of both rounding radii. A flat polytope (a mesh
// triangle) counts its front face only; inactive features (vertex_active / edge_active) are
// skipped. Appended to `out`.
void primitive_pairs(const ConvexPolytope& a, const Placement& pa, const ConvexPolytope& b,
                     const Placement& pb, double radius, double activation,
                     std::vector<PrimitivePair>& out);

// Every core vertex of A against the ground with gap < activation (pb: its foot on the plane).
void ground_primitive_pairs(const ConvexPolytope& a, const Placement& pa, double radius,
                            const GroundPlane& ground, double activation,
                            std::vector<PrimitivePair>& out);

// The closest point of a convex polygon (world vertices, counter-clockwise about `normal`) to p,
// and where it lies: inside (face), on the interior of edge (polygon[edge], polygon[edge + 1]), or
// at the vertex polygon[vertex].
struct PolygonClosest {
  Eigen::Vector3d point;
  PairKind region = PairKind::point_face;  // point_face, point_edge or point_point
  int index = 0;                           // the edge or vertex
};
PolygonClosest closest_point_on_polygon(const Eigen::Vector3d& p,
                                        const std::vector<Eigen::Vector3d>& polygon,
                                        const Eigen::Vector3d& normal);

}  // namespace tumble
