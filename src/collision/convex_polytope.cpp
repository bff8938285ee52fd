#include "collision/convex_polytope.hpp"

#include <Eigen/Geometry>
#include <map>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace tumble {
namespace {

// Triangles of a hull whose unit normals differ by less than this (in 1 - cos) lie in one face.
// Fan triangles of a planar hull face agree to rounding (~1e-16); real hull edges of a mesh
// loaded from a file are far sharper than 1e-5 rad.
constexpr double kCoplanar = 1e-10;

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<size_t>(i)] != i) {
    parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    i = parent[static_cast<size_t>(i)];
  }
  return i;
}

// Fills edges, edge_faces, vertex_faces and the activity flags from the faces.
void build_incidences(ConvexPolytope& p) {
  std::map<std::pair<int, int>, int> edge_index;
  p.vertex_faces.assign(p.vertices.size(), {});
  for (size_t f = 0; f < p.faces.size(); ++f) {
    PolytopeFace& face = p.faces[f];
    const size_t n = face.vertices.size();
    face.edges.assign(n, -1);
    for (size_t k = 0; k < n; ++k) {
      const int a = face.vertices[k];
      const int b = face.vertices[(k + 1) % n];
      p.vertex_faces[static_cast<size_t>(a)].push_back(static_cast<int>(f));
      const std::pair<int, int> key{std::min(a, b), std::max(a, b)};
      auto [it, inserted] = edge_index.try_emplace(key, static_cast<int>(p.edges.size()));
      if (inserted) {
        p.edges.push_back({key.first, key.second});
        p.edge_faces.push_back({static_cast<int>(f), -1});
      } else {
        p.edge_faces[static_cast<size_t>(it->second)][1] = static_cast<int>(f);
      }
      face.edges[k] = it->second;
    }
  }
  p.vertex_active.assign(p.vertices.size(), true);
  p.edge_active.assign(p.edges.size(), true);
}

}  // namespace

ConvexPolytope polytope_from_convex_mesh(const TriangleMesh& convex) {
  const size_t nt = convex.triangles.size();
  if (nt < 4) throw std::invalid_argument("convex polytope: mesh has fewer than 4 triangles");
  std::vector<Eigen::Vector3d> area_normal(nt);
  std::vector<Eigen::Vector3d> unit_normal(nt);
  std::map<std::pair<int, int>, int> directed;  // directed edge -> triangle
  for (size_t t = 0; t < nt; ++t) {
    const auto& tri = convex.triangles[t];
    const Eigen::Vector3d& v0 = convex.vertices[static_cast<size_t>(tri[0])];
    const Eigen::Vector3d& v1 = convex.vertices[static_cast<size_t>(tri[1])];
    const Eigen::Vector3d& v2 = convex.vertices[static_cast<size_t>(tri[2])];
    area_normal[t] = (v1 - v0).cross(v2 - v0);
    unit_normal[t] = area_normal[t].normalized();
    for (int k = 0; k < 3; ++k)
      directed[{tri[static_cast<size_t>(k)], tri[static_cast<size_t>((k + 1) % 3)]}] =
          static_cast<int>(t);
  }
  std::vector<int> parent(nt);
  std::iota(parent.begin(), parent.end(), 0);
  for (size_t t = 0; t < nt; ++t) {
    const auto& tri = convex.triangles[t];
    for (int k = 0; k < 3; ++k) {
      auto it = directed.find({tri[static_cast<size_t>((k + 1) % 3)], tri[static_cast<size_t>(k)]});
      if (it == directed.end()) throw std::invalid_argument("convex polytope: mesh is not closed");
      const size_t u = static_cast<size_t>(it->second);
      if (1.0 - unit_normal[t].dot(unit_normal[u]) < kCoplanar) {
        const int ra = find_root(parent, static_cast<int>(t));
        const int rb = find_root(parent, static_cast<int>(u));
        parent[static_cast<size_t>(std::max(ra, rb))] = std::min(ra, rb);
      }
    }
  }

  // One face per group, in the order of each group's first triangle; the boundary of a group is
  // made of its directed edges whose reverse is not in the group, and keeps the outward winding.
  std::map<int, int> group_face;
  std::vector<std::vector<int>> group_triangles;
  for (size_t t = 0; t < nt; ++t) {
    const int root = find_root(parent, static_cast<int>(t));
    auto [it, inserted] = group_face.try_emplace(root, static_cast<int>(group_triangles.size()));
    if (inserted) group_triangles.emplace_back();
    group_triangles[static_cast<size_t>(it->second)].push_back(static_cast<int>(t));
  }

  ConvexPolytope p;
  std::vector<int> remap(convex.vertices.size(), -1);
  auto vertex_id = [&](int v) {
    int& id = remap[static_cast<size_t>(v)];
    if (id < 0) {
      id = static_cast<int>(p.vertices.size());
      p.vertices.push_back(convex.vertices[static_cast<size_t>(v)]);
    }
    return id;
  };
  for (const std::vector<int>& group : group_triangles) {
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    std::map<int, int> next;
    std::map<std::pair<int, int>, bool> in_group;
    for (int t : group) {
      normal += area_normal[static_cast<size_t>(t)];
      const auto& tri = convex.triangles[static_cast<size_t>(t)];
      for (int k = 0; k < 3; ++k)
        in_group[{tri[static_cast<size_t>(k)], tri[static_cast<size_t>((k + 1) % 3)]}] = true;
    }
    for (const auto& [edge, unused] : in_group)
      if (!in_group.contains({edge.second, edge.first})) next[edge.first] = edge.second;
    PolytopeFace face;
    face.normal = normal.normalized();
    const int start = next.begin()->first;
    int v = start;
    do {
      face.vertices.push_back(vertex_id(v));
      v = next.at(v);
      if (face.vertices.size() > next.size())
        throw std::invalid_argument("convex polytope: face boundary is not a single loop");
    } while (v != start);
    p.faces.push_back(std::move(face));
  }
  build_incidences(p);
  return p;
}

ConvexPolytope box_polytope(const Eigen::Vector3d& size) {
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i)
    corners.emplace_back((i & 1 ? 0.5 : -0.5) * size.x(), (i & 2 ? 0.5 : -0.5) * size.y(),
                         (i & 4 ? 0.5 : -0.5) * size.z());
  return polytope_from_convex_mesh(convex_hull(corners));
}

ConvexPolytope point_polytope(const Eigen::Vector3d& p) {
  ConvexPolytope out;
  out.vertices = {p};
  build_incidences(out);
  return out;
}

ConvexPolytope segment_polytope(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  ConvexPolytope out;
  out.vertices = {p0, p1};
  build_incidences(out);
  out.edges = {{0, 1}};
  out.edge_faces = {{-1, -1}};
  out.edge_active = {true};
  return out;
}

ConvexPolytope triangle_polytope(const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
                                 const Eigen::Vector3d& v2) {
  ConvexPolytope out;
  out.vertices = {v0, v1, v2};
  const Eigen::Vector3d n = (v1 - v0).cross(v2 - v0).normalized();
  out.faces.push_back({n, {0, 1, 2}, {}});
  out.faces.push_back({-n, {0, 2, 1}, {}});
  build_incidences(out);
  out.flat = true;
  return out;
}

int support_vertex(const ConvexPolytope& polytope, const Eigen::Vector3d& direction) {
  int best = 0;
  double best_dot = direction.dot(polytope.vertices[0]);
  for (size_t i = 1; i < polytope.vertices.size(); ++i) {
    const double d = direction.dot(polytope.vertices[i]);
    if (d > best_dot) {
      best_dot = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace tumble
