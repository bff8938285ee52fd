#include "tumble/io/run.hpp"

#include <chrono>

#include "tumble/io/checkpoint.hpp"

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

RunOutcome run_steps(Simulation& simulation, OutputWriter& writer, const RunPlan& plan,
                     const RunCallbacks& callbacks) {
  const FailurePolicy on_failure = simulation.world().settings.on_failure;
  RunOutcome outcome;
  RunTotals& totals = outcome.totals;
  totals = plan.totals;
  const double wall_before = totals.wall_seconds;
  const auto start = std::chrono::steady_clock::now();
  auto wall = [&] {
    return wall_before +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto checkpoint = [&] {
    if (plan.checkpoint_every <= 0) return;
    writer.sync();  // the checkpoint is never ahead of the rows on disk
    totals.wall_seconds = wall();
    write_checkpoint(writer.directory() / "checkpoint",
                     {plan.scene_hash, simulation.world().step, totals, simulation.save_state()});
  };
  auto finish = [&](RunStatus status, const std::string& message = "") {
    totals.wall_seconds = wall();
    outcome.status = status;
    outcome.last_step = simulation.world().step;
    writer.write_summary(to_string(status), totals, simulation.symbolic_analyses(), message);
    return outcome;
  };
  const long first = simulation.world().step;
  long attempted = first;  // the step being made (for an exception's message)
  try {
    if (plan.initial_rows) writer.write_step(simulation, StepReport{}, true);
    while (simulation.world().step < plan.last_step) {
      attempted = simulation.world().step + 1;
      const StepReport report = simulation.step();
      const long step = simulation.world().step;
      ++totals.steps;
      totals.newton_iterations += report.newton.iterations;
      totals.line_search_steps += report.newton.line_search_steps;
      totals.friction_lag_capped_steps += report.friction_lag_capped > 0 ? 1 : 0;
      totals.split_steps += report.step_splits > 0 ? 1 : 0;
      totals.euler_fallback_steps += report.euler_fallbacks > 0 ? 1 : 0;
      totals.restitution_impacts += report.restitution_impacts;
      totals.landing_restart_steps += report.landing_restarts > 0 ? 1 : 0;
      totals.stage_seconds.add(report);
      const bool failed = !report.newton.converged;
      // The last step, and a step after which the run ends, always gets its trajectory rows.
      const bool stop_requested = callbacks.stop_requested && callbacks.stop_requested();
      const bool stopping = stop_requested || (failed && on_failure == FailurePolicy::stop);
      writer.write_step(simulation, report,
                        step % plan.output_every == 0 || step == plan.last_step || stopping);
      if (failed) {
        ++totals.nonconverged_steps;
        const std::string reason = simulation.failure_message(report);
        if (totals.failures.size() < RunTotals::kListedFailures)
          totals.failures.push_back({step, simulation.world().time, reason});
        if (callbacks.failed_step) callbacks.failed_step(step, simulation.world().time, reason);
        if (on_failure == FailurePolicy::stop)
          return finish(RunStatus::failed,
                        "step " + std::to_string(step) + " did not converge: " + reason);
      }
      if (stop_requested) {
        checkpoint();
        return finish(RunStatus::interrupted);
      }
      if (plan.checkpoint_every > 0 && step % plan.checkpoint_every == 0 && step < plan.last_step)
        checkpoint();
      if (callbacks.progress) callbacks.progress(step - first, plan.last_step - first, wall());
    }
    checkpoint();
  } catch (const std::exception& e) {
    finish(RunStatus::failed, "step " + std::to_string(attempted) + ": " + e.what());
    throw;
  }
  return finish(RunStatus::completed);
}

}  // namespace tumble
