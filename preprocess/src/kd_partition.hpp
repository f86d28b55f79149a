// k-d partition of the vertices into equal-count groups (Chiang et al. 1998), and cell voting.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace metacell::preprocess {

// group[v] for every point: recursive median splits on the longest axis, `groups` leaves.
std::vector<std::int32_t> kd_partition(const std::vector<std::array<double, 3>>& points,
                                       const std::vector<char>& used, std::int32_t groups);

// The group holding most of a tet's vertices; ties go to the smallest group id.
std::int32_t vote(const std::array<std::int64_t, 4>& tet, const std::vector<std::int32_t>& group);

}  // namespace metacell::preprocess
