// refine.cpp — regular 1->8 ("red") refinement of a tetrahedral mesh.
//
// Each edge gets its midpoint, keyed by the global edge so neighbours share it (conforming by
// construction). A tet becomes its 4 corner tets plus the inner octahedron split along its
// shortest diagonal into 4 tets. Midpoint field values are the mean of the edge's ends, so a
// piecewise-linear field stays exactly the same function.
#include <algorithm>
#include <iterator>
#include <stdexcept>

#include "metacell/converters.hpp"

namespace metacell {
namespace {

// Local nodes of a parent tet: 0..3 its vertices, 4..9 the midpoints of these edges.
constexpr std::array<std::array<int, 2>, 6> kEdges{{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}};
constexpr int kM01 = 4, kM02 = 5, kM03 = 6, kM12 = 7, kM13 = 8, kM23 = 9;

using Child = std::array<int, 4>;
using ChildSet = std::array<Child, 8>;

// The octahedron's three diagonals join opposite midpoints; the other four midpoints of each
// diagonal form the equator cycle (consecutive ones are octahedron edges).
struct Diagonal {
  int a, b;
  std::array<int, 4> equator;
};
constexpr std::array<Diagonal, 3> kDiagonals{{{kM01, kM23, {kM02, kM03, kM13, kM12}},
                                               {kM02, kM13, {kM01, kM03, kM23, kM12}},
                                               {kM03, kM12, {kM01, kM02, kM23, kM13}}}};

// Children in local nodes, oriented like their parent. Orientation is decided once on a
// reference tet (an affine map preserves it), never from the possibly tiny children themselves.
std::array<ChildSet, 3> make_child_templates() {
  std::array<std::array<double, 3>, 10> ref{};
  ref[0] = {0, 0, 0};
  ref[1] = {1, 0, 0};
  ref[2] = {0, 1, 0};
  ref[3] = {0, 0, 1};
  for (std::size_t e = 0; e < kEdges.size(); ++e)
    for (int k = 0; k < 3; ++k)
      ref[4 + e][static_cast<std::size_t>(k)] =
          0.5 * (ref[static_cast<std::size_t>(kEdges[e][0])][static_cast<std::size_t>(k)] +
                 ref[static_cast<std::size_t>(kEdges[e][1])][static_cast<std::size_t>(k)]);
  auto oriented = [&](Child c) {
    if (signed_volume6(ref[static_cast<std::size_t>(c[0])], ref[static_cast<std::size_t>(c[1])],
                       ref[static_cast<std::size_t>(c[2])], ref[static_cast<std::size_t>(c[3])]) < 0)
      std::swap(c[2], c[3]);
    return c;
  };
  std::array<ChildSet, 3> templates{};
  for (std::size_t d = 0; d < kDiagonals.size(); ++d) {
    ChildSet& set = templates[d];
    set[0] = oriented({0, kM01, kM02, kM03});
    set[1] = oriented({kM01, 1, kM12, kM13});
    set[2] = oriented({kM02, kM12, 2, kM23});
    set[3] = oriented({kM03, kM13, kM23, 3});
    const Diagonal& diag = kDiagonals[d];
    for (int q = 0; q < 4; ++q)
      set[static_cast<std::size_t>(4 + q)] =
          oriented({diag.a, diag.b, diag.equator[static_cast<std::size_t>(q)],
                    diag.equator[static_cast<std::size_t>((q + 1) % 4)]});
  }
  return templates;
}

double distance2(const std::array<double, 3>& p, const std::array<double, 3>& q) {
  const double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
  return dx * dx + dy * dy + dz * dz;
}

// An edge as one 64-bit key (lower id in the high half), so the sorted distinct edges of a big
// mesh cost 8 bytes each: the only memory refinement needs beyond the points themselves.
std::uint64_t edge_key(std::int64_t u, std::int64_t v) {
  if (u > v) std::swap(u, v);
  return (static_cast<std::uint64_t>(u) << 32) | static_cast<std::uint64_t>(v);
}

void merge_into(std::vector<std::uint64_t>& sorted, std::vector<std::uint64_t>& batch) {
  std::sort(batch.begin(), batch.end());
  batch.erase(std::unique(batch.begin(), batch.end()), batch.end());
  std::vector<std::uint64_t> merged;
  merged.reserve(sorted.size() + batch.size());
  std::set_union(sorted.begin(), sorted.end(), batch.begin(), batch.end(), std::back_inserter(merged));
  sorted = std::move(merged);
  batch.clear();
}

// All distinct edges, sorted: an edge's midpoint gets index points.size() + its rank. Collected
// batch by batch so the 6 edges per tet never sit in memory all at once.
std::vector<std::uint64_t> sorted_unique_edges(const TetSource& source) {
  constexpr std::size_t kBatch = std::size_t{1} << 20;
  std::vector<std::uint64_t> sorted, batch;
  batch.reserve(kBatch + 6);
  source([&](TetBatch tets) {
    for (const auto& tet : tets) {
      for (const auto& e : kEdges) batch.push_back(edge_key(tet[static_cast<std::size_t>(e[0])], tet[static_cast<std::size_t>(e[1])]));
      if (batch.size() >= kBatch) merge_into(sorted, batch);
    }
  });
  merge_into(sorted, batch);
  return sorted;
}

void add_midpoints(TetMesh& vertices, const std::vector<std::uint64_t>& edges) {
  const std::size_t old_points = vertices.points.size();
  auto ends = [](std::uint64_t key) {
    return std::pair{static_cast<std::size_t>(key >> 32), static_cast<std::size_t>(key & 0xffffffffu)};
  };
  vertices.points.reserve(old_points + edges.size());
  for (std::uint64_t key : edges) {
    const auto [u, v] = ends(key);
    const auto p = vertices.points[u], q = vertices.points[v];
    vertices.points.push_back({0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])});
  }
  for (PointField& field : vertices.fields) {
    field.values.reserve(old_points + edges.size());
    for (std::uint64_t key : edges) {
      const auto [u, v] = ends(key);
      field.values.push_back(0.5 * (field.values[u] + field.values[v]));
    }
  }
}

}  // namespace

void refine_once_streamed(TetMesh& vertices, const TetSource& source, const TetSink& sink) {
  static const std::array<ChildSet, 3> templates = make_child_templates();
  if (vertices.points.size() >= (std::size_t{1} << 32))
    throw std::invalid_argument("refine: meshes of 2^32 points or more are not supported");
  const std::int64_t old_points = static_cast<std::int64_t>(vertices.points.size());
  const std::vector<std::uint64_t> edges = sorted_unique_edges(source);
  add_midpoints(vertices, edges);
  const auto& points = vertices.points;

  std::vector<std::array<std::int64_t, 4>> children;
  source([&](TetBatch tets) {
    children.clear();
    children.reserve(tets.size() * 8);
    for (const auto& tet : tets) {
      std::array<std::int64_t, 10> node{};
      for (std::size_t k = 0; k < 4; ++k) node[k] = tet[k];
      for (std::size_t e = 0; e < kEdges.size(); ++e) {
        const std::uint64_t key = edge_key(tet[static_cast<std::size_t>(kEdges[e][0])], tet[static_cast<std::size_t>(kEdges[e][1])]);
        node[4 + e] = old_points + (std::lower_bound(edges.begin(), edges.end(), key) - edges.begin());
      }
      // Shortest diagonal; ties go to the first in kDiagonals' order (deterministic).
      std::size_t best = 0;
      double best_length = 0;
      for (std::size_t d = 0; d < kDiagonals.size(); ++d) {
        const double length = distance2(points[static_cast<std::size_t>(node[static_cast<std::size_t>(kDiagonals[d].a)])],
                                        points[static_cast<std::size_t>(node[static_cast<std::size_t>(kDiagonals[d].b)])]);
        if (d == 0 || length < best_length) {
          best = d;
          best_length = length;
        }
      }
      for (const Child& child : templates[best])
        children.push_back({node[static_cast<std::size_t>(child[0])], node[static_cast<std::size_t>(child[1])],
                            node[static_cast<std::size_t>(child[2])], node[static_cast<std::size_t>(child[3])]});
    }
    sink(children);
  });
}

TetSource tets_of(const std::vector<std::array<std::int64_t, 4>>& tets) {
  return [&tets](const TetSink& sink) {
    constexpr std::size_t kBatch = 1 << 16;
    for (std::size_t first = 0; first < tets.size(); first += kBatch)
      sink(TetBatch(tets.data() + first, std::min(kBatch, tets.size() - first)));
  };
}

TetMesh refine(const TetMesh& mesh, int passes) {
  if (passes < 0) throw std::invalid_argument("refine: negative number of passes");
  TetMesh result = mesh;
  for (int pass = 0; pass < passes; ++pass) {
    std::vector<std::array<std::int64_t, 4>> fine;
    fine.reserve(result.tets.size() * 8);
    refine_once_streamed(result, tets_of(result.tets), [&](TetBatch children) { fine.insert(fine.end(), children.begin(), children.end()); });
    result.tets = std::move(fine);
  }
  return result;
}

}  // namespace metacell
