#include "kd_partition.hpp"

#include <algorithm>
#include <limits>

namespace metacell::preprocess {
namespace {

using Ids = std::vector<std::int64_t>::iterator;

// Cell layers along axis a ~ extent_a * sum over points of (h_b * h_c): each point stands for a
// dual cell of volume h_x h_y h_z crossed in 1/h_a layers. Exact for a uniform grid, and for a
// grid graded along one axis it still counts that axis's layers.
int most_layered_axis(const Spacing& spacing, Ids first, Ids last, const std::array<double, 3>& extent) {
  std::array<double, 3> cross{0, 0, 0};
  for (auto it = first; it != last; ++it) {
    const auto& h = spacing[static_cast<std::size_t>(*it)];
    cross[0] += double(h[1]) * h[2];
    cross[1] += double(h[0]) * h[2];
    cross[2] += double(h[0]) * h[1];
  }
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (extent[a] * cross[a] > extent[axis] * cross[axis]) axis = a;
  return axis;
}

void split(const std::vector<std::array<double, 3>>& points, const Spacing& spacing, Ids first, Ids last,
           std::int32_t groups, std::int32_t base, std::vector<std::int32_t>& group) {
  if (groups <= 1 || last - first <= 1) {
    for (auto it = first; it != last; ++it) group[static_cast<std::size_t>(*it)] = base;
    return;
  }
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (auto it = first; it != last; ++it)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], points[static_cast<std::size_t>(*it)][a]);
      hi[a] = std::max(hi[a], points[static_cast<std::size_t>(*it)][a]);
    }
  const std::array<double, 3> extent{hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  int axis = 0;
  if (!spacing.empty()) axis = most_layered_axis(spacing, first, last, extent);
  else
    for (int a = 1; a < 3; ++a)
      if (extent[a] > extent[axis]) axis = a;
  const std::int32_t left_groups = groups / 2;
  const auto n = last - first;
  const auto mid = first + n * left_groups / groups;
  // Ties on the coordinate are broken by point id so the partition is deterministic.
  std::nth_element(first, mid, last, [&](std::int64_t a, std::int64_t b) {
    const double pa = points[static_cast<std::size_t>(a)][axis], pb = points[static_cast<std::size_t>(b)][axis];
    return pa != pb ? pa < pb : a < b;
  });
  split(points, spacing, first, mid, left_groups, base, group);
  split(points, spacing, mid, last, groups - left_groups, base + left_groups, group);
}

}  // namespace

std::vector<std::int32_t> kd_partition(const std::vector<std::array<double, 3>>& points,
                                       const std::vector<char>& used, std::int32_t groups, const Spacing& spacing) {
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (used[i]) ids.push_back(static_cast<std::int64_t>(i));
  std::vector<std::int32_t> group(points.size(), -1);
  split(points, spacing, ids.begin(), ids.end(), std::max<std::int32_t>(groups, 1), 0, group);
  return group;
}

std::int32_t vote(const std::array<std::int64_t, 4>& tet, const std::vector<std::int32_t>& group) {
  std::array<std::int32_t, 4> g{};
  for (int k = 0; k < 4; ++k) g[k] = group[static_cast<std::size_t>(tet[k])];
  std::int32_t best = g[0];
  int best_count = 0;
  for (int k = 0; k < 4; ++k) {
    const int count = static_cast<int>(std::count(g.begin(), g.end(), g[k]));
    if (count > best_count || (count == best_count && g[k] < best)) {
      best = g[k];
      best_count = count;
    }
  }
  return best;
}

}  // namespace metacell::preprocess
