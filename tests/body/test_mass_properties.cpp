// Mass properties and meshes. Every expected value is a closed form written out here, derived
// independently of the implementation (textbook formulas, the parallel-axis theorem for the
// capsule's hemispheres, Dirichlet's simplex integrals for the tetrahedron).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "tumble/body/mass_properties.hpp"
#include "tumble/body/mesh.hpp"

namespace tumble {
namespace {

constexpr double kPi = std::numbers::pi;

std::string mesh_path(const std::string& name) {
  return std::string(TUMBLE_TEST_DATA_DIR) + "/meshes/" + name;
}

// |a - b| <= tol |b| (matrices: Frobenius norm).
template <typename A, typename B>
::testing::AssertionResult relatively_near(const A& actual, const B& expected, double tol) {
  double error = 0;
  double scale = 0;
  if constexpr (std::is_arithmetic_v<A>) {
    error = std::abs(actual - expected);
    scale = std::abs(expected);
  } else {
    error = (actual - expected).norm();
    scale = expected.norm();
  }
  if (error <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "relative error " << error / scale << " > " << tol << "\nactual:\n"
         << actual << "\nexpected:\n"
         << expected;
}

// Checks the principal frame: a rotation whose columns diagonalise the inertia into the
// ascending principal moments.
void expect_valid_principal_frame(const MassProperties& p, double tol) {
  const Eigen::Matrix3d& Q = p.principal_axes;
  EXPECT_TRUE(relatively_near(Q.transpose() * Q, Eigen::Matrix3d::Identity(), tol));
  EXPECT_NEAR(Q.determinant(), 1.0, tol);
  EXPECT_LE(p.principal_moments[0], p.principal_moments[1]);
  EXPECT_LE(p.principal_moments[1], p.principal_moments[2]);
  const Eigen::Matrix3d diagonal = p.principal_moments.asDiagonal();
  EXPECT_TRUE(relatively_near(Q.transpose() * p.inertia * Q, diagonal, tol));
  EXPECT_TRUE(relatively_near(Q * diagonal * Q.transpose(), p.inertia, tol));
}

void expect_inertia_is_trace_minus_j(const MassProperties& p, double tol) {
  const Eigen::Matrix3d J = p.second_moment;
  EXPECT_TRUE(relatively_near(p.inertia, J.trace() * Eigen::Matrix3d::Identity() - J, tol));
}

// Expects `f` to throw MeshError whose message contains every one of `parts`.
template <typename F>
void expect_mesh_error(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no MeshError thrown";
  } catch (const MeshError& e) {
    const std::string message = e.what();
    for (const auto& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "message '" << message << "' lacks '" << part << "'";
    }
  }
}

TriangleMesh translated_box_mesh(const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
  TriangleMesh mesh;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner((k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5);
    mesh.vertices.push_back(centre + size.cwiseProduct(corner));
  }
  // Outward counter-clockwise (bit 0 = x, bit 1 = y, bit 2 = z).
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return mesh;
}

// ---- primitives ------------------------------------------------------------------------------

TEST(MassProperties, Sphere) {
  const double r = 0.37;
  const double rho = 1234.5;
  const MassProperties p = sphere_mass_properties(r, rho);
  const double volume = 4.0 / 3.0 * kPi * std::pow(r, 3);
  const double mass = rho * volume;
  const double moment = 0.4 * mass * r * r;  // 2/5 m r²
  EXPECT_TRUE(relatively_near(p.volume, volume, 1e-12));
  EXPECT_TRUE(relatively_near(p.mass, mass, 1e-12));
  EXPECT_TRUE(relatively_near(p.inertia, moment * Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(relatively_near(p.second_moment, moment / 2 * Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(relatively_near(p.principal_moments, Eigen::Vector3d::Constant(moment), 1e-12));
  EXPECT_EQ(p.center_of_mass, Eigen::Vector3d::Zero());
  expect_valid_principal_frame(p, 1e-12);
}

TEST(MassProperties, Box) {
  const Eigen::Vector3d size(0.1, 0.2, 0.3);
  const double rho = 2700;
  const MassProperties p = box_mass_properties(size, rho);
  const double a = size.x(), b = size.y(), c = size.z();
  const double mass = rho * a * b * c;
  const Eigen::Matrix3d inertia =
      Eigen::Vector3d(mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12,
                      mass * (a * a + b * b) / 12)
          .asDiagonal();
  EXPECT_TRUE(relatively_near(p.volume, a * b * c, 1e-12));
  EXPECT_TRUE(relatively_near(p.mass, mass, 1e-12));
  EXPECT_TRUE(relatively_near(p.inertia, inertia, 1e-12));
  expect_inertia_is_trace_minus_j(p, 1e-12);
  // Ascending: z has the smallest moment, x the largest.
  EXPECT_TRUE(relatively_near(p.principal_moments,
                              Eigen::Vector3d(inertia(2, 2), inertia(1, 1), inertia(0, 0)), 1e-12));
  EXPECT_NEAR(std::abs(p.principal_axes(2, 0)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(p.principal_axes(0, 2)), 1.0, 1e-12);
  expect_valid_principal_frame(p, 1e-12);
}

TEST(MassProperties, Cylinder) {
  const double r = 0.25;
  const double h = 0.9;
  const double rho = 7.5;
  const MassProperties p = cylinder_mass_properties(r, h, rho);
  const double mass = rho * kPi * r * r * h;
  const double i_xx = mass * (3 * r * r + h * h) / 12;
  const double i_zz = mass * r * r / 2;
  EXPECT_TRUE(relatively_near(p.volume, kPi * r * r * h, 1e-12));
  EXPECT_TRUE(relatively_near(p.mass, mass, 1e-12));
  EXPECT_TRUE(relatively_near(
      p.inertia, Eigen::Vector3d(i_xx, i_xx, i_zz).asDiagonal().toDenseMatrix(), 1e-12));
  expect_inertia_is_trace_minus_j(p, 1e-12);
  expect_valid_principal_frame(p, 1e-12);
}

TEST(MassProperties, Capsule) {
  const double r = 0.2;
  const double L = 0.7;
  const double rho = 950;
  const MassProperties p = capsule_mass_properties(r, L, rho);
  // Cylinder part plus two hemispheres. A solid hemisphere of mass m_h has its centroid 3r/8
  // from its flat face; about its centroid its moments are 2/5 m_h r² (axis of symmetry) and
  // (2/5 - 9/64) m_h r² = 83/320 m_h r² (perpendicular). Parallel axis with d = L/2 + 3r/8.
  const double m_c = rho * kPi * r * r * L;
  const double m_h = rho * 2.0 / 3.0 * kPi * std::pow(r, 3);
  const double d = L / 2 + 3 * r / 8;
  const double i_xx =
      m_c * (3 * r * r + L * L) / 12 + 2 * (83.0 / 320.0 * m_h * r * r + m_h * d * d);
  const double i_zz = m_c * r * r / 2 + 2 * (0.4 * m_h * r * r);
  EXPECT_TRUE(relatively_near(p.mass, m_c + 2 * m_h, 1e-12));
  EXPECT_TRUE(relatively_near(p.volume, kPi * r * r * L + 4.0 / 3.0 * kPi * std::pow(r, 3), 1e-12));
  EXPECT_TRUE(relatively_near(
      p.inertia, Eigen::Vector3d(i_xx, i_xx, i_zz).asDiagonal().toDenseMatrix(), 1e-12));
  expect_inertia_is_trace_minus_j(p, 1e-12);
  expect_valid_principal_frame(p, 1e-12);
}

TEST(MassProperties, InvalidPrimitiveArguments) {
  const double nan = std::nan("");
  EXPECT_THROW(sphere_mass_properties(0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(sphere_mass_properties(1.0, -1.0), std::invalid_argument);
  EXPECT_THROW(sphere_mass_properties(nan, 1.0), std::invalid_argument);
  EXPECT_THROW(box_mass_properties(Eigen::Vector3d(1, 0, 1), 1.0), std::invalid_argument);
  EXPECT_THROW(box_mass_properties(Eigen::Vector3d(1, 1, -1), 1.0), std::invalid_argument);
  EXPECT_THROW(box_mass_properties(Eigen::Vector3d(1, 1, 1), 0.0), std::invalid_argument);
  EXPECT_THROW(capsule_mass_properties(-0.1, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(capsule_mass_properties(0.1, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(capsule_mass_properties(0.1, 1.0, INFINITY), std::invalid_argument);
  EXPECT_THROW(cylinder_mass_properties(0.1, -1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(cylinder_mass_properties(0.0, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(cylinder_mass_properties(0.1, 1.0, 0.0), std::invalid_argument);
  bool threw = false;
  try {
    sphere_mass_properties(-2.0, 1.0);
  } catch (const std::invalid_argument& e) {
    threw = true;
    EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(threw) << "a negative radius must be rejected";
}

TEST(MassProperties, WithMass) {
  const Eigen::Vector3d size(0.1, 0.2, 0.3);
  const MassProperties p = box_mass_properties(size, 2700);
  const MassProperties q = with_mass(p, 5.0);
  // The same box with the density that gives 5 kg.
  const MassProperties expected = box_mass_properties(size, 5.0 / (0.1 * 0.2 * 0.3));
  EXPECT_DOUBLE_EQ(q.mass, 5.0);
  EXPECT_EQ(q.volume, p.volume);
  EXPECT_EQ(q.center_of_mass, p.center_of_mass);
  EXPECT_EQ(q.principal_axes, p.principal_axes);
  EXPECT_TRUE(relatively_near(q.inertia, expected.inertia, 1e-12));
  EXPECT_TRUE(relatively_near(q.second_moment, expected.second_moment, 1e-12));
  EXPECT_TRUE(relatively_near(q.principal_moments, expected.principal_moments, 1e-12));
  // Inertia of a 5 kg box: m (b² + c²) / 12 about x.
  EXPECT_TRUE(relatively_near(q.inertia(0, 0), 5.0 * (0.04 + 0.09) / 12, 1e-12));
  EXPECT_THROW(with_mass(p, 0.0), std::invalid_argument);
  EXPECT_THROW(with_mass(p, -1.0), std::invalid_argument);
  EXPECT_THROW(with_mass(MassProperties{}, 1.0), std::invalid_argument);
}

// ---- meshes ----------------------------------------------------------------------------------

void expect_equals_box(const MassProperties& p, const Eigen::Vector3d& size,
                       const Eigen::Vector3d& centre, double rho) {
  const MassProperties box = box_mass_properties(size, rho);
  EXPECT_TRUE(relatively_near(p.volume, box.volume, 1e-12));
  EXPECT_TRUE(relatively_near(p.mass, box.mass, 1e-12));
  EXPECT_TRUE(relatively_near(p.center_of_mass, centre, 1e-12));
  EXPECT_TRUE(relatively_near(p.second_moment, box.second_moment, 1e-12));
  EXPECT_TRUE(relatively_near(p.inertia, box.inertia, 1e-12));
  EXPECT_TRUE(relatively_near(p.principal_moments, box.principal_moments, 1e-12));
  expect_valid_principal_frame(p, 1e-12);
}

TEST(MeshMassProperties, BoxObjMatchesPrimitive) {
  const TriangleMesh mesh = load_obj(mesh_path("box.obj"));
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_GT(signed_volume(mesh), 0.0);
  expect_equals_box(mesh_mass_properties(mesh, 2700), Eigen::Vector3d(0.1, 0.2, 0.3),
                    Eigen::Vector3d(1, 2, 3), 2700);
}

TEST(MeshMassProperties, InsideOutObjIsFlipped) {
  const TriangleMesh mesh = load_obj(mesh_path("box_inside_out.obj"));
  EXPECT_GT(signed_volume(mesh), 0.0);
  expect_equals_box(mesh_mass_properties(mesh, 2700), Eigen::Vector3d(0.1, 0.2, 0.3),
                    Eigen::Vector3d(1, 2, 3), 2700);
}

TEST(MeshMassProperties, DuplicatedVerticesAreMerged) {
  const TriangleMesh mesh = load_obj(mesh_path("box_unwelded.obj"));
  EXPECT_EQ(mesh.vertices.size(), 8u);
  expect_equals_box(mesh_mass_properties(mesh, 2700), Eigen::Vector3d(0.1, 0.2, 0.3),
                    Eigen::Vector3d(1, 2, 3), 2700);
}

TEST(MeshMassProperties, HexagonalPrismObj) {
  // Regular hexagon of circumradius s: area 3√3/2 s², polar moment of area 5√3/8 s⁴, so per unit
  // mass ∫ (x² + y²) = 5/12 s² and, by symmetry, ∫ x² = ∫ y² = 5/24 s².
  const double s = 1.0;
  const double h = 2.0;
  const double rho = 3.0;
  const double volume = 1.5 * std::sqrt(3.0) * s * s * h;
  const double m = rho * volume;
  const double i_xx = m * (5.0 / 24.0 * s * s + h * h / 12.0);
  const double i_zz = m * 5.0 / 12.0 * s * s;
  const TriangleMesh mesh = load_obj(mesh_path("hexagonal_prism.obj"));
  EXPECT_EQ(mesh.triangles.size(), 2u * 4u + 6u * 2u);
  const MassProperties p = mesh_mass_properties(mesh, rho);
  EXPECT_TRUE(relatively_near(p.volume, volume, 1e-12));
  EXPECT_TRUE(relatively_near(p.center_of_mass, Eigen::Vector3d(0, 0, 1), 1e-12));
  EXPECT_TRUE(relatively_near(
      p.inertia, Eigen::Vector3d(i_xx, i_xx, i_zz).asDiagonal().toDenseMatrix(), 1e-12));
}

TEST(MeshMassProperties, TouchingPartsAreNotMerged) {
  // Two unit cubes centred at (0.5, 0.5, 0.5) and (1.5, 1.5, 0.5): centre of mass (1, 1, 0.5),
  // J = Σ (ρ/12 1 + ρ d dᵀ) with d = ±(0.5, 0.5, 0).
  const double rho = 2.0;
  const TriangleMesh mesh = load_obj(mesh_path("two_cubes_touching.obj"));
  EXPECT_EQ(mesh.vertices.size(), 16u);
  const MassProperties p = mesh_mass_properties(mesh, rho);
  const Eigen::Vector3d d(0.5, 0.5, 0.0);
  const Eigen::Matrix3d J =
      2.0 * (rho / 12.0 * Eigen::Matrix3d::Identity() + rho * d * d.transpose());
  EXPECT_TRUE(relatively_near(p.mass, 2.0 * rho, 1e-12));
  EXPECT_TRUE(relatively_near(p.center_of_mass, Eigen::Vector3d(1.0, 1.0, 0.5), 1e-12));
  EXPECT_TRUE(relatively_near(p.second_moment, J, 1e-12));
}

TEST(MeshMassProperties, FarFromOrigin) {
  // The centre of mass far from the mesh origin: the result must not lose precision (a sum of
  // tetrahedra from the mesh origin followed by the parallel-axis shift would lose ~9 digits).
  const TriangleMesh mesh =
      translated_box_mesh(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(1000.0, -2000.0, 500.0));
  // The box actually represented: corner coordinates are rounded to doubles (relative to the edge
  // lengths that is ~1e-12); the differences and midpoints below are exact.
  const Eigen::Vector3d lo = mesh.vertices[0];
  const Eigen::Vector3d hi = mesh.vertices[7];
  const Eigen::Vector3d size = hi - lo;
  const Eigen::Vector3d centre = lo + size / 2;
  ASSERT_TRUE(relatively_near(size, Eigen::Vector3d(0.1, 0.2, 0.3), 1e-10));
  expect_equals_box(mesh_mass_properties(mesh, 10.0), size, centre, 10.0);
}

// Tetrahedron p0 + A u, u in the standard simplex {u >= 0, Σu <= 1}. Dirichlet:
// ∫ u^a v^b w^c = a! b! c! / (a + b + c + 3)!, so ∫ 1 = 1/6, ∫ u = 1/24, ∫ u² = 1/60,
// ∫ uv = 1/120. With X = p0 + A u and dV = det(A) du:
//   V = det A / 6, ∫ X = det A (p0/6 + A 1/24), ∫ X Xᵀ = det A (p0 p0ᵀ/6 + (p0 (A1)ᵀ +
//   (A1) p0ᵀ)/24 + A M Aᵀ), M = (I + 1 1ᵀ)/120.
struct TetrahedronClosedForm {
  double volume;
  Eigen::Vector3d centroid;
  Eigen::Matrix3d second_moment_about_centroid;  // per unit density
};
TetrahedronClosedForm tetrahedron_closed_form(const std::array<Eigen::Vector3d, 4>& p) {
  Eigen::Matrix3d A;
  A << p[1] - p[0], p[2] - p[0], p[3] - p[0];
  const double det = A.determinant();
  const Eigen::Vector3d a1 = A * Eigen::Vector3d::Ones();
  const Eigen::Matrix3d M = (Eigen::Matrix3d::Identity() + Eigen::Matrix3d::Ones()) / 120.0;
  const double volume = det / 6;
  const Eigen::Vector3d first = det * (p[0] / 6 + a1 / 24);
  const Eigen::Matrix3d second =
      det * (p[0] * p[0].transpose() / 6 + (p[0] * a1.transpose() + a1 * p[0].transpose()) / 24 +
             A * M * A.transpose());
  const Eigen::Vector3d centroid = first / volume;
  return {volume, centroid, second - volume * centroid * centroid.transpose()};
}

const std::array<Eigen::Vector3d, 4> kTetrahedron = {
    Eigen::Vector3d(0.3, -0.2, 1.1), Eigen::Vector3d(1.7, 0.1, 0.9), Eigen::Vector3d(0.5, 1.4, 1.3),
    Eigen::Vector3d(0.6, 0.4, 2.2)};

TEST(MeshMassProperties, TetrahedronClosedForm) {
  const TetrahedronClosedForm expected = tetrahedron_closed_form(kTetrahedron);
  ASSERT_NEAR(expected.volume, 2.32 / 6, 1e-14);  // the determinant noted in tetrahedron.obj
  const double rho = 3.0;
  const Eigen::Matrix3d J = rho * expected.second_moment_about_centroid;
  const Eigen::Matrix3d I = J.trace() * Eigen::Matrix3d::Identity() - J;

  TriangleMesh in_memory;
  in_memory.vertices.assign(kTetrahedron.begin(), kTetrahedron.end());
  in_memory.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const TriangleMesh& mesh : {in_memory, load_obj(mesh_path("tetrahedron.obj"))}) {
    const MassProperties p = mesh_mass_properties(mesh, rho);
    EXPECT_TRUE(relatively_near(p.volume, expected.volume, 1e-12));
    EXPECT_TRUE(relatively_near(p.mass, rho * expected.volume, 1e-12));
    EXPECT_TRUE(relatively_near(p.center_of_mass, expected.centroid, 1e-12));
    // The centroid of a tetrahedron is the mean of its vertices.
    EXPECT_TRUE(relatively_near(
        p.center_of_mass,
        (kTetrahedron[0] + kTetrahedron[1] + kTetrahedron[2] + kTetrahedron[3]) / 4, 1e-12));
    EXPECT_TRUE(relatively_near(p.second_moment, J, 1e-12));
    EXPECT_TRUE(relatively_near(p.inertia, I, 1e-12));
    expect_valid_principal_frame(p, 1e-12);
  }
}

TEST(MeshMassProperties, RotationTransformsInertia) {
  // An asymmetric solid: the hull of random points.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) {
    points.emplace_back(0.3 + uniform(rng), -0.1 + 0.5 * uniform(rng), 0.2 + 2.0 * uniform(rng));
  }
  const TriangleMesh mesh = convex_hull(points);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, -0.5).normalized()).toRotationMatrix();
  TriangleMesh rotated = mesh;
  for (auto& v : rotated.vertices) v = R * v;

  const MassProperties p = mesh_mass_properties(mesh, 2.0);
  const MassProperties q = mesh_mass_properties(rotated, 2.0);
  EXPECT_TRUE(relatively_near(q.mass, p.mass, 1e-12));
  EXPECT_TRUE(relatively_near(q.center_of_mass, R * p.center_of_mass, 1e-12));
  EXPECT_TRUE(relatively_near(q.inertia, R * p.inertia * R.transpose(), 1e-12));
  EXPECT_TRUE(relatively_near(q.second_moment, R * p.second_moment * R.transpose(), 1e-12));
  EXPECT_TRUE(relatively_near(q.principal_moments, p.principal_moments, 1e-12));
  expect_valid_principal_frame(p, 1e-12);
  expect_valid_principal_frame(q, 1e-12);
  // Distinct moments: the axes are determined up to sign, and rotate with the body.
  ASSERT_GT(p.principal_moments[1] - p.principal_moments[0], 1e-3 * p.principal_moments[2]);
  ASSERT_GT(p.principal_moments[2] - p.principal_moments[1], 1e-3 * p.principal_moments[2]);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(std::abs(q.principal_axes.col(k).dot(R * p.principal_axes.col(k))), 1.0, 1e-9);
  }
  // And the inertia is not diagonal in the shape frame (so the test means something).
  EXPECT_GT(std::abs(p.inertia(0, 2)), 1e-3 * p.inertia.norm());
}

TEST(MeshMassProperties, RejectsBadInMemoryMeshes) {
  const TriangleMesh box = translated_box_mesh(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero());
  ASSERT_NO_THROW(mesh_mass_properties(box, 1.0));
  EXPECT_THROW(mesh_mass_properties(box, 0.0), std::invalid_argument);

  TriangleMesh open = box;
  open.triangles.pop_back();
  expect_mesh_error([&] { mesh_mass_properties(open, 1.0); }, {"not closed", "hole"});

  TriangleMesh inside_out = box;
  for (auto& t : inside_out.triangles) std::swap(t[0], t[1]);
  expect_mesh_error([&] { mesh_mass_properties(inside_out, 1.0); }, {"inside-out"});

  TriangleMesh bad_index = box;
  bad_index.triangles[3][1] = 8;
  expect_mesh_error([&] { mesh_mass_properties(bad_index, 1.0); }, {"vertex index 8"});

  TriangleMesh repeated = box;
  repeated.triangles[0][1] = repeated.triangles[0][0];
  expect_mesh_error([&] { mesh_mass_properties(repeated, 1.0); }, {"repeats a vertex"});

  expect_mesh_error([&] { mesh_mass_properties(TriangleMesh{}, 1.0); }, {"no triangles"});
}

// ---- convex hull -----------------------------------------------------------------------------

TEST(ConvexHull, BoxCornersAndInteriorPoints) {
  const Eigen::Vector3d size(0.1, 0.2, 0.3);
  const Eigen::Vector3d centre(1, 2, 3);
  std::vector<Eigen::Vector3d> points;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> uniform(-0.45, 0.45);
  for (int i = 0; i < 100; ++i) {
    points.push_back(centre +
                     size.cwiseProduct(Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng))));
  }
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner((k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5);
    points.push_back(centre + size.cwiseProduct(corner));
  }
  // Points on the faces and edges (not vertices of the hull).
  points.push_back(centre + Eigen::Vector3d(0, 0, 0.15));
  points.push_back(centre + Eigen::Vector3d(-0.05, 0.03, -0.1));
  points.push_back(centre + Eigen::Vector3d(0.05, 0.1, 0.0));
  const TriangleMesh hull = convex_hull(points);
  EXPECT_GT(signed_volume(hull), 0.0);
  EXPECT_NO_THROW(check_closed(hull));
  expect_equals_box(mesh_mass_properties(hull, 2700), size, centre, 2700);
  // The hull's vertices are input points, bit for bit.
  for (const auto& v : hull.vertices) {
    EXPECT_NE(std::find(points.begin(), points.end(), v), points.end());
  }
}

// Points spread evenly over the unit sphere (Fibonacci lattice).
std::vector<Eigen::Vector3d> fibonacci_sphere(int n) {
  std::vector<Eigen::Vector3d> points;
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double rho = std::sqrt(1.0 - z * z);
    points.emplace_back(rho * std::cos(golden_angle * i), rho * std::sin(golden_angle * i), z);
  }
  return points;
}

TEST(ConvexHull, ManySpherePointsApproachSphere) {
  const double r = 0.5;
  const Eigen::Vector3d centre(0.1, -0.2, 0.3);
  std::vector<Eigen::Vector3d> points;
  for (const auto& u : fibonacci_sphere(2000)) points.push_back(centre + r * u);
  const MassProperties p = mesh_mass_properties(convex_hull(points), 1000.0);
  const MassProperties sphere = sphere_mass_properties(r, 1000.0);
  // An inscribed polyhedron: slightly smaller, within 1%.
  EXPECT_LT(p.volume, sphere.volume);
  EXPECT_TRUE(relatively_near(p.volume, sphere.volume, 1e-2));
  EXPECT_TRUE(relatively_near(p.inertia, sphere.inertia, 1e-2));
  EXPECT_NEAR((p.center_of_mass - centre).norm(), 0.0, 1e-3 * r);
}

TEST(ConvexHull, CapsulePointsApproachCapsule) {
  // A numerical check of the capsule formula: the hull of points on the two hemispherical caps
  // (the cylindrical side is spanned by the hull between the two equators).
  const double r = 0.2;
  const double L = 0.7;
  std::vector<Eigen::Vector3d> points;
  for (const auto& u : fibonacci_sphere(4000)) {
    points.push_back(r * u + Eigen::Vector3d(0, 0, u.z() >= 0 ? L / 2 : -L / 2));
  }
  for (int k = 0; k < 200; ++k) {
    const double phi = 2 * kPi * k / 200;
    for (const double z : {-L / 2, L / 2}) {
      points.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    }
  }
  const MassProperties p = mesh_mass_properties(convex_hull(points), 950.0);
  const MassProperties capsule = capsule_mass_properties(r, L, 950.0);
  EXPECT_TRUE(relatively_near(p.volume, capsule.volume, 1e-2));
  EXPECT_TRUE(relatively_near(p.inertia, capsule.inertia, 1e-2));
  EXPECT_TRUE(relatively_near(p.principal_moments, capsule.principal_moments, 1e-2));
}

TEST(ConvexHull, RejectsDegeneratePointSets) {
  using V = Eigen::Vector3d;
  expect_mesh_error([] { convex_hull({V(0, 0, 0), V(1, 0, 0), V(0, 1, 0)}); }, {"at least 4"});
  expect_mesh_error(
      [] {
        convex_hull({V(1, 1, 1), V(1, 1, 1), V(1, 1, 1), V(1, 1, 1)});
      },
      {"coincide"});
  expect_mesh_error(
      [] {
        convex_hull({V(0, 0, 0), V(1, 1, 1), V(2, 2, 2), V(-3, -3, -3)});
      },
      {"collinear"});
  std::vector<V> planar;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int i = 0; i < 50; ++i) planar.emplace_back(uniform(rng), uniform(rng), 0.25);
  expect_mesh_error([&] { convex_hull(planar); }, {"coplanar"});
  // Not exactly coplanar, but far too thin to be a solid.
  planar.emplace_back(0.0, 0.0, 0.25 + 1e-11);
  expect_mesh_error([&] { convex_hull(planar); }, {"no volume"});
  expect_mesh_error(
      [] {
        convex_hull({V(0, 0, 0), V(1, 0, 0), V(0, 1, 0), V(0, 0, std::nan(""))});
      },
      {"not finite"});
}

// ---- OBJ errors ------------------------------------------------------------------------------

TEST(LoadObj, RejectsBadFiles) {
  const auto expect_load_error = [](const std::string& file, const std::string& what) {
    SCOPED_TRACE(file);
    expect_mesh_error([&] { load_obj(mesh_path(file)); }, {file, what});
  };
  expect_load_error("does_not_exist.obj", "no such file");
  expect_load_error("malformed_vertex.obj", "'zero' is not a number");
  expect_load_error("malformed_vertex.obj", "line 3");
  expect_load_error("malformed_face.obj", "malformed OBJ");
  expect_load_error("open_box.obj", "hole");
  expect_load_error("inconsistent_box.obj", "inconsistent triangle orientation");
  expect_load_error("degenerate.obj", "no volume");
  expect_load_error("index_out_of_range.obj", "vertex 9");
  expect_load_error("index_out_of_range_quad.obj", "does not exist");
  expect_load_error("nonfinite.obj", "not finite");
  expect_load_error("no_faces.obj", "no faces");
  // A directory is not a mesh file.
  expect_mesh_error([] { load_obj(std::string(TUMBLE_TEST_DATA_DIR) + "/meshes"); },
                    {"meshes", "not a regular file"});
}

TEST(LoadObj, OpenMeshErrorNamesFileVertexNumbers) {
  // The top face (5 6 7 8) is missing; the first edge found on the rim joins file vertices 6, 5.
  expect_mesh_error([] { load_obj(mesh_path("open_box.obj")); }, {"vertices 6 and 5"});
}

}  // namespace
}  // namespace tumble
