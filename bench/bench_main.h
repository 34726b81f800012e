// -----------------------------------------------------------------------------
// File: bench_main.h
// -----------------------------------------------------------------------------
//
// The main of every Google Benchmark binary of Forklane: Google Benchmark's
// own flags (--benchmark_filter, ...), plus --version and a line of --help
// like every Forklane binary. In a benchmark's .cc:
//
//   FL_BENCHMARK_MAIN("planner_microbench", "the routing core's hot paths")
#ifndef FORKLANE_BENCH_BENCH_MAIN_H_
#define FORKLANE_BENCH_BENCH_MAIN_H_

#include <cstdio>
#include <string_view>

#include "benchmark/benchmark.h"
#include "core/common/version.h"

namespace forklane::bench {

inline int BenchmarkMain(int argc, char** argv, const char* name, const char* what) {
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]) == "--version") {
      std::printf("%s %s\n", name, forklane::Version());
      return 0;
    }
    if (std::string_view(argv[i]) == "--help") {  // then Google Benchmark's own usage
      std::printf("%s: Google Benchmark of %s (docs/benchmarks.md)\n\n", name, what);
      std::fflush(stdout);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace forklane::bench

#define FL_BENCHMARK_MAIN(name, what) \
  int main(int argc, char** argv) { return ::forklane::bench::BenchmarkMain(argc, argv, name, what); }

#endif  // FORKLANE_BENCH_BENCH_MAIN_H_
