#include "tumble/io/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "tumble/io/energy_report.hpp"

namespace tumble {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr char kMagic[8] = {'T', 'U', 'M', 'B', 'L', 'E', 'C', 'K'};
constexpr std::uint32_t kFormatVersion = 1;

template <typename T>
void put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

template <typename T>
T get(const std::string& in, size_t& offset, const fs::path& file) {
  T value{};
  if (in.size() - offset < sizeof value)
    throw RunOutputError(file.string() + ": truncated (not a complete checkpoint)");
  std::memcpy(&value, in.data() + offset, sizeof value);
  offset += sizeof value;
  return value;
}

std::string read_all(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read (" + std::strerror(errno) + ")");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace

std::uint64_t scene_hash(const Scene& scene) {
  const std::string text = scene.settings.dump() + "\n" + TUMBLE_VERSION;
  std::uint64_t h = 14695981039346656037ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

void write_checkpoint(const fs::path& file, const Checkpoint& c) {
  json totals = {{"steps", c.totals.steps},
                 {"newton_iterations", c.totals.newton_iterations},
                 {"line_search_steps", c.totals.line_search_steps},
                 {"nonconverged_steps", c.totals.nonconverged_steps},
                 {"friction_lag_capped_steps", c.totals.friction_lag_capped_steps},
                 {"split_steps", c.totals.split_steps},
                 {"euler_fallback_steps", c.totals.euler_fallback_steps},
                 {"restitution_impacts", c.totals.restitution_impacts},
                 {"landing_restart_steps", c.totals.landing_restart_steps},
                 {"wall_seconds", c.totals.wall_seconds},
                 {"stage_seconds", stage_seconds_json(c.totals.stage_seconds)},
                 {"failures", json::array()}};
  for (const FailedStep& f : c.totals.failures)
    totals["failures"].push_back({{"step", f.step}, {"time", f.time}, {"reason", f.reason}});
  const std::string meta = totals.dump();
  std::string out(kMagic, sizeof kMagic);
  put(out, kFormatVersion);
  put(out, c.scene_hash);
  put(out, static_cast<std::int64_t>(c.step));
  put(out, static_cast<std::uint64_t>(meta.size()));
  out += meta;
  put(out, static_cast<std::uint64_t>(c.state.size()));
  out += c.state;
  // Temporary file, fsync, rename, fsync of the folder: the machine may die at any moment.
  const fs::path temporary = file.string() + ".tmp";
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0)
    throw std::runtime_error(temporary.string() + ": cannot write (" + std::strerror(errno) + ")");
  size_t written = 0;
  while (written < out.size()) {
    const ssize_t n = ::write(fd, out.data() + written, out.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = std::strerror(errno);
      ::close(fd);
      throw std::runtime_error(temporary.string() + ": cannot write (" + reason + ")");
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0)
    throw std::runtime_error(temporary.string() + ": cannot write (" + std::strerror(errno) + ")");
  fs::rename(temporary, file);
  const int dir = ::open(file.parent_path().empty() ? "." : file.parent_path().c_str(), O_RDONLY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

Checkpoint read_checkpoint(const fs::path& file) {
  const std::string in = read_all(file);
  if (in.size() < sizeof kMagic || std::memcmp(in.data(), kMagic, sizeof kMagic) != 0)
    throw RunOutputError(file.string() + ": not a Tumble checkpoint");
  size_t offset = sizeof kMagic;
  if (get<std::uint32_t>(in, offset, file) != kFormatVersion)
    throw RunOutputError(file.string() + ": a checkpoint of another format version");
  Checkpoint c;
  c.scene_hash = get<std::uint64_t>(in, offset, file);
  c.step = static_cast<long>(get<std::int64_t>(in, offset, file));
  const auto meta_size = get<std::uint64_t>(in, offset, file);
  if (in.size() - offset < meta_size) throw RunOutputError(file.string() + ": truncated");
  try {
    const json totals = json::parse(in.substr(offset, meta_size));
    offset += meta_size;
    c.totals.steps = totals.at("steps").get<long>();
    c.totals.newton_iterations = totals.at("newton_iterations").get<long>();
    c.totals.line_search_steps = totals.at("line_search_steps").get<long>();
    c.totals.nonconverged_steps = totals.at("nonconverged_steps").get<long>();
    c.totals.friction_lag_capped_steps = totals.at("friction_lag_capped_steps").get<long>();
    c.totals.split_steps = totals.value("split_steps", 0L);  // absent before 2026-12-21
    c.totals.restitution_impacts = totals.value("restitution_impacts", 0L);      // 2026-12-22
    c.totals.euler_fallback_steps = totals.value("euler_fallback_steps", 0L);    // 2026-12-22
    c.totals.landing_restart_steps = totals.value("landing_restart_steps", 0L);  // 2026-12-24
    c.totals.wall_seconds = totals.at("wall_seconds").get<double>();
    c.totals.stage_seconds =
        stage_seconds_from_json(totals.value("stage_seconds", json::object()));  // 2026-12-25
    for (const json& f : totals.at("failures"))
      c.totals.failures.push_back({f.at("step").get<long>(), f.at("time").get<double>(),
                                   f.at("reason").get<std::string>()});
  } catch (const json::exception& e) {
    throw RunOutputError(file.string() + ": damaged totals (" + e.what() + ")");
  }
  const auto state_size = get<std::uint64_t>(in, offset, file);
  if (in.size() - offset != state_size)
    throw RunOutputError(file.string() + ": truncated (not a complete checkpoint)");
  c.state = in.substr(offset);
  return c;
}

long truncate_csv_rows(const fs::path& file, long last_step, std::optional<long> drop_step) {
  const std::string text = read_all(file);
  size_t start = text.find('\n');
  if (start == std::string::npos) return -1;  // a header only (or less): nothing to cut
  ++start;
  // The rows kept are a prefix (steps only grow, and drop_step is at most last_step, so its
  // rows come last): the file is cut at one offset, never rewritten.
  size_t cut = start;
  long last_kept = -1;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    if (end == std::string::npos) break;  // an incomplete line: the run was killed writing it
    const long step = std::strtol(text.c_str() + start, nullptr, 10);
    if (step > last_step || (drop_step && step == *drop_step)) break;
    last_kept = step;
    start = end + 1;
    cut = start;
  }
  if (cut < text.size()) fs::resize_file(file, cut);
  return last_kept;
}

}  // namespace tumble
