// Reading a run's trajectory.csv (written by `tumble run`, columns in docs/scenes.md) back as
// numbers: what `tumble view` and `tumble export --gltf` draw.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace tumble {

// The output steps of trajectory.csv, each with one state per body in scene order.
struct Trajectory {
  // The numeric columns of a row, in file order after `step`, `time` and `body`.
  static constexpr std::array<std::string_view, 13> kStateColumns = {
      "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"};
  static constexpr std::size_t kStateSize = kStateColumns.size();

  std::vector<std::string> bodies;
  std::vector<long> steps;    // strictly increasing
  std::vector<double> times;  // s
  // states[(frame * bodies.size() + body) * kStateSize + k]: kStateColumns[k] of that body at
  // steps[frame].
  std::vector<double> states;

  std::size_t frames() const { return steps.size(); }
  const double* state(std::size_t frame, std::size_t body) const {
    return states.data() + (frame * bodies.size() + body) * kStateSize;
  }
};

// What to do with a last step that lacks rows (or a last line without its '\n'): an error, or,
// for the file of a run still being written, the output steps before it.
enum class TrajectoryEnd { complete, drop_partial_step };

// Parses trajectory.csv text: the header `step,time,body,x,...,wz` (extra columns after these are
// ignored), then for each output step one row per body of `bodies` (at least one body), in that
// order, with finite numbers and whole steps from 0 to 1e15; at least one step. A last line
// without its '\n' is read as any other under TrajectoryEnd::complete (a cut number in it may
// still parse), dropped under drop_partial_step. `source` names the text in the RunOutputError
// (energy_report.hpp) thrown for anything else ("out/trajectory.csv: line 7: column qw: expected
// a finite number, got 'x'").
Trajectory parse_trajectory_csv(std::string_view text, const std::vector<std::string>& bodies,
                                const std::string& source,
                                TrajectoryEnd end_rule = TrajectoryEnd::complete);

// Reads and parses the file. Throws std::runtime_error when it cannot be read and RunOutputError
// when it is malformed.
Trajectory read_trajectory_csv(const std::filesystem::path& path,
                               const std::vector<std::string>& bodies,
                               TrajectoryEnd end_rule = TrajectoryEnd::complete);

}  // namespace tumble
