#include "gonio/common/toml_reader.h"

#include <fstream>
#include <limits>
#include <sstream>

namespace gonio {
namespace {

std::string describe(const toml::node& node) {
  std::ostringstream out;
  if (node.is_string()) {
    out << '"' << node.as_string()->get() << '"';
  } else if (node.is_table()) {
    out << "a table";
  } else if (node.is_array()) {
    out << "an array";
  } else {
    node.visit([&out](const auto& value) { out << value; });
  }
  return out.str();
}

}  // namespace

Result<TomlTable> TomlTable::parse_string(std::string_view text, std::string origin) {
  try {
    auto doc = std::make_shared<Document>();
    doc->root = toml::parse(text, origin);
    doc->origin = std::move(origin);
    const toml::table* root = &doc->root;
    return TomlTable(std::move(doc), root, "");
  } catch (const toml::parse_error& e) {
    return make_error(ErrorCode::kInvalidArgument, "{}:{}:{}: {}", origin, e.source().begin.line,
                      e.source().begin.column, e.description());
  }
}

Result<TomlTable> TomlTable::parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(ErrorCode::kInvalidArgument, "{}: cannot read file", path);
  std::ostringstream text;
  text << in.rdbuf();
  return parse_string(text.str(), path);
}

bool TomlTable::contains(std::string_view key) const { return table_->contains(key); }

std::vector<std::string> TomlTable::keys() const {
  std::vector<std::string> out;
  for (const auto& [key, value] : *table_) out.emplace_back(key.str());
  return out;
}

std::string TomlTable::key_path(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

std::string TomlTable::where(std::string_view key) const {
  const toml::node* node = table_->get(key);
  const auto line = node != nullptr ? node->source().begin.line : table_->source().begin.line;
  return fmt::format("{}:{}: {}", doc_->origin, line, key_path(key));
}

Result<double> TomlTable::number(std::string_view key) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return make_error(ErrorCode::kInvalidArgument, "{}: required number is missing", where(key));
  if (auto v = node->value<double>(); v && (node->is_floating_point() || node->is_integer()))
    return *v;
  return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be a number", where(key),
                    describe(*node));
}

Result<double> TomlTable::number_or(std::string_view key, double fallback) const {
  if (!contains(key)) return fallback;
  return number(key);
}

Result<double> TomlTable::number_in(std::string_view key, double fallback, double lo,
                                    double hi) const {
  auto value = number_or(key, fallback);
  if (!value) return value;
  if (!(*value >= lo && *value <= hi))
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be in [{}, {}]", where(key),
                      *value, lo, hi);
  return value;
}

Result<std::int64_t> TomlTable::integer(std::string_view key) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return make_error(ErrorCode::kInvalidArgument, "{}: required integer is missing", where(key));
  if (!node->is_integer())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be an integer", where(key),
                      describe(*node));
  return node->as_integer()->get();
}

Result<std::int64_t> TomlTable::integer_in(std::string_view key, std::int64_t fallback,
                                           std::int64_t lo, std::int64_t hi) const {
  std::int64_t value = fallback;
  if (contains(key)) {
    auto got = integer(key);
    if (!got) return got;
    value = *got;
  }
  if (value < lo || value > hi)
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be in [{}, {}]", where(key),
                      value, lo, hi);
  return value;
}

Result<std::string> TomlTable::string(std::string_view key) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return make_error(ErrorCode::kInvalidArgument, "{}: required string is missing", where(key));
  if (!node->is_string())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be a string", where(key),
                      describe(*node));
  return node->as_string()->get();
}

Result<std::string> TomlTable::string_or(std::string_view key, std::string fallback) const {
  if (!contains(key)) return fallback;
  return string(key);
}

Result<std::vector<std::string>> TomlTable::strings_or(std::string_view key,
                                                       std::vector<std::string> fallback) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return fallback;
  const toml::array* array = node->as_array();
  if (array == nullptr)
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be an array of strings",
                      where(key), describe(*node));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const toml::node& element = *array->get(i);
    if (!element.is_string())
      return make_error(ErrorCode::kInvalidArgument, "{}[{}] = {}: must be a string", where(key), i,
                        describe(element));
    out.push_back(element.as_string()->get());
  }
  return out;
}

Result<std::string> TomlTable::date_or(std::string_view key, std::string fallback) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return fallback;
  if (const auto* d = node->as_date())
    return fmt::format("{:04}-{:02}-{:02}", d->get().year, d->get().month, d->get().day);
  if (!node->is_string())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be a date (2026-03-01)",
                      where(key), describe(*node));
  return node->as_string()->get();
}

Result<bool> TomlTable::boolean_or(std::string_view key, bool fallback) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return fallback;
  if (!node->is_boolean())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be true or false", where(key),
                      describe(*node));
  return node->as_boolean()->get();
}

Result<TomlTable> TomlTable::table(std::string_view key) const {
  const toml::node* node = table_->get(key);
  if (node == nullptr) return make_error(ErrorCode::kInvalidArgument, "{}: required table is missing", where(key));
  if (!node->is_table())
    return make_error(ErrorCode::kInvalidArgument, "{} = {}: must be a table", where(key),
                      describe(*node));
  return TomlTable(doc_, node->as_table(), key_path(key));
}

Result<TomlTable> TomlTable::table_or_empty(std::string_view key) const {
  if (contains(key)) return table(key);
  static const toml::table kEmpty;
  return TomlTable(doc_, &kEmpty, key_path(key));
}

Result<void> TomlTable::expect_only(std::initializer_list<std::string_view> known) const {
  for (const auto& [key, value] : *table_) {
    bool found = false;
    for (auto k : known) found = found || k == key.str();
    if (!found) {
      std::string list;
      for (auto k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      return make_error(ErrorCode::kInvalidArgument, "{}: unknown key (known keys: {})",
                        where(key.str()), list);
    }
  }
  return {};
}

}  // namespace gonio
