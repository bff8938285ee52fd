// Helpers for the CLI tests: spawn the built `tumble` executable (TUMBLE_CLI_PATH) with its
// stdout and stderr captured in files, wait for it or signal it, and read its CSV output.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace tumble_cli_test {

namespace fs = std::filesystem;

inline std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

inline void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// Splits text into lines at '\n'; a final line without '\n' is kept (and marked incomplete by
// the caller comparing text.back()).
inline std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string current;
  for (const char c : text) {
    if (c == '\n') {
      lines.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) lines.push_back(current);
  return lines;
}

inline std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::string current;
  for (const char c : line) {
    if (c == ',') {
      fields.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  fields.push_back(current);
  return fields;
}

// The whole field is a number in strtod syntax, not NaN ("inf" is accepted: energy.csv writes
// min_gap = inf when there is no contact pair).
inline std::optional<double> parse_number(const std::string& field) {
  if (field.empty() || std::isspace(static_cast<unsigned char>(field.front()))) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(field.c_str(), &end);
  if (end != field.c_str() + field.size() || errno == ERANGE || std::isnan(value))
    return std::nullopt;
  return value;
}

inline std::optional<long> parse_integer(const std::string& field) {
  if (field.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(field.c_str(), &end, 10);
  if (end != field.c_str() + field.size() || errno == ERANGE) return std::nullopt;
  return value;
}

// A CSV file as header + rows of fields; `complete` is false if the file does not end with '\n'.
struct Csv {
  std::string header;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  bool complete = true;
};

inline Csv read_csv(const fs::path& path) {
  const std::string text = read_text(path);
  Csv csv;
  csv.complete = text.empty() || text.back() == '\n';
  const std::vector<std::string> lines = split_lines(text);
  if (lines.empty()) return csv;
  csv.header = lines.front();
  csv.columns = split_fields(csv.header);
  for (size_t i = 1; i < lines.size(); ++i) csv.rows.push_back(split_fields(lines[i]));
  return csv;
}

inline size_t column_index(const Csv& csv, const std::string& name) {
  for (size_t i = 0; i < csv.columns.size(); ++i)
    if (csv.columns[i] == name) return i;
  ADD_FAILURE() << "no column " << name << " in " << csv.header;
  return 0;
}

// A column's fields as numbers (a field that is not one fails the test and reads as NaN).
inline std::vector<double> column_values(const Csv& csv, const std::string& name) {
  const size_t column = column_index(csv, name);
  std::vector<double> values;
  for (const auto& row : csv.rows) {
    const std::optional<double> value = parse_number(row.at(column));
    EXPECT_TRUE(value.has_value()) << name << " = " << row.at(column);
    values.push_back(value.value_or(std::nan("")));
  }
  return values;
}

inline double column_sum(const Csv& csv, const std::string& name) {
  double sum = 0.0;
  for (const double value : column_values(csv, name)) sum += value;
  return sum;
}

// A running or finished `tumble` process.
struct Process {
  pid_t pid = -1;
  fs::path stdout_path;
  fs::path stderr_path;
};

struct Result {
  int exit_code = -1;   // WEXITSTATUS, or -1 if the process did not exit normally
  int term_signal = 0;  // the signal that killed it, if any
  bool timed_out = false;
  std::string out;
  std::string err;
};

// Starts TUMBLE_CLI_PATH with `args` in directory `cwd`; stdout and stderr go to files in
// `capture_dir` named after `tag`. SIGINT and SIGTERM have their default disposition and no
// signal is blocked in the child, whatever the test runner does.
inline Process spawn_cli(const std::vector<std::string>& args, const fs::path& cwd,
                         const fs::path& capture_dir, const std::string& tag) {
  Process process;
  process.stdout_path = capture_dir / (tag + ".stdout");
  process.stderr_path = capture_dir / (tag + ".stderr");
  std::vector<std::string> argv_storage;
  argv_storage.emplace_back(TUMBLE_CLI_PATH);
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, process.stdout_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, process.stderr_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t defaults;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGINT);
  sigaddset(&defaults, SIGTERM);
  posix_spawnattr_setsigdefault(&attributes, &defaults);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attributes, &none);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  const int error = posix_spawn(&process.pid, argv[0], &actions, &attributes, argv.data(), environ);
  posix_spawnattr_destroy(&attributes);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0)
    throw std::runtime_error(std::string("posix_spawn ") + argv[0] + ": " + std::strerror(error));
  return process;
}

// Waits up to `timeout` for the process; kills it (SIGKILL) when the time is up.
inline Result wait_cli(Process& process,
                       std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
  Result result;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(process.pid, &status, WNOHANG);
    if (done == process.pid) break;
    if (done < 0 && errno != EINTR) throw std::runtime_error("waitpid failed");
    if (std::chrono::steady_clock::now() > deadline) {
      result.timed_out = true;
      kill(process.pid, SIGKILL);
      waitpid(process.pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  process.pid = -1;
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) result.term_signal = WTERMSIG(status);
  result.out = read_text(process.stdout_path);
  result.err = read_text(process.stderr_path);
  return result;
}

// A fixture with a fresh temporary root per test and root/capture for the spawned processes'
// stdout and stderr. The root is removed after a passing test and kept (and printed) after a
// failing one.
class TemporaryRootTest : public ::testing::Test {
 protected:
  explicit TemporaryRootTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + prefix_ + "_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr) << pattern << ": " << std::strerror(errno);
    root_ = pattern;
    capture_ = root_ / "capture";
    fs::create_directories(capture_);
  }
  void TearDown() override {
    if (!HasFailure()) {
      std::error_code ignored;
      fs::remove_all(root_, ignored);
    } else {
      std::printf("(test files kept in %s)\n", root_.c_str());
    }
  }

  fs::path root_, capture_;
  int runs_ = 0;

 private:
  std::string prefix_;
};

}  // namespace tumble_cli_test
