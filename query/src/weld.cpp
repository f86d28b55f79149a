// Welding surface pieces by point key.
//
// Points are first merged by key, then those that coincide at the stored precision (what VTK's point
// merging does), so no sliver whose corners the file cannot tell apart survives.
// Point index = rank of the key among the distinct keys of the surviving triangles, so the result depends neither on the
// order of the pieces nor on how meta-cells were spread over workers. Triangles are then made
// canonical and duplicates resolved by orientation:
//  - the same vertex set twice with the same orientation: one copy is kept;
//  - with opposite orientations (a zero-thickness sheet, when iso equals the values of a whole
//    face shared by two tets whose other corners lie on the same side): both go.
// Removing an opposite pair removes one use of each of its edges in each direction, so every
// edge keeps as many uses in one direction as in the other: a closed surface stays closed.
#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "metacell/query.hpp"

namespace metacell::query {
namespace {

using Triangle = std::array<std::int64_t, 3>;

struct KeyedPoint {
  PointKey key;
  std::array<double, 3> point;
  double scalar;
};

std::vector<KeyedPoint> gather_points(const std::vector<SurfacePiece>& pieces) {
  std::vector<KeyedPoint> all;
  for (const SurfacePiece& piece : pieces) {
    if (piece.points.size() != piece.keys.size() || piece.scalars.size() != piece.keys.size())
      throw std::invalid_argument("weld: a piece has keys, points and scalars of different lengths");
    for (std::size_t i = 0; i < piece.keys.size(); ++i)
      all.push_back({piece.keys[i], piece.points[i], piece.scalars[i]});
  }
  // Ties on the key are broken by the point itself, so even inconsistent inputs weld the same way
  // whatever the piece order.
  std::sort(all.begin(), all.end(), [](const KeyedPoint& a, const KeyedPoint& b) {
    if (a.key != b.key) return a.key < b.key;
    if (a.point != b.point) return a.point < b.point;
    return a.scalar < b.scalar;
  });
  all.erase(std::unique(all.begin(), all.end(), [](const KeyedPoint& a, const KeyedPoint& b) { return a.key == b.key; }),
            all.end());
  return all;
}

bool has_zero_area(const Surface& s, const Triangle& t) {
  const auto& a = s.points[static_cast<std::size_t>(t[0])];
  const auto& b = s.points[static_cast<std::size_t>(t[1])];
  const auto& c = s.points[static_cast<std::size_t>(t[2])];
  const std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const std::array<double, 3> v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  return u[1] * v[2] - u[2] * v[1] == 0.0 && u[2] * v[0] - u[0] * v[2] == 0.0 && u[0] * v[1] - u[1] * v[0] == 0.0;
}

// Rotation keeps orientation: smallest index first.
Triangle rotate_smallest_first(const Triangle& t) {
  if (t[1] < t[0] && t[1] < t[2]) return {t[1], t[2], t[0]};
  if (t[2] < t[0] && t[2] < t[1]) return {t[2], t[0], t[1]};
  return t;
}

// After rotation, (a, b, c) and (a, c, b) are the two orientations of one vertex set.
struct OrientedTriangle {
  Triangle canonical;   // rotated, smallest first
  Triangle vertex_set;  // ascending
  bool positive;        // canonical[1] < canonical[2]
};

OrientedTriangle orient(const Triangle& t) {
  const Triangle c = rotate_smallest_first(t);
  const bool positive = c[1] < c[2];
  return {c, positive ? c : Triangle{c[0], c[2], c[1]}, positive};
}

// Keeps one triangle per vertex set whose orientations do not cancel.
std::vector<Triangle> resolve_duplicates(std::vector<OrientedTriangle> triangles) {
  std::sort(triangles.begin(), triangles.end(), [](const OrientedTriangle& a, const OrientedTriangle& b) {
    return a.vertex_set < b.vertex_set;
  });
  std::vector<Triangle> kept;
  for (std::size_t i = 0; i < triangles.size();) {
    std::size_t j = i;
    std::int64_t balance = 0;
    for (; j < triangles.size() && triangles[j].vertex_set == triangles[i].vertex_set; ++j)
      balance += triangles[j].positive ? 1 : -1;
    if (balance != 0) {
      const Triangle& set = triangles[i].vertex_set;
      kept.push_back(balance > 0 ? set : Triangle{set[0], set[2], set[1]});
    }
    i = j;
  }
  std::sort(kept.begin(), kept.end());
  return kept;
}

// Points left only by cancelled or degenerate triangles are dropped. Renumbering keeps the
// relative order of indices, so key order and the canonical triangle order survive.
void drop_unused_points(Surface& s) {
  std::vector<std::int64_t> new_index(s.points.size(), -1);
  for (const auto& t : s.triangles)
    for (std::int64_t v : t) new_index[static_cast<std::size_t>(v)] = 0;
  std::int64_t next = 0;
  for (std::size_t i = 0; i < new_index.size(); ++i) {
    if (new_index[i] < 0) continue;
    new_index[i] = next;
    s.points[static_cast<std::size_t>(next)] = s.points[i];
    s.scalars[static_cast<std::size_t>(next)] = s.scalars[i];
    ++next;
  }
  s.points.resize(static_cast<std::size_t>(next));
  s.scalars.resize(static_cast<std::size_t>(next));
  for (auto& t : s.triangles)
    for (std::int64_t& v : t) v = new_index[static_cast<std::size_t>(v)];
}

// Points that coincide at the stored coordinates' precision are one point: the smallest key of each
// group stands for all. Coordinates are bit-identical across meta-cells, so this is deterministic.
std::vector<std::int64_t> coincident_aliases(const std::vector<KeyedPoint>& points, format::Precision precision) {
  auto rounded = [&](std::size_t i) {
    std::array<double, 3> r = points[i].point;
    if (precision == format::Precision::float32)
      for (double& x : r) x = static_cast<double>(static_cast<float>(x));
    return r;
  };
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<std::array<double, 3>> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) keys[i] = rounded(i);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return keys[a] != keys[b] ? keys[a] < keys[b] : a < b; });
  std::vector<std::int64_t> alias(points.size());
  for (std::size_t k = 0; k < order.size();) {
    std::size_t j = k;
    while (j < order.size() && keys[order[j]] == keys[order[k]]) alias[order[j++]] = static_cast<std::int64_t>(order[k]);
    k = j;
  }
  return alias;
}

}  // namespace

Surface weld(const std::vector<SurfacePiece>& pieces, format::Precision precision) {
  const std::vector<KeyedPoint> points = gather_points(pieces);
  const std::vector<std::int64_t> alias = coincident_aliases(points, precision);
  Surface surface;
  surface.points.reserve(points.size());
  surface.scalars.reserve(points.size());
  std::vector<PointKey> keys;
  keys.reserve(points.size());
  for (const KeyedPoint& p : points) {
    keys.push_back(p.key);
    surface.points.push_back(p.point);
    surface.scalars.push_back(p.scalar);
  }

  std::vector<OrientedTriangle> triangles;
  for (const SurfacePiece& piece : pieces) {
    std::vector<std::int64_t> to_global(piece.keys.size());
    for (std::size_t i = 0; i < piece.keys.size(); ++i)
      to_global[i] = alias[static_cast<std::size_t>(std::lower_bound(keys.begin(), keys.end(), piece.keys[i]) - keys.begin())];
    for (const auto& t : piece.triangles) {
      for (std::int32_t v : t)
        if (v < 0 || static_cast<std::size_t>(v) >= piece.keys.size())
          throw std::invalid_argument("weld: a triangle indexes a point outside its piece");
      const Triangle g{to_global[static_cast<std::size_t>(t[0])], to_global[static_cast<std::size_t>(t[1])],
                       to_global[static_cast<std::size_t>(t[2])]};
      if (g[0] == g[1] || g[1] == g[2] || g[0] == g[2]) continue;
      if (has_zero_area(surface, g)) continue;
      triangles.push_back(orient(g));
    }
  }
  surface.triangles = resolve_duplicates(std::move(triangles));
  drop_unused_points(surface);
  return surface;
}

}  // namespace metacell::query
