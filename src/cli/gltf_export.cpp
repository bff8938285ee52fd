// `tumble export DIR --gltf`: the run as binary glTF 2.0 (Khronos, glTF 2.0 specification,
// sections 3.7 "Buffers", 3.8 "Meshes" and 3.11 "Animations"), written with Debian's tinygltf.
//
// One buffer holds, in order: each surface's positions, normals (float32 VEC3) and triangle
// indices (uint32), the sample times (float32 SCALAR: trajectory.csv's output times) and per body
// its translations (VEC3) and rotations (VEC4, x y z w, glTF's order). Each body is a node named
// as in trajectory.csv with a mesh of its own (its colour), sharing its surface's accessors with
// equal shapes; the ground, when the run has one, is a node named "world". The one animation
// has a translation and a rotation channel per body with LINEAR interpolation, which glTF
// defines as slerp for rotations: at every sample time a node's transform is trajectory.csv's
// row to float32 rounding. trajectory.csv writes qw >= 0; here consecutive rotations are given
// the sign nearest the previous one, so that interpolation takes the short way round.
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <limits>
#include <sstream>

#include "report.hpp"
#include "view.hpp"

namespace tumble::cli {

namespace {

namespace fs = std::filesystem;

// The side of the square drawn for the ground: this many times the extent of the motion.
constexpr double kGroundExtent = 4.0;

class BufferBuilder {
 public:
  explicit BufferBuilder(tinygltf::Model& model) : model_(model) { model_.buffers.emplace_back(); }

  // Appends `values` (count elements of `components` floats or uint32s) as a buffer view and
  // an accessor; returns the accessor's index.
  template <class T>
  int add(const std::vector<T>& values, int type, int component_type, int target,
          bool with_bounds) {
    static_assert(sizeof(T) == 4);
    const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(type));
    std::vector<unsigned char>& data = model_.buffers[0].data;
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = values.size() * sizeof(T);
    view.target = target;
    data.resize(data.size() + view.byteLength);
    std::memcpy(data.data() + view.byteOffset, values.data(), view.byteLength);
    model_.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model_.bufferViews.size()) - 1;
    accessor.componentType = component_type;
    accessor.count = values.size() / static_cast<size_t>(components);
    accessor.type = type;
    if (with_bounds) {  // required for POSITION and animation inputs (glTF 2.0, 3.6.2.5)
      accessor.minValues.assign(static_cast<size_t>(components),
                                std::numeric_limits<double>::infinity());
      accessor.maxValues.assign(static_cast<size_t>(components),
                                -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < values.size(); ++i) {
        const size_t c = i % static_cast<size_t>(components);
        accessor.minValues[c] = std::min(accessor.minValues[c], static_cast<double>(values[i]));
        accessor.maxValues[c] = std::max(accessor.maxValues[c], static_cast<double>(values[i]));
      }
    }
    model_.accessors.push_back(accessor);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

 private:
  tinygltf::Model& model_;
};

template <class Vector>
std::vector<float> flattened(const std::vector<Vector>& vectors) {
  std::vector<float> out;
  for (const Vector& v : vectors)
    for (int k = 0; k < v.size(); ++k) out.push_back(static_cast<float>(v[k]));
  return out;
}

// The viewer's palette (src/viewer/viewer.js bodyColor), in linear RGB as glTF's baseColorFactor
// is: golden-ratio hues at HSL saturation 0.75 and lightness 0.5; fixed bodies grey.
std::vector<double> body_color(std::size_t index, bool fixed) {
  auto linear = [](double srgb) {
    return srgb <= 0.04045 ? srgb / 12.92 : std::pow((srgb + 0.055) / 1.055, 2.4);
  };
  double rgb[3] = {0.55, 0.55, 0.55};
  if (!fixed) {
    const double hue = std::fmod(static_cast<double>(index) * 0.618033988749895 + 0.05, 1.0);
    constexpr double kSaturation = 0.75, kLightness = 0.5;
    const double q = kLightness + kSaturation - kLightness * kSaturation;
    const double p = 2 * kLightness - q;
    for (int c = 0; c < 3; ++c) {
      double t = hue + (1 - c) / 3.0;
      t -= std::floor(t);
      rgb[c] = t < 1.0 / 6   ? p + (q - p) * 6 * t
               : t < 0.5     ? q
               : t < 2.0 / 3 ? p + (q - p) * (2.0 / 3 - t) * 6
                             : p;
    }
  }
  return {linear(rgb[0]), linear(rgb[1]), linear(rgb[2]), 1.0};
}

}  // namespace

int export_gltf(const fs::path& directory, const std::optional<fs::path>& output) {
  const RunView run = read_run_view(directory);
  const World& world = run.scene.world;
  const Trajectory& trajectory = run.trajectory;
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = std::string("tumble ") + TUMBLE_VERSION;
  BufferBuilder buffer(model);

  struct SurfaceAccessors {
    int positions, normals, indices;
  };
  SurfaceSet shapes;
  std::vector<std::size_t> body_surface;
  for (const RigidBody& body : world.bodies)
    body_surface.push_back(shapes.add(surface_mesh(body.shape)));
  std::vector<SurfaceAccessors> surfaces;
  for (const SurfaceMesh& surface : shapes.surfaces()) {
    std::vector<std::uint32_t> indices;
    for (const auto& t : surface.triangles) indices.insert(indices.end(), t.begin(), t.end());
    surfaces.push_back(
        {buffer.add(flattened(surface.positions), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                    TINYGLTF_TARGET_ARRAY_BUFFER, true),
         buffer.add(flattened(surface.normals), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                    TINYGLTF_TARGET_ARRAY_BUFFER, false),
         buffer.add(indices, TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                    TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false)});
  }
  std::vector<float> times(trajectory.times.begin(), trajectory.times.end());
  for (std::size_t f = 1; f < times.size(); ++f)
    if (!(times[f] > times[f - 1]))  // glTF's sample times are float32 and strictly increasing
      throw RunOutputError((directory / "trajectory.csv").string() + ": output times " +
                           std::to_string(trajectory.times[f - 1]) + " and " +
                           std::to_string(trajectory.times[f]) +
                           " s are one float32 (glTF's time type): write fewer output steps "
                           "(output.every)");
  const int input = buffer.add(times, TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_FLOAT, 0, true);

  tinygltf::Scene scene;
  tinygltf::Animation animation;
  animation.name = "trajectory";
  Eigen::AlignedBox3d extent;
  for (std::size_t b = 0; b < world.bodies.size(); ++b) {
    const RigidBody& body = world.bodies[b];
    tinygltf::Material material;
    material.name = body.name;
    material.pbrMetallicRoughness.baseColorFactor = body_color(b, body.fixed);
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.7;
    model.materials.push_back(material);
    tinygltf::Primitive primitive;
    const SurfaceAccessors& surface = surfaces[body_surface[b]];
    primitive.attributes = {{"POSITION", surface.positions}, {"NORMAL", surface.normals}};
    primitive.indices = surface.indices;
    primitive.material = static_cast<int>(model.materials.size()) - 1;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = body.name;
    mesh.primitives.push_back(primitive);
    model.meshes.push_back(mesh);

    std::vector<float> translations, rotations;
    Eigen::Vector4d previous = Eigen::Vector4d::Zero();
    for (std::size_t f = 0; f < trajectory.frames(); ++f) {
      const double* s = trajectory.state(f, b);
      translations.insert(translations.end(), {static_cast<float>(s[0]), static_cast<float>(s[1]),
                                               static_cast<float>(s[2])});
      extent.extend(Eigen::Vector3d(s[0], s[1], s[2]));
      Eigen::Vector4d q(s[4], s[5], s[6], s[3]);  // x y z w
      if (q.dot(previous) < 0.0) q = -q;
      previous = q;
      for (int k = 0; k < 4; ++k) rotations.push_back(static_cast<float>(q[k]));
    }
    tinygltf::Node node;
    node.name = body.name;
    node.mesh = static_cast<int>(model.meshes.size()) - 1;
    node.translation = {translations[0], translations[1], translations[2]};
    node.rotation = {rotations[0], rotations[1], rotations[2], rotations[3]};
    model.nodes.push_back(node);
    const int node_index = static_cast<int>(model.nodes.size()) - 1;
    scene.nodes.push_back(node_index);
    const int translation_output =
        buffer.add(translations, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT, 0, false);
    const int rotation_output =
        buffer.add(rotations, TINYGLTF_TYPE_VEC4, TINYGLTF_COMPONENT_TYPE_FLOAT, 0, false);
    for (const auto& [path, output_accessor] :
         {std::pair{"translation", translation_output}, std::pair{"rotation", rotation_output}}) {
      tinygltf::AnimationSampler sampler;
      sampler.input = input;
      sampler.output = output_accessor;
      sampler.interpolation = "LINEAR";
      animation.samplers.push_back(sampler);
      tinygltf::AnimationChannel channel;
      channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
      channel.target_node = node_index;
      channel.target_path = path;
      animation.channels.push_back(channel);
    }
  }
  if (world.ground) {
    // A square on the plane normal·p = height, centred under the motion.
    const Eigen::Vector3d n = world.ground->normal.normalized();
    const Eigen::Vector3d centre =
        extent.isEmpty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(extent.center());
    const double half =
        0.5 * kGroundExtent * std::max(1.0, extent.isEmpty() ? 1.0 : extent.diagonal().norm());
    const Eigen::Vector3d origin = centre + (world.ground->height - n.dot(centre)) * n;
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    std::vector<Eigen::Vector3d> corners = {
        origin - half * u - half * v, origin + half * u - half * v, origin + half * u + half * v,
        origin - half * u + half * v};
    const std::vector<Eigen::Vector3d> normals(4, n);
    tinygltf::Material material;
    material.name = "world";
    material.pbrMetallicRoughness.baseColorFactor = {0.85, 0.85, 0.85, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    model.materials.push_back(material);
    tinygltf::Primitive primitive;
    primitive.attributes = {
        {"POSITION", buffer.add(flattened(corners), TINYGLTF_TYPE_VEC3,
                                TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TARGET_ARRAY_BUFFER, true)},
        {"NORMAL", buffer.add(flattened(normals), TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                              TINYGLTF_TARGET_ARRAY_BUFFER, false)}};
    primitive.indices = buffer.add(std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3},
                                   TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                   TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false);
    primitive.material = static_cast<int>(model.materials.size()) - 1;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = "world";
    mesh.primitives.push_back(primitive);
    model.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = "world";
    node.mesh = static_cast<int>(model.meshes.size()) - 1;
    model.nodes.push_back(node);
    scene.nodes.push_back(static_cast<int>(model.nodes.size()) - 1);
  }
  model.animations.push_back(animation);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  model.buffers[0].name = "tumble";

  std::ostringstream glb;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, glb, /*prettyPrint=*/false, /*writeBinary=*/true))
    throw std::runtime_error("cannot encode the glTF scene");
  const fs::path target = output ? *output : directory / "trajectory.glb";
  write_atomically(target, glb.str());
  std::printf("wrote %s (%zu bodies, %zu samples, %.1f MB)\n", target.string().c_str(),
              world.bodies.size(), trajectory.frames(),
              static_cast<double>(glb.str().size()) / 1e6);
  return 0;
}

}  // namespace tumble::cli
