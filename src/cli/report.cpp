#include "report.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tumble/io/energy_report.hpp"

extern char** environ;

namespace tumble::cli {

namespace {

namespace fs = std::filesystem;

constexpr int kExitBadInput = 2;  // docs/scenes.md: malformed energy.csv or run.json

// Plot size in pixels: two panels of readable height on an ordinary screen.
constexpr int kPlotWidth = 1000;
constexpr int kPlotHeight = 800;

// A name in DIR that a report running at the same time on the same DIR does not use.
fs::path temporary_path(const fs::path& target) {
  return target.parent_path() /
         (target.filename().string() + "." + std::to_string(getpid()) + ".tmp");
}

// Removes the file on destruction unless it was renamed: no temporary file outlives a failure.
class TemporaryFile {
 public:
  explicit TemporaryFile(fs::path path) : path_(std::move(path)) {}
  ~TemporaryFile() {
    std::error_code ignored;
    if (!path_.empty()) fs::remove(path_, ignored);
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;
  const fs::path& path() const { return path_; }
  // Renames the file to `target` (replacing it atomically) and stops owning it.
  void rename_to(const fs::path& target) {
    fs::rename(path_, target);
    path_.clear();
  }

 private:
  fs::path path_;
};

void replace_file(const fs::path& target, const std::string& text) {
  TemporaryFile temporary(temporary_path(target));
  std::ofstream out(temporary.path(), std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(temporary.path().string() + ": cannot write");
  temporary.rename_to(target);
}

// A gnuplot single-quoted string: nothing is escaped inside but the quote, written twice. Control
// characters (a newline would end the command) become '?'.
std::string gnuplot_string(std::string_view text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'')
      quoted += "''";
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      quoted += '?';
    else
      quoted += c;
  }
  return quoted + "'";
}

std::string gnuplot_number(double value) {
  if (!std::isfinite(value)) return "NaN";  // gnuplot's undefined value (it has no inf literal)
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

// For labels: 4 significant digits.
std::string short_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

bool identically_zero(const std::vector<double>& values) {
  for (const double v : values)
    if (v != 0.0) return false;
  return true;
}

// The directory's own name for the plot title ("out/chain/" gives "chain").
std::string directory_name(const fs::path& directory) {
  const fs::path normal = fs::absolute(directory).lexically_normal();
  const fs::path name = normal.has_filename() ? normal.filename() : normal.parent_path().filename();
  return name.string();
}

// A gnuplot expression for the column, undefined (a gap in the curve) where it is inf or nan.
std::string finite_column(const std::string& name) {
  return "finite(column(" + gnuplot_string(name) + "))";
}

// The script runs in DIR, so it names files relative to it and never quotes DIR itself.
std::string gnuplot_script(const tumble::EnergyTable& energy, const tumble::EnergySummary& summary,
                           const std::string& title, const std::string& image_name) {
  const std::string data = gnuplot_string("energy.csv");
  std::string script;
  script += "set terminal pngcairo size " + std::to_string(kPlotWidth) + "," +
            std::to_string(kPlotHeight) + " noenhanced font ',10' dashed\n";
  script += "set output " + gnuplot_string(image_name) + "\n";
  script += "set datafile separator ','\n";
  script += "set datafile columnheaders\n";
  // NaN and ±inf become undefined points: gnuplot breaks the line there.
  script += "finite(x) = (x == x && abs(x) < 1e308) ? x : NaN\n";
  script += "set multiplot layout 2,1 title " + gnuplot_string(title) + "\n";
  // Fixed margins keep the two time axes aligned whatever the keys and tick labels need.
  script += "set lmargin at screen 0.10\nset rmargin at screen 0.78\n";
  script += "set grid\nset xlabel 'time (s)'\n";
  // Markers: a red line at each failed step run.json lists, a magenta one where a run of
  // non-finite rows starts (both panels).
  int arrow = 0;
  for (const double t : summary.run.failure_times)
    script += "set arrow " + std::to_string(++arrow) + " from " + gnuplot_number(t) +
              ", graph 0 to " + gnuplot_number(t) + ", graph 1 nohead lc 'red' dt 2 lw 1\n";
  for (const double t : summary.nonfinite_times)
    script += "set arrow " + std::to_string(++arrow) + " from " + gnuplot_number(t) +
              ", graph 0 to " + gnuplot_number(t) + ", graph 1 nohead lc 'magenta' lw 2\n";
  std::string legend;
  if (!summary.run.failure_times.empty()) legend = "red dashed: steps that did not converge";
  if (!summary.nonfinite_times.empty())
    legend += std::string(legend.empty() ? "" : "; ") + "magenta: non-finite values from here";
  if (!legend.empty())
    script += "set label 1 " + gnuplot_string(legend) + " at graph 0.01, graph 0.04\n";

  script += "set ylabel 'energy (J)'\nset key outside right top\n";
  // Each curve its own colour and dash, the potential wide underneath, so that curves that
  // coincide (potential and gravity when gravity is the only potential) both show.
  struct Curve {
    const char* name;
    const char* style;
  };
  const std::vector<Curve> curves = {
      {"kinetic", "lw 1.5 lc 'web-blue'"},   {"potential", "lw 5 lc 'light-green'"},
      {"total", "lw 2.5 lc 'black'"},        {"gravity", "lw 1.5 lc 'dark-green' dt 2"},
      {"spring", "lw 1.5 lc 'orange' dt 3"}, {"force", "lw 1.5 lc 'purple' dt 4"},
      {"contact", "lw 1.5 lc 'brown' dt 5"}};
  script += "plot ";
  bool first = true;
  for (const Curve& curve : curves) {
    const bool required = std::string_view(curve.name) == "kinetic" ||
                          std::string_view(curve.name) == "potential" ||
                          std::string_view(curve.name) == "total";
    if (!required && (!energy.has(curve.name) || identically_zero(energy.column(curve.name))))
      continue;
    if (!first) script += ", \\\n     ";
    first = false;
    script += data + " using 'time':(" + finite_column(curve.name) + ") with lines " + curve.style +
              " title " + gnuplot_string(curve.name);
  }
  script += "\n";

  // The energy scale is placement-independent (EnergySummary::energy_scale).
  script += "set ylabel " +
            gnuplot_string("(E - E(0)) / " + short_number(summary.energy_scale) + " J") +
            "\nset format y '%.2g'\n";
  const bool about_com = energy.has("Lcx") && energy.has("Lcy") && energy.has("Lcz");
  const std::string L = about_com ? "Lc" : "L";
  if (summary.angular_momentum)
    // |L| usually changes far more than E, so it gets its own axis instead of flattening the
    // energy curve. Shown only where it is conserved (EnergySummary::angular_momentum).
    script += "set y2label " +
              gnuplot_string(std::string("(|L| - |L(0)|) / max |L|") +
                             (about_com ? ", about the centre of mass" : "")) +
              "\nset y2tics\nset ytics nomirror\nset format y2 '%.2g'\n";
  script += "plot " + data + " using 'time':((" + finite_column("total") + " - " +
            gnuplot_number(summary.initial_total) + ") / " + gnuplot_number(summary.energy_scale) +
            ") with lines lw 2 lc 'black' title 'total energy'";
  if (summary.angular_momentum)
    script += ", \\\n     " + data + " using 'time':((sqrt(" + finite_column(L + "x") + "**2 + " +
              finite_column(L + "y") + "**2 + " + finite_column(L + "z") + "**2) - " +
              gnuplot_number(summary.angular_momentum->initial) + ") / " +
              gnuplot_number(summary.angular_momentum->scale) +
              ") axes x1y2 with lines lw 1.5 lc 'web-blue' dt 2 title '|L| (right axis)'";
  script += "\nunset multiplot\nunset output\n";
  return script;
}

// The last non-blank line of gnuplot's stderr: its error message ("line 12: undefined variable").
std::string last_message_line(std::FILE* file) {
  std::rewind(file);
  std::string text;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, file)) > 0;) text.append(buffer, n);
  std::string last;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first != std::string::npos) last = line.substr(first, line.find_last_not_of(" \t\r") + 1);
    start = end + 1;
  }
  return last;
}

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using UniqueFile = std::unique_ptr<std::FILE, FileCloser>;

UniqueFile anonymous_file() {
  std::FILE* file = std::tmpfile();
  if (file == nullptr)
    throw std::runtime_error(std::string("cannot create a temporary file for gnuplot (") +
                             std::strerror(errno) + ")");
  return UniqueFile(file);
}

// Runs gnuplot in `directory` with `script` on its stdin (an unlinked temporary file, so no
// pipe to fill and no path in a shell command), its stdout discarded and its stderr kept for the
// error message.
void run_gnuplot(const fs::path& directory, const std::string& script, const fs::path& target) {
  const UniqueFile input = anonymous_file();
  const UniqueFile errors = anonymous_file();
  if (std::fwrite(script.data(), 1, script.size(), input.get()) != script.size() ||
      std::fflush(input.get()) != 0)
    throw std::runtime_error(std::string("cannot write the gnuplot script (") +
                             std::strerror(errno) + ")");
  std::rewind(input.get());

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fileno(input.get()), STDIN_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fileno(errors.get()), STDERR_FILENO);
  posix_spawn_file_actions_addchdir_np(&actions, directory.c_str());
  // --default-settings: no ~/.gnuplot or system init file changes the plot.
  std::string program = "gnuplot", defaults = "--default-settings";
  char* argv[] = {program.data(), defaults.data(), nullptr};
  pid_t pid = -1;
  const int spawn_error = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawn_error == ENOENT)
    throw std::runtime_error("gnuplot not found: install gnuplot-nox (tools/setup)");
  if (spawn_error != 0)
    throw std::runtime_error(std::string("cannot run gnuplot: ") + std::strerror(spawn_error));

  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR)
      throw std::runtime_error(std::string("waiting for gnuplot: ") + std::strerror(errno));
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  const std::string how = WIFEXITED(status)
                              ? "exit code " + std::to_string(WEXITSTATUS(status))
                              : "killed by signal " + std::to_string(WTERMSIG(status));
  const std::string message = last_message_line(errors.get());
  throw std::runtime_error("gnuplot failed (" + how + ") drawing " + target.string() +
                           (message.empty() ? "" : ": " + message));
}

void plot_energy(const fs::path& directory, const tumble::EnergyTable& energy,
                 const tumble::EnergySummary& summary) {
  const fs::path target = directory / "energy.png";
  TemporaryFile image(temporary_path(target));
  const std::string title = directory_name(directory) + ": " + std::to_string(summary.steps) +
                            " steps of " + short_number(summary.time_step) + " s";
  run_gnuplot(directory, gnuplot_script(energy, summary, title, image.path().filename().string()),
              target);
  std::error_code error;
  const std::uintmax_t size = fs::file_size(image.path(), error);
  if (error || size == 0)
    throw std::runtime_error("gnuplot wrote no image to " + image.path().string());
  image.rename_to(target);
}

}  // namespace

void write_atomically(const fs::path& target, const std::string& text) {
  replace_file(target, text);
}

void plot_csv_columns(const fs::path& directory, const std::string& csv_name, const std::string& x,
                      const std::string& y, const fs::path& target, const std::string& title) {
  TemporaryFile image(temporary_path(target));
  std::string script = "set terminal pngcairo size " + std::to_string(kPlotWidth) + "," +
                       std::to_string(kPlotHeight / 2) + " noenhanced font ',10'\n";
  script += "set output " + gnuplot_string(image.path().filename().string()) + "\n";
  script += "set datafile separator ','\nset datafile columnheaders\n";
  // Empty fields (a task without that figure) are missing points, inf and nan undefined ones.
  script += "finite(x) = (x == x && abs(x) < 1e308) ? x : NaN\n";
  script += "set key off\nset grid\nset title " + gnuplot_string(title) + "\n";
  script += "set xlabel " + gnuplot_string(x) + "\nset ylabel " + gnuplot_string(y) + "\n";
  script += "plot " + gnuplot_string(csv_name) + " using (" + finite_column(x) + "):(" +
            finite_column(y) + ") with points pt 7 ps 1.2 lc 'web-blue'\nunset output\n";
  run_gnuplot(directory, script, target);
  std::error_code error;
  const std::uintmax_t size = fs::file_size(image.path(), error);
  if (error || size == 0)
    throw std::runtime_error("gnuplot wrote no image to " + image.path().string());
  image.rename_to(target);
}

int report(const fs::path& directory) {
  std::error_code error;
  if (!fs::is_directory(directory, error))
    throw std::runtime_error(
        directory.string() +
        (fs::exists(directory, error) ? ": not a directory" : ": no such directory") +
        " (expected the output directory of tumble run)");
  tumble::EnergyTable energy;
  tumble::EnergySummary summary;
  try {
    energy = tumble::read_energy_csv(directory / "energy.csv");
    summary = tumble::summarize_energy(energy, tumble::read_run_json(directory / "run.json"));
  } catch (const tumble::RunOutputError& e) {
    std::fprintf(stderr, "tumble: %s\n", e.what());
    return kExitBadInput;
  }
  const std::string text = tumble::format_energy_summary(summary);
  replace_file(directory / "report.txt", text);
  std::fwrite(text.data(), 1, text.size(), stdout);
  std::fflush(stdout);
  plot_energy(directory, energy, summary);
  return 0;
}

}  // namespace tumble::cli
