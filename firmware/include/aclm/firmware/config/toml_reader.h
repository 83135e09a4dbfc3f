#pragma once
// Validated reading of TOML configuration files (toml++). Every error names the file, the
// line, the full key and what is allowed, e.g.
//   robots/b1-z1.toml:7:8: body.mass: 0 is out of range [1, 500]
//   scenarios/x.toml:3:1: [mpc]: missing required key 'dt' (number in [0.001, 0.1])
//   payloads/box.toml:9:1: unknown key 'handels' (known here: name, mass, inertia, handles)
// Each TomlTable records the keys read; Finish() rejects the rest, so a typo never passes
// silently. Start-up code only: allocates and throws ConfigError.

#include <array>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <toml++/toml.h>
#include <vector>


namespace aclm::firmware {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class TomlTable {
 public:
  TomlTable(const toml::table* table, std::shared_ptr<const std::string> file, std::string path);

  bool Has(std::string_view key) const;

  // Required values (missing → error naming the key and the allowed range).
  double Number(std::string_view key, double min, double max);
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max);
  bool Bool(std::string_view key);
  std::string String(std::string_view key, std::initializer_list<std::string_view> allowed = {});
  // Optional values with a default.
  double Number(std::string_view key, double min, double max, double fallback);
  std::int64_t Integer(std::string_view key, std::int64_t min, std::int64_t max,
                       std::int64_t fallback);
  bool Bool(std::string_view key, bool fallback);
  std::string String(std::string_view key, std::string fallback,
                     std::initializer_list<std::string_view> allowed = {});

  // Arrays of numbers, each within [min, max]; length within [min_len, max_len].
  std::vector<double> Numbers(std::string_view key, std::size_t min_len, std::size_t max_len,
                              double min, double max);
  template <std::size_t N>
  std::array<double, N> Vector(std::string_view key, double min, double max) {
    const std::vector<double> v = Numbers(key, N, N, min, max);
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) out[i] = v[i];
    return out;
  }
  template <std::size_t N>
  std::array<double, N> Vector(std::string_view key, double min, double max,
                               const std::array<double, N>& fallback) {
    return Has(key) ? Vector<N>(key, min, max) : (MarkUsed(key), fallback);
  }
  // An array of fixed-length number arrays, e.g. 4 hip offsets of 3 numbers.
  template <std::size_t N>
  std::vector<std::array<double, N>> Vectors(std::string_view key, std::size_t min_count,
                                             std::size_t max_count, double min, double max) {
    std::vector<std::array<double, N>> out;
    for (const std::vector<double>& row : NumberRows(key, min_count, max_count, N, min, max)) {
      std::array<double, N> a{};
      for (std::size_t i = 0; i < N; ++i) a[i] = row[i];
      out.push_back(a);
    }
    return out;
  }

  TomlTable Table(std::string_view key);
  std::vector<TomlTable> Tables(std::string_view key, std::size_t min_count, std::size_t max_count);

  // Counts an optional key that is absent as known, so that Finish() lists it among the
  // keys allowed here (an optional sub-table the file leaves out).
  void Allow(std::string_view key) { MarkUsed(key); }
  // Rejects keys that were never read. Call once all keys are consumed.
  void Finish() const;
  // Throws ConfigError located at `key` (or at the table if the key is absent).
  [[noreturn]] void Fail(std::string_view key, const std::string& message) const;

  const std::string& file() const { return *file_; }
  const std::string& path() const { return path_; }

 private:
  std::vector<std::vector<double>> NumberRows(std::string_view key, std::size_t min_count,
                                              std::size_t max_count, std::size_t row_len,
                                              double min, double max);
  const toml::node* Get(std::string_view key) const;
  const toml::node& Require(std::string_view key, const char* expected);
  std::string Where(const toml::node* node) const;
  std::string FullKey(std::string_view key) const;
  void MarkUsed(std::string_view key) { used_.insert(std::string(key)); }

  const toml::table* table_;
  std::shared_ptr<const std::string> file_;
  std::string path_;  // dotted path of this table ("" for the root)
  std::set<std::string> used_;
};

// A parsed file; keeps the tree alive for the TomlTable views made from it.
class TomlDocument {
 public:
  // Parses `path`; a syntax error becomes ConfigError "file:line:col: <parser message>".
  // `display_name` is used in messages (default: the path as given).
  static TomlDocument Load(const std::string& path, const std::string& display_name = "");
  static TomlDocument Parse(std::string_view text, const std::string& display_name);
  TomlTable Root() const;
  ~TomlDocument();
  TomlDocument(TomlDocument&&) noexcept;
  TomlDocument& operator=(TomlDocument&&) noexcept;

 private:
  TomlDocument() = default;
  std::unique_ptr<toml::table> root_;
  std::shared_ptr<const std::string> name_;
};

}  // namespace aclm::firmware
