#include "tumble/body/mass_properties.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace tumble {
namespace {

constexpr double kPi = std::numbers::pi;

void require_positive(double value, const char* what, const char* function) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream s;
    s << function << ": " << what << " must be positive and finite, got " << value;
    throw std::invalid_argument(s.str());
  }
}

// Fills inertia and the principal frame from mass, volume, centre of mass and J.
MassProperties finish(double mass, double volume, const Eigen::Vector3d& center_of_mass,
                      const Eigen::Matrix3d& second_moment) {
  MassProperties p;
  p.mass = mass;
  p.volume = volume;
  p.center_of_mass = center_of_mass;
  p.second_moment = second_moment;
  p.inertia = second_moment.trace() * Eigen::Matrix3d::Identity() - second_moment;

  // Eigen returns ascending eigenvalues and orthonormal eigenvectors. Make the signs
  // reproducible (largest component of each axis positive), then right-handed.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(p.inertia);
  p.principal_moments = solver.eigenvalues();
  p.principal_axes = solver.eigenvectors();
  for (int k = 0; k < 3; ++k) {
    Eigen::Index largest = 0;
    p.principal_axes.col(k).cwiseAbs().maxCoeff(&largest);
    if (p.principal_axes(largest, k) < 0.0) p.principal_axes.col(k) *= -1.0;
  }
  if (p.principal_axes.determinant() < 0.0) p.principal_axes.col(2) *= -1.0;
  return p;
}

}  // namespace

MassProperties sphere_mass_properties(double radius, double density) {
  require_positive(radius, "radius", "sphere_mass_properties");
  require_positive(density, "density", "sphere_mass_properties");
  // ∫ x² dV over the ball = V r²/5 (each of x², y², z² carries a third of ∫ |X|² = 3/5 V r²).
  const double volume = 4.0 / 3.0 * kPi * radius * radius * radius;
  const double mass = density * volume;
  return finish(mass, volume, Eigen::Vector3d::Zero(),
                mass * radius * radius / 5.0 * Eigen::Matrix3d::Identity());
}

MassProperties box_mass_properties(const Eigen::Vector3d& size, double density) {
  for (int k = 0; k < 3; ++k) require_positive(size[k], "box size", "box_mass_properties");
  require_positive(density, "density", "box_mass_properties");
  // ∫ x² dx over [-a/2, a/2] = a³/12, so J_xx = m a²/12.
  const double volume = size.prod();
  const double mass = density * volume;
  const Eigen::Matrix3d second_moment = (mass / 12.0 * size.cwiseAbs2()).asDiagonal();
  return finish(mass, volume, Eigen::Vector3d::Zero(), second_moment);
}

MassProperties cylinder_mass_properties(double radius, double height, double density) {
  require_positive(radius, "radius", "cylinder_mass_properties");
  require_positive(height, "height", "cylinder_mass_properties");
  require_positive(density, "density", "cylinder_mass_properties");
  // Disc: ∫ x² dA = π r⁴/4 = A r²/4; along the axis ∫ z² dz = h³/12.
  const double volume = kPi * radius * radius * height;
  const double mass = density * volume;
  const Eigen::Vector3d diagonal(mass * radius * radius / 4.0, mass * radius * radius / 4.0,
                                 mass * height * height / 12.0);
  return finish(mass, volume, Eigen::Vector3d::Zero(), diagonal.asDiagonal());
}

MassProperties capsule_mass_properties(double radius, double length, double density) {
  require_positive(radius, "radius", "capsule_mass_properties");
  require_positive(length, "length", "capsule_mass_properties");
  require_positive(density, "density", "capsule_mass_properties");
  // Cylinder part (mass m_c): J = m_c diag(r²/4, r²/4, L²/12).
  // Two hemispheres (together a ball of mass m_s), flat faces at z = ±L/2. For the one at +L/2,
  // with s = z - L/2 >= 0 and m_h = m_s/2:
  //   ∫ x² dm = m_h r²/5                          (half of the ball's)
  //   ∫ z² dm = ∫ (L/2 + s)² dm = m_h (L²/4 + L · 3r/8 + r²/5)
  // using the hemisphere's centroid height 3r/8 and ∫ s² dm = m_h r²/5. The other one is its
  // mirror image. (Equivalent to the usual form I_xx = m_c (3r² + L²)/12 +
  // m_s (2r²/5 + L²/4 + 3Lr/8), I_zz = m_c r²/2 + 2 m_s r²/5.)
  const double r2 = radius * radius;
  const double cylinder_volume = kPi * r2 * length;
  const double ball_volume = 4.0 / 3.0 * kPi * r2 * radius;
  const double m_c = density * cylinder_volume;
  const double m_s = density * ball_volume;
  const double j_xx = m_c * r2 / 4.0 + m_s * r2 / 5.0;
  const double j_zz = m_c * length * length / 12.0 +
                      m_s * (length * length / 4.0 + 3.0 * length * radius / 8.0 + r2 / 5.0);
  return finish(m_c + m_s, cylinder_volume + ball_volume, Eigen::Vector3d::Zero(),
                Eigen::Vector3d(j_xx, j_xx, j_zz).asDiagonal());
}

MassProperties mesh_mass_properties(const TriangleMesh& closed_mesh, double density) {
  require_positive(density, "density", "mesh_mass_properties");
  check_closed(closed_mesh);
  const auto& vertices = closed_mesh.vertices;

  // Divergence theorem, in the form of a sum over the signed tetrahedra T = (0, a, b, c) spanned
  // by a reference point and each triangle (a, b, c counter-clockwise seen from outside, taken
  // relative to the reference point), with D = a · (b × c) = 6 vol(T) (signed):
  //   ∫_T dV     = D / 6
  //   ∫_T X dV   = D / 24 (a + b + c)
  //   ∫_T X Xᵀ dV = D / 120 (a aᵀ + b bᵀ + c cᵀ + (a + b + c)(a + b + c)ᵀ)
  // (the moments of a simplex: for vertices v_i, ∫ X Xᵀ = vol/20 (Σ v_i v_iᵀ + (Σ v_i)(Σ v_i)ᵀ);
  // e.g. F. Tonon, "Explicit exact formulas for the 3-D tetrahedron inertia tensor in terms of
  // its vertex coordinates", J. Math. Stat. 1 (2004); J. Blow, A. Binstock, "How to find the
  // inertia tensor (or other mass properties) of a 3D solid body represented by a triangle
  // mesh" (2004)). Sums over a closed surface give the integrals over the enclosed solid
  // whatever the reference point; the vertex centroid is used so that the final shift to the
  // centre of mass (J_com = J_ref - m d dᵀ, d the centre of mass relative to the reference)
  // cancels little even when the mesh is far from its origin.
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();
  for (const auto& v : vertices) reference += v;
  reference /= static_cast<double>(vertices.size());

  double sum_d = 0.0;                                    // Σ D        = 6 V
  Eigen::Vector3d sum_first = Eigen::Vector3d::Zero();   // Σ D s      = 24 ∫ X dV
  Eigen::Matrix3d sum_second = Eigen::Matrix3d::Zero();  // Σ D (...)  = 120 ∫ X Xᵀ dV
  for (const auto& tri : closed_mesh.triangles) {
    const Eigen::Vector3d a = vertices[static_cast<std::size_t>(tri[0])] - reference;
    const Eigen::Vector3d b = vertices[static_cast<std::size_t>(tri[1])] - reference;
    const Eigen::Vector3d c = vertices[static_cast<std::size_t>(tri[2])] - reference;
    const Eigen::Vector3d s = a + b + c;
    const double d = a.dot(b.cross(c));
    sum_d += d;
    sum_first += d * s;
    sum_second +=
        d * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  const double volume = sum_d / 6.0;

  Eigen::Vector3d lo = vertices.front();
  Eigen::Vector3d hi = vertices.front();
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double size = (hi - lo).maxCoeff();
  if (!(volume > kDegenerateVolumeRatio * size * size * size)) {
    std::ostringstream s;
    s << "mesh_mass_properties: the mesh has volume " << volume
      << (volume < 0.0 ? " (inside-out: the triangles must be counter-clockwise seen from outside)"
                       : " (flat or degenerate)");
    throw MeshError(s.str());
  }

  const double mass = density * volume;
  const Eigen::Vector3d offset = sum_first / (4.0 * sum_d);  // (Σ D s / 24) / V
  const Eigen::Matrix3d second_about_reference = density / 120.0 * sum_second;
  // Parallel-axis theorem for J: ∫ ρ (Y + d)(Y + d)ᵀ = J_com + m d dᵀ (∫ ρ Y = 0).
  const Eigen::Matrix3d second_moment = second_about_reference - mass * offset * offset.transpose();
  return finish(mass, volume, reference + offset, second_moment);
}

MassProperties with_mass(const MassProperties& p, double mass) {
  require_positive(mass, "mass", "with_mass");
  require_positive(p.mass, "the mass of the given properties", "with_mass");
  const double scale = mass / p.mass;
  MassProperties q = p;
  q.mass = mass;
  q.second_moment = scale * p.second_moment;
  q.inertia = scale * p.inertia;
  q.principal_moments = scale * p.principal_moments;
  return q;
}

}  // namespace tumble
