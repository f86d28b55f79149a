// Plot3D reader: the NASA datasets' published counts, layout variants written here, IBlank.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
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

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch(const std::string& name) { return metacell::testing::scratch_dir("converters_plot3d") / name; }

auto& slurp = metacell::testing::read_file;

auto& spit = metacell::testing::write_file;

// ---- an independent reader of the NASA files' known layout: big-endian, whole, no markers ----
std::int32_t be_int(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(k)]);
  return static_cast<std::int32_t>(v);
}
float be_float(const std::string& b, std::size_t at) { return std::bit_cast<float>(static_cast<std::uint32_t>(be_int(b, at))); }

struct RawGrid {
  int ni = 0, nj = 0, nk = 0;
  std::vector<float> x, y, z;
  std::vector<std::int32_t> iblank;
  std::size_t n() const { return static_cast<std::size_t>(ni) * static_cast<std::size_t>(nj) * static_cast<std::size_t>(nk); }
};

RawGrid raw_grid(const fs::path& file, bool iblank) {
  const std::string b = slurp(file);
  RawGrid g{be_int(b, 0), be_int(b, 4), be_int(b, 8), {}, {}, {}, {}};
  const std::size_t n = g.n();
  for (std::size_t p = 0; p < n; ++p) {
    g.x.push_back(be_float(b, 12 + 4 * p));
    g.y.push_back(be_float(b, 12 + 4 * (n + p)));
    g.z.push_back(be_float(b, 12 + 4 * (2 * n + p)));
    if (iblank) g.iblank.push_back(be_int(b, 12 + 12 * n + 4 * p));
  }
  return g;
}

// Sum of |volume| of the alternating 5-tet split, written from its definition: the central tet
// joins the 4 corners of even global parity (i+j+k), each corner tet one odd corner and its 3
// edge neighbours.
double five_tet_volume(const RawGrid& g) {
  auto at = [&](int i, int j, int k) {
    const std::size_t p = static_cast<std::size_t>(i + g.ni * (j + g.nj * k));
    return std::array<double, 3>{g.x[p], g.y[p], g.z[p]};
  };
  double total = 0;
  for (int k = 0; k + 1 < g.nk; ++k)
    for (int j = 0; j + 1 < g.nj; ++j)
      for (int i = 0; i + 1 < g.ni; ++i) {
        std::vector<std::array<int, 3>> even, odd;
        for (int c = 0; c < 8; ++c) {
          const std::array<int, 3> d{c & 1, (c >> 1) & 1, (c >> 2) & 1};
          ((i + j + k + d[0] + d[1] + d[2]) % 2 == 0 ? even : odd).push_back(d);
        }
        auto P = [&](const std::array<int, 3>& d) { return at(i + d[0], j + d[1], k + d[2]); };
        total += std::abs(metacell::signed_volume6(P(even[0]), P(even[1]), P(even[2]), P(even[3])));
        for (const auto& o : odd) {
          std::vector<std::array<double, 3>> tet{P(o)};
          for (const auto& e : even)
            if (std::abs(e[0] - o[0]) + std::abs(e[1] - o[1]) + std::abs(e[2] - o[2]) == 1) tet.push_back(P(e));
          EXPECT_EQ(tet.size(), 4u);
          total += std::abs(metacell::signed_volume6(tet[0], tet[1], tet[2], tet[3]));
        }
      }
  return total / 6;
}

double mesh_volume(const TetMesh& m) {
  double total = 0;
  for (const auto& t : m.tets) {
    const double v = metacell::signed_volume6(m.points[static_cast<std::size_t>(t[0])], m.points[static_cast<std::size_t>(t[1])],
                                              m.points[static_cast<std::size_t>(t[2])], m.points[static_cast<std::size_t>(t[3])]);
    EXPECT_GE(v, 0);
    total += v;
  }
  return total / 6;
}

const metacell::PointField& field(const CellMesh& m, const std::string& name) {
  for (const auto& f : m.point_fields)
    if (f.name == name) return f;
  throw std::runtime_error("no field " + name);
}

TEST(Plot3D, BluntFinMatchesPublishedCounts) {
  ConversionReport report;
  const TetMesh mesh = metacell::convert({kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"}, {}, report);
  EXPECT_EQ(report.reader, "plot3d");
  EXPECT_EQ(report.points_in, 40960);
  EXPECT_EQ(report.cells_in, 39 * 31 * 31);
  EXPECT_EQ(report.tets_out, 187395);
  EXPECT_EQ(report.merged_points, 39);
  EXPECT_EQ(report.points_out, 40921);
  EXPECT_EQ(static_cast<std::int64_t>(mesh.points.size()), 40921);
  EXPECT_EQ(report.degenerate_tets, 77);
  // The 77 are the tets that collapse onto the 39 coincident point pairs.
  EXPECT_EQ(report.degenerate_tets_removed, 77);
  EXPECT_EQ(static_cast<std::int64_t>(mesh.tets.size()), 187395 - 77);
  EXPECT_NO_THROW(metacell::check_conformity(mesh));

  const RawGrid grid = raw_grid(kData / "bluntfinxyz.bin", false);
  const double expected = five_tet_volume(grid);
  EXPECT_NEAR(mesh_volume(mesh), expected, 1e-12 * expected);
  EXPECT_GT(expected, 0);

  std::vector<std::string> names;
  for (const auto& f : mesh.fields) names.push_back(f.name);
  for (const char* wanted : {"Density", "Pressure", "MachNumber", "VelocityMagnitude", "StagnationEnergy", "MomentumX"})
    EXPECT_NE(std::find(names.begin(), names.end(), wanted), names.end()) << wanted;
}

TEST(Plot3D, DerivedPressureMatchesHandComputation) {
  ConversionReport report;
  const CellMesh cells = metacell::read_cells({kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"}, {}, report);
  const std::string q = slurp(kData / "bluntfinq.bin");
  const std::size_t n = 40960;
  ASSERT_EQ(be_int(q, 0) * be_int(q, 4) * be_int(q, 8), static_cast<int>(n));
  for (std::size_t p : {std::size_t{0}, std::size_t{1234}, std::size_t{20000}, n - 1}) {
    auto Q = [&](std::size_t k) { return static_cast<double>(be_float(q, 28 + 4 * (k * n + p))); };
    const double rho = Q(0), mx = Q(1), my = Q(2), mz = Q(3), e = Q(4);
    const double pressure = 0.4 * (e - 0.5 * (mx * mx + my * my + mz * mz) / rho);
    EXPECT_NEAR(field(cells, "Pressure").values[p], pressure, 1e-12 * std::abs(pressure)) << p;
    EXPECT_DOUBLE_EQ(field(cells, "Density").values[p], rho);
    const double speed = std::sqrt(mx * mx + my * my + mz * mz) / rho;
    EXPECT_NEAR(field(cells, "MachNumber").values[p], speed / std::sqrt(1.4 * pressure / rho), 1e-12);
  }
}

TEST(Plot3D, LoxPostWithIBlank) {
  ConvertOptions options;
  options.fields = {"Pressure"};
  ConversionReport report;
  const TetMesh mesh = metacell::convert({kData / "postxyz.bin", kData / "postq.bin"}, options, report);
  EXPECT_EQ(report.points_in, 109744);
  EXPECT_EQ(report.cells_in, 102675);
  EXPECT_EQ(report.cells_dropped_blanked, 0);
  EXPECT_EQ(report.tets_out, 513375);
  EXPECT_EQ(report.points_out, 108300);
  ASSERT_EQ(mesh.fields.size(), 1u);
  EXPECT_EQ(mesh.fields[0].name, "Pressure");
  EXPECT_EQ(report.field, "Pressure");
  EXPECT_NO_THROW(metacell::check_conformity(mesh));

  ConversionReport read_report;
  const CellMesh cells = metacell::read_cells({kData / "postxyz.bin", kData / "postq.bin"}, {}, read_report);
  ASSERT_EQ(cells.blocks.size(), 1u);
  std::map<int, int> histogram;
  for (int v : cells.blocks[0].iblank) ++histogram[v];
  EXPECT_EQ(histogram.size(), 2u);
  EXPECT_EQ(histogram[-1], 4332);
  EXPECT_EQ(histogram[1], 109744 - 4332);
  // Matches an independent reading of the IBlank array.
  const RawGrid raw = raw_grid(kData / "postxyz.bin", true);
  EXPECT_EQ(raw.iblank, cells.blocks[0].iblank);
}

// ---- small files written here ----

struct Writer {
  bool big = true, fortran = false, dbl = false;
  std::string bytes;
  void raw_int(std::int32_t v) {
    for (int k = 0; k < 4; ++k) {
      const int shift = big ? 24 - 8 * k : 8 * k;
      bytes += static_cast<char>((static_cast<std::uint32_t>(v) >> shift) & 0xff);
    }
  }
  void raw_real(double v) {
    if (!dbl) return raw_int(static_cast<std::int32_t>(std::bit_cast<std::uint32_t>(static_cast<float>(v))));
    const auto u = std::bit_cast<std::uint64_t>(v);
    if (big) {
      raw_int(static_cast<std::int32_t>(u >> 32));
      raw_int(static_cast<std::int32_t>(u & 0xffffffffu));
    } else {
      raw_int(static_cast<std::int32_t>(u & 0xffffffffu));
      raw_int(static_cast<std::int32_t>(u >> 32));
    }
  }
  std::size_t mark = 0;
  void begin(std::size_t length) {
    if (fortran) raw_int(static_cast<std::int32_t>(length));
  }
  void end(std::size_t length) { begin(length); }
};

// Writes the grid (+ optional q) of a CellMesh read from the NASA files in a chosen layout.
std::string write_grid(const CellMesh& m, const Writer& layout, bool multiblock, const std::vector<std::int32_t>* iblank = nullptr) {
  Writer w = layout;
  const auto& d = m.blocks[0].dims;
  const std::size_t n = m.points.size();
  const std::size_t s = w.dbl ? 8 : 4;
  if (multiblock) {
    w.begin(4), w.raw_int(1), w.end(4);
  }
  w.begin(12);
  for (auto v : d) w.raw_int(static_cast<std::int32_t>(v));
  w.end(12);
  const std::size_t record = n * 3 * s + (iblank ? 4 * n : 0);
  w.begin(record);
  for (int k = 0; k < 3; ++k)
    for (std::size_t p = 0; p < n; ++p) w.raw_real(m.points[p][static_cast<std::size_t>(k)]);
  if (iblank)
    for (auto v : *iblank) w.raw_int(v);
  w.end(record);
  return w.bytes;
}

std::string write_q(const CellMesh& m, const Writer& layout, bool multiblock) {
  Writer w = layout;
  const auto& d = m.blocks[0].dims;
  const std::size_t n = m.points.size();
  const std::size_t s = w.dbl ? 8 : 4;
  if (multiblock) {
    w.begin(4), w.raw_int(1), w.end(4);
  }
  w.begin(12);
  for (auto v : d) w.raw_int(static_cast<std::int32_t>(v));
  w.end(12);
  w.begin(4 * s);
  for (double c : {2.95, 0.0, 2.1e6, 1.3911}) w.raw_real(c);
  w.end(4 * s);
  w.begin(5 * n * s);
  for (const char* name : {"Density", "MomentumX", "MomentumY", "MomentumZ", "StagnationEnergy"})
    for (double v : field(m, name).values) w.raw_real(v);
  w.end(5 * n * s);
  return w.bytes;
}

std::string ascii_grid_and_q(const CellMesh& m, std::string& q_text) {
  std::ostringstream g, q;
  // 17 digits: the decimal text round-trips to exactly the float-valued doubles read from binary.
  g.precision(17);
  q.precision(17);
  const auto& d = m.blocks[0].dims;
  g << d[0] << ' ' << d[1] << ' ' << d[2] << '\n';
  for (int k = 0; k < 3; ++k) {
    for (std::size_t p = 0; p < m.points.size(); ++p) g << m.points[p][static_cast<std::size_t>(k)] << (p % 6 == 5 ? '\n' : ' ');
    g << '\n';
  }
  q << d[0] << ' ' << d[1] << ' ' << d[2] << "\n2.95 0 2.1e6 1.3911\n";
  for (const char* name : {"Density", "MomentumX", "MomentumY", "MomentumZ", "StagnationEnergy"}) {
    for (double v : field(m, name).values) q << v << '\n';
  }
  q_text = q.str();
  return g.str();
}

void expect_same(const CellMesh& a, const CellMesh& b, const std::string& what) {
  ASSERT_EQ(a.points.size(), b.points.size()) << what;
  EXPECT_TRUE(a.points == b.points) << what;
  ASSERT_EQ(a.blocks.size(), b.blocks.size()) << what;
  EXPECT_EQ(a.blocks[0].dims, b.blocks[0].dims) << what;
  ASSERT_EQ(a.point_fields.size(), b.point_fields.size()) << what;
  for (std::size_t f = 0; f < a.point_fields.size(); ++f) {
    EXPECT_EQ(a.point_fields[f].name, b.point_fields[f].name) << what;
    EXPECT_TRUE(a.point_fields[f].values == b.point_fields[f].values) << what << " " << a.point_fields[f].name;
  }
}

TEST(Plot3D, LayoutVariantsReadIdentically) {
  ConversionReport report;
  const std::vector<fs::path> original{kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"};
  const CellMesh reference = metacell::read_cells(original, {}, report);
  struct Variant {
    std::string name;
    Writer layout;
    bool multiblock;
  };
  const std::vector<Variant> variants{
      {"little", Writer{false, false, false, {}, 0}, false},  {"fortran-big", Writer{true, true, false, {}, 0}, false},
      {"fortran-little-multi", Writer{false, true, false, {}, 0}, true}, {"double", Writer{true, false, true, {}, 0}, false},
      {"double-fortran-little", Writer{false, true, true, {}, 0}, false}, {"multi", Writer{true, false, false, {}, 0}, true}};
  for (const Variant& v : variants) {
    const fs::path g = scratch("bluntfin-" + v.name + ".x"), q = scratch("bluntfin-" + v.name + ".q");
    spit(g, write_grid(reference, v.layout, v.multiblock));
    spit(q, write_q(reference, v.layout, v.multiblock));
    ConversionReport r;
    const CellMesh read = metacell::read_cells({g, q}, {}, r);
    expect_same(reference, read, v.name);
    EXPECT_EQ(read.points_were_float64, v.layout.dbl) << v.name;
  }
  std::string q_text;
  const fs::path g = scratch("bluntfin-ascii.xyz"), q = scratch("bluntfin-ascii.q");
  spit(g, ascii_grid_and_q(reference, q_text));
  spit(q, q_text);
  ConversionReport r;
  expect_same(reference, metacell::read_cells({g, q}, {}, r), "ascii");
  // A lone ASCII .xyz that is a Plot3D grid is not mistaken for scattered points.
  ConversionReport r2;
  EXPECT_EQ(metacell::read_cells({g}, {}, r2).points.size(), reference.points.size());
  EXPECT_EQ(r2.reader, "plot3d");

  // Forcing a wrong precision fails with a message naming the file.
  ConvertOptions forced;
  forced.plot3d_precision = "double";
  ConversionReport r3;
  try {
    metacell::read_cells(original, forced, r3);
    FAIL() << "forced double precision should not fit a single-precision file";
  } catch (const metacell::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bluntfinxyz.bin"), std::string::npos);
  }
}

// A 5x4x3 grid with IBlank: a blanked interior point drops the 8 cells around it, a blanked
// corner 1 cell, negative values keep theirs.
TEST(Plot3D, IBlankZeroDropsTouchingCells) {
  CellMesh m;
  m.blocks.push_back({{5, 4, 3}, 0, {}});
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 5; ++i) m.points.push_back({i * 1.0, j * 2.0, k * 0.5});
  std::vector<std::int32_t> iblank(60, 1);
  iblank[static_cast<std::size_t>(2 + 5 * (1 + 4 * 1))] = 0;  // interior (2,1,1)
  iblank[0] = 0;                                               // corner (0,0,0)
  iblank[59] = -1;                                             // fringe corner: kept
  for (bool dbl : {false, true}) {
    const fs::path g = scratch(std::string("blanked") + (dbl ? "-double" : "") + ".g");
    spit(g, write_grid(m, Writer{true, false, dbl, {}, 0}, false, &iblank));
    ConversionReport report;
    const TetMesh mesh = metacell::convert({g}, {}, report);
    EXPECT_EQ(report.cells_in, 4 * 3 * 2);
    EXPECT_EQ(report.cells_dropped_blanked, 8 + 1);
    EXPECT_EQ(report.tets_out, 5 * (24 - 9));
    // Points no kept cell uses are gone (counted here from the cells that remain).
    std::set<int> used;
    for (int k = 0; k + 1 < 3; ++k)
      for (int j = 0; j + 1 < 4; ++j)
        for (int i = 0; i + 1 < 5; ++i) {
          std::vector<int> corners;
          for (int c = 0; c < 8; ++c) corners.push_back((i + (c & 1)) + 5 * ((j + ((c >> 1) & 1)) + 4 * (k + ((c >> 2) & 1))));
          if (std::none_of(corners.begin(), corners.end(), [&](int p) { return iblank[static_cast<std::size_t>(p)] == 0; }))
            used.insert(corners.begin(), corners.end());
        }
    EXPECT_EQ(report.points_out, static_cast<std::int64_t>(used.size()));
    EXPECT_LT(used.size(), 58u);
    EXPECT_NEAR(mesh_volume(mesh), (24 - 9) * 1.0 * 2.0 * 0.5, 1e-12);
    EXPECT_TRUE(mesh.fields.empty());
  }
}

TEST(Plot3D, TwoBlocksMergeAlongTheirSharedFace) {
  // Two 3x3x3 unit blocks side by side; the shared face's 9 points merge.
  Writer w{false, true, true, {}, 0};
  w.begin(4), w.raw_int(2), w.end(4);
  w.begin(24);
  for (int b = 0; b < 2; ++b)
    for (int d = 0; d < 3; ++d) w.raw_int(3);
  w.end(24);
  for (int b = 0; b < 2; ++b) {
    w.begin(27 * 3 * 8);
    for (int axis = 0; axis < 3; ++axis)
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j)
          for (int i = 0; i < 3; ++i) w.raw_real(axis == 0 ? i + 2 * b : axis == 1 ? j : k);
    w.end(27 * 3 * 8);
  }
  const fs::path g = scratch("two-blocks.x");
  spit(g, w.bytes);
  ConversionReport report;
  const TetMesh mesh = metacell::convert({g}, {}, report);
  EXPECT_EQ(report.cells_in, 16);
  EXPECT_EQ(report.tets_out, 80);
  EXPECT_EQ(report.merged_points, 9);
  EXPECT_EQ(report.points_out, 45);
  EXPECT_NEAR(mesh_volume(mesh), 4 * 2 * 2, 1e-12);
}

TEST(Plot3D, ListFieldsMarksDerivedOnes) {
  const auto fields = metacell::list_fields({kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"});
  std::map<std::string, std::string> association;
  for (const auto& f : fields) association[f.name] = f.association;
  EXPECT_EQ(association["Density"], "point");
  EXPECT_EQ(association["Pressure"], "derived");
  EXPECT_EQ(association["MachNumber"], "derived");
}

}  // namespace

namespace {

TEST(Plot3D, AsciiMultiBlockWithIBlank) {
  // Two 2x2x2 unit cubes, the second blanked at one corner (dropping its only cell).
  std::ostringstream s;
  s << "2\n2 2 2\n2 2 2\n";
  for (int b = 0; b < 2; ++b) {
    for (int axis = 0; axis < 3; ++axis)
      for (int p = 0; p < 8; ++p) s << ((p >> axis) & 1) + (axis == 0 ? 3 * b : 0) << (p == 7 ? "\n" : " ");
    for (int p = 0; p < 8; ++p) s << (b == 1 && p == 3 ? 0 : (p == 5 ? -1 : 1)) << ' ';
    s << '\n';
  }
  const fs::path g = scratch("ascii-multi.xyz");
  spit(g, s.str());
  ConversionReport report;
  const CellMesh cells = metacell::read_cells({g}, {}, report);
  ASSERT_EQ(cells.blocks.size(), 2u);
  EXPECT_EQ(cells.blocks[1].point_offset, 8);
  EXPECT_EQ(cells.blocks[1].iblank[3], 0);
  EXPECT_EQ(cells.blocks[0].iblank[5], -1);
  ConversionReport convert_report;
  const TetMesh mesh = metacell::convert({g}, {}, convert_report);
  EXPECT_EQ(convert_report.cells_dropped_blanked, 1);
  EXPECT_EQ(mesh.tets.size(), 5u);
  EXPECT_NEAR(mesh_volume(mesh), 1.0, 1e-12);
}

}  // namespace
