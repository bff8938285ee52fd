// A rigid body: mass properties, the collision/visual shape it came from, and its state.
//
// The state follows the project's one idea: the orientation is a reference rotation R0 times a
// rotation vector w in the tangent space at R0, R = exp(w) R0 (Panetta, Sec. 1). Between steps
// w = 0; inside a Newton solve the solver moves w and re-centres (R0 <- exp(w) R0, w <- 0).
//
// Frames: `position` is the centre of mass in the world; `R0` maps the body's shape frame (the
// frame its shape, attachment points and mass properties are given in) to the world. Attachment
// points are stored relative to the centre of mass, in the shape frame.
#pragma once

#include <Eigen/Core>
#include <string>
#include <variant>
#include <vector>

#include "tumble/body/mass_properties.hpp"
#include "tumble/body/mesh.hpp"

namespace tumble {

// Defaults of a body that a scene does not give (docs/scenes.md reads them from here).
inline constexpr double kDefaultDensity = 1000.0;  // kg/m³ (water)
inline constexpr double kDefaultFriction = 0.5;    // Coulomb coefficient of a material
// Coefficient of restitution of a material: 0, fully inelastic impacts (Tumble's behaviour
// before restitution existed, and what the barrier under a dissipative integrator gives).
inline constexpr double kDefaultRestitution = 0.0;

struct SphereShape {
  double radius;
};
struct BoxShape {
  Eigen::Vector3d size;  // full edge lengths
};
struct CapsuleShape {
  double radius;
  double length;  // of the cylindrical part, along the shape z axis
};
struct CylinderShape {
  double radius;
  double height;  // along the shape z axis
};
struct ConvexHullShape {
  TriangleMesh hull;
};
// How a mesh body meets other bodies (scene key shape.collision; docs/contact.md, "Meshes").
enum class MeshCollision {
  mesh,        // its triangles, moving or fixed: nonconvex bodies (default)
  convex_hull  // its convex hull when it moves (fewer primitive pairs; a fixed mesh keeps its
               // triangles): what MuJoCo does with every mesh
};

struct MeshShape {
  std::string file;
  TriangleMesh mesh;
  MeshCollision collision = MeshCollision::mesh;
};
using Shape =
    std::variant<SphereShape, BoxShape, CapsuleShape, CylinderShape, ConvexHullShape, MeshShape>;

struct RigidBody {
  std::string name;
  Shape shape;
  bool fixed = false;
  double friction = kDefaultFriction;        // Coulomb coefficient of the body's material
  double restitution = kDefaultRestitution;  // of the body's material, in [0, 1]

  double mass = 0.0;
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  // in the shape frame
  Eigen::Matrix3d second_moment =
      Eigen::Matrix3d::Zero();                        // J = ∫ρ X Xᵀ dV, shape frame, about com
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // tr(J) I - J, shape frame, about com

  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // centre of mass, world
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();    // reference rotation, shape frame -> world
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();     // rotation vector at R0 (0 between steps)
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // of the centre of mass, world
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // world frame

  // World inertia tensor about the centre of mass at the current orientation R.
  Eigen::Matrix3d world_inertia(const Eigen::Matrix3d& R) const {
    return R * inertia * R.transpose();
  }
};

}  // namespace tumble
