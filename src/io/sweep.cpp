#include "tumble/io/sweep.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "tumble/io/energy_report.hpp"
#include "tumble/io/scene.hpp"

namespace tumble {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// Bounds that keep a sweep a sweep: a SPEC with more tasks than this is almost surely a typo.
constexpr long kMaxTasks = 1000000;

std::string describe(const json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

// Errors name the file and the JSON path, like the scene reader's.
class SpecReader {
 public:
  explicit SpecReader(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void fail(const std::string& path, const std::string& expected,
                         const json* got = nullptr) const {
    throw SceneError(file_ + ": " + (path.empty() ? "(top level)" : path) + ": " + expected +
                     (got != nullptr ? ", got " + describe(*got) : ""));
  }
  void only_keys(const json& object, const std::string& path,
                 const std::set<std::string>& allowed) const {
    for (const auto& [key, value] : object.items())
      if (!allowed.contains(key)) {
        std::string list;
        for (const std::string& k : allowed) list += (list.empty() ? "" : ", ") + k;
        fail(path.empty() ? key : path + "." + key, "unknown key (expected one of " + list + ")");
      }
  }
  const json& object(const json& value, const std::string& path) const {
    if (!value.is_object()) fail(path, "expected an object", &value);
    return value;
  }
  double positive(const json& value, const std::string& path, const char* unit) const {
    if (!value.is_number() || !(value.get<double>() > 0.0) || !std::isfinite(value.get<double>()))
      fail(path, std::string("expected a positive number (") + unit + ")", &value);
    return value.get<double>();
  }
  long integer(const json& value, const std::string& path, long low, long high) const {
    if (!value.is_number_integer() || value.get<long long>() < low || value.get<long long>() > high)
      fail(path,
           "expected an integer in [" + std::to_string(low) + ", " + std::to_string(high) + "]",
           &value);
    return static_cast<long>(value.get<long long>());
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

// SplitMix64 (Steele, Lea & Flood 2014): a few lines, the same numbers on every platform (the
// standard distributions are not specified bit for bit).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

// A parameter as the SPEC gave it: numbers in their shortest round-trip form (0.49, not
// 0.48999999999999999), strings without quotes, anything else as JSON.
std::string parameter_text(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  return value.dump();
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The rows of the last step in trajectory.csv: body name -> (x, y, z).
std::vector<std::pair<std::string, std::array<double, 3>>> final_positions(const fs::path& file) {
  std::vector<std::pair<std::string, std::array<double, 3>>> out;
  std::ifstream in(file);
  std::string line, last_step;
  std::getline(in, line);  // header: step,time,body,x,y,z,...
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream row(line);
    for (std::string f; std::getline(row, f, ',');) fields.push_back(f);
    if (fields.size() < 6) continue;
    if (fields[0] != last_step) {
      out.clear();
      last_step = fields[0];
    }
    out.push_back(
        {fields[2],
         {std::strtod(fields[3].c_str(), nullptr), std::strtod(fields[4].c_str(), nullptr),
          std::strtod(fields[5].c_str(), nullptr)}});
  }
  return out;
}

}  // namespace

SweepSpec load_sweep_spec(const fs::path& path) {
  const SpecReader r(path.string());
  std::string text;
  try {
    text = read_text(path);
  } catch (const std::runtime_error&) {
    throw SceneError(path.string() + ": cannot read the file");
  }
  json root;
  try {
    root = json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::exception& e) {
    throw SceneError(path.string() + ": invalid JSON: " + e.what());
  }
  r.object(root, "");
  r.only_keys(root, "", {"scene", "grid", "samples", "run"});
  SweepSpec spec;
  spec.spec_path = path;
  if (!root.contains("scene") || !root["scene"].is_string() ||
      root["scene"].get<std::string>().empty())
    r.fail("scene", "expected the scene file's path (a string)",
           root.contains("scene") ? &root["scene"] : nullptr);
  const fs::path scene = root["scene"].get<std::string>();
  spec.scene = fs::absolute(scene.is_absolute() ? scene : path.parent_path() / scene);
  std::set<std::string> keys;
  auto new_key = [&](const std::string& key, const std::string& at) {
    if (key.empty()) r.fail(at, "expected a --set path (e.g. materials.block.friction)");
    if (!keys.insert(key).second) r.fail(at, "the key is swept twice (in grid and samples)");
  };
  if (root.contains("grid")) {
    for (const auto& [key, values] : r.object(root["grid"], "grid").items()) {
      const std::string at = "grid." + key;
      new_key(key, at);
      if (!values.is_array() || values.empty())
        r.fail(at, "expected a non-empty array of values", &values);
      spec.grid.emplace_back(key, std::vector<json>(values.begin(), values.end()));
    }
  }
  if (root.contains("samples")) {
    const json& samples = r.object(root["samples"], "samples");
    r.only_keys(samples, "samples", {"count", "seed", "parameters"});
    if (!samples.contains("count")) r.fail("samples.count", "missing (the number of samples)");
    spec.sample_count = r.integer(samples["count"], "samples.count", 1, kMaxTasks);
    if (samples.contains("seed"))
      spec.seed = static_cast<std::uint64_t>(
          r.integer(samples["seed"], "samples.seed", 0, std::numeric_limits<long>::max()));
    if (!samples.contains("parameters"))
      r.fail("samples.parameters", "missing (key -> {\"uniform\": [low, high]}, ...)");
    for (const auto& [key, law] : r.object(samples["parameters"], "samples.parameters").items()) {
      const std::string at = "samples.parameters." + key;
      new_key(key, at);
      if (!law.is_object() || law.size() != 1)
        r.fail(at,
               "expected one of {\"uniform\": [low, high]}, {\"log_uniform\": [low, high]}, "
               "{\"choice\": [values]}",
               &law);
      SampledParameter p;
      p.key = key;
      const std::string kind = law.begin().key();
      const json& arguments = law.begin().value();
      const std::string argument_path = at + "." + kind;
      if (kind == "choice") {
        p.kind = SampledParameter::Kind::choice;
        if (!arguments.is_array() || arguments.empty())
          r.fail(argument_path, "expected a non-empty array of values", &arguments);
        p.choices.assign(arguments.begin(), arguments.end());
      } else if (kind == "uniform" || kind == "log_uniform") {
        p.kind = kind == "uniform" ? SampledParameter::Kind::uniform
                                   : SampledParameter::Kind::log_uniform;
        const bool numbers = arguments.is_array() && arguments.size() == 2 &&
                             arguments[0].is_number() && arguments[1].is_number();
        if (!numbers) r.fail(argument_path, "expected [low, high]", &arguments);
        p.low = arguments[0].get<double>();
        p.high = arguments[1].get<double>();
        if (!std::isfinite(p.low) || !std::isfinite(p.high) || !(p.low < p.high) ||
            (kind == "log_uniform" && !(p.low > 0.0)))
          r.fail(argument_path,
                 kind == "uniform" ? "expected finite low < high" : "expected 0 < low < high",
                 &arguments);
      } else {
        r.fail(at + "." + kind, "unknown law (expected uniform, log_uniform or choice)");
      }
      spec.sampled.push_back(std::move(p));
    }
  }
  if (root.contains("run")) {
    const json& run = r.object(root["run"], "run");
    r.only_keys(run, "run", {"steps", "duration", "time_step"});
    if (run.contains("steps") && run.contains("duration"))
      r.fail("run", "expected steps or duration, not both");
    if (run.contains("steps"))
      spec.steps = r.integer(run["steps"], "run.steps", 1, std::numeric_limits<int>::max());
    if (run.contains("duration")) spec.duration = r.positive(run["duration"], "run.duration", "s");
    if (run.contains("time_step"))
      spec.time_step = r.positive(run["time_step"], "run.time_step", "s");
  }
  double count = static_cast<double>(std::max<long>(spec.sample_count, 1));
  for (const auto& axis : spec.grid) count *= static_cast<double>(axis.second.size());
  if (count > static_cast<double>(kMaxTasks))
    r.fail("grid",
           "the sweep has " + number(count) + " tasks, more than " + std::to_string(kMaxTasks));
  return spec;
}

json sweep_spec_json(const SweepSpec& spec) {
  json out;
  out["scene"] = spec.scene.string();
  if (!spec.grid.empty()) {
    out["grid"] = json::object();
    for (const auto& [key, values] : spec.grid) out["grid"][key] = values;
  }
  if (spec.sample_count > 0) {
    json parameters = json::object();
    for (const SampledParameter& p : spec.sampled) {
      switch (p.kind) {
        case SampledParameter::Kind::uniform:
          parameters[p.key] = {{"uniform", {p.low, p.high}}};
          break;
        case SampledParameter::Kind::log_uniform:
          parameters[p.key] = {{"log_uniform", {p.low, p.high}}};
          break;
        case SampledParameter::Kind::choice:
          parameters[p.key] = {{"choice", p.choices}};
          break;
      }
    }
    out["samples"] = {
        {"count", spec.sample_count}, {"seed", spec.seed}, {"parameters", parameters}};
  }
  json run = json::object();
  if (spec.steps) run["steps"] = *spec.steps;
  if (spec.duration) run["duration"] = *spec.duration;
  if (spec.time_step) run["time_step"] = *spec.time_step;
  if (!run.empty()) out["run"] = run;
  return out;
}

std::vector<SweepTask> expand_tasks(const SweepSpec& spec) {
  std::vector<json> points{json::object()};
  for (const auto& [key, values] : spec.grid) {
    std::vector<json> next;
    for (const json& point : points)
      for (const json& value : values) {
        json p = point;
        p[key] = value;
        next.push_back(std::move(p));
      }
    points = std::move(next);
  }
  std::vector<json> samples{json::object()};
  if (spec.sample_count > 0) {
    samples.clear();
    for (long s = 0; s < spec.sample_count; ++s) {
      // Sample s of seed S: its own stream, seeded by hashing S and then s (seed + s would make
      // seed 8's samples seed 7's shifted by one).
      SplitMix64 rng{
          SplitMix64{SplitMix64{spec.seed}.next() ^ static_cast<std::uint64_t>(s)}.next()};
      json sample = json::object();
      for (const SampledParameter& p : spec.sampled) {
        const double u = rng.unit();
        switch (p.kind) {
          case SampledParameter::Kind::uniform:
            sample[p.key] = p.low + (p.high - p.low) * u;
            break;
          case SampledParameter::Kind::log_uniform:
            sample[p.key] = std::exp(std::log(p.low) + (std::log(p.high) - std::log(p.low)) * u);
            break;
          case SampledParameter::Kind::choice:
            sample[p.key] =
                p.choices[std::min(p.choices.size() - 1,
                                   static_cast<size_t>(u * static_cast<double>(p.choices.size())))];
            break;
        }
      }
      samples.push_back(std::move(sample));
    }
  }
  std::vector<SweepTask> tasks;
  for (const json& point : points)
    for (const json& sample : samples) {
      SweepTask task;
      task.id = static_cast<long>(tasks.size());
      task.overrides = point;
      task.overrides.update(sample);
      tasks.push_back(std::move(task));
    }
  return tasks;
}

std::vector<std::string> parameter_names(const SweepSpec& spec) {
  std::vector<std::string> names;
  for (const auto& axis : spec.grid) names.push_back(axis.first);
  for (const SampledParameter& p : spec.sampled) names.push_back(p.key);
  return names;
}

std::string tasks_jsonl(const std::vector<SweepTask>& tasks) {
  std::string out;
  for (const SweepTask& task : tasks)
    out += json{{"id", task.id}, {"overrides", task.overrides}}.dump() + "\n";
  return out;
}

std::vector<SweepTask> read_tasks_jsonl(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot read");
  std::vector<SweepTask> tasks;
  std::string line;
  for (long number = 1; std::getline(in, line); ++number) {
    try {
      const json row = json::parse(line);
      SweepTask task;
      task.id = row.at("id").get<long>();
      task.overrides = row.at("overrides");
      if (task.id != static_cast<long>(tasks.size()) || !task.overrides.is_object())
        throw std::runtime_error("ids must count from 0");
      tasks.push_back(std::move(task));
    } catch (const std::exception& e) {
      throw RunOutputError(path.string() + ": line " + std::to_string(number) +
                           ": not a task written by tumble sweep (" + e.what() + ")");
    }
  }
  return tasks;
}

fs::path task_directory(const fs::path& sweep_directory, long id) {
  char name[32];
  std::snprintf(name, sizeof name, "%04ld", id);
  return sweep_directory / "runs" / name;
}

std::vector<std::string> task_run_arguments(const SweepSpec& spec, const SweepTask& task,
                                            const fs::path& sweep_directory) {
  std::vector<std::string> args{"run", spec.scene.string(), "-o",
                                task_directory(sweep_directory, task.id).string()};
  for (const auto& [key, value] : task.overrides.items()) {
    args.push_back("--set");
    args.push_back(key + "=" + value.dump());
  }
  if (spec.steps) args.insert(args.end(), {"--steps", std::to_string(*spec.steps)});
  if (spec.duration) args.insert(args.end(), {"--duration", number(*spec.duration)});
  if (spec.time_step) args.insert(args.end(), {"--dt", number(*spec.time_step)});
  return args;
}

std::string task_status(const fs::path& run_directory) {
  try {
    const RunFacts facts = read_run_json(run_directory / "run.json");
    return facts.status.value_or("missing");
  } catch (const std::exception&) {
    return "missing";
  }
}

std::string sweep_summary_csv(const SweepSpec& spec, const std::vector<SweepTask>& tasks,
                              const fs::path& sweep_directory) {
  const std::vector<std::string> parameters = parameter_names(spec);
  struct Row {
    std::vector<std::string> fields;
    std::vector<std::pair<std::string, std::array<double, 3>>> positions;
  };
  std::vector<Row> rows;
  std::vector<std::string> bodies;  // union of body names, in order of first appearance
  for (const SweepTask& task : tasks) {
    const fs::path dir = task_directory(sweep_directory, task.id);
    Row row;
    row.fields.push_back(std::to_string(task.id));
    for (const std::string& p : parameters)
      row.fields.push_back(
          csv_field(task.overrides.contains(p) ? parameter_text(task.overrides[p]) : ""));
    const std::string status = task_status(dir);
    row.fields.push_back(status);
    // run.json's totals, then the report's figures; empty where the run has none.
    std::vector<std::string> figures(11);
    try {
      std::ifstream in(dir / "run.json");
      const json run = json::parse(in);
      const json& totals = run.at("totals");
      figures[0] = std::to_string(totals.at("steps").get<long>());
      figures[1] = std::to_string(totals.at("nonconverged_steps").get<long>());
      figures[2] = number(totals.at("wall_seconds").get<double>());
    } catch (const std::exception&) {
    }
    try {
      const EnergySummary s =
          summarize_energy(read_energy_csv(dir / "energy.csv"), read_run_json(dir / "run.json"));
      figures[3] = number(s.initial_total);
      figures[4] = number(s.final_total);
      figures[5] = number(s.min_total);
      figures[6] = number(s.max_total);
      figures[7] = number(s.final_relative_energy_drift);
      figures[8] = number(s.max_relative_energy_gain);
      if (s.min_gap) figures[9] = number(*s.min_gap);
      if (s.max_joint_error) figures[10] = number(*s.max_joint_error);
    } catch (const std::exception&) {
    }
    row.fields.insert(row.fields.end(), figures.begin(), figures.end());
    row.positions = final_positions(dir / "trajectory.csv");
    for (const auto& [name, x] : row.positions)
      if (std::find(bodies.begin(), bodies.end(), name) == bodies.end()) bodies.push_back(name);
    rows.push_back(std::move(row));
  }
  std::string out = "task";
  for (const std::string& p : parameters) out += "," + csv_field(p);
  out +=
      ",status,steps,nonconverged_steps,wall_seconds,initial_energy,final_energy,min_energy,"
      "max_energy,relative_drift,max_relative_gain,min_gap,max_joint_error";
  for (const std::string& b : bodies)
    for (const char* axis : {".x", ".y", ".z"}) out += "," + csv_field(b + axis);
  out += "\n";
  for (const Row& row : rows) {
    std::string line;
    for (const std::string& f : row.fields) line += (line.empty() ? "" : ",") + f;
    for (const std::string& b : bodies) {
      const auto it = std::find_if(row.positions.begin(), row.positions.end(),
                                   [&](const auto& p) { return p.first == b; });
      for (int k = 0; k < 3; ++k)
        line += "," + (it != row.positions.end() ? number(it->second[static_cast<size_t>(k)])
                                                 : std::string());
    }
    out += line + "\n";
  }
  return out;
}

}  // namespace tumble
