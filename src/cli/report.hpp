// `tumble report DIR`: the energy of a run as a plot (DIR/energy.png, drawn by gnuplot) and as a
// summary of "key: value" lines (DIR/report.txt and stdout); docs/scenes.md describes both.
#pragma once

#include <filesystem>
#include <string>

namespace tumble::cli {

// Reads DIR/energy.csv and, when present, DIR/run.json; writes DIR/report.txt, prints it, then
// renders DIR/energy.png. energy.csv is only read; report.txt and energy.png are replaced
// atomically (written under a temporary name in DIR, then renamed).
// Returns the exit code: 0, or 2 after a one-line message on stderr when energy.csv or run.json
// is malformed. Throws std::runtime_error (exit code 1) when a file cannot be read or written, or
// gnuplot is missing or fails.
int report(const std::filesystem::path& directory);

// Shared with `tumble sweep`. Replaces `target` atomically (a temporary file in its folder, then
// a rename); throws std::runtime_error when it cannot be written.
void write_atomically(const std::filesystem::path& target, const std::string& text);
// Draws column `y` against column `x` (header names) of the CSV file `csv_name` in `directory` as
// points into the PNG `target`, by the same gnuplot path as the report; throws
// std::runtime_error when gnuplot is missing or fails.
void plot_csv_columns(const std::filesystem::path& directory, const std::string& csv_name,
                      const std::string& x, const std::string& y,
                      const std::filesystem::path& target, const std::string& title);

}  // namespace tumble::cli
