// A constant world-frame force applied at a body point and a constant world-frame torque.
//
//   V_force  = -F·p(q)                       p the application point (point kinematics)
//   V_torque = ½ tr(R R_tᵀ [τ]x)             R_t the orientation at the start of the step
//
// A constant torque has no potential on SO(3); V_torque is its per-step work potential: it is
// linear in R, its gradient at R = R_t is exactly -τ (tr([e_j]x[τ]x) = -2 τ_j), and for a step
// that rotates by angle θ about n it equals -sin θ τ·n, which is -θ τ·n to O(θ³). The work done
// is accumulated step by step for the energy report.
#pragma once

#include <Eigen/Core>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

struct ForceTerm {
  int body = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // shape frame, relative to the centre of mass
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
  // What the steps write (Simulation::predict; the model fields above are never written by a
  // step).
  struct Data {
    Eigen::Matrix3d start_rotation = Eigen::Matrix3d::Identity();  // R_t
    bool operator==(const Data&) const = default;
  } data;

  double value(const Poses& poses) const {
    return force_potential(poses) + torque_work_potential(poses);
  }
  double force_potential(const Poses& poses) const;
  double torque_work_potential(const Poses& poses) const;
  // The work potential of the torque for the turn from `from` to `to` (energy report).
  double torque_work(const Poses& from, const Poses& to) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  bool operator==(const ForceTerm&) const = default;
};

}  // namespace tumble
