// Parameter sweeps (`tumble sweep`, docs/sweeps.md): the SPEC file, the tasks it expands to, and
// the summary of their runs. The executors that run the tasks are the CLI's (src/cli/sweep.cpp).
//
// A SPEC is JSON (comments allowed) and is validated like a scene: the first problem is a
// SceneError naming the file, the JSON path and what was expected.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace tumble {

// One sampled parameter: uniform or log-uniform on [low, high], or one of `choices`.
struct SampledParameter {
  enum class Kind { uniform, log_uniform, choice };
  std::string key;  // a --set path
  Kind kind = Kind::uniform;
  double low = 0.0, high = 0.0;
  std::vector<nlohmann::json> choices;
};

struct SweepSpec {
  std::filesystem::path spec_path;
  std::filesystem::path scene;  // absolute (relative paths in the file: to the SPEC's folder)
  // Grid axes in key order (the Cartesian product's last axis varies fastest).
  std::vector<std::pair<std::string, std::vector<nlohmann::json>>> grid;
  long sample_count = 0;  // 0: no samples
  std::uint64_t seed = 0;
  std::vector<SampledParameter> sampled;  // in key order
  // The run's length and step, as tumble run's --steps / --duration / --dt.
  std::optional<long> steps;
  std::optional<double> duration;
  std::optional<double> time_step;
};

struct SweepTask {
  long id = 0;
  nlohmann::json overrides = nlohmann::json::object();  // --set path -> value
};

// Reads and validates a SPEC file; throws SceneError.
SweepSpec load_sweep_spec(const std::filesystem::path& path);
// The spec with its scene made absolute, as DIR/sweep.json keeps it (load_sweep_spec reads it).
nlohmann::json sweep_spec_json(const SweepSpec& spec);

// Grid points × samples, ids 0..n-1 in that order (every grid point gets the same samples: common
// random numbers). Sample s draws its parameters in key order from SplitMix64 seeded with
// h(h(seed) ^ s), h one SplitMix64 output: a sample does not depend on the count, and other
// seeds give other samples.
std::vector<SweepTask> expand_tasks(const SweepSpec& spec);

// The parameter names, in summary.csv's column order: grid keys, then sampled keys.
std::vector<std::string> parameter_names(const SweepSpec& spec);

// tasks.jsonl: one {"id": N, "overrides": {...}} per line.
std::string tasks_jsonl(const std::vector<SweepTask>& tasks);
std::vector<SweepTask> read_tasks_jsonl(const std::filesystem::path& path);

// A task's run folder, DIR/runs/<id zero-padded to 4 digits>.
std::filesystem::path task_directory(const std::filesystem::path& sweep_directory, long id);

// `tumble run` arguments (after the program name) that run one task into its folder.
std::vector<std::string> task_run_arguments(const SweepSpec& spec, const SweepTask& task,
                                            const std::filesystem::path& sweep_directory);

// The status in the task's run.json ("missing" when there is none or it cannot be read).
std::string task_status(const std::filesystem::path& run_directory);

// summary.csv: one row per task (docs/sweeps.md lists the columns).
std::string sweep_summary_csv(const SweepSpec& spec, const std::vector<SweepTask>& tasks,
                              const std::filesystem::path& sweep_directory);

}  // namespace tumble
