// Stabbing a BBIO tree held in memory; the same walk as ContainerReader::stab (spec §5.3).
#include <algorithm>
#include <cmath>

#include "metacell/format.hpp"

namespace metacell::format {

std::vector<std::int64_t> stab(const BBIOTree& tree, double value) {
  std::vector<std::int64_t> hits;
  if (tree.nodes.empty() || std::isnan(value)) return hits;
  std::int64_t current = 0;
  const auto nn = static_cast<std::int64_t>(tree.nodes.size());
  for (std::int64_t steps = 0; current >= 0 && current < nn && steps <= nn; ++steps) {
    const BBIONode& n = tree.nodes[static_cast<std::size_t>(current)];
    for (std::int64_t j = 0; j < n.entry_count; ++j) {
      const BBIOEntry& e = tree.entries.at(static_cast<std::size_t>(n.entry_offset + j));
      if (value < n.split) {
        if (e.lo > value) break;
        hits.push_back(e.lo_metacell);
      } else if (value > n.split) {
        if (e.hi < value) break;
        hits.push_back(e.hi_metacell);
      } else {
        hits.push_back(e.lo_metacell);
      }
    }
    if (value == n.split) break;
    current = value < n.split ? n.left : n.right;
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

}  // namespace metacell::format
