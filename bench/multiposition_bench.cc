// PLACEHOLDER (issue 3 in progress): replaced by its owner.
#include <benchmark/benchmark.h>
BENCHMARK_MAIN();
