// The ground: a half-space that never moves.
#pragma once

#include <Eigen/Core>

namespace tumble {

// The half-space {p : normal · p <= height} is solid; normal is a unit vector.
struct GroundPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double height = 0.0;
};

}  // namespace tumble
