// k-d partition of the vertices into equal-count groups (Chiang et al. 1998), and cell voting.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace metacell::preprocess {

// Per point, the largest extent along each axis of the edges touching it: the local cell size.
using Spacing = std::vector<std::array<float, 3>>;

// group[v] for every point: recursive median splits, `groups` leaves. The split axis is the one
// crossing the most cell layers (estimated from `spacing`), or the longest one when spacing is
// empty: on graded meshes (boundary layers) the longest axis cuts thin slabs of cells, which
// duplicates many vertices.
std::vector<std::int32_t> kd_partition(const std::vector<std::array<double, 3>>& points,
                                       const std::vector<char>& used, std::int32_t groups, const Spacing& spacing = {});

// The alternative: equal-count runs of the vertices' Morton order.
std::vector<std::int32_t> morton_partition(const std::vector<std::array<double, 3>>& points,
                                           const std::vector<char>& used, std::int32_t groups);

// The group holding most of a tet's vertices; ties go to the smallest group id.
std::int32_t vote(const std::array<std::int64_t, 4>& tet, const std::vector<std::int32_t>& group);

}  // namespace metacell::preprocess
