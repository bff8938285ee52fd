// Mass properties of rigid bodies of uniform density: mass, centre of mass, second moment and
// inertia tensor, principal frame.
//
// Conventions (part of the interface):
//   X                 position relative to the centre of mass, in the shape frame
//   second_moment J = ∫ ρ X Xᵀ dV                       (about the centre of mass)
//   inertia       I = tr(J) 1 - J = ∫ ρ (|X|² 1 - X Xᵀ) dV
//   inertia = principal_axes * diag(principal_moments) * principal_axesᵀ, moments ascending,
//   principal_axes a rotation (orthonormal columns, det = +1).
// The rotational kinetic energy is ½ ωᵀ I ω = ½ ∫ ρ |Ṙ X|² dV = ½ tr(Ṙ J Ṙᵀ): formulations in
// terms of the rotation matrix use J, those in terms of the angular velocity use I.
//
// Primitives are centred at the shape origin (centre of mass = 0) with their axes along the shape
// axes; capsule and cylinder have their axis along z. Invalid arguments (non-positive or
// non-finite sizes, density or mass) throw std::invalid_argument.
#pragma once

#include <Eigen/Core>

#include "tumble/body/mesh.hpp"

namespace tumble {

struct MassProperties {
  double mass = 0;
  double volume = 0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();      // in the shape frame
  Eigen::Matrix3d second_moment = Eigen::Matrix3d::Zero();       // J about the centre of mass
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();             // tr(J) 1 - J, same point/frame
  Eigen::Matrix3d principal_axes = Eigen::Matrix3d::Identity();  // columns, rotation (det +1)
  Eigen::Vector3d principal_moments = Eigen::Vector3d::Zero();   // ascending
};

// Solid sphere: V = 4/3 π r³, J = m r²/5 1, I = 2/5 m r² 1.
MassProperties sphere_mass_properties(double radius, double density);

// Solid box with full edge lengths `size` = (a, b, c): V = abc, J = m/12 diag(a², b², c²).
MassProperties box_mass_properties(const Eigen::Vector3d& size, double density);

// Capsule: a cylinder of radius r and length L (along z, centred) capped by two solid
// hemispheres of radius r. Total length L + 2r. L must be > 0 (use a sphere for L = 0).
MassProperties capsule_mass_properties(double radius, double length, double density);

// Solid cylinder of radius r and height h along z, centred: V = π r² h,
// J = m diag(r²/4, r²/4, h²/12).
MassProperties cylinder_mass_properties(double radius, double height, double density);

// Solid bounded by a closed triangle mesh (outward winding), in the mesh's frame; the mesh origin
// need not be the centre of mass. Exact for the polyhedron (up to rounding): divergence theorem
// with the closed-form integrals over the tetrahedra (c, v0, v1, v2), c a reference point.
// Throws MeshError if the mesh is not closed (check_closed) or its volume is not positive
// (inside-out or degenerate; unlike load_obj this function does not flip meshes), and
// std::invalid_argument if density <= 0.
MassProperties mesh_mass_properties(const TriangleMesh& closed_mesh, double density);

// The same shape with total mass `mass` (the density is rescaled): mass, J, I and the principal
// moments scale by mass / p.mass; volume, centre of mass and principal axes are unchanged.
// Throws std::invalid_argument if mass <= 0 or p.mass <= 0.
MassProperties with_mass(const MassProperties& p, double mass);

}  // namespace tumble
