#include "gonio/drivers/scpi_protocol.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>

#include "gonio/drivers/quoted_line.h"

namespace gonio::drivers::scpi {
namespace {

std::string_view strip(std::string_view s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.remove_suffix(1);
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  return s;
}

tl::unexpected<Error> malformed(std::string_view what, std::string_view line) {
  return make_error(ErrorCode::kProtocol, "malformed SCPI reply \"{}\": expected {}", quoted(line),
                    what);
}

// The stripped line, or an error if it holds a control byte.
Result<std::string_view> printable(std::string_view raw, std::string_view what) {
  const std::string_view line = strip(raw);
  for (const char c : line) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7f) return malformed(what, raw);
  }
  return line;
}

char upper(char c) { return static_cast<char>(std::toupper(static_cast<unsigned char>(c))); }

}  // namespace

std::string format_command(std::string_view command) { return fmt::format("{}\n", command); }

Result<Identity> parse_identity(std::string_view raw) {
  constexpr std::string_view kWhat = "maker,model,serial,version";
  auto line = printable(raw, kWhat);
  if (!line) return make_error(std::move(line).error());
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line->find(',', start);
    fields.emplace_back(strip(line->substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (fields.size() != 4 || fields[0].empty() || fields[1].empty()) return malformed(kWhat, raw);
  return Identity{fields[0], fields[1], fields[2], fields[3]};
}

Result<bool> parse_bool(std::string_view raw) {
  auto line = printable(raw, "1 or 0");
  if (!line) return make_error(std::move(line).error());
  if (*line == "1") return true;
  if (*line == "0") return false;
  return malformed("1 or 0", raw);
}

Result<bool> parse_shutter_open(std::string_view raw) {
  auto line = printable(raw, "OPEN or CLOSED");
  if (!line) return make_error(std::move(line).error());
  if (*line == "OPEN") return true;
  if (*line == "CLOSED") return false;
  return malformed("OPEN or CLOSED", raw);
}

Result<double> parse_number(std::string_view raw) {
  auto line = printable(raw, "a number");
  if (!line) return make_error(std::move(line).error());
  const std::string text(*line);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value))
    return malformed("a number", raw);
  return value;
}

Result<ErrorEntry> parse_error_entry(std::string_view raw) {
  constexpr std::string_view kWhat = "<code>,\"<text>\"";
  auto line = printable(raw, kWhat);
  if (!line) return make_error(std::move(line).error());
  const auto comma = line->find(',');
  if (comma == std::string_view::npos) return malformed(kWhat, raw);
  // The code is SCPI's NR1: an optional sign and digits, within an int.
  std::string_view code_text = strip(line->substr(0, comma));
  if (!code_text.empty() && code_text.front() == '+') {
    code_text.remove_prefix(1);
    if (!code_text.empty() && code_text.front() == '-') return malformed(kWhat, raw);
  }
  int code = 0;
  const auto [end, ec] =
      std::from_chars(code_text.data(), code_text.data() + code_text.size(), code);
  if (code_text.empty() || ec != std::errc() || end != code_text.data() + code_text.size())
    return malformed(kWhat, raw);
  const std::string_view text = strip(line->substr(comma + 1));
  if (text.size() < 2 || text.front() != '"' || text.back() != '"') return malformed(kWhat, raw);
  return ErrorEntry{code, std::string(text.substr(1, text.size() - 2))};
}

bool keyword_matches(std::string_view keyword, std::string_view pattern) {
  std::size_t short_len = 0;
  while (short_len < pattern.size() && !std::islower(static_cast<unsigned char>(pattern[short_len])))
    ++short_len;
  auto equal = [](std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (upper(a[i]) != upper(b[i])) return false;
    return true;
  };
  return equal(keyword, pattern.substr(0, short_len)) || equal(keyword, pattern);
}

bool header_matches(std::string_view header, std::string_view pattern) {
  const bool header_query = !header.empty() && header.back() == '?';
  const bool pattern_query = !pattern.empty() && pattern.back() == '?';
  if (header_query != pattern_query) return false;
  if (header_query) {
    header.remove_suffix(1);
    pattern.remove_suffix(1);
  }
  if (!header.empty() && header.front() == ':') header.remove_prefix(1);  // optional root colon
  while (true) {
    const auto h = header.find(':');
    const auto p = pattern.find(':');
    if (!keyword_matches(header.substr(0, h), pattern.substr(0, p))) return false;
    if (h == std::string_view::npos || p == std::string_view::npos)
      return h == std::string_view::npos && p == std::string_view::npos;
    header.remove_prefix(h + 1);
    pattern.remove_prefix(p + 1);
  }
}

CommandLine split_command(std::string_view raw) {
  // White space is a space or a tab, around the line as between header and parameter.
  const auto trim = [](std::string_view s) {
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first == std::string_view::npos) return std::string_view();
    return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
  };
  const std::string_view line = trim(raw);
  const auto space = line.find_first_of(" \t");
  if (space == std::string_view::npos) return {std::string(line), ""};
  return {std::string(line.substr(0, space)), std::string(trim(line.substr(space + 1)))};
}

std::string format_error_entry(const ErrorEntry& entry) {
  return fmt::format("{},\"{}\"", entry.code, entry.text);
}

}  // namespace gonio::drivers::scpi
