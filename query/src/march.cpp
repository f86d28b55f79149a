// Marching tetrahedra on one meta-cell (REFERENCES.md §5).
//
// The case table is derived, not typed in: for a positively oriented tet every triangle is
// ordered so that its normal points toward increasing field value. Points are keyed globally and
// interpolated from the lower to the higher global id, so two meta-cells sharing an edge produce
// bit-identical coordinates.
#include <algorithm>
#include <array>
#include <cmath>
#include <bit>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "metacell/query.hpp"

namespace metacell::query {
namespace {

using TetEdge = std::array<std::uint8_t, 2>;      // two corners (0..3) of the tet
using CaseTriangle = std::array<TetEdge, 3>;

struct MarchCase {
  int triangles = 0;
  std::array<CaseTriangle, 2> triangle{};
};

constexpr bool is_even_permutation(const std::array<int, 4>& p) {
  int inversions = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      if (p[i] > p[j]) ++inversions;
  return inversions % 2 == 0;
}

// Orders the corners as (first..., rest ascending) and swaps the last two when that is an odd
// permutation, so that (a, b, c, d) always has the orientation of (0, 1, 2, 3).
constexpr std::array<int, 4> even_order(int first_bits) {
  std::array<int, 4> order{};
  int n = 0;
  for (int v = 0; v < 4; ++v)
    if (first_bits & (1 << v)) order[n++] = v;
  for (int v = 0; v < 4; ++v)
    if (!(first_bits & (1 << v))) order[n++] = v;
  if (!is_even_permutation(order)) std::swap(order[2], order[3]);
  return order;
}

constexpr TetEdge edge(int a, int b) { return {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b)}; }

constexpr int popcount4(int bits) { return (bits & 1) + ((bits >> 1) & 1) + ((bits >> 2) & 1) + ((bits >> 3) & 1); }

// Bit v of the case index is set when corner v is inside (value >= iso).
constexpr MarchCase make_case(int bits) {
  MarchCase result;
  const int inside = popcount4(bits);
  if (inside == 0 || inside == 4) return result;
  if (inside == 1 || inside == 3) {
    const int lone_bits = inside == 1 ? bits : (~bits & 0xF);
    const auto [a, b, c, d] = even_order(lone_bits);
    result.triangles = 1;
    // A lone inside corner: the normal must point toward it; a lone outside corner: away from it.
    result.triangle[0] = inside == 1 ? CaseTriangle{edge(a, b), edge(a, d), edge(a, c)}
                                     : CaseTriangle{edge(a, b), edge(a, c), edge(a, d)};
    return result;
  }
  // Two inside (a, b), two outside (c, d): the quad (ac, bc, bd, ad), split along ac-bd.
  const auto [a, b, c, d] = even_order(bits);
  result.triangles = 2;
  result.triangle[0] = {edge(a, c), edge(b, c), edge(b, d)};
  result.triangle[1] = {edge(a, c), edge(b, d), edge(a, d)};
  return result;
}

constexpr std::array<MarchCase, 16> make_cases() {
  std::array<MarchCase, 16> cases{};
  for (int bits = 0; bits < 16; ++bits) cases[bits] = make_case(bits);
  return cases;
}

constexpr std::array<MarchCase, 16> kCases = make_cases();

// An edge between two local points, lower local index first (local order == global order,
// because global ids are strictly increasing in a meta-cell).
std::uint64_t pack_edge(std::int32_t u, std::int32_t v) {
  const auto lo = static_cast<std::uint64_t>(std::min(u, v));
  const auto hi = static_cast<std::uint64_t>(std::max(u, v));
  return (lo << 32) | hi;
}

void check_metacell(const format::MetaCell& metacell, std::size_t field_slot) {
  const std::size_t n = metacell.points.size();
  if (metacell.global_ids.size() != n)
    throw std::invalid_argument("march: meta-cell has " + std::to_string(n) + " points but " +
                                std::to_string(metacell.global_ids.size()) + " global ids");
  if (field_slot >= metacell.fields.size())
    throw std::invalid_argument("march: field slot " + std::to_string(field_slot) + " not loaded (meta-cell has " +
                                std::to_string(metacell.fields.size()) + " fields)");
  if (metacell.fields[field_slot].size() != n)
    throw std::invalid_argument("march: field has " + std::to_string(metacell.fields[field_slot].size()) +
                                " values for " + std::to_string(n) + " points");
  for (std::size_t i = 1; i < n; ++i)
    if (metacell.global_ids[i] <= metacell.global_ids[i - 1])
      throw std::invalid_argument("march: global ids not strictly increasing at local point " + std::to_string(i));
}

bool cell_in_range(const std::array<std::int32_t, 4>& cell, std::size_t point_count) {
  return std::all_of(cell.begin(), cell.end(), [&](std::int32_t v) {
    return v >= 0 && static_cast<std::size_t>(v) < point_count;
  });
}

// Where the surface crosses one edge: a vertex key when t is exactly 0 or 1, else the edge key.
struct Crossing {
  PointKey key;
  std::array<double, 3> point;
};

Crossing cross_edge(const format::MetaCell& metacell, const std::vector<double>& values, std::uint64_t packed,
                    double iso) {
  const auto lo = static_cast<std::size_t>(packed >> 32);
  const auto hi = static_cast<std::size_t>(packed & 0xFFFFFFFFu);
  const double t = (iso - values[lo]) / (values[hi] - values[lo]);
  const std::int64_t g_lo = metacell.global_ids[lo];
  const std::int64_t g_hi = metacell.global_ids[hi];
  if (t == 0.0) return {{g_lo, g_lo}, metacell.points[lo]};
  if (t == 1.0) return {{g_hi, g_hi}, metacell.points[hi]};
  const auto& p = metacell.points[lo];
  const auto& q = metacell.points[hi];
  return {{g_lo, g_hi}, {p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])}};
}

// The distinct edges of a piece in first-seen order, and each triangle corner's index among them.
// Open addressing on the packed edge: one probe per corner on average, where sorting the corners
// and binary-searching each one cost a third of a worker's marching time on B2.
class EdgeIndex {
 public:
  // Each crossed edge is a corner of several triangles, so a quarter of the corners is a good
  // first size; the table doubles whenever it gets half full.
  explicit EdgeIndex(std::size_t corners) { resize(std::max<std::size_t>(16, std::bit_ceil(corners / 4 + 1))); }

  std::int32_t insert(std::uint64_t edge) {
    for (std::size_t i = hash(edge) & mask_;; i = (i + 1) & mask_) {
      Slot& slot = slots_[i];
      if (slot.edge == edge) return slot.index;
      if (slot.edge == kEmpty) {
        slot = {edge, static_cast<std::int32_t>(edges_.size())};
        edges_.push_back(edge);
        if (2 * edges_.size() > slots_.size()) resize(2 * slots_.size());
        return static_cast<std::int32_t>(edges_.size() - 1);
      }
    }
  }

  const std::vector<std::uint64_t>& edges() const { return edges_; }

 private:
  // Local indices are < 2^31, so a packed edge never has all bits set.
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  struct Slot {
    std::uint64_t edge;
    std::int32_t index;
  };
  static std::size_t hash(std::uint64_t x) {
    x ^= x >> 29;
    x *= 0xbf58476d1ce4e5b9ULL;
    return static_cast<std::size_t>(x ^ (x >> 32));
  }
  void resize(std::size_t size) {
    slots_.assign(size, {kEmpty, 0});
    mask_ = size - 1;
    for (std::size_t e = 0; e < edges_.size(); ++e) {
      std::size_t i = hash(edges_[e]) & mask_;
      while (slots_[i].edge != kEmpty) i = (i + 1) & mask_;
      slots_[i] = {edges_[e], static_cast<std::int32_t>(e)};
    }
  }

  std::vector<Slot> slots_;
  std::vector<std::uint64_t> edges_;
  std::size_t mask_ = 0;
};

// Per point, how many of the ascending isovalues it reaches (value >= iso): for isovalue j the
// point is inside exactly when j < level. A cell is crossed by the isovalues between its corners'
// lowest and highest level, so one pass over the cells serves every isovalue of a job.
std::vector<std::uint8_t> levels(const std::vector<double>& values, const std::vector<double>& ascending) {
  std::vector<std::uint8_t> level(values.size());
  for (std::size_t p = 0; p < values.size(); ++p) {
    const double v = values[p];
    std::size_t l = 0;
    while (l < ascending.size() && v >= ascending[l]) ++l;  // NaN reaches none
    level[p] = static_cast<std::uint8_t>(l);
  }
  return level;
}

// Pass 1 for all isovalues: the triangles of each as triples of packed local edges.
std::vector<std::vector<std::uint64_t>> crossed_edges(const format::MetaCell& metacell,
                                                      const std::vector<std::uint8_t>& level, std::size_t isos) {
  std::vector<std::vector<std::uint64_t>> triangle_edges(isos);
  const std::size_t point_count = metacell.points.size();
  for (std::size_t c = 0; c < metacell.cells.size(); ++c) {
    const auto& cell = metacell.cells[c];
    if (!cell_in_range(cell, point_count))
      throw std::invalid_argument("march: cell " + std::to_string(c) + " indexes a point outside its meta-cell");
    const std::array<int, 4> l{level[static_cast<std::size_t>(cell[0])], level[static_cast<std::size_t>(cell[1])],
                               level[static_cast<std::size_t>(cell[2])], level[static_cast<std::size_t>(cell[3])]};
    const int lo = std::min(std::min(l[0], l[1]), std::min(l[2], l[3]));
    const int hi = std::max(std::max(l[0], l[1]), std::max(l[2], l[3]));
    for (int j = lo; j < hi; ++j) {
      const int bits = int(l[0] > j) | int(l[1] > j) << 1 | int(l[2] > j) << 2 | int(l[3] > j) << 3;
      const MarchCase& mc = kCases[bits];
      std::vector<std::uint64_t>& out = triangle_edges[static_cast<std::size_t>(j)];
      for (int t = 0; t < mc.triangles; ++t)
        for (const TetEdge& e : mc.triangle[t]) out.push_back(pack_edge(cell[e[0]], cell[e[1]]));
    }
  }
  return triangle_edges;
}

SurfacePiece piece_from_edges(const format::MetaCell& metacell, const std::vector<double>& values, double iso,
                              const std::vector<std::uint64_t>& triangle_edges);

}  // namespace

SurfacePiece march(const format::MetaCell& metacell, std::size_t field_slot, double iso) {
  return std::move(march(metacell, field_slot, std::vector<double>{iso}).front());
}

std::vector<SurfacePiece> march(const format::MetaCell& metacell, std::size_t field_slot, const std::vector<double>& isos) {
  // Levels fit a byte: longer lists are marched 255 isovalues at a time.
  constexpr std::size_t kMaxPerPass = 255;
  if (isos.size() > kMaxPerPass) {
    std::vector<SurfacePiece> all;
    for (std::size_t k = 0; k < isos.size(); k += kMaxPerPass) {
      const std::vector<double> part(isos.begin() + static_cast<std::ptrdiff_t>(k),
                                     isos.begin() + static_cast<std::ptrdiff_t>(std::min(isos.size(), k + kMaxPerPass)));
      for (SurfacePiece& p : march(metacell, field_slot, part)) all.push_back(std::move(p));
    }
    return all;
  }
  check_metacell(metacell, field_slot);
  const std::vector<double>& values = metacell.fields[field_slot];
  // A NaN isovalue is reached by no value: its piece stays empty.
  std::vector<std::size_t> order;
  for (std::size_t k = 0; k < isos.size(); ++k)
    if (!std::isnan(isos[k])) order.push_back(k);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return isos[a] < isos[b]; });
  std::vector<double> ascending;
  for (std::size_t k : order) ascending.push_back(isos[k]);
  const std::vector<std::vector<std::uint64_t>> edges = crossed_edges(metacell, levels(values, ascending), ascending.size());
  std::vector<SurfacePiece> pieces(isos.size());
  for (SurfacePiece& p : pieces) p.tets_scanned = static_cast<std::int64_t>(metacell.cells.size());
  for (std::size_t j = 0; j < order.size(); ++j) pieces[order[j]] = piece_from_edges(metacell, values, ascending[j], edges[j]);
  return pieces;
}

namespace {

SurfacePiece piece_from_edges(const format::MetaCell& metacell, const std::vector<double>& values, double iso,
                              const std::vector<std::uint64_t>& triangle_edges) {
  // Pass 2: each distinct edge crossed once; several edges may end in the same vertex key.
  EdgeIndex index(triangle_edges.size());
  std::vector<std::int32_t> corner_edge(triangle_edges.size());
  for (std::size_t i = 0; i < triangle_edges.size(); ++i) corner_edge[i] = index.insert(triangle_edges[i]);
  const std::vector<std::uint64_t>& edges = index.edges();
  std::vector<Crossing> crossings;
  crossings.reserve(edges.size());
  for (std::uint64_t e : edges) crossings.push_back(cross_edge(metacell, values, e, iso));

  SurfacePiece piece;
  piece.tets_scanned = static_cast<std::int64_t>(metacell.cells.size());
  piece.keys.reserve(crossings.size());
  for (const Crossing& c : crossings) piece.keys.push_back(c.key);
  std::sort(piece.keys.begin(), piece.keys.end());
  piece.keys.erase(std::unique(piece.keys.begin(), piece.keys.end()), piece.keys.end());
  if (piece.keys.size() > static_cast<std::size_t>(INT32_MAX))
    throw std::length_error("march: more than 2^31 surface points in one meta-cell");
  piece.points.resize(piece.keys.size());
  piece.scalars.assign(piece.keys.size(), iso);
  std::vector<std::int32_t> edge_to_point(edges.size());
  for (std::size_t i = 0; i < edges.size(); ++i) {
    const auto at = std::lower_bound(piece.keys.begin(), piece.keys.end(), crossings[i].key) - piece.keys.begin();
    edge_to_point[i] = static_cast<std::int32_t>(at);
    piece.points[static_cast<std::size_t>(at)] = crossings[i].point;
  }

  // Pass 3: triangles on point indices; those whose corners merged into one key collapse.
  piece.triangles.reserve(triangle_edges.size() / 3);
  for (std::size_t t = 0; t + 2 < triangle_edges.size(); t += 3) {
    const std::array<std::int32_t, 3> tri{edge_to_point[static_cast<std::size_t>(corner_edge[t])],
                                         edge_to_point[static_cast<std::size_t>(corner_edge[t + 1])],
                                         edge_to_point[static_cast<std::size_t>(corner_edge[t + 2])]};
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
    piece.triangles.push_back(tri);
  }
  return piece;
}

}  // namespace
}  // namespace metacell::query
