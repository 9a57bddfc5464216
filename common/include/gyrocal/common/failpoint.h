// Failpoints: named places where a crash test makes the process die at an exact instant
// (docs/reliability.md). The environment variable GYROCAL_FAILPOINTS arms them, read once at
// the first failpoint passed: a comma-separated list of NAME=N, e.g.
// "engine.checkpoint=3,store.complete_job=1": the N-th time the process passes NAME it
// sends itself SIGKILL (no cleanup, no flush: as a power loss or kill -9 would). Unset — as
// in every production run — a failpoint costs the check of one initialised static.
//
// The names are the places listed in docs/reliability.md ("Failpoints").
//
// Thread-safety: Failpoint may be called from any thread.
#pragma once

#include <string_view>

namespace gyrocal {

void Failpoint(std::string_view name);

}  // namespace gyrocal
