// VTK legacy reader: the shared datasets, ASCII vs BINARY, version 5 cell arrays, structured
// points and rectilinear grids written here.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <fstream>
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
using Point = std::array<double, 3>;

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch(const std::string& name) { return metacell::testing::scratch_dir("converters_vtk_legacy") / name; }

auto& spit = metacell::testing::write_file;

double mesh_volume(const TetMesh& m) {
  double total = 0;
  for (const auto& t : m.tets) {
    const double v = metacell::signed_volume6(m.points[static_cast<std::size_t>(t[0])], m.points[static_cast<std::size_t>(t[1])],
                                              m.points[static_cast<std::size_t>(t[2])], m.points[static_cast<std::size_t>(t[3])]);
    EXPECT_GT(v, 0);
    total += v;
  }
  return total / 6;
}

Point centroid(const std::vector<Point>& pts) {
  Point c{0, 0, 0};
  for (const Point& p : pts)
    for (int k = 0; k < 3; ++k) c[static_cast<std::size_t>(k)] += p[static_cast<std::size_t>(k)] / static_cast<double>(pts.size());
  return c;
}

// Volume of a cell with planar faces by a different decomposition: cone from the cell centroid
// over each face fanned around the face centroid (faces given as outward or inward cycles; the
// absolute value of the sum is taken per cell).
double cell_volume_by_centroids(const std::vector<Point>& corner, const std::vector<std::vector<int>>& faces) {
  std::vector<Point> all(corner.begin(), corner.end());
  const Point center = centroid(all);
  double total = 0;
  for (const auto& face : faces) {
    std::vector<Point> fp;
    for (int v : face) fp.push_back(corner[static_cast<std::size_t>(v)]);
    const Point fc = centroid(fp);
    for (std::size_t q = 0; q < fp.size(); ++q) total += metacell::signed_volume6(center, fc, fp[q], fp[(q + 1) % fp.size()]);
  }
  return std::abs(total) / 6;
}

const std::vector<std::vector<int>> kHexFaces{{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1}, {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 4, 0}};
const std::vector<std::vector<int>> kWedgeFaces{{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}};
const std::vector<std::vector<int>> kPyramidFaces{{0, 1, 2, 3}, {0, 4, 1}, {1, 4, 2}, {2, 4, 3}, {3, 4, 0}};
const std::vector<std::vector<int>> kTetFaces{{0, 1, 2}, {0, 3, 1}, {1, 3, 2}, {2, 3, 0}};

double cells_volume(const CellMesh& m) {
  double total = 0;
  for (std::size_t c = 0; c < m.types.size(); ++c) {
    std::vector<Point> corner;
    for (auto k = m.offsets[c]; k < m.offsets[c + 1]; ++k) corner.push_back(m.points[static_cast<std::size_t>(m.connectivity[static_cast<std::size_t>(k)])]);
    switch (m.types[c]) {
      case metacell::kHexahedron: total += cell_volume_by_centroids(corner, kHexFaces); break;
      case metacell::kWedge: total += cell_volume_by_centroids(corner, kWedgeFaces); break;
      case metacell::kPyramid: total += cell_volume_by_centroids(corner, kPyramidFaces); break;
      case metacell::kTetra: total += cell_volume_by_centroids(corner, kTetFaces); break;
      default: break;
    }
  }
  return total;
}

TEST(VtkLegacy, BlowIsASurfaceMesh) {
  ConversionReport report;
  const CellMesh cells = metacell::read_cells({kData / "blow.vtk"}, {}, report);
  EXPECT_EQ(report.reader, "vtk-legacy");
  EXPECT_EQ(cells.points.size(), 687u);
  EXPECT_EQ(cells.types.size(), 1057u);
  // 10 thickness scalars + 10 displacement vectors exposed as _X/_Y/_Z/_Magnitude.
  EXPECT_EQ(cells.point_fields.size(), 10u + 10u * 4u);
  const TetMesh mesh = metacell::tetrahedralize(cells, report);
  EXPECT_TRUE(mesh.tets.empty());
  EXPECT_EQ(report.cells_skipped_by_type["triangle"], 928);
  EXPECT_EQ(report.cells_skipped_by_type["quad"], 129);
  ConversionReport convert_report;
  try {
    metacell::convert({kData / "blow.vtk"}, {}, convert_report);
    FAIL() << "a mesh without 3-D cells cannot be converted";
  } catch (const metacell::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("blow.vtk"), std::string::npos);
  }
}

// The tets of tetraMesh.vtk, parsed here from its text.
std::set<std::array<std::int64_t, 4>> tetra_mesh_cells(std::vector<Point>& points, std::vector<double>& scalars) {
  std::ifstream in(kData / "tetraMesh.vtk");
  std::string word;
  std::set<std::array<std::int64_t, 4>> tets;
  while (in >> word) {
    if (word == "POINTS") {
      std::size_t n;
      in >> n >> word;
      points.resize(n);
      for (auto& p : points) in >> p[0] >> p[1] >> p[2];
    } else if (word == "CELLS") {
      std::size_t n, size;
      in >> n >> size;
      for (std::size_t c = 0; c < n; ++c) {
        int k;
        std::array<std::int64_t, 4> t{};
        in >> k >> t[0] >> t[1] >> t[2] >> t[3];
        EXPECT_EQ(k, 4);
        std::sort(t.begin(), t.end());
        tets.insert(t);
      }
    } else if (word == "LOOKUP_TABLE") {
      in >> word;
      scalars.resize(points.size());
      for (double& s : scalars) in >> s;
    }
  }
  return tets;
}

TEST(VtkLegacy, TetraMeshKeepsItsTetsAndValues) {
  std::vector<Point> points;
  std::vector<double> scalars;
  const auto expected = tetra_mesh_cells(points, scalars);
  ASSERT_EQ(expected.size(), 160u);
  ConversionReport report;
  const TetMesh mesh = metacell::convert({kData / "tetraMesh.vtk"}, {}, report);
  ASSERT_EQ(mesh.fields.size(), 1u);
  EXPECT_EQ(mesh.fields[0].name, "scalars");
  // Map output points back to input points by coordinates (unused points may be dropped).
  std::map<Point, std::int64_t> input_index;
  for (std::size_t p = 0; p < points.size(); ++p) input_index.emplace(points[p], static_cast<std::int64_t>(p));
  std::set<std::array<std::int64_t, 4>> got;
  for (const auto& t : mesh.tets) {
    std::array<std::int64_t, 4> g{};
    for (std::size_t k = 0; k < 4; ++k) {
      const Point& p = mesh.points[static_cast<std::size_t>(t[k])];
      // The file stores float: compare through float rounding like the reader does.
      Point as_float{static_cast<double>(static_cast<float>(p[0])), static_cast<double>(static_cast<float>(p[1])),
                     static_cast<double>(static_cast<float>(p[2]))};
      auto it = std::find_if(input_index.begin(), input_index.end(), [&](const auto& e) {
        return static_cast<float>(e.first[0]) == as_float[0] && static_cast<float>(e.first[1]) == as_float[1] &&
               static_cast<float>(e.first[2]) == as_float[2];
      });
      ASSERT_NE(it, input_index.end());
      g[k] = it->second;
      EXPECT_EQ(mesh.fields[0].values[static_cast<std::size_t>(t[k])], scalars[static_cast<std::size_t>(it->second)]);
    }
    std::sort(g.begin(), g.end());
    got.insert(g);
  }
  EXPECT_EQ(got, expected);
  EXPECT_NO_THROW(metacell::check_conformity(mesh));
}

TEST(VtkLegacy, UGridExVolumeAndConformity) {
  ConversionReport report;
  const CellMesh cells = metacell::read_cells({kData / "uGridEx.vtk"}, {}, report);
  EXPECT_EQ(cells.types.size(), 12u);
  const double expected = cells_volume(cells);
  EXPECT_NEAR(expected, 2 + 2.0 / 6, 1e-12);  // 2 unit cubes and 2 corner tets
  ConversionReport convert_report;
  const TetMesh mesh = metacell::convert({kData / "uGridEx.vtk"}, {}, convert_report);
  EXPECT_NO_THROW(metacell::check_conformity(mesh));
  EXPECT_NEAR(mesh_volume(mesh), expected, 1e-12 * expected);
  EXPECT_EQ(convert_report.cells_in_by_type["hexahedron"], 2);
  EXPECT_EQ(convert_report.cells_in_by_type["tetra"], 2);
  std::int64_t skipped = 0;
  for (const auto& [name, count] : convert_report.cells_skipped_by_type) skipped += count;
  EXPECT_EQ(skipped, 8);
  // "scalars" plus "vectors" as components and magnitude.
  std::set<std::string> names;
  for (const auto& f : mesh.fields) names.insert(f.name);
  EXPECT_EQ(names, (std::set<std::string>{"scalars", "vectors_X", "vectors_Y", "vectors_Z", "vectors_Magnitude"}));
}

// ---- files written here: one mesh of every linear 3-D type, in ASCII, BINARY and version 5 ----

struct SmallMesh {
  std::vector<Point> points;
  std::vector<std::vector<std::int64_t>> cells;
  std::vector<int> types;
  std::vector<double> point_scalar, cell_scalar;
  std::vector<Point> vectors;
};

// A hex (0..7) with a wedge on top (4..7 + 8,9) and a pyramid and a tet beside it.
SmallMesh small_mesh() {
  SmallMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1},
              {0.5, 0, 1.7}, {0.5, 1, 1.7}, {1.8, 0.5, 0.5}, {2.0, 1.5, 1.0}};
  m.cells = {{0, 1, 2, 3, 4, 5, 6, 7}, {4, 5, 8, 7, 6, 9}, {1, 2, 6, 5, 10}, {2, 6, 10, 11}, {8, 9, 6}};
  m.types = {12, 13, 14, 10, 5};
  for (std::size_t p = 0; p < m.points.size(); ++p) {
    m.point_scalar.push_back(0.25 * static_cast<double>(p) - 1);
    m.vectors.push_back({static_cast<double>(p), 1.5, -0.5 * static_cast<double>(p)});
  }
  m.cell_scalar = {10, 20, 30, 40, 50};
  return m;
}

void put_be(std::string& out, std::uint64_t v, int bytes) {
  for (int b = bytes - 1; b >= 0; --b) out += static_cast<char>((v >> (8 * b)) & 0xff);
}
void put_float(std::string& out, double v) { put_be(out, std::bit_cast<std::uint32_t>(static_cast<float>(v)), 4); }
void put_double(std::string& out, double v) { put_be(out, std::bit_cast<std::uint64_t>(v), 8); }

std::string write_small(const SmallMesh& m, bool binary, bool version5) {
  std::ostringstream s;
  s.precision(17);
  s << "# vtk DataFile Version " << (version5 ? "5.1" : "3.0") << "\nsmall mesh\n" << (binary ? "BINARY" : "ASCII")
    << "\nDATASET UNSTRUCTURED_GRID\nPOINTS " << m.points.size() << " double\n";
  std::string out = s.str();
  auto text = [&](const auto&... parts) {
    std::ostringstream t;
    t.precision(17);
    (t << ... << parts);
    out += t.str();
  };
  if (binary) {
    for (const Point& p : m.points)
      for (double v : p) put_double(out, v);
    out += "\n";
  } else {
    for (const Point& p : m.points) text(p[0], " ", p[1], " ", p[2], "\n");
  }
  if (version5) text(binary ? "" : "", "METADATA\nINFORMATION 0\n\n");  // VTK 5.1 writes these; skipped
  std::size_t total = 0;
  for (const auto& c : m.cells) total += c.size();
  if (version5) {
    text("CELLS ", m.cells.size() + 1, " ", total, "\nOFFSETS vtktypeint64\n");
    std::vector<std::int64_t> offsets{0};
    for (const auto& c : m.cells) offsets.push_back(offsets.back() + static_cast<std::int64_t>(c.size()));
    for (auto o : offsets) binary ? put_be(out, static_cast<std::uint64_t>(o), 8) : text(o, "\n");
    text(binary ? "\n" : "", "CONNECTIVITY vtktypeint64\n");
    for (const auto& c : m.cells)
      for (auto v : c) binary ? put_be(out, static_cast<std::uint64_t>(v), 8) : text(v, "\n");
  } else {
    text("CELLS ", m.cells.size(), " ", total + m.cells.size(), "\n");
    for (const auto& c : m.cells) {
      binary ? put_be(out, c.size(), 4) : text(c.size());
      for (auto v : c) binary ? put_be(out, static_cast<std::uint64_t>(v), 4) : text(" ", v);
      if (!binary) text("\n");
    }
  }
  text(binary ? "\n" : "", "CELL_TYPES ", m.types.size(), "\n");
  for (int t : m.types) binary ? put_be(out, static_cast<std::uint64_t>(t), 4) : text(t, "\n");
  text(binary ? "\n" : "", "CELL_DATA ", m.cell_scalar.size(), "\nSCALARS pressure%20cell float 1\nLOOKUP_TABLE default\n");
  for (double v : m.cell_scalar) binary ? put_float(out, v) : text(v, "\n");
  text(binary ? "\n" : "", "POINT_DATA ", m.points.size(), "\nSCALARS temperature double\nLOOKUP_TABLE default\n");
  for (double v : m.point_scalar) binary ? put_double(out, v) : text(v, "\n");
  text(binary ? "\n" : "", "VECTORS velocity double\n");
  for (const Point& p : m.vectors)
    for (double v : p) binary ? put_double(out, v) : text(v, " ");
  text("\nFIELD extra 1\nid 1 ", m.points.size(), " int\n");
  for (std::size_t p = 0; p < m.points.size(); ++p) binary ? put_be(out, 100 + p, 4) : text(100 + p, " ");
  text("\n");
  return out;
}

bool same_mesh(const TetMesh& a, const TetMesh& b) {
  if (a.points != b.points || a.tets != b.tets || a.fields.size() != b.fields.size()) return false;
  for (std::size_t f = 0; f < a.fields.size(); ++f)
    if (a.fields[f].name != b.fields[f].name || a.fields[f].values != b.fields[f].values) return false;
  return true;
}

TEST(VtkLegacy, AsciiBinaryAndVersion5GiveTheSameMesh) {
  const SmallMesh m = small_mesh();
  std::vector<TetMesh> meshes;
  for (bool binary : {false, true})
    for (bool v5 : {false, true}) {
      const fs::path file = scratch(std::string("small-") + (binary ? "binary" : "ascii") + (v5 ? "-v5" : "") + ".vtk");
      spit(file, write_small(m, binary, v5));
      ConvertOptions options;
      options.fields = {"temperature", "pressure cell", "velocity_Magnitude", "id"};
      ConversionReport report;
      meshes.push_back(metacell::convert({file}, options, report));
      EXPECT_EQ(report.cells_in_by_type["hexahedron"], 1);
      EXPECT_EQ(report.cells_in_by_type["wedge"], 1);
      EXPECT_EQ(report.cells_in_by_type["pyramid"], 1);
      EXPECT_EQ(report.cells_skipped_by_type["triangle"], 1);
      EXPECT_EQ(report.tets_out, 6 + 3 + 2 + 1);
    }
  for (std::size_t k = 1; k < meshes.size(); ++k) EXPECT_TRUE(same_mesh(meshes[0], meshes[k])) << k;
  const TetMesh& mesh = meshes[0];
  EXPECT_NO_THROW(metacell::check_conformity(mesh));
  // Volume: the cells' own volumes computed by centroid fans.
  CellMesh cells;
  cells.points = m.points;
  cells.offsets = {0};
  for (std::size_t c = 0; c < m.cells.size(); ++c) {
    cells.types.push_back(static_cast<std::uint8_t>(m.types[c]));
    cells.connectivity.insert(cells.connectivity.end(), m.cells[c].begin(), m.cells[c].end());
    cells.offsets.push_back(static_cast<std::int64_t>(cells.connectivity.size()));
  }
  EXPECT_NEAR(mesh_volume(mesh), cells_volume(cells), 1e-12);
  ASSERT_EQ(mesh.fields.size(), 4u);
  EXPECT_EQ(mesh.fields[0].name, "temperature");
  EXPECT_EQ(mesh.fields[1].name, "pressure cell");
  EXPECT_EQ(mesh.points.size(), m.points.size());  // every point is used, order kept
  for (std::size_t p = 0; p < m.points.size(); ++p) {
    EXPECT_EQ(mesh.fields[0].values[p], m.point_scalar[p]);
    EXPECT_DOUBLE_EQ(mesh.fields[2].values[p], std::hypot(m.vectors[p][0], m.vectors[p][1], m.vectors[p][2]));
    EXPECT_EQ(mesh.fields[3].values[p], 100.0 + static_cast<double>(p));
  }
  // Point 0 only touches the hexahedron: its cell value is exactly the hex's.
  EXPECT_DOUBLE_EQ(mesh.fields[1].values[0], 10);
  // Point 11 only touches the tet.
  EXPECT_DOUBLE_EQ(mesh.fields[1].values[11], 40);
}

TEST(VtkLegacy, StructuredPointsAndRectilinear) {
  const std::string sp =
      "# vtk DataFile Version 2.0\nimage\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 3 5\nSPACING 0.5 2 1\n"
      "ORIGIN 1 -1 0\nPOINT_DATA 60\nSCALARS s float\nLOOKUP_TABLE default\n";
  std::string body;
  for (int p = 0; p < 60; ++p) body += std::to_string(p) + "\n";
  const fs::path sp_file = scratch("points.vtk");
  spit(sp_file, sp + body);
  ConversionReport report;
  const TetMesh mesh = metacell::convert({sp_file}, {}, report);
  EXPECT_EQ(report.tets_out, 5 * 3 * 2 * 4);
  EXPECT_NEAR(mesh_volume(mesh), 1.5 * 4 * 4, 1e-12);
  EXPECT_NO_THROW(metacell::check_conformity(mesh));
  // Point (i,j,k) = (1,2,3) is at origin + spacing * ijk and keeps its value.
  bool found = false;
  for (std::size_t p = 0; p < mesh.points.size(); ++p)
    if (mesh.points[p] == Point{1.5, 3, 3}) {
      found = true;
      EXPECT_EQ(mesh.fields[0].values[p], 1 + 4 * (2 + 3 * 3));
    }
  EXPECT_TRUE(found);

  std::string rg = "# vtk DataFile Version 3.0\nrect\nBINARY\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 4 2\nX_COORDINATES 3 double\n";
  for (double x : {0.0, 1.0, 3.0}) put_double(rg, x);
  rg += "\nY_COORDINATES 4 float\n";
  for (double y : {0.0, 0.5, 1.0, 2.0}) put_float(rg, y);
  rg += "\nZ_COORDINATES 2 int\n";
  for (int z : {-1, 1}) put_be(rg, static_cast<std::uint64_t>(static_cast<std::uint32_t>(z)), 4);
  rg += "\nCELL_DATA 6\nSCALARS c double\nLOOKUP_TABLE default\n";
  for (int c = 0; c < 6; ++c) put_double(rg, c);
  rg += "\n";
  const fs::path rg_file = scratch("rect.vtk");
  spit(rg_file, rg);
  ConversionReport rg_report;
  ConvertOptions options;
  options.fields = {"c"};
  const TetMesh rect = metacell::convert({rg_file}, options, rg_report);
  EXPECT_EQ(rg_report.tets_out, 5 * 2 * 3 * 1);
  EXPECT_NEAR(mesh_volume(rect), 3 * 2 * 2, 1e-12);
  ASSERT_EQ(rect.fields.size(), 1u);
  // Corner (0,0,-1) only touches cell 0; corner (3,2,1) only cell 5.
  for (std::size_t p = 0; p < rect.points.size(); ++p) {
    if (rect.points[p] == Point{0, 0, -1}) {
      EXPECT_DOUBLE_EQ(rect.fields[0].values[p], 0);
    }
    if (rect.points[p] == Point{3, 2, 1}) {
      EXPECT_DOUBLE_EQ(rect.fields[0].values[p], 5);
    }
  }
}

}  // namespace
