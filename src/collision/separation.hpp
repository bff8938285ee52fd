// The separation of two convex shapes: signed distance, normal and witness points.
#pragma once

#include <Eigen/Core>

namespace tumble {

// distance = normal · (pa - pb) (minus the rounding radii where a caller says so), where pa is
// on A and pb on B; when they overlap, pa is A's deepest point and pb its foot on B's surface.
struct Separation {
  double distance = 0.0;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, from B to A
  Eigen::Vector3d pa = Eigen::Vector3d::Zero();
  Eigen::Vector3d pb = Eigen::Vector3d::Zero();
  // pb lies on an active feature of B (ConvexPolytope::*_active): static meshes leave contacts
  // whose B point is on a switched-off feature to the neighbouring triangle.
  bool b_active = true;
};

}  // namespace tumble
