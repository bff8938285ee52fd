// Contact energy terms: a smooth log barrier on the distance of one primitive pair
// (collision/primitive_pairs.hpp), and lagged, smoothed Coulomb friction.
//
// Barrier (IPC: Li et al., "Incremental Potential Contact", 2020, eq. 6), with d̂ the activation
// distance and κ the barrier stiffness:
//     b(d) = -κ (d - d̂)² ln(d / d̂)   for 0 < d < d̂,   0 for d >= d̂,   +∞ for d <= 0
// It is C² at d̂ (b, b' and b'' vanish there) and grows without bound as d -> 0. The barrier's
// distance is the true one: the contact stage (sim/contact_stage.hpp) finds the primitive pairs
// and their closest points again at every Newton iterate and line-search trial. A BarrierTerm is
// one pair with the distance function of its closest-point region (energy/primitive_distance.hpp)
// minus the rounding radius r: at the configuration where it was found it is the distance, with
// its exact gradient and Hessian (the closest points sliding, the normal turning).
// Edge–edge pairs carry IPC's mollifier: the term is m(x) b(d), x = |e_a × e_b|² with body-fixed
// edge vectors, exact in x (value, gradient and Hessian).
//
// Friction (IPC, eq. 14-16, lagged): with T a tangent basis of n, the tangential relative
// displacement of the two material contact points during the step is
//     u(q) = Tᵀ [(c_a(q) - c_b(q)) - (c_a(q_t) - c_b(q_t))]
// and the dissipation potential is D = μ λ f0(|u|), λ the lagged normal force -b'(d) of the
// step's start configuration. f0 smooths the static-dynamic transition over the slip distance
// ε = ε_v h: f0' = f1 with
//     f1(y) = 2 y/ε - y²/ε²  for y < ε,   1 for y >= ε
// so the friction force μ λ f1(|u|) reaches the Coulomb bound μλ at slip speed ε_v; below it the
// contact sticks with stiffness 2 μ λ / ε (creep speed below ε_v).
#pragma once

#include <Eigen/Core>

#include <array>

#include "tumble/energy/point_pair.hpp"
#include "tumble/energy/primitive_distance.hpp"

namespace tumble {

struct BarrierParameters {
  double activation_distance = 1e-3;  // d̂, m
  double stiffness = 0.0;             // κ, N/m
};

// b(d) and its first two derivatives in d.
double log_barrier(double d, const BarrierParameters& p);
double log_barrier_derivative(double d, const BarrierParameters& p);
double log_barrier_second_derivative(double d, const BarrierParameters& p);

// IPC's edge–edge mollifier (Sec. 4.3) m(x) = (2 - x/ε_x) x/ε_x below ε_x, 1 above, and its
// derivatives in x; ε_x = kMollifierFraction |e_a|² |e_b|², so edges closer to parallel than
// asin(√1e-3) ≈ 1.8° are faded out (IPC's value).
inline constexpr double kMollifierFraction = 1e-3;
struct Mollifier {
  double value = 1.0;
  double first = 0.0;
  double second = 0.0;
};
Mollifier edge_mollifier(double x, double threshold);

struct BarrierTerm {
  std::array<int, 2> bodies{kWorld, kWorld};  // sides a and b
  PrimitiveDistance distance;                 // of the pair's region, exact derivatives
  double radius = 0.0;                        // rounding radius subtracted from the distance
  BarrierParameters barrier;
  // Edge–edge pairs: edge vectors in the shape frames of a and b, and the mollifier's ε_x
  // (0: no mollifier).
  Eigen::Vector3d edge_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d edge_b = Eigen::Vector3d::Zero();
  double mollifier_threshold = 0.0;
  // The barrier counts the pair this many times (Contact::multiplicity): value, derivatives and
  // normal force are scaled by it.
  double multiplicity = 1.0;

  double gap(const Poses& poses) const { return distance.value(poses, bodies) - radius; }
  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  // The normal force -m(x) b'(d) that the pair carries (what friction is lagged on).
  double normal_force(const Poses& poses) const;
};

struct FrictionTerm {
  PointAttachment a;  // material contact points (on the surfaces)
  PointAttachment b;
  Eigen::Matrix<double, 3, 2> tangent = Eigen::Matrix<double, 3, 2>::Zero();
  Eigen::Vector3d start_separation = Eigen::Vector3d::Zero();  // c_a(q_t) - c_b(q_t)
  double coefficient = 0.0;                                    // μ
  double normal_force = 0.0;                                   // λ, lagged
  double slip_distance = 1e-7;                                 // ε = ε_v h, m

  // Whether the term acts at all (a frictionless pair or a pair without a normal force does
  // not).
  bool active() const { return coefficient > 0.0 && normal_force > 0.0; }
  // The largest friction force μλ, N.
  double bound() const { return coefficient * normal_force; }
  // Tangential slip u of the material contact points during the step, m.
  Eigen::Vector2d slip(const Poses& poses) const;
  // du/dq over the 6 DOFs of each of the two bodies (columns 0-5: a.body, 6-11: b.body; a
  // kWorld side has zero columns).
  Eigen::Matrix<double, 2, 12> slip_jacobian(const Poses& poses) const;
  std::array<int, 2> bodies() const { return {a.body, b.body}; }

  double value(const Poses& poses) const;
  TermDerivatives derivatives(const Poses& poses, HessianKind kind) const;
  // The gradient of `derivatives` alone (its Hessian left zero).
  TermDerivatives gradient(const Poses& poses) const;
  // The part of `derivatives`' Hessian that the slip's own curvature gives (the force ∇_u D on
  // the second-order kinematics of the points, point_pair.hpp), without the gradient and without
  // D's curvature in u: what the quadratic model keeps of a contact that Newton's prox step
  // treats through its linearised slip (solver/friction_kinks.hpp).
  TermDerivatives slip_curvature(const Poses& poses, HessianKind kind) const;
  // The rest of `derivatives`' Hessian: D's curvature in u through the slip's Jacobian, Jᵀ ∇²_u D J
  // (μλ/|u| across the slip outside the smooth zone), without the gradient. What the quadratic
  // model of a prox step adds where it is indefinite without it (solver/newton.cpp).
  TermDerivatives slip_hessian(const Poses& poses) const;
  // The friction force on a's material point (world, N): -∂D/∂p_a = -T ∇_u D; b receives the
  // opposite. The gradient of `derivatives` without its Hessian.
  Eigen::Vector3d force(const Poses& poses) const;
};

// An orthonormal basis of the plane orthogonal to the unit vector n (deterministic in n).
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& n);

}  // namespace tumble
