// The feature of a convex shape that faces a given direction: a point, a segment, or a convex
// polygon, in world coordinates. Contact sets are built between the features of the two shapes
// of a pair (feature_contacts.hpp), because Bullet reports one point per query at positive gaps
// (note, "Measured"), which cannot hold a resting face.
//
//   point core      the point
//   segment core    the whole segment (both ends are candidates; far ones fail the gap filter)
//   polytope        the face, among those around the support vertex, whose normal is closest to
//                   the direction. Choosing among the faces at the support vertex (rather than
//                   among all faces) keeps the support vertex, hence the closest feature, on the
//                   chosen face.
//   cylinder        if the axis is within 45° of the direction: the cap, as the polygon of the
//                   kCylinderRimPoints body-fixed rim points plus the exact support point of the
//                   rim; otherwise the generator segment through the support points of both rims.
//                   Every point of these features lies on the true cylinder, so gaps measured
//                   from them are exact; only the cap's outline is approximated (inscribed
//                   polygon, sagitta r (1 - cos(pi / 32)) = 0.0048 r).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "collision/collision_shape.hpp"

namespace tumble {

struct FeatureVertex {
  Eigen::Vector3d position;
  bool active = true;       // may generate a vertex contact
  bool edge_active = true;  // the edge from this vertex to the next may generate edge contacts
};

struct Feature {
  std::vector<FeatureVertex> vertices;               // polygons: counter-clockwise about `normal`
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // outward normal (polygons only)

  bool is_point() const { return vertices.size() == 1; }
  bool is_segment() const { return vertices.size() == 2; }
  bool is_polygon() const { return vertices.size() >= 3; }
  int edge_count() const {
    return vertices.size() < 2 ? 0 : (vertices.size() == 2 ? 1 : static_cast<int>(vertices.size()));
  }
  const Eigen::Vector3d& point(int i) const { return vertices[static_cast<size_t>(i)].position; }
  // Edge i runs from point(i) to point((i + 1) % size).
  const Eigen::Vector3d& edge_end(int i) const {
    return vertices[(static_cast<size_t>(i) + 1) % vertices.size()].position;
  }
};

// The feature of `shape` at `placement` extremal along `direction` (world, unit).
Feature support_feature(const ConvexCollisionShape& shape, const Placement& placement,
                        const Eigen::Vector3d& direction);

}  // namespace tumble
