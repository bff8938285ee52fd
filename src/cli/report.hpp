// `tumble report DIR`: the energy of a run as a plot (DIR/energy.png, drawn by gnuplot) and as a
// summary of "key: value" lines (DIR/report.txt and stdout); docs/scenes.md describes both.
#pragma once

#include <filesystem>

namespace tumble::cli {

// Reads DIR/energy.csv and, when present, DIR/run.json; writes DIR/report.txt, prints it, then
// renders DIR/energy.png. energy.csv is only read; report.txt and energy.png are replaced
// atomically (written under a temporary name in DIR, then renamed).
// Returns the exit code: 0, or 2 after a one-line message on stderr when energy.csv or run.json
// is malformed. Throws std::runtime_error (exit code 1) when a file cannot be read or written, or
// gnuplot is missing or fails.
int report(const std::filesystem::path& directory);

}  // namespace tumble::cli
