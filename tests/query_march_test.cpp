// Marching tetrahedra, welding, area and PLY on meta-cells built by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <vector>

#include "metacell/query.hpp"

namespace mq = metacell::query;
namespace mf = metacell::format;

namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double det(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return dot(sub(b, a), cross(sub(c, a), sub(d, a)));
}

// A mesh in global numbering, from which meta-cells are cut.
struct GlobalMesh {
  std::vector<Vec3> points;
  std::vector<double> values;
  std::vector<std::array<std::int64_t, 4>> tets;  // positively oriented
};

// Self-contained meta-cell holding the given tets: local points sorted by global id.
mf::MetaCell cut_metacell(const GlobalMesh& mesh, const std::vector<std::size_t>& tet_ids) {
  std::vector<std::int64_t> ids;
  for (std::size_t t : tet_ids) ids.insert(ids.end(), mesh.tets[t].begin(), mesh.tets[t].end());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  mf::MetaCell mc;
  mc.global_ids = ids;
  mc.fields.resize(1);
  for (std::int64_t g : ids) {
    mc.points.push_back(mesh.points[static_cast<std::size_t>(g)]);
    mc.fields[0].push_back(mesh.values[static_cast<std::size_t>(g)]);
  }
  for (std::size_t t : tet_ids) {
    std::array<std::int32_t, 4> cell{};
    for (int v = 0; v < 4; ++v)
      cell[v] = static_cast<std::int32_t>(std::lower_bound(ids.begin(), ids.end(), mesh.tets[t][v]) - ids.begin());
    mc.cells.push_back(cell);
  }
  mc.boundary_faces.assign(mc.cells.size(), 0);
  return mc;
}

mf::MetaCell whole_metacell(const GlobalMesh& mesh) {
  std::vector<std::size_t> all(mesh.tets.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  return cut_metacell(mesh, all);
}

// n^3 cubes on [lo, hi]^3, each split into the 6 Kuhn tets along its main diagonal (conforming
// with lexicographic ids), oriented positively.
GlobalMesh make_grid(int n, double lo, double hi, const std::function<double(const Vec3&, const std::array<int, 3>&)>& f) {
  GlobalMesh mesh;
  const int np = n + 1;
  const double h = (hi - lo) / n;
  auto id = [np](int i, int j, int k) { return static_cast<std::int64_t>(i + np * (j + np * k)); };
  for (int k = 0; k < np; ++k)
    for (int j = 0; j < np; ++j)
      for (int i = 0; i < np; ++i) {
        const Vec3 p{lo + h * i, lo + h * j, lo + h * k};
        mesh.points.push_back(p);
        mesh.values.push_back(f(p, {i, j, k}));
      }
  const std::array<std::array<int, 3>, 6> perms{{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& perm : perms) {
          std::array<int, 3> c{i, j, k};
          std::array<std::int64_t, 4> tet{};
          tet[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            ++c[perm[s]];
            tet[s + 1] = id(c[0], c[1], c[2]);
          }
          const auto P = [&](int v) { return mesh.points[static_cast<std::size_t>(tet[v])]; };
          if (det(P(0), P(1), P(2), P(3)) < 0) std::swap(tet[2], tet[3]);
          mesh.tets.push_back(tet);
        }
  return mesh;
}

// Splits the tets among `parts` meta-cells in a scattered way (not spatially compact), which is
// the harshest test of welding.
std::vector<mf::MetaCell> scatter(const GlobalMesh& mesh, int parts, unsigned seed) {
  std::vector<std::vector<std::size_t>> groups(static_cast<std::size_t>(parts));
  std::mt19937 rng(seed);
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) groups[rng() % static_cast<unsigned>(parts)].push_back(t);
  std::vector<mf::MetaCell> cells;
  for (const auto& g : groups)
    if (!g.empty()) cells.push_back(cut_metacell(mesh, g));
  return cells;
}

mq::Surface contour(const std::vector<mf::MetaCell>& metacells, double iso) {
  std::vector<mq::SurfacePiece> pieces;
  for (const auto& mc : metacells) pieces.push_back(mq::march(mc, 0, iso));
  return mq::weld(pieces);
}

// Edge uses of a surface, keyed by the undirected edge: (uses low->high, uses high->low).
std::map<std::pair<std::int64_t, std::int64_t>, std::array<int, 2>> edge_uses(const mq::Surface& s) {
  std::map<std::pair<std::int64_t, std::int64_t>, std::array<int, 2>> uses;
  for (const auto& t : s.triangles)
    for (int e = 0; e < 3; ++e) {
      const std::int64_t a = t[e], b = t[(e + 1) % 3];
      uses[{std::min(a, b), std::max(a, b)}][a < b ? 0 : 1]++;
    }
  return uses;
}

bool on_box_boundary(const Vec3& a, const Vec3& b, double lo, double hi) {
  for (int k = 0; k < 3; ++k)
    if ((a[k] == lo && b[k] == lo) || (a[k] == hi && b[k] == hi)) return true;
  return false;
}

struct WatertightReport {
  int interior_not_two = 0;     // interior edges not used exactly twice
  int misoriented = 0;          // interior edges used twice in the same direction
  int unbalanced = 0;           // interior edges with unequal uses per direction
  int boundary_not_one = 0;     // edges on the box boundary not used exactly once
};

WatertightReport check_watertight(const mq::Surface& s, double lo, double hi) {
  WatertightReport r;
  for (const auto& [edge, use] : edge_uses(s)) {
    const Vec3& a = s.points[static_cast<std::size_t>(edge.first)];
    const Vec3& b = s.points[static_cast<std::size_t>(edge.second)];
    if (on_box_boundary(a, b, lo, hi)) {
      if (use[0] + use[1] != 1) ++r.boundary_not_one;
      continue;
    }
    if (use[0] + use[1] != 2) ++r.interior_not_two;
    if (use[0] == 2 || use[1] == 2) ++r.misoriented;
    if (use[0] != use[1]) ++r.unbalanced;
  }
  return r;
}

void expect_identical(const mq::Surface& a, const mq::Surface& b) {
  ASSERT_EQ(a.points.size(), b.points.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t i = 0; i < a.points.size(); ++i)
    ASSERT_EQ(a.points[i], b.points[i]) << "point " << i << " differs (must be bit-identical)";
  EXPECT_EQ(a.scalars, b.scalars);
  EXPECT_EQ(a.triangles, b.triangles);
}

// --- a single tet ---

const std::array<Vec3, 4> kUnitTet{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};

mf::MetaCell single_tet(const std::array<Vec3, 4>& corners, const std::array<double, 4>& values,
                        const std::array<std::int64_t, 4>& ids = {10, 20, 30, 40}) {
  mf::MetaCell mc;
  mc.points.assign(corners.begin(), corners.end());
  mc.global_ids.assign(ids.begin(), ids.end());
  mc.cells = {{0, 1, 2, 3}};
  mc.boundary_faces = {0xF};
  mc.fields = {std::vector<double>(values.begin(), values.end())};
  return mc;
}

// Gradient of the linear interpolant on a tet: solve J^T g = value differences (Cramer).
Vec3 gradient(const std::array<Vec3, 4>& p, const std::array<double, 4>& v) {
  const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
  const double d = dot(e1, cross(e2, e3));
  const Vec3 c23 = cross(e2, e3), c31 = cross(e3, e1), c12 = cross(e1, e2);
  Vec3 g{};
  for (int k = 0; k < 3; ++k) g[k] = ((v[1] - v[0]) * c23[k] + (v[2] - v[0]) * c31[k] + (v[3] - v[0]) * c12[k]) / d;
  return g;
}

double interpolate(const std::array<Vec3, 4>& p, const std::array<double, 4>& v, const Vec3& x) {
  return v[0] + dot(gradient(p, v), sub(x, p[0]));
}

// Checks one tet and one inside/outside pattern: counts, iso-plane membership, orientation.
void check_case(const std::array<Vec3, 4>& corners, int bits, std::mt19937& rng) {
  std::uniform_real_distribution<double> offset(0.1, 2.0);
  std::array<double, 4> values{};
  for (int v = 0; v < 4; ++v) values[v] = (bits & (1 << v)) ? offset(rng) : -offset(rng);
  const mq::SurfacePiece piece = mq::march(single_tet(corners, values), 0, 0.0);
  const int inside = std::popcount(static_cast<unsigned>(bits));
  EXPECT_EQ(piece.points.size(), static_cast<std::size_t>(inside * (4 - inside))) << "case " << bits;
  const std::size_t expected_triangles = inside == 0 || inside == 4 ? 0 : (inside == 2 ? 2 : 1);
  ASSERT_EQ(piece.triangles.size(), expected_triangles) << "case " << bits;
  EXPECT_EQ(piece.tets_scanned, 1);
  for (const Vec3& x : piece.points) EXPECT_NEAR(interpolate(corners, values, x), 0.0, 1e-12) << "case " << bits;
  const Vec3 g = gradient(corners, values);
  for (const auto& t : piece.triangles) {
    const Vec3 n = cross(sub(piece.points[t[1]], piece.points[t[0]]), sub(piece.points[t[2]], piece.points[t[0]]));
    EXPECT_GT(dot(n, g), 0.0) << "case " << bits << ": triangle faces against the gradient";
  }
}

}  // namespace

TEST(QueryMarch, AllSixteenCasesOnTheUnitTet) {
  std::mt19937 rng(1);
  for (int bits = 0; bits < 16; ++bits) check_case(kUnitTet, bits, rng);
}

TEST(QueryMarch, OrientationFollowsTheGradientOnRandomPositiveTets) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coordinate(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::array<Vec3, 4> p{};
    for (auto& x : p) x = {coordinate(rng), coordinate(rng), coordinate(rng)};
    const double d = det(p[0], p[1], p[2], p[3]);
    if (std::abs(d) < 1e-3) continue;
    if (d < 0) std::swap(p[2], p[3]);
    for (int bits = 0; bits < 16; ++bits) check_case(p, bits, rng);
  }
}

TEST(QueryMarch, EdgePointsAreInterpolatedFromTheLowerGlobalId) {
  // The same edge seen with its ends in either local order must give the same bits.
  const std::array<double, 4> values{0.3, 1.7, -0.9, 2.4};
  const mq::SurfacePiece a = mq::march(single_tet(kUnitTet, values, {1, 2, 3, 4}), 0, 0.1);
  for (std::size_t i = 0; i < a.keys.size(); ++i) {
    ASSERT_LT(a.keys[i].lo, a.keys[i].hi);
    const auto lo = static_cast<std::size_t>(a.keys[i].lo - 1), hi = static_cast<std::size_t>(a.keys[i].hi - 1);
    const double t = (0.1 - values[lo]) / (values[hi] - values[lo]);
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(a.points[i][k], kUnitTet[lo][k] + t * (kUnitTet[hi][k] - kUnitTet[lo][k]));
  }
}

TEST(QueryMarch, IsovalueAtVertexValuesUsesVertexKeys) {
  const std::array<double, 4> values{0, 1, 2, 3};
  const auto at = [&](double iso) { return mq::march(single_tet(kUnitTet, values), 0, iso); };

  // iso == v1: vertex 1 is inside; the lone outside corner 0 gives one triangle through vertex 1.
  const mq::SurfacePiece p1 = at(1.0);
  ASSERT_EQ(p1.triangles.size(), 1u);
  ASSERT_EQ(p1.points.size(), 3u);
  const auto v1 = std::find(p1.keys.begin(), p1.keys.end(), mq::PointKey{20, 20});
  ASSERT_NE(v1, p1.keys.end());
  EXPECT_EQ(p1.points[static_cast<std::size_t>(v1 - p1.keys.begin())], kUnitTet[1]);

  // iso == v0: every corner is inside, nothing to draw.
  EXPECT_TRUE(at(0.0).triangles.empty());
  // iso == v3: only corner 3 inside and on the surface: the triangle collapses to the vertex.
  EXPECT_TRUE(at(3.0).triangles.empty());
  // iso == v2: corners 2, 3 inside; the quad loses the two edges ending in vertex 2.
  const mq::SurfacePiece p2 = at(2.0);
  EXPECT_EQ(p2.triangles.size(), 1u);
  EXPECT_EQ(p2.points.size(), 3u);
  EXPECT_NE(std::find(p2.keys.begin(), p2.keys.end(), mq::PointKey{30, 30}), p2.keys.end());
}

TEST(QueryMarch, RejectsInconsistentMetacells) {
  mf::MetaCell mc = single_tet(kUnitTet, {0, 1, 2, 3});
  EXPECT_THROW(mq::march(mc, 1, 0.5), std::invalid_argument);  // no such field slot
  mc.cells[0][2] = 9;
  EXPECT_THROW(mq::march(mc, 0, 0.5), std::invalid_argument);  // index outside the meta-cell
  mc = single_tet(kUnitTet, {0, 1, 2, 3}, {5, 4, 6, 7});
  EXPECT_THROW(mq::march(mc, 0, 0.5), std::invalid_argument);  // global ids not increasing
}

// --- welding ---

TEST(QueryWeld, OppositeDuplicatesCancelSameOrientationDuplicatesMerge) {
  mq::SurfacePiece a;
  a.keys = {{1, 1}, {2, 2}, {3, 3}};
  a.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  a.scalars = {0, 0, 0};
  a.triangles = {{0, 1, 2}};
  mq::SurfacePiece b = a;
  b.triangles = {{2, 1, 0}};
  EXPECT_TRUE(mq::weld({a, b}).triangles.empty()) << "a zero-thickness sheet must vanish";
  mq::SurfacePiece c = a;
  c.triangles = {{1, 2, 0}};  // same orientation, rotated
  const mq::Surface merged = mq::weld({a, c});
  ASSERT_EQ(merged.triangles.size(), 1u);
  EXPECT_EQ(merged.triangles[0], (std::array<std::int64_t, 3>{0, 1, 2}));
  // Zero area (three collinear points) and collapsed triangles are dropped.
  mq::SurfacePiece d = a;
  d.points[2] = {2, 0, 0};
  EXPECT_TRUE(mq::weld({d}).triangles.empty());
}

TEST(QueryWeld, CanonicalOrderSmallestIndexFirstThenSorted) {
  mq::SurfacePiece p;
  p.keys = {{1, 1}, {2, 2}, {3, 3}, {4, 4}};
  p.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.scalars = {0, 0, 0, 0};
  p.triangles = {{3, 2, 1}, {2, 0, 3}, {1, 3, 0}};
  const mq::Surface s = mq::weld({p});
  const std::vector<std::array<std::int64_t, 3>> expected{{0, 3, 2}, {0, 1, 3}, {1, 3, 2}};
  std::vector<std::array<std::int64_t, 3>> sorted = expected;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(s.triangles, sorted);
}

TEST(QueryWeld, TwoMetacellsGiveTheSameSurfaceAsOne) {
  const GlobalMesh mesh = make_grid(10, -1.0, 1.0, [](const Vec3& p, const auto&) {
    return p[0] * p[0] + 2 * p[1] * p[1] + 0.5 * p[2] * p[2] + 0.3 * p[0] * p[1];
  });
  // Two compact halves, cut at x = 0.
  std::vector<std::size_t> left, right;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    double cx = 0;
    for (std::int64_t v : mesh.tets[t]) cx += mesh.points[static_cast<std::size_t>(v)][0];
    (cx < 0 ? left : right).push_back(t);
  }
  for (double iso : {0.3, 0.6, 0.9}) {
    const mq::Surface one = contour({whole_metacell(mesh)}, iso);
    const mq::Surface two = contour({cut_metacell(mesh, left), cut_metacell(mesh, right)}, iso);
    const mq::Surface two_swapped = contour({cut_metacell(mesh, right), cut_metacell(mesh, left)}, iso);
    ASSERT_GT(one.triangles.size(), 100u);
    expect_identical(one, two);
    expect_identical(one, two_swapped);
    expect_identical(one, contour(scatter(mesh, 7, 3), iso));
    const WatertightReport r = check_watertight(one, -1.0, 1.0);
    EXPECT_EQ(r.interior_not_two, 0) << "iso " << iso;
    EXPECT_EQ(r.misoriented, 0) << "iso " << iso;
  }
}

// Integer field on an integer lattice: very many vertices lie exactly on the isovalue.
TEST(QueryWeld, WatertightWhenIsovalueEqualsManyVertexValues) {
  const int n = 12;
  const GlobalMesh mesh = make_grid(n, 0.0, n, [](const Vec3&, const std::array<int, 3>& ijk) {
    const int di = ijk[0] - 6, dj = ijk[1] - 5, dk = ijk[2] - 6;
    return static_cast<double>(di * di + dj * dj + dk * dk);
  });
  for (double iso : {4.0, 9.0, 10.0, 16.0, 25.0}) {
    std::int64_t vertices_on_iso = std::count(mesh.values.begin(), mesh.values.end(), iso);
    ASSERT_GT(vertices_on_iso, 5) << iso;
    const mq::Surface one = contour({whole_metacell(mesh)}, iso);
    ASSERT_FALSE(one.triangles.empty());
    expect_identical(one, contour(scatter(mesh, 5, 11), iso));
    const WatertightReport r = check_watertight(one, 0.0, n);
    EXPECT_EQ(r.interior_not_two, 0) << "iso " << iso;
    EXPECT_EQ(r.misoriented, 0) << "iso " << iso;
    EXPECT_EQ(r.boundary_not_one, 0) << "iso " << iso;
  }
  // A plane through lattice points: x + y + z = 12 meets the box boundary.
  const GlobalMesh planes = make_grid(n, 0.0, n, [](const Vec3&, const std::array<int, 3>& ijk) {
    return static_cast<double>(ijk[0] + ijk[1] + ijk[2]);
  });
  const mq::Surface plane = contour({whole_metacell(planes)}, 12.0);
  const WatertightReport r = check_watertight(plane, 0.0, n);
  EXPECT_EQ(r.interior_not_two, 0);
  EXPECT_EQ(r.misoriented, 0);
  EXPECT_EQ(r.boundary_not_one, 0);
  // The plane's section of the cube [0,12]^3 at x+y+z = 12 is a triangle with side 12*sqrt(2).
  EXPECT_NEAR(mq::surface_area(plane), std::sqrt(3.0) / 4 * 288.0, 1e-9);
}

// A ridge: the whole plane k = 6 sits at the isovalue with lower values on both sides, plus one
// bump above it. The plane appears twice with opposite orientations and must vanish; the bump's
// closed surface (its cap plus the plane faces under it) must stay.
TEST(QueryWeld, ZeroThicknessSheetIsRemovedAndTheRestStaysClosed) {
  const int n = 10;
  const GlobalMesh mesh = make_grid(n, 0.0, n, [](const Vec3&, const std::array<int, 3>& ijk) {
    if (ijk[0] == 4 && ijk[1] == 5 && ijk[2] == 7) return 2.0;
    return ijk[2] == 6 ? 1.0 : 0.0;
  });
  const mq::Surface s = contour({whole_metacell(mesh)}, 1.0);
  ASSERT_FALSE(s.triangles.empty());
  for (const auto& p : s.points) {  // only the bump remains: nothing far from (4, 5, 6..7)
    EXPECT_LE(std::abs(p[0] - 4), 1.0);
    EXPECT_LE(std::abs(p[1] - 5), 1.0);
    EXPECT_GE(p[2], 6.0);
  }
  const WatertightReport r = check_watertight(s, 0.0, n);
  EXPECT_EQ(r.interior_not_two, 0);
  EXPECT_EQ(r.misoriented, 0);
  EXPECT_EQ(r.boundary_not_one, 0);
  expect_identical(s, contour(scatter(mesh, 4, 5), 1.0));
}

// Random values in {0, 1, 2} and iso = 1: ties, flat faces, sheets and non-manifold edges
// everywhere. A closed oriented surface may then touch itself along an edge (4 uses), but every
// interior edge must still be used as often in one direction as in the other.
TEST(QueryWeld, BalancedEdgesOnAFieldFullOfTies) {
  std::mt19937 rng(42);
  const int n = 8;
  const GlobalMesh mesh = make_grid(n, 0.0, n, [&](const Vec3&, const auto&) { return static_cast<double>(rng() % 3); });
  const mq::Surface s = contour({whole_metacell(mesh)}, 1.0);
  ASSERT_FALSE(s.triangles.empty());
  const WatertightReport r = check_watertight(s, 0.0, n);
  EXPECT_EQ(r.unbalanced, 0);
  expect_identical(s, contour(scatter(mesh, 6, 9), 1.0));
}

// --- area ---

// f = |x|^2, iso = R^2 on a grid of spacing h. Along an edge of length L the linear interpolant
// exceeds f by at most L^2/4, so the polyhedral surface lies inside the sphere, at most
// L^2/(8R) = 3h^2/(8R) deep (L <= sqrt(3) h): area deficit <= 2*depth/R = 0.75 (h/R)^2. Facets tilt
// from the sphere's normal by O(h/R), which adds up to ~(h/R)^2/2. Hence |relative error| <=
// 1.5 (h/R)^2, and the error must fall roughly fourfold when h halves.
TEST(QueryArea, SphereLevelSetApproachesFourPiRSquared) {
  const double R = 1.0;
  const auto relative_error = [&](int n) {
    const GlobalMesh mesh = make_grid(n, -1.25, 1.25, [](const Vec3& p, const auto&) { return dot(p, p); });
    const mq::Surface s = contour({whole_metacell(mesh)}, R * R);
    const WatertightReport r = check_watertight(s, -1.25, 1.25);
    EXPECT_EQ(r.interior_not_two + r.misoriented + r.boundary_not_one, 0);
    return std::abs(mq::surface_area(s) - 4 * std::numbers::pi * R * R) / (4 * std::numbers::pi * R * R);
  };
  const double h_coarse = 2.5 / 30, h_fine = 2.5 / 60;
  const double coarse = relative_error(30), fine = relative_error(60);
  std::printf("sphere area relative error: h=%.4f -> %.2e (bound %.2e), h=%.4f -> %.2e (bound %.2e)\n", h_coarse, coarse,
              1.5 * h_coarse * h_coarse, h_fine, fine, 1.5 * h_fine * h_fine);
  EXPECT_LT(coarse, 1.5 * (h_coarse / R) * (h_coarse / R));
  EXPECT_LT(fine, 1.5 * (h_fine / R) * (h_fine / R));
  EXPECT_LT(fine, coarse / 2.5) << "second-order convergence expected";
}

TEST(QueryArea, NormalsPointTowardIncreasingValue) {
  const GlobalMesh mesh = make_grid(12, -1.0, 1.0, [](const Vec3& p, const auto&) { return dot(p, p); });
  mq::Surface s = contour({whole_metacell(mesh)}, 0.5);
  mq::compute_normals(s);
  ASSERT_EQ(s.normals.size(), s.points.size());
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const auto& n = s.normals[i];
    const Vec3 nd{n[0], n[1], n[2]};
    EXPECT_NEAR(dot(nd, nd), 1.0, 1e-6);
    // Increasing |x|^2 is outward: the normal must point along the position, closely.
    EXPECT_GT(dot(nd, s.points[i]) / std::sqrt(dot(s.points[i], s.points[i])), 0.95);
  }
}

// --- PLY ---

namespace {
std::filesystem::path scratch_dir(const std::string& name) {
  const auto dir = std::filesystem::path(METACELL_BINARY_DIR) / "test-scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}
}  // namespace

TEST(QueryPly, RoundTripIsExactAndTheSizeMatchesTheLayout) {
  const GlobalMesh mesh = make_grid(8, -1.0, 1.0, [](const Vec3& p, const auto&) { return dot(p, p) + 0.1 * p[0]; });
  mq::Surface s = contour({whole_metacell(mesh)}, 0.4);
  for (auto& v : s.scalars) v = 0.4;
  mq::compute_normals(s);
  const auto dir = scratch_dir("ply");
  const auto path = dir / "surface.ply";
  mq::write_ply(path, s);
  const mq::Surface back = mq::read_ply(path);
  EXPECT_EQ(back.points, s.points);  // doubles: exact
  ASSERT_EQ(back.scalars.size(), s.scalars.size());
  for (double v : back.scalars) EXPECT_EQ(v, static_cast<double>(0.4f));
  EXPECT_EQ(back.normals, s.normals);
  EXPECT_EQ(back.triangles, s.triangles);
  // Header, then 3 doubles + 4 floats per vertex, then 1 + 3*4 bytes per triangle.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size(), header + s.points.size() * 40 + s.triangles.size() * 13);
  // Only the output is left in the folder: the temporary was renamed.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 1);
}

TEST(QueryPly, TruncatedFileIsRejectedAndFailedWritesLeaveNothing) {
  const GlobalMesh mesh = make_grid(4, -1.0, 1.0, [](const Vec3& p, const auto&) { return dot(p, p); });
  const mq::Surface s = contour({whole_metacell(mesh)}, 0.5);
  const auto dir = scratch_dir("ply-bad");
  const auto path = dir / "s.ply";
  mq::write_ply(path, s);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  EXPECT_THROW(mq::read_ply(path), std::runtime_error);
  EXPECT_THROW(mq::write_ply(dir / "missing-folder" / "s.ply", s), std::runtime_error);
  mq::Surface broken = s;
  broken.triangles.push_back({0, 1, static_cast<std::int64_t>(s.points.size())});
  EXPECT_THROW(mq::write_ply(dir / "broken.ply", broken), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir / "broken.ply"));
}

TEST(QueryVtp, AppendedAndAsciiFilesHaveTheExpectedCounts) {
  const GlobalMesh mesh = make_grid(4, -1.0, 1.0, [](const Vec3& p, const auto&) { return dot(p, p); });
  const mq::Surface s = contour({whole_metacell(mesh)}, 0.5);
  const auto dir = scratch_dir("vtp");
  for (auto encoding : {mq::VtpEncoding::ascii, mq::VtpEncoding::appended}) {
    const auto path = dir / (encoding == mq::VtpEncoding::ascii ? "a.vtp" : "b.vtp");
    mq::write_vtp(path, s, encoding);
    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("NumberOfPoints=\"" + std::to_string(s.points.size()) + "\""), std::string::npos);
    EXPECT_NE(text.find("NumberOfPolys=\"" + std::to_string(s.triangles.size()) + "\""), std::string::npos);
  }
}

// Points that the float32 container cannot tell apart are one point; the sliver between them goes.
TEST(QueryWeld, PointsCoincidentAtStoredPrecisionMerge) {
  mq::SurfacePiece p;
  p.keys = {{1, 2}, {1, 3}, {4, 5}, {6, 7}, {8, 9}};
  const double x = 0.20596852;
  p.points = {{x, 0.5, 0.25}, {std::nextafter(x, 1.0), 0.5, 0.25}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.scalars = {0, 0, 0, 0, 0};
  p.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 3, 2}, {2, 3, 4}};
  ASSERT_EQ(static_cast<float>(p.points[0][0]), static_cast<float>(p.points[1][0]));
  const mq::Surface exact = mq::weld({p});
  EXPECT_EQ(exact.triangles.size(), 4u);
  const mq::Surface merged = mq::weld({p}, metacell::format::Precision::float32);
  // (0,1,2) collapses; (0,2,3) and (1,3,2) become one vertex set with opposite orientations and
  // cancel; (2,3,4) stays, with its three points.
  EXPECT_EQ(merged.triangles.size(), 1u);
  EXPECT_EQ(merged.points.size(), 3u);
}
