// The distance of a primitive pair as a function of the two bodies' DOFs, with its exact gradient
// and Hessian: what the contact barrier acts on (energy/contact.hpp).
//
// Each kind is a function f(y) of world vectors y_i attached to the bodies (points p = x + R r,
// directions e = R e_0) that equals the distance on its region of the pair's closest-point
// classification:
//   point_point  |p - q|                                  (vertex–vertex, sphere centres)
//   point_edge   |s - (s·û)û|, s = p - o                  (a point against an edge's line)
//   point_face   n·(p - o)                                 (a point over a face, or the ground)
//   edge_edge    σ (p_a - p_b)·(u×v)/|u×v|                 (two edges' lines, σ = ±1)
// The derivatives in y are by hand (below), the chain rule through the bodies' kinematics
// (body_kinematics.hpp) is exact for both parametrizations:
//   ∇_q f = Σ_i J_iᵀ ∂f/∂y_i,   ∇²_q f = Σ_ij J_iᵀ ∂²f/∂y_i∂y_j J_j + Σ_i Σ_c ∂f/∂y_ic ∂²y_ic/∂q².
// Unlike a frozen contact (a fixed normal through fixed points), f keeps the curvature of the
// distance itself: the closest points sliding along their features and the normal turning with
// the bodies. Without it Newton sees no cost in pivoting a body about a contact whose gap the
// pivot closes at second order, and crawls against the time-of-impact bound (measured: 50
// iterations per step on random box piles, the gap falling to 1e-10 m).
#pragma once

#include <Eigen/Core>
#include <array>

#include "tumble/energy/term_derivatives.hpp"

namespace tumble {

enum class PairKind { point_point, point_edge, point_face, edge_edge };

// A vector attached to side 0 (body a) or 1 (body b) of a pair: a point (shape frame, relative to
// the centre of mass; world for a kWorld side) or a direction (shape frame; world for kWorld).
struct AttachedVector {
  int side = 0;
  bool direction = false;
  Eigen::Vector3d local = Eigen::Vector3d::Zero();
};

// The vectors of each kind, in this order:
//   point_point  p (side a), q (side b)
//   point_edge   p, o, û (unit)     p on one side, the edge (o, û) on the other
//   point_face   p, o, n (unit)     p on one side, the plane (o, n) on the other
//   edge_edge    p_a, u (side a), p_b, v (side b)
struct PrimitiveDistance {
  PairKind kind = PairKind::point_point;
  std::array<AttachedVector, 4> vectors;
  double sign = 1.0;  // σ of edge_edge

  int count() const {
    return kind == PairKind::point_point ? 2 : kind == PairKind::edge_edge ? 4 : 3;
  }
  double value(const Poses& poses, const std::array<int, 2>& bodies) const;
  // Gradient and exact Hessian over the 12 DOFs of the two bodies (kWorld slots stay zero).
  TermDerivatives derivatives(const Poses& poses, const std::array<int, 2>& bodies) const;
};

}  // namespace tumble
