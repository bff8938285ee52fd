// Fields of the CSV files `tumble run` writes (comma-separated, no quoting: body names cannot
// hold a comma or a quote, docs/scenes.md), shared by the readers of energy.csv and
// trajectory.csv.
#pragma once

#include <charconv>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace tumble::csv {

inline std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string_view::npos) return fields;
    start = comma + 1;
  }
}

// The whole field as a number (inf and nan included), or nothing (empty, trailing characters,
// out of range).
inline std::optional<double> parse_number(std::string_view field) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
  if (field.empty() || error != std::errc() || end != field.data() + field.size())
    return std::nullopt;
  return value;
}

inline std::string quoted(std::string_view text) {
  constexpr std::size_t kShown = 40;  // keep the message on one readable line
  std::string shown(text.substr(0, kShown));
  if (text.size() > kShown) shown += "...";
  return "'" + shown + "'";
}

}  // namespace tumble::csv
