// A spring between two body-attached points (or a body point and a fixed world point), with rest
// length L, stiffness k and optional damping c along its axis:
//   E = ½ k (l - L)² + c/(2h) (l - l_t)²,       l = |p_a - p_b|
// The second part is the implicit-Euler dissipation potential of the damping force -c l̇ n (its
// gradient is c (l - l_t)/h = c l̇); it is not stored energy and is left out of `potential`.
// With L = 0 and no damping the energy is ½ k |d|², smooth everywhere. Damping acts along the
// spring axis, which is undefined at l = 0: there the damping contribution is dropped.
#pragma once

#include <Eigen/Core>

#include "tumble/energy/point_pair.hpp"

namespace tumble {

struct SpringTerm {
  PointAttachment a;
  PointAttachment b;
  double stiffness = 0.0;
  double rest_length = 0.0;
  double damping = 0.0;
  // What the steps write (Simulation::predict; the model fields above are never written by a
  // step).
  struct Data {
    double start_length = 0.0;  // l_t, m
    double time_step = 0.0;     // the stage step, s
    bool operator==(const Data&) const = default;
  } data;

  double length(const Poses& poses) const;
  double value(const Poses& poses) const;
  double potential(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const SpringTerm&) const = default;
};

}  // namespace tumble
