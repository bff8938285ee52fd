#include "collision/collision_mesh.hpp"

#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <map>
#include <utility>

namespace tumble {
namespace {

// 1 - cos of the dihedral angle below which two triangles count as one plane.
constexpr double kFlatEdge = 1e-10;

struct Collector : btTriangleCallback {
  std::vector<int>* out = nullptr;
  void processTriangle(btVector3* /*triangle*/, int /*part*/, int index) override {
    out->push_back(index);
  }
};

Eigen::AlignedBox3d transform_box(const Eigen::AlignedBox3d& box, const Eigen::Matrix3d& R,
                                  const Eigen::Vector3d& t) {
  Eigen::AlignedBox3d out;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i));
    out.extend(R * corner + t);
  }
  return out;
}

}  // namespace

struct CollisionMesh::Bvh {
  std::vector<btScalar> vertices;
  std::vector<int> indices;
  std::unique_ptr<btTriangleIndexVertexArray> arrays;
  std::unique_ptr<btBvhTriangleMeshShape> shape;
};

CollisionMesh::CollisionMesh(const TriangleMesh& mesh) : bvh_(std::make_unique<Bvh>()) {
  // Non-degenerate triangles only: a zero-area triangle has no normal.
  std::vector<std::array<int, 3>> kept;
  std::vector<Eigen::Vector3d> normals;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d& v0 = mesh.vertices[static_cast<size_t>(tri[0])];
    const Eigen::Vector3d n = (mesh.vertices[static_cast<size_t>(tri[1])] - v0)
                                  .cross(mesh.vertices[static_cast<size_t>(tri[2])] - v0);
    if (n.norm() == 0.0) continue;
    kept.push_back(tri);
    normals.push_back(n.normalized());
  }
  if (kept.empty()) throw std::invalid_argument("static mesh: no triangle with a positive area");

  // Edge activity: convex and not flat. Edges are keyed by their sorted vertex pair; each entry
  // remembers the triangle and the direction it runs in.
  std::map<std::pair<int, int>, std::vector<std::pair<size_t, bool>>> edges;
  for (size_t t = 0; t < kept.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = kept[t][static_cast<size_t>(k)];
      const int b = kept[t][static_cast<size_t>((k + 1) % 3)];
      edges[{std::min(a, b), std::max(a, b)}].push_back({t, a < b});
    }
  std::map<std::pair<int, int>, bool> edge_active;
  std::vector<bool> vertex_active(mesh.vertices.size(), false);
  for (const auto& [key, users] : edges) {
    bool active = true;
    if (users.size() == 2) {
      const Eigen::Vector3d& n1 = normals[users[0].first];
      const Eigen::Vector3d& n2 = normals[users[1].first];
      // Direction of the edge as the first triangle traverses it.
      const Eigen::Vector3d dir = (mesh.vertices[static_cast<size_t>(key.second)] -
                                   mesh.vertices[static_cast<size_t>(key.first)]) *
                                  (users[0].second ? 1.0 : -1.0);
      const bool flat = 1.0 - n1.dot(n2) < kFlatEdge;
      const bool concave = n1.cross(n2).dot(dir) < 0.0;
      active = !flat && !concave;
    }
    edge_active[key] = active;
    if (active) {
      vertex_active[static_cast<size_t>(key.first)] = true;
      vertex_active[static_cast<size_t>(key.second)] = true;
    }
  }

  // Each vertex and edge is a primitive of one triangle only, its first: without that, a vertex
  // would meet a face once per incident triangle (six times on a regular mesh) and an edge an
  // edge four times, and the barrier and friction would count each contact that often.
  std::vector<size_t> vertex_owner(mesh.vertices.size(), kept.size());
  for (size_t t = kept.size(); t-- > 0;)
    for (int v : kept[t]) vertex_owner[static_cast<size_t>(v)] = t;
  std::map<std::pair<int, int>, size_t> edge_owner;
  for (const auto& [key, users] : edges) edge_owner[key] = users[0].first;

  for (size_t index = 0; index < kept.size(); ++index) {
    const auto& tri = kept[index];
    const Eigen::Vector3d& v0 = mesh.vertices[static_cast<size_t>(tri[0])];
    const Eigen::Vector3d& v1 = mesh.vertices[static_cast<size_t>(tri[1])];
    const Eigen::Vector3d& v2 = mesh.vertices[static_cast<size_t>(tri[2])];
    ConvexCollisionShape shape = make_triangle_collision_shape(v0, v1, v2);
    const Eigen::Vector3d centroid = (v0 + v1 + v2) / 3.0;
    shape.extent =
        std::max({(v0 - centroid).norm(), (v1 - centroid).norm(), (v2 - centroid).norm()});
    // triangle_polytope's edge k joins its vertices k and k + 1.
    for (size_t k = 0; k < 3; ++k) {
      const int a = tri[k];
      const int b = tri[(k + 1) % 3];
      const std::pair<int, int> edge{std::min(a, b), std::max(a, b)};
      shape.polytope.vertex_active[k] =
          vertex_active[static_cast<size_t>(a)] && vertex_owner[static_cast<size_t>(a)] == index;
      shape.polytope.edge_active[k] = edge_active.at(edge) && edge_owner.at(edge) == index;
    }
    max_extent_ = std::max(max_extent_, shape.extent);
    triangles_.push_back(std::move(shape));
    centroids_.push_back(centroid);
    for (size_t k = 0; k < 3; ++k) bounds_.extend(mesh.vertices[static_cast<size_t>(tri[k])]);
  }

  for (const Eigen::Vector3d& v : mesh.vertices) {
    bvh_->vertices.insert(bvh_->vertices.end(), {v.x(), v.y(), v.z()});
  }
  for (const auto& tri : kept) bvh_->indices.insert(bvh_->indices.end(), tri.begin(), tri.end());
  bvh_->arrays = std::make_unique<btTriangleIndexVertexArray>(
      static_cast<int>(kept.size()), bvh_->indices.data(), static_cast<int>(3 * sizeof(int)),
      static_cast<int>(mesh.vertices.size()), bvh_->vertices.data(),
      static_cast<int>(3 * sizeof(btScalar)));
  bvh_->shape = std::make_unique<btBvhTriangleMeshShape>(bvh_->arrays.get(), true);
}

CollisionMesh::~CollisionMesh() = default;
CollisionMesh::CollisionMesh(CollisionMesh&&) noexcept = default;
CollisionMesh& CollisionMesh::operator=(CollisionMesh&&) noexcept = default;

int CollisionMesh::bvh_node_count() const {
  btOptimizedBvh* bvh = bvh_->shape->getOptimizedBvh();  // Bullet has no const accessors
  return bvh->isQuantized() ? bvh->getQuantizedNodeArray().size() : bvh->getLeafNodeArray().size();
}

void CollisionMesh::overlapping_triangles(const Eigen::AlignedBox3d& box,
                                          std::vector<int>& out) const {
  Collector collector;
  collector.out = &out;
  const size_t begin = out.size();
  bvh_->shape->processAllTriangles(&collector,
                                   btVector3(box.min().x(), box.min().y(), box.min().z()),
                                   btVector3(box.max().x(), box.max().y(), box.max().z()));
  // The BVH reports in tree order; sort so that contacts come in a fixed, documented order.
  std::sort(out.begin() + static_cast<std::ptrdiff_t>(begin), out.end());
  out.erase(std::unique(out.begin() + static_cast<std::ptrdiff_t>(begin), out.end()), out.end());
}

Eigen::AlignedBox3d world_bounds(const CollisionMesh& mesh, const Placement& placement) {
  return transform_box(mesh.local_bounds(), placement.rotation, placement.translation);
}

Eigen::AlignedBox3d box_in_frame(const Eigen::AlignedBox3d& world, const Placement& placement) {
  const Eigen::Matrix3d Rt = placement.rotation.transpose();
  return transform_box(world, Rt, -(Rt * placement.translation));
}

}  // namespace tumble
