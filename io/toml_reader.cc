#include "gyrocal/io/toml_reader.h"

#include <fmt/format.h>

namespace gyrocal::io {

std::string TomlWhere(const toml::node& n, std::string_view src) {
  return fmt::format("{}:{}:{}", src, n.source().begin.line, n.source().begin.column);
}

Result<toml::table> ParseToml(std::string_view text, std::string_view src) {
  try {
    return toml::parse(text, src);
  } catch (const toml::parse_error& e) {
    return InvalidArgumentError(fmt::format("{}:{}:{}: {}", src, e.source().begin.line,
                                            e.source().begin.column, e.description()));
  }
}

TomlReader::TomlReader(const toml::table& t, std::string_view src, std::string ctx)
    : t_(t), src_(src), ctx_(std::move(ctx)) {}

Status TomlReader::Number(std::string_view key, double* out) {
  return Get<double>(key, out, "a number", [](const toml::node& n) { return n.value<double>(); });
}

Status TomlReader::Integer(std::string_view key, std::int64_t* out) {
  return Get<std::int64_t>(key, out, "an integer",
                           [](const toml::node& n) { return n.value_exact<std::int64_t>(); });
}

Status TomlReader::String(std::string_view key, std::string* out) {
  return Get<std::string>(key, out, "a string",
                          [](const toml::node& n) { return n.value_exact<std::string>(); });
}

Status TomlReader::Bool(std::string_view key, bool* out) {
  return Get<bool>(key, out, "true or false",
                   [](const toml::node& n) { return n.value_exact<bool>(); });
}

Status TomlReader::Strings(std::string_view key, std::vector<std::string>* out) {
  const toml::node* n = Node(key);
  if (!n) return Status();
  const toml::array* a = n->as_array();
  std::vector<std::string> v;
  for (std::size_t i = 0; a && i < a->size(); ++i) {
    auto s = (*a)[i].value_exact<std::string>();
    if (!s) break;
    v.push_back(*s);
  }
  if (!a || v.size() != a->size()) return Bad(*n, key, "an array of strings");
  *out = std::move(v);
  return Status();
}

const toml::table* TomlReader::Table(std::string_view key) {
  used_.insert(std::string(key));
  return t_.get_as<toml::table>(key);
}

const toml::array* TomlReader::Array(std::string_view key) {
  used_.insert(std::string(key));
  return t_.get_as<toml::array>(key);
}

const toml::node* TomlReader::Node(std::string_view key) {
  used_.insert(std::string(key));
  return t_.get(key);
}

Status TomlReader::Finish() const {
  for (const auto& [k, v] : t_) {
    if (!used_.count(std::string(k.str()))) {
      return InvalidArgumentError(fmt::format("{}: unknown key {}{}{}", TomlWhere(v, src_), ctx_,
                                              ctx_.empty() ? "" : ".", k.str()));
    }
  }
  return Status();
}

Status TomlReader::Bad(const toml::node& n, std::string_view key, std::string_view what) const {
  return InvalidArgumentError(
      fmt::format("{}: {}.{} must be {}", TomlWhere(n, src_), ctx_, key, what));
}

Status TomlReader::Require(bool ok, std::string_view key, std::string_view rule) const {
  if (ok) return Status();
  const toml::node* n = t_.get(key);
  return InvalidArgumentError(
      fmt::format("{}: {}.{} {}", n ? TomlWhere(*n, src_) : std::string(src_), ctx_, key, rule));
}

Status TomlReader::Missing(std::string_view key) const {
  return InvalidArgumentError(fmt::format("{}: {}.{} is required", src_, ctx_, key));
}

}  // namespace gyrocal::io
