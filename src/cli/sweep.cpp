#include "sweep.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "report.hpp"
#include "tumble/io/energy_report.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/io/sweep.hpp"

extern char** environ;

namespace tumble::cli {

namespace {

namespace fs = std::filesystem;

constexpr int kExitBadInput = 2;
constexpr int kExitTaskFailed = 3;

volatile std::sig_atomic_t g_sweep_signal = 0;
extern "C" void on_sweep_signal(int signal) {
  g_sweep_signal = signal;
}

// Without SA_RESTART, so that waitpid returns (EINTR) and the pool can pass the signal on.
void catch_stop_signals() {
  struct sigaction action {};
  action.sa_handler = on_sweep_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// Every task runs its BLAS on one thread (unless the user chose otherwise): tasks run side by
// side, and the local and Slurm executors must give the same numbers.
std::vector<std::string> task_environment() {
  std::vector<std::string> env;
  bool openblas = false, omp = false;
  for (char** e = environ; *e != nullptr; ++e) {
    env.emplace_back(*e);
    openblas = openblas || env.back().starts_with("OPENBLAS_NUM_THREADS=");
    omp = omp || env.back().starts_with("OMP_NUM_THREADS=");
  }
  if (!openblas) env.emplace_back("OPENBLAS_NUM_THREADS=1");
  if (!omp) env.emplace_back("OMP_NUM_THREADS=1");
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// Starts `program` with `args` (argv[0] included), stdout and stderr into `log`.
pid_t spawn(const std::string& program, std::vector<std::string> args, const fs::path& log,
            std::vector<std::string> env, bool search_path = false) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> argv = pointers(args);
  std::vector<char*> envp = pointers(env);
  pid_t pid = -1;
  const int error =
      search_path ? posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data())
                  : posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0)
    throw std::runtime_error("cannot run " + program + ": " + std::strerror(error) +
                             (error == ENOENT && program == "sbatch"
                                  ? " (install slurm-wlm, or use --executor local)"
                                  : ""));
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
  return status;
}

std::string self_executable() {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  if (error) throw std::runtime_error("cannot find the tumble executable (/proc/self/exe)");
  return self.string();
}

std::string shell_quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// "0-3,7,9-11": the ids as Slurm's --array ranges.
std::string array_ranges(const std::vector<long>& ids) {
  std::string out;
  for (size_t i = 0; i < ids.size();) {
    size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
    out += (out.empty() ? "" : ",") + std::to_string(ids[i]) +
           (j > i ? "-" + std::to_string(ids[j]) : "");
    i = j + 1;
  }
  return out;
}

fs::path local_log(const fs::path& dir, long id) {
  char name[32];
  std::snprintf(name, sizeof name, "%04ld.log", id);
  return dir / "logs" / name;
}

fs::path slurm_log(const fs::path& dir, const std::string& job, long id) {
  return dir / "slurm" / (job + "_" + std::to_string(id) + ".out");
}

struct Prepared {
  SweepSpec spec;
  std::vector<SweepTask> tasks;
  std::vector<long> pending;  // ids whose run.json does not say completed
};

// Validates the SPEC and every task's scene, writes DIR/tasks.jsonl and DIR/sweep.json (or
// checks that DIR holds this same sweep), and finds the tasks left to run.
Prepared prepare(const std::string& spec_path, const fs::path& dir) {
  Prepared p;
  p.spec = load_sweep_spec(spec_path);
  p.tasks = expand_tasks(p.spec);
  for (const SweepTask& task : p.tasks) {
    SceneOverrides overrides;
    for (const auto& [key, value] : task.overrides.items())
      overrides.assignments.push_back(key + "=" + value.dump());
    overrides.steps = p.spec.steps;
    overrides.duration = p.spec.duration;
    overrides.time_step = p.spec.time_step;
    try {
      load_scene(p.spec.scene.string(), overrides);
    } catch (const SceneError& e) {
      throw SceneError(spec_path + ": task " + std::to_string(task.id) + " " +
                       task.overrides.dump() + ": " + e.what());
    }
  }
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw std::runtime_error(dir.string() + ": cannot create (" + error.message() + ")");
  const std::string tasks = tasks_jsonl(p.tasks);
  const std::string spec_json = sweep_spec_json(p.spec).dump(2) + "\n";
  if (fs::exists(dir / "tasks.jsonl")) {
    if (read_file(dir / "tasks.jsonl") != tasks || read_file(dir / "sweep.json") != spec_json)
      throw SceneError(dir.string() +
                       ": holds another sweep (its tasks.jsonl or sweep.json differ from this "
                       "SPEC's); give another -o DIR");
  } else {
    write_atomically(dir / "sweep.json", spec_json);
    write_atomically(dir / "tasks.jsonl", tasks);
  }
  for (const SweepTask& task : p.tasks)
    if (task_status(task_directory(dir, task.id)) != "completed") p.pending.push_back(task.id);
  return p;
}

// Writes summary.csv and says how the tasks ended; the exit code.
int finish(const SweepSpec& spec, const std::vector<SweepTask>& tasks, const fs::path& dir,
           const std::function<fs::path(long)>& log_of) {
  write_atomically(dir / "summary.csv", sweep_summary_csv(spec, tasks, dir));
  long completed = 0;
  std::map<std::string, long> others;
  for (const SweepTask& task : tasks) {
    const std::string status = task_status(task_directory(dir, task.id));
    if (status == "completed") {
      ++completed;
      continue;
    }
    ++others[status];
    std::fprintf(stderr, "tumble sweep: task %ld %s: %s (log: %s)\n", task.id,
                 task.overrides.dump().c_str(), status.c_str(), log_of(task.id).c_str());
  }
  std::fprintf(stderr, "tumble sweep: %ld of %zu tasks completed", completed, tasks.size());
  for (const auto& [status, count] : others)
    std::fprintf(stderr, ", %ld %s", count, status.c_str());
  std::fprintf(stderr, "; summary in %s\n", (dir / "summary.csv").c_str());
  if (g_sweep_signal != 0) return 128 + static_cast<int>(g_sweep_signal);
  return completed == static_cast<long>(tasks.size()) ? 0 : kExitTaskFailed;
}

void run_local(const Prepared& p, const fs::path& dir, int jobs) {
  fs::create_directories(dir / "logs");
  const std::string self = self_executable();
  const std::vector<std::string> env = task_environment();
  const bool progress = isatty(STDERR_FILENO) != 0;
  std::map<pid_t, long> running;
  size_t next = 0;
  long done = 0;
  catch_stop_signals();
  bool forwarded = false;
  while (next < p.pending.size() || !running.empty()) {
    while (g_sweep_signal == 0 && static_cast<int>(running.size()) < jobs &&
           next < p.pending.size()) {
      const SweepTask& task = p.tasks[static_cast<size_t>(p.pending[next++])];
      std::vector<std::string> args{"tumble"};
      for (std::string& a : task_run_arguments(p.spec, task, dir)) args.push_back(std::move(a));
      running[spawn(self, args, local_log(dir, task.id), env)] = task.id;
    }
    if (running.empty()) break;
    // A signal (it may have arrived at any point of the loop): pass it on once (a terminal's
    // Ctrl-C already reached the whole group), then wait for the runs to write their last step
    // and run.json.
    if (g_sweep_signal != 0 && !forwarded) {
      for (const auto& [child, id] : running) kill(child, g_sweep_signal);
      forwarded = true;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
      continue;
    }
    running.erase(pid);
    ++done;
    if (progress)
      std::fprintf(stderr, "\rtumble sweep: %ld/%zu tasks done, %zu running   ", done,
                   p.pending.size(), running.size());
  }
  if (progress) std::fprintf(stderr, "\n");
}

// Polls Slurm every this often for the array's end: sbatch --wait's own polling backs off to
// tens of seconds (measured: 12 tasks of 0.3 s took 42 s through it, 16 s this way).
constexpr auto kQueuePoll = std::chrono::milliseconds(500);
// squeue failing this many times in a row (the controller is gone) ends the wait with an error.
constexpr int kQueueFailures = 120;

// Whether the job still has tasks in the queue (squeue -h -j JOB). An id squeue no longer knows
// ("Invalid job id", after MinJobAge) has ended too.
std::optional<bool> job_queued(const std::string& job, const fs::path& dir,
                               const std::vector<std::string>& env) {
  const fs::path out = dir / "slurm" / "squeue.out";
  const int status =
      wait_for(spawn("squeue", {"squeue", "-h", "-j", job, "-o", "%i"}, out, env, true));
  const std::string text = read_file(out);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
    return text.find_first_not_of(" \n") != std::string::npos;
  if (text.find("Invalid job id") != std::string::npos) return false;
  return std::nullopt;
}

// Submits the pending tasks as one array job and, unless no_wait, waits for it to leave the
// queue (Ctrl-C cancels it with scancel). Returns the job id.
std::string run_slurm(const Prepared& p, const fs::path& dir, const SweepOptions& options) {
  fs::create_directories(dir / "slurm");
  const fs::path script = dir / "sweep.sbatch";
  std::string text = "#!/bin/bash\n";
  text += "#SBATCH --job-name=tumble-sweep\n";
  text += "#SBATCH --output=" + (dir / "slurm" / "%A_%a.out").string() + "\n";
  text +=
      "# One task of the sweep: line $SLURM_ARRAY_TASK_ID of tasks.jsonl, run like tumble run.\n";
  text +=
      "export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1} "
      "OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}\n";
  text += "exec " + shell_quote(self_executable()) + " sweep --task " + shell_quote(dir.string()) +
          " \"$SLURM_ARRAY_TASK_ID\"\n";
  write_atomically(script, text);
  std::vector<std::string> args{"sbatch", "--parsable"};
  std::string array = "--array=" + array_ranges(p.pending);
  if (options.jobs > 0) array += "%" + std::to_string(options.jobs);
  args.push_back(array);
  for (const std::string& a : options.slurm_args) args.push_back(a);
  args.push_back(script.string());
  const fs::path out = dir / "slurm" / "sbatch.out";
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
  catch_stop_signals();  // before submitting: a Ctrl-C during sbatch still cancels the job
  const int status = wait_for(spawn("sbatch", args, out, env, /*search_path=*/true));
  // --parsable: the job id is the first line ("id" or "id;cluster").
  std::string job;
  std::getline(std::ifstream(out), job);
  job = job.substr(0, job.find(';'));
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || job.empty() ||
      job.find_first_not_of("0123456789") != std::string::npos)
    throw std::runtime_error("sbatch did not submit the array: " + read_file(out));
  write_atomically(dir / "slurm" / "job_id", job + "\n");
  if (options.no_wait) return job;
  const bool progress = isatty(STDERR_FILENO) != 0;
  bool cancelled = false;
  for (int failures = 0;;) {
    // Cancelled: the tasks get SIGTERM and write run.json "interrupted"; the summary waits
    // until they have left the queue.
    if (g_sweep_signal != 0 && !cancelled) {
      wait_for(spawn("scancel", {"scancel", job}, dir / "slurm" / "scancel.out", env, true));
      cancelled = true;
    }
    const std::optional<bool> queued = job_queued(job, dir, env);
    if (queued && !*queued) break;
    failures = queued ? 0 : failures + 1;
    if (failures == kQueueFailures)
      throw std::runtime_error("squeue keeps failing for job " + job + ": " +
                               read_file(dir / "slurm" / "squeue.out"));
    if (progress) std::fprintf(stderr, "\rtumble sweep: waiting for Slurm job %s   ", job.c_str());
    std::this_thread::sleep_for(kQueuePoll);
  }
  if (progress) std::fprintf(stderr, "\n");
  return job;
}

int plot(const std::vector<std::string>& args) {
  const fs::path dir = args[0];
  const std::string& x = args[1];
  const std::string& y = args[2];
  std::ifstream in(dir / "summary.csv");
  std::string header;
  if (!std::getline(in, header)) {
    std::fprintf(stderr, "tumble sweep: %s: no summary.csv (run or collect the sweep first)\n",
                 dir.c_str());
    return kExitBadInput;
  }
  std::vector<std::string> names;
  std::stringstream row(header);
  for (std::string name; std::getline(row, name, ',');) names.push_back(name);
  for (const std::string& column : {x, y})
    if (std::find(names.begin(), names.end(), column) == names.end()) {
      std::fprintf(stderr, "tumble sweep: %s: no column \"%s\" (columns: %s)\n",
                   (dir / "summary.csv").c_str(), column.c_str(), header.c_str());
      return kExitBadInput;
    }
  auto file_part = [](std::string s) {
    for (char& c : s)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-') c = '_';
    return s;
  };
  const fs::path target = dir / (file_part(y) + "_vs_" + file_part(x) + ".png");
  plot_csv_columns(dir, "summary.csv", x, y, target,
                   dir.filename().string() + ": " + y + " vs " + x);
  std::printf("%s\n", target.c_str());
  return 0;
}

}  // namespace

int sweep(const SweepOptions& options) {
  if (!options.plot.empty()) return plot(options.plot);
  if (!options.task.empty()) {
    // One task, as sweep.sbatch runs it: replaced by `tumble run` with the task's arguments.
    const fs::path dir = options.task[0];
    const std::string& text = options.task[1];
    if (text.empty() || text.size() > 9 ||
        text.find_first_not_of("0123456789") != std::string::npos)
      throw SceneError("--task " + dir.string() + " " + text + ": expected a task id (0, 1, ...)");
    const long id = std::stol(text);
    const SweepSpec spec = load_sweep_spec(dir / "sweep.json");
    const std::vector<SweepTask> tasks = read_tasks_jsonl(dir / "tasks.jsonl");
    if (id < 0 || id >= static_cast<long>(tasks.size()))
      throw SceneError(dir.string() + ": no task " + text + " (the sweep has " +
                       std::to_string(tasks.size()) + ")");
    std::vector<std::string> args{"tumble"};
    for (std::string& a : task_run_arguments(spec, tasks[static_cast<size_t>(id)], dir))
      args.push_back(std::move(a));
    std::vector<char*> argv = pointers(args);
    const std::string self = self_executable();
    execv(self.c_str(), argv.data());
    throw std::runtime_error(std::string("cannot run tumble: ") + std::strerror(errno));
  }
  if (!options.collect.empty()) {
    const fs::path dir = options.collect;
    const SweepSpec spec = load_sweep_spec(dir / "sweep.json");
    std::string job;
    std::getline(std::ifstream(dir / "slurm" / "job_id"), job);
    return finish(spec, read_tasks_jsonl(dir / "tasks.jsonl"), dir, [&](long id) {
      return job.empty() ? local_log(dir, id) : slurm_log(dir, job, id);
    });
  }
  if (options.spec.empty() || options.output.empty())
    throw SceneError("tumble sweep: give SPEC and -o DIR (or --collect DIR, or --plot DIR X Y)");
  const fs::path dir = fs::absolute(options.output);
  const Prepared p = prepare(options.spec, dir);
  const long skipped = static_cast<long>(p.tasks.size() - p.pending.size());
  if (skipped > 0)
    std::fprintf(stderr, "tumble sweep: %ld of %zu tasks already completed, running %zu\n", skipped,
                 p.tasks.size(), p.pending.size());
  if (options.executor == "slurm") {
    std::string job;
    if (!p.pending.empty()) job = run_slurm(p, dir, options);
    if (options.no_wait && !job.empty()) {
      std::printf("%s\n", job.c_str());
      std::fprintf(stderr,
                   "tumble sweep: submitted job %s; when it ends: tumble sweep --collect %s\n",
                   job.c_str(), dir.c_str());
      return 0;
    }
    if (job.empty()) std::getline(std::ifstream(dir / "slurm" / "job_id"), job);
    return finish(p.spec, p.tasks, dir, [&](long id) { return slurm_log(dir, job, id); });
  }
  const int jobs = options.jobs > 0
                       ? options.jobs
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  run_local(p, dir, jobs);
  return finish(p.spec, p.tasks, dir, [&](long id) { return local_log(dir, id); });
}

}  // namespace tumble::cli
