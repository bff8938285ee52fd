#include "tumble/io/energy_report.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/csv_fields.hpp"

namespace tumble {

namespace {

std::string number_text(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", value);
  return text;
}

double magnitude(const EnergyTable& energy, const std::array<std::string_view, 3>& names,
                 std::size_t row) {
  return std::hypot(energy.column(names[0])[row], energy.column(names[1])[row],
                    energy.column(names[2])[row]);
}

bool has_all(const EnergyTable& energy, const std::array<std::string_view, 3>& names) {
  for (const std::string_view name : names)
    if (!energy.has(name)) return false;
  return true;
}

// Scale over the finite magnitudes; initial and final as they are (a run that ended non-finite
// has a non-finite drift).
std::optional<MagnitudeDrift> magnitude_drift(const EnergyTable& energy,
                                              const std::array<std::string_view, 3>& names) {
  if (!has_all(energy, names)) return std::nullopt;
  MagnitudeDrift drift;
  for (std::size_t row = 0; row < energy.rows(); ++row) {
    const double value = magnitude(energy, names, row);
    if (std::isfinite(value)) drift.scale = std::max(drift.scale, value);
  }
  if (!(drift.scale > 0.0)) return std::nullopt;
  drift.initial = magnitude(energy, names, 0);
  drift.final_relative_drift =
      (magnitude(energy, names, energy.rows() - 1) - drift.initial) / drift.scale;
  return drift;
}

void append_line(std::string& out, const std::string& key, double value) {
  out += key + ": " + number_text(value) + "\n";
}

}  // namespace

EnergyTable EnergyTable::parse(std::string_view text, const std::string& source,
                               std::size_t min_rows) {
  auto fail = [&](std::size_t line, const std::string& what) -> RunOutputError {
    return RunOutputError(source + ": " + (line > 0 ? "line " + std::to_string(line) + ": " : "") +
                          what);
  };
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  if (lines.empty() || lines.front().empty())
    throw fail(0, "empty; expected the energy.csv header (step,time,kinetic,potential,total,...)");

  EnergyTable table;
  for (const std::string_view name : csv::split_fields(lines.front())) {
    if (table.has(name))
      throw fail(1, "column " + csv::quoted(name) + " appears twice in the header");
    table.names_.emplace_back(name);
  }
  for (const std::string_view required : kRequiredColumns)
    if (!table.has(required))
      throw fail(1, "no column '" + std::string(required) +
                        "' in the header; expected the energy.csv of tumble run "
                        "(step,time,kinetic,potential,total,...)");
  table.columns_.resize(table.names_.size());
  std::vector<bool> must_be_finite(table.names_.size(), false);
  for (std::size_t c = 0; c < table.names_.size(); ++c)
    must_be_finite[c] = table.names_[c] == "step" || table.names_[c] == "time";

  const std::size_t step_index = static_cast<std::size_t>(
      std::find(table.names_.begin(), table.names_.end(), "step") - table.names_.begin());

  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t line_number = i + 1;
    const std::string expected_fields =
        "expected " + std::to_string(table.names_.size()) + " fields as in the header";
    if (lines[i].empty()) throw fail(line_number, "empty line; " + expected_fields);
    const std::vector<std::string_view> fields = csv::split_fields(lines[i]);
    if (fields.size() != table.names_.size())
      throw fail(line_number, expected_fields + ", got " + std::to_string(fields.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::optional<double> value = csv::parse_number(fields[c]);
      if (!value || (must_be_finite[c] && !std::isfinite(*value)))
        throw fail(line_number, "column " + table.names_[c] + ": expected " +
                                    (must_be_finite[c] ? "a finite number" : "a number") +
                                    ", got " + csv::quoted(fields[c]));
      table.columns_[c].push_back(*value);
    }
    ++table.rows_;
    const std::vector<double>& steps = table.columns_[step_index];
    if (table.rows_ > 1 && !(steps[table.rows_ - 1] > steps[table.rows_ - 2]))
      throw fail(line_number, "step " + csv::quoted(fields[step_index]) + " does not follow step " +
                                  number_text(steps[table.rows_ - 2]) +
                                  "; expected one row per step, in order");
  }
  if (table.rows_ < min_rows)
    throw fail(0, min_rows == 2 ? "expected at least two rows (step 0 and one step) after the "
                                  "header, got " +
                                      std::to_string(table.rows_)
                                : "expected at least " + std::to_string(min_rows) +
                                      " rows after the header, got " + std::to_string(table.rows_));
  return table;
}

bool EnergyTable::has(std::string_view name) const {
  return std::find(names_.begin(), names_.end(), name) != names_.end();
}

const std::vector<double>& EnergyTable::column(std::string_view name) const {
  const auto found = std::find(names_.begin(), names_.end(), name);
  if (found == names_.end())
    throw std::out_of_range("energy.csv has no column '" + std::string(name) + "'");
  return columns_[static_cast<std::size_t>(found - names_.begin())];
}

EnergyTable read_energy_csv(const std::filesystem::path& path, std::size_t min_rows) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read (" + std::strerror(errno) + ")");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path.string() + ": cannot read");
  return EnergyTable::parse(buffer.str(), path.string(), min_rows);
}

EnergySummary summarize_energy(const EnergyTable& energy, const RunFacts& run) {
  const std::vector<double>& step = energy.column("step");
  const std::vector<double>& time = energy.column("time");
  const std::vector<double>& kinetic = energy.column("kinetic");
  const std::vector<double>& potential = energy.column("potential");
  const std::vector<double>& total = energy.column("total");
  const std::size_t last = energy.rows() - 1;

  EnergySummary summary;
  summary.run = run;
  summary.steps = std::lround(step[last] - step[0]);
  summary.duration = time[last] - time[0];
  summary.time_step = summary.duration / static_cast<double>(summary.steps);

  // Non-finite rows: NaN anywhere, inf anywhere but min_gap.
  std::vector<bool> column_flagged(energy.names().size(), false);
  bool previous_row_flagged = false;
  for (std::size_t row = 0; row <= last; ++row) {
    bool flagged = false;
    for (std::size_t c = 0; c < energy.names().size(); ++c) {
      const double value = energy.column(energy.names()[c])[row];
      if (std::isnan(value) || (std::isinf(value) && energy.names()[c] != "min_gap"))
        flagged = column_flagged[c] = true;
    }
    if (flagged) {
      ++summary.nonfinite_rows;
      if (!summary.first_nonfinite_step) summary.first_nonfinite_step = std::lround(step[row]);
      if (!previous_row_flagged &&
          summary.nonfinite_times.size() < EnergySummary::kListedNonfiniteRuns)
        summary.nonfinite_times.push_back(time[row]);
    }
    previous_row_flagged = flagged;
  }
  for (std::size_t c = 0; c < energy.names().size(); ++c)
    if (column_flagged[c]) summary.nonfinite_columns.push_back(energy.names()[c]);

  // Energies over the rows where kinetic, potential and total are all finite.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  summary.initial_total = summary.min_total = summary.max_total = nan;
  double max_kinetic = 0.0, min_potential = INFINITY, max_potential = -INFINITY;
  bool any = false;
  for (std::size_t row = 0; row <= last; ++row) {
    if (!std::isfinite(kinetic[row]) || !std::isfinite(potential[row]) ||
        !std::isfinite(total[row]))
      continue;
    if (!any) summary.initial_total = summary.min_total = summary.max_total = total[row];
    any = true;
    summary.min_total = std::min(summary.min_total, total[row]);
    summary.max_total = std::max(summary.max_total, total[row]);
    max_kinetic = std::max(max_kinetic, kinetic[row]);
    min_potential = std::min(min_potential, potential[row]);
    max_potential = std::max(max_potential, potential[row]);
  }
  summary.final_total = total[last];
  summary.energy_scale = std::max(
      {max_kinetic, any ? max_potential - min_potential : 0.0, std::numeric_limits<double>::min()});
  summary.max_relative_energy_gain =
      any ? (summary.max_total - summary.initial_total) / summary.energy_scale : nan;
  summary.final_relative_energy_drift =
      (summary.final_total - summary.initial_total) / summary.energy_scale;

  // Momenta only where they are conserved: |L| about the centre of mass, or about the origin when
  // the file has no Lc columns (then only where p is conserved, so that X × p is too).
  if (run.angular_momentum_conserved) {
    if (has_all(energy, {"Lcx", "Lcy", "Lcz"}))
      summary.angular_momentum = magnitude_drift(energy, {"Lcx", "Lcy", "Lcz"});
    else if (run.linear_momentum_conserved)
      summary.angular_momentum = magnitude_drift(energy, {"Lx", "Ly", "Lz"});
  }
  if (run.linear_momentum_conserved)
    summary.linear_momentum = magnitude_drift(energy, {"px", "py", "pz"});
  if (energy.has("joint_error")) {
    double largest = 0.0;
    for (const double e : energy.column("joint_error"))
      if (std::isfinite(e)) largest = std::max(largest, e);
    summary.max_joint_error = largest;
  }
  if (energy.has("min_gap")) {
    double smallest = INFINITY;
    for (const double gap : energy.column("min_gap"))
      if (!std::isnan(gap)) smallest = std::min(smallest, gap);
    summary.min_gap = smallest;
  }
  if (energy.has("newton_iterations")) {
    // The first row is the initial state, with no solve.
    const std::vector<double>& iterations = energy.column("newton_iterations");
    double sum = 0.0;
    for (std::size_t row = 1; row <= last; ++row) sum += iterations[row];
    summary.mean_newton_iterations = sum / static_cast<double>(last);
  }
  return summary;
}

namespace {

// Whether anything outside the bodies but uniform gravity acts on them, from run.json's settings
// (docs/scenes.md: a ground, a fixed body, a constant force or torque, a joint or a spring with
// the world).
bool external_influence(const nlohmann::json& settings) {
  if (settings.contains("ground")) return true;
  auto is_world = [](const nlohmann::json& item, const char* key) {
    return !item.contains(key) || (item[key].is_string() && item[key] == "world");
  };
  if (settings.contains("bodies") && settings["bodies"].is_array())
    for (const nlohmann::json& body : settings["bodies"])
      if (body.is_object() && body.contains("fixed") && body["fixed"] == true) return true;
  if (settings.contains("forces") && settings["forces"].is_array() && !settings["forces"].empty())
    return true;
  for (const char* group : {"joints", "springs"})
    if (settings.contains(group) && settings[group].is_array())
      for (const nlohmann::json& item : settings[group])
        if (item.is_object() &&
            (is_world(item, "body_b") || (item.contains("body_a") && item["body_a"] == "world")))
          return true;
  return false;
}

bool zero_gravity(const nlohmann::json& settings) {
  if (!settings.contains("gravity") || !settings["gravity"].is_array()) return false;
  for (const nlohmann::json& g : settings["gravity"])
    if (!g.is_number() || g.get<double>() != 0.0) return false;
  return true;
}

}  // namespace

RunFacts read_run_json(const std::filesystem::path& path) {
  RunFacts facts;
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return facts;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read (" + std::strerror(errno) + ")");
  const nlohmann::json run = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (in.bad()) throw std::runtime_error(path.string() + ": cannot read");
  if (run.is_discarded() || !run.is_object())
    throw RunOutputError(path.string() + ": expected a JSON object (the run.json of tumble run)");
  if (run.contains("status")) {
    if (!run["status"].is_string())
      throw RunOutputError(path.string() + ": status: expected a string");
    facts.status = run["status"].get<std::string>();
  }
  if (run.contains("totals")) {
    const nlohmann::json& totals = run["totals"];
    if (!totals.is_object()) throw RunOutputError(path.string() + ": totals: expected an object");
    if (totals.contains("nonconverged_steps")) {
      if (!totals["nonconverged_steps"].is_number_integer())
        throw RunOutputError(path.string() + ": totals.nonconverged_steps: expected an integer");
      facts.nonconverged_steps = totals["nonconverged_steps"].get<long>();
    }
    if (totals.contains("stage_seconds")) {
      const nlohmann::json& stages = totals["stage_seconds"];
      if (!stages.is_object())
        throw RunOutputError(path.string() + ": totals.stage_seconds: expected an object");
      for (const auto& [name, value] : stages.items()) {
        if (!value.is_number())
          throw RunOutputError(path.string() + ": totals.stage_seconds." + name +
                               ": expected a number of seconds");
        // Only plain names become report keys (one "key: value" line each, whatever the file).
        const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
          return (c >= 'a' && c <= 'z') || c == '_';
        });
        if (plain) facts.stage_seconds.emplace_back(name, value.get<double>());
      }
    }
  }
  if (run.contains("failures")) {
    const nlohmann::json& failures = run["failures"];
    if (!failures.is_array()) throw RunOutputError(path.string() + ": failures: expected an array");
    for (std::size_t i = 0; i < failures.size(); ++i) {
      const nlohmann::json& f = failures[i];
      const std::string where = path.string() + ": failures[" + std::to_string(i) + "]";
      if (!f.is_object() || !f.contains("step") || !f["step"].is_number_integer() ||
          !f.contains("time") || !f["time"].is_number())
        throw RunOutputError(where + ": expected an object with an integer step and a time");
      if (!facts.first_failed_step) facts.first_failed_step = f["step"].get<long>();
      facts.failure_times.push_back(f["time"].get<double>());
    }
  }
  if (run.contains("settings") && run["settings"].is_object()) {
    const nlohmann::json& settings = run["settings"];
    facts.angular_momentum_conserved = !external_influence(settings);
    facts.linear_momentum_conserved = facts.angular_momentum_conserved && zero_gravity(settings);
  }
  return facts;
}

std::string format_energy_summary(const EnergySummary& summary) {
  std::string out = "steps: " + std::to_string(summary.steps) + "\n";
  append_line(out, "duration", summary.duration);
  append_line(out, "time_step", summary.time_step);
  append_line(out, "energy_initial", summary.initial_total);
  append_line(out, "energy_final", summary.final_total);
  append_line(out, "energy_min", summary.min_total);
  append_line(out, "energy_max", summary.max_total);
  append_line(out, "energy_scale", summary.energy_scale);
  append_line(out, "energy_max_relative_gain", summary.max_relative_energy_gain);
  append_line(out, "energy_final_relative_drift", summary.final_relative_energy_drift);
  if (summary.angular_momentum)
    append_line(out, "angular_momentum_final_relative_drift",
                summary.angular_momentum->final_relative_drift);
  if (summary.linear_momentum)
    append_line(out, "linear_momentum_final_relative_drift",
                summary.linear_momentum->final_relative_drift);
  if (summary.max_joint_error) append_line(out, "max_joint_error", *summary.max_joint_error);
  if (summary.min_gap) append_line(out, "min_gap", *summary.min_gap);
  if (summary.mean_newton_iterations)
    append_line(out, "mean_newton_iterations", *summary.mean_newton_iterations);
  if (summary.nonfinite_rows > 0) {
    out += "nonfinite_rows: " + std::to_string(summary.nonfinite_rows) + "\n";
    out += "first_nonfinite_step: " + std::to_string(*summary.first_nonfinite_step) + "\n";
    std::string columns;
    for (const std::string& name : summary.nonfinite_columns)
      columns += (columns.empty() ? "" : ",") + name;
    out += "nonfinite_columns: " + columns + "\n";
  }
  const RunFacts& run = summary.run;
  if (run.status) {
    // One line whatever the file holds, so the output stays "key: value" lines.
    std::string status = *run.status;
    std::replace_if(
        status.begin(), status.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
    out += "run_status: " + status + "\n";
  }
  if (run.nonconverged_steps)
    out += "nonconverged_steps: " + std::to_string(*run.nonconverged_steps) + "\n";
  if (run.first_failed_step)
    out += "first_failed_step: " + std::to_string(*run.first_failed_step) + "\n";
  for (const auto& [name, seconds] : run.stage_seconds)
    append_line(out, "seconds_" + name, seconds);
  return out;
}

}  // namespace tumble
