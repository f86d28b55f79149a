// The BBIO stabbing walk of spec §5.3, over any storage: `node(i)` and `entry(j)` fetch records
// (from memory, or block by block from the file).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "metacell/format.hpp"

namespace metacell::format {

template <class NodeAt, class EntryAt>
std::vector<std::int64_t> walk_bbio(std::int64_t node_count, double value, NodeAt&& node, EntryAt&& entry,
                                    const auto& on_cycle) {
  std::vector<std::int64_t> hits;
  if (node_count == 0 || std::isnan(value)) return hits;
  std::int64_t current = 0;
  for (std::int64_t steps = 0; current >= 0; ++steps) {
    if (steps > node_count) on_cycle();
    const BBIONode n = node(current);
    for (std::int64_t j = 0; j < n.entry_count; ++j) {
      const BBIOEntry e = entry(n.entry_offset + j);
      if (value < n.split) {
        if (e.lo > value) break;  // the list is by increasing lo: no later interval starts below value
        hits.push_back(e.lo_metacell);
      } else if (value > n.split) {
        if (e.hi < value) break;  // by decreasing hi
        hits.push_back(e.hi_metacell);
      } else {
        hits.push_back(e.lo_metacell);  // every interval here contains the split
      }
    }
    if (value == n.split) break;
    current = value < n.split ? n.left : n.right;
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

}  // namespace metacell::format
