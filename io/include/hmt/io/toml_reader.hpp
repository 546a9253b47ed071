#pragma once
// Strict, position-aware reading of one TOML table: every read names the
// file, line, dotted key and value in its error; done() rejects unknown keys.
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "hmt/io/problem.hpp"

namespace hmt::io {

class TableReader {
 public:
  TableReader(const toml::table& table, std::string file, std::string prefix);

  double number(const std::string& key);                       // required, finite
  std::optional<double> optional_number(const std::string& key);
  double positive(const std::string& key);                     // required, finite, > 0
  std::optional<double> optional_positive(const std::string& key);
  // The same within a physical range (0, max]: "must be at most MAX (its physical range)".
  double positive(const std::string& key, double max);
  std::optional<double> optional_positive(const std::string& key, double max);
  long long integer(const std::string& key, long long fallback);
  // An array of finite numbers; an array of [a, b] pairs of finite numbers.
  std::optional<std::vector<double>> optional_numbers(const std::string& key);
  std::optional<std::vector<std::pair<double, double>>> optional_pairs(const std::string& key);
  bool is_array(const std::string& key) const;
  bool boolean(const std::string& key, bool fallback);
  std::string string(const std::string& key);
  std::optional<std::string> optional_string(const std::string& key);
  // The string at key if it is one (else nullopt, and the key stays unread for another read).
  std::optional<std::string> optional_string_if_string(const std::string& key);
  std::vector<std::string> strings(const std::string& key);   // required array of strings
  // A string that must be one of `choices`.
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     std::optional<std::string> fallback = std::nullopt);
  TableReader table(const std::string& key);                   // required sub-table
  std::vector<TableReader> tables(const std::string& key);     // required array of tables
  bool has(const std::string& key) const;
  bool is_table(const std::string& key) const;

  // Throws for every key present but never read.
  void done() const;
  // Marks a key as read by another reader of the same document (done() passes it).
  void skip(const std::string& key) { used_.insert(key); }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const;  // names key and its value
  [[noreturn]] void fail_table(const std::string& why) const;                    // names the table

  const std::string& file() const { return file_; }
  std::string dotted(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }

 private:
  const toml::node* get(const std::string& key);
  std::string where(const toml::node* n) const;

  const toml::table& table_;
  std::string file_, prefix_;
  std::set<std::string> used_;
};

// A whole TOML document; ProblemError "PATH:LINE: what the parser says" when malformed.
toml::table parse_toml(const std::string& text, const std::string& path);

// The value of a node as it was written (for messages).
std::string node_text(const toml::node& n);

// A TOML table as JSON (for echoing inputs).
nlohmann::json to_json(const toml::table& t);

}  // namespace hmt::io
