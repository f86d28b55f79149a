// converters_streamed_test.cpp — convert_streamed() against convert(): for every input a streaming
// reader handles (Plot3D whole and multi-block with IBlank, VTK legacy ASCII/BINARY/5.x and
// structured, Gmsh 2.2/4.1 ASCII/binary, TetGen) the streamed tets, once the points no tet uses are
// dropped, are convert()'s tets in the same order, with the same points, fields and report counts.
// Bad cells met while the cells are read again give convert()'s own error.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "metacell/converters.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::CellMesh;
using metacell::ConversionReport;
using metacell::ConvertOptions;
using metacell::TetMesh;
using Point = std::array<double, 3>;
using Tet = std::array<std::int64_t, 4>;

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch(const std::string& name) { return metacell::testing::scratch_dir("converters_streamed") / name; }

struct Streamed {
  std::optional<TetMesh> mesh;  // points and fields as convert_streamed() returned them, tets from the sink
  ConversionReport report;
  std::size_t batches = 0;
};

Streamed run_streamed(const std::vector<fs::path>& inputs, const ConvertOptions& options = {}) {
  Streamed s;
  std::vector<Tet> tets;
  s.mesh = metacell::convert_streamed(inputs, options, s.report, [&](metacell::TetBatch batch) {
    tets.insert(tets.end(), batch.begin(), batch.end());
    ++s.batches;
  });
  if (s.mesh) s.mesh->tets = std::move(tets);
  return s;
}

// Drops the points no tet uses, keeping the others' order (what convert() does after merging).
TetMesh compacted(TetMesh mesh) {
  std::vector<std::int64_t> index(mesh.points.size(), -1);
  for (const Tet& t : mesh.tets)
    for (std::int64_t v : t) index[static_cast<std::size_t>(v)] = 0;
  std::int64_t next = 0;
  for (auto& i : index)
    if (i == 0) i = next++;
  TetMesh out;
  for (std::size_t p = 0; p < index.size(); ++p)
    if (index[p] >= 0) out.points.push_back(mesh.points[p]);
  for (const auto& field : mesh.fields) {
    metacell::PointField kept = field;
    kept.values.clear();
    for (std::size_t p = 0; p < index.size(); ++p)
      if (index[p] >= 0) kept.values.push_back(field.values[p]);
    out.fields.push_back(std::move(kept));
  }
  for (Tet t : mesh.tets) {
    for (auto& v : t) v = index[static_cast<std::size_t>(v)];
    out.tets.push_back(t);
  }
  return out;
}

// Streams `inputs` and converts them in memory; everything must agree. Returns the streamed report.
ConversionReport expect_same_as_convert(const std::vector<fs::path>& inputs, const ConvertOptions& options = {}) {
  SCOPED_TRACE(inputs.front().filename().string());
  ConversionReport expected;
  const TetMesh reference = metacell::convert(inputs, options, expected);
  Streamed streamed = run_streamed(inputs, options);
  if (!streamed.mesh) {
    ADD_FAILURE() << "convert_streamed fell back to convert()";
    return {};
  }
  const ConversionReport& got = streamed.report;
  const TetMesh mesh = compacted(*streamed.mesh);
  EXPECT_EQ(mesh.points.size(), reference.points.size());
  EXPECT_TRUE(mesh.points == reference.points);
  EXPECT_EQ(mesh.tets.size(), reference.tets.size());
  EXPECT_TRUE(mesh.tets == reference.tets) << "tets differ (or their order)";
  EXPECT_EQ(mesh.fields.size(), reference.fields.size());
  for (std::size_t f = 0; f < std::min(mesh.fields.size(), reference.fields.size()); ++f) {
    EXPECT_EQ(mesh.fields[f].name, reference.fields[f].name);
    EXPECT_TRUE(mesh.fields[f].values == reference.fields[f].values) << mesh.fields[f].name;
    EXPECT_EQ(mesh.fields[f].was_float64, reference.fields[f].was_float64);
  }
  EXPECT_EQ(got.reader, expected.reader);
  EXPECT_EQ(got.points_in, expected.points_in);
  EXPECT_EQ(got.cells_in, expected.cells_in);
  EXPECT_EQ(got.cells_in_by_type, expected.cells_in_by_type);
  EXPECT_EQ(got.cells_skipped_by_type, expected.cells_skipped_by_type);
  EXPECT_EQ(got.cells_dropped_blanked, expected.cells_dropped_blanked);
  EXPECT_EQ(got.merged_points, expected.merged_points);
  EXPECT_EQ(got.tets_out, expected.tets_out);
  EXPECT_EQ(got.tets_final, expected.tets_final);
  EXPECT_EQ(got.points_out, expected.points_out);
  EXPECT_EQ(got.degenerate_tets, expected.degenerate_tets);
  EXPECT_EQ(got.degenerate_tets_removed, expected.degenerate_tets_removed);
  EXPECT_EQ(got.inverted_tets, expected.inverted_tets);
  EXPECT_EQ(got.nonconvex_cells, expected.nonconvex_cells);
  EXPECT_EQ(got.nonstarshaped_cells, expected.nonstarshaped_cells);
  EXPECT_EQ(got.kernel_steiner_cells, expected.kernel_steiner_cells);
  EXPECT_EQ(got.field, expected.field);
  EXPECT_EQ(got.field_min, expected.field_min);
  EXPECT_EQ(got.field_max, expected.field_max);
  // The same notes, then the one saying the cells streamed.
  EXPECT_EQ(got.notes.size(), expected.notes.size() + 1);
  if (got.notes.size() == expected.notes.size() + 1) {
    EXPECT_TRUE(std::equal(expected.notes.begin(), expected.notes.end(), got.notes.begin()));
    EXPECT_NE(got.notes.back().find("streamed"), std::string::npos) << got.notes.back();
  }
  EXPECT_GT(streamed.batches, 0u);
  return got;
}

// ---- writers of the streamed formats, from a mesh read by convert()'s readers ----

CellMesh read(const fs::path& file) {
  ConversionReport report;
  return metacell::read_cells({file}, {}, report);
}

template <class T>
std::string big_endian(T value) {
  std::string bytes(sizeof(T), '\0');
  std::memcpy(bytes.data(), &value, sizeof(T));
  std::reverse(bytes.begin(), bytes.end());
  return bytes;
}

template <class T>
std::string little_endian(T value) {
  std::string bytes(sizeof(T), '\0');
  std::memcpy(bytes.data(), &value, sizeof(T));
  return bytes;
}

// VTK legacy UNSTRUCTURED_GRID: version 3 cell lists or version 5.1 OFFSETS/CONNECTIVITY, ASCII or
// BINARY, with the mesh's first point field.
std::string write_legacy(const CellMesh& m, bool binary, bool version5) {
  std::ostringstream out;
  out.precision(17);
  out << "# vtk DataFile Version " << (version5 ? "5.1" : "3.0") << "\nwritten by converters_streamed_test\n"
      << (binary ? "BINARY" : "ASCII") << "\nDATASET UNSTRUCTURED_GRID\nPOINTS " << m.points.size() << " double\n";
  auto values = [&](const auto& list, auto as) {
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (binary) out << big_endian(static_cast<decltype(as)>(list[i]));
      else out << static_cast<decltype(as)>(list[i]) << (i + 1 == list.size() ? "\n" : " ");
    }
    if (binary) out << "\n";
  };
  std::vector<double> xyz;
  for (const Point& p : m.points) xyz.insert(xyz.end(), p.begin(), p.end());
  values(xyz, 0.0);
  const std::size_t cells = m.types.size();
  if (version5) {
    out << "CELLS " << cells + 1 << ' ' << m.connectivity.size() << "\nOFFSETS vtktypeint64\n";
    values(m.offsets, std::int64_t{});
    out << "CONNECTIVITY vtktypeint64\n";
    values(m.connectivity, std::int64_t{});
  } else {
    std::vector<std::int64_t> list;
    for (std::size_t c = 0; c < cells; ++c) {
      list.push_back(m.offsets[c + 1] - m.offsets[c]);
      list.insert(list.end(), m.connectivity.begin() + m.offsets[c], m.connectivity.begin() + m.offsets[c + 1]);
    }
    out << "CELLS " << cells << ' ' << list.size() << "\n";
    values(list, std::int32_t{});
  }
  out << "CELL_TYPES " << cells << "\n";
  values(m.types, std::int32_t{});
  if (!m.point_fields.empty()) {
    out << "POINT_DATA " << m.points.size() << "\nSCALARS " << m.point_fields[0].name << " double 1\nLOOKUP_TABLE default\n";
    values(m.point_fields[0].values, 0.0);
  }
  return out.str();
}

int gmsh_type(std::uint8_t vtk) {
  switch (vtk) {
    case 1: return 15;
    case 3: return 1;
    case 5: return 2;
    case 9: return 3;
    case 10: return 4;
    case 12: return 5;
    case 13: return 6;
    case 14: return 7;
    default: return 0;
  }
}

int gmsh_dimension(std::uint8_t vtk) { return vtk == 1 ? 0 : vtk == 3 ? 1 : vtk == 5 || vtk == 9 ? 2 : 3; }

// The cells Gmsh has a type for (uGridEx also holds voxels, strips and polygons).
CellMesh gmsh_cells(const CellMesh& m) {
  CellMesh out = m;
  out.types.clear();
  out.connectivity.clear();
  out.offsets = {0};
  for (std::size_t c = 0; c < m.types.size(); ++c) {
    if (gmsh_type(m.types[c]) == 0) continue;
    out.types.push_back(m.types[c]);
    out.connectivity.insert(out.connectivity.end(), m.connectivity.begin() + m.offsets[c], m.connectivity.begin() + m.offsets[c + 1]);
    out.offsets.push_back(static_cast<std::int64_t>(out.connectivity.size()));
  }
  return out;
}

std::int64_t tag_of(std::size_t p) { return static_cast<std::int64_t>(7 + 2 * p); }  // sparse tags

// Gmsh 2.2 or 4.1, ASCII or binary (little-endian), with the first point field as a $NodeData view.
std::string write_gmsh(const CellMesh& m, bool v4, bool binary) {
  std::ostringstream out;
  out.precision(17);
  auto i32 = [&](std::int64_t v) { out << little_endian(static_cast<std::int32_t>(v)); };
  auto u64 = [&](std::int64_t v) { out << little_endian(static_cast<std::uint64_t>(v)); };
  auto f64 = [&](double v) { out << little_endian(v); };
  const std::size_t n = m.points.size(), cells = m.types.size();
  out << "$MeshFormat\n" << (v4 ? "4.1" : "2.2") << ' ' << (binary ? 1 : 0) << " 8\n";
  if (binary) {
    i32(1);
    out << "\n";
  }
  out << "$EndMeshFormat\n$Nodes\n";
  auto nodes_of = [&](std::size_t c) {
    return std::vector<std::int64_t>(m.connectivity.begin() + m.offsets[c], m.connectivity.begin() + m.offsets[c + 1]);
  };
  if (v4) {
    if (binary) {
      u64(1), u64(static_cast<std::int64_t>(n)), u64(tag_of(0)), u64(tag_of(n - 1));
      i32(3), i32(1), i32(0), u64(static_cast<std::int64_t>(n));
      for (std::size_t p = 0; p < n; ++p) u64(tag_of(p));
      for (const Point& p : m.points)
        for (double c : p) f64(c);
      out << "\n";
    } else {
      out << "1 " << n << ' ' << tag_of(0) << ' ' << tag_of(n - 1) << "\n3 1 0 " << n << "\n";
      for (std::size_t p = 0; p < n; ++p) out << tag_of(p) << "\n";
      for (const Point& p : m.points) out << p[0] << ' ' << p[1] << ' ' << p[2] << "\n";
    }
    out << "$EndNodes\n$Elements\n";
    // One entity block per element (simple, and it exercises many blocks).
    if (binary) u64(static_cast<std::int64_t>(cells)), u64(static_cast<std::int64_t>(cells)), u64(1), u64(static_cast<std::int64_t>(cells));
    else out << cells << ' ' << cells << " 1 " << cells << "\n";
    for (std::size_t c = 0; c < cells; ++c) {
      const int dimension = gmsh_dimension(m.types[c]);
      if (binary) {
        i32(dimension), i32(1), i32(gmsh_type(m.types[c])), u64(1), u64(static_cast<std::int64_t>(c + 1));
        for (auto v : nodes_of(c)) u64(tag_of(static_cast<std::size_t>(v)));
      } else {
        out << dimension << " 1 " << gmsh_type(m.types[c]) << " 1\n" << c + 1;
        for (auto v : nodes_of(c)) out << ' ' << tag_of(static_cast<std::size_t>(v));
        out << "\n";
      }
    }
  } else {
    out << n << "\n";
    for (std::size_t p = 0; p < n; ++p) {
      if (binary) {
        i32(tag_of(p));
        for (double c : m.points[p]) f64(c);
      } else {
        out << tag_of(p) << ' ' << m.points[p][0] << ' ' << m.points[p][1] << ' ' << m.points[p][2] << "\n";
      }
    }
    if (binary) out << "\n";
    out << "$EndNodes\n$Elements\n" << cells << "\n";
    for (std::size_t c = 0; c < cells; ++c) {
      if (binary) {
        i32(gmsh_type(m.types[c])), i32(1), i32(2), i32(static_cast<std::int64_t>(c + 1)), i32(3), i32(1);
        for (auto v : nodes_of(c)) i32(tag_of(static_cast<std::size_t>(v)));
      } else {
        out << c + 1 << ' ' << gmsh_type(m.types[c]) << " 2 3 1";
        for (auto v : nodes_of(c)) out << ' ' << tag_of(static_cast<std::size_t>(v));
        out << "\n";
      }
    }
  }
  if (binary) out << "\n";
  out << "$EndElements\n";
  if (!m.point_fields.empty()) {
    out << "$NodeData\n1\n\"" << m.point_fields[0].name << "\"\n1\n0.0\n3\n0\n1\n" << n << "\n";
    for (std::size_t p = 0; p < n; ++p) {
      if (binary) i32(tag_of(p)), f64(m.point_fields[0].values[p]);
      else out << tag_of(p) << ' ' << m.point_fields[0].values[p] << "\n";
    }
    if (binary) out << "\n";
    out << "$EndNodeData\n";
  }
  return out.str();
}

// TetGen .node (with the first point field as attribute) and .ele, numbered from 1.
void write_tetgen(const CellMesh& m, const fs::path& stem) {
  std::ostringstream node, ele;
  node.precision(17);
  node << "# written by converters_streamed_test\n" << m.points.size() << " 3 1 0\n";
  for (std::size_t p = 0; p < m.points.size(); ++p)
    node << p + 1 << ' ' << m.points[p][0] << ' ' << m.points[p][1] << ' ' << m.points[p][2] << ' '
         << (m.point_fields.empty() ? 0.0 : m.point_fields[0].values[p]) << "\n";
  ele << m.types.size() << " 4 0\n";
  for (std::size_t c = 0; c < m.types.size(); ++c) {
    ele << c + 1;
    for (auto k = m.offsets[c]; k < m.offsets[c + 1]; ++k) ele << ' ' << m.connectivity[static_cast<std::size_t>(k)] + 1;
    ele << "\n";
  }
  metacell::testing::write_file(fs::path(stem).replace_extension(".node"), node.str());
  metacell::testing::write_file(fs::path(stem).replace_extension(".ele"), ele.str());
}

// Cells whose vertex cone inverts a tet (re-split about a Steiner point), a convex hexahedron and a
// triangle (skipped), with a linear point field; the pyramid's apex coincides with a hexahedron
// corner listed twice, so merging runs too.
CellMesh nonconvex_mesh() {
  CellMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.4, 0.4, 0.6}, {1, 0, 1}, {0, 1, 1},              // wedge
              {3, 0, 0}, {3.5, 0.4, 0.4}, {4, 1, 0}, {3, 1, 0}, {3.6, 0, 1.4},                     // pyramid
              {5, 0, 0}, {6, 0, 0}, {6, 1, 0}, {5, 1, 0}, {5, 0, 1}, {6, 0, 1}, {6, 1, 1}, {5, 1, 1},  // hexahedron
              {5, 0, 0}};                                                                           // duplicate
  const std::vector<std::pair<std::uint8_t, std::vector<std::int64_t>>> cells = {
      {13, {0, 1, 2, 3, 4, 5}}, {14, {6, 7, 8, 9, 10}}, {12, {19, 12, 13, 14, 15, 16, 17, 18}}, {5, {0, 1, 2}}};
  m.offsets = {0};
  for (const auto& [type, nodes] : cells) {
    m.types.push_back(type);
    m.connectivity.insert(m.connectivity.end(), nodes.begin(), nodes.end());
    m.offsets.push_back(static_cast<std::int64_t>(m.connectivity.size()));
  }
  metacell::PointField field{"lin", "", {}, true};
  for (const Point& q : m.points) field.values.push_back(1 + 2 * q[0] - 3 * q[1] + 5 * q[2]);
  m.point_fields.push_back(field);
  return m;
}

// ---- Plot3D ----

TEST(Streamed, BluntFinPlot3D) {
  const ConversionReport report = expect_same_as_convert({kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"});
  EXPECT_EQ(report.tets_out, 187395);
  EXPECT_EQ(report.merged_points, 39);
}

TEST(Streamed, PostPlot3DWithIBlankAndPressure) {
  ConvertOptions options;
  options.fields = {"Pressure"};
  const ConversionReport report = expect_same_as_convert({kData / "postxyz.bin", kData / "postq.bin"}, options);
  EXPECT_EQ(report.tets_out, 513375);
  EXPECT_EQ(report.field, "Pressure");
}

TEST(Streamed, AsciiMultiBlockPlot3DWithBlankedPoints) {
  // Two 4x3x3 blocks sharing a face (merged points); IBlank 0 at three points, -1 (kept) at one.
  std::ostringstream s;
  s << "2\n4 3 3\n4 3 3\n";
  for (int b = 0; b < 2; ++b) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j)
          for (int i = 0; i < 4; ++i) {
            const int ijk[3] = {i + 3 * b, j, k};
            s << ijk[axis] * (1.0 + 0.25 * axis) + 0.01 * i * j << ' ';
          }
      s << '\n';
    }
    for (int p = 0; p < 36; ++p) s << (p == 17 || (b == 1 && (p == 0 || p == 35)) ? 0 : (p == 5 ? -1 : 1)) << ' ';
    s << '\n';
  }
  const fs::path g = scratch("multi-blanked.xyz");
  metacell::testing::write_file(g, s.str());
  const ConversionReport report = expect_same_as_convert({g});
  EXPECT_GT(report.cells_dropped_blanked, 0);
  EXPECT_GT(report.merged_points, 0);
}

// ---- VTK legacy ----

TEST(Streamed, SharedLegacyFiles) {
  expect_same_as_convert({kData / "tetraMesh.vtk"});
  const ConversionReport report = expect_same_as_convert({kData / "uGridEx.vtk"});
  EXPECT_GT(report.cells_in_by_type.size(), 1u);  // mixed types
}

TEST(Streamed, LegacyBinaryAsciiAndVersion5) {
  for (const auto& [name, m] : {std::pair<std::string, CellMesh>{"ugrid", read(kData / "uGridEx.vtk")}, {"nonconvex", nonconvex_mesh()}})
    for (const bool binary : {false, true})
      for (const bool version5 : {false, true}) {
        const fs::path file = scratch(name + (binary ? "_binary" : "_ascii") + (version5 ? "_v5" : "_v3") + ".vtk");
        metacell::testing::write_file(file, write_legacy(m, binary, version5));
        const ConversionReport report = expect_same_as_convert({file});
        if (name == "nonconvex") {
          EXPECT_EQ(report.nonconvex_cells, 2);
          EXPECT_EQ(report.merged_points, 1);
          EXPECT_EQ(report.cells_skipped_by_type.at("triangle"), 1);
        }
      }
}

TEST(Streamed, LegacyStructuredPoints) {
  const fs::path file = scratch("points.vtk");
  std::ostringstream s;
  s << "# vtk DataFile Version 3.0\nsp\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 5 4 3\nORIGIN 0 0 0\nSPACING 1 0.5 2\n"
    << "POINT_DATA 60\nSCALARS v float 1\nLOOKUP_TABLE default\n";
  for (int p = 0; p < 60; ++p) s << p * 0.5 << ' ';
  metacell::testing::write_file(file, s.str() + "\n");
  const ConversionReport report = expect_same_as_convert({file});
  EXPECT_EQ(report.tets_out, 5 * 4 * 3 * 2);
}

TEST(Streamed, CellFieldRequestFallsBackToConvert) {
  // Averaging a cell field to the points needs all tets: convert_streamed declines.
  const fs::path file = scratch("cellfield.vtk");
  const CellMesh m = read(kData / "tetraMesh.vtk");
  std::string text = write_legacy(m, false, false);
  text += "CELL_DATA " + std::to_string(m.types.size()) + "\nSCALARS region int 1\nLOOKUP_TABLE default\n";
  for (std::size_t c = 0; c < m.types.size(); ++c) text += std::to_string(c % 3) + " ";
  metacell::testing::write_file(file, text + "\n");
  ConvertOptions options;
  options.fields = {"region"};
  EXPECT_FALSE(run_streamed({file}, options).mesh.has_value());
  expect_same_as_convert({file});  // without it the cell field is dropped and the cells stream
}

// ---- Gmsh and TetGen ----

TEST(Streamed, GmshAllFourVariants) {
  for (const auto& [name, m] : {std::pair<std::string, CellMesh>{"ugrid", gmsh_cells(read(kData / "uGridEx.vtk"))}, {"nonconvex", nonconvex_mesh()}})
    for (const bool v4 : {false, true})
      for (const bool binary : {false, true}) {
        const fs::path file = scratch(name + (v4 ? "_41" : "_22") + (binary ? "_binary" : "_ascii") + ".msh");
        metacell::testing::write_file(file, write_gmsh(m, v4, binary));
        const ConversionReport report = expect_same_as_convert({file});
        EXPECT_EQ(report.reader, "gmsh");
        if (name == "nonconvex") {
          EXPECT_EQ(report.nonconvex_cells, 2);
          EXPECT_EQ(report.cells_skipped_by_type.at("triangle"), 1);
        }
      }
}

TEST(Streamed, TetGenNodeEle) {
  const fs::path stem = scratch("tetra");
  write_tetgen(read(kData / "tetraMesh.vtk"), stem);
  const ConversionReport report = expect_same_as_convert({fs::path(stem).replace_extension(".node")});
  EXPECT_EQ(report.reader, "tetgen");
  EXPECT_EQ(report.field, "attribute0");
}

// ---- bad cells met while streaming: convert()'s error, raised from inside the replay ----

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const metacell::InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

void expect_same_error(const std::vector<fs::path>& inputs, const std::vector<std::string>& fragments) {
  SCOPED_TRACE(inputs.front().filename().string());
  ConversionReport report;
  const std::string expected = error_of([&] { metacell::convert(inputs, {}, report); });
  std::size_t batches = 0;
  const std::string got = error_of([&] {
    ConversionReport streamed;
    metacell::convert_streamed(inputs, {}, streamed, [&](metacell::TetBatch) { ++batches; });
  });
  EXPECT_EQ(got, expected);
  EXPECT_TRUE(got.find(": line ") != std::string::npos || got.find(": byte offset ") != std::string::npos ||
              got.find(": CELLS, cell ") != std::string::npos || got.find(": $Elements, element ") != std::string::npos)
      << "no place in: " << got;
  for (const std::string& fragment : fragments) EXPECT_NE(got.find(fragment), std::string::npos) << got;
  EXPECT_NE(got.find(inputs.front().filename().string()), std::string::npos) << got;
}

TEST(Streamed, BadCellsGiveConvertsErrors) {
  CellMesh m = read(kData / "uGridEx.vtk");
  const std::int64_t points = static_cast<std::int64_t>(m.points.size());
  CellMesh bad = m;
  const std::size_t entry = bad.connectivity.size() - 2;
  bad.connectivity[entry] = points + 4;
  std::size_t cell = 0;  // the cell holding that entry: among the last (the file's cells stream in chunks)
  while (static_cast<std::size_t>(bad.offsets[cell + 1]) <= entry) ++cell;
  const std::string bad_cell = std::to_string(cell);
  for (const bool binary : {false, true})
    for (const bool version5 : {false, true}) {
      const std::string variant = std::string(binary ? "_binary" : "_ascii") + (version5 ? "_v5" : "_v3");
      const fs::path index = scratch("bad_index" + variant + ".vtk");
      metacell::testing::write_file(index, write_legacy(bad, binary, version5));
      expect_same_error({index}, {"CELLS, cell " + bad_cell + ":", "point index " + std::to_string(points + 4) + " out of range"});
      // Truncated inside the cell section.
      const std::string good = write_legacy(m, binary, version5);
      const fs::path cut = scratch("truncated" + variant + ".vtk");
      metacell::testing::write_file(cut, good.substr(0, good.find("CELL_TYPES") - 7));
      expect_same_error({cut}, {});
    }
  const CellMesh g = gmsh_cells(m);
  const std::string last_element = std::to_string(g.types.size() - 1);
  for (const bool v4 : {false, true})
    for (const bool binary : {false, true}) {
      const std::string variant = std::string(v4 ? "_41" : "_22") + (binary ? "_binary" : "_ascii");
      // A node tag no node has, in the last element.
      CellMesh unknown = g;
      unknown.connectivity.back() = points + 1;  // tag_of(points + 1) exists nowhere
      const fs::path tag = scratch("bad_tag" + variant + ".msh");
      metacell::testing::write_file(tag, write_gmsh(unknown, v4, binary));
      expect_same_error({tag}, {"$Elements, element " + last_element, "unknown node tag"});
      const std::string good = write_gmsh(g, v4, binary);
      const fs::path cut = scratch("truncated" + variant + ".msh");
      metacell::testing::write_file(cut, good.substr(0, good.find("$EndElements") - 9));
      expect_same_error({cut}, {binary ? "byte offset" : "line"});
    }
  CellMesh tets = read(kData / "tetraMesh.vtk");
  tets.connectivity[40] = static_cast<std::int64_t>(tets.points.size()) + 2;
  write_tetgen(tets, scratch("bad_index"));
  expect_same_error({scratch("bad_index.ele")}, {"line 12", "node index", "out of range"});
  write_tetgen(read(kData / "tetraMesh.vtk"), scratch("truncated"));
  const std::string ele = metacell::testing::read_file(scratch("truncated.ele"));
  metacell::testing::write_file(scratch("truncated.ele"), ele.substr(0, ele.size() - 5));
  expect_same_error({scratch("truncated.ele")}, {"line", "end of file"});
}

}  // namespace
