// Conservative advancement (B. Mirtich, "Impulse-based dynamic simulation of rigid body
// systems", 1996, Sec. 2.3) on exact distances, for the time of impact of one pair.
//
// Along the step each body moves as x(s) = x_from + s Δx, R(s) = exp(s θ) R_from. For a fixed
// unit n the separation along n, min_A n·p - max_B n·q, is a lower bound of the signed distance
// (equal to it when n is the separating normal), and it changes at most at the rate
//     μ(n) = |n · (Δx_a - Δx_b)| + |n × θ_a| ρ_a + |n × θ_b| ρ_b,
// ρ the body's spin radius (below). Derivation: a body point moves at Δx + θ × r, r = p - x(s);
// with r⊥ the part of r normal to θ, |n · (θ × r)| = |θ| |n · (θ̂ × r⊥)| <= |n × θ| |r⊥|,
// because θ̂ × r⊥ is normal to θ̂ and as long as r⊥. The supporting points along n lie on the
// core (the rounding radius of a sphere or capsule adds a constant), and |r⊥| is constant along
// the step (R(s) turns about θ̂), so ρ = max over core vertices of |r⊥| at s = 0 (spin_radius).
// From s_k with distance d_k and normal n_k the distance stays >= min_separation up to s_k +
// (d_k - min_separation) / μ(n_k). Each advance is safe by construction; exactness of the
// distances is what makes it so. Measured reason for the spin radius instead of the bounding
// radius: a rolling sphere or a capsule rolling about its axis moves no core point off its
// path's translation, yet |θ| × bounding radius cut its steps to a tenth (random piles).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <vector>

#include "collision/separation.hpp"
#include "tumble/energy/body_kinematics.hpp"

namespace tumble {

// The motion of one body over the step.
struct BodyMotion {
  Eigen::Vector3d x_from = Eigen::Vector3d::Zero();
  Eigen::Vector3d dx = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_from = Eigen::Matrix3d::Identity();
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();  // world rotation vector: log(R_to R_fromᵀ)

  BodyPose at(double s) const;
};

BodyMotion body_motion(const BodyPose& from, const BodyPose& to);

// Largest distance of the given core points (body frame, relative to the centre of mass) from
// the motion's rotation axis through the centre of mass, at the start of the step (constant
// along it). 0 for a motion without rotation.
double spin_radius(const std::vector<Eigen::Vector3d>& core_offsets, const BodyMotion& motion);

// A box containing the body over the whole step: the boxes at both ends grown by θ ρ (a point
// at distance <= ρ from the centre of mass strays at most θ ρ from the chord of its path),
// clipped to the centre-of-mass segment grown by ρ.
Eigen::AlignedBox3d swept_bounds(const Eigen::AlignedBox3d& box_from,
                                 const Eigen::AlignedBox3d& box_to, const BodyMotion& motion,
                                 double rho);

// Advances from s = 0 while every step is provably safe and returns the reached s in [0, t_max]:
// t_max if the pair never comes within min_separation before it, 0 if it already is. Stops once
// the distance is within 1e-3 (d(0) - min_separation) of min_separation, or after 200
// advances. `separation(s)` returns the signed distance and the normal (B to A) at s; a body
// that does not move has motion nullptr; rho_a, rho_b are the bodies' spin radii.
double conservative_advancement(const std::function<Separation(double)>& separation,
                                const BodyMotion* a, double rho_a, const BodyMotion* b,
                                double rho_b, double min_separation, double t_max);

}  // namespace tumble
