// gyrocal verify: the store's integrity checks (docs/storage.md "gyrocal verify"), one
// line per check or problem, exit 0 when everything passes and 1 when anything is wrong.
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

#include "cli/commands.h"
#include "gyrocal/storage/sqlite_store.h"

namespace gyrocal::cli {

namespace {

std::string ResolveDataDir(const VerifyArgs& a) {
  if (!a.data_dir.empty()) return a.data_dir;
  const char* env = std::getenv("GYROCAL_DATA_DIR");
  return env != nullptr && *env != '\0' ? env : "./gyrocal-data";
}

bool IsFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace

int RunVerify(const GlobalArgs& /*g*/, const VerifyArgs& a) {
  const std::string dir = ResolveDataDir(a);
  const std::string db = storage::SqliteDbPath(dir);
  // Checked first so that verify never creates an empty store where none was.
  if (!IsFile(db)) {
    return ReportError(InvalidArgumentError("--data-dir: '" + dir +
                                            "' is not a gyrocal data directory (no " + db + ")"));
  }
  Result<std::unique_ptr<storage::Store>> store = storage::OpenSqliteStore(dir);
  if (!store.ok()) {
    // The file exists, so failing to open it is damage, not bad input.
    std::fprintf(stderr, "gyrocal: error: %s\n", store.status().message().c_str());
    return kExitFailure;
  }
  Result<storage::VerifyReport> report = (*store)->Verify();
  if (!report.ok()) {
    std::fprintf(stderr, "gyrocal: error: %s\n", report.status().message().c_str());
    return kExitFailure;
  }
  std::size_t problems = 0;
  for (const storage::VerifyCheck& c : report->checks) {
    if (c.ok()) {
      std::printf("ok: %s (%s)\n", c.name.c_str(), c.summary.c_str());
      continue;
    }
    for (const std::string& p : c.problems) {
      std::printf("FAILED: %s: %s\n", c.name.c_str(), p.c_str());
      ++problems;
    }
  }
  if (problems == 0) {
    std::printf("verify: %s: all %zu checks passed\n", dir.c_str(), report->checks.size());
    return kExitOk;
  }
  std::printf("verify: %s: %zu problem%s found\n", dir.c_str(), problems, problems == 1 ? "" : "s");
  return kExitFailure;
}

}  // namespace gyrocal::cli
