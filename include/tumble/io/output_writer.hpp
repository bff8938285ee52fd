// Streams a run's results to a directory, row by row:
//   trajectory.csv  step,time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz   (one row per body per
//   output step) energy.csv
//   step,time,kinetic,potential,total,gravity,spring,force,px,py,pz,Lx,Ly,Lz,
//                   newton_iterations,gradient_norm,line_search_steps,step_seconds,
//                   contact,contacts,min_gap,joint_error,Lcx,Lcy,Lcz   (one row per step)
//   contacts.csv    step,time,body_a,body_b,px,py,pz,nx,ny,nz,gap,normal_force,fx,fy,fz
//   joints.csv      step,time,joint,fx,fy,fz,tx,ty,tz   (both with output.forces only: one row
//                   per contact pair / joint at each output step)
//   run.json        scene, settings in force, version, status and totals
// Each step's rows are written with one call and flushed, so a run that is stopped leaves complete
// rows up to its last finished step. run.json is replaced atomically (write + rename).
// Numbers are printed with 17 significant digits (round-trip exact), so identical runs give
// byte-identical files (energy.csv differs only in step_seconds).
#pragma once

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"

namespace tumble {

// One column of energy.csv for the state after `report`. The file's header is the names in this
// order; a count (`integer`) holds a whole number, which %.17g prints without a decimal point.
struct EnergyColumn {
  const char* name;
  double value;
  bool integer = false;
};
std::vector<EnergyColumn> energy_columns(const EnergyReport& energies, const StepReport& report,
                                         long step, double time);

// A step that did not converge, as run.json lists it.
struct FailedStep {
  long step = 0;
  double time = 0.0;   // s, at the end of the step
  std::string reason;  // failure_message (sim/simulation.hpp)
};

struct RunTotals {
  // run.json lists the first this many failed steps (a long "continue" run keeps its size).
  static constexpr size_t kListedFailures = 100;
  long steps = 0;
  long newton_iterations = 0;
  long line_search_steps = 0;
  long nonconverged_steps = 0;
  long friction_lag_capped_steps = 0;  // steps whose friction lag hit contact.max_solves
  long split_steps = 0;                // steps taken in parts (solver.max_step_splits)
  long euler_fallback_steps = 0;       // BDF2 and trapezoidal steps made again by implicit Euler
  long restitution_impacts = 0;        // contact rows that struck with restitution (StepReport)
  long landing_restart_steps = 0;      // steps whose second solve restarted (StepReport)
  double wall_seconds = 0.0;
  // Where the steps' wall time went (StepReport's timers summed over the steps, all attempts and
  // solves of each), s. `step` is the time inside Simulation::step; the stages are parts of it
  // and add up to at most it: the rest is prediction, velocity update and the solves' own
  // bookkeeping. Output and checkpoints are in wall_seconds only.
  struct StageSeconds {
    double step = 0.0;
    double collision = 0.0;      // contact pairs, exact distances, time of impact, friction lag
    double assembly = 0.0;       // every term's gradient and Hessian into the Newton system
    double analysis = 0.0;       // the pattern compared, CHOLMOD's analysis when it changed
    double factorization = 0.0;  // CHOLMOD's numeric factorisations
    double solve = 0.0;          // back-substitutions: Newton and prox-step directions
    double gap_limit = 0.0;      // the gap-limited directions (their pair queries: collision)
    double line_search = 0.0;    // the trials' energies
    double restitution = 0.0;    // the restitution stage
    void add(const StepReport& report);
  };
  StageSeconds stage_seconds;
  std::vector<FailedStep> failures;  // the first kListedFailures
};

// run.json's and the checkpoint's form of RunTotals::StageSeconds: an object of the names above;
// a missing name reads as 0 (checkpoints written before 2026-12-25).
nlohmann::json stage_seconds_json(const RunTotals::StageSeconds& seconds);
RunTotals::StageSeconds stage_seconds_from_json(const nlohmann::json& object);

class OutputWriter {
 public:
  // Creates the directory, removes an earlier run's checkpoint and writes the CSV headers; with
  // `append` (a resumed run) the CSVs are opened for appending instead, headers and rows kept.
  // Throws std::runtime_error on I/O failure.
  OutputWriter(const std::filesystem::path& directory, const Scene& scene, bool append = false);
  ~OutputWriter();
  OutputWriter(const OutputWriter&) = delete;
  OutputWriter& operator=(const OutputWriter&) = delete;

  // Rows for the state after `report` (step 0: the initial state, with an empty report).
  void write_step(const Simulation& simulation, const StepReport& report, bool trajectory_row);
  // Only the trajectory (and force) rows of the current state: a resumed run whose end is its
  // checkpoint's step, which the run it resumes had not written as the last.
  void write_state_rows(const Simulation& simulation);
  // The CSVs flushed to disk (fdatasync): before a checkpoint, so that it is never ahead of them.
  void sync();
  // status: "running", "completed", "interrupted" or "failed".
  void write_summary(const std::string& status, const RunTotals& totals, int symbolic_analyses,
                     const std::string& message = "");
  const std::filesystem::path& directory() const { return directory_; }

 private:
  std::filesystem::path directory_;
  nlohmann::json scene_info_;
  void write_forces(const Simulation& simulation, const std::string& prefix);
  std::FILE* trajectory_ = nullptr;
  std::FILE* energy_ = nullptr;
  std::FILE* contacts_ = nullptr;  // output.forces only
  std::FILE* joints_ = nullptr;
  std::vector<std::string> body_names_;  // "world" for kWorld, indexed from -1
  std::string buffer_;
};

}  // namespace tumble
