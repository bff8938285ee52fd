// Every default has one home (issue 14): the settings structs and the named constants next to
// them. The scene reader fills an absent key from there, and docs/scenes.md's "default" column
// states the same value. This test reads that column and compares it with both: with the value
// in the struct, and with what the reader writes into the scene as run (run.json's "settings").
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "../sim/scene_fixture.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/world.hpp"

namespace tumble {
namespace {

using nlohmann::json;

// The tables of docs/scenes.md: for each, the first backticked key of a row -> its "default" cell.
using Table = std::map<std::string, std::string>;

std::vector<Table> documented_tables() {
  std::ifstream in(TUMBLE_DOCS_DIR "/scenes.md");
  EXPECT_TRUE(in.good()) << "cannot read " TUMBLE_DOCS_DIR "/scenes.md";
  std::vector<Table> tables;
  int default_column = -1;
  std::string line;
  auto cells = [](const std::string& row) {
    std::vector<std::string> out;
    std::string cell;
    bool escaped = false;
    for (size_t i = 1; i < row.size(); ++i) {
      const char c = row[i];
      if (c == '|' && !escaped) {
        out.push_back(cell);
        cell.clear();
      } else {
        cell += c;
      }
      escaped = c == '\\';
    }
    return out;
  };
  while (std::getline(in, line)) {
    if (line.rfind("|", 0) != 0) {
      default_column = -1;
      continue;
    }
    const std::vector<std::string> row = cells(line);
    if (default_column < 0) {
      for (size_t i = 0; i < row.size(); ++i)
        if (row[i].find("default") != std::string::npos) default_column = static_cast<int>(i);
      if (default_column >= 0) tables.emplace_back();
      continue;
    }
    if (tables.empty() || row.size() <= static_cast<size_t>(default_column)) continue;
    static const std::regex key("^ *`([a-z_]+)` *$");
    std::smatch match;
    if (std::regex_match(row[0], match, key)) tables.back()[match[1]] = row[default_column];
  }
  return tables;
}

// The table that documents `key` (the first that does).
const Table& table_with(const std::vector<Table>& tables, const std::string& key) {
  for (const Table& table : tables)
    if (table.count(key)) return table;
  static const Table none;
  ADD_FAILURE() << "docs/scenes.md documents no key " << key;
  return none;
}

// The value a "default" cell states: its first backticked literal, as JSON; π/2 for the angle.
json documented_default(const Table& table, const std::string& key) {
  const auto found = table.find(key);
  if (found == table.end()) return json();
  static const std::regex literal("`([^`]+)`");
  std::smatch match;
  if (!std::regex_search(found->second, match, literal)) {
    ADD_FAILURE() << key << ": no literal in the default cell '" << found->second << "'";
    return json();
  }
  const std::string text = match[1];
  if (text == "π/2") return 0.5 * std::numbers::pi;
  return json::parse(text, nullptr, false);
}

void expect_same(const json& documented, const json& value, const std::string& what) {
  if (documented.is_number() && value.is_number()) {
    EXPECT_DOUBLE_EQ(documented.get<double>(), value.get<double>()) << what;
  } else if (documented.is_array() && value.is_array() && documented.size() == value.size()) {
    for (size_t i = 0; i < value.size(); ++i)
      expect_same(documented[i], value[i], what + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_EQ(documented, value) << what;
  }
}

json vector(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

TEST(SceneDefaults, DocsReaderAndStructsAgree) {
  const std::vector<Table> tables = documented_tables();
  ASSERT_GE(tables.size(), 6u);
  // A scene with a ground, a material and a body, so that their defaults are filled in too.
  const Scene scene = testing::scene_from_json(json::parse(R"({
    "materials": {"rubber": {}},
    "ground": {},
    "bodies": [{"name": "b", "shape": {"type": "sphere", "radius": 0.1}, "position": [0, 0, 1]}]
  })"));
  const json& run = scene.settings;
  const IntegrationSettings integration;
  const NewtonSettings newton;
  const ContactSettings contact;
  const Scene scene_defaults;
  const GroundPlane ground;
  const RigidBody body;

  // key, table, the reader's value in the scene as run, and the struct's (null: a name, which
  // the reader's value stands for).
  struct Row {
    std::string table_key;  // a key that identifies the table
    std::string key;
    json as_run;
    json in_struct;
  };
  const std::vector<Row> rows = {
      {"time_step", "time_step", run["time_step"], integration.time_step},
      {"time_step", "duration", run["duration"], kDefaultDuration},
      {"time_step", "gravity", run["gravity"], vector(World{}.gravity)},
      {"time_step", "integrator", run["integrator"], json()},
      {"tolerance", "parametrization", run["solver"]["parametrization"], json()},
      {"tolerance", "tolerance", run["solver"]["tolerance"], newton.tolerance},
      {"tolerance", "max_iterations", run["solver"]["max_iterations"], newton.max_iterations},
      {"tolerance", "rotation_bound", run["solver"]["rotation_bound"], newton.rotation_bound},
      {"tolerance", "max_step_splits", run["solver"]["max_step_splits"],
       integration.max_step_splits},
      {"tolerance", "on_failure", run["solver"]["on_failure"], json()},
      {"every", "every", run["output"]["every"], scene_defaults.output_every},
      {"every", "forces", run["output"]["forces"], scene_defaults.output_forces},
      {"every", "checkpoint_every", run["output"]["checkpoint_every"],
       scene_defaults.checkpoint_every},
      {"activation_distance", "activation_distance", run["contact"]["activation_distance"],
       contact.activation_distance},
      {"activation_distance", "barrier_stiffness", run["contact"]["barrier_stiffness"], "auto"},
      {"activation_distance", "slip_speed", run["contact"]["slip_speed"], contact.slip_speed},
      {"activation_distance", "max_solves", run["contact"]["max_solves"], contact.max_solves},
      {"activation_distance", "restitution_threshold", run["contact"]["restitution_threshold"],
       contact.restitution_threshold},
      {"height", "height", run["ground"]["height"], ground.height},
      {"height", "normal", run["ground"]["normal"], vector(ground.normal)},
      {"height", "material", run["ground"]["material"], "default"},
      {"density", "density", run["bodies"][0]["density"], kDefaultDensity},
      {"density", "fixed", run["bodies"][0]["fixed"], body.fixed},
      {"density", "velocity", run["bodies"][0]["velocity"], vector(body.velocity)},
      {"density", "angular_velocity", run["bodies"][0]["angular_velocity"],
       vector(body.angular_velocity)},
      {"density", "material", run["bodies"][0]["material"], "default"},
  };
  for (const Row& row : rows) {
    const json documented = documented_default(table_with(tables, row.table_key), row.key);
    expect_same(documented, row.as_run, row.key + ": docs vs reader");
    if (!row.in_struct.is_null())
      expect_same(documented, row.in_struct, row.key + ": docs vs struct");
  }
  // The material's friction is documented in the materials table (the first with "friction").
  expect_same(documented_default(table_with(tables, "friction"), "friction"),
              run["materials"]["rubber"]["friction"], "friction: docs vs reader");
  expect_same(documented_default(table_with(tables, "friction"), "friction"), kDefaultFriction,
              "friction: docs vs struct");
  EXPECT_EQ(body.friction, kDefaultFriction);
  EXPECT_EQ(World{}.ground_friction, kDefaultFriction);
  expect_same(documented_default(table_with(tables, "friction"), "restitution"),
              run["materials"]["rubber"]["restitution"], "restitution: docs vs reader");
  expect_same(documented_default(table_with(tables, "friction"), "restitution"),
              kDefaultRestitution, "restitution: docs vs struct");
  EXPECT_EQ(body.restitution, kDefaultRestitution);
  EXPECT_EQ(World{}.ground_restitution, kDefaultRestitution);

  // The enumerations: the reader's name of the struct's default.
  const World& world = scene.world;
  EXPECT_EQ(world.settings.integrator, integration.integrator);
  EXPECT_EQ(world.settings.newton.parametrization, newton.parametrization);
  EXPECT_EQ(world.settings.on_failure, integration.on_failure);
}

}  // namespace
}  // namespace tumble
