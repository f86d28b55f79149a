// tile_schedule.cpp — the order tiles are handed out in: a Hilbert curve, cut into runs.
//
// A worker's kept meta-cells are worth most when its next tile overlaps the last one. Handing out
// tiles row by row to whoever asks interleaves the workers and sends each across the whole width
// of the picture; a Hilbert run per worker keeps each in one compact region, and stealing the back
// half of the longest run keeps the load balanced without breaking that locality.
#include <algorithm>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

// Position d along the Hilbert curve of a side x side square (side a power of two) -> (x, y).
std::pair<int, int> hilbert_point(int side, long long d) {
  int x = 0, y = 0;
  for (int s = 1; s < side; s *= 2) {
    const int rx = static_cast<int>((d / 2) & 1);
    const int ry = static_cast<int>((d ^ rx) & 1);
    if (ry == 0) {
      if (rx == 1) {
        x = s - 1 - x;
        y = s - 1 - y;
      }
      std::swap(x, y);
    }
    x += s * rx;
    y += s * ry;
    d /= 4;
  }
  return {x, y};
}

}  // namespace

std::vector<int> hilbert_tile_order(int columns, int rows) {
  std::vector<int> order;
  if (columns <= 0 || rows <= 0) return order;
  int side = 1;
  while (side < std::max(columns, rows)) side *= 2;
  order.reserve(static_cast<std::size_t>(columns) * static_cast<std::size_t>(rows));
  const long long cells = static_cast<long long>(side) * side;
  for (long long d = 0; d < cells; ++d) {
    const auto [x, y] = hilbert_point(side, d);
    if (x < columns && y < rows) order.push_back(y * columns + x);
  }
  return order;
}

TileSchedule::TileSchedule(int columns, int rows, int renderers, bool fixed)
    : order_(hilbert_tile_order(columns, rows)), fixed_(fixed), renderers_(std::max(renderers, 1)),
      fixed_next_(static_cast<std::size_t>(renderers_)), tiles_(static_cast<int>(order_.size())) {
  for (int r = 0; r < renderers_; ++r) fixed_next_[static_cast<std::size_t>(r)] = r;
  const std::size_t n = order_.size(), k = static_cast<std::size_t>(renderers_);
  for (std::size_t r = 0; r < k; ++r) runs_.push_back({r * n / k, (r + 1) * n / k});
}

int TileSchedule::next(int renderer) {
  if (renderer < 0 || renderer >= renderers_) return -1;
  const auto r = static_cast<std::size_t>(renderer);
  if (fixed_) {
    int& k = fixed_next_[r];
    if (k >= tiles_) return -1;
    const int tile = k;
    k += renderers_;
    return tile;
  }
  Run& own = runs_[r];
  if (own.begin == own.end) {
    auto longest = std::max_element(runs_.begin(), runs_.end(),
                                    [](const Run& a, const Run& b) { return a.end - a.begin < b.end - b.begin; });
    if (longest->begin == longest->end) return -1;
    const std::size_t middle = longest->begin + (longest->end - longest->begin) / 2;
    own = {middle, longest->end};
    longest->end = middle;
  }
  return order_[own.begin++];
}

}  // namespace metacell::render
