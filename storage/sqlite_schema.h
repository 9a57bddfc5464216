// Private to gyrocal::storage: the SQLite migrations, applied in order at open.
#pragma once

#include <string>
#include <vector>

namespace gyrocal::storage::internal {

struct Migration {
  int version;       // 1, 2, ...: increasing, not necessarily contiguous
  std::string name;  // recorded in schema_migrations
  std::string sql;   // a script of DDL statements
};

// All migrations, by increasing version. Add-only: never edit a released entry.
const std::vector<Migration>& Migrations();

}  // namespace gyrocal::storage::internal
