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
#include <bit>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "metacell/query.hpp"

namespace metacell::query {
namespace {

using Triangle = std::array<std::int64_t, 3>;

// One point of one piece. Pieces from march() hold sorted, distinct keys, so gathering is a merge
// of sorted runs (linear passes) rather than a sort, and every piece point learns its global index
// directly instead of searching for it.
struct PointRef {
  PointKey key;
  std::uint32_t piece;
  std::uint32_t local;
};

struct Gathered {
  std::vector<PointKey> keys;                  // distinct, ascending
  std::vector<std::array<double, 3>> points;   // per key
  std::vector<double> scalars;                 // per key
  std::vector<std::size_t> piece_offset;       // piece p's points start at global_of[piece_offset[p]]
  std::vector<std::int64_t> global_of;         // per piece point: index into keys
};

void check_piece(const SurfacePiece& piece) {
  if (piece.points.size() != piece.keys.size() || piece.scalars.size() != piece.keys.size())
    throw std::invalid_argument("weld: a piece has keys, points and scalars of different lengths");
  if (piece.keys.size() > UINT32_MAX) throw std::length_error("weld: a piece has more than 2^32 points");
}

// Refs of all pieces, each piece's run sorted by key, then runs merged pairwise (stable).
std::vector<PointRef> sorted_refs(const std::vector<SurfacePiece>& pieces, std::vector<std::size_t>& piece_offset) {
  if (pieces.size() > UINT32_MAX) throw std::length_error("weld: more than 2^32 pieces");
  std::vector<PointRef> refs;
  std::vector<std::size_t> run_start;
  piece_offset.clear();
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    check_piece(pieces[p]);
    piece_offset.push_back(refs.size());
    run_start.push_back(refs.size());
    for (std::size_t i = 0; i < pieces[p].keys.size(); ++i)
      refs.push_back({pieces[p].keys[i], static_cast<std::uint32_t>(p), static_cast<std::uint32_t>(i)});
    const auto first = refs.begin() + static_cast<std::ptrdiff_t>(run_start.back());
    const auto by_key = [](const PointRef& a, const PointRef& b) { return a.key < b.key; };
    if (!std::is_sorted(first, refs.end(), by_key)) std::stable_sort(first, refs.end(), by_key);
  }
  piece_offset.push_back(refs.size());
  run_start.push_back(refs.size());
  std::vector<PointRef> buffer(refs.size());
  while (run_start.size() > 2) {
    std::vector<std::size_t> merged_start;
    for (std::size_t r = 0; r + 1 < run_start.size(); r += 2) {
      const auto a = refs.begin() + static_cast<std::ptrdiff_t>(run_start[r]);
      const auto b = refs.begin() + static_cast<std::ptrdiff_t>(run_start[r + 1]);
      // An odd last run has no partner (c == b): the merge copies it as it is.
      const auto c = r + 2 < run_start.size() ? refs.begin() + static_cast<std::ptrdiff_t>(run_start[r + 2]) : b;
      std::merge(a, b, b, c, buffer.begin() + static_cast<std::ptrdiff_t>(run_start[r]),
                 [](const PointRef& x, const PointRef& y) { return x.key < y.key; });
      merged_start.push_back(run_start[r]);
    }
    merged_start.push_back(refs.size());
    refs.swap(buffer);
    run_start.swap(merged_start);
  }
  return refs;
}

// Distinct keys in order. A key several pieces share takes the smallest (point, scalar) among
// them, so even inconsistent inputs weld the same way whatever the piece order.
Gathered gather_points(const std::vector<SurfacePiece>& pieces) {
  Gathered g;
  const std::vector<PointRef> refs = sorted_refs(pieces, g.piece_offset);
  g.global_of.resize(refs.size());
  for (std::size_t i = 0; i < refs.size();) {
    std::size_t j = i;
    const PointRef* best = &refs[i];
    for (; j < refs.size() && refs[j].key == refs[i].key; ++j) {
      const SurfacePiece& pb = pieces[best->piece];
      const SurfacePiece& pj = pieces[refs[j].piece];
      const auto& qb = pb.points[best->local];
      const auto& qj = pj.points[refs[j].local];
      if (qj < qb || (qj == qb && pj.scalars[refs[j].local] < pb.scalars[best->local])) best = &refs[j];
      g.global_of[g.piece_offset[refs[j].piece] + refs[j].local] = static_cast<std::int64_t>(g.keys.size());
    }
    g.keys.push_back(best->key);
    g.points.push_back(pieces[best->piece].points[best->local]);
    g.scalars.push_back(pieces[best->piece].scalars[best->local]);
    i = j;
  }
  return g;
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
  Triangle vertex_set;  // ascending
  bool positive;        // the rotated triangle equals vertex_set
};

OrientedTriangle orient(const Triangle& t) {
  const Triangle c = rotate_smallest_first(t);
  const bool positive = c[1] < c[2];
  return {positive ? c : Triangle{c[0], c[2], c[1]}, positive};
}

// Sorted by vertex set: bucketed by the smallest index (a counting sort, linear in triangles and
// points), then each bucket's few triangles sorted. A comparison sort of all triangles was a
// third of the weld.
std::vector<OrientedTriangle> sorted_by_vertex_set(const std::vector<OrientedTriangle>& triangles, std::size_t points) {
  std::vector<std::size_t> start(points + 1, 0);
  for (const OrientedTriangle& t : triangles) ++start[static_cast<std::size_t>(t.vertex_set[0]) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<OrientedTriangle> sorted(triangles.size());
  std::vector<std::size_t> next(start.begin(), start.end() - 1);
  for (const OrientedTriangle& t : triangles) sorted[next[static_cast<std::size_t>(t.vertex_set[0])]++] = t;
  const auto by_set = [](const OrientedTriangle& x, const OrientedTriangle& y) { return x.vertex_set < y.vertex_set; };
  for (std::size_t v = 0; v < points; ++v)
    if (start[v + 1] - start[v] > 1)
      std::sort(sorted.begin() + static_cast<std::ptrdiff_t>(start[v]),
                sorted.begin() + static_cast<std::ptrdiff_t>(start[v + 1]), by_set);
  return sorted;
}

// Keeps one triangle per vertex set whose orientations do not cancel, in ascending order.
std::vector<Triangle> resolve_duplicates(const std::vector<OrientedTriangle>& unsorted, std::size_t points) {
  const std::vector<OrientedTriangle> triangles = sorted_by_vertex_set(unsorted, points);
  std::vector<Triangle> kept;
  kept.reserve(triangles.size());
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
  // Sorted by vertex set, the kept triangles are already grouped by their first (smallest) index;
  // only within a group can a flipped one be out of order.
  for (std::size_t i = 0; i < kept.size();) {
    std::size_t j = i + 1;
    while (j < kept.size() && kept[j][0] == kept[i][0]) ++j;
    std::sort(kept.begin() + static_cast<std::ptrdiff_t>(i), kept.begin() + static_cast<std::ptrdiff_t>(j));
    i = j;
  }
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

// Points that coincide at the stored coordinates' precision are one point: the smallest index of
// each group stands for all. Coordinates are bit-identical across meta-cells, so this is
// deterministic. Coincidences are rare, so an open-addressing table over the rounded coordinates
// (first insertion = smallest index) replaces sorting all points.
std::vector<std::int64_t> coincident_aliases(const std::vector<std::array<double, 3>>& points, format::Precision precision) {
  using Coordinates = std::array<double, 3>;
  const auto rounded = [&](std::size_t i) {
    Coordinates r = points[i];
    for (double& x : r) {
      if (precision == format::Precision::float32) x = static_cast<double>(static_cast<float>(x));
      x += 0.0;  // -0 and +0 compare equal, so they must hash alike
    }
    return r;
  };
  const auto hash = [](const Coordinates& r) {
    std::uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (double x : r) {
      h ^= std::bit_cast<std::uint64_t>(x);
      h *= 0xbf58476d1ce4e5b9ULL;
      h ^= h >> 31;
    }
    return static_cast<std::size_t>(h);
  };
  const std::size_t size = std::bit_ceil(2 * points.size() + 16);
  std::vector<std::int64_t> slot(size, -1);
  std::vector<std::int64_t> alias(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Coordinates r = rounded(i);
    for (std::size_t h = hash(r) & (size - 1);; h = (h + 1) & (size - 1)) {
      if (slot[h] < 0) {
        slot[h] = static_cast<std::int64_t>(i);
        alias[i] = static_cast<std::int64_t>(i);
        break;
      }
      if (rounded(static_cast<std::size_t>(slot[h])) == r) {
        alias[i] = slot[h];
        break;
      }
    }
  }
  return alias;
}

}  // namespace

Surface weld(const std::vector<SurfacePiece>& pieces, format::Precision precision) {
  Gathered g = gather_points(pieces);
  const std::vector<std::int64_t> alias = coincident_aliases(g.points, precision);
  Surface surface;
  surface.points = std::move(g.points);
  surface.scalars = std::move(g.scalars);

  std::vector<OrientedTriangle> triangles;
  std::size_t total = 0;
  for (const SurfacePiece& piece : pieces) total += piece.triangles.size();
  triangles.reserve(total);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const SurfacePiece& piece = pieces[p];
    const std::int64_t* to_global = g.global_of.data() + g.piece_offset[p];
    for (const auto& t : piece.triangles) {
      for (std::int32_t v : t)
        if (v < 0 || static_cast<std::size_t>(v) >= piece.keys.size())
          throw std::invalid_argument("weld: a triangle indexes a point outside its piece");
      const Triangle w{alias[static_cast<std::size_t>(to_global[t[0]])], alias[static_cast<std::size_t>(to_global[t[1]])],
                       alias[static_cast<std::size_t>(to_global[t[2]])]};
      if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;
      if (has_zero_area(surface, w)) continue;
      triangles.push_back(orient(w));
    }
  }
  surface.triangles = resolve_duplicates(triangles, surface.points.size());
  drop_unused_points(surface);
  return surface;
}

}  // namespace metacell::query
