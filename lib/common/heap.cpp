#include "common/heap.hpp"

#include <cstdlib>  // defines __GLIBC__ on glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace adfield {

void retain_freed_memory() {
#if defined(__GLIBC__)
  // Blocks below 32 MiB (the most glibc's own adaptive threshold reaches on 64 bits) come from
  // the heap: a subset likelihood's are below 1 MiB, the lattice reduction at 300 steps ~6 MiB;
  // larger one-off buffers keep their own mapping, given back when freed. Up to 1 GiB of free
  // memory at the top is kept rather than trimmed.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

}  // namespace adfield
