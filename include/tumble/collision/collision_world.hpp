// The collision world: candidate pairs (Bullet broadphase), exact distances, multi-point contact
// sets, and a conservative time of impact, all as functions of the poses only.
//
// Why not Bullet's manifolds: they merge points across calls and hold at most 4, so cached
// contacts go stale between Newton iterations; and at a positive gap Bullet reports one point per
// pair, which cannot hold a resting face (note, "History", "Measured"). So Bullet supplies the
// separating direction and closest points (GJK, EPA) and the margin-free cores; candidate pairs
// come from a sort and sweep over the bounding boxes (broad_phase.hpp), and contact sets are
// built from the shapes' own features (convex_pair.hpp).
//
// What each pair gives (A, B as in Contact; the normal points from B to A):
//   ground    every core point within the activation distance: box / hull vertices, the sphere
//             centre, the capsule segment ends, cylinder: both caps' 32 body-fixed rim points and
//             each cap's exact lowest rim point (exact gaps at points of the true cylinder; a cap
//             flat on the ground is held by its inscribed 32-gon).
//   sphere    one contact, the exact closest pair, with everything.
//   capsule   its segment ends over faces, crossings of the segment with face edges, ends over
//             the other capsule's segment, and the closest pair; radius = sum of radii.
//   polytope  the corners of the overlap of the two facing faces: vertex-face both ways and
//             edge-edge crossings, and the closest pair if none of those is as close.
//   cylinder  as a polytope whose facing feature is its cap (inscribed 32-gon plus the exact
//             support rim point) or its support generator segment; closest pair from GJK.
//   mesh      the union over nearby triangles, fixed or moving (see collision_mesh.hpp); two
//             meshes, over their nearby triangle pairs.
// Pairs: ground contacts first (by body index), then body pairs in ascending (i, j); in a convex
// pair and in a pair of two meshes A is the lower index, in a pair of a convex body and a mesh A
// is the convex body. Pairs of two non-moving things
// (fixed bodies, the ground) are skipped.
//
// Not thread-safe: queries reuse the broad phase's sweep buffer (mutable state that does not
// affect the results).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "tumble/body/rigid_body.hpp"
#include "tumble/collision/ground_plane.hpp"
#include "tumble/energy/primitive_distance.hpp"
#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

// A contact between a feature of body A and one of body B (or the ground when body_b == kWorld).
// While the contact set is frozen the Newton solver uses
//     gap(q) = normal · (p_a(q) - p_b(q)) - radius
// with p_a, p_b moving rigidly with their bodies and the world normal fixed (from B to A).
// point_a / point_b are in the body's shape frame relative to the centre of mass (world
// coordinates on a kWorld side); radius is the sum of the rounding radii (sphere, capsule), so a
// sphere is its centre point plus its radius.
struct Contact {
  int body_a = kWorld;
  int body_b = kWorld;
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double radius = 0.0;
  double gap = 0.0;  // exact signed distance of the two features at the query configuration
  // Primitive pairs (barrier_pairs): the distance function of the pair's region, its vectors in
  // the shape frames (relative to the centre of mass; world on a kWorld side), and for edge–edge
  // pairs the edge vectors (shape frames) and the mollifier's ε_x (0 for every other pair).
  PrimitiveDistance distance;
  Eigen::Vector3d edge_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d edge_b = Eigen::Vector3d::Zero();
  double mollifier_threshold = 0.0;
  // How many times the barrier counts the pair: the same pair of features reached from several
  // faces or edges (a corner of a box meets the other box's corner from each of its faces and
  // edges) is listed once.
  int multiplicity = 1;
};

class CollisionWorld {
 public:
  // Bodies keep their index. Fixed bodies are static; a MeshShape collides as its triangles,
  // fixed or moving, unless a moving one asks for its convex hull (MeshCollision::convex_hull).
  // Throws MeshError for a degenerate hull.
  // Pairs in `excluded_pairs` (body indices, either order) never collide: bodies connected by a
  // joint, whose shapes may overlap at the joint (as MuJoCo excludes parent-child pairs).
  CollisionWorld(const std::vector<RigidBody>& bodies, std::optional<GroundPlane> ground,
                 const std::vector<std::pair<int, int>>& excluded_pairs = {});
  ~CollisionWorld();
  CollisionWorld(CollisionWorld&&) noexcept;
  CollisionWorld& operator=(CollisionWorld&&) noexcept;

  // Every contact with gap < activation_distance; stateless and deterministic (same poses ->
  // same contacts in the same order). poses.size() must equal the number of bodies.
  std::vector<Contact> contacts(const Poses& poses, double activation_distance) const;

  // Every primitive pair (collision/primitive_pairs.hpp) with gap < activation_distance: what
  // the contact barrier acts on. Stateless and deterministic, like contacts().
  std::vector<Contact> barrier_pairs(const Poses& poses, double activation_distance) const;

  // Largest distance of a point of body i's shape from its centre of mass, m.
  double bounding_radius(int body) const;

  // A body that collides as its triangles: how many (degenerate ones dropped) and the nodes of
  // their bounding-volume hierarchy (Bullet's quantized BVH); nothing for every other body.
  struct MeshStatistics {
    int triangles = 0;
    int bvh_nodes = 0;
  };
  std::optional<MeshStatistics> mesh_statistics(int body) const;

  // Smallest exact signed distance over the candidate pairs (at least one moving body, the
  // ground included) whose boxes come within max_distance; +infinity if there are none.
  double min_distance(const Poses& poses, double max_distance) const;

  // Conservative time of impact along x(s) = (1 - s) x_from + s x_to,
  // R(s) = exp(s log(R_to R_fromᵀ)) R_from: a t in [0, 1] such that every pair keeps distance
  // >= min_separation for all s in [0, t]; 1 if none comes that close, 0 if one already is.
  // Conservative advancement on exact distances (Mirtich): from s, no pair can close its distance
  // faster than |n · Δx_rel| + |θ_a| ρ_a + |θ_b| ρ_b (n the separating normal, θ the rotation
  // vector of the step, ρ the bounding radius about the centre of mass), so s may advance by
  // (distance - min_separation) / that bound; it stops within 1e-3 of the first distance (or
  // after 20,000 advances) below the true time of impact. Bullet's casts are not used: their
  // hard-coded 0.001 tolerance includes margins, they give up silently after 64 iterations and
  // clamp the rotation per sub-step to pi/4 (note, "Distances and time of impact").
  // With `discrete`, as times_of_impact's below.
  double time_of_impact(const Poses& from, const Poses& to, double min_separation,
                        bool discrete = false) const;
  // The same per body: times[i] <= the time of impact of every pair (and the ground) that body i
  // is part of, along the common path. With `couplings`, per group instead: bodies joined by a
  // coupling or by a pair whose swept boxes meet (static bodies and kWorld join nothing) share
  // one time, the smallest of the group's (the same value as the smallest of its bodies' times
  // without groups, found faster). Only bodies that move with one step length keep to that path.
  // With `discrete`, a pair (or a body and the ground) whose points all move less than the
  // smaller inscribed radius is left out (time 1): it cannot pass through the other, so an exact
  // check of the end configuration (min_distance) decides for it.
  std::vector<double> times_of_impact(const Poses& from, const Poses& to, double min_separation,
                                      const std::vector<std::pair<int, int>>* couplings,
                                      bool discrete) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tumble
