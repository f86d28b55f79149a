// fuzz_regressions_test.cpp — every input the libFuzzer targets (tests/fuzz) found that crashed, leaked
// or escaped with the wrong exception, as a test: the bytes must now end in a clean InputError (mesh
// readers) or RenderError (render's JSON loaders) naming the file and the place.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <hdf5.h>
#include <zlib.h>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::testing::expect_input_error;

fs::path write(const std::string& name, const std::string& bytes) {
  const fs::path file = metacell::testing::scratch_dir("fuzz_regressions_test") / name;
  metacell::testing::write_file(file, bytes);
  return file;
}

void expect_convert_refuses(const fs::path& file, const std::vector<std::string>& fragments) {
  expect_input_error(
      [&] {
        metacell::ConversionReport report;
        metacell::convert({file}, {}, report);
      },
      file, fragments);
}

template <class Load>
void expect_render_error(Load load, const fs::path& file, const std::string& fragment) {
  try {
    load(file);
    ADD_FAILURE() << "no RenderError for " << file;
  } catch (const metacell::render::RenderError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.filename().string()), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a RenderError: " << e.what();
  }
}

const std::string kCubeFacesPly =
    "element face 12\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "3 0 3 2\n3 0 2 1\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";

// fuzz_surface crash-0a158999: a PLY vertex element without a "y" property read as a flat surface,
// and TetGen 1.5.0 aborted the process (assertion maxy > 0 in exactinit).
TEST(FuzzRegressions, PlyVertexWithoutY) {
  const fs::path file = write("no_y.ply",
                              "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float \x9cy\n"
                              "property float z\n" + kCubeFacesPly);
  expect_convert_refuses(file, {"PLY header", "element vertex has no property y"});
}

// The same abort reached through a surface that is closed but lies in a plane.
TEST(FuzzRegressions, FlatClosedSurfaceNeverReachesTetGen) {
  std::string off = "OFF\n8 12 0\n";
  for (int p = 0; p < 8; ++p) off += std::to_string(p & 1) + " " + std::to_string((p >> 1) & 1) + " 0\n";
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {1, 3, 7}, {1, 7, 5}, {3, 2, 6}, {3, 6, 7}, {2, 0, 4}, {2, 4, 6}};
  for (const auto& f : faces) off += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
  const fs::path file = write("flat.off", off);
  expect_convert_refuses(file, {"surface"});
}

// Found reading the PLY reader while fixing the crash above: a float vertex index beyond int64 (or
// not whole) in a binary PLY was cast to an integer (undefined behaviour for 1e30).
TEST(FuzzRegressions, PlyFloatIndexOutOfRange) {
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar float vertex_indices\nend_header\n";
  auto put = [&](float v) { ply.append(reinterpret_cast<const char*>(&v), sizeof v); };
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put(v);
  ply += '\3';
  put(0);
  put(1e30f);
  put(2);
  const fs::path file = write("huge_index.ply", ply);
  expect_convert_refuses(file, {"byte offset", "vertex index 1000000015047466219876688855040.000000 is out of range or not whole"});
}

// Camera JSON with values of the wrong JSON type escaped as nlohmann::json::type_error.
TEST(FuzzRegressions, CameraValuesOfTheWrongType) {
  const std::string head = R"({"position": [0, 0, 1], "focal_point": [0, 0, 0], "view_up": [0, 1, 0], )";
  expect_render_error(metacell::render::load_camera, write("angle.json", head + R"("view_angle": "wide"})"), "/view_angle");
  expect_render_error(metacell::render::load_camera, write("ortho.json", head + R"("orthographic": 1})"), "/orthographic");
  expect_render_error(metacell::render::load_camera, write("scale.json", head + R"("parallel_scale": 0})"), "/parallel_scale");
  // 1e300 parses, but rays through it overflow: camera numbers are bounded by 1e150.
  expect_render_error(metacell::render::load_camera,
                      write("huge.json", R"({"position": [1e300, 0, 1], "focal_point": [0, 0, 0], "view_up": [0, 1, 0]})"),
                      "/position: expected [x, y, z] (numbers of magnitude <= 1e150)");
  // 1e999 does not fit a double: nlohmann::json throws out_of_range, which escaped the loader.
  expect_render_error(metacell::render::load_camera,
                      write("overflow.json", R"({"position": [1e999, 0, 1], "focal_point": [0, 0, 0], "view_up": [0, 1, 0]})"),
                      "not valid JSON");
}

// The same out_of_range escape in the transfer-function loader.
TEST(FuzzRegressions, TransferFunctionNumberOverflow) {
  expect_render_error(metacell::render::load_transfer_function,
                      write("overflow.json", R"([{"RGBPoints": [0, 0, 0, 0, 1e999, 1, 1, 1]}])"), "not valid JSON");
}

// fuzz_surface crash-164586e2: the same (non-planar) quad twice. Every edge then counts two faces,
// so the closed-surface check passed, the self-intersection test skipped triangles sharing all three
// vertices, and TetGen 1.5.0 failed in unifysubfaces and crashed while unwinding (SEGV in ~memorypool).
TEST(FuzzRegressions, DuplicateFaceIsASelfIntersection) {
  const fs::path file = write("twice.obj", "v 1 0 0\nv 0 0 1\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\nf 1 2 3 4\n");
  expect_convert_refuses(file, {"surface triangles 0 and 2", "the surface intersects itself"});
}

// fuzz_surface crash-636470c4: after coincident points merged, an OBJ face read A B A C. Its edges
// count two faces each, so it passed as closed, and TetGen 1.5.0 crashed (SEGV in orient3dfast).
TEST(FuzzRegressions, FacePassingTwiceThroughAPoint) {
  const fs::path file = write("repeat.obj", "v 0 0 0\nv 0 1 1\nv 0 0 0\nv 1 0 0\nf 1 2 3 4\n");
  expect_convert_refuses(file, {"faces", "passes through the point (0, 0, 0) twice"});
}

// fuzz_surface crash-66889ef1 (a binary PLY; here the same points as text): a closed cube whose
// vertex 2 lies on the edge from 0 to 1, with denormal noise in some coordinates. It passes our
// surface checks; TetGen 1.5.0 fails on it and crashes while unwinding (SEGV in ~memorypool, with
// or without sanitizers). TetGen now runs in a child process, so the crash is a refusal.
TEST(FuzzRegressions, TetGenCrashIsARefusal) {
  const fs::path file = write("collinear_corner.off",
                              "OFF\n8 12 0\n0 0 0\n1 0 3.587324068671532e-43\n0.7461013793945312 -0 0\n"
                              "1.7936620343357659e-41 1 0\n0 0 0.9609375\n1 0 1\n1 1 1\n0 1 1\n"
                              "3 0 3 2\n3 0 2 1\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
                              "3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n");
  expect_convert_refuses(file, {"TetGen could not mesh the surface: its process died of signal", "(tetgen -p180zQ)"});
  // The process that refused it still meshes the next surface: the closed unit cube.
  const fs::path cube = write("cube.off",
                              "OFF\n8 12 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
                              "3 0 3 2\n3 0 2 1\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
                              "3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n");
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({cube}, {}, report);
  EXPECT_GE(mesh.points.size(), 8u);
  EXPECT_FALSE(mesh.tets.empty());
  double volume = 0;
  for (const auto& t : mesh.tets)
    volume += metacell::signed_volume6(mesh.points[static_cast<std::size_t>(t[0])], mesh.points[static_cast<std::size_t>(t[1])],
                                       mesh.points[static_cast<std::size_t>(t[2])], mesh.points[static_cast<std::size_t>(t[3])]) / 6;
  EXPECT_NEAR(volume, 1.0, 1e-12);
}

// fuzz_vtk_xml crash-90b45f2d: an ASCII Int64 offsets value "20E24" was cast to int64 (UBSan:
// 2e+25 is outside the range of representable values).
TEST(FuzzRegressions, VtuAsciiIntegerOutOfRange) {
  const fs::path file = write("offsets.vtu",
                              "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\"><UnstructuredGrid>"
                              "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\"><Points>"
                              "<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 0 1 0 0 0 1</DataArray>"
                              "</Points><Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 2 3</DataArray>"
                              "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">20E24</DataArray>"
                              "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10</DataArray></Cells>"
                              "</Piece></UnstructuredGrid></VTKFile>\n");
  expect_convert_refuses(file, {"offsets", "'20E24' is not an integer in the array's range"});
}

// fuzz_container crash-23f38dc7: a container whose /VTKHDF/Offsets chunk index said its unfiltered
// chunk stores 64 bytes where the chunk needs 512. HDF5 1.10.8 then copied 328 bytes out of a 64-byte
// buffer (heap-buffer-overflow in H5VM_memcpyvv under verify). Now h5::require_stored_sizes refuses
// it before reading. The fuzzer's file had no metadata checksums, which the readers now refuse first,
// so the damage is rebuilt here in a container of today's format: Offsets is made in a file of HDF5's
// earliest format, with a version-1 B-tree chunk index (which records each chunk's size and has no
// checksum), copied into the container (as a forged file could hold it), and that size patched to 64.
TEST(FuzzRegressions, ContainerChunkStoringTooFewBytes) {
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({"synthetic:3"}, {}, report);
  const fs::path file = metacell::testing::scratch_dir("fuzz_regressions_test") / "short_chunk.hdf";
  metacell::format::WriteOptions options;
  options.overwrite = true;
  metacell::preprocess::write_container(mesh, file, {}, options, {});
  ASSERT_EQ(metacell::format::verify(file), "");
  const hsize_t rows = mesh.tets.size() + 1, chunk = 64;
  ASSERT_LE(rows, chunk);
  const fs::path old_format = file.parent_path() / "offsets_btree1.hdf";
  {
    const hid_t f = H5Fcreate(old_format.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hsize_t unlimited = H5S_UNLIMITED;
    const hid_t space = H5Screate_simple(1, &rows, &unlimited);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 1, &chunk);
    const hid_t d = H5Dcreate2(f, "Offsets", H5T_STD_I64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    ASSERT_GE(d, 0);
    std::vector<std::int64_t> offsets(rows);
    for (std::size_t i = 0; i < offsets.size(); ++i) offsets[i] = 4 * static_cast<std::int64_t>(i);
    EXPECT_GE(H5Dwrite(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, offsets.data()), 0);
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(f);
  }
  {
    const hid_t source = H5Fopen(old_format.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    ASSERT_GE(H5Ldelete(f, "/VTKHDF/Offsets", H5P_DEFAULT), 0);
    EXPECT_GE(H5Ocopy(source, "Offsets", f, "/VTKHDF/Offsets", H5P_DEFAULT, H5P_DEFAULT), 0);
    H5Fclose(f);
    H5Fclose(source);
  }
  ASSERT_EQ(metacell::format::verify(file), "") << "the rebuilt Offsets alone must pass";
  // The only version-1 B-tree of chunks (node type 1) in the file: signature, type, level, entries
  // used (2 bytes), two sibling addresses, then key 0 starting with the chunk's stored size (4 bytes).
  std::string bytes = metacell::testing::read_file(file);
  const std::size_t tree = bytes.find(std::string("TREE\x01", 5));
  ASSERT_NE(tree, std::string::npos);
  ASSERT_EQ(bytes.find(std::string("TREE\x01", 5), tree + 1), std::string::npos);
  std::uint32_t stored = 0;
  std::memcpy(&stored, bytes.data() + tree + 24, sizeof stored);
  ASSERT_EQ(stored, chunk * sizeof(std::int64_t));
  stored = 64;
  std::memcpy(bytes.data() + tree + 24, &stored, sizeof stored);
  metacell::testing::write_file(file, bytes);
  EXPECT_EQ(metacell::format::verify(file), "I13 data unreadable (corrupt chunk or checksum mismatch): /VTKHDF/Offsets");
}


// The fuzzer's original file for crash-23f38dc7 (kept gzipped in tests/fuzz/regressions), written
// before metadata checksums: now refused from its superblock version before HDF5 parses anything.
TEST(FuzzRegressions, ContainerWithoutMetadataChecksumsIsRefused) {
  const fs::path gz = fs::path(METACELL_SOURCE_DIR) / "tests/fuzz/regressions/container_unfiltered_short_chunk.hdf.gz";
  gzFile in = gzopen(gz.c_str(), "rb");
  ASSERT_NE(in, nullptr) << gz;
  std::string bytes;
  char buffer[1 << 14];
  for (int got; (got = gzread(in, buffer, sizeof buffer)) > 0;) bytes.append(buffer, static_cast<std::size_t>(got));
  gzclose(in);
  ASSERT_GT(bytes.size(), 10000u);
  const fs::path file = write("short_chunk_superblock0.hdf", bytes);
  const std::string expected = "superblock version 0: not a metacell container written with metadata checksums (re-ingest it)";
  EXPECT_EQ(metacell::format::verify(file), "I1 " + expected);
  try {
    metacell::format::ContainerReader reader(file);
    ADD_FAILURE() << "opened " << file;
  } catch (const metacell::format::FormatError& e) {
    EXPECT_EQ(std::string(e.what()), file.string() + ": " + expected);
  }
}

// fuzz_container crash-589d72b3: a container of today's format (all metadata checksummed) with one
// byte changed in the global heap that held the variable-length string attributes, which has no
// checksum: an object's size became 0xce59621000000004 and HDF5 1.10.8 copied that many bytes in
// H5HG_read (under H5Aread of FieldNames). The writer now stores fixed-length strings, and a
// variable-length string attribute is refused before HDF5 reads it.
TEST(FuzzRegressions, ContainerVariableLengthStringIsRefused) {
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({"synthetic:3"}, {}, report);
  const fs::path file = metacell::testing::scratch_dir("fuzz_regressions_test") / "vlen_string.hdf";
  metacell::format::WriteOptions options;
  options.overwrite = true;
  metacell::preprocess::write_container(mesh, file, {}, options, {});
  {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t root = H5Gopen2(f, "/MetaCell", H5P_DEFAULT);
    const hid_t attr = H5Aopen(root, "FieldNames", H5P_DEFAULT);
    const hid_t stored = H5Aget_type(attr);
    EXPECT_EQ(H5Tis_variable_str(stored), 0) << "the writer stores fixed-length strings";
    H5Tclose(stored);
    H5Aclose(attr);
    ASSERT_GE(H5Adelete(root, "FieldNames"), 0);
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t vlen = H5Acreate2(root, "FieldNames", type, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* value = "Radius";
    EXPECT_GE(H5Awrite(vlen, type, &value), 0);
    H5Aclose(vlen);
    H5Sclose(space);
    H5Tclose(type);
    H5Gclose(root);
    H5Fclose(f);
  }
  try {
    metacell::format::ContainerReader reader(file);
    ADD_FAILURE() << "opened a container with a variable-length string attribute";
  } catch (const metacell::format::FormatError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.string() + ": /MetaCell: attribute FieldNames is a variable-length string"), std::string::npos)
        << message;
  }
  EXPECT_NE(metacell::format::verify(file).find("attribute FieldNames is a variable-length string"), std::string::npos)
      << metacell::format::verify(file);
}

// fuzz_transfer_function crash-3d1db285: an RGB component of 4.3e125 in a Diverging map loaded, and
// the colour-space resampling turned it into non-finite colours.
TEST(FuzzRegressions, TransferFunctionColourOutOfRange) {
  expect_render_error(metacell::render::load_transfer_function,
                      write("huge_colour.json", R"([{"ColorSpace": "Diverging", "RGBPoints": [0, 0, 5.299, 4.3e125, 9, 0.706, 0.016, 0.15]}])"),
                      "/0/RGBPoints/2: colour components must be in [0, 1]");
}

// fuzz_vtk_legacy timeout-04a759b9: a 96-byte STRUCTURED_POINTS header, DIMENSIONS 6 2 23333 and no
// data, made 280k points and 580k tets (over 10 s under ASan); DIMENSIONS up to 4e9 points would
// have allocated ~100 GB. Points that cost the file nothing are built only for arrays it holds.
TEST(FuzzRegressions, StructuredPointsWithoutData) {
  const std::string head = "# vtk DataFile Version 3.0\nizmage\nASCII\nDATASET STRUCTURED_POINTS\n";
  const fs::path empty = write("no_data.vtk", head + "DIMENSIONS 6 2 23333");
  expect_convert_refuses(empty, {"line", "DATASET structured_points of 279996 points has no POINT_DATA or CELL_DATA arrays"});
  const fs::path big = write("big_no_data.vtk", head + "DIMENSIONS 1000 1000 4000\nSPACING 1 1 1\nORIGIN 0 0 0\n");
  expect_convert_refuses(big, {"of 4000000000 points has no POINT_DATA"});
  const fs::path few = write("few_values.vtk", head + "DIMENSIONS 1000 1000 100\nPOINT_DATA 3\nSCALARS s float\nLOOKUP_TABLE default\n1 2 3\n");
  expect_convert_refuses(few, {"POINT_DATA", "array s has 3 values for DIMENSIONS of 100000000 points"});
}

}  // namespace
