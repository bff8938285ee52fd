#include "tumble/io/trajectory_csv.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "io/csv_fields.hpp"
#include "tumble/io/energy_report.hpp"

namespace tumble {

Trajectory parse_trajectory_csv(std::string_view text, const std::vector<std::string>& bodies,
                                const std::string& source, TrajectoryEnd end_rule) {
  auto fail = [&](std::size_t line, const std::string& what) {
    return RunOutputError(source + ": " + (line > 0 ? "line " + std::to_string(line) + ": " : "") +
                          what);
  };
  constexpr std::size_t kLeading = 3;  // step, time, body
  const std::size_t columns = kLeading + Trajectory::kStateSize;
  Trajectory trajectory;
  trajectory.bodies = bodies;
  if (bodies.empty()) throw fail(0, "the run has no bodies to show");
  if (end_rule == TrajectoryEnd::drop_partial_step && !text.empty() && text.back() != '\n')
    text = text.substr(0, text.rfind('\n') + 1);  // a row still being written
  std::size_t line_number = 0;
  std::size_t body = 0;  // the body the next row must hold
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> fields = csv::split_fields(line);
    if (line_number == 1) {
      bool header_ok = fields.size() >= columns && fields[0] == "step" && fields[1] == "time" &&
                       fields[2] == "body";
      for (std::size_t k = 0; header_ok && k < Trajectory::kStateSize; ++k)
        header_ok = fields[kLeading + k] == Trajectory::kStateColumns[k];
      if (!header_ok)
        throw fail(1,
                   "expected the trajectory.csv header of tumble run "
                   "(step,time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz)");
      continue;
    }
    if (fields.size() < columns)
      throw fail(line_number, "expected " + std::to_string(columns) + " fields, got " +
                                  std::to_string(fields.size()));
    auto number = [&](std::size_t c, std::string_view name) {
      const std::optional<double> value = csv::parse_number(fields[c]);
      if (!value || !std::isfinite(*value))
        throw fail(line_number, "column " + std::string(name) + ": expected a finite number, got " +
                                    csv::quoted(fields[c]));
      return *value;
    };
    const double step = number(0, "step");
    const double time = number(1, "time");
    if (fields[2] != bodies[body])
      throw fail(line_number, "body " + csv::quoted(fields[2]) + ": expected '" + bodies[body] +
                                  "' (one row per body of run.json's settings, in their order)");
    if (body == 0) {
      constexpr double kMaximumStep = 1e15;  // steps_for_duration's bound (scene.hpp)
      if (step != std::floor(step) || step < 0.0 || step > kMaximumStep ||
          (!trajectory.steps.empty() && !(step > static_cast<double>(trajectory.steps.back()))))
        throw fail(line_number,
                   "step " + csv::quoted(fields[0]) +
                       ": expected a whole number from 0 to 1e15 after the previous step");
      trajectory.steps.push_back(static_cast<long>(step));
      trajectory.times.push_back(time);
    } else if (step != static_cast<double>(trajectory.steps.back())) {
      throw fail(line_number, "step " + csv::quoted(fields[0]) + ": expected step " +
                                  std::to_string(trajectory.steps.back()) +
                                  " until every body has its row");
    }
    for (std::size_t k = 0; k < Trajectory::kStateSize; ++k)
      trajectory.states.push_back(number(kLeading + k, Trajectory::kStateColumns[k]));
    body = (body + 1) % bodies.size();
  }
  if (line_number == 0) throw fail(0, "empty; expected the trajectory.csv header");
  if (trajectory.steps.empty()) throw fail(0, "no rows after the header");
  if (body != 0 && end_rule == TrajectoryEnd::drop_partial_step) {
    trajectory.states.resize(trajectory.states.size() - body * Trajectory::kStateSize);
    trajectory.steps.pop_back();
    trajectory.times.pop_back();
    body = 0;
    if (trajectory.steps.empty()) throw fail(0, "no complete step after the header");
  }
  if (body != 0)
    throw fail(0, "the last step (" + std::to_string(trajectory.steps.back()) + ") has " +
                      std::to_string(body) + " of " + std::to_string(bodies.size()) + " body rows");
  return trajectory;
}

Trajectory read_trajectory_csv(const std::filesystem::path& path,
                               const std::vector<std::string>& bodies, TrajectoryEnd end_rule) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read");
  std::stringstream text;
  text << in.rdbuf();
  return parse_trajectory_csv(text.str(), bodies, path.string(), end_rule);
}

}  // namespace tumble
