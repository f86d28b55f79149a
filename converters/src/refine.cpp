// refine.cpp — regular 1->8 ("red") refinement of a tetrahedral mesh.
//
// Each edge gets its midpoint, keyed by the global edge so neighbours share it (conforming by
// construction). A tet becomes its 4 corner tets plus the inner octahedron split along its
// shortest diagonal into 4 tets. Midpoint field values are the mean of the edge's ends, so a
// piecewise-linear field stays exactly the same function.
#include <algorithm>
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

using EdgeKey = std::pair<std::int64_t, std::int64_t>;

EdgeKey edge_key(std::int64_t u, std::int64_t v) { return u < v ? EdgeKey{u, v} : EdgeKey{v, u}; }

// All distinct edges, sorted: an edge's midpoint gets index points.size() + its rank.
std::vector<EdgeKey> sorted_unique_edges(const TetMesh& mesh) {
  std::vector<EdgeKey> edges;
  edges.reserve(mesh.tets.size() * 6);
  for (const auto& tet : mesh.tets)
    for (const auto& e : kEdges) edges.push_back(edge_key(tet[static_cast<std::size_t>(e[0])], tet[static_cast<std::size_t>(e[1])]));
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

TetMesh refine_once(const TetMesh& mesh) {
  static const std::array<ChildSet, 3> templates = make_child_templates();
  const std::vector<EdgeKey> edges = sorted_unique_edges(mesh);
  const std::size_t old_points = mesh.points.size();

  TetMesh fine;
  fine.points_need_float64 = mesh.points_need_float64;
  fine.points = mesh.points;
  fine.points.reserve(old_points + edges.size());
  for (const auto& [u, v] : edges) {
    const auto& p = mesh.points[static_cast<std::size_t>(u)];
    const auto& q = mesh.points[static_cast<std::size_t>(v)];
    fine.points.push_back({0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])});
  }
  for (const PointField& field : mesh.fields) {
    PointField refined = field;
    refined.values.reserve(old_points + edges.size());
    for (const auto& [u, v] : edges)
      refined.values.push_back(0.5 * (field.values[static_cast<std::size_t>(u)] + field.values[static_cast<std::size_t>(v)]));
    fine.fields.push_back(std::move(refined));
  }

  fine.tets.reserve(mesh.tets.size() * 8);
  for (const auto& tet : mesh.tets) {
    std::array<std::int64_t, 10> node{};
    for (std::size_t k = 0; k < 4; ++k) node[k] = tet[k];
    for (std::size_t e = 0; e < kEdges.size(); ++e) {
      const EdgeKey key = edge_key(tet[static_cast<std::size_t>(kEdges[e][0])], tet[static_cast<std::size_t>(kEdges[e][1])]);
      const auto it = std::lower_bound(edges.begin(), edges.end(), key);
      node[4 + e] = static_cast<std::int64_t>(old_points) + (it - edges.begin());
    }
    // Shortest diagonal; ties go to the first in kDiagonals' order (deterministic).
    std::size_t best = 0;
    double best_length = 0;
    for (std::size_t d = 0; d < kDiagonals.size(); ++d) {
      const double length = distance2(fine.points[static_cast<std::size_t>(node[static_cast<std::size_t>(kDiagonals[d].a)])],
                                      fine.points[static_cast<std::size_t>(node[static_cast<std::size_t>(kDiagonals[d].b)])]);
      if (d == 0 || length < best_length) {
        best = d;
        best_length = length;
      }
    }
    for (const Child& child : templates[best])
      fine.tets.push_back({node[static_cast<std::size_t>(child[0])], node[static_cast<std::size_t>(child[1])],
                           node[static_cast<std::size_t>(child[2])], node[static_cast<std::size_t>(child[3])]});
  }
  return fine;
}

}  // namespace

TetMesh refine(const TetMesh& mesh, int passes) {
  if (passes < 0) throw std::invalid_argument("refine: negative number of passes");
  TetMesh result = mesh;
  for (int pass = 0; pass < passes; ++pass) result = refine_once(result);
  return result;
}

}  // namespace metacell
