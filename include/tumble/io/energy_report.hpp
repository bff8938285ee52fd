// Reading a run's energy.csv (written by `tumble run`, columns in docs/scenes.md) and summarising
// it: the numbers `tumble report` prints, among them the ones users check for "the integrator
// never gains energy" and for momentum conservation.
//
// Columns are found by header name, so files from later versions with columns appended (or
// reordered) still read; only step, time, kinetic, potential and total are required, and the
// summary leaves out what a missing optional column would give.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tumble {

// energy.csv or run.json is not what `tumble run` writes. The one-line message names the file
// and, for a CSV, the line ("out/energy.csv: line 7: column total: expected a finite number,
// got 'x'").
class RunOutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The columns of energy.csv as numbers, looked up by header name.
class EnergyTable {
 public:
  static constexpr std::array<std::string_view, 5> kRequiredColumns = {"step", "time", "kinetic",
                                                                       "potential", "total"};

  // Parses CSV text: a header of distinct names including kRequiredColumns, then at least
  // `min_rows` rows (the report's default, 2: step 0 and one step; `tumble view` draws a run from
  // its first row) with one number per header name and strictly increasing steps.
  // Numbers are in C syntax; "inf" and "nan" (either sign) are allowed except in step and time:
  // a run that went wrong must still be reported (EnergySummary lists its non-finite rows). A
  // trailing '\r' per line is ignored. `source` names the text in the RunOutputError thrown for
  // anything else.
  static EnergyTable parse(std::string_view text, const std::string& source,
                           std::size_t min_rows = 2);

  std::size_t rows() const { return rows_; }
  const std::vector<std::string>& names() const { return names_; }
  bool has(std::string_view name) const;
  // Throws std::out_of_range naming the column when the header does not have it.
  const std::vector<double>& column(std::string_view name) const;

 private:
  std::vector<std::string> names_;
  std::vector<std::vector<double>> columns_;  // columns_[i] holds the column names_[i]
  std::size_t rows_ = 0;
};

// Reads and parses energy.csv at `path`. Throws std::runtime_error when the file cannot be read
// and RunOutputError when it is malformed.
EnergyTable read_energy_csv(const std::filesystem::path& path, std::size_t min_rows = 2);

// The drift of a conserved magnitude (|L| or |p|) relative to its largest value over the run:
// for a conserved quantity that is its initial value, and unlike the initial value it is not zero
// when the quantity starts at zero.
struct MagnitudeDrift {
  double initial = 0.0;               // value at the first row
  double scale = 0.0;                 // largest value over the run (> 0)
  double final_relative_drift = 0.0;  // (value at the last row - initial) / scale
};

// What run.json tells the report (absent file: all empty).
struct RunFacts {
  std::optional<std::string> status;
  std::optional<long> nonconverged_steps;
  std::vector<double> failure_times;  // s, of the failures it lists (the first 100)
  std::optional<long> first_failed_step;
  // totals.stage_seconds: each stage and its seconds, by name (files before 2026-12-25: none).
  std::vector<std::pair<std::string, double>> stage_seconds;
  // From its settings: nothing outside the bodies acts on them but uniform gravity (no ground, no
  // fixed body, no constant force or torque, no joint or spring to the world), so the angular
  // momentum about the centre of mass is conserved; with zero gravity also the linear momentum.
  bool angular_momentum_conserved = false;
  bool linear_momentum_conserved = false;
};

struct EnergySummary {
  long steps = 0;          // last step - first step
  double duration = 0.0;   // last time - first time (s)
  double time_step = 0.0;  // duration / steps (s)
  // Of `total` over the rows where it is finite (initial: the first such row; final: the last
  // row, which is inf or nan if the run ended so). J.
  double initial_total = 0.0, final_total = 0.0, min_total = 0.0, max_total = 0.0;
  // Divides the energy drift: max(largest kinetic, largest - smallest potential, DBL_MIN) over the
  // finite rows: the energy that moves or is exchanged, whatever the zero of the potentials
  // (gravity's is the world origin, so |E(0)| would depend on where the scene sits). DBL_MIN only
  // avoids 0 / 0 for a run where nothing moves: its relative drifts say nothing, its absolute ones
  // (energy_final - energy_initial) do.
  double energy_scale = 0.0;
  // max over the rows of (E(t) - E(0)) / energy_scale; >= 0 (the first row counts). The number
  // to check for "never gains energy".
  double max_relative_energy_gain = 0.0;
  double final_relative_energy_drift = 0.0;  // (E(T) - E(0)) / energy_scale
  // Only where conserved (RunFacts): |L| about the centre of mass from Lcx, Lcy, Lcz (Lx, Ly, Lz
  // about the origin for files without them, and then only where p is conserved too), |p| from
  // px, py, pz; when the magnitude is not zero throughout.
  std::optional<MagnitudeDrift> angular_momentum;
  std::optional<MagnitudeDrift> linear_momentum;
  std::optional<double> max_joint_error;         // max of joint_error
  std::optional<double> min_gap;                 // min of min_gap (inf when no pair was ever near)
  std::optional<double> mean_newton_iterations;  // per step: the rows after the first
  // Rows with a value that is not a number or infinite (min_gap's inf, "no pair near", is not
  // counted), the first one's step, the columns concerned (header order), and the time at which
  // each run of such rows starts (the first 100: the plot's markers).
  static constexpr std::size_t kListedNonfiniteRuns = 100;
  long nonfinite_rows = 0;
  std::optional<long> first_nonfinite_step;
  std::vector<std::string> nonfinite_columns;
  std::vector<double> nonfinite_times;
  RunFacts run;
};

EnergySummary summarize_energy(const EnergyTable& energy, const RunFacts& run = {});

// Reads run.json: status, totals.nonconverged_steps, failures and the settings' external
// influences. An absent file gives empty facts, as does a key it does not have. Throws
// std::runtime_error when the file cannot be read and RunOutputError when it is not JSON or a key
// has the wrong type.
RunFacts read_run_json(const std::filesystem::path& path);

// "key: value" lines, one per quantity the summary has (docs/scenes.md lists the keys); numbers
// with 10 significant digits, inf as "inf".
std::string format_energy_summary(const EnergySummary& summary);

}  // namespace tumble
