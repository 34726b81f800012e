// glibc's malloc gives each new thread an arena of its own, up to eight per
// core, and keeps every arena at the high-water mark of what its threads
// allocated: a service whose gRPC threads come and go grows with the number
// of threads that ever allocated, not with what it holds (docs/benchmarks.md,
// "The warehouse hour": routing 470 -> 800 MB over a run). Every Forklane
// process bounds them at its start.
#ifndef FORKLANE_SERVICES_COMMON_MALLOC_ARENAS_H_
#define FORKLANE_SERVICES_COMMON_MALLOC_ARENAS_H_

namespace forklane::services {

// One arena per core, at least two; MALLOC_ARENA_MAX in the environment, when
// set, is glibc's and stays. Call it first thing in main(), before any thread
// starts. Returns the bound it set, or 0 when it left the environment's.
int LimitMallocArenas();

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_MALLOC_ARENAS_H_
