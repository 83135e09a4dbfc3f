#include "aclm/firmware/config/toml_reader.h"

#include <cmath>
#include <sstream>
#include <toml++/toml.h>

namespace aclm::firmware {

namespace {

std::string FormatNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string TypeName(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

// Numbers may be written as integers or floats.
bool AsNumber(const toml::node* n, double* out) {
  if (n == nullptr) return false;
  if (auto f = n->as_floating_point()) {
    *out = f->get();
    return true;
  }
  if (auto i = n->as_integer()) {
    *out = static_cast<double>(i->get());
    return true;
  }
  return false;
}

}  // namespace

TomlTable::TomlTable(const toml::table* table, std::shared_ptr<const std::string> file,
                     std::string path)
    : table_(table), file_(std::move(file)), path_(std::move(path)) {}

const toml::node* TomlTable::Get(std::string_view key) const { return table_->get(key); }

bool TomlTable::Has(std::string_view key) const { return Get(key) != nullptr; }

std::string TomlTable::FullKey(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

std::string TomlTable::Where(const toml::node* node) const {
  const toml::source_region& src = node != nullptr ? node->source() : table_->source();
  std::ostringstream s;
  s << *file_;
  if (src.begin.line > 0) s << ":" << src.begin.line << ":" << src.begin.column;
  return s.str();
}

void TomlTable::Fail(std::string_view key, const std::string& message) const {
  const toml::node* n = Get(key);
  throw ConfigError(Where(n) + ": " + FullKey(key) + ": " + message);
}

const toml::node& TomlTable::Require(std::string_view key, const char* expected) {
  MarkUsed(key);
  const toml::node* n = Get(key);
  if (n == nullptr) {
    throw ConfigError(Where(nullptr) + ": [" + (path_.empty() ? std::string("top level") : path_) +
                      "]: missing required key '" + std::string(key) + "' (" + expected + ")");
  }
  return *n;
}

double TomlTable::Number(std::string_view key, double min, double max) {
  const std::string expected = "number in [" + FormatNumber(min) + ", " + FormatNumber(max) + "]";
  const toml::node& n = Require(key, expected.c_str());
  double v = 0;
  if (!AsNumber(&n, &v)) Fail(key, "expected " + expected + ", got " + TypeName(n));
  if (!std::isfinite(v) || v < min || v > max) {
    Fail(key, FormatNumber(v) + " is out of range [" + FormatNumber(min) + ", " +
                  FormatNumber(max) + "]");
  }
  return v;
}

double TomlTable::Number(std::string_view key, double min, double max, double fallback) {
  if (!Has(key)) {
    MarkUsed(key);
    return fallback;
  }
  return Number(key, min, max);
}

std::int64_t TomlTable::Integer(std::string_view key, std::int64_t min, std::int64_t max) {
  const std::string expected =
      "integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  const toml::node& n = Require(key, expected.c_str());
  const auto* i = n.as_integer();
  if (i == nullptr) Fail(key, "expected " + expected + ", got " + TypeName(n));
  const std::int64_t v = i->get();
  if (v < min || v > max) {
    Fail(key, std::to_string(v) + " is out of range [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  return v;
}

std::int64_t TomlTable::Integer(std::string_view key, std::int64_t min, std::int64_t max,
                                std::int64_t fallback) {
  if (!Has(key)) {
    MarkUsed(key);
    return fallback;
  }
  return Integer(key, min, max);
}

bool TomlTable::Bool(std::string_view key) {
  const toml::node& n = Require(key, "true or false");
  const auto* b = n.as_boolean();
  if (b == nullptr) Fail(key, "expected true or false, got " + TypeName(n));
  return b->get();
}

bool TomlTable::Bool(std::string_view key, bool fallback) {
  if (!Has(key)) {
    MarkUsed(key);
    return fallback;
  }
  return Bool(key);
}

std::string TomlTable::String(std::string_view key, std::initializer_list<std::string_view> allowed) {
  std::string expected = "a string";
  if (allowed.size() > 0) {
    expected = "one of";
    for (std::string_view a : allowed) expected += " '" + std::string(a) + "'";
  }
  const toml::node& n = Require(key, expected.c_str());
  const auto* s = n.as_string();
  if (s == nullptr) Fail(key, "expected " + expected + ", got " + TypeName(n));
  const std::string v = s->get();
  if (allowed.size() > 0) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || (a == v);
    if (!ok) Fail(key, "'" + v + "' is not " + expected);
  }
  return v;
}

std::string TomlTable::String(std::string_view key, std::string fallback,
                              std::initializer_list<std::string_view> allowed) {
  if (!Has(key)) {
    MarkUsed(key);
    return fallback;
  }
  return String(key, allowed);
}

std::vector<double> TomlTable::Numbers(std::string_view key, std::size_t min_len,
                                       std::size_t max_len, double min, double max) {
  const std::string len = min_len == max_len
                              ? std::to_string(min_len)
                              : std::to_string(min_len) + " to " + std::to_string(max_len);
  const std::string expected = "array of " + len + " numbers in [" + FormatNumber(min) + ", " +
                               FormatNumber(max) + "]";
  const toml::node& n = Require(key, expected.c_str());
  const auto* arr = n.as_array();
  if (arr == nullptr) Fail(key, "expected " + expected + ", got " + TypeName(n));
  if (arr->size() < min_len || arr->size() > max_len) {
    Fail(key, "has " + std::to_string(arr->size()) + " elements, expected " + len);
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    double v = 0;
    if (!AsNumber(arr->get(i), &v)) {
      Fail(key, "element " + std::to_string(i) + ": expected a number, got " +
                    TypeName(*arr->get(i)));
    }
    if (!std::isfinite(v) || v < min || v > max) {
      Fail(key, "element " + std::to_string(i) + ": " + FormatNumber(v) + " is out of range [" +
                    FormatNumber(min) + ", " + FormatNumber(max) + "]");
    }
    out.push_back(v);
  }
  return out;
}

std::vector<std::vector<double>> TomlTable::NumberRows(std::string_view key, std::size_t min_count,
                                                       std::size_t max_count, std::size_t row_len,
                                                       double min, double max) {
  const std::string expected = "array of " + std::to_string(min_count) +
                               (min_count == max_count ? "" : " to " + std::to_string(max_count)) +
                               " arrays of " + std::to_string(row_len) + " numbers";
  const toml::node& n = Require(key, expected.c_str());
  const auto* arr = n.as_array();
  if (arr == nullptr) Fail(key, "expected " + expected + ", got " + TypeName(n));
  if (arr->size() < min_count || arr->size() > max_count) {
    Fail(key, "has " + std::to_string(arr->size()) + " rows, expected " + expected);
  }
  std::vector<std::vector<double>> rows;
  for (std::size_t r = 0; r < arr->size(); ++r) {
    const auto* row = arr->get(r)->as_array();
    if (row == nullptr || row->size() != row_len) {
      Fail(key, "row " + std::to_string(r) + ": expected an array of " + std::to_string(row_len) +
                    " numbers");
    }
    std::vector<double> values;
    for (std::size_t i = 0; i < row_len; ++i) {
      double v = 0;
      if (!AsNumber(row->get(i), &v)) {
        Fail(key, "row " + std::to_string(r) + " element " + std::to_string(i) +
                      ": expected a number");
      }
      if (!std::isfinite(v) || v < min || v > max) {
        Fail(key, "row " + std::to_string(r) + " element " + std::to_string(i) + ": " +
                      FormatNumber(v) + " is out of range [" + FormatNumber(min) + ", " +
                      FormatNumber(max) + "]");
      }
      values.push_back(v);
    }
    rows.push_back(std::move(values));
  }
  return rows;
}

TomlTable TomlTable::Table(std::string_view key) {
  const toml::node& n = Require(key, "a table");
  const auto* t = n.as_table();
  if (t == nullptr) Fail(key, "expected a table, got " + TypeName(n));
  return TomlTable(t, file_, FullKey(key));
}

std::vector<TomlTable> TomlTable::Tables(std::string_view key, std::size_t min_count,
                                         std::size_t max_count) {
  const std::string expected = "array of " + std::to_string(min_count) + " to " +
                               std::to_string(max_count) + " tables ([[" + FullKey(key) + "]])";
  std::vector<TomlTable> out;
  if (!Has(key) && min_count == 0) {
    MarkUsed(key);
    return out;
  }
  const toml::node& n = Require(key, expected.c_str());
  const auto* arr = n.as_array();
  if (arr == nullptr) Fail(key, "expected " + expected + ", got " + TypeName(n));
  if (arr->size() < min_count || arr->size() > max_count) {
    Fail(key, "has " + std::to_string(arr->size()) + " entries, expected " + expected);
  }
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto* t = arr->get(i)->as_table();
    if (t == nullptr) Fail(key, "entry " + std::to_string(i) + " is not a table");
    out.emplace_back(t, file_, FullKey(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

void TomlTable::Finish() const {
  for (const auto& [k, node] : *table_) {
    const std::string key(k.str());
    if (used_.count(key) == 0) {
      std::string known;
      for (const std::string& u : used_) known += (known.empty() ? "" : ", ") + u;
      throw ConfigError(Where(&node) + ": unknown key '" + FullKey(key) + "' (known here: " +
                        (known.empty() ? std::string("none") : known) + ")");
    }
  }
}

TomlDocument TomlDocument::Load(const std::string& path, const std::string& display_name) {
  TomlDocument doc;
  doc.name_ = std::make_shared<const std::string>(display_name.empty() ? path : display_name);
  try {
    doc.root_ = std::make_unique<toml::table>(toml::parse_file(path));
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << *doc.name_;
    if (e.source().begin.line > 0) s << ":" << e.source().begin.line << ":" << e.source().begin.column;
    s << ": " << e.description();
    throw ConfigError(s.str());
  }
  return doc;
}

TomlDocument TomlDocument::Parse(std::string_view text, const std::string& display_name) {
  TomlDocument doc;
  doc.name_ = std::make_shared<const std::string>(display_name);
  try {
    doc.root_ = std::make_unique<toml::table>(toml::parse(text, display_name));
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << display_name << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
      << e.description();
    throw ConfigError(s.str());
  }
  return doc;
}

TomlTable TomlDocument::Root() const { return TomlTable(root_.get(), name_, ""); }

TomlDocument::~TomlDocument() = default;
TomlDocument::TomlDocument(TomlDocument&&) noexcept = default;
TomlDocument& TomlDocument::operator=(TomlDocument&&) noexcept = default;

}  // namespace aclm::firmware
