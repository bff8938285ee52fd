// A run to an output directory: the loop that `tumble run` and the Python `Simulation.run` share.
//
// Steps the simulation, writes each step's rows (io/output_writer.hpp), keeps run.json's totals,
// and ends the run on the first failed step under solver.on_failure = "stop" or when the caller
// asks to stop (a signal). The writer must already have written run.json "running".
#pragma once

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

// Runs `steps` steps from the simulation's current state, writing the current state first as
// the run's initial rows. An exception from a step is rethrown after run.json says "failed".
RunOutcome run_steps(Simulation& simulation, OutputWriter& writer, long steps, long output_every,
                     const RunCallbacks& callbacks);

const char* to_string(RunStatus status);

}  // namespace tumble
