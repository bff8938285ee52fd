// `tumble view` and `tumble export --gltf` through the CLI: the .glb read back with tinygltf
// (independently of the writer's code) against trajectory.csv, sample by sample; the data
// view.html carries against trajectory.csv; bad input. The browser side is tests/viewer.
#include <tiny_gltf.h>
#include <zlib.h>

#include <Eigen/Geometry>
#include <limits>
#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"
#include "random_scenes.hpp"
#include "tumble/body/surface_mesh.hpp"
#include "tumble/io/scene.hpp"

namespace {

using namespace tumble_cli_test;
using json = nlohmann::json;

// The text of the page's <script id="ID"> element.
std::string script_element(const std::string& page, const std::string& id) {
  const size_t start = page.find('>', page.find("<script id=\"" + id + "\"")) + 1;
  return page.substr(start, page.find("</script>", start) - start);
}

class ViewExport : public TemporaryRootTest {
 protected:
  ViewExport() : TemporaryRootTest("tumble_view") {}
  Result cli(const std::vector<std::string>& args) {
    Process process = spawn_cli(args, root_, capture_, "cli" + std::to_string(++runs_));
    return wait_cli(process, std::chrono::seconds(300));
  }
  // Runs `scene` into root/name and returns the directory.
  fs::path run(const std::string& name, const json& scene) {
    const fs::path file = root_ / (name + ".json");
    write_text(file, scene.dump(2));
    const fs::path dir = root_ / name;
    const Result r = cli({"run", file.string(), "-o", dir.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return dir;
  }
  // `tumble view` of the run in `dir`: the page (its exit code checked), nothing when this
  // tumble was built without the viewer.
  std::optional<std::string> view_page(const fs::path& dir) {
    const Result r = cli({"view", dir.string()});
    if (r.err.find("TUMBLE_BUILD_VIEWER=OFF") != std::string::npos) return std::nullopt;
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return read_text(dir / "view.html");
  }
  // The page of the run in `dir`, the run data it carries (<script id="tumble-run">) and the
  // run's trajectory.csv; nothing when built without the viewer or when `tumble view` failed
  // (then with a test failure).
  struct Viewed {
    std::string page;
    json data;
    Csv trajectory;
  };
  std::optional<Viewed> view(const fs::path& dir) {
    std::optional<std::string> page = view_page(dir);
    if (!page || HasFailure()) return std::nullopt;
    json data = json::parse(script_element(*page, "tumble-run"));
    return Viewed{std::move(*page), std::move(data), read_csv(dir / "trajectory.csv")};
  }
  int runs_ = 0;
};

// A float accessor's values, read through its buffer view (byte stride honoured).
std::vector<float> floats(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& accessor = model.accessors.at(static_cast<size_t>(accessor_index));
  EXPECT_EQ(accessor.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tinygltf::BufferView& view = model.bufferViews.at(static_cast<size_t>(accessor.bufferView));
  const tinygltf::Buffer& buffer = model.buffers.at(static_cast<size_t>(view.buffer));
  const size_t components =
      static_cast<size_t>(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type)));
  const size_t stride = view.byteStride ? view.byteStride : components * sizeof(float);
  std::vector<float> out;
  for (size_t i = 0; i < accessor.count; ++i)
    for (size_t c = 0; c < components; ++c) {
      float value;
      std::memcpy(&value,
                  buffer.data.data() + view.byteOffset + accessor.byteOffset + i * stride +
                      c * sizeof(float),
                  sizeof value);
      out.push_back(value);
    }
  return out;
}

// The scenes: a generated mixed pile (every convex shape type, random sizes, orientations and
// spins, on the ground in a bin of fixed walls), a pile of hulls, and a generated articulation.
std::vector<std::pair<std::string, json>> scenes() {
  std::vector<std::pair<std::string, json>> out;
  for (const std::uint64_t seed : {3, 7}) {
    tumble::scenegen::PileSettings pile;
    pile.bodies = 10;
    pile.seed = seed;
    pile.duration = 0.5;
    if (seed == 7) pile.shapes = tumble::scenegen::PileShapes::hulls;
    out.emplace_back("pile" + std::to_string(seed), tumble::scenegen::random_pile(pile));
  }
  // Moving meshes and hulls (the piles have no meshes) beside a fixed box, on the ground.
  const std::string prism = std::string(TUMBLE_TEST_DATA_DIR) + "/meshes/hexagonal_prism.obj";
  json meshes = {{"time_step", 0.01},
                 {"duration", 0.3},
                 {"ground", json::object()},
                 {"bodies", json::array()}};
  for (int i = 0; i < 3; ++i)
    meshes["bodies"].push_back({{"name", "prism" + std::to_string(i)},
                                {"shape", {{"type", "mesh"}, {"file", prism}}},
                                {"position", {2.5 * i, 0.0, 2.5 + 0.5 * i}},
                                {"orientation", {{"axis", {1, i, 0}}, {"angle", 0.4 * i}}},
                                {"angular_velocity", {0.0, 1.0 * i, 0.5}}});
  meshes["bodies"].push_back(
      {{"name", "hull"},
       {"shape",
        {{"type", "convex_hull"},
         {"points", {{0, 0, 0}, {0.2, 0, 0}, {0, 0.15, 0}, {0, 0, 0.1}, {0.1, 0.1, 0.1}}}}},
       {"position", {-2.0, 0.0, 0.3}}});
  // A wedge resting on its base at 0.1 mm, its centre of mass off its origin (a vertex): placed
  // right, its base stays on the ground.
  meshes["bodies"].push_back(
      {{"name", "wedge"},
       {"shape",
        {{"type", "convex_hull"},
         {"points", {{0, 0, 0}, {0.3, 0, 0}, {0, 0.2, 0}, {0, 0, 0.15}, {0.3, 0.2, 0.1}}}}},
       {"position", {-1.0, -2.0, 1e-4}}});
  meshes["bodies"].push_back({{"name", "post"},
                              {"shape", {{"type", "box"}, {"size", {0.1, 0.1, 0.4}}}},
                              {"fixed", true},
                              {"position", {1.0, 3.0, 0.2}}});
  out.emplace_back("meshes", meshes);
  tumble::scenegen::ArticulationSettings chain;
  chain.links = 6;
  chain.seed = 2;
  chain.duration = 0.5;
  out.emplace_back("chain", tumble::scenegen::random_articulation(chain));
  return out;
}

TEST_F(ViewExport, GltfAnimationSamplesAreTrajectoryRows) {
  for (const auto& [name, scene] : scenes()) {
    SCOPED_TRACE(name);
    const fs::path dir = run(name, scene);
    const Result r = cli({"export", dir.string(), "--gltf"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    tinygltf::Model model;
    tinygltf::TinyGLTF loader;
    std::string error, warning;
    ASSERT_TRUE(
        loader.LoadBinaryFromFile(&model, &error, &warning, (dir / "trajectory.glb").string()))
        << error;
    EXPECT_EQ(model.asset.version, "2.0");
    const Csv trajectory = read_csv(dir / "trajectory.csv");
    const size_t body_column = column_index(trajectory, "body");
    std::vector<std::string> bodies;  // scene order: the rows of step 0
    for (const auto& row : trajectory.rows)
      if (row[0] == "0") bodies.push_back(row[body_column]);
    const size_t frames = trajectory.rows.size() / bodies.size();
    ASSERT_EQ(frames * bodies.size(), trajectory.rows.size());
    ASSERT_EQ(model.animations.size(), 1u);
    const tinygltf::Animation& animation = model.animations[0];
    size_t channels = 0;
    double worst_translation = 0.0, worst_rotation = 0.0, worst_time = 0.0;
    for (const tinygltf::AnimationChannel& channel : animation.channels) {
      const tinygltf::Node& node = model.nodes.at(static_cast<size_t>(channel.target_node));
      const auto found = std::find(bodies.begin(), bodies.end(), node.name);
      ASSERT_NE(found, bodies.end()) << "an animated node not in trajectory.csv: " << node.name;
      const size_t b = static_cast<size_t>(found - bodies.begin());
      const tinygltf::AnimationSampler& sampler =
          animation.samplers.at(static_cast<size_t>(channel.sampler));
      EXPECT_EQ(sampler.interpolation, "LINEAR");
      const std::vector<float> times = floats(model, sampler.input);
      const std::vector<float> values = floats(model, sampler.output);
      ASSERT_EQ(times.size(), frames);
      ASSERT_TRUE(node.mesh >= 0) << node.name << " has no mesh";
      for (size_t f = 0; f < frames; ++f) {
        const auto& row = trajectory.rows[f * bodies.size() + b];
        auto column = [&](const char* c) { return std::stod(row[column_index(trajectory, c)]); };
        worst_time = std::max(worst_time, std::abs(times[f] - column("time")));
        if (channel.target_path == "translation") {
          const Eigen::Vector3d expected(column("x"), column("y"), column("z"));
          const Eigen::Vector3d got(values[3 * f], values[3 * f + 1], values[3 * f + 2]);
          worst_translation = std::max(worst_translation, (got - expected).norm());
        } else {
          ASSERT_EQ(channel.target_path, "rotation");
          const Eigen::Quaterniond expected(column("qw"), column("qx"), column("qy"), column("qz"));
          const Eigen::Quaterniond got(values[4 * f + 3], values[4 * f], values[4 * f + 1],
                                       values[4 * f + 2]);
          worst_rotation = std::max(worst_rotation, expected.angularDistance(got));
          if (f > 0) {  // consecutive samples on one side: interpolation the short way
            const Eigen::Vector4d previous(values[4 * f - 4], values[4 * f - 3], values[4 * f - 2],
                                           values[4 * f - 1]);
            EXPECT_GE(previous.dot(got.coeffs()), 0.0) << node.name << " sample " << f;
          }
        }
      }
      ++channels;
    }
    EXPECT_EQ(channels, 2 * bodies.size());
    // Each body's mesh is its shape's surface (tumble/body/surface_mesh.hpp), placed by its node:
    // at the last sample no vertex is below the ground, and the resting wedge's base is on it.
    const tumble::Scene loaded = tumble::load_scene((root_ / (name + ".json")).string());
    for (const tumble::RigidBody& body : loaded.world.bodies) {
      const auto node = std::find_if(model.nodes.begin(), model.nodes.end(),
                                     [&](const tinygltf::Node& n) { return n.name == body.name; });
      ASSERT_NE(node, model.nodes.end()) << body.name;
      const tinygltf::Primitive& primitive =
          model.meshes.at(static_cast<size_t>(node->mesh)).primitives.at(0);
      const tumble::SurfaceMesh surface = tumble::surface_mesh(body.shape);
      EXPECT_EQ(model.accessors.at(static_cast<size_t>(primitive.indices)).count,
                3 * surface.triangles.size())
          << body.name;
      const int positions = primitive.attributes.at("POSITION");
      EXPECT_EQ(model.accessors.at(static_cast<size_t>(positions)).count, surface.positions.size())
          << body.name;
      if (!loaded.world.ground) continue;
      Eigen::Vector3d translation = Eigen::Vector3d::Zero();
      Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
      for (const tinygltf::AnimationChannel& channel : animation.channels) {
        if (model.nodes.at(static_cast<size_t>(channel.target_node)).name != body.name) continue;
        const std::vector<float> values =
            floats(model, animation.samplers.at(static_cast<size_t>(channel.sampler)).output);
        if (channel.target_path == "translation")
          translation = Eigen::Vector3f(values[3 * frames - 3], values[3 * frames - 2],
                                        values[3 * frames - 1])
                            .cast<double>();
        else
          rotation = Eigen::Quaternionf(values[4 * frames - 1], values[4 * frames - 4],
                                        values[4 * frames - 3], values[4 * frames - 2])
                         .cast<double>()
                         .normalized();
      }
      double lowest = std::numeric_limits<double>::infinity();
      const std::vector<float> vertex = floats(model, positions);
      for (size_t v = 0; v + 2 < vertex.size(); v += 3)
        lowest = std::min(
            lowest,
            (translation +
             rotation * Eigen::Vector3f(vertex[v], vertex[v + 1], vertex[v + 2]).cast<double>())
                .z());
      EXPECT_GT(lowest, -1e-6) << body.name << " is drawn below the ground";
      if (body.name == "wedge") {
        EXPECT_LT(lowest, 1e-3) << "the resting wedge is drawn off the ground";
      }
    }
    // float32 rounding: positions within a few metres, unit quaternions, times of a few seconds.
    EXPECT_LT(worst_translation, 1e-6);
    EXPECT_LT(worst_rotation, 1e-6);
    EXPECT_LT(worst_time, 1e-6);
    std::printf(
        "  %s: %zu bodies x %zu samples; largest error: translation %.2e m, rotation "
        "%.2e rad, time %.2e s\n",
        name.c_str(), bodies.size(), frames, worst_translation, worst_rotation, worst_time);
  }
}

TEST_F(ViewExport, ViewHtmlCarriesTheTrajectory) {
  const auto [name, scene] = scenes().front();
  const fs::path dir = run(name, scene);
  const std::optional<Viewed> viewed = view(dir);
  ASSERT_FALSE(HasFailure());
  if (!viewed) GTEST_SKIP() << "built without the viewer";
  const auto& [page, data, trajectory] = *viewed;
  const size_t bodies = data["bodies"].size();
  ASSERT_EQ(bodies, scene["bodies"].size());
  const size_t frames = data["times"].size();
  ASSERT_EQ(frames * bodies, trajectory.rows.size());
  // The states, base64 float32, against every number of every row.
  const std::string text = script_element(page, "tumble-states");
  std::string bytes;
  int bits = 0, buffer = 0;
  for (const char c : text) {
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* at = std::strchr(alphabet, c);
    if (c == '=' || at == nullptr) continue;
    buffer = (buffer << 6) | static_cast<int>(at - alphabet);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bytes += static_cast<char>((buffer >> bits) & 0xff);
    }
  }
  // Deflated (zlib), four byte planes, then float32 by body, column, frame (docs/viewer.md).
  std::string planes(frames * bodies * 13 * sizeof(float), '\0');
  uLongf size = static_cast<uLongf>(planes.size());
  ASSERT_EQ(
      uncompress(reinterpret_cast<Bytef*>(planes.data()), &size,
                 reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uLong>(bytes.size())),
      Z_OK);
  ASSERT_EQ(size, planes.size());
  const size_t count = planes.size() / sizeof(float);
  double worst = 0.0;
  for (size_t b = 0; b < bodies; ++b)
    for (size_t k = 0; k < 13; ++k)
      for (size_t f = 0; f < frames; ++f) {
        const size_t i = (b * 13 + k) * frames + f;
        unsigned char raw[sizeof(float)];
        for (size_t plane = 0; plane < sizeof(float); ++plane)
          raw[plane] = static_cast<unsigned char>(planes[plane * count + i]);
        float value;
        std::memcpy(&value, raw, sizeof value);
        const double expected = std::stod(trajectory.rows[f * bodies + b][3 + k]);
        worst = std::max(worst, std::abs(value - expected) / std::max(1.0, std::abs(expected)));
      }
  EXPECT_LT(worst, 1e-6);
  for (size_t f = 0; f < frames; ++f)
    EXPECT_EQ(data["times"][f].get<double>(), std::stod(trajectory.rows[f * bodies][1]));
  EXPECT_EQ(data["ground"]["normal"], json::array({0.0, 0.0, 1.0}));
  // Every body of the pile is drawn; the bin's walls of equal size share a surface.
  EXPECT_LT(data["geometries"].size(), bodies);
}

TEST_F(ViewExport, ViewHtmlDrawsEachJointsSidesToOneAnchor) {
  // The generated articulation: each joint's two link segments end at side a's and side b's
  // anchors, which ball, hinge and fixed joints hold together, at every output step
  // (trajectory.csv's poses).
  const auto [name, scene] = scenes().back();
  ASSERT_EQ(name, "chain");
  const fs::path dir = run(name, scene);
  const std::optional<Viewed> viewed = view(dir);
  ASSERT_FALSE(HasFailure());
  if (!viewed) GTEST_SKIP() << "built without the viewer";
  const auto& [page, data, trajectory] = *viewed;
  const size_t bodies = data["bodies"].size();
  auto world_point = [&](const json& end, size_t frame) {
    const Eigen::Vector3d p(end["point"][0].get<double>(), end["point"][1].get<double>(),
                            end["point"][2].get<double>());
    const int body = end["body"].get<int>();
    if (body < 0) return p;
    const auto& row = trajectory.rows[frame * bodies + static_cast<size_t>(body)];
    auto c = [&](const char* column) { return std::stod(row[column_index(trajectory, column)]); };
    const Eigen::Quaterniond q(c("qw"), c("qx"), c("qy"), c("qz"));
    return Eigen::Vector3d(Eigen::Vector3d(c("x"), c("y"), c("z")) + q * p);
  };
  const json& links = data["links"];
  ASSERT_EQ(links.size(), 2 * scene["joints"].size());
  double worst = 0.0;
  for (size_t frame = 0; frame < trajectory.rows.size() / bodies; ++frame)
    for (size_t k = 0; k + 1 < links.size(); k += 2) {
      if (scene["joints"][k / 2]["type"] == "slider") continue;  // its anchors slide apart
      worst = std::max(
          worst,
          (world_point(links[k]["to"], frame) - world_point(links[k + 1]["to"], frame)).norm());
    }
  EXPECT_LT(worst, 1e-6) << "a joint's two anchors drawn apart";
}

TEST_F(ViewExport, ARunStillBeingWrittenIsShownUpToItsLastCompleteStep) {
  const auto [name, scene] = scenes().front();
  const fs::path dir = run(name, scene);
  const Csv trajectory = read_csv(dir / "trajectory.csv");
  const size_t bodies = scene["bodies"].size();
  const size_t frames = trajectory.rows.size() / bodies;
  // The last step's rows cut in the middle of a row, as a reader may see a run being written.
  std::string text = read_text(dir / "trajectory.csv");
  text.resize(text.rfind('\n', text.size() - 2) - 7);
  write_text(dir / "trajectory.csv", text);
  Result r = cli({"view", dir.string()});
  EXPECT_EQ(r.exit_code, 2) << "a completed run's file must be whole";
  json run_json = json::parse(read_text(dir / "run.json"));
  run_json["status"] = "running";
  write_text(dir / "run.json", run_json.dump());
  r = cli({"view", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(std::to_string(frames - 1) + " frames"), std::string::npos) << r.out;
  r = cli({"export", dir.string(), "--gltf"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(ViewExport, BadRunDirectoriesAreExitCode2AndKeepWhatWasThere) {
  const auto [name, scene] = scenes().back();
  const fs::path dir = run(name, scene);
  ASSERT_EQ(cli({"view", dir.string()}).exit_code, 0);
  const std::string page = read_text(dir / "view.html");

  Result r = cli({"view", (root_ / "nowhere").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nowhere/run.json: cannot read"), std::string::npos) << r.err;
  r = cli({"export", (root_ / "nowhere").string(), "--gltf"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("run.json"), std::string::npos) << r.err;
  r = cli({"export", dir.string()});  // no format
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--gltf"), std::string::npos) << r.err;

  // A trajectory.csv missing a body's row, then one with a bad number: named with its line.
  const std::string trajectory = read_text(dir / "trajectory.csv");
  std::vector<std::string> lines = split_lines(trajectory);
  std::vector<std::string> cut = lines;
  cut.erase(cut.begin() + 3);
  std::string text;
  for (const std::string& line : cut) text += line + "\n";
  write_text(dir / "trajectory.csv", text);
  r = cli({"view", dir.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("trajectory.csv: line 4: body"), std::string::npos) << r.err;
  lines[5].replace(lines[5].rfind(','), std::string::npos, ",x");
  text.clear();
  for (const std::string& line : lines) text += line + "\n";
  write_text(dir / "trajectory.csv", text);
  r = cli({"export", dir.string(), "--gltf"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("trajectory.csv: line 6: column wz: expected a finite number, got 'x'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "trajectory.glb"));
  EXPECT_EQ(read_text(dir / "view.html"), page) << "a failed view replaced the page";
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
}

}  // namespace
