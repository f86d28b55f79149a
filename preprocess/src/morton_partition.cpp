// The alternative to the k-d partition measured in spec §9: vertices in Morton (Z-order) order of
// their quantized coordinates, cut into equal-count runs.
#include <algorithm>
#include <limits>

#include "kd_partition.hpp"

namespace metacell::preprocess {
namespace {

// Spreads the low 21 bits of x so two zero bits separate consecutive ones.
std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

}  // namespace

std::vector<std::int32_t> morton_partition(const std::vector<std::array<double, 3>>& points,
                                           const std::vector<char>& used, std::int32_t groups) {
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!used[i]) continue;
    ids.push_back(static_cast<std::int64_t>(i));
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], points[i][a]);
      hi[a] = std::max(hi[a], points[i][a]);
    }
  }
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-300});
  std::vector<std::pair<std::uint64_t, std::int64_t>> keyed;
  keyed.reserve(ids.size());
  for (auto id : ids) {
    std::uint64_t code = 0;
    for (std::size_t a = 0; a < 3; ++a) {
      const double t = (points[static_cast<std::size_t>(id)][a] - lo[a]) / extent;
      code |= spread_bits(static_cast<std::uint64_t>(std::clamp(t, 0.0, 1.0) * 2097151.0)) << a;
    }
    keyed.emplace_back(code, id);
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::int32_t> group(points.size(), -1);
  const auto n = static_cast<std::int64_t>(keyed.size());
  const std::int64_t g = std::max<std::int32_t>(groups, 1);
  for (std::int64_t r = 0; r < n; ++r) group[static_cast<std::size_t>(keyed[static_cast<std::size_t>(r)].second)] = static_cast<std::int32_t>(r * g / n);
  return group;
}

}  // namespace metacell::preprocess
