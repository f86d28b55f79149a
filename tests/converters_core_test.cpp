// The converters' common core: tetrahedralizer, point merging, orientation, refinement,
// conformity, the synthetic dataset, InputError, and the bad-input matrix of the Plot3D and
// VTK legacy readers.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <fstream>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include "metacell/converters.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::CellMesh;
using metacell::ConversionReport;
using metacell::ConvertOptions;
using metacell::TetMesh;
using metacell::PointField;
using Point = std::array<double, 3>;

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch(const std::string& name) { return metacell::testing::scratch_dir("converters_core") / name; }

auto& slurp = metacell::testing::read_file;

auto& spit = metacell::testing::write_file;

double tet_volume(const TetMesh& m, const std::array<std::int64_t, 4>& t) {
  return metacell::signed_volume6(m.points[static_cast<std::size_t>(t[0])], m.points[static_cast<std::size_t>(t[1])],
                                  m.points[static_cast<std::size_t>(t[2])], m.points[static_cast<std::size_t>(t[3])]) / 6;
}

double total_volume(const TetMesh& m) {
  double total = 0;
  for (const auto& t : m.tets) total += tet_volume(m, t);
  return total;
}

bool all_positive(const TetMesh& m) {
  return std::all_of(m.tets.begin(), m.tets.end(), [&](const auto& t) { return tet_volume(m, t) > 0; });
}

// ---- a jittered structured grid ----

CellMesh jittered_grid(int ni, int nj, int nk, double jitter, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-jitter, jitter);
  CellMesh m;
  m.blocks.push_back({{ni, nj, nk}, 0, {}});
  for (int k = 0; k < nk; ++k)
    for (int j = 0; j < nj; ++j)
      for (int i = 0; i < ni; ++i) m.points.push_back({i + noise(rng), j + noise(rng), k + noise(rng)});
  return m;
}

std::int64_t grid_boundary_triangles(std::int64_t a, std::int64_t b, std::int64_t c) { return 2 * 2 * (a * b + b * c + a * c); }

TEST(Tetrahedralize, AlternatingSplitOfAJitteredGridIsConforming) {
  const CellMesh cells = jittered_grid(7, 6, 5, 0.3, 42);
  ConversionReport report;
  const TetMesh mesh = metacell::tetrahedralize(cells, report);
  EXPECT_EQ(mesh.tets.size(), 5u * 6 * 5 * 4);
  // Mismatched diagonals would leave extra unshared faces: the count of faces seen once must be
  // exactly the boundary's two triangles per quad.
  EXPECT_EQ(metacell::check_conformity(mesh), grid_boundary_triangles(6, 5, 4));
  EXPECT_TRUE(all_positive(mesh));
  EXPECT_EQ(report.cells_in_by_type["structured_hexahedron"], 6 * 5 * 4);
}

// ---- hand-made cells ----

// An affine image of the unit cube (planar faces): volume |det A|.
struct Affine {
  std::array<std::array<double, 3>, 3> a{{{1.3, 0.2, -0.1}, {0.1, 0.9, 0.3}, {-0.2, 0.25, 1.1}}};
  Point shift{0.5, -2, 3};
  Point operator()(const Point& p) const {
    Point q{};
    for (int r = 0; r < 3; ++r)
      q[static_cast<std::size_t>(r)] = shift[static_cast<std::size_t>(r)] + a[static_cast<std::size_t>(r)][0] * p[0] +
                                       a[static_cast<std::size_t>(r)][1] * p[1] + a[static_cast<std::size_t>(r)][2] * p[2];
    return q;
  }
  double det() const {
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  }
};

// One cell whose local node l is global point id[l]; the points are stored at those ids.
CellMesh one_cell(std::uint8_t type, const std::vector<Point>& corners, const std::vector<std::int64_t>& id) {
  CellMesh m;
  m.points.resize(corners.size());
  for (std::size_t l = 0; l < corners.size(); ++l) m.points[static_cast<std::size_t>(id[l])] = corners[l];
  m.types = {type};
  m.offsets = {0, static_cast<std::int64_t>(id.size())};
  m.connectivity = id;
  return m;
}

const std::vector<Point> kUnitHex{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

std::vector<Point> mapped(const std::vector<Point>& pts, const Affine& f) {
  std::vector<Point> out;
  for (const Point& p : pts) out.push_back(f(p));
  return out;
}

TEST(Tetrahedralize, EveryLabellingOfAHexHasItsExactVolume) {
  const Affine f;
  const std::vector<Point> hex = mapped(kUnitHex, f);
  std::vector<std::int64_t> id(8);
  std::iota(id.begin(), id.end(), 0);
  int labellings = 0;
  do {
    ConversionReport report;
    const TetMesh mesh = metacell::tetrahedralize(one_cell(metacell::kHexahedron, hex, id), report);
    ASSERT_TRUE(mesh.tets.size() == 5 || mesh.tets.size() == 6);
    ASSERT_NEAR(total_volume(mesh), f.det(), 1e-12);
    ASSERT_TRUE(all_positive(mesh));
    ASSERT_EQ(metacell::check_conformity(mesh), 12);
    ++labellings;
  } while (std::next_permutation(id.begin(), id.end()));
  EXPECT_EQ(labellings, 40320);
}

TEST(Tetrahedralize, VoxelWedgeAndPyramidHaveTheirExactVolumes) {
  const Affine f;
  // Voxel: corners in x-fastest bit order.
  std::vector<Point> voxel;
  for (int c = 0; c < 8; ++c) voxel.push_back(f(Point{static_cast<double>(c & 1), static_cast<double>((c >> 1) & 1), static_cast<double>((c >> 2) & 1)}));
  const std::vector<Point> wedge = mapped({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}}, f);
  const std::vector<Point> pyramid = mapped({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.3, 0.4, 1}}, f);
  struct Case {
    std::uint8_t type;
    std::vector<Point> corners;
    double volume;
  };
  for (const Case& c : {Case{metacell::kVoxel, voxel, f.det()}, Case{metacell::kWedge, wedge, f.det() / 2},
                        Case{metacell::kPyramid, pyramid, f.det() / 3}}) {
    std::vector<std::int64_t> id(c.corners.size());
    std::iota(id.begin(), id.end(), 0);
    do {
      ConversionReport report;
      const TetMesh mesh = metacell::tetrahedralize(one_cell(c.type, c.corners, id), report);
      ASSERT_NEAR(total_volume(mesh), c.volume, 1e-12) << int(c.type);
      ASSERT_TRUE(all_positive(mesh)) << int(c.type);
    } while (std::next_permutation(id.begin(), id.end()));
  }
  // Quadratic cells use their corners; 2-D cells are skipped and counted.
  CellMesh mixed;
  mixed.points = mapped(kUnitHex, f);
  for (int e = 0; e < 12; ++e) mixed.points.push_back({0.1 * e, 0, 0});  // stand-in mid-edge nodes
  mixed.types = {metacell::kQuadraticHexahedron, metacell::kQuad};
  mixed.offsets = {0, 20, 24};
  for (int v = 0; v < 20; ++v) mixed.connectivity.push_back(v);
  for (int v : {0, 1, 2, 3}) mixed.connectivity.push_back(v);
  ConversionReport report;
  const TetMesh mesh = metacell::tetrahedralize(mixed, report);
  EXPECT_NEAR(total_volume(mesh), f.det(), 1e-12);
  EXPECT_EQ(report.cells_skipped_by_type["quad"], 1);
  EXPECT_EQ(report.cells_in_by_type["quadratic_hexahedron"], 1);
}

// Two cells sharing a face, under random relabellings of the 12 (or so) global ids: the shared
// face must be split identically on both sides, so the only unshared faces are the outer ones.
TEST(Tetrahedralize, NeighbouringCellsStayConformingForEveryLabelling) {
  std::mt19937 rng(7);
  const Affine f;
  // Hex A on [0,1]^3, hex B on [1,2]x[0,1]^2 sharing the face x = 1.
  std::vector<Point> points;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i) points.push_back(f(Point{static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)}));
  auto P = [](int i, int j, int k) { return static_cast<std::int64_t>(i + 3 * (j + 2 * k)); };
  const std::vector<std::int64_t> hex_a{P(0, 0, 0), P(1, 0, 0), P(1, 1, 0), P(0, 1, 0), P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1)};
  const std::vector<std::int64_t> hex_b{P(1, 0, 0), P(2, 0, 0), P(2, 1, 0), P(1, 1, 0), P(1, 0, 1), P(2, 0, 1), P(2, 1, 1), P(1, 1, 1)};
  // A wedge and a pyramid on the hex's other faces (y = 1 quad and z = 0 quad).
  points.push_back(f(Point{0.5, 1.8, 0}));   // 12: wedge ridge
  points.push_back(f(Point{0.5, 1.8, 1}));   // 13
  points.push_back(f(Point{0.5, 0.5, -0.9}));  // 14: pyramid apex
  const std::vector<std::int64_t> wedge{P(0, 1, 0), P(1, 1, 0), 12, P(0, 1, 1), P(1, 1, 1), 13};
  const std::vector<std::int64_t> pyramid{P(0, 0, 0), P(0, 1, 0), P(1, 1, 0), P(1, 0, 0), 14};
  const double expected = 2 * f.det() + 0.8 * 1 / 2 * f.det() + 0.9 / 3 * f.det();
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<std::int64_t> relabel(points.size());
    std::iota(relabel.begin(), relabel.end(), 0);
    if (trial > 0) std::shuffle(relabel.begin(), relabel.end(), rng);
    CellMesh m;
    m.points.resize(points.size());
    for (std::size_t p = 0; p < points.size(); ++p) m.points[static_cast<std::size_t>(relabel[p])] = points[p];
    m.offsets = {0};
    auto add = [&](std::uint8_t type, const std::vector<std::int64_t>& nodes) {
      m.types.push_back(type);
      for (auto v : nodes) m.connectivity.push_back(relabel[static_cast<std::size_t>(v)]);
      m.offsets.push_back(static_cast<std::int64_t>(m.connectivity.size()));
    };
    add(metacell::kHexahedron, hex_a);
    add(metacell::kHexahedron, hex_b);
    add(metacell::kWedge, wedge);
    add(metacell::kPyramid, pyramid);
    ConversionReport report;
    const TetMesh mesh = metacell::tetrahedralize(m, report);
    // Outer faces: 2 hexes -> 10 quads, wedge -> 2 triangles + 2 quads, pyramid -> 4 triangles,
    // minus the hex faces the wedge and pyramid cover (2 quads).
    ASSERT_EQ(metacell::check_conformity(mesh), 2 * (10 - 2) + 2 + 2 * 2 + 4) << trial;
    ASSERT_NEAR(total_volume(mesh), expected, 1e-12) << trial;
    ASSERT_TRUE(all_positive(mesh));
  }
}

// ---- merging, orientation ----

TEST(MergePoints, LowestIndexSurvivesAndUnusedPointsGo) {
  TetMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {9, 9, 9}, {1, 0, 0}, {-0.0, 0, 0}};
  m.tets = {{0, 1, 2, 3}, {6, 5, 2, 3}};
  m.fields = {{"f", "", {1, 2, 3, 4, 99, 6, 1}, false}};
  ConversionReport report;
  metacell::merge_coincident_points(m, report);
  EXPECT_EQ(report.merged_points, 2);
  ASSERT_EQ(m.points.size(), 4u);  // point 4 unused, 5 and 6 merged into 1 and 0
  EXPECT_EQ(m.tets[1], (std::array<std::int64_t, 4>{0, 1, 2, 3}));
  EXPECT_EQ(m.fields[0].values, (std::vector<double>{1, 4, 3, 4}));  // (2 + 6) / 2 at point 1
  EXPECT_EQ(report.notes.size(), 1u);
}

TEST(Orient, InvertedFlippedCollapsedRemovedFlatKept) {
  TetMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};
  m.tets = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 1, 1, 3}, {0, 1, 4, 2}};
  ConversionReport report;
  metacell::orient_and_classify(m, report);
  EXPECT_EQ(report.inverted_tets, 1);
  EXPECT_EQ(report.degenerate_tets, 2);  // the collapsed one and the flat one
  EXPECT_EQ(report.degenerate_tets_removed, 1);
  ASSERT_EQ(m.tets.size(), 3u);
  EXPECT_GT(tet_volume(m, m.tets[0]), 0);
  EXPECT_GT(tet_volume(m, m.tets[1]), 0);
  EXPECT_EQ(tet_volume(m, m.tets[2]), 0);
}

// ---- refinement ----

double linear(const Point& p) { return 0.7 * p[0] - 1.3 * p[1] + 2.1 * p[2] + 0.25; }

TEST(Refine, KeepsVolumeLinearFieldsAndConformity) {
  ConversionReport report;
  TetMesh coarse = metacell::tetrahedralize(jittered_grid(5, 4, 4, 0.25, 3), report);
  metacell::orient_and_classify(coarse, report);
  PointField field{"lin", "", {}, false};
  for (const Point& p : coarse.points) field.values.push_back(linear(p));
  coarse.fields.push_back(field);
  const double volume = total_volume(coarse);
  const std::int64_t boundary = metacell::check_conformity(coarse);
  for (int passes : {1, 2}) {
    const TetMesh fine = metacell::refine(coarse, passes);
    EXPECT_EQ(fine.tets.size(), coarse.tets.size() * (passes == 1 ? 8u : 64u));
    EXPECT_NEAR(total_volume(fine), volume, 1e-12 * volume);
    EXPECT_TRUE(all_positive(fine));
    // Each boundary triangle becomes 4 (4^passes); no extra unshared faces.
    EXPECT_EQ(metacell::check_conformity(fine), boundary * (passes == 1 ? 4 : 16));
    ASSERT_EQ(fine.fields.size(), 1u);
    for (std::size_t p = 0; p < fine.points.size(); ++p)
      ASSERT_NEAR(fine.fields[0].values[p], linear(fine.points[p]), 1e-12) << p;
    // No duplicate points: every edge midpoint is shared.
    std::set<Point> distinct(fine.points.begin(), fine.points.end());
    EXPECT_EQ(distinct.size(), fine.points.size());
  }
}

// Distinct edges of a tet mesh: refinement adds one point on each.
std::size_t edge_count(const TetMesh& mesh) {
  std::set<std::pair<std::int64_t, std::int64_t>> edges;
  for (const auto& t : mesh.tets)
    for (int u = 0; u < 4; ++u)
      for (int v = u + 1; v < 4; ++v) edges.insert(std::minmax(t[static_cast<std::size_t>(u)], t[static_cast<std::size_t>(v)]));
  return edges.size();
}

TEST(Convert, ReportCountsTheFinalMeshAfterRefinement) {
  ConversionReport coarse_report;
  const TetMesh coarse = metacell::convert({"synthetic:5"}, {}, coarse_report);
  EXPECT_EQ(coarse_report.tets_final, coarse_report.tets_out);  // no degenerates, no refinement
  EXPECT_EQ(coarse_report.tets_final, 5 * 4 * 4 * 4);
  EXPECT_EQ(coarse_report.points_final, 5 * 5 * 5);
  ConvertOptions options;
  options.refine = 1;
  ConversionReport report;
  const TetMesh fine = metacell::convert({"synthetic:5"}, options, report);
  EXPECT_EQ(report.tets_out, 5 * 4 * 4 * 4);  // the split, before refinement
  EXPECT_EQ(report.tets_final, 8 * 5 * 4 * 4 * 4);
  EXPECT_EQ(report.points_final, static_cast<std::int64_t>(coarse.points.size() + edge_count(coarse)));
  EXPECT_EQ(report.tets_final, static_cast<std::int64_t>(fine.tets.size()));
  EXPECT_EQ(report.points_final, static_cast<std::int64_t>(fine.points.size()));
}

TEST(Convert, RefineOptionAndSynthetic) {
  ConvertOptions options;
  options.refine = 1;
  ConversionReport report;
  const TetMesh mesh = metacell::convert({"synthetic:5"}, options, report);
  EXPECT_EQ(report.reader, "synthetic");
  EXPECT_EQ(report.tets_out, 5 * 4 * 4 * 4);
  EXPECT_EQ(mesh.tets.size(), 8u * 5 * 4 * 4 * 4);
  EXPECT_NEAR(total_volume(mesh), 8, 1e-12);
  ASSERT_EQ(mesh.fields.size(), 2u);
  EXPECT_EQ(mesh.fields[0].name, "Radius");
  EXPECT_EQ(mesh.fields[1].name, "Wave");
  // Grid points carry the analytic values (midpoints the mean of their edge's ends).
  for (std::size_t p = 0; p < 125; ++p) {
    const Point& x = mesh.points[p];
    EXPECT_DOUBLE_EQ(mesh.fields[0].values[p], std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]));
    EXPECT_DOUBLE_EQ(mesh.fields[1].values[p], std::sin(3 * x[0]) * std::cos(3 * x[1]) + x[2]);
  }
  EXPECT_EQ(report.precision, "float32");
  EXPECT_EQ(report.field, "Radius");
  EXPECT_DOUBLE_EQ(report.field_max, std::sqrt(3.0));
}

TEST(Convert, Float64WhenFloatWouldDistortSmallCells) {
  // A unit-ish grid far from the origin: float spacing there (~0.06 at 1e6) is a large share of
  // a 0.01 edge.
  CellMesh far = jittered_grid(3, 3, 3, 0, 1);
  for (auto& p : far.points)
    for (double& v : p) v = 1e6 + 0.01 * v;
  const fs::path file = scratch("far.vtk");
  std::ostringstream s;
  s.precision(17);
  s << "# vtk DataFile Version 3.0\nfar\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 3 3 3\nPOINTS 27 double\n";
  for (const auto& p : far.points) s << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
  spit(file, s.str());
  ConversionReport report;
  const TetMesh mesh = metacell::convert({file}, {}, report);
  EXPECT_TRUE(mesh.points_need_float64);
  EXPECT_EQ(report.precision, "float64");
}

TEST(InputErrorMessage, NamesFileAndPlace) {
  EXPECT_STREQ(metacell::InputError("a.vtk", "line 3", "bad").what(), "a.vtk: line 3: bad");
  EXPECT_STREQ(metacell::InputError("a.vtk", "", "bad").what(), "a.vtk: bad");
}

// ---- bad input matrix of the Plot3D, VTK legacy and synthetic readers ----

// Runs read_cells and expects an InputError naming the file and containing `place`.
void expect_input_error(const std::vector<fs::path>& inputs, const std::string& place, const ConvertOptions& options = {}) {
  ConversionReport report;
  try {
    metacell::convert(inputs, options, report);
    ADD_FAILURE() << "no InputError for " << inputs[0];
  } catch (const metacell::InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(inputs.back().filename().string()), std::string::npos) << message;
    EXPECT_NE(message.find(place), std::string::npos) << "expected '" << place << "' in: " << message;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
  }
}

TEST(BadInput, TruncatedPlot3DFiles) {
  const std::string grid = slurp(kData / "bluntfinxyz.bin");
  const std::string q = slurp(kData / "bluntfinq.bin");
  for (std::size_t size : {std::size_t{0}, std::size_t{3}, std::size_t{11}, std::size_t{12}, std::size_t{100}, grid.size() / 2, grid.size() - 1}) {
    const fs::path g = scratch("truncated-" + std::to_string(size) + ".x");
    spit(g, grid.substr(0, size));
    expect_input_error({g}, "byte offset");
  }
  for (std::size_t size : {std::size_t{20}, q.size() / 3, std::size_t{819227}}) {
    const fs::path qf = scratch("truncated-" + std::to_string(size) + ".q");
    spit(qf, q.substr(0, size));
    expect_input_error({kData / "bluntfinxyz.bin", qf}, "byte offset");
  }
}

TEST(BadInput, CorruptPlot3DHeadersAndValues) {
  std::string grid = slurp(kData / "bluntfinxyz.bin");
  std::string bad = grid;
  bad[3] = 41;  // ni = 41 no longer matches the file size
  spit(scratch("bad-dims.x"), bad);
  expect_input_error({scratch("bad-dims.x")}, "byte offset 0");
  bad = grid;
  bad[0] = static_cast<char>(0x80);  // negative dimension
  spit(scratch("negative-dims.x"), bad);
  expect_input_error({scratch("negative-dims.x")}, "byte offset 0");
  // Solution with other dimensions than the grid.
  std::string q = slurp(kData / "bluntfinq.bin");
  q[11] = 31;
  spit(scratch("other-dims.q"), q);
  expect_input_error({kData / "bluntfinxyz.bin", scratch("other-dims.q")}, "byte offset 0");
  // NaN coordinate at point 5 of x: byte offset 12 + 4*5.
  bad = grid;
  for (int k = 0; k < 4; ++k) bad[32 + static_cast<std::size_t>(k)] = "\x7f\xc0\x00\x00"[k];
  spit(scratch("nan.x"), bad);
  expect_input_error({scratch("nan.x")}, "byte offset 32");
  // NaN in the solution.
  q = slurp(kData / "bluntfinq.bin");
  for (int k = 0; k < 4; ++k) q[28 + 40 + static_cast<std::size_t>(k)] = "\x7f\xc0\x00\x00"[k];
  spit(scratch("nan.q"), q);
  expect_input_error({kData / "bluntfinxyz.bin", scratch("nan.q")}, "byte offset 68");
  // Non-positive density.
  q = slurp(kData / "bluntfinq.bin");
  for (int k = 0; k < 4; ++k) q[28 + static_cast<std::size_t>(k)] = 0;
  spit(scratch("zero-density.q"), q);
  expect_input_error({kData / "bluntfinxyz.bin", scratch("zero-density.q")}, "block 1, point 0");
  // ASCII: a word among the numbers.
  spit(scratch("word.xyz"), "2 2 2\n0 1 0 1 0 1 0 1\n0 0 1 1 0 0 1 1\n0 0 0 0 1 1 x 1\n");
  expect_input_error({scratch("word.xyz"), scratch("word.xyz")}, "line 4");
}

const std::string kTinyVtk =
    "# vtk DataFile Version 3.0\ntiny\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\nCELLS 2 10\n4 0 1 2 3\n4 1 2 3 4\nCELL_TYPES 2\n10\n10\n"
    "POINT_DATA 5\nSCALARS s float\nLOOKUP_TABLE default\n1 2 3 4 5\n";

TEST(BadInput, VtkLegacyMatrix) {
  spit(scratch("tiny.vtk"), kTinyVtk);
  ConversionReport report;
  ASSERT_EQ(metacell::convert({scratch("tiny.vtk")}, {}, report).tets.size(), 2u);
  // Truncated at several places: every prefix that cuts data must fail with a line number.
  for (std::size_t size : {std::size_t{10}, std::size_t{60}, std::size_t{90}, std::size_t{120}, std::size_t{140}, kTinyVtk.size() - 4}) {
    const fs::path f = scratch("tiny-cut-" + std::to_string(size) + ".vtk");
    spit(f, kTinyVtk.substr(0, size));
    expect_input_error({f}, "line");
  }
  auto variant = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string text = kTinyVtk;
    text.replace(text.find(from), from.size(), to);
    spit(scratch(name), text);
    return scratch(name);
  };
  expect_input_error({variant("magic.vtk", "# vtk DataFile", "# vtx DataFile")}, "line 1");
  expect_input_error({variant("range.vtk", "4 1 2 3 4", "4 1 2 3 5")}, "cell 1");
  expect_input_error({variant("negative.vtk", "4 1 2 3 4", "4 1 -2 3 4")}, "cell 1");
  expect_input_error({variant("nan-point.vtk", "0 1 0\n", "0 nan 0\n")}, "line 8");
  expect_input_error({variant("nan-value.vtk", "1 2 3 4 5", "1 2 inf 4 5")}, "line 20");
  expect_input_error({variant("count.vtk", "POINTS 5 float", "POINTS 5000000000 float")}, "line 5");
  expect_input_error({variant("type.vtk", "CELL_TYPES 2\n10\n10", "CELL_TYPES 2\n10\n12")}, "cell 1");
  expect_input_error({variant("keyword.vtk", "CELL_TYPES", "CELL_TYPOS")}, "line 14");
  ConvertOptions unknown;
  unknown.fields = {"nope"};
  expect_input_error({scratch("tiny.vtk")}, "offered: s", unknown);

  // BINARY: truncated inside the point data names the byte offset.
  std::string binary = "# vtk DataFile Version 3.0\ntiny\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n";
  const std::size_t data_start = binary.size();
  binary += std::string(5 * 12, '\0');
  binary += "\nCELLS 1 5\n";
  for (int v : {4, 0, 1, 2, 3}) binary += std::string{0, 0, 0, static_cast<char>(v)};
  binary += "\nCELL_TYPES 1\n";
  binary += std::string{0, 0, 0, 10};
  binary += "\n";
  spit(scratch("tiny-binary.vtk"), binary.substr(0, data_start + 30));
  expect_input_error({scratch("tiny-binary.vtk")}, "byte offset " + std::to_string(data_start));
}

TEST(BadInput, SyntheticSpecAndUnknownFormat) {
  expect_input_error({"synthetic:x"}, "integer N");
  expect_input_error({"synthetic:1"}, "N must be");
  ConvertOptions unknown;
  unknown.fields = {"Pressure"};
  expect_input_error({"synthetic:4"}, "offered: Radius, Wave", unknown);
  spit(scratch("mesh.unknown"), "x");
  expect_input_error({scratch("mesh.unknown")}, "unknown input format");
  expect_input_error({scratch("does-not-exist.vtk")}, "cannot open");
}

}  // namespace
