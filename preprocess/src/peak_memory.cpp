#include <sys/resource.h>

#include "metacell/preprocess.hpp"

namespace metacell::preprocess {

std::int64_t peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::int64_t>(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

}  // namespace metacell::preprocess
