// Uniform gravity on one body: V = -m g·x (x the centre of mass). Linear, so its Hessian is zero.
#pragma once

#include <Eigen/Core>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

struct GravityTerm {
  int body = 0;
  double mass = 0.0;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();

  double value(const Poses& poses) const;
  double potential(const Poses& poses) const { return value(poses); }
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const GravityTerm&) const = default;
};

}  // namespace tumble
