#include "services/common/malloc_arenas.h"

#include <malloc.h>

#include <algorithm>
#include <cstdlib>
#include <thread>

namespace forklane::services {

int LimitMallocArenas() {
  if (std::getenv("MALLOC_ARENA_MAX") != nullptr) return 0;
  const int limit = std::max(2, static_cast<int>(std::thread::hardware_concurrency()));
  return mallopt(M_ARENA_MAX, limit) == 1 ? limit : 0;
}

}  // namespace forklane::services
