// The tile schedule: a Hilbert order cut into runs, with stealing; and the static round-robin.
#include <gtest/gtest.h>

#include <cstdlib>
#include <set>

#include "metacell/render.hpp"

namespace mr = metacell::render;

TEST(RenderTileSchedule, HilbertOrderVisitsEveryTileOnceThroughNeighbours) {
  for (const auto& [columns, rows] : std::vector<std::pair<int, int>>{{1, 1}, {16, 16}, {7, 5}, {3, 12}, {64, 64}}) {
    const std::vector<int> order = mr::hilbert_tile_order(columns, rows);
    ASSERT_EQ(order.size(), static_cast<std::size_t>(columns * rows));
    EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), order.size());
    if (columns != rows || (columns & (columns - 1)) != 0) continue;
    for (std::size_t k = 1; k < order.size(); ++k) {  // a full curve: every step is to a neighbour
      const int step = std::abs(order[k] % columns - order[k - 1] % columns) + std::abs(order[k] / columns - order[k - 1] / columns);
      EXPECT_EQ(step, 1) << columns << "x" << rows << " step " << k;
    }
  }
}

TEST(RenderTileSchedule, DynamicHandsOutEveryTileOnceAndStealsTheBackHalf) {
  for (int renderers = 1; renderers <= 5; ++renderers) {
    mr::TileSchedule schedule(16, 16, renderers, false);
    std::set<int> seen;
    std::vector<int> last(static_cast<std::size_t>(renderers), -1);
    // Renderer 0 asks three times as often as the others: it runs out first and must steal.
    for (bool any = true; any;) {
      any = false;
      for (int r = 0; r < renderers; ++r)
        for (int k = 0; k < (r == 0 ? 3 : 1); ++k) {
          const int tile = schedule.next(r);
          if (tile < 0) continue;
          any = true;
          EXPECT_TRUE(seen.insert(tile).second) << "tile " << tile << " handed out twice";
        }
    }
    EXPECT_EQ(seen.size(), 256u) << renderers << " renderers";
    for (int r = 0; r < renderers; ++r) EXPECT_EQ(schedule.next(r), -1);
  }
  // Two renderers: the first takes the first half of the curve in order, then the back half of what
  // the second has left.
  const std::vector<int> order = mr::hilbert_tile_order(4, 4);
  mr::TileSchedule schedule(4, 4, 2, false);
  for (std::size_t k = 0; k < 8; ++k) EXPECT_EQ(schedule.next(0), order[k]);
  EXPECT_EQ(schedule.next(1), order[8]);
  EXPECT_EQ(schedule.next(0), order[12]);  // [9, 16) left: the thief starts at 9 + 7 / 2
  EXPECT_EQ(schedule.next(1), order[9]);
  EXPECT_EQ(schedule.next(7), -1);         // no such renderer
}

TEST(RenderTileSchedule, StaticIsRoundRobinInRowMajorOrder) {
  mr::TileSchedule schedule(4, 3, 3, true);
  for (int r = 0; r < 3; ++r) {
    for (int k = r; k < 12; k += 3) EXPECT_EQ(schedule.next(r), k);
    EXPECT_EQ(schedule.next(r), -1);
  }
}
