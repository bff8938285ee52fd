// Checkpoints: DIR/checkpoint, written by `tumble run --checkpoint-every N` (or the scene key
// output.checkpoint_every) and read by `tumble resume DIR` (docs/scenes.md, "Checkpoint and
// resume").
//
// A checkpoint holds the simulation's state after a step (Simulation::save_state, bit for bit),
// the run's totals so far, and a hash of the scene as run (its settings with defaults, and the
// version), so that a checkpoint of another scene or version is refused. It is replaced
// atomically (written under a temporary name, flushed to disk, renamed), so a run killed at any
// moment leaves the previous checkpoint or the new one, never a torn one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "tumble/io/output_writer.hpp"
#include "tumble/io/scene.hpp"

namespace tumble {

struct Checkpoint {
  std::uint64_t scene_hash = 0;
  long step = 0;  // the state is the one after this step
  RunTotals totals;
  std::string state;  // Simulation::save_state()
};

// FNV-1a of the scene's settings (the scene as run) and the version.
std::uint64_t scene_hash(const Scene& scene);

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint);
// Throws RunOutputError (io/energy_report.hpp) naming the file when it is not a checkpoint.
Checkpoint read_checkpoint(const std::filesystem::path& file);

// Cuts a CSV that tumble run writes (first column: step) back to the rows of steps <= last_step,
// dropping also the rows of step `drop_step` (at most last_step) and an incomplete last line:
// what a run that had stopped after last_step would have written. The file is truncated in
// place (the kept rows are a prefix). Returns the step of the last row kept (-1: none).
long truncate_csv_rows(const std::filesystem::path& file, long last_step,
                       std::optional<long> drop_step = std::nullopt);

}  // namespace tumble
