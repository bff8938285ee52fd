// `tumble sweep` with the local executor (the Slurm executor: tests/sweep/slurm_sweep_test.sh):
// the incline's stick/slip threshold found by a grid, samples that are seeded, resuming after
// Ctrl-C to byte-identical runs, bad SPECs, and the summary's plot.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "cli_helpers.hpp"

namespace {

using namespace tumble_cli_test;
using nlohmann::json;

const fs::path kScenes = fs::path(TUMBLE_SCENES_DIR);

class Sweep : public TemporaryRootTest {
 protected:
  Sweep() : TemporaryRootTest("tumble_sweep") {}
  Result cli(const std::vector<std::string>& args) {
    Process process = spawn_cli(args, root_, capture_, "run" + std::to_string(++runs_));
    return wait_cli(process, std::chrono::seconds(120));
  }
  fs::path spec(const std::string& name, const json& value) {
    const fs::path path = root_ / name;
    write_text(path, value.dump(2));
    return path;
  }
};

// Column name -> field of each row.
std::vector<std::map<std::string, std::string>> rows_of(const fs::path& file) {
  const Csv csv = read_csv(file);
  std::vector<std::map<std::string, std::string>> rows;
  for (const auto& fields : csv.rows) {
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < csv.columns.size() && c < fields.size(); ++c)
      row[csv.columns[c]] = fields[c];
    rows.push_back(row);
  }
  return rows;
}

TEST_F(Sweep, InclineGridFindsTheStickSlipThresholdAtTanTheta) {
  // scenes/incline_block.json: tan θ = 0.5, the slope's friction 0.51; a pair's coefficient is
  // sqrt(μ_block μ_slope), so 0.49 gives 0.4999 (slides) and 0.51 gives 0.51 (sticks).
  const fs::path path = spec(
      "incline.json",
      {{"scene", (kScenes / "incline_block.json").string()},
       {"grid", {{"materials.block.friction", {0.2, 0.49, 0.51}}, {"time_step", {0.01, 0.005}}}},
       {"run", {{"duration", 2.0}}}});
  const fs::path out = root_ / "incline";
  const Result r = cli({"sweep", path.string(), "-o", out.string(), "--jobs", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = rows_of(out / "summary.csv");
  ASSERT_EQ(rows.size(), 6u);
  const std::vector<std::string> header = read_csv(out / "summary.csv").columns;
  const std::vector<std::string> expected_start = {
      "task",  "materials.block.friction", "time_step",   "status",
      "steps", "nonconverged_steps",       "wall_seconds"};
  ASSERT_GE(header.size(), expected_start.size() + 3);
  EXPECT_TRUE(std::equal(expected_start.begin(), expected_start.end(), header.begin()));
  EXPECT_EQ(header[header.size() - 3], "block.x");
  // The block starts at rest on the slope: x0, z0 of the scene.
  const json scene = json::parse(read_text(kScenes / "incline_block.json"), nullptr, true, true);
  const double x0 = scene["bodies"][0]["position"][0], z0 = scene["bodies"][0]["position"][2];
  const double sin_t = 1 / std::sqrt(5.0), cos_t = 2 / std::sqrt(5.0), g = 9.81, t = 2.0;
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("status"), "completed");
    EXPECT_EQ(row.at("nonconverged_steps"), "0");
    const double mu = std::sqrt(std::stod(row.at("materials.block.friction")) * 0.51);
    const double moved =
        std::hypot(std::stod(row.at("block.x")) - x0, std::stod(row.at("block.z")) - z0);
    const double slide = 0.5 * g * (sin_t - mu * cos_t) * t * t;  // < 0: sticks
    std::printf("friction %s h %s: moved %.6g m (sliding closed form %.6g m)\n",
                row.at("materials.block.friction").c_str(), row.at("time_step").c_str(), moved,
                slide);
    const std::string& friction = row.at("materials.block.friction");
    if (friction == "0.2") {
      EXPECT_NEAR(moved, slide, 0.02 * slide);
    } else if (friction == "0.49") {
      EXPECT_GT(moved, 1e-3);  // slides
    } else {
      EXPECT_LT(moved, 1e-4);  // sticks
    }
  }
}

TEST_F(Sweep, SamplesAreSeededReproducibleAndWithinTheirLaws) {
  auto make = [&](int seed) {
    return spec("samples" + std::to_string(seed) + ".json",
                {{"scene", (kScenes / "tumbling_box.json").string()},
                 {"samples",
                  {{"count", 5},
                   {"seed", seed},
                   {"parameters",
                    {{"bodies[0].angular_velocity[1]", {{"uniform", {1, 5}}}},
                     {"bodies[0].mass", {{"log_uniform", {0.1, 10}}}},
                     {"integrator", {{"choice", {"implicit_euler", "trapezoidal"}}}}}}}},
                 {"run", {{"steps", 3}}}});
  };
  std::vector<std::string> tasks;
  for (const auto& [seed, name] :
       std::vector<std::pair<int, std::string>>{{7, "a"}, {7, "b"}, {8, "c"}}) {
    const Result r = cli({"sweep", make(seed).string(), "-o", (root_ / name).string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    tasks.push_back(read_text(root_ / name / "tasks.jsonl"));
  }
  EXPECT_EQ(tasks[0], tasks[1]);
  // Another seed, other samples: no sample of seed 8 is one of seed 7 (seed + s would shift).
  std::set<double> seven;
  for (const std::string& line : split_lines(tasks[0]))
    seven.insert(json::parse(line)["overrides"]["bodies[0].angular_velocity[1]"].get<double>());
  for (const std::string& line : split_lines(tasks[2]))
    EXPECT_EQ(
        seven.count(json::parse(line)["overrides"]["bodies[0].angular_velocity[1]"].get<double>()),
        0u);
  for (const std::string& line : split_lines(tasks[0])) {
    const json task = json::parse(line)["overrides"];
    const double w = task["bodies[0].angular_velocity[1]"], mass = task["bodies[0].mass"];
    EXPECT_GE(w, 1.0);
    EXPECT_LT(w, 5.0);
    EXPECT_GE(mass, 0.1);
    EXPECT_LT(mass, 10.0);
    EXPECT_TRUE(task["integrator"] == "implicit_euler" || task["integrator"] == "trapezoidal");
  }
  // Each task's run is tumble run with its overrides: its run.json settings hold them.
  const json run = json::parse(read_text(root_ / "a" / "runs" / "0003" / "run.json"));
  const json task3 = json::parse(split_lines(tasks[0])[3])["overrides"];
  EXPECT_EQ(run["settings"]["bodies"][0]["angular_velocity"][1],
            task3["bodies[0].angular_velocity[1]"]);
  EXPECT_EQ(run["settings"]["integrator"], task3["integrator"]);
}

TEST_F(Sweep, InterruptedSweepResumesToTheSameFiles) {
  const json value = {{"scene", (kScenes / "tumbling_box.json").string()},
                      {"grid", {{"bodies[0].angular_velocity[0]", {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}}}},
                      {"run", {{"steps", 3000}}}};
  const fs::path path = spec("resume.json", value);
  const fs::path whole = root_ / "whole", resumed = root_ / "resumed";
  Result r = cli({"sweep", path.string(), "-o", whole.string(), "--jobs", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Ctrl-C once the first task has completed.
  Process process = spawn_cli({"sweep", path.string(), "-o", resumed.string(), "--jobs", "1"},
                              root_, capture_, "interrupted");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (read_text(resumed / "runs" / "0000" / "run.json").find("\"completed\"") ==
             std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  kill(process.pid, SIGINT);
  r = wait_cli(process, std::chrono::seconds(60));
  EXPECT_EQ(r.exit_code, 130) << r.err;
  const auto partial = rows_of(resumed / "summary.csv");
  ASSERT_EQ(partial.size(), 6u);
  EXPECT_EQ(partial[0].at("status"), "completed");
  EXPECT_NE(partial[5].at("status"), "completed");
  r = cli({"sweep", path.string(), "-o", resumed.string(), "--jobs", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("already completed"), std::string::npos) << r.err;
  for (const char* id : {"0000", "0001", "0002", "0003", "0004", "0005"})
    EXPECT_EQ(read_text(whole / "runs" / id / "trajectory.csv"),
              read_text(resumed / "runs" / id / "trajectory.csv"))
        << id;
  auto without_wall = [](std::vector<std::map<std::string, std::string>> rows) {
    for (auto& row : rows) row.erase("wall_seconds");
    return rows;
  };
  EXPECT_EQ(without_wall(rows_of(whole / "summary.csv")),
            without_wall(rows_of(resumed / "summary.csv")));
  // The same command once more runs nothing and leaves the summary as it was.
  const std::string before = read_text(resumed / "summary.csv");
  r = cli({"sweep", path.string(), "-o", resumed.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_text(resumed / "summary.csv"), before);
  // Another SPEC into the same DIR is refused.
  json other = value;
  other["run"]["steps"] = 10;
  r = cli({"sweep", spec("other.json", other).string(), "-o", resumed.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("holds another sweep"), std::string::npos) << r.err;
}

TEST_F(Sweep, BadSpecsExitTwoNamingTheJsonPath) {
  const std::string box = (kScenes / "tumbling_box.json").string();
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"scene", box}, {"gird", json::object()}}, "gird: unknown key"},
      {{{"grid", {{"time_step", {0.01}}}}}, "scene: expected the scene file's path"},
      {{{"scene", box}, {"grid", {{"time_step", 0.01}}}},
       "grid.time_step: expected a non-empty array"},
      {{{"scene", box}, {"samples", {{"count", 0}, {"parameters", json::object()}}}},
       "samples.count: expected an integer"},
      {{{"scene", box},
        {"samples", {{"count", 2}, {"parameters", {{"time_step", {{"uniform", {2, 1}}}}}}}}},
       "samples.parameters.time_step.uniform: expected finite low < high"},
      {{{"scene", box},
        {"samples", {{"count", 2}, {"parameters", {{"time_step", {{"normal", {0, 1}}}}}}}}},
       "unknown law"},
      {{{"scene", box}, {"run", {{"steps", 5}, {"duration", 1}}}},
       "run: expected steps or duration"},
      {{{"scene", box}, {"grid", {{"bodies[0].mass", {1, -2}}}}}, "task 1 {\"bodies[0].mass\":-2}"},
      {{{"scene", box}, {"grid", {{"solver.tolerence", {1e-9}}}}}, "solver.tolerence"},
  };
  int n = 0;
  for (const auto& [value, fragment] : cases) {
    const fs::path path = spec("bad" + std::to_string(++n) + ".json", value);
    const fs::path out = root_ / ("bad" + std::to_string(n));
    const Result r = cli({"sweep", path.string(), "-o", out.string()});
    EXPECT_EQ(r.exit_code, 2) << value.dump() << "\n" << r.err;
    EXPECT_NE(r.err.find(path.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in\n"
                                                       << r.err;
    EXPECT_FALSE(fs::exists(out / "runs")) << "a bad SPEC ran tasks";
  }
  const Result missing =
      cli({"sweep", (root_ / "none.json").string(), "-o", (root_ / "x").string()});
  EXPECT_EQ(missing.exit_code, 2);
}

TEST_F(Sweep, AFailedTaskIsListedWithItsLogAndExitsThree) {
  // One Newton iteration cannot converge on the pendulum (a joint and gravity; the tumbling box,
  // free and without gravity, is solved at its inertial prediction, where Newton starts): under
  // on_failure "stop" that run fails at step 1.
  const fs::path path = spec("failing.json", {{"scene", (kScenes / "pendulum.json").string()},
                                              {"grid", {{"solver.max_iterations", {50, 1}}}},
                                              {"run", {{"steps", 20}}}});
  const fs::path out = root_ / "failing";
  const Result r = cli({"sweep", path.string(), "-o", out.string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  const auto rows = rows_of(out / "summary.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("status"), "completed");
  EXPECT_EQ(rows[1].at("status"), "failed");
  EXPECT_EQ(rows[1].at("steps"), "1");
  const fs::path log = out / "logs" / "0001.log";
  EXPECT_NE(r.err.find("task 1 {\"solver.max_iterations\":1}: failed (log: " + log.string() + ")"),
            std::string::npos)
      << r.err;
  EXPECT_NE(read_text(log).find("did not converge"), std::string::npos);
}

TEST_F(Sweep, PlotDrawsOneSummaryColumnAgainstAnother) {
  const fs::path path = spec("plot.json", {{"scene", (kScenes / "tumbling_box.json").string()},
                                           {"grid", {{"time_step", {0.002, 0.001}}}},
                                           {"run", {{"duration", 0.05}}}});
  const fs::path out = root_ / "plot";
  ASSERT_EQ(cli({"sweep", path.string(), "-o", out.string()}).exit_code, 0);
  Result r = cli({"sweep", "--plot", out.string(), "time_step", "relative_drift"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path image = out / "relative_drift_vs_time_step.png";
  ASSERT_TRUE(fs::exists(image));
  EXPECT_EQ(read_text(image).substr(1, 3), "PNG");
  r = cli({"sweep", "--plot", out.string(), "time_step", "no_such_column"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no column \"no_such_column\""), std::string::npos) << r.err;
}

}  // namespace
