// robustness_hostile_sizes_test.cpp — headers that claim 10^12 items, negative counts and offsets past
// the end are refused before anything is allocated for them: an InputError naming the file, the place
// and the count. Each file is a few hundred bytes, so a reader that trusted the header would have to
// allocate terabytes (and under the sanitizer builds fail the test with an allocation error).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <hdf5.h>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::testing::expect_input_error;

fs::path write(const std::string& name, const std::string& bytes) {
  const fs::path file = metacell::testing::scratch_dir("robustness_hostile_sizes_test") / name;
  metacell::testing::write_file(file, bytes);
  return file;
}

void expect_refused(const std::vector<fs::path>& inputs, const fs::path& blamed, const std::vector<std::string>& fragments) {
  expect_input_error(
      [&] {
        metacell::ConversionReport report;
        metacell::convert(inputs, {}, report);
      },
      blamed, fragments);
}

template <class T>
std::string bytes_of(const std::vector<T>& values) {
  std::string out(values.size() * sizeof(T), '\0');
  std::memcpy(out.data(), values.data(), out.size());
  return out;
}

const std::string kTera = "1000000000000";

// ---- Plot3D: the dimensions must explain the file's size --------------------------------------
TEST(HostileSizes, Plot3DDimensions) {
  // 10^4 x 10^4 x 10^4 = 10^12 points, followed by 8 points' worth of bytes.
  std::string grid = bytes_of(std::vector<std::int32_t>{10000, 10000, 10000}) + std::string(8 * 3 * 4, '\0');
  const fs::path big = write("tera.x", grid);
  expect_refused({big}, big, {"byte offset 0", "no layout"});
  const fs::path negative = write("negative.x", bytes_of(std::vector<std::int32_t>{-2, 2, 2}) + std::string(8 * 3 * 4, '\0'));
  expect_refused({negative}, negative, {"byte offset 0"});
  // A valid 2x2x2 grid with a q file that claims 10^12 points per direction product.
  std::vector<float> xyz;
  for (int a = 0; a < 3; ++a)
    for (int p = 0; p < 8; ++p) xyz.push_back(static_cast<float>((p >> a) & 1));
  const fs::path good = write("good.x", bytes_of(std::vector<std::int32_t>{2, 2, 2}) + bytes_of(xyz));
  const fs::path q = write("tera.q", bytes_of(std::vector<std::int32_t>{10000, 10000, 10000}) + std::string(64, '\0'));
  expect_refused({good, q}, q, {"byte offset"});
}

// ---- VTK legacy: POINTS and CELLS counts ------------------------------------------------------
std::string vtk_head(bool binary) {
  return std::string("# vtk DataFile Version 3.0\nhostile\n") + (binary ? "BINARY" : "ASCII") + "\nDATASET UNSTRUCTURED_GRID\n";
}

TEST(HostileSizes, VtkLegacyPointsAndCells) {
  for (bool binary : {false, true}) {
    const std::string tag = binary ? "binary" : "ascii";
    const fs::path points = write("points_" + tag + ".vtk", vtk_head(binary) + "POINTS " + kTera + " float\n0 0 0\n1 0 0\n");
    expect_refused({points}, points, {"line 5", "point count " + kTera, "exceeds what the rest of the file can hold"});
    const fs::path negative = write("negative_" + tag + ".vtk", vtk_head(binary) + "POINTS -4 float\n0 0 0\n");
    expect_refused({negative}, negative, {"line 5", "-4"});
  }
  const std::string four_points = vtk_head(false) + "POINTS 4 float\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const fs::path cells = write("cells.vtk", four_points + "CELLS " + kTera + " " + kTera + "\n4 0 1 2 3\n");
  expect_refused({cells}, cells, {"line 10", "count " + kTera});
  const fs::path cells_negative = write("cells_negative.vtk", four_points + "CELLS 1 -5\n4 0 1 2 3\n");
  expect_refused({cells_negative}, cells_negative, {"line 10", "-5"});
  const fs::path types = write("types.vtk", four_points + "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES " + kTera + "\n10\n");
  expect_refused({types}, types, {"line 12"});
}

// ---- Gmsh: node and element counts --------------------------------------------------------------
TEST(HostileSizes, GmshCounts) {
  const std::string format2 = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";
  const fs::path nodes = write("nodes.msh", format2 + "$Nodes\n" + kTera + "\n1 0 0 0\n$EndNodes\n");
  // (The Gmsh reader names the line after the count: the place is taken once the count's line is read.)
  expect_refused({nodes}, nodes, {"line", "node count " + kTera, "cannot fit"});
  const fs::path negative = write("nodes_negative.msh", format2 + "$Nodes\n-3\n1 0 0 0\n$EndNodes\n");
  expect_refused({negative}, negative, {"line", "node count -3 is negative"});
  const std::string four_nodes = format2 + "$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n";
  const fs::path elements = write("elements.msh", four_nodes + "$Elements\n" + kTera + "\n1 4 0 1 2 3 4\n$EndElements\n");
  expect_refused({elements}, elements, {"line", "element count " + kTera, "cannot fit"});
  const fs::path v4 = write("nodes4.msh", "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 " + kTera + " 1 " + kTera +
                                              "\n3 1 0 " + kTera + "\n1\n0 0 0\n$EndNodes\n");
  expect_refused({v4}, v4, {"line", kTera, "cannot fit"});
}

// ---- VTK XML: NumberOfPoints / NumberOfCells and appended offsets ------------------------------
std::string vtu(const std::string& points, const std::string& cells, const std::string& offset = "0") {
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
         "<UnstructuredGrid><Piece NumberOfPoints=\"" + points + "\" NumberOfCells=\"" + cells + "\">\n"
         "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"appended\" offset=\"" + offset + "\"/></Points>\n"
         "<Cells><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2 3</DataArray>\n"
         "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">4</DataArray>\n"
         "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10</DataArray></Cells>\n"
         "</Piece></UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_" +
         bytes_of(std::vector<std::uint32_t>{48}) + std::string(48, '\0') + "\n</AppendedData>\n</VTKFile>\n";
}

TEST(HostileSizes, VtkXmlCountsAndOffsets) {
  const fs::path points = write("points.vtu", vtu(kTera, "1"));
  expect_refused({points}, points, {"byte offset", "header says 48 bytes, the piece needs 12" + kTera.substr(1)});
  const fs::path cells = write("cells.vtu", vtu("4", kTera));
  expect_refused({cells}, cells, {"byte offset", kTera});
  const fs::path negative = write("negative.vtu", vtu("-4", "1"));
  expect_refused({negative}, negative, {"NumberOfPoints"});
  const fs::path past_end = write("past_end.vtu", vtu("4", "1", kTera));
  expect_refused({past_end}, past_end, {"appended offset " + kTera, "beyond the end of the file"});
}

// ---- TetGen: .node and .ele counts ------------------------------------------------------------
TEST(HostileSizes, TetGenCounts) {
  const std::string ele = "1 4 0\n1 1 2 3 4\n";
  const std::string node = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
  auto pair = [&](const std::string& stem, const std::string& node_text, const std::string& ele_text) {
    return std::vector<fs::path>{write(stem + ".node", node_text), write(stem + ".ele", ele_text)};
  };
  const auto big_nodes = pair("tera_nodes", kTera + " 3 0 0\n1 0 0 0\n", ele);
  expect_refused(big_nodes, big_nodes[0], {"line 1", "point count " + kTera});
  const auto negative_nodes = pair("negative_nodes", "-4 3 0 0\n1 0 0 0\n", ele);
  expect_refused(negative_nodes, negative_nodes[0], {"line 1", "-4"});
  const auto big_tets = pair("tera_tets", node, kTera + " 4 0\n1 1 2 3 4\n");
  expect_refused(big_tets, big_tets[1], {"line 1", "tetrahedron count " + kTera});
  const auto attributes = pair("tera_attributes", "4 3 " + kTera + " 0\n1 0 0 0\n", ele);
  expect_refused(attributes, attributes[0], {"line 1"});
}

// ---- container: table rows that point past the datasets ---------------------------------------
// Overwrites element `row` of a 1-D int64 dataset of an uncompressed container.
void poke_int64(const fs::path& file, const char* dataset, hsize_t row, std::int64_t value) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  const hid_t space = H5Dget_space(d);
  const hsize_t one = 1;
  H5Sselect_hyperslab(space, H5S_SELECT_SET, &row, nullptr, &one, nullptr);
  const hid_t mem = H5Screate_simple(1, &one, nullptr);
  EXPECT_GE(H5Dwrite(d, H5T_NATIVE_INT64, mem, space, H5P_DEFAULT, &value), 0);
  H5Sclose(mem);
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
}

TEST(HostileSizes, ContainerTableRowsOutsideTheDatasets) {
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({"synthetic:4"}, {}, report);
  const fs::path good = metacell::testing::scratch_dir("robustness_hostile_sizes_test") / "good.hdf";
  metacell::preprocess::Options options;
  options.metacell_cells = 40;
  metacell::format::WriteOptions write;
  write.compression = metacell::format::Compression::none;
  write.overwrite = true;
  metacell::preprocess::write_container(mesh, good, options, write, {});
  {
    metacell::format::ContainerReader reader(good);
    ASSERT_GE(reader.info().metacells, 2);
    EXPECT_EQ(reader.read_metacell(1).cells.size(), static_cast<std::size_t>(reader.table()[1].cell_count));
  }
  const struct {
    const char* column;
    std::int64_t value;
  } cases[] = {{"/MetaCell/Table/PointCount", 1000000000000}, {"/MetaCell/Table/PointOffset", -1},
               {"/MetaCell/Table/CellCount", (std::int64_t{1} << 62) + 1}, {"/MetaCell/Table/CellOffset", 1000000000000}};
  for (const auto& c : cases) {
    const fs::path bad = good.parent_path() / ("bad_" + std::string(fs::path(c.column).filename()) + ".hdf");
    fs::copy_file(good, bad, fs::copy_options::overwrite_existing);
    poke_int64(bad, c.column, 1, c.value);
    try {
      metacell::format::ContainerReader reader(bad);
      ADD_FAILURE() << "no FormatError for " << c.column << " = " << c.value;
    } catch (const metacell::format::FormatError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(bad.filename().string()), std::string::npos) << message;
      EXPECT_NE(message.find("meta-cell 1 ("), std::string::npos) << message;
      EXPECT_NE(message.find("lies outside the datasets"), std::string::npos) << message;
      EXPECT_NE(message.find(std::to_string(c.value)), std::string::npos) << message;
    }
  }
}

// A Points dataset with 5 columns instead of 3: HDF5 would fill a buffer sized for 3 (heap overflow).
TEST(HostileSizes, ContainerDatasetWithExtraColumns) {
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({"synthetic:3"}, {}, report);
  const fs::path file = metacell::testing::scratch_dir("robustness_hostile_sizes_test") / "columns.hdf";
  metacell::format::WriteOptions write;
  write.compression = metacell::format::Compression::none;
  write.overwrite = true;
  metacell::preprocess::write_container(mesh, file, {}, write, {});
  hsize_t rows = 0;
  {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t old = H5Dopen2(f, "/VTKHDF/Points", H5P_DEFAULT);
    const hid_t old_space = H5Dget_space(old);
    H5Sget_simple_extent_dims(old_space, &rows, nullptr);
    H5Sclose(old_space);
    H5Dclose(old);
    ASSERT_GE(H5Ldelete(f, "/VTKHDF/Points", H5P_DEFAULT), 0);
    const hsize_t dims[2] = {rows, 5};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t d = H5Dcreate2(f, "/VTKHDF/Points", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(d, 0);
    const std::vector<double> zeros(rows * 5, 0.0);
    EXPECT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data()), 0);
    H5Dclose(d);
    H5Sclose(space);
    H5Fclose(f);
  }
  try {
    metacell::format::ContainerReader reader(file);
    (void)reader.read_metacell(0);
    ADD_FAILURE() << "no FormatError for a 5-column Points dataset";
  } catch (const metacell::format::FormatError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("/VTKHDF/Points (meta-cell 0)"), std::string::npos) << message;
    EXPECT_NE(message.find("expected 3 columns"), std::string::npos) << message;
  }
}

}  // namespace
