#include "tumble/collision/collision_world.hpp"

#include "math/parallel.hpp"

#include <algorithm>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

#include "collision/broad_phase.hpp"
#include "collision/collision_body.hpp"
#include "collision/conservative_advancement.hpp"
#include "collision/primitive_pairs.hpp"

namespace tumble {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Contact points relative to the centre of mass in the shape frame: r = Rᵀ (p - x). A side
// without placement is the world.
Contact to_contact(const WorldContact& w, int body_a, const Placement* a,
                   const Eigen::Vector3d& x_a, int body_b, const Placement* b,
                   const Eigen::Vector3d& x_b, double radius) {
  Contact c;
  c.body_a = body_a;
  c.body_b = body_b;
  c.point_a = a != nullptr ? Eigen::Vector3d(a->rotation.transpose() * (w.pa - x_a)) : w.pa;
  c.point_b = b != nullptr ? Eigen::Vector3d(b->rotation.transpose() * (w.pb - x_b)) : w.pb;
  c.normal = w.normal;
  c.radius = radius;
  c.gap = w.gap;
  return c;
}

// A primitive pair as a Contact (points and edges into the shape frames of their bodies).
Contact to_contact(const PrimitivePair& p, int body_a, const Placement* a,
                   const Eigen::Vector3d& x_a, int body_b, const Placement* b,
                   const Eigen::Vector3d& x_b, double radius) {
  Contact c =
      to_contact(WorldContact{p.pa, p.pb, p.normal, p.gap}, body_a, a, x_a, body_b, b, x_b, radius);
  c.distance = p.distance;
  c.multiplicity = p.multiplicity;
  for (int i = 0; i < c.distance.count(); ++i) {
    AttachedVector& v = c.distance.vectors[static_cast<size_t>(i)];
    const Placement* placement = v.side == 0 ? a : b;
    if (placement == nullptr) continue;
    v.local = placement->rotation.transpose() *
              (v.direction ? v.local : Eigen::Vector3d(v.local - (v.side == 0 ? x_a : x_b)));
  }
  if (p.mollifier_threshold > 0.0) {
    c.edge_a = a != nullptr ? Eigen::Vector3d(a->rotation.transpose() * p.edge_a) : p.edge_a;
    c.edge_b = b != nullptr ? Eigen::Vector3d(b->rotation.transpose() * p.edge_b) : p.edge_b;
    c.mollifier_threshold = p.mollifier_threshold;
  }
  return c;
}

}  // namespace

struct CollisionWorld::Impl {
  std::vector<CollisionBody> bodies;
  std::optional<GroundPlane> ground;
  std::set<std::pair<int, int>> excluded;  // (lower, higher) body indices
  mutable BroadPhase broad_phase;

  Impl(std::vector<CollisionBody> b, std::optional<GroundPlane> g,
       const std::vector<bool>& is_static)
      : bodies(std::move(b)), ground(g), broad_phase(is_static) {}

  void check(const Poses& poses) const {
    if (poses.size() != bodies.size())
      throw std::invalid_argument("collision world: " + std::to_string(poses.size()) +
                                  " poses for " + std::to_string(bodies.size()) + " bodies");
  }

  std::vector<Placement> placements(const Poses& poses) const {
    std::vector<Placement> out;
    out.reserve(bodies.size());
    for (size_t i = 0; i < bodies.size(); ++i)
      out.push_back(placement_of(poses[i], bodies[i].center_of_mass));
    return out;
  }

  // Candidate body pairs whose boxes come within `reach` of each other.
  std::vector<std::pair<int, int>> pairs(const std::vector<Eigen::AlignedBox3d>& boxes,
                                         double reach) const {
    std::vector<Eigen::AlignedBox3d> grown;
    grown.reserve(boxes.size());
    for (const Eigen::AlignedBox3d& b : boxes)
      grown.push_back(padded(b, 0.5 * std::max(reach, 0.0)));
    std::vector<std::pair<int, int>> found = broad_phase.overlapping_pairs(grown);
    if (!excluded.empty())
      std::erase_if(found, [&](const std::pair<int, int>& p) {
        return excluded.count({std::min(p.first, p.second), std::max(p.first, p.second)}) > 0;
      });
    return found;
  }

  std::vector<Eigen::AlignedBox3d> boxes(const std::vector<Placement>& placements) const {
    std::vector<Eigen::AlignedBox3d> out;
    out.reserve(bodies.size());
    for (size_t i = 0; i < bodies.size(); ++i)
      out.push_back(world_bounds(bodies[i], placements[i]));
    return out;
  }

  // A pair as (convex A, other B): in a pair of a convex body and a mesh the mesh is B (two
  // meshes stay as they are).
  std::pair<int, int> oriented(std::pair<int, int> p) const {
    if (bodies[static_cast<size_t>(p.first)].mesh() != nullptr &&
        bodies[static_cast<size_t>(p.second)].mesh() == nullptr)
      std::swap(p.first, p.second);
    return p;
  }
};

// Signed distance of an oriented pair (A convex or a mesh, B likewise): triangles of a mesh
// within `reach` of the other body only, +infinity if none.
double pair_distance(const CollisionBody& A, const Placement& pa, const CollisionBody& B,
                     const Placement& pb, double reach) {
  if (const CollisionMesh* mesh_a = A.mesh())
    return mesh_mesh_separation(*mesh_a, pa, *B.mesh(), pb, reach).distance;
  if (const CollisionMesh* mesh_b = B.mesh())
    return mesh_separation(*A.convex(), pa, *mesh_b, pb, reach).distance;
  return convex_separation(*A.convex(), pa, *B.convex(), pb).distance;
}

CollisionWorld::CollisionWorld(const std::vector<RigidBody>& bodies,
                               std::optional<GroundPlane> ground,
                               const std::vector<std::pair<int, int>>& excluded_pairs) {
  if (ground && std::abs(ground->normal.norm() - 1.0) > 1e-12)
    throw std::invalid_argument("collision world: the ground normal must be a unit vector");
  std::vector<CollisionBody> collision_bodies;
  std::vector<bool> is_static;
  collision_bodies.reserve(bodies.size());
  for (const RigidBody& body : bodies) {
    collision_bodies.push_back(make_collision_body(body));
    is_static.push_back(body.fixed);
  }
  impl_ = std::make_unique<Impl>(std::move(collision_bodies), ground, is_static);
  for (const auto& [a, b] : excluded_pairs)
    if (a >= 0 && b >= 0) impl_->excluded.insert({std::min(a, b), std::max(a, b)});
}

CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;

std::vector<Contact> CollisionWorld::contacts(const Poses& poses,
                                              double activation_distance) const {
  const Impl& w = *impl_;
  w.check(poses);
  const std::vector<Placement> placements = w.placements(poses);
  std::vector<Contact> out;
  std::vector<WorldContact> found;
  if (w.ground) {
    for (size_t i = 0; i < w.bodies.size(); ++i) {
      const CollisionBody& body = w.bodies[i];
      if (body.is_static) continue;
      const ConvexCollisionShape& shape = body.ground_shape();
      // Cheap rejection before visiting the candidate points.
      if (w.ground->normal.dot(poses[i].x) - w.ground->height - body.bounding_radius >=
          activation_distance)
        continue;
      found.clear();
      ground_contacts(shape, placements[i], *w.ground, activation_distance, found);
      for (const WorldContact& c : found)
        out.push_back(to_contact(c, static_cast<int>(i), &placements[i], poses[i].x, kWorld,
                                 nullptr, Eigen::Vector3d::Zero(), shape.radius));
    }
  }
  const std::vector<Eigen::AlignedBox3d> boxes = w.boxes(placements);
  for (auto pair : w.pairs(boxes, activation_distance)) {
    const auto [a, b] = w.oriented(pair);
    const CollisionBody& A = w.bodies[static_cast<size_t>(a)];
    const CollisionBody& B = w.bodies[static_cast<size_t>(b)];
    const Placement& pa = placements[static_cast<size_t>(a)];
    const Placement& pb = placements[static_cast<size_t>(b)];
    found.clear();
    double radius = 0.0;
    if (const CollisionMesh* mesh_a = A.mesh()) {
      mesh_mesh_contacts(*mesh_a, pa, *B.mesh(), pb, activation_distance, found);
    } else if (const CollisionMesh* mesh = B.mesh()) {
      radius = A.convex()->radius;
      mesh_contacts(*A.convex(), pa, *mesh, pb, activation_distance, found);
    } else {
      radius = A.convex()->radius;
      convex_contacts(*A.convex(), pa, *B.convex(), pb, activation_distance, found);
      radius += B.convex()->radius;
    }
    for (const WorldContact& c : found)
      out.push_back(to_contact(c, a, &pa, poses[static_cast<size_t>(a)].x, b, &pb,
                               poses[static_cast<size_t>(b)].x, radius));
  }
  return out;
}

std::vector<Contact> CollisionWorld::barrier_pairs(const Poses& poses,
                                                   double activation_distance) const {
  const Impl& w = *impl_;
  w.check(poses);
  const std::vector<Placement> placements = w.placements(poses);
  // The bodies near the ground, then the candidate pairs: each task's pairs are found on any
  // thread and concatenated in task order (threads.hpp).
  std::vector<int> near_ground;
  if (w.ground)
    for (size_t i = 0; i < w.bodies.size(); ++i)
      if (!w.bodies[i].is_static &&
          w.ground->normal.dot(poses[i].x) - w.ground->height - w.bodies[i].bounding_radius <
              activation_distance)
        near_ground.push_back(static_cast<int>(i));
  const std::vector<std::pair<int, int>> candidates =
      w.pairs(w.boxes(placements), activation_distance);
  std::vector<std::vector<Contact>> found(near_ground.size() + candidates.size());
  parallel_for(found.size(), [&](size_t task) {
    thread_local std::vector<PrimitivePair> primitives;  // reused: no allocation per pair
    primitives.clear();
    auto emit = [&](int a, int b, double radius) {
      found[task].reserve(primitives.size());
      const Placement* pb = b == kWorld ? nullptr : &placements[static_cast<size_t>(b)];
      const Eigen::Vector3d xb =
          b == kWorld ? Eigen::Vector3d::Zero() : poses[static_cast<size_t>(b)].x;
      for (const PrimitivePair& p : primitives)
        found[task].push_back(to_contact(p, a, &placements[static_cast<size_t>(a)],
                                         poses[static_cast<size_t>(a)].x, b, pb, xb, radius));
    };
    if (task < near_ground.size()) {
      const int i = near_ground[task];
      const ConvexCollisionShape& shape = w.bodies[static_cast<size_t>(i)].ground_shape();
      ground_primitive_pairs(shape.polytope, placements[static_cast<size_t>(i)], shape.radius,
                             *w.ground, activation_distance, primitives);
      emit(i, kWorld, shape.radius);
      return;
    }
    const auto [a, b] = w.oriented(candidates[task - near_ground.size()]);
    const CollisionBody& B = w.bodies[static_cast<size_t>(b)];
    const Placement& pa = placements[static_cast<size_t>(a)];
    const Placement& pb = placements[static_cast<size_t>(b)];
    if (const CollisionMesh* mesh_a = w.bodies[static_cast<size_t>(a)].mesh()) {
      std::vector<TrianglePair> triangle_pairs;
      nearby_triangle_pairs(*mesh_a, pa, *B.mesh(), pb, activation_distance, triangle_pairs);
      for (const TrianglePair& p : triangle_pairs)
        primitive_pairs(mesh_a->triangle(p.a).polytope, pa, B.mesh()->triangle(p.b).polytope, pb,
                        0.0, activation_distance, primitives);
      emit(a, b, 0.0);
      return;
    }
    const ConvexCollisionShape& A = *w.bodies[static_cast<size_t>(a)].convex();
    if (const CollisionMesh* mesh = B.mesh()) {
      std::vector<int> triangles;
      nearby_triangles(A, pa, *mesh, pb, activation_distance, triangles);
      for (int t : triangles)
        primitive_pairs(A.polytope, pa, mesh->triangle(t).polytope, pb, A.radius,
                        activation_distance, primitives);
      emit(a, b, A.radius);
    } else {
      const double radius = A.radius + B.convex()->radius;
      primitive_pairs(A.polytope, pa, B.convex()->polytope, pb, radius, activation_distance,
                      primitives);
      emit(a, b, radius);
    }
  });
  size_t total = 0;
  for (const std::vector<Contact>& contacts : found) total += contacts.size();
  std::vector<Contact> out;
  out.reserve(total);  // one allocation, not a doubling series (10,000 boxes: megabytes)
  for (std::vector<Contact>& contacts : found)
    out.insert(out.end(), std::make_move_iterator(contacts.begin()),
               std::make_move_iterator(contacts.end()));
  return out;
}

double CollisionWorld::bounding_radius(int body) const {
  return impl_->bodies.at(static_cast<size_t>(body)).bounding_radius;
}

std::optional<CollisionWorld::MeshStatistics> CollisionWorld::mesh_statistics(int body) const {
  const CollisionMesh* mesh = impl_->bodies.at(static_cast<size_t>(body)).mesh();
  if (mesh == nullptr) return std::nullopt;
  return MeshStatistics{mesh->triangle_count(), mesh->bvh_node_count()};
}

double CollisionWorld::min_distance(const Poses& poses, double max_distance) const {
  const Impl& w = *impl_;
  w.check(poses);
  const std::vector<Placement> placements = w.placements(poses);
  double best = kInfinity;
  if (w.ground) {
    for (size_t i = 0; i < w.bodies.size(); ++i) {
      const CollisionBody& body = w.bodies[i];
      if (body.is_static) continue;
      if (w.ground->normal.dot(poses[i].x) - w.ground->height - body.bounding_radius > max_distance)
        continue;
      best = std::min(best, ground_distance(body.ground_shape(), placements[i], *w.ground));
    }
  }
  // Each candidate pair's distance on any thread; the minimum is exact in any order.
  const std::vector<std::pair<int, int>> candidates = w.pairs(w.boxes(placements), max_distance);
  std::vector<double> distances(candidates.size());
  parallel_for(candidates.size(), [&](size_t k) {
    const auto [a, b] = w.oriented(candidates[k]);
    distances[k] = pair_distance(
        w.bodies[static_cast<size_t>(a)], placements[static_cast<size_t>(a)],
        w.bodies[static_cast<size_t>(b)], placements[static_cast<size_t>(b)], max_distance);
  });
  for (double d : distances) best = std::min(best, d);
  return best;
}

double CollisionWorld::time_of_impact(const Poses& from, const Poses& to, double min_separation,
                                      bool discrete) const {
  const std::vector<double> t = times_of_impact(from, to, min_separation, nullptr, discrete);
  return t.empty() ? 1.0 : *std::min_element(t.begin(), t.end());
}

std::vector<double> CollisionWorld::times_of_impact(
    const Poses& from, const Poses& to, double min_separation,
    const std::vector<std::pair<int, int>>* couplings, bool discrete) const {
  const Impl& w = *impl_;
  w.check(from);
  w.check(to);
  const size_t n = w.bodies.size();
  std::vector<BodyMotion> motions;
  std::vector<bool> moves(n);
  motions.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    motions.push_back(body_motion(from[i], to[i]));
    moves[i] = !(motions[i].dx.isZero(0.0) && motions[i].theta.isZero(0.0));
  }
  auto placement_at = [&](size_t i, double s) {
    return placement_of(motions[i].at(s), w.bodies[i].center_of_mass);
  };
  auto motion_of = [&](size_t i) { return moves[i] ? &motions[i] : nullptr; };
  std::vector<double> spin(n, 0.0);  // spin radii (collision/conservative_advancement.hpp)
  for (size_t i = 0; i < n; ++i)
    if (moves[i]) spin[i] = spin_radius(w.bodies[i].core_offsets, motions[i]);
  // Largest displacement of any core point of body i over the step, which bounds how far the
  // shape moves as a set (its rounding radius moves with the core).
  auto reach = [&](size_t i) {
    return moves[i] ? motions[i].dx.norm() + motions[i].theta.norm() * spin[i] : 0.0;
  };

  std::vector<Eigen::AlignedBox3d> swept;
  swept.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::AlignedBox3d box_from = world_bounds(w.bodies[i], placement_at(i, 0.0));
    swept.push_back(moves[i]
                        ? swept_bounds(box_from, world_bounds(w.bodies[i], placement_at(i, 1.0)),
                                       motions[i], w.bodies[i].bounding_radius)
                        : box_from);
  }
  const std::vector<std::pair<int, int>> candidates = w.pairs(swept, min_separation);
  // Grouped: each group's time lives at its root, and every pair and body of the group searches
  // only up to the group's time so far. Conservative advancement's advances do not depend on
  // where it stops, so its result with a bound t is min(its result, t) and the group's final time
  // is the same whatever the order; a landing pile, one group, then stops most pairs' search
  // after one or two advances instead of at their own impacts.
  std::vector<int> parent(n);
  for (size_t i = 0; i < n; ++i) parent[i] = static_cast<int>(i);
  auto root = [&](int i) {
    while (parent[static_cast<size_t>(i)] != i)
      i = parent[static_cast<size_t>(i)] =
          parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    return static_cast<size_t>(i);
  };
  auto join = [&](int a, int b) {
    if (a < 0 || b < 0 || w.bodies[static_cast<size_t>(a)].is_static ||
        w.bodies[static_cast<size_t>(b)].is_static)
      return;
    parent[root(a)] = static_cast<int>(root(b));
  };
  if (couplings != nullptr) {
    for (const auto& [a, b] : *couplings) join(a, b);
    for (const auto& [a, b] : candidates) join(a, b);
  }
  std::vector<double> times(n, 1.0);  // at the roots
  if (w.ground) {
    const GroundPlane& g = *w.ground;
    for (size_t i = 0; i < n; ++i) {
      double& t = times[root(static_cast<int>(i))];
      const CollisionBody& body = w.bodies[i];
      if (body.is_static || !moves[i]) {
        if (!body.is_static &&
            ground_distance(body.ground_shape(), placement_at(i, 0.0), g) < min_separation)
          t = 0.0;
        continue;
      }
      // Lower bound over the step: the centre of mass's lowest height minus the lever arm.
      const double low = std::min(g.normal.dot(from[i].x), g.normal.dot(to[i].x)) - g.height -
                         body.bounding_radius;
      if (low > min_separation) continue;
      if (discrete && reach(i) < w.bodies[i].inscribed_radius) continue;
      const ConvexCollisionShape& shape = body.ground_shape();
      auto separation = [&](double s) {
        Separation sep;
        sep.distance = ground_distance(shape, placement_at(i, s), g);
        sep.normal = g.normal;
        return sep;
      };
      t = std::min(t, conservative_advancement(separation, motion_of(i), spin[i], nullptr, 0.0,
                                               min_separation, t));
    }
  }

  std::vector<int> triangles;
  std::vector<TrianglePair> triangle_pairs;
  for (auto pair : candidates) {
    const auto [a, b] = w.oriented(pair);
    const size_t ia = static_cast<size_t>(a);
    const size_t ib = static_cast<size_t>(b);
    // The caller keeps both bodies on one step length, at most the smaller of their times. So
    // the pair's time of impact along the common path is only searched up to that (conservative
    // advancement is costly: searching every pair to the end made a pile of 100 boxes at h = 4/15
    // s 300 times slower); an impact before it goes to both bodies.
    if (discrete && reach(ia) + reach(ib) <
                        std::min(w.bodies[ia].inscribed_radius, w.bodies[ib].inscribed_radius))
      continue;
    const size_t ra = root(a), rb = root(b);
    const double limit = std::min(times[ra], times[rb]);
    double t = limit;
    auto settle = [&] {
      if (t >= limit) return;
      times[ra] = std::min(times[ra], t);
      times[rb] = std::min(times[rb], t);
    };
    if (!moves[ia] && !moves[ib]) {
      // Neither moves: the pair only matters if it is already too close.
      const double d = pair_distance(w.bodies[ia], placement_at(ia, 0.0), w.bodies[ib],
                                     placement_at(ib, 0.0), min_separation);
      if (d < min_separation) {
        t = 0.0;
        settle();
      }
      continue;
    }
    const double rho_a = spin[ia];
    const double rho_b = spin[ib];
    auto advance = [&](const ConvexCollisionShape& shape_a, const ConvexCollisionShape& shape_b) {
      auto separation = [&](double s) {
        return convex_separation(shape_a, placement_at(ia, s), shape_b, placement_at(ib, s));
      };
      t = std::min(t, conservative_advancement(separation, motion_of(ia), rho_a, motion_of(ib),
                                               rho_b, min_separation, t));
    };
    if (const CollisionMesh* mesh_a = w.bodies[ia].mesh()) {
      // Two meshes, per triangle pair: every point of A moves at most reach(ia) over the step and
      // every point of B reach(ib), so pairs farther apart than that at the start cannot meet.
      const CollisionMesh& mesh_b = *w.bodies[ib].mesh();
      triangle_pairs.clear();
      nearby_triangle_pairs(*mesh_a, placement_at(ia, 0.0), mesh_b, placement_at(ib, 0.0),
                            reach(ia) + reach(ib) + min_separation, triangle_pairs);
      // Nearest first: up to the time t found so far the points move at most t (reach(ia) +
      // reach(ib)), so once a pair's starting bound exceeds that (and every later one's does) no
      // pair left can meet before t.
      sort_nearest_first(triangle_pairs);
      const double travel = reach(ia) + reach(ib);
      for (const TrianglePair& p : triangle_pairs) {
        if (t <= 0.0 || p.bound - t * travel >= min_separation) break;
        advance(mesh_a->triangle(p.a), mesh_b.triangle(p.b));
      }
      settle();
      continue;
    }
    const ConvexCollisionShape& A = *w.bodies[ia].convex();
    if (const CollisionMesh* mesh = w.bodies[ib].mesh()) {
      // Per triangle, so that each advance uses the normal of that triangle's closest pair. A's
      // swept box, grown by how far the mesh's points move, in the mesh's starting frame.
      const Placement mesh_from = placement_at(ib, 0.0);
      triangles.clear();
      mesh->overlapping_triangles(
          box_in_frame(padded(swept[ia], min_separation + reach(ib)), mesh_from), triangles);
      for (int tri : triangles) {
        if (t <= 0.0) break;
        advance(A, mesh->triangle(tri));
      }
    } else {
      advance(A, *w.bodies[ib].convex());
    }
    settle();
  }
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = times[root(static_cast<int>(i))];
  return out;
}

}  // namespace tumble
