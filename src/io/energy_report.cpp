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

namespace tumble {

namespace {

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

// The whole field as a number, or nothing (empty, trailing characters, out of range, NaN).
std::optional<double> parse_number(std::string_view field) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (field.empty() || error != std::errc() || end != field.data() + field.size() ||
      std::isnan(value))
    return std::nullopt;
  return value;
}

std::string quoted(std::string_view text) {
  constexpr std::size_t kShown = 40;  // keep the message on one readable line
  std::string shown(text.substr(0, kShown));
  if (text.size() > kShown) shown += "...";
  return "'" + shown + "'";
}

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

std::optional<MagnitudeDrift> magnitude_drift(const EnergyTable& energy,
                                              const std::array<std::string_view, 3>& names) {
  for (const std::string_view name : names)
    if (!energy.has(name)) return std::nullopt;
  MagnitudeDrift drift;
  for (std::size_t row = 0; row < energy.rows(); ++row)
    drift.scale = std::max(drift.scale, magnitude(energy, names, row));
  if (!(drift.scale > 0.0) || !std::isfinite(drift.scale)) return std::nullopt;
  drift.initial = magnitude(energy, names, 0);
  drift.final_relative_drift =
      (magnitude(energy, names, energy.rows() - 1) - drift.initial) / drift.scale;
  return drift;
}

void append_line(std::string& out, const char* key, double value) {
  out += std::string(key) + ": " + number_text(value) + "\n";
}

}  // namespace

EnergyTable EnergyTable::parse(std::string_view text, const std::string& source) {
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
  for (const std::string_view name : split_fields(lines.front())) {
    if (table.has(name)) throw fail(1, "column " + quoted(name) + " appears twice in the header");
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
    must_be_finite[c] = std::find(kRequiredColumns.begin(), kRequiredColumns.end(),
                                  table.names_[c]) != kRequiredColumns.end();

  const std::size_t step_index = static_cast<std::size_t>(
      std::find(table.names_.begin(), table.names_.end(), "step") - table.names_.begin());

  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t line_number = i + 1;
    const std::string expected_fields =
        "expected " + std::to_string(table.names_.size()) + " fields as in the header";
    if (lines[i].empty()) throw fail(line_number, "empty line; " + expected_fields);
    const std::vector<std::string_view> fields = split_fields(lines[i]);
    if (fields.size() != table.names_.size())
      throw fail(line_number, expected_fields + ", got " + std::to_string(fields.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::optional<double> value = parse_number(fields[c]);
      if (!value || (must_be_finite[c] && !std::isfinite(*value)))
        throw fail(line_number, "column " + table.names_[c] + ": expected " +
                                    (must_be_finite[c] ? "a finite number" : "a number") +
                                    ", got " + quoted(fields[c]));
      table.columns_[c].push_back(*value);
    }
    ++table.rows_;
    const std::vector<double>& steps = table.columns_[step_index];
    if (table.rows_ > 1 && !(steps[table.rows_ - 1] > steps[table.rows_ - 2]))
      throw fail(line_number, "step " + quoted(fields[step_index]) + " does not follow step " +
                                  number_text(steps[table.rows_ - 2]) +
                                  "; expected one row per step, in order");
  }
  if (table.rows_ < 2)
    throw fail(0, "expected at least two rows (step 0 and one step) after the header, got " +
                      std::to_string(table.rows_));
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

EnergyTable read_energy_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read (" + std::strerror(errno) + ")");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path.string() + ": cannot read");
  return EnergyTable::parse(buffer.str(), path.string());
}

EnergySummary summarize_energy(const EnergyTable& energy) {
  const std::vector<double>& step = energy.column("step");
  const std::vector<double>& time = energy.column("time");
  const std::vector<double>& kinetic = energy.column("kinetic");
  const std::vector<double>& total = energy.column("total");
  const std::size_t last = energy.rows() - 1;

  EnergySummary summary;
  summary.steps = std::lround(step[last] - step[0]);
  summary.duration = time[last] - time[0];
  summary.time_step = summary.duration / static_cast<double>(summary.steps);
  summary.initial_total = total[0];
  summary.final_total = total[last];
  summary.min_total = *std::min_element(total.begin(), total.end());
  summary.max_total = *std::max_element(total.begin(), total.end());
  summary.energy_scale =
      std::max({std::abs(total[0]), *std::max_element(kinetic.begin(), kinetic.end()),
                std::numeric_limits<double>::min()});
  summary.max_relative_energy_gain = (summary.max_total - total[0]) / summary.energy_scale;
  summary.final_relative_energy_drift = (total[last] - total[0]) / summary.energy_scale;

  summary.angular_momentum = magnitude_drift(energy, {"Lx", "Ly", "Lz"});
  summary.linear_momentum = magnitude_drift(energy, {"px", "py", "pz"});
  if (energy.has("joint_error")) {
    const std::vector<double>& error = energy.column("joint_error");
    summary.max_joint_error = *std::max_element(error.begin(), error.end());
  }
  if (energy.has("min_gap")) {
    const std::vector<double>& gap = energy.column("min_gap");
    summary.min_gap = *std::min_element(gap.begin(), gap.end());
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

void add_run_json(const std::filesystem::path& path, EnergySummary& summary) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read (" + std::strerror(errno) + ")");
  const nlohmann::json run = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (in.bad()) throw std::runtime_error(path.string() + ": cannot read");
  if (run.is_discarded() || !run.is_object())
    throw RunOutputError(path.string() + ": expected a JSON object (the run.json of tumble run)");
  if (run.contains("status")) {
    if (!run["status"].is_string())
      throw RunOutputError(path.string() + ": status: expected a string");
    summary.run_status = run["status"].get<std::string>();
  }
  if (run.contains("totals")) {
    const nlohmann::json& totals = run["totals"];
    if (!totals.is_object()) throw RunOutputError(path.string() + ": totals: expected an object");
    if (totals.contains("nonconverged_steps")) {
      if (!totals["nonconverged_steps"].is_number_integer())
        throw RunOutputError(path.string() + ": totals.nonconverged_steps: expected an integer");
      summary.nonconverged_steps = totals["nonconverged_steps"].get<long>();
    }
  }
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
  if (summary.run_status) {
    // One line whatever the file holds, so the output stays "key: value" lines.
    std::string status = *summary.run_status;
    std::replace_if(
        status.begin(), status.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
    out += "run_status: " + status + "\n";
  }
  if (summary.nonconverged_steps)
    out += "nonconverged_steps: " + std::to_string(*summary.nonconverged_steps) + "\n";
  return out;
}

}  // namespace tumble
