// `tumble sweep`: parameter sweeps and ensembles, run by a local pool of `tumble run` processes
// or as a Slurm job array (docs/sweeps.md). The SPEC, its tasks and the summary are io's
// (tumble/io/sweep.hpp); this file runs them.
#pragma once

#include <string>
#include <vector>

namespace tumble::cli {

struct SweepOptions {
  std::string spec;    // SPEC file (a new or resumed sweep)
  std::string output;  // -o DIR
  std::string executor = "local";
  int jobs = 0;  // local: worker processes (0: the core count); slurm: the array's % throttle
  std::vector<std::string> slurm_args;  // extra sbatch options
  bool no_wait = false;                 // slurm: submit and return
  std::string collect;                  // --collect DIR
  std::vector<std::string> plot;        // --plot DIR X Y
  std::vector<std::string> task;        // --task DIR ID (what sweep.sbatch runs)
};

// Returns the exit code: 0 when every task completed; 3 when a task did not (its run failed or
// did not converge; summary.csv is written all the same); 2 for a bad SPEC, a task whose scene
// is invalid, or a DIR that holds another sweep; 128 + signal when interrupted.
int sweep(const SweepOptions& options);

}  // namespace tumble::cli
