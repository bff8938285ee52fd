// What every energy term hands the Newton assembler: its gradient and Hessian over the six
// degrees of freedom (δx, w) of each of the (at most two) bodies it touches.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "tumble/energy/body_kinematics.hpp"

namespace tumble {

// Poses of all bodies (dynamic and fixed), indexed like World::bodies.
using Poses = std::vector<BodyPose>;

// Body slot that is not a body: the world (a fixed point in space).
inline constexpr int kWorld = -1;

// Newton uses PSD-projected Hessians (terms that are not convex everywhere are projected per
// term); derivative checks ask for the exact Hessian.
enum class HessianKind { projected, exact };

struct TermDerivatives {
  // Rows 0-5 belong to bodies[0], rows 6-11 to bodies[1]; kWorld slots are ignored.
  std::array<int, 2> bodies{kWorld, kWorld};
  Eigen::Matrix<double, 12, 1> gradient = Eigen::Matrix<double, 12, 1>::Zero();
  Eigen::Matrix<double, 12, 12> hessian = Eigen::Matrix<double, 12, 12>::Zero();
};

}  // namespace tumble
