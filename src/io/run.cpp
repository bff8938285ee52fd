#include "tumble/io/run.hpp"

#include <chrono>

namespace tumble {

const char* to_string(RunStatus status) {
  switch (status) {
    case RunStatus::completed:
      return "completed";
    case RunStatus::interrupted:
      return "interrupted";
    case RunStatus::failed:
      return "failed";
  }
  return "failed";
}

RunOutcome run_steps(Simulation& simulation, OutputWriter& writer, long steps, long output_every,
                     const RunCallbacks& callbacks) {
  const FailurePolicy on_failure = simulation.world().settings.on_failure;
  RunOutcome outcome;
  RunTotals& totals = outcome.totals;
  const auto start = std::chrono::steady_clock::now();
  auto wall = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto finish = [&](RunStatus status, const std::string& message = "") {
    totals.wall_seconds = wall();
    outcome.status = status;
    outcome.last_step = simulation.world().step;
    writer.write_summary(to_string(status), totals, simulation.symbolic_analyses(), message);
    return outcome;
  };
  long attempted = simulation.world().step;  // the step being made (for an exception's message)
  try {
    writer.write_step(simulation, StepReport{}, true);
    for (long step = 1; step <= steps; ++step) {
      attempted = simulation.world().step + 1;
      const StepReport report = simulation.step();
      totals.steps = step;
      totals.newton_iterations += report.newton.iterations;
      totals.line_search_steps += report.newton.line_search_steps;
      totals.friction_lag_capped_steps += report.friction_lag_capped > 0 ? 1 : 0;
      const bool failed = !report.newton.converged;
      // The last step, and a step after which the run ends, always gets its trajectory rows.
      const bool stop_requested = callbacks.stop_requested && callbacks.stop_requested();
      const bool stopping = stop_requested || (failed && on_failure == FailurePolicy::stop);
      writer.write_step(simulation, report, step % output_every == 0 || step == steps || stopping);
      if (failed) {
        ++totals.nonconverged_steps;
        const std::string reason = simulation.failure_message(report);
        if (totals.failures.size() < RunTotals::kListedFailures)
          totals.failures.push_back({simulation.world().step, simulation.world().time, reason});
        if (callbacks.failed_step)
          callbacks.failed_step(simulation.world().step, simulation.world().time, reason);
        if (on_failure == FailurePolicy::stop)
          return finish(RunStatus::failed, "step " + std::to_string(simulation.world().step) +
                                               " did not converge: " + reason);
      }
      if (stop_requested) return finish(RunStatus::interrupted);
      if (callbacks.progress) callbacks.progress(step, steps, wall());
    }
  } catch (const std::exception& e) {
    finish(RunStatus::failed, "step " + std::to_string(attempted) + ": " + e.what());
    throw;
  }
  return finish(RunStatus::completed);
}

}  // namespace tumble
