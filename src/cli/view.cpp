#include "view.hpp"

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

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

// JSON inside <script type="application/json">: "</" would end the element ("<\/" is the same
// JSON string).
std::string script_safe(std::string json) {
  for (std::size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at + 2))
    json.replace(at, 2, "<\\/");
  return json;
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

}  // namespace

RunView read_run_view(const fs::path& directory) {
  RunView view{load_run_scene(directory), {}, {}, {}};
  std::vector<std::string> names;
  for (const RigidBody& body : view.scene.world.bodies) names.push_back(body.name);
  view.trajectory = read_trajectory_csv(directory / "trajectory.csv", names);
  std::map<std::string, std::size_t> index_of;  // a surface's bytes -> its index
  for (const RigidBody& body : view.scene.world.bodies) {
    SurfaceMesh surface = surface_mesh(body.shape);
    std::string key(bytes_of(surface.positions));
    key += bytes_of(surface.normals);
    key += bytes_of(surface.triangles);
    const auto [it, inserted] = index_of.try_emplace(key, view.surfaces.size());
    if (inserted) view.surfaces.push_back(std::move(surface));
    view.body_surface.push_back(it->second);
  }
  return view;
}

int view(const fs::path& directory, const std::optional<fs::path>& output) {
  const RunView run = read_run_view(directory);
  const World& world = run.scene.world;
  const EnergyTable energy = read_energy_csv(directory / "energy.csv");
  const RunFacts facts = read_run_json(directory / "run.json");

  nlohmann::json data;
  data["title"] = run.scene.description.empty() ? run.scene.path : run.scene.description;
  data["scene"] = run.scene.path;
  data["up"] = vector_json(up_axis(world));
  data["ground"] = nullptr;
  if (world.ground)
    data["ground"] = {{"normal", vector_json(world.ground->normal)},
                      {"height", world.ground->height}};
  data["bodies"] = nlohmann::json::array();
  for (std::size_t b = 0; b < world.bodies.size(); ++b)
    data["bodies"].push_back({{"name", world.bodies[b].name},
                              {"fixed", world.bodies[b].fixed},
                              {"geometry", run.body_surface[b]}});
  data["geometries"] = nlohmann::json::array();
  for (const SurfaceMesh& surface : run.surfaces)
    data["geometries"].push_back({{"positions", base64(bytes_of(surface.positions))},
                                  {"normals", base64(bytes_of(surface.normals))},
                                  {"indices", base64(bytes_of(surface.triangles))}});
  data["steps"] = run.trajectory.steps;
  data["times"] = run.trajectory.times;
  nlohmann::json& columns = data["energy"];
  for (const char* name : {"time", "kinetic", "potential", "total"})
    if (energy.has(name)) columns[name] = energy.column(name);  // inf and nan become null
  data["failures"] = nlohmann::json::array();
  for (const double time : facts.failure_times) data["failures"].push_back({{"time", time}});
  data["nonconverged_steps"] = facts.nonconverged_steps.value_or(0);

  std::vector<float> states(run.trajectory.states.begin(), run.trajectory.states.end());
  const std::string title = html_escaped(data["title"].get<std::string>());
  const std::string run_json = script_safe(data.dump());
  const std::string states_text = base64(bytes_of(states));

  // The template's placeholders, each replaced once, in order.
  std::string page;
  std::string_view rest = kViewerTemplate;
  if (rest.empty()) throw std::runtime_error("this tumble was built without its viewer page");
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
