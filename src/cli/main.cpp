// The `tumble` command: run a scene headless, check it, report on a run, or sweep parameters
// (sweep.hpp has its own exit codes).
//
// Exit codes: 0 success; 1 I/O or internal error; 2 bad input (scene, mesh, options);
// 3 a step did not converge under solver.on_failure = "stop"; 128 + signal when stopped by
// SIGINT (130) or SIGTERM (143), after finishing and writing the current step.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "report.hpp"
#include "sweep.hpp"
#include "tumble/body/mesh.hpp"
#include "tumble/collision/collision_world.hpp"
#include "tumble/io/checkpoint.hpp"
#include "tumble/io/energy_report.hpp"
#include "tumble/io/output_writer.hpp"
#include "tumble/io/run.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/threads.hpp"
#include "view.hpp"

namespace {

constexpr int kExitIoError = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitNotConverged = 3;

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int signal) {
  g_stop_signal = signal;
}

struct RunOptions {
  std::string scene;
  std::string output;
  tumble::SceneOverrides overrides;
  std::optional<long> checkpoint_every;  // --checkpoint-every: output.checkpoint_every
};

struct ResumeOptions {
  std::string directory;
  std::optional<long> steps;
  std::optional<double> duration;
};

const char* joint_type_name(tumble::JointType type) {
  switch (type) {
    case tumble::JointType::ball:
      return "ball";
    case tumble::JointType::hinge:
      return "hinge";
    case tumble::JointType::slider:
      return "slider";
    case tumble::JointType::fixed:
      return "fixed";
  }
  return "?";
}

// `check` prints values below this as 0: rounding (2.2e-16 rad for a closed hinge) is noise to a
// reader (m or rad).
constexpr double kPrintedZero = 1e-12;
double tidy(double value) {
  return std::abs(value) < kPrintedZero ? 0.0 : value;
}

// Pairs listed by `check` with their smallest initial gap; more are counted, not listed.
constexpr size_t kListedGapPairs = 20;

// The joints (type, bodies, anchor, axis and coordinate in the world at the initial state), the
// springs, the ground, the materials and the initial gaps.
void print_joints_ground_and_gap(const tumble::Scene& scene) {
  const tumble::World& world = scene.world;
  auto body_name = [&](int body) {
    return body == tumble::kWorld ? std::string("world")
                                  : world.bodies[static_cast<size_t>(body)].name;
  };
  const tumble::Poses poses = tumble::current_poses(world);
  for (const tumble::JointConstraintTerm& joint : world.terms.joints) {
    const tumble::JointAnchor& a = joint.a;
    Eigen::Vector3d anchor = a.point;
    Eigen::Vector3d axis = a.frame.col(2);
    if (a.body != tumble::kWorld) {
      const tumble::BodyPose& pose = poses[static_cast<size_t>(a.body)];
      anchor = pose.x + pose.rotation() * a.point;
      axis = pose.rotation() * a.frame.col(2);
    }
    std::printf("  joint %-6s %s - %s  anchor (%.6g, %.6g, %.6g) m", joint_type_name(joint.type),
                body_name(a.body).c_str(), body_name(joint.b.body).c_str(), tidy(anchor.x()),
                tidy(anchor.y()), tidy(anchor.z()));
    if (joint.type == tumble::JointType::hinge || joint.type == tumble::JointType::slider) {
      const bool hinge = joint.type == tumble::JointType::hinge;
      // Unwrapped about the reference a limit, motor or drive of this joint keeps (a hinge placed
      // at `initial` 4 rad prints 4, not 4 - 2π); wrapped to (-π, π] without one.
      double reference = 0.0;
      const int index = static_cast<int>(&joint - world.terms.joints.data());
      for (const tumble::JointLimitTerm& term : world.terms.joint_limits)
        if (term.coordinate.joint == index) reference = term.data.reference;
      for (const tumble::JointMotorTerm& term : world.terms.joint_motors)
        if (term.coordinate.joint == index) reference = term.data.reference;
      for (const tumble::JointSpringTerm& term : world.terms.joint_springs)
        if (term.coordinate.joint == index) reference = term.data.reference;
      const tumble::JointCoordinate coordinate{joint.type, joint.a, joint.b};
      std::printf("  axis (%.6g, %.6g, %.6g)  %s %.6g %s", tidy(axis.x()), tidy(axis.y()),
                  tidy(axis.z()), hinge ? "angle" : "position",
                  tidy(coordinate.value(poses, reference)), hinge ? "rad" : "m");
    }
    std::printf("\n");
  }
  for (const tumble::SpringTerm& spring : world.terms.springs)
    std::printf("  spring %s - %s  stiffness %.6g N/m  rest length %.6g m  length %.6g m\n",
                body_name(spring.a.body).c_str(), body_name(spring.b.body).c_str(),
                spring.stiffness, spring.rest_length, spring.length(poses));
  // A material's restitution is shown where it is not 0 (the default).
  auto restitution_text = [](double e) {
    char text[64] = "";
    if (e > 0.0) std::snprintf(text, sizeof text, " restitution %.6g", e);
    return std::string(text);
  };
  if (world.ground)
    std::printf("  ground: height %.6g m, normal (%.6g, %.6g, %.6g), friction %.6g%s\n",
                world.ground->height, world.ground->normal.x(), world.ground->normal.y(),
                world.ground->normal.z(), world.ground_friction,
                restitution_text(world.ground_restitution).c_str());
  else
    std::printf("  ground: none\n");
  // The materials the bodies use, with the friction and restitution in force (settings: every
  // body's material is filled in).
  std::map<std::string, std::pair<double, double>> materials;
  const nlohmann::json& body_settings = scene.settings["bodies"];
  for (size_t i = 0; i < world.bodies.size() && i < body_settings.size(); ++i)
    materials[body_settings[i].value("material", std::string("default"))] = {
        world.bodies[i].friction, world.bodies[i].restitution};
  std::string used;
  for (const auto& [name, material] : materials) {
    char text[64];
    std::snprintf(text, sizeof text, " %.6g", material.first);
    used +=
        (used.empty() ? "" : ", ") + name + " friction" + text + restitution_text(material.second);
  }
  if (!used.empty()) std::printf("  materials: %s\n", used.c_str());
  tumble::World copy = world;
  const tumble::Simulation simulation(std::move(copy));
  // The smallest gap of each body pair within the activation distance, smallest first.
  std::map<std::pair<int, int>, double> pair_gaps;
  for (const tumble::ContactForce& contact : simulation.contact_forces()) {
    const auto key = std::make_pair(contact.body_a, contact.body_b);
    const auto found = pair_gaps.find(key);
    if (found == pair_gaps.end() || contact.gap < found->second) pair_gaps[key] = contact.gap;
  }
  std::vector<std::pair<double, std::pair<int, int>>> nearest;
  for (const auto& [pair, gap] : pair_gaps) nearest.emplace_back(gap, pair);
  std::sort(nearest.begin(), nearest.end());
  for (size_t i = 0; i < std::min(nearest.size(), kListedGapPairs); ++i)
    std::printf("  gap %s - %s  %.6g m\n", body_name(nearest[i].second.first).c_str(),
                body_name(nearest[i].second.second).c_str(), nearest[i].first);
  if (nearest.size() > kListedGapPairs)
    std::printf("  ... and %zu more pairs within contact.activation_distance\n",
                nearest.size() - kListedGapPairs);
  const double gap = simulation.energies().min_gap;
  if (std::isfinite(gap))
    std::printf("  smallest initial gap: %.6g m (contact.activation_distance %.6g m)\n", gap,
                world.contact.activation_distance);
  else
    std::printf("  smallest initial gap: none within contact.activation_distance (%.6g m)\n",
                world.contact.activation_distance);
}

void print_body_table(const tumble::Scene& scene) {
  std::printf("%s: %zu bodies, %zu joints, %zu springs, %zu forces; h = %g s, %ld steps\n",
              scene.path.c_str(), scene.world.bodies.size(), scene.world.terms.joints.size(),
              scene.world.terms.springs.size(), scene.world.terms.forces.size(),
              scene.world.settings.time_step, scene.steps);
  if (!scene.description.empty()) std::printf("  %s\n", scene.description.c_str());
  std::optional<tumble::CollisionWorld> collision;  // built for the first mesh body
  for (const tumble::RigidBody& body : scene.world.bodies) {
    const Eigen::Vector3d& c = body.center_of_mass;
    const Eigen::Matrix3d& I = body.inertia;
    std::printf(
        "  %-16s %-6s mass %.6g kg  com (%.6g, %.6g, %.6g) m  inertia about com "
        "[%.6g %.6g %.6g; %.6g %.6g %.6g; %.6g %.6g %.6g] kg m^2\n",
        body.name.c_str(), body.fixed ? "fixed" : "free", body.mass, c.x(), c.y(), c.z(), I(0, 0),
        I(0, 1), I(0, 2), I(1, 0), I(1, 1), I(1, 2), I(2, 0), I(2, 1), I(2, 2));
    if (const auto* mesh = std::get_if<tumble::MeshShape>(&body.shape)) {
      const int index = static_cast<int>(&body - scene.world.bodies.data());
      if (!collision) collision.emplace(scene.world.bodies, std::nullopt);
      if (const auto stats = collision->mesh_statistics(index))
        std::printf("  %-16s collides as its %d triangles (BVH of %d nodes)\n", "",
                    stats->triangles, stats->bvh_nodes);
      else
        std::printf("  %-16s collides as its convex hull (%zu of the mesh's %zu vertices)\n", "",
                    tumble::convex_hull(mesh->mesh.vertices).vertices.size(),
                    mesh->mesh.vertices.size());
    }
  }
  print_joints_ground_and_gap(scene);
}

// The callbacks of a run on the command line: signals, failure lines, a progress line on a
// terminal.
tumble::RunCallbacks command_line_callbacks(const tumble::Simulation& simulation) {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  tumble::RunCallbacks callbacks;
  callbacks.stop_requested = [] { return g_stop_signal != 0; };
  callbacks.failed_step = [](long step, double time, const std::string& reason) {
    std::fprintf(stderr, "tumble: step %ld (t = %.6g s) did not converge: %s\n", step, time,
                 reason.c_str());
  };
  if (isatty(STDERR_FILENO) != 0)
    callbacks.progress = [&simulation](long done, long steps, double wall) {
      if (done % 10 == 0 || done == steps)
        std::fprintf(stderr, "\rstep %ld/%ld  t = %.4g s  %.1f steps/s   ", done, steps,
                     simulation.world().time, static_cast<double>(done) / std::max(wall, 1e-9));
    };
  return callbacks;
}

int finish_run(const tumble::RunOutcome& outcome, const std::filesystem::path& directory) {
  if (isatty(STDERR_FILENO) != 0) std::fprintf(stderr, "\n");
  switch (outcome.status) {
    case tumble::RunStatus::failed:
      return kExitNotConverged;
    case tumble::RunStatus::interrupted:
      std::fprintf(stderr, "\ntumble: stopped by signal %d after step %ld; output in %s\n",
                   static_cast<int>(g_stop_signal), outcome.last_step, directory.c_str());
      return 128 + static_cast<int>(g_stop_signal);
    case tumble::RunStatus::completed:
      break;
  }
  // A step the run's integrator could not make, made by implicit Euler instead, is said: the
  // trajectory is then first order (and dissipative) in those steps.
  const std::string fallbacks = outcome.totals.euler_fallback_steps > 0
                                    ? ", " + std::to_string(outcome.totals.euler_fallback_steps) +
                                          " made again by implicit Euler"
                                    : "";
  std::fprintf(
      stderr,
      "tumble: %ld steps in %.3f s (%ld Newton iterations, %ld not converged%s); output in %s\n",
      outcome.totals.steps, outcome.totals.wall_seconds, outcome.totals.newton_iterations,
      outcome.totals.nonconverged_steps, fallbacks.c_str(), directory.c_str());
  return 0;
}

int run(const RunOptions& options) {
  // --checkpoint-every is output.checkpoint_every: validated like it, and recorded in run.json's
  // settings, so that a resumed run keeps checkpointing.
  tumble::SceneOverrides overrides = options.overrides;
  if (options.checkpoint_every)
    overrides.assignments.push_back("output.checkpoint_every=" +
                                    std::to_string(*options.checkpoint_every));
  tumble::Scene scene = tumble::load_scene(options.scene, overrides);
  const std::filesystem::path directory =
      options.output.empty()
          ? std::filesystem::path("out") / std::filesystem::path(options.scene).stem()
          : std::filesystem::path(options.output);
  tumble::OutputWriter writer(directory, scene);
  // run.json says "running" from the moment the CSVs are (re)created, and "failed" whenever the
  // run ends by an exception, so it never describes an earlier run.
  writer.write_summary("running", tumble::RunTotals{}, 0);
  std::unique_ptr<tumble::Simulation> simulation;
  tumble::RunPlan plan;
  plan.last_step = scene.steps;
  plan.output_every = scene.output_every;
  plan.checkpoint_every = scene.checkpoint_every;
  plan.scene_hash = tumble::scene_hash(scene);
  try {
    simulation = std::make_unique<tumble::Simulation>(std::move(scene.world));
  } catch (const std::exception& e) {
    writer.write_summary("failed", tumble::RunTotals{}, 0, std::string("step 0: ") + e.what());
    throw;
  }
  const tumble::RunOutcome outcome =
      tumble::run_steps(*simulation, writer, plan, command_line_callbacks(*simulation));
  return finish_run(outcome, directory);
}

// `tumble resume DIR`: the scene as run.json recorded it, the state of DIR/checkpoint, the CSVs
// cut back to the checkpoint's step, and the run continued in place.
int resume(const ResumeOptions& options) {
  namespace fs = std::filesystem;
  const fs::path directory = options.directory;
  const fs::path run_json = directory / "run.json";
  tumble::Scene scene = tumble::load_run_scene(directory);
  if (!fs::exists(directory / "checkpoint"))
    throw tumble::SceneError((directory / "checkpoint").string() +
                             ": no checkpoint (run with --checkpoint-every N or "
                             "output.checkpoint_every)");
  const std::uint64_t hash = tumble::scene_hash(scene);
  tumble::Checkpoint checkpoint;
  try {
    checkpoint = tumble::read_checkpoint(directory / "checkpoint");
  } catch (const tumble::RunOutputError& e) {
    throw tumble::SceneError(e.what());
  }
  if (checkpoint.scene_hash != hash)
    throw tumble::SceneError((directory / "checkpoint").string() +
                             ": a checkpoint of another scene or version than " +
                             run_json.string() + " records");
  long last_step = scene.steps;
  if (options.steps) last_step = *options.steps;
  if (options.duration) {
    try {
      last_step = tumble::steps_for_duration(*options.duration, scene.world.settings.time_step);
    } catch (const std::invalid_argument& e) {
      throw tumble::SceneError(std::string("--duration: ") + e.what());
    }
  }
  if (last_step < checkpoint.step)
    throw tumble::SceneError("--steps/--duration: the checkpoint is at step " +
                             std::to_string(checkpoint.step) + ", after " +
                             std::to_string(last_step));
  auto simulation = std::make_unique<tumble::Simulation>(std::move(scene.world));
  try {
    simulation->load_state(checkpoint.state);
  } catch (const std::invalid_argument& e) {
    throw tumble::SceneError((directory / "checkpoint").string() + ": " + e.what());
  }
  // The files as a run that stopped after the checkpoint's step would have left them: its
  // trajectory rows exist only at output steps (a row an interrupted run added at its last step
  // goes).
  const long k = checkpoint.step;
  const std::optional<long> off_schedule =
      k % scene.output_every != 0 && k != last_step ? std::optional<long>(k) : std::nullopt;
  // A run whose new end is the checkpoint's step gets that step's trajectory rows as its last
  // (written below unless they are there).
  const bool end_here = k == last_step && k % scene.output_every != 0;
  const std::optional<long> drop = end_here ? std::optional<long>(k) : off_schedule;
  tumble::truncate_csv_rows(directory / "trajectory.csv", k, drop);
  if (tumble::truncate_csv_rows(directory / "energy.csv", k) != k)
    throw tumble::SceneError((directory / "energy.csv").string() + ": ends before step " +
                             std::to_string(k) + " of DIR/checkpoint (the files were changed)");
  if (scene.output_forces) {
    tumble::truncate_csv_rows(directory / "contacts.csv", k, drop);
    tumble::truncate_csv_rows(directory / "joints.csv", k, drop);
  }
  tumble::OutputWriter writer(directory, scene, /*append=*/true);
  if (end_here) writer.write_state_rows(*simulation);
  writer.write_summary("running", checkpoint.totals, 0);
  tumble::RunPlan plan;
  plan.last_step = last_step;
  plan.output_every = scene.output_every;
  plan.checkpoint_every =
      scene.checkpoint_every > 0 ? scene.checkpoint_every : std::max<long>(1, last_step);
  plan.scene_hash = hash;
  plan.initial_rows = false;
  plan.totals = checkpoint.totals;
  std::fprintf(stderr, "tumble: resuming %s at step %ld of %ld\n", directory.c_str(), k, last_step);
  const tumble::RunOutcome outcome =
      tumble::run_steps(*simulation, writer, plan, command_line_callbacks(*simulation));
  return finish_run(outcome, directory);
}

}  // namespace

int main(int argc, char** argv) {
  // A reader that goes away (`tumble run SCENE 2>&1 | head -1`) must not kill the run with
  // SIGPIPE halfway (run.json left "running"): writes to the closed pipe fail with EPIPE instead
  // and are ignored (messages are lost, the output directory is complete).
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"Tumble: rigid bodies by implicit Newton steps on SO(3)", "tumble"};
  app.set_version_flag("--version", std::string("tumble ") + TUMBLE_VERSION);
  app.require_subcommand(1);

  RunOptions options;
  CLI::App* run_command =
      app.add_subcommand("run", "Simulate a scene headless and write CSV output");
  run_command->add_option("scene", options.scene, "Scene file (JSON)")->required();
  run_command->add_option("-o,--output", options.output,
                          "Output directory (default: out/<scene name>)");
  auto* steps = run_command->add_option("--steps", options.overrides.steps,
                                        "Number of steps (overrides the scene)");
  auto* duration = run_command->add_option("--duration", options.overrides.duration,
                                           "Simulated time in s (overrides the scene)");
  steps->excludes(duration);
  run_command->add_option("--dt", options.overrides.time_step,
                          "Time step in s (overrides time_step)");
  // One value per --set (repeat the option for more), so `--set k=v SCENE` keeps SCENE positional.
  run_command
      ->add_option("--checkpoint-every", options.checkpoint_every,
                   "Write DIR/checkpoint every N steps, for tumble resume (overrides "
                   "output.checkpoint_every; 0: none)")
      ->check(CLI::Range(0L, 1000000000L));
  int threads = 0;  // 0: every core (tumble::thread_count's default)
  const std::string threads_help =
      "Threads for collision queries, assembly and energies (default: OMP_NUM_THREADS, else "
      "every core); the trajectory is bitwise the same for any count";
  run_command->add_option("--threads", threads, threads_help)->check(CLI::Range(1, 4096));
  run_command
      ->add_option(
          "--set", options.overrides.assignments,
          "Override any scene key: path=value, e.g. solver.tolerance=1e-8 or bodies[0].mass=2")
      ->allow_extra_args(false);

  std::string check_scene;
  std::vector<std::string> check_assignments;
  CLI::App* check_command =
      app.add_subcommand("check", "Validate a scene and print its bodies with mass properties");
  check_command->add_option("scene", check_scene, "Scene file (JSON)")->required();
  check_command->add_option("--set", check_assignments, "Override a scene key: path=value")
      ->allow_extra_args(false);

  std::string report_directory;
  CLI::App* report_command = app.add_subcommand(
      "report", "Plot and summarise the energy of a run: DIR/energy.png, DIR/report.txt");
  report_command->add_option("dir", report_directory, "Output directory of tumble run")->required();

  ResumeOptions resume_options;
  std::string view_directory;
  std::optional<std::string> view_output;
  CLI::App* view_command = app.add_subcommand(
      "view", "Write DIR/view.html: the run in 3D with its energy plot, one file for any browser");
  view_command->add_option("dir", view_directory, "Output directory of tumble run")->required();
  view_command->add_option("-o,--output", view_output, "Page to write (default DIR/view.html)");

  std::string export_directory;
  std::optional<std::string> export_output;
  bool export_gltf = false;
  CLI::App* export_command = app.add_subcommand(
      "export", "Write the run in another format: --gltf, animated binary glTF 2.0");
  export_command->add_option("dir", export_directory, "Output directory of tumble run")->required();
  export_command->add_flag("--gltf", export_gltf, "DIR/trajectory.glb (binary glTF 2.0)")
      ->required();
  export_command->add_option("-o,--output", export_output,
                             "File to write (default DIR/trajectory.glb)");

  CLI::App* resume_command = app.add_subcommand(
      "resume", "Continue a run from DIR/checkpoint, in place (byte-identical output)");
  resume_command->add_option("dir", resume_options.directory, "Output directory of tumble run")
      ->required();
  resume_command->add_option("--threads", threads, threads_help)->check(CLI::Range(1, 4096));
  auto* resume_steps = resume_command->add_option(
      "--steps", resume_options.steps, "Run up to this step count (default: the scene's)");
  resume_command
      ->add_option("--duration", resume_options.duration,
                   "Run up to this simulated time in s (default: the scene's)")
      ->excludes(resume_steps);

  tumble::cli::SweepOptions sweep_options;
  CLI::App* sweep_command = app.add_subcommand(
      "sweep", "Run a parameter sweep or ensemble (docs/sweeps.md), locally or on Slurm");
  sweep_command->add_option("spec", sweep_options.spec, "Sweep SPEC file (JSON)");
  sweep_command->add_option("-o,--output", sweep_options.output, "Sweep directory");
  sweep_command->add_option("--executor", sweep_options.executor, "local (default) or slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  sweep_command
      ->add_option("--jobs", sweep_options.jobs,
                   "local: worker processes (default: the core count); slurm: tasks "
                   "running at once (the array's %% throttle)")
      ->check(CLI::Range(1, 100000));
  sweep_command
      ->add_option("--slurm-arg", sweep_options.slurm_args,
                   "An sbatch option, e.g. --slurm-arg=--partition=short (repeat for more)")
      ->allow_extra_args(false);
  sweep_command->add_flag("--no-wait", sweep_options.no_wait,
                          "slurm: submit and return (then tumble sweep --collect DIR)");
  auto* collect = sweep_command->add_option("--collect", sweep_options.collect,
                                            "Write DIR/summary.csv of a sweep's finished tasks");
  auto* plot = sweep_command
                   ->add_option("--plot", sweep_options.plot,
                                "DIR X Y: draw summary column Y against X into DIR/Y_vs_X.png")
                   ->expected(3);
  auto* task = sweep_command
                   ->add_option("--task", sweep_options.task,
                                "DIR ID: run one task (what DIR/sweep.sbatch runs)")
                   ->expected(2);
  collect->excludes(plot)->excludes(task);
  plot->excludes(task);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }

  try {
    if (threads > 0) tumble::set_thread_count(threads);
    if (run_command->parsed()) return run(options);
    if (report_command->parsed()) return tumble::cli::report(report_directory);
    if (sweep_command->parsed()) return tumble::cli::sweep(sweep_options);
    if (resume_command->parsed()) return resume(resume_options);
    if (view_command->parsed()) return tumble::cli::view(view_directory, view_output);
    if (export_command->parsed()) return tumble::cli::export_gltf(export_directory, export_output);
    tumble::SceneOverrides overrides;
    overrides.assignments = check_assignments;
    print_body_table(tumble::load_scene(check_scene, overrides));
    return 0;
  } catch (const tumble::SceneError& e) {
    std::fprintf(stderr, "tumble: %s\n", e.what());
    return kExitBadInput;
  } catch (const tumble::RunOutputError& e) {  // a run's CSV files (view, export)
    std::fprintf(stderr, "tumble: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tumble: %s\n", e.what());
    return kExitIoError;
  }
}
