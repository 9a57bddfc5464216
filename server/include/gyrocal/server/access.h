// API access: the bearer tokens of the server config ([[token]], docs/server.md) and their
// roles (docs/api.md "Auth"). Every API adapter authorises its calls against these.
//
// Thread-safety: value types.
#pragma once

#include <string>

namespace gyrocal::server {

struct ApiToken {
  std::string token;
  std::string user;  // the actor written to the audit log
  std::string role;  // "operator", "qa" or "admin"
};

}  // namespace gyrocal::server
