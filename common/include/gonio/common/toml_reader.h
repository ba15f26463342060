// Typed, validated reading of TOML configuration.
//
// Every getter returns a Result whose error names the file, the line, the full key path,
// the offending value and the bound it violates, e.g.
//   examples/ref4-sim.toml:31: axis.light.velocity = -3: must be > 0
// Tables also reject keys they do not know, so that a typo is an error, not a silent
// default.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <toml++/toml.h>
#include <vector>

#include "gonio/common/error.h"

namespace gonio {

class TomlTable {
 public:
  // Parses a whole file; the error carries file:line:column.
  static Result<TomlTable> parse_file(const std::string& path);
  // Parses text; `origin` names it in errors.
  static Result<TomlTable> parse_string(std::string_view text, std::string origin);

  bool contains(std::string_view key) const;
  std::vector<std::string> keys() const;
  const std::string& path() const { return path_; }  // dotted key path of this table
  const std::string& origin() const { return doc_->origin; }

  Result<double> number(std::string_view key) const;
  Result<double> number_or(std::string_view key, double fallback) const;
  // A number with lo <= value <= hi.
  Result<double> number_in(std::string_view key, double fallback, double lo, double hi) const;
  Result<std::int64_t> integer(std::string_view key) const;
  Result<std::int64_t> integer_in(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                  std::int64_t hi) const;
  Result<std::string> string(std::string_view key) const;
  Result<std::string> string_or(std::string_view key, std::string fallback) const;
  Result<bool> boolean_or(std::string_view key, bool fallback) const;
  // An array of strings; the error names the element that is not one.
  Result<std::vector<std::string>> strings_or(std::string_view key,
                                              std::vector<std::string> fallback) const;
  // A date, written as a TOML local date (2026-03-01) or a string: "YYYY-MM-DD" as written
  // (a string is not checked here).
  Result<std::string> date_or(std::string_view key, std::string fallback) const;
  Result<TomlTable> table(std::string_view key) const;
  // An absent table reads as an empty one.
  Result<TomlTable> table_or_empty(std::string_view key) const;

  // An error if this table holds a key not in `known`.
  Result<void> expect_only(std::initializer_list<std::string_view> known) const;

  // "file:line: key.path" for messages about a key of this table.
  std::string where(std::string_view key) const;

 private:
  struct Document {
    toml::table root;
    std::string origin;
  };
  TomlTable(std::shared_ptr<const Document> doc, const toml::table* table, std::string path)
      : doc_(std::move(doc)), table_(table), path_(std::move(path)) {}
  std::string key_path(std::string_view key) const;

  std::shared_ptr<const Document> doc_;
  const toml::table* table_ = nullptr;
  std::string path_;
};

}  // namespace gonio
