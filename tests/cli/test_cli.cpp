// End-to-end tests of the `tumble` command (TUMBLE_CLI_PATH): exit codes, messages, the files a
// run writes (trajectory.csv, energy.csv, run.json), the command-line overrides, signals and the
// solver.on_failure policy. Every test spawns the executable in a fresh temporary directory.
//
// The bad-scene corpus (tests/data/bad_scenes/*.json) is one parameterized test per file: each
// file starts with `// expect: FRAGMENT` lines, the fragments its one-line error must contain.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "cli_helpers.hpp"

namespace {

using namespace tumble_cli_test;
using nlohmann::json;

const fs::path kCliData = fs::path(TUMBLE_TEST_DATA_DIR) / "cli";
const fs::path kBadScenes = fs::path(TUMBLE_TEST_DATA_DIR) / "bad_scenes";

const std::string kTrajectoryHeader = "step,time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz";
const std::vector<std::string> kEnergyColumns = {"step",
                                                 "time",
                                                 "kinetic",
                                                 "potential",
                                                 "total",
                                                 "px",
                                                 "py",
                                                 "pz",
                                                 "Lx",
                                                 "Ly",
                                                 "Lz",
                                                 "newton_iterations",
                                                 "gradient_norm",
                                                 "line_search_steps",
                                                 "step_seconds"};

std::string scene(const std::string& name) {
  return (kCliData / name).string();
}

// Each test gets root/work (the CLI's working directory, where a default "out/" would appear)
// and root/capture (stdout/stderr of the spawned processes).
class Cli : public TemporaryRootTest {
 protected:
  Cli() : TemporaryRootTest("tumble_cli") {}
  void SetUp() override {
    TemporaryRootTest::SetUp();
    work_ = root_ / "work";
    fs::create_directories(work_);
  }

  Process start(const std::vector<std::string>& args) {
    return spawn_cli(args, work_, capture_, "run" + std::to_string(++runs_));
  }
  Result cli(const std::vector<std::string>& args) {
    Process process = start(args);
    return wait_cli(process);
  }
  // `tumble run SCENE -o work/OUT EXTRA...`; expects exit 0 and returns the output directory.
  fs::path run_ok(const std::string& scene_path, const std::string& out,
                  const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {"run", scene_path, "-o", (work_ / out).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const Result r = cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return work_ / out;
  }
  bool work_is_empty() const { return fs::is_empty(work_); }

  fs::path work_;
};

json read_json(const fs::path& path) {
  const std::string text = read_text(path);
  json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(value.is_discarded()) << path << " is not valid JSON:\n" << text;
  return value;
}

size_t count_lines(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

// Every row has the header's number of fields, and every field except those named in `text`
// is a finite number (integers in `integers`).
void expect_well_formed(const Csv& csv, const std::string& name, const std::set<std::string>& text,
                        const std::set<std::string>& integers) {
  EXPECT_TRUE(csv.complete) << name << " does not end with a newline";
  for (size_t r = 0; r < csv.rows.size(); ++r) {
    const std::vector<std::string>& row = csv.rows[r];
    ASSERT_EQ(row.size(), csv.columns.size())
        << name << " row " << r + 1 << " has " << row.size() << " fields";
    for (size_t c = 0; c < row.size(); ++c) {
      if (text.count(csv.columns[c]) != 0) {
        EXPECT_FALSE(row[c].empty()) << name << " row " << r + 1 << " " << csv.columns[c];
      } else if (integers.count(csv.columns[c]) != 0) {
        EXPECT_TRUE(parse_integer(row[c]).has_value())
            << name << " row " << r + 1 << " " << csv.columns[c] << " = '" << row[c] << "'";
      } else {
        EXPECT_TRUE(parse_number(row[c]).has_value())
            << name << " row " << r + 1 << " " << csv.columns[c] << " = '" << row[c] << "'";
      }
    }
  }
}

void expect_well_formed_output(const fs::path& dir) {
  const Csv trajectory = read_csv(dir / "trajectory.csv");
  EXPECT_EQ(trajectory.header, kTrajectoryHeader);
  expect_well_formed(trajectory, "trajectory.csv", {"body"}, {"step"});
  const Csv energy = read_csv(dir / "energy.csv");
  expect_well_formed(energy, "energy.csv", {}, {"step", "newton_iterations", "line_search_steps"});
}

double number_at(const Csv& csv, size_t row, const std::string& column) {
  const auto value = parse_number(csv.rows.at(row).at(column_index(csv, column)));
  EXPECT_TRUE(value.has_value());
  return value.value_or(std::nan(""));
}

// The distinct values of the step column, in file order.
std::vector<long> steps_of(const Csv& csv) {
  std::vector<long> steps;
  const size_t column = column_index(csv, "step");
  for (const auto& row : csv.rows) {
    const long step = parse_integer(row.at(column)).value_or(-1);
    if (steps.empty() || steps.back() != step) steps.push_back(step);
  }
  return steps;
}

// The line without its field number `column` (0-based).
std::string drop_field(const std::string& line, size_t column) {
  std::vector<std::string> fields = split_fields(line);
  if (column < fields.size()) fields.erase(fields.begin() + static_cast<std::ptrdiff_t>(column));
  std::string joined;
  for (size_t i = 0; i < fields.size(); ++i) joined += (i == 0 ? "" : ",") + fields[i];
  return joined;
}

// ---- --version, --help, usage errors -------------------------------------------------------

TEST_F(Cli, VersionPrintsTheVersionAndExitsZero) {
  const Result r = cli({"--version"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(std::string("tumble ") + TUMBLE_VERSION), std::string::npos) << r.out;
}

TEST_F(Cli, HelpListsTheSubcommandsAndExitsZero) {
  const Result r = cli({"--help"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("run"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("check"), std::string::npos) << r.out;
  const Result run_help = cli({"run", "--help"});
  EXPECT_EQ(run_help.exit_code, 0) << run_help.err;
  for (const char* option : {"--output", "--steps", "--duration", "--dt", "--set"})
    EXPECT_NE(run_help.out.find(option), std::string::npos) << option << " in\n" << run_help.out;
  EXPECT_TRUE(work_is_empty());
}

TEST_F(Cli, UsageErrorsExitTwo) {
  const std::string ball = scene("free_ball.json");
  const std::vector<std::vector<std::string>> cases = {
      {},
      {"frobnicate"},
      {"run"},
      {"check"},
      {"run", ball, "--steps", "3", "--duration", "1"},
      {"run", ball, "--steps", "three"},
      {"run", ball, "--no-such-option"},
  };
  for (const auto& args : cases) {
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    const Result r = cli(args);
    EXPECT_EQ(r.exit_code, 2) << joined << "\n" << r.out << r.err;
  }
  EXPECT_TRUE(work_is_empty());
}

// ---- the bad-scene corpus ------------------------------------------------------------------

std::vector<std::string> bad_scene_files() {
  std::vector<std::string> files;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(kBadScenes, error))
    if (entry.path().extension() == ".json") files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  return files;
}

// The `// expect: ` lines at the top of a corpus file.
std::vector<std::string> expected_fragments(const fs::path& file) {
  std::vector<std::string> fragments;
  const std::string prefix = "// expect: ";
  for (const std::string& line : split_lines(read_text(file))) {
    if (line.rfind(prefix, 0) != 0) break;
    fragments.push_back(line.substr(prefix.size()));
  }
  return fragments;
}

TEST(BadSceneCorpus, HasAtLeast25FilesEachWithAnExpectation) {
  const std::vector<std::string> files = bad_scene_files();
  EXPECT_GE(files.size(), 25u);
  for (const std::string& file : files)
    EXPECT_FALSE(expected_fragments(kBadScenes / file).empty())
        << file << ": the first line must be // expect: FRAGMENT";
}

class BadScene : public Cli, public ::testing::WithParamInterface<std::string> {
 protected:
  // One line on stderr, "tumble: FILE: ..." with every fragment; nothing on stdout.
  void expect_one_line_error(const Result& r, const std::string& file,
                             const std::vector<std::string>& fragments) {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(count_lines(r.err), 1u) << r.err;
    EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << r.err;
    EXPECT_EQ(r.err.rfind("tumble: " + file + ": ", 0), 0u) << r.err;
    for (const std::string& fragment : fragments)
      EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in\n"
                                                         << r.err;
  }
};

TEST_P(BadScene, IsRejectedByCheckAndRunWithoutOutput) {
  const fs::path file = kBadScenes / GetParam();
  const std::vector<std::string> fragments = expected_fragments(file);
  ASSERT_FALSE(fragments.empty()) << file << " has no // expect: line";

  expect_one_line_error(cli({"check", file.string()}), file.string(), fragments);

  const fs::path out = root_ / "x";
  expect_one_line_error(cli({"run", file.string(), "-o", out.string()}), file.string(), fragments);
  EXPECT_FALSE(fs::exists(out)) << "tumble run created " << out << " for a bad scene";
  EXPECT_TRUE(work_is_empty()) << "tumble run wrote into its working directory";
}

// The test name of a corpus file: its stem, with anything but letters and digits as '_'.
std::string corpus_test_name(const ::testing::TestParamInfo<std::string>& param) {
  std::string name = fs::path(param.param).stem().string();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadScene, ::testing::ValuesIn(bad_scene_files()),
                         corpus_test_name);

TEST_F(Cli, MissingOrUnreadableSceneExitsTwo) {
  const std::string missing = (root_ / "no_such_scene.json").string();
  for (const char* command : {"check", "run"}) {
    std::vector<std::string> args = {command, missing};
    if (std::string(command) == "run") args.insert(args.end(), {"-o", (root_ / "x").string()});
    const Result r = cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(r.err, "tumble: " + missing + ": cannot read the file (No such file or directory)\n");
  }
  const Result directory = cli({"check", root_.string()});
  EXPECT_EQ(directory.exit_code, 2) << directory.err;
  EXPECT_NE(directory.err.find(root_.string() + ": cannot read the file"), std::string::npos)
      << directory.err;
  EXPECT_FALSE(fs::exists(root_ / "x"));
  EXPECT_TRUE(work_is_empty());
}

TEST_F(Cli, UnwritableOutputDirectoryExitsOne) {
  write_text(root_ / "plain_file", "not a directory\n");
  const Result r =
      cli({"run", scene("free_ball.json"), "-o", (root_ / "plain_file" / "out").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(count_lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("cannot create"), std::string::npos) << r.err;
}

// ---- tumble run: files, headers, row counts -------------------------------------------------

TEST_F(Cli, RunWritesTrajectoryAndEnergyWithDocumentedHeadersAndRows) {
  const fs::path out = run_ok(scene("three_bodies.json"), "out");  // 3 bodies, 10 steps
  expect_well_formed_output(out);

  const Csv trajectory = read_csv(out / "trajectory.csv");
  EXPECT_EQ(trajectory.header, kTrajectoryHeader);
  ASSERT_EQ(trajectory.rows.size(), 3u * 11u);
  const std::vector<std::string> names = {"ground", "ball", "crate"};
  for (size_t r = 0; r < trajectory.rows.size(); ++r) {
    EXPECT_EQ(trajectory.rows[r][0], std::to_string(r / 3));
    EXPECT_EQ(trajectory.rows[r][2], names[r % 3]);
  }

  const Csv energy = read_csv(out / "energy.csv");
  EXPECT_EQ(energy.header.rfind("step,time,kinetic,potential,total", 0), 0u) << energy.header;
  for (const std::string& column : kEnergyColumns)
    EXPECT_NE(std::find(energy.columns.begin(), energy.columns.end(), column), energy.columns.end())
        << column << " missing from " << energy.header;
  ASSERT_EQ(energy.rows.size(), 11u);
  for (size_t r = 0; r < energy.rows.size(); ++r) {
    EXPECT_EQ(energy.rows[r][0], std::to_string(r));
    EXPECT_NEAR(number_at(energy, r, "time"), 0.01 * static_cast<double>(r), 1e-12);
  }
  // Step 0 is the initial state: no Newton iterations yet; every later step iterates.
  EXPECT_EQ(energy.rows[0][column_index(energy, "newton_iterations")], "0");
  for (size_t r = 1; r < energy.rows.size(); ++r)
    EXPECT_GE(number_at(energy, r, "newton_iterations"), 1.0);
  // The fixed ground does not move; the crate starts at its scene position.
  EXPECT_EQ(trajectory.rows[30][3] + "," + trajectory.rows[30][4] + "," + trajectory.rows[30][5],
            "0,0,0");
  EXPECT_EQ(trajectory.rows[2][3], "3");
}

TEST_F(Cli, OutputEveryWritesEveryNthStepAndTheLast) {
  const std::string three = scene("three_bodies.json");  // 10 steps
  const std::vector<std::pair<std::string, std::vector<long>>> cases = {
      {"3", {0, 3, 6, 9, 10}},
      {"5", {0, 5, 10}},
      {"20", {0, 10}},
      {"1", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}}};
  for (const auto& [every, expected] : cases) {
    const fs::path out = run_ok(three, "every" + every, {"--set", "output.every=" + every});
    const Csv trajectory = read_csv(out / "trajectory.csv");
    EXPECT_EQ(steps_of(trajectory), expected) << "output.every = " << every;
    EXPECT_EQ(trajectory.rows.size(), 3 * expected.size()) << "output.every = " << every;
    EXPECT_EQ(read_csv(out / "energy.csv").rows.size(), 11u) << "output.every = " << every;
    EXPECT_EQ(read_json(out / "run.json")["settings"]["output"]["every"], std::stol(every));
  }
}

// output.forces: contacts.csv and joints.csv with their documented headers, at the output steps
// of trajectory.csv, with body names ("world" for the ground) and joint indices; without the
// key, neither file. (Their values are checked by equilibrium in tests/sim/test_forces.cpp.)
TEST_F(Cli, OutputForcesWritesContactsAndJointsAtTheOutputSteps) {
  const fs::path scene_file = root_ / "swing.json";
  write_text(scene_file, R"({
    "time_step": 0.01, "steps": 10, "output": {"every": 5, "forces": true},
    "ground": {"height": 0},
    "bodies": [
      {"name": "crate", "shape": {"type": "box", "size": [0.2, 0.2, 0.2]}, "mass": 2,
       "position": [0, 0, 0.1002]},
      {"name": "bob", "shape": {"type": "sphere", "radius": 0.05}, "mass": 1,
       "position": [2, 0, 1]}],
    "joints": [{"type": "ball", "body_a": "world", "point_a": [2, 0, 1.5], "body_b": "bob"}]})");
  const fs::path out = run_ok(scene_file.string(), "forces");
  const Csv contacts = read_csv(out / "contacts.csv");
  EXPECT_EQ(contacts.header, "step,time,body_a,body_b,px,py,pz,nx,ny,nz,gap,normal_force,fx,fy,fz");
  ASSERT_EQ(contacts.rows.size(), 3u * 4u) << "four corners at steps 0, 5, 10";
  for (size_t r = 0; r < contacts.rows.size(); ++r) {
    EXPECT_EQ(contacts.rows[r][0], std::to_string(5 * (r / 4)));
    EXPECT_EQ(contacts.rows[r][2] + "-" + contacts.rows[r][3], "crate-world");
    EXPECT_NEAR(number_at(contacts, r, "nz"), 1.0, 1e-12);
    EXPECT_GT(number_at(contacts, r, "normal_force"), 0.0);
  }
  const Csv joints = read_csv(out / "joints.csv");
  EXPECT_EQ(joints.header, "step,time,joint,fx,fy,fz,tx,ty,tz");
  ASSERT_EQ(joints.rows.size(), 3u);
  for (size_t r = 0; r < joints.rows.size(); ++r) {
    EXPECT_EQ(joints.rows[r][0], std::to_string(5 * r));
    EXPECT_EQ(joints.rows[r][2], "0");
  }
  EXPECT_EQ(read_json(out / "run.json")["settings"]["output"]["forces"], true);

  const fs::path plain = run_ok(scene_file.string(), "plain", {"--set", "output.forces=false"});
  EXPECT_FALSE(fs::exists(plain / "contacts.csv"));
  EXPECT_FALSE(fs::exists(plain / "joints.csv"));
}

// run.json's settings load again to the same scene, also for joints given by `axis` and
// `initial` (neither a frame_a default is filled in beside axis, nor the placed positions written
// beside initial): the second run's trajectory is the first's, byte for byte.
TEST_F(Cli, RunJsonSettingsOfAJointedSceneLoadAgainToTheSameRun) {
  const fs::path first_scene = root_ / "arm.json";
  write_text(first_scene, R"({"time_step": 0.01, "steps": 5,
    "bodies": [
      {"name": "l1", "shape": {"type": "box", "size": [0.3, 0.05, 0.05]}, "mass": 1, "position": [0.15, 0, 0]},
      {"name": "l2", "shape": {"type": "box", "size": [0.3, 0.05, 0.05]}, "mass": 2, "position": [0.45, 0, 0]}],
    "joints": [
      {"type": "hinge", "body_a": "world", "body_b": "l1", "axis": [0, 1, 0], "initial": 0.5},
      {"type": "hinge", "body_a": "l1", "point_a": [0.15, 0, 0], "body_b": "l2", "axis": [0, 1, 0],
       "initial": -0.7}]})");
  const fs::path first = run_ok(first_scene.string(), "first");
  const fs::path second_scene = root_ / "again.json";
  write_text(second_scene, read_json(first / "run.json")["settings"].dump());
  const fs::path second = run_ok(second_scene.string(), "second");
  EXPECT_EQ(read_text(first / "trajectory.csv"), read_text(second / "trajectory.csv"));
}

TEST_F(Cli, RunJsonRecordsTheSettingsInForceWithDefaults) {
  const std::string path = scene("three_bodies.json");
  const fs::path out = run_ok(path, "out");
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["status"], "completed");
  EXPECT_EQ(run["scene"], path);
  EXPECT_EQ(run["version"], TUMBLE_VERSION);
  EXPECT_FALSE(fs::exists(out / "run.json.tmp"));

  const json& s = run["settings"];
  EXPECT_EQ(s["time_step"], 0.01);
  EXPECT_EQ(s["steps"], 10);
  EXPECT_FALSE(s.contains("duration"));
  EXPECT_EQ(s["description"], "three bodies: ground, ball on a spring, crate");
  EXPECT_EQ(s["gravity"], json::parse("[0, 0, -9.81]"));
  EXPECT_EQ(s["integrator"], "bdf2");
  EXPECT_EQ(s["output"]["every"], 1);
  const json& solver = s["solver"];
  EXPECT_EQ(solver["parametrization"], "recentered");
  EXPECT_EQ(solver["tolerance"], 1e-9);
  EXPECT_EQ(solver["max_iterations"], 100);
  EXPECT_EQ(solver["on_failure"], "stop");
  EXPECT_EQ(solver["rotation_bound"], 0.5 * std::numbers::pi);
  EXPECT_EQ(solver["max_step_splits"], 4);
  ASSERT_TRUE(solver["length_scale"].is_number());
  EXPECT_GT(solver["length_scale"].get<double>(), 0.0);

  const json& bodies = s["bodies"];
  ASSERT_EQ(bodies.size(), 3u);
  EXPECT_EQ(bodies[0]["density"], 1000.0);  // default density
  EXPECT_EQ(bodies[0]["fixed"], true);
  EXPECT_EQ(bodies[1]["mass"], 2.5);
  EXPECT_FALSE(bodies[1].contains("density"));
  EXPECT_EQ(bodies[1]["fixed"], false);
  EXPECT_EQ(bodies[1]["velocity"], json::parse("[0, 0, 0]"));
  EXPECT_EQ(bodies[1]["angular_velocity"], json::parse("[0, 0, 0]"));
  EXPECT_EQ(bodies[2]["position"], json::parse("[3, 0, 0]"));

  const json& spring = s["springs"].at(0);
  EXPECT_EQ(spring["point_a"], json::parse("[0, 0, 0]"));
  EXPECT_EQ(spring["damping"], 0.0);
  ASSERT_TRUE(spring["rest_length"].is_number());  // default: the initial length
  EXPECT_NEAR(spring["rest_length"].get<double>(), 0.95, 1e-12);
  const json& force = s["forces"].at(0);
  EXPECT_EQ(force["point"], json::parse("[0, 0, 0]"));  // default: the centre of mass

  const json& totals = run["totals"];
  EXPECT_EQ(totals["steps"], 10);
  EXPECT_EQ(totals["nonconverged_steps"], 0);
  EXPECT_GE(totals["newton_iterations"].get<long>(), 10);
  EXPECT_EQ(totals["friction_lag_capped_steps"], 0);  // no friction in this scene
  EXPECT_EQ(totals["split_steps"], 0);
  EXPECT_EQ(totals["euler_fallback_steps"], 0);
  EXPECT_EQ(totals["restitution_impacts"], 0);    // no restitution in this scene
  EXPECT_EQ(totals["landing_restart_steps"], 0);  // no friction in this scene
  for (const char* key : {"line_search_steps", "symbolic_analyses", "wall_seconds"})
    EXPECT_TRUE(totals.contains(key)) << key;
}

TEST_F(Cli, TrajectoryDescribesTheShapeOriginAndWorldAngularVelocity) {
  // The mesh's centre of mass is at c = (1, 2, 3) in its shape frame. The scene gives the shape
  // origin at (0.5, 0, 0) with velocity 0 and angular velocity (0, 0, 2) (world frame), so the
  // centre of mass starts at (1.5, 2, 3) with velocity w x c = (-4, 2, 0) and, without forces,
  // keeps it; the rows report the shape origin and its velocity.
  const fs::path out = run_ok(scene("offset_mesh.json"), "out");
  const Csv t = read_csv(out / "trajectory.csv");
  ASSERT_EQ(t.rows.size(), 6u);
  EXPECT_EQ(t.rows[0][3] + "," + t.rows[0][4] + "," + t.rows[0][5], "0.5,0,0");
  EXPECT_EQ(t.rows[0][6] + "," + t.rows[0][7] + "," + t.rows[0][8] + "," + t.rows[0][9], "1,0,0,0");
  EXPECT_EQ(t.rows[0][10] + "," + t.rows[0][11] + "," + t.rows[0][12], "0,0,0");
  EXPECT_EQ(t.rows[0][13] + "," + t.rows[0][14] + "," + t.rows[0][15], "0,0,2");
  const Eigen::Vector3d c(1, 2, 3);
  const Eigen::Vector3d com0(1.5, 2, 3);
  const Eigen::Vector3d com_velocity(-4, 2, 0);
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const double time = number_at(t, r, "time");
    const Eigen::Vector3d origin(number_at(t, r, "x"), number_at(t, r, "y"), number_at(t, r, "z"));
    const Eigen::Quaterniond q(number_at(t, r, "qw"), number_at(t, r, "qx"), number_at(t, r, "qy"),
                               number_at(t, r, "qz"));
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_GE(q.w(), 0.0);
    const Eigen::Vector3d v(number_at(t, r, "vx"), number_at(t, r, "vy"), number_at(t, r, "vz"));
    const Eigen::Vector3d w(number_at(t, r, "wx"), number_at(t, r, "wy"), number_at(t, r, "wz"));
    const Eigen::Vector3d offset = q.toRotationMatrix() * c;
    EXPECT_LT((origin + offset - (com0 + time * com_velocity)).norm(), 1e-9) << "row " << r;
    EXPECT_LT((v + w.cross(offset) - com_velocity).norm(), 1e-9) << "row " << r;
    EXPECT_LT(w.head<2>().norm(), 1e-9) << "row " << r;  // still about z
  }
  EXPECT_GT(number_at(t, 5, "qz"), 0.01);  // it did rotate (about +z)
}

// The quaternion's sign is canonical (qw >= 0, docs/scenes.md) also past half a turn: a ball
// spinning about +z at 20 rad/s turns by more than π within 30 steps of 0.01 s, where the
// quaternion (cos θ/2, sin θ/2 ẑ) would have qw < 0; its canonical form has qz < 0 there.
TEST_F(Cli, TrajectoryQuaternionKeepsQwNonNegativePastHalfATurn) {
  const fs::path out = run_ok(scene("free_ball.json"), "out",
                              {"--steps", "30", "--set", "bodies[0].angular_velocity=[0,0,20]"});
  const Csv t = read_csv(out / "trajectory.csv");
  ASSERT_EQ(t.rows.size(), 31u);
  bool past_half_turn = false;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const Eigen::Quaterniond q(number_at(t, r, "qw"), number_at(t, r, "qx"), number_at(t, r, "qy"),
                               number_at(t, r, "qz"));
    EXPECT_NEAR(q.norm(), 1.0, 1e-12) << "row " << r;
    EXPECT_GE(q.w(), 0.0) << "row " << r;
    past_half_turn = past_half_turn || q.z() < -0.1;
  }
  EXPECT_TRUE(past_half_turn);
}

TEST_F(Cli, TwoRunsGiveIdenticalOutputExceptStepSeconds) {
  const fs::path a = run_ok(scene("three_bodies.json"), "a");
  const fs::path b = run_ok(scene("three_bodies.json"), "b");
  const std::string trajectory = read_text(a / "trajectory.csv");
  EXPECT_GT(trajectory.size(), 100u);
  EXPECT_EQ(trajectory, read_text(b / "trajectory.csv"));
  const std::vector<std::string> ea = split_lines(read_text(a / "energy.csv"));
  const std::vector<std::string> eb = split_lines(read_text(b / "energy.csv"));
  ASSERT_EQ(ea.size(), eb.size());
  ASSERT_EQ(ea.size(), 12u);
  EXPECT_EQ(ea[0], eb[0]);
  const size_t seconds = column_index(read_csv(a / "energy.csv"), "step_seconds");
  for (size_t i = 1; i < ea.size(); ++i)
    EXPECT_EQ(drop_field(ea[i], seconds), drop_field(eb[i], seconds))
        << "energy.csv line " << i + 1;
}

// --threads (include/tumble/threads.hpp): the parallel loops write one result per item and
// combine them in item order, so the trajectory is the same bytes for any thread count. The
// scene is generated (seed 11): 529 boxes of random sizes, densities, yaws and spins resting
// just above the ground, each with a ball on it, so that every parallel path runs with more than
// kMinParallelItems items (bodies near the ground, body pairs, barrier pairs, friction terms) and
// sliding, sticking and prox steps all occur.
TEST_F(Cli, ThreadCountDoesNotChangeTheTrajectory) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> edge(0.05, 0.15), density(300.0, 3000.0),
      yaw(0.0, 2.0 * std::numbers::pi), spin(-2.0, 2.0);
  json bodies = json::array();
  constexpr double kBall = 0.02;  // m
  for (int i = 0; i < 23; ++i)
    for (int j = 0; j < 23; ++j) {
      const double size[3] = {edge(rng), edge(rng), edge(rng)};
      const json velocity = {0.5 * spin(rng), 0.5 * spin(rng), 0.0};
      bodies.push_back({{"name", "box" + std::to_string(bodies.size())},
                        {"shape", {{"type", "box"}, {"size", {size[0], size[1], size[2]}}}},
                        {"density", density(rng)},
                        {"position", {0.25 * i, 0.25 * j, 0.5 * size[2] + 5e-4}},
                        {"orientation", {{"axis", {0, 0, 1}}, {"angle", yaw(rng)}}},
                        {"velocity", velocity},
                        {"angular_velocity", {0.0, 0.0, spin(rng)}}});
      bodies.push_back({{"name", "ball" + std::to_string(bodies.size())},
                        {"shape", {{"type", "sphere"}, {"radius", kBall}}},
                        {"density", density(rng)},
                        {"position", {0.25 * i, 0.25 * j, size[2] + kBall + 1e-3}},
                        {"velocity", velocity}});
    }
  const json pile = {{"time_step", 1.0 / 60.0},
                     {"steps", 2},
                     {"integrator", "implicit_euler"},
                     {"ground", {{"height", 0.0}}},
                     {"bodies", bodies}};
  const fs::path path = root_ / "resting_boxes.json";
  write_text(path, pile.dump());
  const fs::path one = run_ok(path.string(), "one", {"--threads", "1"});
  const fs::path two = run_ok(path.string(), "two", {"--threads", "2"});
  const std::string trajectory = read_text(one / "trajectory.csv");
  EXPECT_EQ(count_lines(trajectory), 1u + 3u * 2u * 529u);
  EXPECT_EQ(trajectory, read_text(two / "trajectory.csv"));
  EXPECT_EQ(read_json(one / "run.json")["totals"]["threads"], 1);
  EXPECT_EQ(read_json(two / "run.json")["totals"]["threads"], 2);
  EXPECT_EQ(read_json(one / "run.json")["totals"]["nonconverged_steps"], 0);
  const Result bad = cli({"run", path.string(), "-o", (work_ / "bad").string(), "--threads", "0"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--threads"), std::string::npos) << bad.err;
}

// ---- overrides: --steps, --duration, --dt, --set --------------------------------------------

TEST_F(Cli, StepsOverridesTheScene) {
  const fs::path out = run_ok(scene("three_bodies.json"), "out", {"--steps", "4"});
  EXPECT_EQ(read_csv(out / "energy.csv").rows.size(), 5u);
  EXPECT_EQ(read_csv(out / "trajectory.csv").rows.size(), 3u * 5u);
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["settings"]["steps"], 4);
  EXPECT_EQ(run["totals"]["steps"], 4);

  const fs::path zero = run_ok(scene("three_bodies.json"), "zero", {"--steps", "0"});
  EXPECT_EQ(read_csv(zero / "energy.csv").rows.size(), 1u);
  EXPECT_EQ(read_csv(zero / "trajectory.csv").rows.size(), 3u);
}

TEST_F(Cli, DurationIsRoundedUpToWholeStepsUnlessWithinRoundingOfOne) {
  // steps = duration / time_step, rounded up, except that a ratio within 1e-9 (relative) of an
  // integer gives that integer: 0.07 / 0.01 = 7.000000000000001 is 7 steps, not 8.
  const std::vector<std::tuple<std::string, std::string, size_t>> cases = {
      {"0.05", "0.01", 5}, {"0.051", "0.01", 6}, {"0.049", "0.01", 5}, {"0.07", "0.01", 7},
      {"0.3", "0.1", 3},   {"0", "0.01", 0},     {"0.001", "0.01", 1}};
  int i = 0;
  for (const auto& [duration, dt, steps] : cases) {
    const fs::path out = run_ok(scene("free_ball.json"), "d" + std::to_string(++i),
                                {"--duration", duration, "--dt", dt});
    EXPECT_EQ(read_csv(out / "energy.csv").rows.size(), steps + 1)
        << "--duration " << duration << " --dt " << dt;
    const json run = read_json(out / "run.json");
    EXPECT_EQ(run["settings"]["duration"], std::stod(duration));
    EXPECT_FALSE(run["settings"].contains("steps"));  // --duration replaces the scene's steps
    EXPECT_EQ(run["totals"]["steps"], steps);
  }
}

TEST_F(Cli, DtAndSetTimeStepChangeTheTimeStep) {
  for (const auto& extra :
       std::vector<std::vector<std::string>>{{"--dt", "0.005"}, {"--set", "time_step=0.005"}}) {
    const fs::path out = run_ok(scene("free_ball.json"), "out_" + extra[0].substr(2), extra);
    const Csv energy = read_csv(out / "energy.csv");
    ASSERT_EQ(energy.rows.size(), 11u) << extra[0];  // the scene's 10 steps
    for (size_t r = 0; r < energy.rows.size(); ++r)
      EXPECT_NEAR(number_at(energy, r, "time"), 0.005 * static_cast<double>(r), 1e-12) << extra[0];
    EXPECT_EQ(read_json(out / "run.json")["settings"]["time_step"], 0.005) << extra[0];
  }
}

TEST_F(Cli, SetVelocityChangesTheOutput) {
  const fs::path rest = run_ok(scene("free_ball.json"), "rest");
  const fs::path moving =
      run_ok(scene("free_ball.json"), "moving", {"--set", "bodies[0].velocity=[1,0,0]"});
  const Csv a = read_csv(rest / "trajectory.csv");
  const Csv b = read_csv(moving / "trajectory.csv");
  ASSERT_EQ(a.rows.size(), 11u);
  ASSERT_EQ(b.rows.size(), 11u);
  EXPECT_EQ(number_at(a, 10, "x"), 0.0);
  EXPECT_NEAR(number_at(b, 10, "x"), 0.1, 1e-12);  // no force: x = v t
  EXPECT_NEAR(number_at(b, 10, "vx"), 1.0, 1e-12);
  EXPECT_EQ(read_json(moving / "run.json")["settings"]["bodies"][0]["velocity"],
            json::parse("[1, 0, 0]"));
  // The .i form of an index means the same.
  const fs::path dotted =
      run_ok(scene("free_ball.json"), "dotted", {"--set", "bodies.0.velocity=[1,0,0]"});
  EXPECT_EQ(read_text(dotted / "trajectory.csv"), read_text(moving / "trajectory.csv"));
}

TEST_F(Cli, SetValueThatIsNotJsonIsAString) {
  const fs::path out = run_ok(scene("free_ball.json"), "out",
                              {"--set", "description=[1 is not JSON", "--set",
                               "integrator=implicit_euler", "--set", "bodies[0].mass=2"});
  const json settings = read_json(out / "run.json")["settings"];
  EXPECT_EQ(settings["description"], "[1 is not JSON");
  EXPECT_EQ(settings["integrator"], "implicit_euler");
  EXPECT_EQ(settings["bodies"][0]["mass"], 2);  // JSON: a number, not the string "2"
}

TEST_F(Cli, BadSetExitsTwoWithoutOutput) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bodies[5].mass=1", "\"5\" is not an index of an array of 1"},
      {"bodies[99999999999999999999].mass=1", "is not an index of an array of 1"},
      {"bodies[0].mass.value=1", "is inside a value that is not an object"},
      {"nonsense", "expected path=value"},
      {"=1", "expected path=value"},
      {"solver.tolerence=1e-8",
       "solver.tolerence: unknown key \"tolerence\" (did you mean "
       "\"tolerance\"?)"},
      {"bodies[0].mass=-2", "bodies[0].mass: expected a positive number (kg), got -2"},
      {"time_step=fast", "time_step: expected a number (s), got \"fast\""},
  };
  for (const auto& [assignment, fragment] : cases) {
    for (const char* command : {"check", "run"}) {
      std::vector<std::string> args = {command, scene("free_ball.json")};
      if (std::string(command) == "run") args.insert(args.end(), {"-o", (root_ / "x").string()});
      args.insert(args.end(), {"--set", assignment});
      const Result r = cli(args);
      EXPECT_EQ(r.exit_code, 2) << command << " --set " << assignment << ": " << r.err;
      EXPECT_EQ(count_lines(r.err), 1u) << r.err;
      EXPECT_NE(r.err.find(fragment), std::string::npos)
          << "--set " << assignment << ": expected \"" << fragment << "\" in " << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(root_ / "x"));
  EXPECT_TRUE(work_is_empty());
}

// A --set that makes a valid scene invalid (here: two bodies overlapping) is blamed on the
// override, not on the file; an error that is in the file is reported as before.
TEST_F(Cli, SetThatMakesBodiesOverlapIsBlamedOnTheOverride) {
  const std::string three = scene("three_bodies.json");
  const Result r = cli({"check", three, "--set", "bodies[2].position=[0,0,0]"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(count_lines(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("overlaps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(the file alone is valid: caused by --set bodies[2].position=[0,0,0])"),
            std::string::npos)
      << r.err;
  const Result in_file =
      cli({"check", (kBadScenes / "overlapping_bodies.json").string(), "--set", "time_step=0.005"});
  EXPECT_EQ(in_file.exit_code, 2) << in_file.err;
  EXPECT_EQ(in_file.err.find("caused by"), std::string::npos) << in_file.err;
}

// --set takes exactly one value, so `run --set k=v SCENE` keeps SCENE as the positional argument.
TEST_F(Cli, SetBeforeTheSceneTakesOneValue) {
  const fs::path out = work_ / "out";
  const Result r =
      cli({"run", "--set", "time_step=0.02", scene("free_ball.json"), "-o", out.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_json(out / "run.json")["settings"]["time_step"], 0.02);
}

// ---- tumble check ---------------------------------------------------------------------------

TEST_F(Cli, CheckPrintsEveryBodyWithItsMass) {
  const std::string path = scene("three_bodies.json");
  const Result r = cli({"check", path});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const std::vector<std::string> lines = split_lines(r.out);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines[0].find("3 bodies, 0 joints, 1 springs, 1 forces"), std::string::npos)
      << lines[0];
  EXPECT_NE(lines[0].find("10 steps"), std::string::npos) << lines[0];
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"ground", "fixed  mass 400 kg"},
      {"ball", "free   mass 2.5 kg"},
      {"crate", "free   mass 6 kg"}};
  for (const auto& [name, text] : expected) {
    const auto line = std::find_if(lines.begin(), lines.end(), [&](const std::string& l) {
      return l.rfind("  " + name + " ", 0) == 0;
    });
    ASSERT_NE(line, lines.end()) << name << " not listed in\n" << r.out;
    EXPECT_NE(line->find(text), std::string::npos) << *line;
  }
  const Result changed = cli({"check", path, "--set", "bodies[1].mass=3"});
  EXPECT_EQ(changed.exit_code, 0) << changed.err;
  EXPECT_NE(changed.out.find("free   mass 3 kg"), std::string::npos) << changed.out;
  // The mesh body's centre of mass, in its shape frame.
  const Result mesh = cli({"check", scene("offset_mesh.json")});
  EXPECT_EQ(mesh.exit_code, 0) << mesh.err;
  EXPECT_NE(mesh.out.find("com (1, 2, 3) m"), std::string::npos) << mesh.out;
  // How the mesh collides: its triangles (the OBJ's polygons fanned, counted here), or its hull.
  std::ifstream obj(kCliData / "offset_box.obj");
  int triangles = 0, vertices = 0;
  for (std::string line; std::getline(obj, line);) {
    std::istringstream words(line);
    std::string word;
    words >> word;
    int corners = 0;
    for (std::string corner; words >> corner;) ++corners;
    if (word == "f") triangles += corners - 2;
    if (word == "v") ++vertices;
  }
  EXPECT_NE(mesh.out.find("collides as its " + std::to_string(triangles) + " triangles (BVH of "),
            std::string::npos)
      << mesh.out;
  const Result hull = cli(
      {"check", scene("offset_mesh.json"), "--set", "bodies[0].shape.collision=\"convex_hull\""});
  EXPECT_EQ(hull.exit_code, 0) << hull.err;
  EXPECT_NE(hull.out.find("collides as its convex hull (" + std::to_string(vertices) +
                          " of the mesh's " + std::to_string(vertices) + " vertices)"),
            std::string::npos)
      << hull.out;
  EXPECT_TRUE(work_is_empty());  // check writes nothing
}

// check lists the joints (type, bodies, anchor and axis in the world at the start), the ground
// and the smallest initial gap: the figures are the scene files' own (the double pendulum's
// pivot at the origin and its 0.5 m link; the door's world anchor point_a = (0, 0, 1) and the
// default z axis; the 0.2 m box at z = 0.1002 above the ground at 0).
TEST_F(Cli, CheckListsJointsGroundAndTheSmallestGap) {
  const fs::path scenes(TUMBLE_SCENES_DIR);
  const Result pendulum = cli({"check", (scenes / "double_pendulum.json").string()});
  EXPECT_EQ(pendulum.exit_code, 0) << pendulum.err;
  EXPECT_NE(pendulum.out.find("2 bodies, 2 joints"), std::string::npos) << pendulum.out;
  EXPECT_NE(pendulum.out.find("  joint ball   upper - world  anchor (0, 0, 0) m\n"),
            std::string::npos)
      << pendulum.out;
  EXPECT_NE(pendulum.out.find("  joint ball   lower - upper  anchor (0.5, 0, 0) m\n"),
            std::string::npos)
      << pendulum.out;
  EXPECT_NE(pendulum.out.find("  ground: none\n"), std::string::npos) << pendulum.out;
  EXPECT_NE(pendulum.out.find("smallest initial gap: none within"), std::string::npos)
      << pendulum.out;
  const Result door = cli({"check", (scenes / "door_limit.json").string()});
  EXPECT_NE(door.out.find(
                "  joint hinge  world - door  anchor (0, 0, 1) m  axis (0, 0, 1)  angle 0 rad\n"),
            std::string::npos)
      << door.out;
  EXPECT_NE(door.out.find("  materials: default friction 0.5\n"), std::string::npos) << door.out;
  const Result cradle = cli({"check", (scenes / "newtons_cradle.json").string()});
  EXPECT_NE(cradle.out.find("  materials: steel friction 0 restitution 1\n"), std::string::npos)
      << cradle.out;
  const Result three = cli({"check", scene("three_bodies.json")});
  EXPECT_NE(three.out.find(
                "  spring ball - ground  stiffness 200 N/m  rest length 0.95 m  length 0.95 m\n"),
            std::string::npos)
      << three.out;
  const Result box = cli({"check", (scenes / "box_on_ground.json").string()});
  EXPECT_NE(box.out.find("  ground: height 0 m, normal (0, 0, 1), friction 0.5\n"),
            std::string::npos)
      << box.out;
  EXPECT_NE(box.out.find("  smallest initial gap: 0.0002 m"), std::string::npos) << box.out;
  EXPECT_NE(box.out.find("  gap box - world  0.0002 m\n"), std::string::npos) << box.out;
  EXPECT_TRUE(work_is_empty());
}

// ---- signals ----------------------------------------------------------------------------------

// A reader that closes the pipe at once does not kill the run: it completes, run.json says so.
TEST_F(Cli, ClosedPipeDoesNotKillTheRun) {
  const fs::path out = root_ / "piped";
  const std::string command =
      "sh -c '( \"$0\" run \"$1\" -o \"$2\" 2>&1; echo $? > \"$2.rc\" ) | "
      "head -c 0' " +
      std::string(TUMBLE_CLI_PATH) + " " + scene("three_bodies.json") + " " + out.string();
  ASSERT_EQ(std::system(command.c_str()), 0);
  EXPECT_EQ(read_text(fs::path(out.string() + ".rc")), "0\n");
  EXPECT_EQ(read_json(out / "run.json")["status"], "completed");
  EXPECT_EQ(read_json(out / "run.json")["totals"]["steps"], 10);
}

void expect_interrupted_cleanly(Process process, const fs::path& out, int signal_number,
                                int expected_exit) {
  // Wait until a few steps are on disk (the handlers are installed before step 0 is written).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (count_lines(read_text(out / "trajectory.csv")) < 6 &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_EQ(kill(process.pid, signal_number), 0);
  const Result r = wait_cli(process, std::chrono::seconds(20));
  ASSERT_FALSE(r.timed_out) << "the run did not stop after signal " << signal_number;
  EXPECT_EQ(r.term_signal, 0) << "killed by the signal instead of stopping";
  EXPECT_EQ(r.exit_code, expected_exit) << r.err;
  EXPECT_NE(r.err.find("stopped by signal " + std::to_string(signal_number)), std::string::npos)
      << r.err;

  expect_well_formed_output(out);
  const Csv trajectory = read_csv(out / "trajectory.csv");
  const Csv energy = read_csv(out / "energy.csv");
  ASSERT_GE(energy.rows.size(), 2u);
  const long last = static_cast<long>(energy.rows.size()) - 1;
  EXPECT_LT(last, 10000000);
  EXPECT_EQ(energy.rows.back()[0], std::to_string(last));
  // output.every = 1 and one body: one trajectory row per step, up to the last one finished.
  ASSERT_EQ(trajectory.rows.size(), energy.rows.size());
  EXPECT_EQ(trajectory.rows.back()[0], std::to_string(last));
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["status"], "interrupted");
  EXPECT_EQ(run["totals"]["steps"], last);
}

TEST_F(Cli, SigtermStopsAfterACompleteStepWithExit143) {
  const fs::path out = work_ / "long";
  Process process = start({"run", scene("long_run.json"), "-o", out.string()});
  expect_interrupted_cleanly(process, out, SIGTERM, 143);
}

TEST_F(Cli, SigintStopsAfterACompleteStepWithExit130) {
  const fs::path out = work_ / "long";
  Process process = start({"run", scene("long_run.json"), "-o", out.string()});
  expect_interrupted_cleanly(process, out, SIGINT, 130);
}

// ---- solver.on_failure ------------------------------------------------------------------------

TEST_F(Cli, NonconvergentSceneConvergesWithEnoughIterations) {
  // The premise of the two tests below: only max_iterations = 1 makes it fail.
  const fs::path out =
      run_ok(scene("nonconvergent.json"), "out", {"--set", "solver.max_iterations=50"});
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["status"], "completed");
  EXPECT_EQ(run["totals"]["nonconverged_steps"], 0);
}

// solver.max_step_splits: each step of this scene converges only as two steps of h/2; run.json
// counts them, and without splits the run fails at step 1.
TEST_F(Cli, SplitStepsAreCountedAndZeroSplitsFails) {
  const fs::path out = run_ok(scene("split_steps.json"), "out");
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["totals"]["nonconverged_steps"], 0);
  EXPECT_EQ(run["totals"]["split_steps"], 2);
  EXPECT_EQ(read_csv(out / "energy.csv").rows.size(), 3u);  // one row per step of h (and step 0)
  const fs::path unsplit = work_ / "unsplit";
  const Result r = cli({"run", scene("split_steps.json"), "-o", unsplit.string(), "--set",
                        "solver.max_step_splits=0"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
}

// The shipped Newton's cradle: ball 1 strikes at t ≈ 0.23 s, then the impulse passes down the
// row through four impacts (one per gap); run.json counts them and records the materials'
// restitution and the contact's threshold among the settings.
TEST_F(Cli, RunJsonCountsRestitutionImpacts) {
  const fs::path out = run_ok((fs::path(TUMBLE_SCENES_DIR) / "newtons_cradle.json").string(), "out",
                              {"--duration", "0.3"});
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["totals"]["nonconverged_steps"], 0);
  EXPECT_GE(run["totals"]["restitution_impacts"].get<long>(), 4);
  EXPECT_EQ(run["settings"]["materials"]["steel"]["restitution"], 1.0);
  EXPECT_EQ(run["settings"]["contact"]["restitution_threshold"], 0.01);
}

// run.json's totals.stage_seconds: the steps' wall time by stage. The cradle's impacts run every
// stage, restitution included. The stages are parts of the time inside the steps, which is the
// sum of energy.csv's step_seconds (the same timer, printed per step) and part of wall_seconds.
TEST_F(Cli, RunJsonSplitsTheStepsTimeByStage) {
  const fs::path out = run_ok((fs::path(TUMBLE_SCENES_DIR) / "newtons_cradle.json").string(), "out",
                              {"--duration", "0.3"});
  const json totals = read_json(out / "run.json")["totals"];
  ASSERT_TRUE(totals.contains("stage_seconds"));
  const json& seconds = totals["stage_seconds"];
  double parts = 0.0;
  for (const char* stage : {"collision", "assembly", "analysis", "factorization", "solve",
                            "gap_limit", "line_search", "restitution"}) {
    ASSERT_TRUE(seconds.contains(stage)) << stage;
    EXPECT_GE(seconds[stage].get<double>(), 0.0) << stage;
    parts += seconds[stage].get<double>();
  }
  // Every stage but the gap-limited directions (which the cradle's aligned balls may not need)
  // runs in the cradle's impacts.
  for (const char* stage : {"collision", "assembly", "analysis", "factorization", "solve",
                            "line_search", "restitution"})
    EXPECT_GT(seconds[stage].get<double>(), 0.0) << stage;
  const double step = seconds["step"].get<double>();
  EXPECT_LE(parts, step);
  EXPECT_LE(step, totals["wall_seconds"].get<double>());
  const double rows = column_sum(read_csv(out / "energy.csv"), "step_seconds");
  EXPECT_NEAR(step, rows, 1e-9 * rows);
}

TEST_F(Cli, OnFailureStopExitsThreeAfterTheFailedStep) {
  const fs::path out = work_ / "out";
  const Result r = cli({"run", scene("nonconvergent.json"), "-o", out.string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  // The message names the limit, its figure against the bound and a hint.
  EXPECT_NE(r.err.find("step 1 (t = 0.01 s) did not converge: a Newton solve reached "
                       "solver.max_iterations = 1 with its last scaled step"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("above solver.tolerance = 1e-14"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("try a smaller time_step or a larger solver.max_iterations"),
            std::string::npos)
      << r.err;
  expect_well_formed_output(out);
  // Rows up to the step that failed: the initial state and step 1.
  EXPECT_EQ(steps_of(read_csv(out / "trajectory.csv")), (std::vector<long>{0, 1}));
  EXPECT_EQ(steps_of(read_csv(out / "energy.csv")), (std::vector<long>{0, 1}));
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["status"], "failed");
  const std::string message = run["message"];
  EXPECT_EQ(
      message.rfind("step 1 did not converge: a Newton solve reached solver.max_iterations", 0), 0u)
      << message;
  EXPECT_EQ(run["totals"]["steps"], 1);
  EXPECT_EQ(run["totals"]["nonconverged_steps"], 1);
  ASSERT_EQ(run["failures"].size(), 1u);
  EXPECT_EQ(run["failures"][0]["step"], 1);
  EXPECT_DOUBLE_EQ(run["failures"][0]["time"].get<double>(), 0.01);
  EXPECT_NE(run["failures"][0]["reason"].get<std::string>().find("solver.max_iterations = 1"),
            std::string::npos);
}

// The shipped pendulum under the trapezoidal rule at h = 0.02 s: at step 16 the explicit half
// step has no solution. Without step splits the run fails there, and the message says so (it used
// to report "35 Newton iterations, |gradient| = 3.48e-09", which looks converged); with them (the
// default) the step is made again by implicit Euler, which run.json and the summary count.
TEST_F(Cli, FailureMessageNamesTheExplicitHalfStep) {
  const fs::path fallback = work_ / "fallback";
  const Result ok = cli({"run", (fs::path(TUMBLE_SCENES_DIR) / "pendulum.json").string(), "-o",
                         fallback.string(), "--set", "integrator=trapezoidal", "--dt", "0.02"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  const long fallbacks = read_json(fallback / "run.json")["totals"]["euler_fallback_steps"];
  EXPECT_GE(fallbacks, 1);
  EXPECT_NE(ok.err.find(std::to_string(fallbacks) + " made again by implicit Euler"),
            std::string::npos)
      << ok.err;
  const fs::path out = work_ / "out";
  const Result r =
      cli({"run", (fs::path(TUMBLE_SCENES_DIR) / "pendulum.json").string(), "-o", out.string(),
           "--set", "integrator=trapezoidal", "--dt", "0.02", "--set", "solver.max_step_splits=0"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("did not converge: the trapezoidal rule's explicit half step has no "
                       "solution"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("integrator \"implicit_euler\""), std::string::npos) << r.err;
  const json run = read_json(out / "run.json");
  ASSERT_EQ(run["failures"].size(), 1u);
  EXPECT_NE(run["failures"][0]["reason"].get<std::string>().find("explicit half step"),
            std::string::npos);
}

TEST_F(Cli, OnFailureContinueFinishesAndCountsTheFailures) {
  const fs::path out = work_ / "out";
  const Result r = cli({"run", scene("nonconvergent.json"), "-o", out.string(), "--set",
                        "solver.on_failure=continue"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("did not converge"), std::string::npos) << r.err;
  expect_well_formed_output(out);
  EXPECT_EQ(read_csv(out / "energy.csv").rows.size(), 6u);
  EXPECT_EQ(read_csv(out / "trajectory.csv").rows.size(), 6u);
  const json run = read_json(out / "run.json");
  EXPECT_EQ(run["status"], "completed");
  EXPECT_EQ(run["settings"]["solver"]["on_failure"], "continue");
  EXPECT_EQ(run["totals"]["steps"], 5);
  EXPECT_GT(run["totals"]["nonconverged_steps"].get<long>(), 0);
  // Every failed step is listed with its reason (fewer than the 100 listed at most).
  EXPECT_EQ(run["failures"].size(), run["totals"]["nonconverged_steps"].get<size_t>());
}

}  // namespace
