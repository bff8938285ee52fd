#include "tumble/io/scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "collision/collision_shape.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/collision/collision_world.hpp"
#include "tumble/sim/world_builder.hpp"
#include "tumble/so3.hpp"

namespace tumble {

using nlohmann::json;

namespace {

// Shape lengths (radii, sizes, heights, hull coordinates) must lie within these. The collision
// geometry (hulls, feature distances, time of impact) works in double precision with tolerances
// scaled for contact at the millimetre activation distance: a size of 1e-320 m or 1e12 m next to
// 0.2 m made the convex hull degenerate ("all points are coplanar") instead of a clear error.
constexpr double kMinimumLength = 1e-6;  // m
constexpr double kMaximumLength = 1e4;   // m

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string describe(const json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

// A string in double quotes with JSON escapes, so that a message stays on one line.
std::string in_quotes(const std::string& text) {
  return json(text).dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string child_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}
std::string element_path(const std::string& parent, size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

// Reads and validates one scene JSON document, writing the defaults it applies back into the
// document so that the result records every setting in force.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw SceneError(file_ + ": " + (path.empty() ? std::string("(top level)") : path) + ": " +
                     what);
  }

  void expect_object(const json& node, const std::string& path) const {
    if (!node.is_object()) fail(path, "expected an object, got " + describe(node));
  }

  void check_keys(const json& node, const std::string& path,
                  const std::vector<std::string>& allowed) const {
    expect_object(node, path);
    for (const auto& [key, value] : node.items()) {
      if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
      std::string best;
      size_t best_distance = std::numeric_limits<size_t>::max();
      for (const std::string& candidate : allowed) {
        const size_t d = edit_distance(key, candidate);
        if (d < best_distance) best_distance = d, best = candidate;
      }
      std::string message = "unknown key " + in_quotes(key);
      if (!best.empty() && best_distance <= std::max<size_t>(2, key.size() / 3))
        message += " (did you mean \"" + best + "\"?)";
      else
        message += " (valid keys: " + join(allowed) + ")";
      const std::string shown = in_quotes(key);  // control characters escaped: one line
      fail(child_path(path, shown.substr(1, shown.size() - 2)), message);
    }
  }

  double number(const json& node, const std::string& path, const std::string& unit) const {
    if (!node.is_number())
      fail(path, "expected a number" + unit_text(unit) + ", got " + describe(node));
    const double value = node.get<double>();
    if (!std::isfinite(value)) fail(path, "expected a finite number" + unit_text(unit));
    return value;
  }
  double positive(const json& node, const std::string& path, const std::string& unit) const {
    const double value = number(node, path, unit);
    if (!(value > 0.0))
      fail(path, "expected a positive number" + unit_text(unit) + ", got " + describe(node));
    return value;
  }
  double non_negative(const json& node, const std::string& path, const std::string& unit) const {
    const double value = number(node, path, unit);
    if (value < 0.0)
      fail(path, "expected a non-negative number" + unit_text(unit) + ", got " + describe(node));
    return value;
  }
  long integer(const json& node, const std::string& path, long minimum,
               long maximum = std::numeric_limits<long>::max()) const {
    const bool integral =
        node.is_number_integer() || (node.is_number_float() && std::isfinite(node.get<double>()) &&
                                     std::floor(node.get<double>()) == node.get<double>() &&
                                     std::abs(node.get<double>()) < 1e15);
    if (!integral)
      fail(path, "expected an integer >= " + std::to_string(minimum) + ", got " + describe(node));
    const long value =
        node.is_number_integer() ? node.get<long>() : static_cast<long>(node.get<double>());
    if (value < minimum)
      fail(path, "expected an integer >= " + std::to_string(minimum) + ", got " + describe(node));
    if (value > maximum)
      fail(path, "expected an integer <= " + std::to_string(maximum) + ", got " + describe(node));
    return value;
  }
  Eigen::Vector3d vector3(const json& node, const std::string& path,
                          const std::string& unit) const {
    if (!node.is_array() || node.size() != 3)
      fail(path, "expected an array of 3 numbers" + unit_text(unit) + ", got " + describe(node));
    Eigen::Vector3d v;
    for (size_t i = 0; i < 3; ++i)
      v[static_cast<Eigen::Index>(i)] = number(node[i], element_path(path, i), unit);
    return v;
  }
  // A shape length: within [kMinimumLength, kMaximumLength] m.
  double length(const json& node, const std::string& path) const {
    const double value = positive(node, path, "m");
    if (value < kMinimumLength || value > kMaximumLength) fail(path, length_expectation(node));
    return value;
  }
  Eigen::Vector3d lengths(const json& node, const std::string& path) const {
    const Eigen::Vector3d v = positive_vector3(node, path, "m");
    if (v.minCoeff() < kMinimumLength || v.maxCoeff() > kMaximumLength)
      fail(path, length_expectation(node));
    return v;
  }
  std::string length_expectation(const json& node) const {
    char text[96];
    std::snprintf(text, sizeof text, "expected lengths from %g m to %g m, got ", kMinimumLength,
                  kMaximumLength);
    return text + describe(node);
  }
  Eigen::Vector3d positive_vector3(const json& node, const std::string& path,
                                   const std::string& unit) const {
    const Eigen::Vector3d v = vector3(node, path, unit);
    if (!(v.minCoeff() > 0.0))
      fail(path, "expected 3 positive numbers" + unit_text(unit) + ", got " + describe(node));
    return v;
  }
  std::string string(const json& node, const std::string& path) const {
    if (!node.is_string()) fail(path, "expected a string, got " + describe(node));
    return node.get<std::string>();
  }
  std::string choice(const json& node, const std::string& path,
                     const std::vector<std::string>& options) const {
    const std::string value = node.is_string() ? node.get<std::string>() : std::string();
    if (!node.is_string() || std::find(options.begin(), options.end(), value) == options.end())
      fail(path, "expected one of " + join(options) + ", got " + describe(node));
    return value;
  }
  bool boolean(const json& node, const std::string& path) const {
    if (!node.is_boolean()) fail(path, "expected true or false, got " + describe(node));
    return node.get<bool>();
  }
  const json& array(const json& node, const std::string& path) const {
    if (!node.is_array()) fail(path, "expected an array, got " + describe(node));
    return node;
  }

  const std::string& file() const { return file_; }

 private:
  static std::string unit_text(const std::string& unit) {
    return unit.empty() ? "" : " (" + unit + ")";
  }
  static std::string join(const std::vector<std::string>& words) {
    std::string text;
    for (const std::string& w : words) text += (text.empty() ? "\"" : ", \"") + w + "\"";
    return text;
  }
  std::string file_;
};

// Returns node[key], inserting `fallback` first when the key is absent (recording the default).
json& with_default(json& node, const std::string& key, const json& fallback) {
  if (!node.contains(key)) node[key] = fallback;
  return node[key];
}

json vector_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// The scene-file names of an enumeration's values, in the order error messages list them.
template <class Enum>
using Names = std::vector<std::pair<std::string, Enum>>;
const Names<Integrator> kIntegratorNames{{"implicit_euler", Integrator::implicit_euler},
                                         {"trapezoidal", Integrator::trapezoidal},
                                         {"bdf2", Integrator::bdf2}};
const Names<Parametrization> kParametrizationNames{
    {"recentered", Parametrization::recentered},
    {"fixed_reference", Parametrization::fixed_reference}};
const Names<MeshCollision> kMeshCollisionNames{{"mesh", MeshCollision::mesh},
                                               {"convex_hull", MeshCollision::convex_hull}};
const Names<FailurePolicy> kFailurePolicyNames{{"stop", FailurePolicy::stop},
                                               {"continue", FailurePolicy::continue_}};

// node[key] as one of `names`, `fallback` (the settings struct's default) when absent.
template <class Enum>
Enum read_named(const Reader& reader, json& node, const std::string& key, const std::string& path,
                const Names<Enum>& names, Enum fallback) {
  std::vector<std::string> options;
  std::string fallback_name;
  for (const auto& [name, value] : names) {
    options.push_back(name);
    if (value == fallback) fallback_name = name;
  }
  const std::string chosen = reader.choice(with_default(node, key, fallback_name), path, options);
  for (const auto& [name, value] : names)
    if (name == chosen) return value;
  return fallback;  // not reached: choice() accepts only the names
}

Eigen::Matrix3d read_orientation(const Reader& reader, const json& node, const std::string& path) {
  reader.check_keys(node, path, {"quaternion", "axis", "angle", "rotation_vector"});
  const bool quaternion = node.contains("quaternion");
  const bool axis_angle = node.contains("axis") || node.contains("angle");
  const bool rotation_vector = node.contains("rotation_vector");
  if (int(quaternion) + int(axis_angle) + int(rotation_vector) != 1)
    reader.fail(path,
                "expected exactly one of \"quaternion\", \"axis\"+\"angle\", \"rotation_vector\"");
  if (quaternion) {
    const json& q = node["quaternion"];
    const std::string qpath = child_path(path, "quaternion");
    if (!q.is_array() || q.size() != 4)
      reader.fail(qpath, "expected an array of 4 numbers [w, x, y, z], got " + describe(q));
    Eigen::Vector4d wxyz;
    for (size_t i = 0; i < 4; ++i)
      wxyz[static_cast<Eigen::Index>(i)] = reader.number(q[i], element_path(qpath, i), "");
    if (!(wxyz.stableNorm() > 1e-12)) reader.fail(qpath, "expected a non-zero quaternion");
    wxyz.stableNormalize();
    return Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).toRotationMatrix();
  }
  if (axis_angle) {
    if (!node.contains("axis") || !node.contains("angle"))
      reader.fail(path, "expected both \"axis\" and \"angle\" (rad)");
    const Eigen::Vector3d axis = reader.vector3(node["axis"], child_path(path, "axis"), "");
    if (!(axis.stableNorm() > 1e-12))
      reader.fail(child_path(path, "axis"), "expected a non-zero axis");
    const double angle = reader.number(node["angle"], child_path(path, "angle"), "rad");
    return so3::exp(angle * axis.stableNormalized());
  }
  return so3::exp(
      reader.vector3(node["rotation_vector"], child_path(path, "rotation_vector"), "rad"));
}

Shape read_shape(const Reader& reader, json& node, const std::string& path,
                 const std::filesystem::path& scene_directory) {
  reader.expect_object(node, path);
  if (!node.contains("type"))
    reader.fail(child_path(path, "type"), "missing (expected the shape type)");
  const std::string type =
      reader.choice(node["type"], child_path(path, "type"),
                    {"sphere", "box", "capsule", "cylinder", "convex_hull", "mesh"});
  auto required = [&](const std::string& key) -> const json& {
    if (!node.contains(key))
      reader.fail(child_path(path, key), "missing (required for a " + type + ")");
    return node[key];
  };
  // Lengths each within range can still be too unequal for a solid polytope core (a box of
  // 10 x 1e-6 x 1e-6 m: its hull's volume is below kDegenerateVolumeRatio L³), which the collision
  // geometry would refuse with its own message; found by tools/fuzz.
  auto solid = [&](Shape shape, const std::string& lengths_path) {
    try {
      (void)make_convex_collision_shape(shape);
    } catch (const std::exception& e) {
      reader.fail(lengths_path, std::string("expected lengths that span a solid: ") + e.what());
    }
    return shape;
  };
  if (type == "sphere") {
    reader.check_keys(node, path, {"type", "radius"});
    const double r = reader.length(required("radius"), child_path(path, "radius"));
    return SphereShape{r};
  }
  if (type == "box") {
    reader.check_keys(node, path, {"type", "size"});
    const Eigen::Vector3d size = reader.lengths(required("size"), child_path(path, "size"));
    return solid(BoxShape{size}, child_path(path, "size"));
  }
  if (type == "capsule") {
    reader.check_keys(node, path, {"type", "radius", "length"});
    const double r = reader.length(required("radius"), child_path(path, "radius"));
    const double l = reader.length(required("length"), child_path(path, "length"));
    return CapsuleShape{r, l};
  }
  if (type == "cylinder") {
    reader.check_keys(node, path, {"type", "radius", "height"});
    const double r = reader.length(required("radius"), child_path(path, "radius"));
    const double h = reader.length(required("height"), child_path(path, "height"));
    return solid(CylinderShape{r, h}, path);
  }
  if (type == "convex_hull") {
    reader.check_keys(node, path, {"type", "points"});
    const std::string ppath = child_path(path, "points");
    const json& points_node = reader.array(required("points"), ppath);
    std::vector<Eigen::Vector3d> points;
    for (size_t i = 0; i < points_node.size(); ++i) {
      points.push_back(reader.vector3(points_node[i], element_path(ppath, i), "m"));
      if (points.back().cwiseAbs().maxCoeff() > kMaximumLength)
        reader.fail(element_path(ppath, i), "expected coordinates within ±" +
                                                std::to_string(static_cast<int>(kMaximumLength)) +
                                                " m, got " + describe(points_node[i]));
    }
    try {
      return ConvexHullShape{convex_hull(points)};
    } catch (const MeshError& e) {
      reader.fail(ppath, std::string("expected at least 4 points spanning a volume: ") + e.what());
    }
  }
  reader.check_keys(node, path, {"type", "file", "collision"});
  const MeshCollision collision =
      read_named(reader, node, "collision", child_path(path, "collision"), kMeshCollisionNames,
                 MeshShape{}.collision);
  const std::string fpath = child_path(path, "file");
  const std::string file = reader.string(required("file"), fpath);
  const std::filesystem::path resolved = std::filesystem::path(file).is_absolute()
                                             ? std::filesystem::path(file)
                                             : scene_directory / file;
  try {
    return MeshShape{file, load_obj(resolved.string()), collision};
  } catch (const MeshError& e) {
    reader.fail(fpath, std::string("expected a closed triangle mesh (OBJ): ") + e.what());
  }
}

// A material as the contacts see it (energy/contact.hpp, sim/restitution.hpp).
struct Material {
  double friction = kDefaultFriction;
  double restitution = kDefaultRestitution;
};
using Materials = std::map<std::string, Material>;

const Material& read_material(const Reader& reader, json& node, const std::string& key,
                              const std::string& path, const Materials& materials) {
  const std::string name = reader.string(with_default(node, key, "default"), child_path(path, key));
  const auto found = materials.find(name);
  if (found == materials.end()) {
    std::string known;
    for (const auto& [material, properties] : materials)
      known += (known.empty() ? "" : ", ") + material;
    reader.fail(child_path(path, key),
                "expected the name of a material (" + known + "), got " + in_quotes(name));
  }
  return found->second;
}

Materials read_materials(const Reader& reader, json& root) {
  Materials materials{{"default", Material{}}};
  json& node = with_default(root, "materials", json::object());
  reader.expect_object(node, "materials");
  for (auto& [name, material] : node.items()) {
    const std::string path = child_path("materials", name);
    reader.check_keys(material, path, {"friction", "restitution"});
    Material& read = materials[name];
    read.friction = reader.non_negative(with_default(material, "friction", kDefaultFriction),
                                        child_path(path, "friction"), "");
    const std::string restitution_path = child_path(path, "restitution");
    read.restitution = reader.non_negative(
        with_default(material, "restitution", kDefaultRestitution), restitution_path, "");
    if (read.restitution > 1.0)
      reader.fail(restitution_path,
                  "expected a number from 0 to 1, got " + describe(material["restitution"]));
  }
  return materials;
}

// The body's keys as BodySettings (the JSON checks: types, units, defaults recorded); the
// invariants are the builder's (sim/world_builder.hpp), its errors reported at the key's path.
int read_body(const Reader& reader, json& node, const std::string& path,
              const std::filesystem::path& scene_directory, const Materials& materials,
              WorldBuilder& builder) {
  reader.check_keys(node, path,
                    {"name", "shape", "density", "mass", "position", "orientation", "velocity",
                     "angular_velocity", "fixed", "material", "inertia"});
  BodySettings body;
  if (!node.contains("name"))
    reader.fail(child_path(path, "name"), "missing (every body needs a unique name)");
  body.name = reader.string(node["name"], child_path(path, "name"));
  try {
    check_body_name(body.name);
  } catch (const BuildError& e) {
    reader.fail(child_path(path, "name"),
                e.what() + std::string(body.name.empty() || body.name == "world"
                                           ? ""
                                           : ", got " + in_quotes(body.name)));
  }
  if (!node.contains("shape"))
    reader.fail(child_path(path, "shape"), "missing (expected a shape object)");
  body.shape = read_shape(reader, node["shape"], child_path(path, "shape"), scene_directory);
  if (node.contains("density") && node.contains("mass"))
    reader.fail(path, "expected either \"density\" or \"mass\", not both");
  if (node.contains("mass"))
    body.mass = reader.positive(node["mass"], child_path(path, "mass"), "kg");
  else
    body.density = reader.positive(with_default(node, "density", kDefaultDensity),
                                   child_path(path, "density"), "kg/m^3");
  body.fixed = reader.boolean(with_default(node, "fixed", false), child_path(path, "fixed"));
  const Material& material = read_material(reader, node, "material", path, materials);
  body.friction = material.friction;
  body.restitution = material.restitution;
  if (node.contains("inertia"))
    body.inertia = reader.positive_vector3(node["inertia"], child_path(path, "inertia"), "kg m^2");
  body.position = reader.vector3(with_default(node, "position", json::array({0, 0, 0})),
                                 child_path(path, "position"), "m");
  body.orientation =
      read_orientation(reader, with_default(node, "orientation", {{"rotation_vector", {0, 0, 0}}}),
                       child_path(path, "orientation"));
  body.velocity = reader.vector3(with_default(node, "velocity", json::array({0, 0, 0})),
                                 child_path(path, "velocity"), "m/s");
  body.angular_velocity =
      reader.vector3(with_default(node, "angular_velocity", json::array({0, 0, 0})),
                     child_path(path, "angular_velocity"), "rad/s");
  try {
    return builder.add_body(body);
  } catch (const BuildError& e) {
    reader.fail(e.field().empty() ? path : child_path(path, e.field()), e.what());
  }
}

// A body named at `key` ("world", the default, is kWorld).
int read_body_reference(const Reader& reader, json& node, const std::string& key,
                        const std::string& path, const World& world, bool required) {
  if (required && !node.contains(key))
    reader.fail(child_path(path, key), "missing (expected a body name)");
  const std::string name = reader.string(with_default(node, key, "world"), child_path(path, key));
  const int body = name == "world" ? kWorld : world.body_index(name);
  if (name != "world" && body == kWorld)
    reader.fail(child_path(path, key),
                "expected the name of a body or \"world\", got " + in_quotes(name));
  return body;
}

void read_spring(const Reader& reader, json& node, const std::string& path, WorldBuilder& builder) {
  reader.check_keys(
      node, path,
      {"body_a", "point_a", "body_b", "point_b", "stiffness", "rest_length", "damping"});
  SpringSettings spring;
  spring.body_a = read_body_reference(reader, node, "body_a", path, builder.world(), true);
  spring.point_a = reader.vector3(with_default(node, "point_a", json::array({0, 0, 0})),
                                  child_path(path, "point_a"), "m");
  spring.body_b = read_body_reference(reader, node, "body_b", path, builder.world(), false);
  spring.point_b = reader.vector3(with_default(node, "point_b", json::array({0, 0, 0})),
                                  child_path(path, "point_b"), "m");
  if (spring.body_a == spring.body_b)  // before the rest length, which needs two ends
    reader.fail(path, "expected a spring between two different bodies (or a body and \"world\")");
  if (!node.contains("stiffness"))
    reader.fail(child_path(path, "stiffness"), "missing (expected N/m)");
  spring.stiffness = reader.positive(node["stiffness"], child_path(path, "stiffness"), "N/m");
  spring.rest_length =
      reader.non_negative(with_default(node, "rest_length", builder.initial_length(spring)),
                          child_path(path, "rest_length"), "m");
  spring.damping =
      reader.non_negative(with_default(node, "damping", 0.0), child_path(path, "damping"), "N s/m");
  try {
    builder.add_spring(spring);
  } catch (const BuildError& e) {
    reader.fail(e.field().empty() ? path : child_path(path, e.field()), e.what());
  }
}

void read_force(const Reader& reader, json& node, const std::string& path, WorldBuilder& builder) {
  const World& world = builder.world();
  reader.check_keys(node, path, {"body", "force", "point", "torque"});
  if (!node.contains("body"))
    reader.fail(child_path(path, "body"), "missing (expected a body name)");
  const std::string name = reader.string(node["body"], child_path(path, "body"));
  ForceSettings force;
  force.body = world.body_index(name);
  if (force.body == kWorld)
    reader.fail(child_path(path, "body"), "expected the name of a body, got " + in_quotes(name));
  const RigidBody& body = world.bodies[static_cast<size_t>(force.body)];
  force.force = reader.vector3(with_default(node, "force", json::array({0, 0, 0})),
                               child_path(path, "force"), "N");
  force.torque = reader.vector3(with_default(node, "torque", json::array({0, 0, 0})),
                                child_path(path, "torque"), "N m");
  force.point = reader.vector3(with_default(node, "point", vector_json(body.center_of_mass)),
                               child_path(path, "point"), "m");
  try {
    builder.add_force(force);
  } catch (const BuildError& e) {
    reader.fail(e.field().empty() ? path : child_path(path, e.field()), e.what());
  }
}

json quaternion_json(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return {{"quaternion", json::array({q.w(), q.x(), q.y(), q.z()})}};
}

// The joint's keys as JointSettings (JSON checks, defaults recorded: side b's anchor as side a's
// at the initial configuration); the builder appends its terms and places `initial`.
void read_joint(const Reader& reader, json& node, const std::string& path, WorldBuilder& builder) {
  const World& world = builder.world();
  reader.check_keys(node, path,
                    {"type", "body_a", "point_a", "frame_a", "axis", "body_b", "point_b", "frame_b",
                     "initial", "limit", "motor", "drive", "damping"});
  if (!node.contains("type"))
    reader.fail(child_path(path, "type"), "missing (expected the joint type)");
  const std::string type_name =
      reader.choice(node["type"], child_path(path, "type"), {"ball", "hinge", "slider", "fixed"});
  JointSettings joint;
  joint.type = type_name == "ball"     ? JointType::ball
               : type_name == "hinge"  ? JointType::hinge
               : type_name == "slider" ? JointType::slider
                                       : JointType::fixed;
  const JointType type = joint.type;
  joint.body_a = read_body_reference(reader, node, "body_a", path, world, true);
  joint.body_b = read_body_reference(reader, node, "body_b", path, world, false);
  if (joint.body_a == joint.body_b)  // before side b's default, which needs two sides
    reader.fail(path, "expected a joint between two different bodies (or a body and \"world\")");
  joint.point_a = reader.vector3(with_default(node, "point_a", json::array({0, 0, 0})),
                                 child_path(path, "point_a"), "m");
  // With `axis`, no frame_a default is filled in, so that run.json's settings load again.
  const bool has_frame_a = node.contains("frame_a");
  if (!node.contains("axis"))
    joint.frame_a = read_orientation(
        reader, with_default(node, "frame_a", json{{"rotation_vector", json::array({0, 0, 0})}}),
        child_path(path, "frame_a"));
  // `axis`: the joint axis A_z in side a's frame, shorthand for the frame_a of the smallest
  // rotation taking z to it.
  if (node.contains("axis")) {
    const std::string axis_path = child_path(path, "axis");
    if (type != JointType::hinge && type != JointType::slider)
      reader.fail(axis_path, "only a hinge or a slider has an axis");
    if (has_frame_a) reader.fail(axis_path, "expected either axis or frame_a, not both");
    const Eigen::Vector3d axis = reader.vector3(node["axis"], axis_path, "");
    if (!(axis.norm() > 0.0)) reader.fail(axis_path, "expected a non-zero direction");
    joint.frame_a =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  }
  const auto [default_b, default_frame_b] = builder.default_side_b(joint);
  joint.point_b = reader.vector3(with_default(node, "point_b", vector_json(default_b)),
                                 child_path(path, "point_b"), "m");
  joint.frame_b =
      read_orientation(reader, with_default(node, "frame_b", quaternion_json(default_frame_b)),
                       child_path(path, "frame_b"));

  const bool has_coordinate = type == JointType::hinge || type == JointType::slider;
  for (const char* key : {"initial", "limit", "motor", "drive", "damping"})
    if (!has_coordinate && node.contains(key))
      reader.fail(child_path(path, key), std::string("only a hinge or a slider has ") +
                                             (key[0] == 'i' ? "an " : "a ") + key);
  const bool hinge = type == JointType::hinge;
  const std::string unit = hinge ? "rad" : "m";
  if (has_coordinate && node.contains("initial"))
    joint.initial = reader.number(node["initial"], child_path(path, "initial"), unit);
  if (has_coordinate && node.contains("limit")) {
    json& limit_node = node["limit"];
    const std::string lpath = child_path(path, "limit");
    reader.check_keys(limit_node, lpath, {"lower", "upper"});
    for (const char* key : {"lower", "upper"})
      if (!limit_node.contains(key))
        reader.fail(child_path(lpath, key), "missing (expected " + unit + ")");
    joint.limit =
        JointSettings::Limit{reader.number(limit_node["lower"], child_path(lpath, "lower"), unit),
                             reader.number(limit_node["upper"], child_path(lpath, "upper"), unit)};
  }
  if (has_coordinate && node.contains("motor")) {
    json& motor_node = node["motor"];
    const std::string mpath = child_path(path, "motor");
    const std::string effort_key = hinge ? "max_torque" : "max_force";
    reader.check_keys(motor_node, mpath, {"speed", effort_key});
    if (!motor_node.contains(effort_key))
      reader.fail(child_path(mpath, effort_key),
                  std::string("missing (expected ") + (hinge ? "N m" : "N") + ")");
    joint.motor =
        JointSettings::Motor{reader.number(with_default(motor_node, "speed", 0.0),
                                           child_path(mpath, "speed"), hinge ? "rad/s" : "m/s"),
                             reader.positive(motor_node[effort_key], child_path(mpath, effort_key),
                                             hinge ? "N m" : "N")};
  }
  if (has_coordinate && node.contains("drive")) {
    json& drive_node = node["drive"];
    const std::string dpath = child_path(path, "drive");
    reader.check_keys(drive_node, dpath, {"target", "stiffness"});
    if (!drive_node.contains("stiffness"))
      reader.fail(child_path(dpath, "stiffness"),
                  std::string("missing (expected ") + (hinge ? "N m/rad" : "N/m") + ")");
    joint.drive = JointSettings::Drive{
        reader.number(with_default(drive_node, "target", 0.0), child_path(dpath, "target"), unit),
        reader.positive(drive_node["stiffness"], child_path(dpath, "stiffness"),
                        hinge ? "N m/rad" : "N/m")};
  }
  if (has_coordinate)
    joint.damping = reader.non_negative(with_default(node, "damping", 0.0),
                                        child_path(path, "damping"), hinge ? "N m s/rad" : "N s/m");
  try {
    builder.add_joint(joint);
  } catch (const BuildError& e) {
    reader.fail(e.field().empty() ? path : child_path(path, e.field()), e.what());
  }
}

Scene build_scene(const Reader& reader, json& root, const std::filesystem::path& scene_directory) {
  reader.check_keys(
      root, "",
      {"description", "time_step", "duration", "steps", "gravity", "integrator", "solver", "output",
       "materials", "ground", "contact", "bodies", "springs", "forces", "joints"});
  Scene scene;
  scene.description = reader.string(with_default(root, "description", ""), "description");
  WorldBuilder builder;
  World& world = builder.world();
  IntegrationSettings& settings = world.settings;
  settings.time_step = reader.positive(
      with_default(root, "time_step", IntegrationSettings{}.time_step), "time_step", "s");
  if (root.contains("duration") && root.contains("steps"))
    reader.fail("", "expected either \"duration\" or \"steps\", not both");
  if (root.contains("steps")) {
    scene.steps = reader.integer(root["steps"], "steps", 0);
  } else {
    const double duration =
        reader.non_negative(with_default(root, "duration", kDefaultDuration), "duration", "s");
    // A duration that is a whole number of steps up to rounding gives exactly that many.
    const double ratio = duration / settings.time_step;
    if (!(ratio < 1e15))
      reader.fail("duration", "expected at most 1e15 time steps (duration / time_step), got " +
                                  describe(root["duration"]) + " s / " +
                                  describe(root["time_step"]) + " s");
    scene.steps = steps_for_duration(duration, settings.time_step);
  }
  world.gravity = reader.vector3(with_default(root, "gravity", vector_json(kDefaultGravity)),
                                 "gravity", "m/s^2");
  settings.integrator = read_named(reader, root, "integrator", "integrator", kIntegratorNames,
                                   IntegrationSettings{}.integrator);

  json& solver = with_default(root, "solver", json::object());
  reader.check_keys(solver, "solver",
                    {"parametrization", "tolerance", "max_iterations", "length_scale",
                     "rotation_bound", "on_failure", "max_step_splits"});
  NewtonSettings& newton = settings.newton;
  const NewtonSettings newton_defaults;
  newton.parametrization = read_named(reader, solver, "parametrization", "solver.parametrization",
                                      kParametrizationNames, newton_defaults.parametrization);
  newton.tolerance = reader.positive(with_default(solver, "tolerance", newton_defaults.tolerance),
                                     "solver.tolerance", "");
  newton.max_iterations = static_cast<int>(
      reader.integer(with_default(solver, "max_iterations", newton_defaults.max_iterations),
                     "solver.max_iterations", 1, 100000));
  newton.rotation_bound =
      reader.positive(with_default(solver, "rotation_bound", newton_defaults.rotation_bound),
                      "solver.rotation_bound", "rad");
  if (newton.rotation_bound >= std::numbers::pi)
    reader.fail("solver.rotation_bound", "expected an angle below pi (rad)");
  settings.max_step_splits = static_cast<int>(
      reader.integer(with_default(solver, "max_step_splits", IntegrationSettings{}.max_step_splits),
                     "solver.max_step_splits", 0, kMaxStepSplits));
  settings.on_failure = read_named(reader, solver, "on_failure", "solver.on_failure",
                                   kFailurePolicyNames, IntegrationSettings{}.on_failure);

  json& output = with_default(root, "output", json::object());
  reader.check_keys(output, "output", {"every", "forces", "checkpoint_every"});
  const Scene scene_defaults;
  scene.output_every =
      reader.integer(with_default(output, "every", scene_defaults.output_every), "output.every", 1);
  scene.checkpoint_every =
      reader.integer(with_default(output, "checkpoint_every", scene_defaults.checkpoint_every),
                     "output.checkpoint_every", 0);
  scene.output_forces =
      reader.boolean(with_default(output, "forces", scene_defaults.output_forces), "output.forces");

  const Materials materials = read_materials(reader, root);
  if (root.contains("ground")) {
    json& ground = root["ground"];
    reader.check_keys(ground, "ground", {"height", "normal", "material"});
    GroundPlane plane;
    plane.height =
        reader.number(with_default(ground, "height", plane.height), "ground.height", "m");
    plane.normal = reader.vector3(with_default(ground, "normal", vector_json(plane.normal)),
                                  "ground.normal", "");
    // Scaled by its largest component first: (0, 0, -1e308) has an infinite norm but a direction.
    const double largest = plane.normal.cwiseAbs().maxCoeff();
    if (!(largest > 0.0)) reader.fail("ground.normal", "expected a non-zero vector");
    plane.normal = (plane.normal / largest).normalized();
    world.ground = plane;
    const Material& material = read_material(reader, ground, "material", "ground", materials);
    world.ground_friction = material.friction;
    world.ground_restitution = material.restitution;
  }
  json& contact = with_default(root, "contact", json::object());
  reader.check_keys(contact, "contact",
                    {"activation_distance", "barrier_stiffness", "slip_speed", "max_solves",
                     "restitution_threshold"});
  const ContactSettings contact_defaults;
  world.contact.activation_distance = reader.positive(
      with_default(contact, "activation_distance", contact_defaults.activation_distance),
      "contact.activation_distance", "m");
  const json& stiffness = with_default(contact, "barrier_stiffness", "auto");
  if (!(stiffness.is_string() && stiffness.get<std::string>() == "auto"))
    world.contact.barrier_stiffness =
        reader.positive(stiffness, "contact.barrier_stiffness", "N/m, or \"auto\"");
  world.contact.slip_speed =
      reader.positive(with_default(contact, "slip_speed", contact_defaults.slip_speed),
                      "contact.slip_speed", "m/s");
  world.contact.max_solves = static_cast<int>(
      reader.integer(with_default(contact, "max_solves", contact_defaults.max_solves),
                     "contact.max_solves", 1, 10000));
  world.contact.restitution_threshold = reader.non_negative(
      with_default(contact, "restitution_threshold", contact_defaults.restitution_threshold),
      "contact.restitution_threshold", "m/s");

  json& bodies = with_default(root, "bodies", json::array());
  reader.array(bodies, "bodies");
  for (size_t i = 0; i < bodies.size(); ++i)
    read_body(reader, bodies[i], element_path("bodies", i), scene_directory, materials, builder);

  json& springs = with_default(root, "springs", json::array());
  reader.array(springs, "springs");
  for (size_t i = 0; i < springs.size(); ++i)
    read_spring(reader, springs[i], element_path("springs", i), builder);
  json& forces = with_default(root, "forces", json::array());
  reader.array(forces, "forces");
  for (size_t i = 0; i < forces.size(); ++i)
    read_force(reader, forces[i], element_path("forces", i), builder);
  json& joints = with_default(root, "joints", json::array());
  reader.array(joints, "joints");
  for (size_t i = 0; i < joints.size(); ++i)
    read_joint(reader, joints[i], element_path("joints", i), builder);

  const double length_scale =
      reader.positive(with_default(solver, "length_scale", builder.default_length_scale()),
                      "solver.length_scale", "m");
  try {
    scene.world = builder.build(length_scale);
  } catch (const BuildError& e) {
    reader.fail(e.field(), e.what());
  }
  return scene;
}

// Splits "a.b[0].c" / "a.b.0.c" into keys.
std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> keys;
  std::string current;
  for (char ch : path) {
    if (ch == '.' || ch == '[' || ch == ']') {
      if (!current.empty()) keys.push_back(current);
      current.clear();
    } else {
      current += ch;
    }
  }
  if (!current.empty()) keys.push_back(current);
  return keys;
}

// Where the parser gave up, as "line L, column C" (nlohmann reports a number that overflows a
// double, such as 1e999, as out_of_range.406 without a position; a SAX pass finds it).
std::string error_position(const std::string& text) {
  struct Locator : json::json_sax_t {
    std::size_t position = 0;
    bool null() override { return true; }
    bool boolean(bool) override { return true; }
    bool number_integer(json::number_integer_t) override { return true; }
    bool number_unsigned(json::number_unsigned_t) override { return true; }
    bool number_float(json::number_float_t, const json::string_t&) override { return true; }
    bool string(json::string_t&) override { return true; }
    bool binary(json::binary_t&) override { return true; }
    bool start_object(std::size_t) override { return true; }
    bool key(json::string_t&) override { return true; }
    bool end_object() override { return true; }
    bool start_array(std::size_t) override { return true; }
    bool end_array() override { return true; }
    bool parse_error(std::size_t at, const std::string&, const json::exception&) override {
      position = at;
      return false;
    }
  } locator;
  json::sax_parse(text, &locator, json::input_format_t::json, /*strict=*/true,
                  /*ignore_comments=*/true);
  const std::size_t end = std::min(locator.position, text.size());
  const auto before = text.begin() + static_cast<std::ptrdiff_t>(end);
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), before, '\n'));
  const auto line_start = std::find(std::make_reverse_iterator(before), text.rend(), '\n');
  const std::size_t column = static_cast<std::size_t>(std::distance(line_start.base(), before));
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

bool is_index(const std::string& key) {
  return !key.empty() &&
         std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

void apply_assignment(json& scene, const std::string& assignment) {
  const size_t equals = assignment.find('=');
  if (equals == std::string::npos || equals == 0)
    throw SceneError("--set " + assignment + ": expected path=value (e.g. solver.tolerance=1e-8)");
  const std::string path = assignment.substr(0, equals);
  const std::string text = assignment.substr(equals + 1);
  json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = text;  // a bare word is a string: integrator=implicit_euler
  const std::vector<std::string> keys = split_path(path);
  if (keys.empty()) throw SceneError("--set " + assignment + ": empty path");
  json* node = &scene;
  for (size_t k = 0; k < keys.size(); ++k) {
    const std::string& key = keys[k];
    const bool last = k + 1 == keys.size();
    if (node->is_array()) {
      if (!is_index(key) || key.size() > 9 || std::stoul(key) >= node->size())
        throw SceneError("--set " + assignment + ": \"" + key +
                         "\" is not an index of an array of " + std::to_string(node->size()));
      node = &(*node)[std::stoul(key)];
    } else {
      if (node->is_null()) *node = json::object();
      if (!node->is_object())
        throw SceneError("--set " + assignment + ": \"" + key +
                         "\" is inside a value that is not an object");
      node = &(*node)[key];
    }
    if (last) *node = value;
  }
}

long steps_for_duration(double duration, double time_step) {
  const double ratio = duration / time_step;
  if (!(ratio >= 0.0 && ratio < 1e15))
    throw std::invalid_argument("a duration of " + std::to_string(duration) + " s at " +
                                std::to_string(time_step) + " s per step is not 0 to 1e15 steps");
  // A duration that is a whole number of steps up to rounding gives exactly that many.
  return std::abs(ratio - std::round(ratio)) < 1e-9 * std::max(1.0, ratio)
             ? static_cast<long>(std::llround(ratio))
             : static_cast<long>(std::ceil(ratio));
}

Scene load_scene(const std::string& path, const SceneOverrides& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw SceneError(path + ": cannot read the file (" + std::string(std::strerror(errno)) + ")");
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw SceneError(path + ": cannot read the file (it is a directory)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_scene(buffer.str(), path, std::filesystem::path(path).parent_path(), overrides);
}

Scene parse_scene(const std::string& text, const std::string& path,
                  const std::filesystem::path& directory, const SceneOverrides& overrides) {
  json root;
  try {
    root = json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    throw SceneError(path + ": invalid JSON: " + e.what());
  } catch (const json::out_of_range& e) {  // 406: a number beyond the range of a double
    throw SceneError(path + ": invalid JSON at " + error_position(text) + ": " + e.what() +
                     " (expected a finite number)");
  }
  if (!root.is_object())
    throw SceneError(path + ": (top level): expected an object, got " + describe(root));
  const json file_root = root;
  const bool overridden = !overrides.assignments.empty() || overrides.time_step ||
                          overrides.steps || overrides.duration;
  for (const std::string& assignment : overrides.assignments) apply_assignment(root, assignment);
  if (overrides.time_step) root["time_step"] = *overrides.time_step;
  if (overrides.steps) {
    root.erase("duration");
    root["steps"] = *overrides.steps;
  }
  if (overrides.duration) {
    root.erase("steps");
    root["duration"] = *overrides.duration;
  }

  const Reader reader(path);
  Scene scene;
  try {
    scene = build_scene(reader, root, directory);
  } catch (const SceneError& e) {
    // A scene that is valid as the file stands was made invalid by the command line: say so, so
    // that the user does not look for the problem in the file (its message keeps the JSON path).
    if (!overridden) throw;
    bool file_valid = true;
    try {
      json file_copy = file_root;
      build_scene(reader, file_copy, directory);
    } catch (...) {
      file_valid = false;
    }
    if (!file_valid) throw;
    std::string changes;
    for (const std::string& assignment : overrides.assignments)
      changes += (changes.empty() ? "--set " : ", --set ") + assignment;
    if (overrides.time_step || overrides.steps || overrides.duration)
      changes += std::string(changes.empty() ? "" : ", ") + "--dt/--steps/--duration";
    throw SceneError(std::string(e.what()) + " (the file alone is valid: caused by " + changes +
                     ")");
  }
  scene.path = path;
  scene.settings = root;
  return scene;
}

Scene load_run_scene(const std::filesystem::path& directory) {
  const std::filesystem::path run_json = directory / "run.json";
  nlohmann::json run;
  {
    std::ifstream in(run_json);
    if (!in)
      throw SceneError(run_json.string() +
                       ": cannot read (expected the output directory of "
                       "tumble run)");
    run = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  }
  if (!run.is_object() || !run.contains("settings") || !run["scene"].is_string())
    throw SceneError(run_json.string() + ": not a run.json written by tumble run");
  const std::string scene_path = run["scene"].get<std::string>();
  return parse_scene(run["settings"].dump(), scene_path,
                     std::filesystem::path(scene_path).parent_path());
}

}  // namespace tumble
