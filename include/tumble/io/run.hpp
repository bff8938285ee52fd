// A run to an output directory: the loop that `tumble run` and the Python `Simulation.run` share.
//
// Steps the simulation, writes each step's rows (io/output_writer.hpp), keeps run.json's totals,
// and ends the run on the first failed step under solver.on_failure = "stop" or when the caller
// asks to stop (a signal). The writer must already have written run.json "running".
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "tumble/io/output_writer.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {

enum class RunStatus { completed, interrupted, failed };

struct RunOutcome {
  RunStatus status = RunStatus::completed;
  RunTotals totals;
  long last_step = 0;  // the simulation's step count when the run ended
};

struct RunCallbacks {
  // Asked after each step (and its output); true ends the run as "interrupted".
  std::function<bool()> stop_requested;
  // After each step that did not converge, with the user's one-line reason.
  std::function<void(long step, double time, const std::string& reason)> failed_step;
  // After each step: steps done of `steps`, wall seconds so far.
  std::function<void(long done, long steps, double wall_seconds)> progress;
};

struct RunPlan {
  long last_step = 0;            // the run ends after the step that brings the step count here
  long output_every = 1;         // trajectory rows at step counts divisible by this, and the last
  long checkpoint_every = 0;     // DIR/checkpoint at step counts divisible by this (0: none), and
                                 // when the run ends or is interrupted
  std::uint64_t scene_hash = 0;  // io/checkpoint.hpp
  bool initial_rows = true;      // rows for the current state first (false: a resumed run's)
  RunTotals totals;              // so far (a resumed run's, from its checkpoint)
};

// Steps the simulation from its current state up to plan.last_step. An exception from a step is
// rethrown after run.json says "failed".
RunOutcome run_steps(Simulation& simulation, OutputWriter& writer, const RunPlan& plan,
                     const RunCallbacks& callbacks);

const char* to_string(RunStatus status);

}  // namespace tumble
