// `tumble report DIR`: end to end on a real run (the summary checked against a computation from
// energy.csv done here, the PNG's header, the files it must leave alone), its errors (exit codes
// and one-line messages, a missing or failing gnuplot), and the library's summary of small
// hand-made energy.csv files with known answers.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "tumble/io/energy_report.hpp"

namespace {

using namespace tumble_cli_test;

const std::string kPngSignature = "\x89PNG\r\n\x1a\n";

// A minimal energy.csv: the required columns only.
const std::string kMinimalEnergyCsv =
    "step,time,kinetic,potential,total\n"
    "0,0,1,2,3\n"
    "1,0.5,1.5,1,2.5\n"
    "2,1,0.5,2,2.5\n";

// The "key: value" lines of a report; fails the test on any other line or a repeated key.
std::map<std::string, std::string> parse_report(const std::string& text) {
  std::map<std::string, std::string> values;
  for (const std::string& line : split_lines(text)) {
    const std::size_t colon = line.find(": ");
    EXPECT_NE(colon, std::string::npos) << "not a \"key: value\" line: " << line;
    if (colon == std::string::npos) continue;
    EXPECT_TRUE(values.emplace(line.substr(0, colon), line.substr(colon + 2)).second)
        << "repeated key in " << line;
  }
  return values;
}

double report_number(const std::map<std::string, std::string>& report, const std::string& key) {
  const auto found = report.find(key);
  if (found == report.end()) {
    ADD_FAILURE() << "no " << key << " in the report";
    return std::nan("");
  }
  const std::optional<double> value = parse_number(found->second);
  EXPECT_TRUE(value.has_value()) << key << ": " << found->second;
  return value.value_or(std::nan(""));
}

// The report prints 10 significant digits.
void expect_printed(const std::map<std::string, std::string>& report, const std::string& key,
                    double expected) {
  const double printed = report_number(report, key);
  if (std::isinf(expected)) {
    EXPECT_EQ(printed, expected) << key;
  } else {
    EXPECT_NEAR(printed, expected, 1e-9 * std::abs(expected)) << key;
  }
}

std::vector<double> magnitudes(const Csv& csv, const std::string& x, const std::string& y,
                               const std::string& z) {
  const std::vector<double> a = column_values(csv, x), b = column_values(csv, y),
                            c = column_values(csv, z);
  std::vector<double> result;
  for (std::size_t i = 0; i < a.size(); ++i)
    result.push_back(std::sqrt(a[i] * a[i] + b[i] * b[i] + c[i] * c[i]));
  return result;
}

std::uint32_t big_endian_u32(const std::string& bytes, std::size_t offset) {
  std::uint32_t value = 0;
  for (std::size_t i = 0; i < 4; ++i)
    value = (value << 8) | static_cast<unsigned char>(bytes.at(offset + i));
  return value;
}

// A PNG of plausible size: signature, IHDR first with a screen-sized width and height.
void expect_plausible_png(const fs::path& path) {
  ASSERT_TRUE(fs::exists(path)) << path;
  const std::string bytes = read_text(path);
  ASSERT_GE(bytes.size(), 24u) << path;
  EXPECT_EQ(bytes.substr(0, 8), kPngSignature) << path << " is not a PNG";
  EXPECT_EQ(bytes.substr(12, 4), "IHDR") << path;
  const std::uint32_t width = big_endian_u32(bytes, 16), height = big_endian_u32(bytes, 20);
  EXPECT_GE(width, 400u);
  EXPECT_LE(width, 4000u);
  EXPECT_GE(height, 300u);
  EXPECT_LE(height, 4000u);
  EXPECT_GT(bytes.size(), 10000u) << path << " is too small to hold two plotted panels";
}

// The files in `dir` whose names end with ".tmp" (none may be left behind).
std::vector<std::string> temporary_files(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) names.push_back(name);
  }
  return names;
}

// Sets PATH for the processes the test starts, and restores it.
class ScopedPath {
 public:
  explicit ScopedPath(const std::string& value) {
    if (const char* old = std::getenv("PATH")) old_ = old;
    setenv("PATH", value.c_str(), 1);
  }
  ~ScopedPath() {
    if (old_)
      setenv("PATH", old_->c_str(), 1);
    else
      unsetenv("PATH");
  }
  ScopedPath(const ScopedPath&) = delete;
  ScopedPath& operator=(const ScopedPath&) = delete;

 private:
  std::optional<std::string> old_;
};

// Each test gets a fresh temporary root (the CLI's working directory) and root/capture.
class Report : public TemporaryRootTest {
 protected:
  Report() : TemporaryRootTest("tumble_report") {}
  Result cli(const std::vector<std::string>& args) {
    Process process = spawn_cli(args, root_, capture_, "run" + std::to_string(++runs_));
    return wait_cli(process, std::chrono::seconds(120));
  }
  // A directory holding `energy_csv` as energy.csv.
  fs::path directory_with(const std::string& name, const std::string& energy_csv) {
    const fs::path dir = root_ / name;
    fs::create_directories(dir);
    write_text(dir / "energy.csv", energy_csv);
    return dir;
  }
  // Expects exit code `code`, nothing on stdout and one stderr line that starts with
  // "tumble: PREFIX" and contains `fragment`.
  void expect_error(const Result& r, int code, const std::string& prefix,
                    const std::string& fragment) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("tumble: " + prefix, 0), 0u) << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in\n"
                                                       << r.err;
  }
};

// ---- end to end --------------------------------------------------------------------------

TEST_F(Report, SummarisesAndPlotsARunOfAShippedScene) {
  // A name with spaces and a quote: gnuplot and the spawned processes must not mind.
  const fs::path dir = root_ / "run dir 'one'";
  const Result run = cli({"run", std::string(TUMBLE_SCENES_DIR) + "/spring_pendulum.json", "-o",
                          dir.string(), "--steps", "300"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string energy_before = read_text(dir / "energy.csv");

  const Result r = cli({"report", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(read_text(dir / "report.txt"), r.out);
  EXPECT_EQ(read_text(dir / "energy.csv"), energy_before) << "report changed energy.csv";
  expect_plausible_png(dir / "energy.png");
  EXPECT_TRUE(temporary_files(dir).empty());

  // The summary, against the same quantities computed here from the CSV.
  const Csv csv = read_csv(dir / "energy.csv");
  ASSERT_EQ(csv.rows.size(), 301u);
  const std::vector<double> time = column_values(csv, "time");
  const std::vector<double> kinetic = column_values(csv, "kinetic");
  const std::vector<double> total = column_values(csv, "total");
  const std::vector<double> potential = column_values(csv, "potential");
  const double e0 = total.front();
  double max_kinetic = 0.0, max_total = -INFINITY, min_total = INFINITY;
  double max_potential = -INFINITY, min_potential = INFINITY;
  for (std::size_t i = 0; i < total.size(); ++i) {
    max_kinetic = std::max(max_kinetic, kinetic[i]);
    max_total = std::max(max_total, total[i]);
    min_total = std::min(min_total, total[i]);
    max_potential = std::max(max_potential, potential[i]);
    min_potential = std::min(min_potential, potential[i]);
  }
  const double scale = std::max(max_kinetic, max_potential - min_potential);
  ASSERT_GT(scale, 0.0);

  const std::map<std::string, std::string> report = parse_report(r.out);
  EXPECT_EQ(report.at("steps"), "300");
  expect_printed(report, "duration", time.back() - time.front());
  expect_printed(report, "time_step", 0.005);
  expect_printed(report, "energy_initial", e0);
  expect_printed(report, "energy_final", total.back());
  expect_printed(report, "energy_min", min_total);
  expect_printed(report, "energy_max", max_total);
  expect_printed(report, "energy_scale", scale);
  expect_printed(report, "energy_max_relative_gain", (max_total - e0) / scale);
  expect_printed(report, "energy_final_relative_drift", (total.back() - e0) / scale);

  // The spring to the world and gravity act from outside: neither momentum is conserved, so
  // neither is reported.
  EXPECT_EQ(report.count("angular_momentum_final_relative_drift"), 0u);
  EXPECT_EQ(report.count("linear_momentum_final_relative_drift"), 0u);

  const std::vector<double> joint_error = column_values(csv, "joint_error");
  expect_printed(report, "max_joint_error",
                 *std::max_element(joint_error.begin(), joint_error.end()));
  const std::vector<double> gap = column_values(csv, "min_gap");
  expect_printed(report, "min_gap", *std::min_element(gap.begin(), gap.end()));
  const std::vector<double> iterations = column_values(csv, "newton_iterations");
  double iteration_sum = 0.0;
  for (std::size_t i = 1; i < iterations.size(); ++i) iteration_sum += iterations[i];
  expect_printed(report, "mean_newton_iterations", iteration_sum / 300.0);
  EXPECT_GE(report_number(report, "mean_newton_iterations"), 1.0);
  EXPECT_EQ(report.at("run_status"), "completed");
  EXPECT_EQ(report.at("nonconverged_steps"), "0");
  // run.json's time split, one line per stage.
  const nlohmann::json stages =
      nlohmann::json::parse(read_text(dir / "run.json"))["totals"]["stage_seconds"];
  ASSERT_FALSE(stages.empty());
  for (const auto& [name, seconds] : stages.items())
    expect_printed(report, "seconds_" + name, seconds.get<double>());

  // A second report replaces both outputs.
  const Result again = cli({"report", dir.string()});
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, r.out);
  expect_plausible_png(dir / "energy.png");
}

// A run stopped by a step that did not converge (exit 3) is exactly when the report is needed:
// it summarises and plots it, with run.json's status and the failed step.
TEST_F(Report, ReportsARunThatStoppedOnAFailedStep) {
  const fs::path dir = root_ / "stopped";
  const Result run = cli(
      {"run", std::string(TUMBLE_TEST_DATA_DIR) + "/cli/nonconvergent.json", "-o", dir.string()});
  ASSERT_EQ(run.exit_code, 3) << run.err;
  const Result r = cli({"report", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::map<std::string, std::string> report = parse_report(r.out);
  EXPECT_EQ(report.at("run_status"), "failed");
  EXPECT_EQ(report.at("nonconverged_steps"), "1");
  EXPECT_EQ(report.at("first_failed_step"), "1");
  EXPECT_EQ(report.at("steps"), "1");
  expect_plausible_png(dir / "energy.png");
}

// Non-finite values (what a run could write before the invalid-state check, or another tool
// may) are gaps in the plot and are listed in the summary; the energies come from the rest.
TEST_F(Report, ReportsARunWithNonFiniteRows) {
  const fs::path dir = directory_with("broken",
                                      "step,time,kinetic,potential,total,min_gap,gradient_norm\n"
                                      "0,0,1,2,3,inf,0\n"
                                      "1,0.5,1.5,1.25,2.75,0.001,1e-9\n"
                                      "2,1,0,inf,inf,-1e-5,-nan\n"
                                      "3,1.5,0,inf,inf,-1e-5,-nan\n"
                                      "4,2,0.5,2,2.5,inf,1e-9\n");
  write_text(dir / "run.json",
             R"({"status": "completed", "totals": {"nonconverged_steps": 2},
                 "failures": [{"step": 2, "time": 1.0, "reason": "r"},
                              {"step": 3, "time": 1.5, "reason": "r"}]})");
  const Result r = cli({"report", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::map<std::string, std::string> report = parse_report(r.out);
  EXPECT_EQ(report.at("nonfinite_rows"), "2");
  EXPECT_EQ(report.at("first_nonfinite_step"), "2");
  EXPECT_EQ(report.at("nonfinite_columns"), "potential,total,gradient_norm");
  EXPECT_EQ(report.at("first_failed_step"), "2");
  // Over the finite rows: E from 2.5 to 3, kinetic up to 1.5, potential 1.25 to 2 (range 0.75).
  EXPECT_EQ(report.at("energy_min"), "2.5");
  EXPECT_EQ(report.at("energy_max"), "3");
  EXPECT_EQ(report.at("energy_scale"), "1.5");
  EXPECT_EQ(report.at("energy_final"), "2.5");
  EXPECT_EQ(report.at("min_gap"), "-1e-05");
  expect_plausible_png(dir / "energy.png");
}

// |L| and |p| are reported only where conserved, from run.json's settings: a free body without
// gravity (both), under gravity (|L| about the centre of mass only: gravity has no torque about
// it, but it has about the origin), on a ground (neither).
TEST_F(Report, MomentaAreReportedOnlyWhereConserved) {
  auto scene_with = [&](const std::string& name, const std::string& extra) {
    const fs::path file = root_ / (name + ".json");
    write_text(file, R"({"time_step": 0.01, "steps": 50, )" + extra + R"(
      "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.1, 0.2, 0.3]}, "mass": 1,
                  "position": [3, -2, 5], "velocity": [1, 2, 0.5],
                  "angular_velocity": [0.3, 4, 0.2]}]})");
    const fs::path dir = root_ / name;
    EXPECT_EQ(cli({"run", file.string(), "-o", dir.string()}).exit_code, 0);
    const Result r = cli({"report", dir.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return std::make_pair(parse_report(r.out), read_csv(dir / "energy.csv"));
  };
  const auto [free_report, free_csv] = scene_with("free", R"("gravity": [0, 0, 0],)");
  EXPECT_EQ(free_report.count("angular_momentum_final_relative_drift"), 1u);
  EXPECT_EQ(free_report.count("linear_momentum_final_relative_drift"), 1u);

  const auto [falling_report, falling_csv] = scene_with("falling", "");
  EXPECT_EQ(falling_report.count("linear_momentum_final_relative_drift"), 0u);
  // The figure is the drift of |L| about the centre of mass (Lc columns), not about the origin.
  const std::vector<double> Lc = magnitudes(falling_csv, "Lcx", "Lcy", "Lcz");
  const std::vector<double> L = magnitudes(falling_csv, "Lx", "Ly", "Lz");
  expect_printed(falling_report, "angular_momentum_final_relative_drift",
                 (Lc.back() - Lc.front()) / *std::max_element(Lc.begin(), Lc.end()));
  EXPECT_GT(std::abs(L.back() - L.front()), 1e-3 * L.front())
      << "about the origin gravity's torque changes |L|: the test would not tell";

  const auto [ground_report, ground_csv] = scene_with("ground", R"("ground": {"height": 0},)");
  EXPECT_EQ(ground_report.count("angular_momentum_final_relative_drift"), 0u);
  EXPECT_EQ(ground_report.count("linear_momentum_final_relative_drift"), 0u);
}

// The energy scale and the drifts do not depend on where the scene sits: the shipped spring
// pendulum moved 100 m up (gravity's potential is zero at the world origin) reports the same.
TEST_F(Report, EnergyFiguresDoNotDependOnWhereTheSceneSits) {
  const std::string pendulum = std::string(TUMBLE_SCENES_DIR) + "/spring_pendulum.json";
  std::map<std::string, std::string> reports[2];
  for (int moved = 0; moved < 2; ++moved) {
    const fs::path dir = root_ / ("at" + std::to_string(moved));
    std::vector<std::string> args = {"run", pendulum, "-o", dir.string(), "--steps", "200"};
    if (moved == 1)
      for (const char* set : {"bodies[0].position=[0.4,0,100.6]", "springs[0].point_b=[0,0,101]"})
        args.insert(args.end(), {"--set", set});
    ASSERT_EQ(cli(args).exit_code, 0);
    const Result r = cli({"report", dir.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    reports[moved] = parse_report(r.out);
  }
  EXPECT_NE(reports[0].at("energy_initial"), reports[1].at("energy_initial"));
  for (const char* key :
       {"energy_scale", "energy_max_relative_gain", "energy_final_relative_drift"}) {
    const double at_origin = report_number(reports[0], key), moved = report_number(reports[1], key);
    std::printf("%s: %.10g at the origin, %.10g 100 m up\n", key, at_origin, moved);
    EXPECT_NEAR(moved, at_origin, 1e-6 * std::max(std::abs(at_origin), 1e-6)) << key;
  }
}

TEST_F(Report, ReadsColumnsByNameAndWorksWithoutRunJson) {
  // Columns in another order, one unknown column appended, only the required ones: what a later
  // version might write.
  const fs::path dir = directory_with("later",
                                      "time,step,total,potential,kinetic,spin_rate\n"
                                      "0,0,3,2,1,7\n"
                                      "0.5,1,2.5,1,1.5,8\n"
                                      "1,2,2.5,2,0.5,9\n");
  const Result r = cli({"report", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "steps: 2\nduration: 1\ntime_step: 0.5\nenergy_initial: 3\nenergy_final: 2.5\n"
            "energy_min: 2.5\nenergy_max: 3\nenergy_scale: 1.5\nenergy_max_relative_gain: 0\n"
            "energy_final_relative_drift: -0.3333333333\n");
  expect_plausible_png(dir / "energy.png");
}

// ---- errors ----------------------------------------------------------------------------

TEST_F(Report, MissingDirectoryOrEnergyCsvIsAnIoError) {
  const fs::path missing = root_ / "no such dir";
  expect_error(cli({"report", missing.string()}), 1, missing.string() + ": no such directory",
               "tumble run");
  const fs::path empty = root_ / "empty";
  fs::create_directories(empty);
  expect_error(cli({"report", empty.string()}), 1, (empty / "energy.csv").string() + ": ",
               "cannot read (No such file or directory)");
  EXPECT_TRUE(fs::is_empty(empty));
  const Result usage = cli({"report"});
  EXPECT_EQ(usage.exit_code, 2) << usage.err;
}

TEST_F(Report, MalformedEnergyCsvIsExitTwoWithTheLine) {
  const std::string header = "step,time,kinetic,potential,total\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty; expected the energy.csv header"},
      {header, "expected at least two rows (step 0 and one step) after the header, got 0"},
      {"step,time,kinetic,potential\n0,0,1,2\n1,1,1,2\n", "line 1: no column 'total'"},
      {"step,time,kinetic,kinetic,total\n", "line 1: column 'kinetic' appears twice"},
      {header + "0,0,1,2,3\n1,0.5,1,x2,3\n",
       "line 3: column potential: expected a number, got 'x2'"},
      {header + "0,0,1,2,3\n1,0.5,1,2\n", "line 3: expected 5 fields as in the header, got 4"},
      {header + "0,0,1,2,3\n\n1,0.5,1,2,3\n", "line 3: empty line; expected 5 fields"},
      {header + "0,nan,1,2,3\n1,0.5,1,2,3\n", "line 2: column time: expected a finite number"},
      {header + "0,0,1,2,3\n0,0.5,1,2,3\n", "line 3: step '0' does not follow step 0"},
      {header + "0,0,1,2,3\n", "got 1"},
  };
  int index = 0;
  for (const auto& [text, fragment] : cases) {
    const fs::path dir = directory_with("bad" + std::to_string(++index), text);
    SCOPED_TRACE(fragment);
    expect_error(cli({"report", dir.string()}), 2, (dir / "energy.csv").string() + ": ", fragment);
    EXPECT_FALSE(fs::exists(dir / "report.txt"));
    EXPECT_FALSE(fs::exists(dir / "energy.png"));
    EXPECT_EQ(read_text(dir / "energy.csv"), text);
  }
}

TEST_F(Report, MalformedRunJsonIsExitTwo) {
  const fs::path dir = directory_with("run", kMinimalEnergyCsv);
  write_text(dir / "run.json", "{\"status\": \"completed\", \"totals\": ");
  expect_error(cli({"report", dir.string()}), 2, (dir / "run.json").string() + ": ",
               "expected a JSON object");
  write_text(dir / "run.json", "{\"totals\": {\"nonconverged_steps\": \"none\"}}");
  expect_error(cli({"report", dir.string()}), 2, (dir / "run.json").string() + ": ",
               "totals.nonconverged_steps: expected an integer");
  write_text(dir / "run.json", "{\"totals\": {\"stage_seconds\": [1, 2]}}");
  expect_error(cli({"report", dir.string()}), 2, (dir / "run.json").string() + ": ",
               "totals.stage_seconds: expected an object");
  write_text(dir / "run.json", "{\"totals\": {\"stage_seconds\": {\"collision\": \"1 s\"}}}");
  expect_error(cli({"report", dir.string()}), 2, (dir / "run.json").string() + ": ",
               "totals.stage_seconds.collision: expected a number of seconds");
  write_text(dir / "run.json",
             "{\"status\": \"interrupted\", \"totals\": {\"steps\": 2, "
             "\"nonconverged_steps\": 1}}");
  const Result r = cli({"report", dir.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\nrun_status: interrupted\nnonconverged_steps: 1\n"), std::string::npos)
      << r.out;
}

TEST_F(Report, MissingGnuplotIsReportedWithTheFix) {
  const fs::path dir = directory_with("run", kMinimalEnergyCsv);
  const fs::path empty_bin = root_ / "empty_bin";
  fs::create_directories(empty_bin);
  Result r;
  {
    const ScopedPath path(empty_bin.string());
    r = cli({"report", dir.string()});
  }
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err, "tumble: gnuplot not found: install gnuplot-nox (tools/setup)\n");
  // The summary does not need gnuplot.
  EXPECT_EQ(read_text(dir / "report.txt"), r.out);
  EXPECT_NE(r.out.find("steps: 2\n"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "energy.png"));
  EXPECT_TRUE(temporary_files(dir).empty());
}

TEST_F(Report, FailingGnuplotKeepsThePreviousPlot) {
  const fs::path dir = directory_with("run", kMinimalEnergyCsv);
  write_text(dir / "energy.png", "the previous plot");
  const fs::path fake_bin = root_ / "fake_bin";
  fs::create_directories(fake_bin);
  // Writes half an image where the script says, as a gnuplot killed mid-way could, then fails.
  write_text(fake_bin / "gnuplot",
             "#!/bin/sh\n"
             "out=$(sed -n \"s/^set output '\\(.*\\)'$/\\1/p\")\n"
             "printf 'partial' > \"$out\"\n"
             "echo '         line 7: something went wrong' >&2\n"
             "exit 3\n");
  ASSERT_EQ(chmod((fake_bin / "gnuplot").c_str(), 0755), 0);
  Result r;
  {
    const ScopedPath path(fake_bin.string());
    r = cli({"report", dir.string()});
  }
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err, "tumble: gnuplot failed (exit code 3) drawing " + (dir / "energy.png").string() +
                       ": line 7: something went wrong\n");
  EXPECT_EQ(read_text(dir / "energy.png"), "the previous plot");
  EXPECT_TRUE(temporary_files(dir).empty());
}

// ---- the library: parsing and the summary -----------------------------------------------

// A run.json's facts under which both momenta are conserved (no run.json: neither is known to be).
tumble::RunFacts isolated_run() {
  tumble::RunFacts facts;
  facts.angular_momentum_conserved = facts.linear_momentum_conserved = true;
  return facts;
}

TEST(EnergyReport, SummaryOfAHandMadeCsvHasTheKnownAnswers) {
  // E = 10, 11, 9, 9.5; kinetic at most 4.5, potential from 5 to 8 (range 3): the scale is 4.5.
  // |L| = 4, 5, 4, 3 (scale 5); |p| = 1 throughout; an unknown column at the end.
  const std::string text =
      "step,time,kinetic,potential,total,gravity,spring,force,px,py,pz,Lx,Ly,Lz,"
      "newton_iterations,gradient_norm,line_search_steps,step_seconds,contact,contacts,min_gap,"
      "joint_error,future\n"
      "0,0,2,8,10,8,0,0,1,0,0,0,0,4,0,0,0,0,0,0,inf,0,7\n"
      "1,0.5,3,8,11,8,0,0,0,1,0,0,3,4,3,1e-9,0,0.01,0,0,0.5,0.001,7\n"
      "2,1,1,8,9,8,0,0,0,0,1,0,0,4,4,1e-9,1,0.01,0,1,0.25,0.002,7\n"
      "3,1.5,4.5,5,9.5,5,0,0,-1,0,0,0,0,-3,5,1e-9,0,0.01,0,0,inf,0,7\n";
  const tumble::EnergyTable table = tumble::EnergyTable::parse(text, "hand.csv");
  EXPECT_EQ(table.rows(), 4u);
  EXPECT_EQ(table.names().size(), 23u);
  EXPECT_EQ(table.column("future"), std::vector<double>(4, 7.0));

  const tumble::EnergySummary s = tumble::summarize_energy(table, isolated_run());
  EXPECT_EQ(s.steps, 3);
  EXPECT_DOUBLE_EQ(s.duration, 1.5);
  EXPECT_DOUBLE_EQ(s.time_step, 0.5);
  EXPECT_EQ(s.initial_total, 10.0);
  EXPECT_EQ(s.final_total, 9.5);
  EXPECT_EQ(s.min_total, 9.0);
  EXPECT_EQ(s.max_total, 11.0);
  EXPECT_EQ(s.energy_scale, 4.5);
  EXPECT_DOUBLE_EQ(s.max_relative_energy_gain, 1.0 / 4.5);
  EXPECT_DOUBLE_EQ(s.final_relative_energy_drift, -0.5 / 4.5);
  ASSERT_TRUE(s.angular_momentum.has_value());
  EXPECT_DOUBLE_EQ(s.angular_momentum->initial, 4.0);
  EXPECT_DOUBLE_EQ(s.angular_momentum->scale, 5.0);
  EXPECT_DOUBLE_EQ(s.angular_momentum->final_relative_drift, -0.2);
  ASSERT_TRUE(s.linear_momentum.has_value());
  EXPECT_EQ(s.linear_momentum->final_relative_drift, 0.0);
  EXPECT_EQ(s.max_joint_error, 0.002);
  EXPECT_EQ(s.min_gap, 0.25);
  EXPECT_DOUBLE_EQ(s.mean_newton_iterations.value_or(0.0), 4.0);
  EXPECT_FALSE(s.run.status.has_value());
  EXPECT_FALSE(s.run.nonconverged_steps.has_value());
  EXPECT_EQ(s.nonfinite_rows, 0) << "min_gap's inf means no pair near, not a broken row";

  EXPECT_EQ(
      tumble::format_energy_summary(s),
      "steps: 3\nduration: 1.5\ntime_step: 0.5\nenergy_initial: 10\nenergy_final: 9.5\n"
      "energy_min: 9\nenergy_max: 11\nenergy_scale: 4.5\n"
      "energy_max_relative_gain: 0.2222222222\n"
      "energy_final_relative_drift: -0.1111111111\nangular_momentum_final_relative_drift: -0.2\n"
      "linear_momentum_final_relative_drift: 0\nmax_joint_error: 0.002\nmin_gap: 0.25\n"
      "mean_newton_iterations: 4\n");
}

TEST(EnergyReport, ScaleIsTheLargestKineticEnergyWhenTheEnergyStartsNearZero) {
  // A body dropped from the origin: E(0) = 0, the energy that moves is the kinetic energy.
  const tumble::EnergySummary s = tumble::summarize_energy(tumble::EnergyTable::parse(
      "step,time,kinetic,potential,total\n0,0,0,0,0\n1,0.1,2,-1.5,0.5\n2,0.2,4,-4,0\n", "drop"));
  EXPECT_EQ(s.energy_scale, 4.0);
  EXPECT_DOUBLE_EQ(s.max_relative_energy_gain, 0.125);
  EXPECT_EQ(s.final_relative_energy_drift, 0.0);
  // Optional columns absent: nothing is made up for them.
  EXPECT_FALSE(s.angular_momentum || s.linear_momentum || s.max_joint_error || s.min_gap ||
               s.mean_newton_iterations);
}

TEST(EnergyReport, NothingMovingAtZeroEnergyGivesZeroDriftNotNan) {
  const tumble::EnergySummary s = tumble::summarize_energy(
      tumble::EnergyTable::parse(
          "step,time,kinetic,potential,total,Lx,Ly,Lz\n0,0,0,0,0,0,0,0\n1,1,0,0,0,0,0,0\n", "rest"),
      isolated_run());
  EXPECT_EQ(s.energy_scale, std::numeric_limits<double>::min());
  EXPECT_EQ(s.max_relative_energy_gain, 0.0);
  EXPECT_EQ(s.final_relative_energy_drift, 0.0);
  EXPECT_FALSE(s.angular_momentum.has_value()) << "|L| is zero throughout";
}

TEST(EnergyReport, ParseErrorsNameTheSourceAndLine) {
  const auto message = [](const std::string& text) -> std::string {
    try {
      tumble::EnergyTable::parse(text, "e.csv");
    } catch (const tumble::RunOutputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_EQ(message("step,time,kinetic,potential,total\n0,0,1,1,2\n1,1,1,1,2,5\n"),
            "e.csv: line 3: expected 5 fields as in the header, got 6");
  EXPECT_EQ(message("step,time,kinetic,potential,total\r\n0,0,1,1,2\r\n1,nan,1,1,2\r\n"),
            "e.csv: line 3: column time: expected a finite number, got 'nan'");
  EXPECT_EQ(message("step,time,kinetic,potential,total\n0,0,1,1,2\n1,1,1,1,x\n"),
            "e.csv: line 3: column total: expected a number, got 'x'");
  // Tumble's own non-finite values read (EnergySummary lists them).
  EXPECT_EQ(message("step,time,kinetic,potential,total\n0,0,1,1,2\n1,1,1,inf,-nan\n"),
            "(no error)");
  // CRLF line ends and a last line without '\n' are fine.
  EXPECT_EQ(message("step,time,kinetic,potential,total,min_gap\r\n0,0,1,1,2,inf\r\n1,1,1,1,2,-inf"),
            "(no error)");
}

}  // namespace
