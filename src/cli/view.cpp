#include "view.hpp"

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include <zlib.h>

#include "report.hpp"
#include "viewer_assets.hpp"

namespace tumble::cli {

namespace {

namespace fs = std::filesystem;

template <class T>
std::string_view bytes_of(const std::vector<T>& values) {
  return {reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T)};
}

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string text;
  text.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t chunk = 0;
    for (std::size_t k = 0; k < 3; ++k)
      chunk = (chunk << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k)
      text += k <= n ? kAlphabet[(chunk >> (18 - 6 * k)) & 63] : '=';
  }
  return text;
}

std::string html_escaped(std::string_view text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// JSON inside <script type="application/json">: every '<' as the JSON escape \u003c (the same
// string), so that no "</script" or "<!--" in a description or name can end or alter the element.
std::string script_safe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (const char c : json) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

// The page's up axis: against gravity, else the ground's normal, else +z.
Eigen::Vector3d up_axis(const World& world) {
  if (world.gravity.norm() > 0.0) return -world.gravity.normalized();
  if (world.ground) return world.ground->normal.normalized();
  return Eigen::Vector3d::UnitZ();
}

nlohmann::json vector_json(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

// Above this many bodies the page draws spheres and capsules with kLightRoundSegments instead of
// kRoundSegments and without multisampling (see view()).
constexpr std::size_t kDetailedBodies = 200;
constexpr int kLightRoundSegments = 16;

// How the page draws a shape: instances of shared surfaces, each scaled and offset in the shape
// frame, so that a pile of spheres, boxes, cylinders and capsules of random sizes is three
// instanced meshes (three draw calls) rather than one mesh per body (1000 draw calls and 88 MB
// for view_load's 1000 bodies before). Spheres, boxes and cylinders are the unit shape scaled
// (scales along the shape axes keep the flat and radial normals of these three exact); a capsule
// is a cylinder of its radius and length between two spheres of its radius (the cylinder's caps
// lie inside the spheres; its rim and the spheres' equators are the same 32 points, or, above
// kDetailedBodies, the spheres' 16 are every other one of the rim's). Hulls and
// meshes are their own surfaces, shared by bodies whose shape is equal.
struct DrawnPart {
  std::size_t surface;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

class DrawnSurfaces {
 public:
  explicit DrawnSurfaces(int round_segments) : round_segments_(round_segments) {}
  std::vector<DrawnPart> parts(const Shape& shape) {
    struct Visitor {
      DrawnSurfaces& self;
      std::vector<DrawnPart> operator()(const SphereShape& s) const {
        return {{self.unit(self.sphere_, SphereShape{1.0}), Eigen::Vector3d::Constant(s.radius)}};
      }
      std::vector<DrawnPart> operator()(const BoxShape& s) const {
        return {{self.unit(self.box_, BoxShape{Eigen::Vector3d::Ones()}), s.size}};
      }
      std::vector<DrawnPart> operator()(const CylinderShape& s) const {
        return {
            {self.unit(self.cylinder_, CylinderShape{1.0, 1.0}), {s.radius, s.radius, s.height}}};
      }
      std::vector<DrawnPart> operator()(const CapsuleShape& s) const {
        const std::size_t ball = self.unit(self.sphere_, SphereShape{1.0});
        const Eigen::Vector3d end(0.0, 0.0, 0.5 * s.length);
        return {
            {self.unit(self.cylinder_, CylinderShape{1.0, 1.0}), {s.radius, s.radius, s.length}},
            {ball, Eigen::Vector3d::Constant(s.radius), end},
            {ball, Eigen::Vector3d::Constant(s.radius), -end}};
      }
      std::vector<DrawnPart> operator()(const ConvexHullShape& s) const { return {{self.add(s)}}; }
      std::vector<DrawnPart> operator()(const MeshShape& s) const { return {{self.add(s)}}; }
    };
    return std::visit(Visitor{*this}, shape);
  }
  const std::vector<SurfaceMesh>& surfaces() const { return set_.surfaces(); }

 private:
  std::size_t add(const Shape& shape) { return set_.add(surface_mesh(shape, round_segments_)); }
  // The unit surfaces, made once (a pile of 1000 spheres needs the unit sphere once).
  std::size_t unit(std::optional<std::size_t>& index, const Shape& shape) {
    if (!index) index = add(shape);
    return *index;
  }
  int round_segments_;
  SurfaceSet set_;
  std::optional<std::size_t> sphere_, box_, cylinder_;
};

// The trajectory as the page reads it (viewer.js, unpackStates): float32 values ordered by body,
// then column (Trajectory::kStateColumns), then frame, so that each run of values is one
// quantity of one body over time; the floats' bytes split into four planes (every float's first
// byte, then every second byte, ...: the high bytes of a slowly changing value repeat); the
// whole deflated (zlib format, RFC 1950; the browser's DecompressionStream("deflate") inflates
// it). On view_load's 1000 tumbling bodies over 1000 frames this is 17.1 MB instead of 52 MB of
// float32 in frame order (32.1 MB deflated without the reordering), and the page loads in about
// a third of the time: reading the file dominates its load.
std::string packed_states(const Trajectory& trajectory) {
  const std::size_t frames = trajectory.frames(), bodies = trajectory.bodies.size();
  constexpr std::size_t kColumns = Trajectory::kStateSize;
  const std::size_t count = frames * bodies * kColumns;
  std::string planes(count * sizeof(float), '\0');
  std::size_t i = 0;
  for (std::size_t b = 0; b < bodies; ++b)
    for (std::size_t k = 0; k < kColumns; ++k)
      for (std::size_t f = 0; f < frames; ++f, ++i) {
        const float value = static_cast<float>(trajectory.state(f, b)[k]);
        unsigned char bytes[sizeof(float)];
        std::memcpy(bytes, &value, sizeof value);
        for (std::size_t plane = 0; plane < sizeof(float); ++plane)
          planes[plane * count + i] = static_cast<char>(bytes[plane]);
      }
  uLongf size = compressBound(static_cast<uLong>(planes.size()));
  std::string deflated(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(deflated.data()), &size,
                reinterpret_cast<const Bytef*>(planes.data()), static_cast<uLong>(planes.size()),
                Z_DEFAULT_COMPRESSION) != Z_OK)
    throw std::runtime_error("cannot deflate the trajectory for the page");
  deflated.resize(size);
  return deflated;
}

}  // namespace

std::size_t SurfaceSet::add(SurfaceMesh surface) {
  std::string key(bytes_of(surface.positions));
  key += bytes_of(surface.normals);
  key += bytes_of(surface.triangles);
  const auto [it, inserted] = index_of_.try_emplace(std::move(key), surfaces_.size());
  if (inserted) surfaces_.push_back(std::move(surface));
  return it->second;
}

RunView read_run_view(const fs::path& directory) {
  RunView view{load_run_scene(directory), read_run_json(directory / "run.json"), {}};
  std::vector<std::string> names;
  for (const RigidBody& body : view.scene.world.bodies) names.push_back(body.name);
  // A run still going may be writing its last step's rows.
  const bool running = view.facts.status == "running";
  view.trajectory =
      read_trajectory_csv(directory / "trajectory.csv", names,
                          running ? TrajectoryEnd::drop_partial_step : TrajectoryEnd::complete);
  return view;
}

int view(const fs::path& directory, const std::optional<fs::path>& output) {
  if (kViewerTemplate.empty())  // before reading the run, which would be for nothing
    throw std::runtime_error("this tumble was built without its viewer (TUMBLE_BUILD_VIEWER=OFF)");
  const RunView run = read_run_view(directory);
  const World& world = run.scene.world;
  const EnergyTable energy = read_energy_csv(directory / "energy.csv", /*min_rows=*/1);
  const RunFacts& facts = run.facts;

  nlohmann::json data;
  data["title"] = run.scene.description.empty() ? run.scene.path : run.scene.description;
  data["up"] = vector_json(up_axis(world));
  data["ground"] = nullptr;
  if (world.ground)
    data["ground"] = {{"normal", vector_json(world.ground->normal)},
                      {"height", world.ground->height}};
  data["bodies"] = nlohmann::json::array();
  // Large runs are drawn lighter: the page rasterises every triangle each frame, in software
  // where there is no GPU (headless chromium's SwiftShader: 240 ms per frame for view_load's
  // 1000 bodies at 32 segments with 4x multisampling).
  const bool detailed = world.bodies.size() <= kDetailedBodies;
  data["antialias"] = detailed;
  DrawnSurfaces drawn(detailed ? kRoundSegments : kLightRoundSegments);
  for (const RigidBody& body : world.bodies) {
    nlohmann::json parts = nlohmann::json::array();
    for (const DrawnPart& part : drawn.parts(body.shape))
      parts.push_back({{"geometry", part.surface},
                       {"scale", vector_json(part.scale)},
                       {"offset", vector_json(part.offset)}});
    data["bodies"].push_back({{"name", body.name}, {"fixed", body.fixed}, {"parts", parts}});
  }
  // Joints and springs as line segments between points fixed in a body (shape frame from its
  // origin) or in the world (body -1): a joint as its body's centre of mass to its anchor on
  // each side, a spring between its two attachment points.
  data["links"] = nlohmann::json::array();
  auto end = [&](int body, const Eigen::Vector3d& from_com) -> nlohmann::json {
    if (body == kWorld) return {{"body", -1}, {"point", vector_json(from_com)}};
    return {
        {"body", body},
        {"point", vector_json(from_com + world.bodies[static_cast<size_t>(body)].center_of_mass)}};
  };
  for (const JointConstraintTerm& joint : world.terms.joints)
    for (const JointAnchor* side : {&joint.a, &joint.b})
      data["links"].push_back({{"kind", "joint"},
                               {"from", end(side->body, Eigen::Vector3d::Zero())},
                               {"to", end(side->body, side->point)}});
  for (const SpringTerm& spring : world.terms.springs)
    data["links"].push_back({{"kind", "spring"},
                             {"from", end(spring.a.body, spring.a.point)},
                             {"to", end(spring.b.body, spring.b.point)}});
  data["geometries"] = nlohmann::json::array();
  for (const SurfaceMesh& surface : drawn.surfaces())
    data["geometries"].push_back({{"positions", base64(bytes_of(surface.positions))},
                                  {"normals", base64(bytes_of(surface.normals))},
                                  {"indices", base64(bytes_of(surface.triangles))}});
  data["steps"] = run.trajectory.steps;
  data["times"] = run.trajectory.times;
  nlohmann::json& columns = data["energy"];
  for (const char* name : {"time", "kinetic", "potential", "total"})
    columns[name] = energy.column(name);  // required columns; inf and nan become null
  data["failures"] = nlohmann::json::array();
  for (const double time : facts.failure_times) data["failures"].push_back({{"time", time}});
  data["nonconverged_steps"] = facts.nonconverged_steps.value_or(0);
  data["running"] = facts.status == "running";  // run.json's totals come at the end

  const std::string states = packed_states(run.trajectory);
  const std::string title = html_escaped(data["title"].get<std::string>());
  const std::string run_json = script_safe(data.dump());
  const std::string states_text = base64(states);

  // The template's placeholders, each replaced once, in order.
  std::string page;
  std::string_view rest = kViewerTemplate;
  for (const auto& [placeholder, text] :
       std::initializer_list<std::pair<std::string_view, std::string_view>>{
           {"@TITLE@", title},
           {"@RUN@", run_json},
           {"@STATES@", states_text},
           {"@SCRIPT@", kViewerScript}}) {
    const std::size_t at = rest.find(placeholder);
    if (at == std::string_view::npos)
      throw std::runtime_error("the viewer's template lacks " + std::string(placeholder));
    page.append(rest.substr(0, at));
    page.append(text);
    rest.remove_prefix(at + placeholder.size());
  }
  page.append(rest);
  const fs::path target = output ? *output : directory / "view.html";
  write_atomically(target, page);
  std::printf("wrote %s (%zu bodies, %zu frames, %.1f MB)\n", target.string().c_str(),
              world.bodies.size(), run.trajectory.frames(), static_cast<double>(page.size()) / 1e6);
  return 0;
}

}  // namespace tumble::cli
