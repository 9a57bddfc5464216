// Config files in TOML (the lab file of `gyrocal sim`, the server config of `gyrocal serve`):
// parsing with file:line:column errors, and a typed reader of one table that refuses keys
// it was not asked about. Library gyrocal::io_toml (toml++; gyrocal::io itself stays free of
// it).
#pragma once

#include <toml++/toml.h>

#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::io {

// "src:line:column" of a node.
std::string TomlWhere(const toml::node& n, std::string_view src);

// INVALID_ARGUMENT "src:line:column: what is wrong" for text that is not TOML.
Result<toml::table> ParseToml(std::string_view text, std::string_view src);

// Reads typed values of one table. Each getter marks its key as known and leaves *out
// unchanged when the key is absent; a value of the wrong type is INVALID_ARGUMENT
// "src:line:col: ctx.key must be <type>". Finish() reports the first key never asked for.
class TomlReader {
 public:
  // `ctx` names the table in messages ("server", "station[2]"; empty at the top level).
  TomlReader(const toml::table& t, std::string_view src, std::string ctx);

  Status Number(std::string_view key, double* out);
  Status Integer(std::string_view key, std::int64_t* out);
  Status String(std::string_view key, std::string* out);
  Status Bool(std::string_view key, bool* out);
  Status Strings(std::string_view key, std::vector<std::string>* out);
  const toml::table* Table(std::string_view key);
  const toml::array* Array(std::string_view key);
  // The raw node (null when absent), marked as known: for types the getters do not cover.
  const toml::node* Node(std::string_view key);

  Status Finish() const;
  // "src:line:col: ctx.key must be `what`".
  Status Bad(const toml::node& n, std::string_view key, std::string_view what) const;
  // OK when `ok`; else "src[:line:col]: ctx.key `rule`".
  Status Require(bool ok, std::string_view key, std::string_view rule) const;
  // "src: ctx.key is required".
  Status Missing(std::string_view key) const;

 private:
  template <class T, class F>
  Status Get(std::string_view key, T* out, std::string_view what, F value) {
    const toml::node* n = Node(key);
    if (!n) return Status();
    if (auto v = value(*n)) {
      *out = *v;
      return Status();
    }
    return Bad(*n, key, what);
  }

  const toml::table& t_;
  std::string_view src_;
  std::string ctx_;
  std::set<std::string> used_;
};

}  // namespace gyrocal::io
