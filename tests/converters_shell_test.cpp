// Shells made solid (--shell-thickness): a flat sheet of triangles and quads, written as a legacy
// VTK file with its faces oriented at random, becomes wedges and hexahedra whose total volume is
// the sheet's area times the thickness, conforming, with the point field on both layers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "metacell/converters.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
const fs::path kDir = metacell::testing::scratch_dir("converters_shell_test-" + std::to_string(::getpid()));

// A 3 x 2 grid of unit squares in z = 0: the left column as quads, the rest as two triangles each.
// Every second face is written reversed, so the reader sees no consistent orientation.
fs::path write_sheet(const std::string& name) {
  std::ostringstream points, cells, types, values;
  for (int j = 0; j <= 2; ++j)
    for (int i = 0; i <= 3; ++i) {
      points << i << " " << j << " 0\n";
      values << 10 * i + j << "\n";
    }
  const auto id = [](int i, int j) { return j * 4 + i; };
  int count = 0, size = 0, face = 0;
  const auto put = [&](std::vector<int> ids, int type) {
    if (face++ % 2 == 1) std::reverse(ids.begin(), ids.end());
    cells << ids.size();
    for (int v : ids) cells << " " << v;
    cells << "\n";
    types << type << "\n";
    ++count;
    size += 1 + static_cast<int>(ids.size());
  };
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i) {
      if (i == 0) {
        put({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)}, 9);
      } else {
        put({id(i, j), id(i + 1, j), id(i + 1, j + 1)}, 5);
        put({id(i, j), id(i + 1, j + 1), id(i, j + 1)}, 5);
      }
    }
  std::ostringstream file;
  file << "# vtk DataFile Version 3.0\nsheet\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 12 double\n" << points.str()
       << "CELLS " << count << " " << size << "\n" << cells.str() << "CELL_TYPES " << count << "\n" << types.str()
       << "POINT_DATA 12\nSCALARS Value double 1\nLOOKUP_TABLE default\n" << values.str();
  const fs::path path = kDir / name;
  metacell::testing::write_file(path, file.str());
  return path;
}

TEST(Shell, FlatSheetBecomesASlabOfItsThickness) {
  metacell::ConvertOptions options;
  options.shell_thickness = "0.25";
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({write_sheet("sheet.vtk")}, options, report);
  EXPECT_NEAR(metacell::testing::tets_volume(mesh), 6 * 0.25, 1e-12) << "area 6 times thickness";
  EXPECT_EQ(report.inverted_tets, 0) << "faces re-oriented before extrusion: every prism is positive";
  EXPECT_EQ(report.nonstarshaped_cells, 0);
  EXPECT_TRUE(report.cells_skipped_by_type.empty());
  EXPECT_EQ(mesh.points.size(), 24u);
  EXPECT_GT(metacell::check_conformity(mesh), 0);
  for (const auto& p : mesh.points) EXPECT_NEAR(std::abs(p[2]), 0.125, 1e-15) << "half the thickness to each side";
  ASSERT_EQ(mesh.fields.size(), 1u);
  for (std::size_t p = 0; p < mesh.points.size(); ++p) {
    const double x = mesh.points[p][0], y = mesh.points[p][1];
    EXPECT_DOUBLE_EQ(mesh.fields[0].values[p], 10 * x + y) << "the field is copied to both layers";
  }
  bool noted = false;
  for (const std::string& note : report.notes)
    noted = noted || note.find("10 faces became 8 wedges and 2 hexahedra") != std::string::npos;
  EXPECT_TRUE(noted) << "the extrusion is reported";
}

TEST(Shell, ThicknessFromAPointField) {
  metacell::ConvertOptions options;
  options.shell_thickness = "Value";  // 10 i + j: zero at the origin, so refused there
  metacell::ConversionReport report;
  try {
    (void)metacell::convert({write_sheet("zero.vtk")}, options, report);
    FAIL() << "a zero thickness must be refused";
  } catch (const metacell::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("point 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not positive"), std::string::npos) << e.what();
  }
}

TEST(Shell, UnknownThicknessAndMissingOptionAreClearErrors) {
  const fs::path sheet = write_sheet("plain.vtk");
  metacell::ConversionReport report;
  try {
    (void)metacell::convert({sheet}, {}, report);
    FAIL() << "2-D cells alone are no solid";
  } catch (const metacell::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("skipped: 2 quad, 8 triangle"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--shell-thickness"), std::string::npos) << e.what();
  }
  metacell::ConvertOptions options;
  options.shell_thickness = "Thickness";
  try {
    (void)metacell::convert({sheet}, options, report);
    FAIL() << "unknown field";
  } catch (const metacell::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("neither a point field (Value)"), std::string::npos) << e.what();
  }
}

}  // namespace
