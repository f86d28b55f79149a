// Stabbing a BBIO tree held in memory; the same walk as ContainerReader::stab (spec §5.3).
#include <stdexcept>

#include "bbio_walk.hpp"

namespace metacell::format {

std::vector<std::int64_t> stab(const BBIOTree& tree, double value) {
  const auto nn = static_cast<std::int64_t>(tree.nodes.size());
  return walk_bbio(
      nn, value,
      [&](std::int64_t i) {
        if (i >= nn) throw FormatError("BBIO tree: node " + std::to_string(i) + " out of range");
        return tree.nodes[static_cast<std::size_t>(i)];
      },
      [&](std::int64_t j) { return tree.entries.at(static_cast<std::size_t>(j)); },
      [] { throw FormatError("BBIO tree: cycle"); });
}

}  // namespace metacell::format
