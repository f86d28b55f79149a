// Keeps freed heap memory for reuse instead of handing it back to the kernel.
//
// The drivers read meta-cells one after another into buffers of a few similar sizes (megabytes
// each). glibc serves such blocks with mmap and unmaps them on free (or trims the heap top), so
// every read page-faults and zero-fills its memory afresh: on B2 that was over half the read
// phase (3.6 s -> 1.6 s with reuse). Peak RSS does not grow: a freed block is reused, not added to.
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "metacell/format.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define METACELL_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define METACELL_SANITIZED 1
#endif
#endif

namespace metacell::format {

std::int64_t peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::int64_t>(usage.ru_maxrss) * 1024;  // Linux reports KiB
}

void reuse_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 << 20);  // blocks up to 256 MiB come from the heap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);    // and the heap is not trimmed after each free
#endif
}

// glibc asks for transparent huge pages on its heap only when the tunable is set at start-up, so
// the process sets it and starts itself again (same pid, same arguments) before anything else.
// Why: the host's weld touches ~200 MB of fresh memory, and on a paravirtualised machine 4 KiB
// page faults were half its time (merge of five B2 surfaces 1.0 s -> 0.6 s with huge pages).
// Not under the sanitizers, which replace malloc; a failed exec just carries on.
void use_huge_pages(char** argv) {
#if defined(__GLIBC__) && !defined(METACELL_SANITIZED)
  constexpr const char* kTunable = "glibc.malloc.hugetlb";
  const char* current = std::getenv("GLIBC_TUNABLES");
  const std::string tunables = current ? current : "";
  if (tunables.find(kTunable) != std::string::npos || argv == nullptr || argv[0] == nullptr) return;
  const std::string value = (tunables.empty() ? "" : tunables + ":") + kTunable + "=1";
  if (::setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  ::execv("/proc/self/exe", argv);
#else
  (void)argv;
#endif
}

}  // namespace metacell::format
