// Keeps freed heap memory for reuse instead of handing it back to the kernel.
//
// The drivers read meta-cells one after another into buffers of a few similar sizes (megabytes
// each). glibc serves such blocks with mmap and unmaps them on free (or trims the heap top), so
// every read page-faults and zero-fills its memory afresh: on B2 that was over half the read
// phase (3.6 s -> 1.6 s with reuse). Peak RSS does not grow: a freed block is reused, not added to.
#include <malloc.h>

#include "metacell/format.hpp"

namespace metacell::format {

void reuse_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 << 20);  // blocks up to 256 MiB come from the heap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);    // and the heap is not trimmed after each free
#endif
}

}  // namespace metacell::format
