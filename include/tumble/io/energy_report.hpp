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

  // Parses CSV text: a header of distinct names including kRequiredColumns, then at least two
  // rows (step 0 and one step) with one number per header name and strictly increasing steps.
  // Numbers are in C syntax; "inf" is allowed (min_gap is inf when no pair is near) except in the
  // required columns, NaN nowhere. A trailing '\r' per line is ignored. `source` names the text
  // in the RunOutputError thrown for anything else.
  static EnergyTable parse(std::string_view text, const std::string& source);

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
EnergyTable read_energy_csv(const std::filesystem::path& path);

// The drift of a conserved magnitude (|L| or |p|) relative to its largest value over the run:
// for a conserved quantity that is its initial value, and unlike the initial value it is not zero
// when the quantity starts at zero.
struct MagnitudeDrift {
  double initial = 0.0;               // value at the first row
  double scale = 0.0;                 // largest value over the run (> 0)
  double final_relative_drift = 0.0;  // (value at the last row - initial) / scale
};

struct EnergySummary {
  long steps = 0;          // last step - first step
  double duration = 0.0;   // last time - first time (s)
  double time_step = 0.0;  // duration / steps (s)
  double initial_total = 0.0, final_total = 0.0, min_total = 0.0, max_total = 0.0;  // J
  // Divides the energy drift: max(|E(0)|, max over the run of kinetic, DBL_MIN). |E(0)| alone
  // depends on where the potentials are zero (a body released at the world origin has E(0) = 0);
  // the largest kinetic energy is the energy that actually moves, so the larger of the two keeps
  // the ratio meaningful either way. DBL_MIN only avoids 0 / 0 for a run where nothing moves and
  // E(0) = 0.
  double energy_scale = 0.0;
  // max over the rows of (E(t) - E(0)) / energy_scale; >= 0 (the first row counts). The number
  // to check for "never gains energy".
  double max_relative_energy_gain = 0.0;
  double final_relative_energy_drift = 0.0;  // (E(T) - E(0)) / energy_scale
  // From Lx, Ly, Lz (px, py, pz), when the file has them and the magnitude is not zero throughout.
  std::optional<MagnitudeDrift> angular_momentum;
  std::optional<MagnitudeDrift> linear_momentum;
  std::optional<double> max_joint_error;         // max of joint_error
  std::optional<double> min_gap;                 // min of min_gap (inf when no pair was ever near)
  std::optional<double> mean_newton_iterations;  // per step: the rows after the first
  // From run.json, when present.
  std::optional<std::string> run_status;
  std::optional<long> nonconverged_steps;
};

EnergySummary summarize_energy(const EnergyTable& energy);

// Adds run.json's status and totals.nonconverged_steps to `summary`; does nothing when the file
// does not exist, or for a key it does not have. Throws std::runtime_error when the file cannot be
// read and RunOutputError when it is not JSON or a key has the wrong type.
void add_run_json(const std::filesystem::path& path, EnergySummary& summary);

// "key: value" lines, one per quantity the summary has (docs/scenes.md lists the keys); numbers
// with 10 significant digits, inf as "inf".
std::string format_energy_summary(const EnergySummary& summary);

}  // namespace tumble
