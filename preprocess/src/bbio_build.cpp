// Builds the BBIO tree (Chiang & Silva 1997): a binary interval tree over the 2N endpoints, cut
// into subtrees of at most nodes_per_block nodes so one search path touches O(log_B N) blocks.
#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "metacell/preprocess.hpp"

namespace metacell::preprocess {
namespace {

struct BuildNode {
  double split = 0;
  std::int64_t left = -1, right = -1;  // indices into the build vector
  std::vector<std::int64_t> ids;       // intervals that contain split
};

using Intervals = std::vector<std::pair<double, double>>;

// Recursively splits at the median endpoint; returns the build index of the subtree root.
std::int64_t build(const Intervals& iv, std::vector<std::int64_t> ids, std::vector<BuildNode>& out) {
  if (ids.empty()) return -1;
  std::vector<double> ends;
  ends.reserve(2 * ids.size());
  for (auto i : ids) {
    ends.push_back(iv[static_cast<std::size_t>(i)].first);
    ends.push_back(iv[static_cast<std::size_t>(i)].second);
  }
  const auto mid = ends.begin() + static_cast<std::ptrdiff_t>(ends.size() / 2);
  std::nth_element(ends.begin(), mid, ends.end());
  const double split = *mid;
  std::vector<std::int64_t> here, below, above;
  for (auto i : ids) {
    const auto& [lo, hi] = iv[static_cast<std::size_t>(i)];
    if (hi < split) below.push_back(i);
    else if (lo > split) above.push_back(i);
    else here.push_back(i);  // the interval owning the median endpoint lands here: progress
  }
  const auto self = static_cast<std::int64_t>(out.size());
  out.push_back({split, -1, -1, std::move(here)});
  const std::int64_t l = build(iv, std::move(below), out);
  const std::int64_t r = build(iv, std::move(above), out);
  out[static_cast<std::size_t>(self)].left = l;
  out[static_cast<std::size_t>(self)].right = r;
  return self;
}

int block_height(std::int64_t nodes_per_block) {
  int h = 1;
  while ((std::int64_t{2} << h) - 1 <= nodes_per_block) ++h;  // 2^(h+1)-1 nodes still fit
  return h;
}

}  // namespace

format::BBIOTree build_bbio(const Intervals& intervals, std::int64_t nodes_per_block,
                            std::int64_t entries_per_block) {
  if (nodes_per_block < 1 || entries_per_block < 1) throw std::invalid_argument("BBIO block sizes must be positive");
  for (const auto& [lo, hi] : intervals)
    if (!(lo <= hi)) throw std::invalid_argument("BBIO interval with lo > hi or NaN");
  format::BBIOTree tree;
  tree.nodes_per_block = nodes_per_block;
  tree.entries_per_block = entries_per_block;
  std::vector<BuildNode> nodes;
  std::vector<std::int64_t> all(intervals.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::int64_t>(i);
  const std::int64_t root = build(intervals, std::move(all), nodes);
  if (root < 0) return tree;

  // Number the nodes block by block: each block is a subtree of height h taken breadth first.
  const int h = block_height(nodes_per_block);
  std::vector<std::int64_t> number(nodes.size(), -1);
  std::int64_t next_block = 0;
  std::deque<std::int64_t> block_roots{root};
  while (!block_roots.empty()) {
    const std::int64_t top = block_roots.front();
    block_roots.pop_front();
    std::int64_t slot = next_block * nodes_per_block;
    std::deque<std::pair<std::int64_t, int>> level{{top, 0}};
    while (!level.empty()) {
      auto [n, depth] = level.front();
      level.pop_front();
      number[static_cast<std::size_t>(n)] = slot++;
      for (std::int64_t c : {nodes[static_cast<std::size_t>(n)].left, nodes[static_cast<std::size_t>(n)].right}) {
        if (c < 0) continue;
        if (depth + 1 < h) level.push_back({c, depth + 1});
        else block_roots.push_back(c);
      }
    }
    ++next_block;
  }
  tree.nodes.resize(static_cast<std::size_t>(next_block * nodes_per_block));  // padding slots stay empty

  std::vector<std::int64_t> order(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) order[i] = static_cast<std::int64_t>(i);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return number[a] < number[b]; });
  for (std::int64_t n : order) {
    const BuildNode& b = nodes[static_cast<std::size_t>(n)];
    format::BBIONode& out = tree.nodes[static_cast<std::size_t>(number[static_cast<std::size_t>(n)])];
    out.split = b.split;
    out.left = b.left < 0 ? -1 : number[static_cast<std::size_t>(b.left)];
    out.right = b.right < 0 ? -1 : number[static_cast<std::size_t>(b.right)];
    out.entry_offset = static_cast<std::int64_t>(tree.entries.size());
    out.entry_count = static_cast<std::int64_t>(b.ids.size());
    auto by_lo = b.ids, by_hi = b.ids;
    std::sort(by_lo.begin(), by_lo.end(), [&](auto x, auto y) {
      const double a = intervals[static_cast<std::size_t>(x)].first, c = intervals[static_cast<std::size_t>(y)].first;
      return a != c ? a < c : x < y;
    });
    std::sort(by_hi.begin(), by_hi.end(), [&](auto x, auto y) {
      const double a = intervals[static_cast<std::size_t>(x)].second, c = intervals[static_cast<std::size_t>(y)].second;
      return a != c ? a > c : x < y;
    });
    for (std::size_t j = 0; j < b.ids.size(); ++j)
      tree.entries.push_back({intervals[static_cast<std::size_t>(by_lo[j])].first, by_lo[j],
                              intervals[static_cast<std::size_t>(by_hi[j])].second, by_hi[j]});
  }
  return tree;
}

}  // namespace metacell::preprocess
