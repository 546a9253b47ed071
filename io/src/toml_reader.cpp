#include "hmt/io/toml_reader.hpp"

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "hmt/options.hpp"

namespace hmt::io {

std::string node_text(const toml::node& n) {
  if (auto v = n.as_floating_point()) return fmt::format("{}", v->get());
  if (auto v = n.as_integer()) return fmt::format("{}", v->get());
  if (auto v = n.as_string()) return hmt::quote_value(v->get());
  if (auto v = n.as_boolean()) return v->get() ? "true" : "false";
  if (n.is_table()) return "{table}";
  if (n.is_array()) return "[array]";
  return "(value)";
}

toml::table parse_toml(const std::string& text, const std::string& path) {
  try {
    return toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    throw ProblemError(fmt::format("{}:{}: {}", one_line(path), e.source().begin.line, one_line(e.description())));
  }
}

TableReader::TableReader(const toml::table& table, std::string file, std::string prefix)
    : table_(table), file_(std::move(file)), prefix_(std::move(prefix)) {}

std::string TableReader::where(const toml::node* n) const {
  const auto line = n ? n->source().begin.line : table_.source().begin.line;
  return line > 0 ? fmt::format("{}:{}", one_line(file_), line) : one_line(file_);
}

bool TableReader::has(const std::string& key) const { return table_.contains(key); }

const toml::node* TableReader::get(const std::string& key) {
  used_.insert(key);
  return table_.get(key);
}

void TableReader::fail(const std::string& key, const std::string& why) const {
  const toml::node* n = table_.get(key);
  if (n) throw ProblemError(fmt::format("{}: {} = {}: {}", where(n), one_line(dotted(key)), node_text(*n), one_line(why)));
  throw ProblemError(fmt::format("{}: {}: {}", where(nullptr), one_line(dotted(key)), one_line(why)));
}

void TableReader::fail_table(const std::string& why) const {
  throw ProblemError(fmt::format("{}: [{}]: {}", where(nullptr), prefix_.empty() ? "top level" : one_line(prefix_), one_line(why)));
}

std::optional<double> TableReader::optional_number(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) return std::nullopt;
  double v;
  if (auto f = n->as_floating_point()) v = f->get();
  else if (auto i = n->as_integer()) v = double(i->get());
  else fail(key, "expected a number");
  if (!std::isfinite(v)) fail(key, "must be a finite number");
  return v;
}

double TableReader::number(const std::string& key) {
  auto v = optional_number(key);
  if (!v) fail(key, "missing (a number is required)");
  return *v;
}

std::optional<double> TableReader::optional_positive(const std::string& key) {
  auto v = optional_number(key);
  if (v && *v <= 0.0) fail(key, "must be positive");
  return v;
}

double TableReader::positive(const std::string& key) {
  auto v = optional_positive(key);
  if (!v) fail(key, "missing (a positive number is required)");
  return *v;
}

std::optional<double> TableReader::optional_positive(const std::string& key, double max) {
  auto v = optional_positive(key);
  if (v && *v > max) fail(key, fmt::format("must be at most {:g} (its physical range)", max));
  return v;
}

double TableReader::positive(const std::string& key, double max) {
  auto v = optional_positive(key, max);
  if (!v) fail(key, "missing (a positive number is required)");
  return *v;
}

bool TableReader::is_array(const std::string& key) const {
  const toml::node* n = table_.get(key);
  return n && n->is_array();
}

namespace {
bool finite_number(const toml::node& n, double& v) {
  if (auto f = n.as_floating_point()) v = f->get();
  else if (auto i = n.as_integer()) v = double(i->get());
  else return false;
  return std::isfinite(v);
}
}  // namespace

std::optional<std::vector<double>> TableReader::optional_numbers(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) fail(key, "expected an array of numbers");
  std::vector<double> out;
  for (std::size_t k = 0; k < a->size(); ++k) {
    double v;
    if (!finite_number(*a->get(k), v)) fail(key, fmt::format("element {} is not a finite number", k + 1));
    out.push_back(v);
  }
  return out;
}

std::optional<std::vector<std::pair<double, double>>> TableReader::optional_pairs(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) return std::nullopt;
  const toml::array* a = n->as_array();
  if (!a) fail(key, "expected an array of [time, value] pairs");
  std::vector<std::pair<double, double>> out;
  for (std::size_t k = 0; k < a->size(); ++k) {
    const toml::array* p = a->get(k)->as_array();
    double x, y;
    if (!p || p->size() != 2 || !finite_number(*p->get(0), x) || !finite_number(*p->get(1), y))
      fail(key, fmt::format("element {} is not a pair of finite numbers [a, b]", k + 1));
    out.emplace_back(x, y);
  }
  return out;
}

long long TableReader::integer(const std::string& key, long long fallback) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  if (auto i = n->as_integer()) return i->get();
  fail(key, "expected an integer");
}

std::optional<std::string> TableReader::optional_string(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) return std::nullopt;
  if (auto s = n->as_string()) return std::string(s->get());
  fail(key, "expected a string");
}

std::optional<std::string> TableReader::optional_string_if_string(const std::string& key) {
  const toml::node* n = table_.get(key);
  if (!n || !n->as_string()) return std::nullopt;
  used_.insert(key);
  return std::string(n->as_string()->get());
}

std::vector<std::string> TableReader::strings(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) fail(key, "missing (an array of names is required)");
  const toml::array* a = n->as_array();
  if (!a) fail(key, "expected an array of names, e.g. [\"e\", \"out\"]");
  std::vector<std::string> out;
  for (std::size_t k = 0; k < a->size(); ++k) {
    const auto* s = a->get(k)->as_string();
    if (!s) fail(key, fmt::format("element {} is not a string", k + 1));
    out.emplace_back(s->get());
  }
  return out;
}

bool TableReader::boolean(const std::string& key, bool fallback) {
  const toml::node* n = get(key);
  if (!n) return fallback;
  if (auto b = n->as_boolean()) return b->get();
  fail(key, "expected true or false");
}

std::string TableReader::string(const std::string& key) {
  auto v = optional_string(key);
  if (!v) fail(key, "missing (a string is required)");
  return *v;
}

std::string TableReader::choice(const std::string& key, const std::vector<std::string>& choices,
                                std::optional<std::string> fallback) {
  auto v = optional_string(key);
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "\"" : ", \"") + c + "\"";
  if (!v) {
    if (fallback) return *fallback;
    fail(key, "missing (one of " + list + " is required)");
  }
  for (const auto& c : choices)
    if (*v == c) return *v;
  fail(key, "expected one of " + list);
}

TableReader TableReader::table(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) fail_table("missing table [" + dotted(key) + "]");
  if (!n->is_table()) fail(key, "expected a table");
  return TableReader(*n->as_table(), file_, dotted(key));
}

std::vector<TableReader> TableReader::tables(const std::string& key) {
  const toml::node* n = get(key);
  if (!n) fail(key, "missing (an array of tables is required)");
  const toml::array* a = n->as_array();
  if (!a) fail(key, "expected an array of tables, e.g. [{ v_kmh = 8, F_kN = 20, weight = 1 }]");
  std::vector<TableReader> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::table* t = (*a)[i].as_table();
    if (!t) fail(key, fmt::format("element {} is not a table", i + 1));
    out.emplace_back(*t, file_, fmt::format("{}[{}]", dotted(key), i + 1));
  }
  return out;
}

bool TableReader::is_table(const std::string& key) const {
  const toml::node* n = table_.get(key);
  return n && n->is_table();
}

void TableReader::done() const {
  for (const auto& [k, n] : table_) {
    const std::string key(k.str());
    if (!used_.count(key))
      throw ProblemError(fmt::format("{}: {} = {}: unknown key", where(&n), one_line(dotted(key)), node_text(n)));
  }
}

nlohmann::json to_json(const toml::table& t) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, n] : t) {
    const std::string key(k.str());
    if (auto s = n.as_table()) j[key] = to_json(*s);
    else if (auto f = n.as_floating_point()) j[key] = f->get();
    else if (auto i = n.as_integer()) j[key] = i->get();
    else if (auto b = n.as_boolean()) j[key] = b->get();
    else if (auto str = n.as_string()) j[key] = str->get();
    else if (auto arr = n.as_array()) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& e : *arr) {
        if (auto et = e.as_table()) a.push_back(to_json(*et));
        else if (auto ef = e.as_floating_point()) a.push_back(ef->get());
        else if (auto ei = e.as_integer()) a.push_back(ei->get());
        else if (auto es = e.as_string()) a.push_back(es->get());
        else a.push_back(node_text(e));
      }
      j[key] = a;
    } else j[key] = node_text(n);
  }
  return j;
}

}  // namespace hmt::io
