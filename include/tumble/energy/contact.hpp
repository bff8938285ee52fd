// Contact between two body features (or a body and the ground): a smooth log barrier on the gap
// that keeps bodies apart, and lagged, smoothed Coulomb friction. One term per contact point.
//
// Barrier (IPC: Li et al., "Incremental Potential Contact", 2020, eq. 6), with d̂ the activation
// distance and κ the barrier stiffness:
//     b(d) = -κ (d - d̂)² ln(d / d̂)   for 0 < d < d̂,   0 for d >= d̂,   +∞ for d <= 0
// It is C² at d̂ (b, b' and b'' vanish there) and grows without bound as d -> 0, so a line search
// on the true energy never accepts an interpenetrating configuration. The gap is the one of the
// frozen contact: d(q) = n·(p_a(q) - p_b(q)) - r with body-attached points p_a, p_b, the world
// normal n and the rounding radius r fixed for the Newton solve (the contact set is recomputed
// between solves).
//
// Friction (IPC, eq. 14-16, lagged): with T a tangent basis of n, the tangential relative
// displacement of the two material contact points during the step is
//     u(q) = Tᵀ [(c_a(q) - c_b(q)) - (c_a(q_t) - c_b(q_t))]
// and the dissipation potential is D = μ λ f0(|u|), λ the lagged normal force -b'(d) of the
// contact set's query configuration. f0 smooths the static-dynamic transition over the slip
// distance ε = ε_v h: f0' = f1 with
//     f1(y) = 2 y/ε - y²/ε²  for y < ε,   1 for y >= ε
// so the friction force μ λ f1(|u|) reaches the Coulomb bound μλ at slip speed ε_v; below it the
// contact sticks with stiffness 2 μ λ / ε (creep speed below ε_v).
#pragma once

#include <Eigen/Core>

#include "tumble/energy/point_pair.hpp"

namespace tumble {

struct BarrierParameters {
  double activation_distance = 1e-3;  // d̂, m
  double stiffness = 0.0;             // κ, N/m
};

// b(d) and its first two derivatives in d.
double log_barrier(double d, const BarrierParameters& p);
double log_barrier_derivative(double d, const BarrierParameters& p);
double log_barrier_second_derivative(double d, const BarrierParameters& p);

struct ContactTerm {
  PointAttachment a;  // barrier points (a sphere's centre, a box corner, ...)
  PointAttachment b;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // world, from b towards a
  double radius = 0.0;                                // rounding radius subtracted from the gap
  BarrierParameters barrier;

  // Friction: material contact points (on the surfaces), tangent basis, lagged normal force.
  PointAttachment friction_a;
  PointAttachment friction_b;
  Eigen::Matrix<double, 3, 2> tangent = Eigen::Matrix<double, 3, 2>::Zero();
  Eigen::Vector3d start_separation = Eigen::Vector3d::Zero();  // c_a(q_t) - c_b(q_t)
  double friction_coefficient = 0.0;                           // μ
  double normal_force = 0.0;                                   // λ, lagged
  double slip_distance = 1e-7;                                 // ε = ε_v h, m

  double gap(const Poses& poses) const;
  double value(const Poses& poses) const;
  double barrier_energy(const Poses& poses) const { return log_barrier(gap(poses), barrier); }
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
};

// An orthonormal basis of the plane orthogonal to the unit vector n (deterministic in n).
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& n);

}  // namespace tumble
