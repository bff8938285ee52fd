// Checkpoint and resume (`tumble run --checkpoint-every N`, `tumble resume DIR`): a run killed
// with SIGKILL at several points and resumed gives byte-identical trajectory.csv and energy.csv
// (but for step_seconds) to an uninterrupted run, on generated scenes (a pile with friction, an
// articulation with motors and limits under the trapezoidal rule) and a shipped one; a checkpoint
// of another scene is refused; a completed run extends.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"
#include "random_scenes.hpp"
#include "tumble/io/output_writer.hpp"

namespace {

using namespace tumble_cli_test;
using nlohmann::json;

// Waits until DIR/energy.csv has `rows` rows; fails (instead of hanging) when the process ends
// first or a minute passes.
void wait_for_rows(const Process& process, const fs::path& dir, size_t rows) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (split_lines(read_text(dir / "energy.csv")).size() < rows + 1) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "no row " << rows << " in a minute";
    ASSERT_EQ(kill(process.pid, 0), 0) << "the run ended before row " << rows;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

class Resume : public TemporaryRootTest {
 protected:
  Resume() : TemporaryRootTest("tumble_resume") {}
  Result cli(const std::vector<std::string>& args) {
    Process process = spawn_cli(args, root_, capture_, "run" + std::to_string(++runs_));
    return wait_cli(process, std::chrono::seconds(300));
  }
  fs::path write_scene(const std::string& name, const json& scene) {
    const fs::path path = root_ / name;
    write_text(path, scene.dump(2));
    return path;
  }
  // Runs SCENE into DIR with a checkpoint every `every` steps and kills it (SIGKILL) once
  // energy.csv has `rows` rows.
  void run_and_kill(const fs::path& scene, const fs::path& dir, int every, size_t rows,
                    const std::vector<std::string>& extra) {
    std::vector<std::string> args{"run",        scene.string(),       "-o",
                                  dir.string(), "--checkpoint-every", std::to_string(every)};
    args.insert(args.end(), extra.begin(), extra.end());
    Process process = spawn_cli(args, root_, capture_, "kill" + std::to_string(++runs_));
    wait_for_rows(process, dir, rows);
    kill(process.pid, SIGKILL);
    const Result r = wait_cli(process);
    EXPECT_EQ(r.term_signal, SIGKILL) << "the run ended before it was killed: " << r.err;
  }
};

// energy.csv without its step_seconds column.
std::string energy_without_seconds(const fs::path& file) {
  const Csv csv = read_csv(file);
  const size_t seconds = column_index(csv, "step_seconds");
  std::string out = csv.header + "\n";
  for (const auto& row : csv.rows) {
    for (size_t c = 0; c < row.size(); ++c)
      if (c != seconds) out += row[c] + ",";
    out += "\n";
  }
  return out;
}

void expect_same_run(const fs::path& a, const fs::path& b, const std::string& what) {
  EXPECT_EQ(read_text(a / "trajectory.csv"), read_text(b / "trajectory.csv")) << what;
  EXPECT_EQ(energy_without_seconds(a / "energy.csv"), energy_without_seconds(b / "energy.csv"))
      << what;
}

// The checkpoint's and run.json's form of the stage timers: every stage under its own name, back
// to the same field (distinct values catch two names read into one field); a missing name is 0.
TEST(StageSeconds, EveryStageRoundTripsThroughItsJson) {
  const std::vector<std::string> names = {"step",      "collision",     "assembly",
                                          "analysis",  "factorization", "solve",
                                          "gap_limit", "line_search",   "restitution"};
  json object = json::object();
  for (size_t i = 0; i < names.size(); ++i) object[names[i]] = 1.5 + static_cast<double>(i);
  const tumble::RunTotals::StageSeconds seconds = tumble::stage_seconds_from_json(object);
  EXPECT_EQ(tumble::stage_seconds_json(seconds), object);
  object.erase("gap_limit");
  EXPECT_EQ(tumble::stage_seconds_from_json(object).gap_limit, 0.0);
  EXPECT_EQ(tumble::stage_seconds_from_json(object).solve, seconds.solve);
}

TEST_F(Resume, KilledRunsResumeToByteIdenticalOutput) {
  tumble::scenegen::PileSettings pile;
  pile.bodies = 8;
  pile.seed = 4;
  pile.duration = 0.6;
  tumble::scenegen::ArticulationSettings articulation;
  articulation.links = 8;
  articulation.seed = 3;
  articulation.integrator = "trapezoidal";
  articulation.duration = 1.5;
  tumble::scenegen::PileSettings bouncy = pile;  // restitution: BDF2 restarts after impacts
  bouncy.seed = 2;
  bouncy.restitution = true;
  const std::vector<std::pair<fs::path, std::vector<std::string>>> scenes = {
      {write_scene("pile.json", tumble::scenegen::random_pile(pile)), {"--set", "output.every=4"}},
      {write_scene("articulation.json", tumble::scenegen::random_articulation(articulation)),
       {"--set", "output.forces=true"}},
      {fs::path(TUMBLE_SCENES_DIR) / "tumbling_box.json",
       {"--steps", "4000", "--set", "output.every=7"}},
      {write_scene("bouncy.json", tumble::scenegen::random_pile(bouncy)), {}},
      {fs::path(TUMBLE_SCENES_DIR) / "newtons_cradle.json", {"--duration", "0.6"}},
  };
  for (const auto& [scene, extra] : scenes) {
    const std::string name = scene.stem().string();
    const fs::path whole = root_ / (name + "_whole");
    std::vector<std::string> args{"run", scene.string(), "-o", whole.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    Result r = cli(args);
    ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 3) << r.err;
    const size_t steps = read_csv(whole / "energy.csv").rows.size() - 1;
    for (const double fraction : {0.2, 0.55, 0.9}) {
      const fs::path dir = root_ / (name + "_" + std::to_string(fraction));
      run_and_kill(scene, dir, 5, static_cast<size_t>(fraction * static_cast<double>(steps)),
                   extra);
      r = cli({"resume", dir.string()});
      ASSERT_EQ(r.exit_code, 0) << name << " " << fraction << ": " << r.err;
      expect_same_run(whole, dir, name + " killed at " + std::to_string(fraction));
      for (const char* forces : {"contacts.csv", "joints.csv"}) {
        EXPECT_EQ(fs::exists(whole / forces), fs::exists(dir / forces));
        if (fs::exists(whole / forces)) {
          EXPECT_EQ(read_text(whole / forces), read_text(dir / forces)) << name << " " << forces;
        }
      }
      const json resumed = json::parse(read_text(dir / "run.json"));
      EXPECT_EQ(resumed["status"], "completed");
      // The totals carry over the checkpoint (the articulation's trapezoidal steps fall back to
      // implicit Euler at most steps, the piles split some).
      const json all = json::parse(read_text(whole / "run.json"))["totals"];
      for (const char* key :
           {"steps", "newton_iterations", "nonconverged_steps", "split_steps",
            "euler_fallback_steps", "restitution_impacts", "landing_restart_steps"})
        EXPECT_EQ(resumed["totals"][key], all[key]) << name << " " << fraction << " " << key;
      // The timers carry over too: the time inside the steps is that of the steps in energy.csv
      // (each step's row written once, by the run that made the step the file keeps).
      const double rows = column_sum(read_csv(dir / "energy.csv"), "step_seconds");
      EXPECT_NEAR(resumed["totals"]["stage_seconds"]["step"].get<double>(), rows, 1e-9 * rows)
          << name << " " << fraction;
      if (name == "articulation") {
        EXPECT_GT(all["euler_fallback_steps"].get<long>(), 0);
      }
    }
  }
}

TEST_F(Resume, TheSceneKeyCheckpointsAndAResumedRunKeepsCheckpointing) {
  // output.checkpoint_every in the scene (here by --set); killed, resumed, killed again while
  // resuming, resumed again: still the uninterrupted run's files.
  tumble::scenegen::PileSettings pile;
  pile.bodies = 6;
  pile.seed = 9;
  pile.duration = 1.0;
  const fs::path scene = write_scene("pile.json", tumble::scenegen::random_pile(pile));
  const fs::path whole = root_ / "whole", dir = root_ / "twice";
  ASSERT_EQ(cli({"run", scene.string(), "-o", whole.string()}).exit_code, 0);
  const size_t steps = read_csv(whole / "energy.csv").rows.size() - 1;
  Process process =
      spawn_cli({"run", scene.string(), "-o", dir.string(), "--set", "output.checkpoint_every=4"},
                root_, capture_, "first");
  auto kill_at = [&](Process& p, size_t rows) {
    wait_for_rows(p, dir, rows);
    kill(p.pid, SIGKILL);
    EXPECT_EQ(wait_cli(p).term_signal, SIGKILL);
  };
  kill_at(process, steps / 3);
  EXPECT_TRUE(fs::exists(dir / "checkpoint"));
  Process again = spawn_cli({"resume", dir.string()}, root_, capture_, "second");
  kill_at(again, 2 * steps / 3);
  const Result r = cli({"resume", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_run(whole, dir, "killed twice");
  const Result bad = cli({"run", scene.string(), "-o", (root_ / "bad").string(), "--set",
                          "output.checkpoint_every=-1"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("output.checkpoint_every"), std::string::npos) << bad.err;
}

TEST_F(Resume, InterruptedRunResumesWithoutItsExtraRow) {
  // SIGINT writes the trajectory row of the step it stops at, off the output.every schedule;
  // the resumed run has only the scheduled rows, as the uninterrupted one.
  const fs::path scene = fs::path(TUMBLE_SCENES_DIR) / "tumbling_box.json";
  const std::vector<std::string> extra{"--steps", "6000", "--set", "output.every=9"};
  const fs::path whole = root_ / "whole", dir = root_ / "interrupted";
  std::vector<std::string> args{"run", scene.string(), "-o", whole.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  ASSERT_EQ(cli(args).exit_code, 0);
  args = {"run", scene.string(), "-o", dir.string(), "--checkpoint-every", "1000"};
  args.insert(args.end(), extra.begin(), extra.end());
  // The run must stop off the output.every schedule (else this test shows nothing): its last
  // trajectory row not at a multiple of 9. A signal lands on the schedule once in 9 tries, so
  // the interruption is tried again then (it failed CI runs at that rate when it was not).
  Result r;
  long stopped_at = 0;
  for (int attempt = 0; attempt < 6 && stopped_at % 9 == 0; ++attempt) {
    fs::remove_all(dir);
    Process process = spawn_cli(args, root_, capture_, "sigint" + std::to_string(attempt));
    wait_for_rows(process, dir, 2500);
    kill(process.pid, SIGINT);
    r = wait_cli(process);
    ASSERT_EQ(r.exit_code, 130) << r.err;
    stopped_at = std::stol(read_csv(dir / "trajectory.csv").rows.back()[0]);
  }
  ASSERT_NE(stopped_at % 9, 0) << "stopped on the schedule six times";
  r = cli({"resume", dir.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_run(whole, dir, "SIGINT");
}

TEST_F(Resume, ACompletedRunExtendsAndOtherCheckpointsAreRefused) {
  const fs::path scene = fs::path(TUMBLE_SCENES_DIR) / "double_pendulum.json";
  const fs::path short_run = root_ / "short", long_run = root_ / "long";
  ASSERT_EQ(cli({"run", scene.string(), "-o", short_run.string(), "--steps", "150",
                 "--checkpoint-every", "50"})
                .exit_code,
            0);
  ASSERT_EQ(cli({"run", scene.string(), "-o", long_run.string(), "--steps", "300"}).exit_code, 0);
  Result r = cli({"resume", short_run.string(), "--steps", "300"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_run(long_run, short_run, "extended");
  // A new end at a checkpoint's own step, off the output schedule (a longer run's checkpoint,
  // whose trajectory has no rows there): that step's rows are written as the last, as a run of
  // that length writes them. The longer run is stood in for by removing the rows of step 200.
  const fs::path at = root_ / "at", direct = root_ / "direct";
  ASSERT_EQ(cli({"run", scene.string(), "-o", at.string(), "--steps", "200", "--set",
                 "output.every=7", "--checkpoint-every", "100"})
                .exit_code,
            0);
  ASSERT_EQ(cli({"run", scene.string(), "-o", direct.string(), "--steps", "200", "--set",
                 "output.every=7"})
                .exit_code,
            0);
  std::string kept;
  for (const std::string& line : split_lines(read_text(at / "trajectory.csv")))
    if (!line.starts_with("200,")) kept += line + "\n";
  write_text(at / "trajectory.csv", kept);
  ASSERT_NE(read_text(at / "trajectory.csv"), read_text(direct / "trajectory.csv"));
  r = cli({"resume", at.string(), "--steps", "200"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_run(direct, at, "resumed to its checkpoint's step");
  // Refused: no checkpoint, another scene's checkpoint, a damaged one.
  r = cli({"resume", long_run.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no checkpoint"), std::string::npos) << r.err;
  const fs::path other = root_ / "other";
  ASSERT_EQ(cli({"run", (fs::path(TUMBLE_SCENES_DIR) / "pendulum.json").string(), "-o",
                 other.string(), "--steps", "20", "--checkpoint-every", "10"})
                .exit_code,
            0);
  fs::copy_file(other / "checkpoint", long_run / "checkpoint");
  r = cli({"resume", long_run.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("another scene"), std::string::npos) << r.err;
  const std::string bytes = read_text(other / "checkpoint");
  write_text(other / "checkpoint", bytes.substr(0, bytes.size() / 2));
  r = cli({"resume", other.string(), "--steps", "40"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
}

}  // namespace
