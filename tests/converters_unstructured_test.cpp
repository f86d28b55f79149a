// converters_unstructured_test.cpp — VTK XML, Gmsh, TetGen and Exodus readers: real files through
// convert(), every encoding variant written here reads identically, and bad input is a clear
// InputError naming the file and the place.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "../converters/src/readers.hpp"
#include "metacell/converters.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::CellMesh;
using metacell::ConversionReport;
using metacell::ConvertOptions;
using metacell::InputError;
using Point = std::array<double, 3>;

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch_dir() { return metacell::testing::scratch_dir("converters_unstructured"); }

auto& write_bytes = metacell::testing::write_file;

auto& read_bytes = metacell::testing::read_file;

// --- independent volumes: divergence theorem over each cell's faces, quads split through their
// smallest point id (the crack-free rule), so the value does not depend on the tetrahedralizer. ---

double triangle_flux(const Point& a, const Point& b, const Point& c) {
  // (1/6) a . (b x c), the signed volume of the tet (origin, a, b, c)
  return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0;
}

// Faces with outward orientation (VTK node order); a quad is split along its smallest-id diagonal.
double cell_volume(const CellMesh& mesh, std::size_t c) {
  static const std::map<int, std::vector<std::vector<int>>> kFaces = {
      {10, {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}},
      {12, {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}},
      {13, {{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}}},
      {14, {{0, 3, 2, 1}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}}},
  };
  const std::int64_t* node = mesh.connectivity.data() + mesh.offsets[c];
  double volume = 0;
  for (const auto& face : kFaces.at(mesh.types[c])) {
    auto p = [&](int k) { return mesh.points[static_cast<std::size_t>(node[face[static_cast<std::size_t>(k)]])]; };
    if (face.size() == 3) {
      volume += triangle_flux(p(0), p(1), p(2));
      continue;
    }
    int first = 0;  // rotate so the smallest id comes first: diagonal 0-2 passes through it
    for (int k = 1; k < 4; ++k)
      if (node[face[static_cast<std::size_t>(k)]] < node[face[static_cast<std::size_t>(first)]]) first = k;
    auto q = [&](int k) { return p((first + k) % 4); };
    volume += triangle_flux(q(0), q(1), q(2)) + triangle_flux(q(0), q(2), q(3));
  }
  return std::abs(volume);  // orientation conventions differ between readers (VTK's wedge)
}

double cells_volume(const CellMesh& mesh) {
  double total = 0;
  for (std::size_t c = 0; c < mesh.types.size(); ++c) total += cell_volume(mesh, c);
  return total;
}

using metacell::testing::tets_volume;

const metacell::PointField* find_field(const CellMesh& mesh, const std::string& name) {
  for (const auto& f : mesh.point_fields)
    if (f.name == name) return &f;
  return nullptr;
}

using metacell::testing::expect_input_error;

void expect_same_cells(const CellMesh& a, const CellMesh& b) {
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.types, b.types);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.connectivity, b.connectivity);
  ASSERT_EQ(a.point_fields.size(), b.point_fields.size());
  for (std::size_t f = 0; f < a.point_fields.size(); ++f) {
    EXPECT_EQ(a.point_fields[f].name, b.point_fields[f].name);
    EXPECT_EQ(a.point_fields[f].values, b.point_fields[f].values) << a.point_fields[f].name;
  }
  ASSERT_EQ(a.cell_fields.size(), b.cell_fields.size());
  for (std::size_t f = 0; f < a.cell_fields.size(); ++f) {
    EXPECT_EQ(a.cell_fields[f].name, b.cell_fields[f].name);
    EXPECT_EQ(a.cell_fields[f].values, b.cell_fields[f].values);
  }
}

// ---------------------------------------------------------------------------------------------
// A small mixed mesh written by the tests: a unit-cube hexahedron, a wedge and a pyramid on it,
// a tetrahedron on top of the pyramid, and one boundary triangle (2-D, skipped by the readers).
struct TestMesh {
  std::vector<Point> points;
  std::vector<int> types;
  std::vector<std::vector<std::int64_t>> cells;
};

TestMesh test_mesh() {
  TestMesh m;
  m.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1},  // hex
              {2, 0, 0}, {2, 0, 1},                                                                        // wedge
              {0.5, 0.5, 2.25},                                                                            // pyramid apex
              {0.25, 0.75, 3.5}};                                                                          // tet apex
  m.types = {12, 13, 14, 10, 5};
  // The wedge's (0,1,2) turns counter-clockwise seen from its top, as Gmsh and Exodus order prisms.
  m.cells = {{0, 1, 2, 3, 4, 5, 6, 7}, {1, 8, 2, 5, 9, 6}, {4, 5, 6, 7, 10}, {5, 6, 10, 11}, {0, 1, 3}};
  return m;
}

double point_value(const Point& p) { return 3 * p[0] - 2 * p[1] + 0.5 * p[2] + 0.125; }

// ---------------------------------------------------------------------------------------------
// VTK XML writer for every encoding variant.

struct VtuVariant {
  std::string name;
  std::string format;  // ascii | binary | appended
  std::string encoding = "raw";  // appended: raw | base64
  bool zlib = false;
  bool header64 = false;
  bool big_endian = false;
  bool joint_base64 = false;  // header and data in one base64 stream (not what VTK does)
};

std::string base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t bits = 0;
    for (std::size_t k = 0; k < 3; ++k) bits = (bits << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    out += kAlphabet[(bits >> 18) & 63];
    out += kAlphabet[(bits >> 12) & 63];
    out += n > 1 ? kAlphabet[(bits >> 6) & 63] : '=';
    out += n > 2 ? kAlphabet[bits & 63] : '=';
  }
  return out;
}

template <class T>
std::string pack(T value, bool big_endian) {
  std::string bytes(sizeof(T), '\0');
  std::memcpy(bytes.data(), &value, sizeof(T));
  if (big_endian) std::reverse(bytes.begin(), bytes.end());
  return bytes;
}

struct TypedArray {
  std::string name;
  std::string type;
  int components;
  std::vector<double> values;
};

std::string pack_values(const TypedArray& a, bool big_endian) {
  std::string out;
  for (const double v : a.values) {
    if (a.type == "Int8") out += pack(static_cast<std::int8_t>(v), big_endian);
    else if (a.type == "UInt8") out += pack(static_cast<std::uint8_t>(v), big_endian);
    else if (a.type == "Int16") out += pack(static_cast<std::int16_t>(v), big_endian);
    else if (a.type == "UInt16") out += pack(static_cast<std::uint16_t>(v), big_endian);
    else if (a.type == "Int32") out += pack(static_cast<std::int32_t>(v), big_endian);
    else if (a.type == "UInt32") out += pack(static_cast<std::uint32_t>(v), big_endian);
    else if (a.type == "Int64") out += pack(static_cast<std::int64_t>(v), big_endian);
    else if (a.type == "UInt64") out += pack(static_cast<std::uint64_t>(v), big_endian);
    else if (a.type == "Float32") out += pack(static_cast<float>(v), big_endian);
    else out += pack(v, big_endian);
  }
  return out;
}

std::string header_word(std::uint64_t v, const VtuVariant& variant) {
  return variant.header64 ? pack<std::uint64_t>(v, variant.big_endian) : pack<std::uint32_t>(static_cast<std::uint32_t>(v), variant.big_endian);
}

// The encoded form of one array's binary payload (header + data), as text for the file.
std::string encode_payload(const std::string& data, const VtuVariant& variant, bool as_base64) {
  std::string header, body;
  if (!variant.zlib) {
    header = header_word(data.size(), variant);
    body = data;
  } else {
    const std::size_t block = 40;  // small blocks: several of them and a partial last one
    const std::size_t blocks = (data.size() + block - 1) / block;
    std::vector<std::string> compressed;
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::size_t n = std::min(block, data.size() - b * block);
      uLongf size = compressBound(static_cast<uLong>(n));
      std::string out(size, '\0');
      compress2(reinterpret_cast<Bytef*>(out.data()), &size, reinterpret_cast<const Bytef*>(data.data() + b * block), static_cast<uLong>(n), 6);
      out.resize(size);
      compressed.push_back(out);
    }
    const std::size_t last = data.size() % block;
    header = header_word(blocks, variant) + header_word(block, variant) + header_word(last, variant);
    for (const auto& c : compressed) {
      header += header_word(c.size(), variant);
      body += c;
    }
  }
  if (!as_base64) return header + body;
  return variant.joint_base64 ? base64(header + body) : base64(header) + base64(body);
}

std::string ascii_values(const TypedArray& a) {
  std::ostringstream s;
  s.precision(17);
  for (const double v : a.values) s << v << ' ';
  return s.str();
}

std::string write_vtu(const TestMesh& m, const VtuVariant& variant) {
  std::vector<TypedArray> point_data;
  const std::vector<std::string> kTypes = {"Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Float32", "Float64"};
  for (const std::string& type : kTypes) {
    TypedArray a{"as_" + type, type, 1, {}};
    for (std::size_t p = 0; p < m.points.size(); ++p) a.values.push_back(static_cast<double>((p * 7 + 3) % 100));
    point_data.push_back(a);
  }
  TypedArray scalar{"value", "Float64", 1, {}};
  TypedArray vector{"velocity", "Float32", 3, {}};
  for (const Point& p : m.points) {
    scalar.values.push_back(point_value(p));
    for (int c = 0; c < 3; ++c) vector.values.push_back(p[static_cast<std::size_t>(c)] * (c + 1) - 0.5);
  }
  point_data.push_back(scalar);
  point_data.push_back(vector);
  TypedArray cell_field{"material", "Int32", 1, {}};
  TypedArray offsets{"offsets", "Int64", 1, {}}, connectivity{"connectivity", "Int32", 1, {}}, types{"types", "UInt8", 1, {}};
  std::int64_t end = 0;
  for (std::size_t c = 0; c < m.cells.size(); ++c) {
    for (const auto n : m.cells[c]) connectivity.values.push_back(static_cast<double>(n));
    end += static_cast<std::int64_t>(m.cells[c].size());
    offsets.values.push_back(static_cast<double>(end));
    types.values.push_back(m.types[c]);
    cell_field.values.push_back(static_cast<double>(10 + c));
  }
  TypedArray points{"Points", "Float64", 3, {}};
  for (const Point& p : m.points) points.values.insert(points.values.end(), p.begin(), p.end());

  std::string appended;
  auto array_xml = [&](const TypedArray& a) {
    std::string xml = "<DataArray type=\"" + a.type + "\" Name=\"" + a.name + "\" NumberOfComponents=\"" +
                      std::to_string(a.components) + "\" format=\"" + variant.format + "\"";
    if (variant.format == "ascii") return xml + ">\n" + ascii_values(a) + "\n</DataArray>\n";
    const std::string data = pack_values(a, variant.big_endian);
    if (variant.format == "binary") return xml + ">\n" + encode_payload(data, variant, true) + "\n</DataArray>\n";
    xml += " offset=\"" + std::to_string(appended.size()) + "\"/>\n";
    appended += encode_payload(data, variant, variant.encoding == "base64");
    return xml;
  };
  std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"" +
                    std::string(variant.big_endian ? "BigEndian" : "LittleEndian") + "\" header_type=\"" +
                    (variant.header64 ? "UInt64" : "UInt32") + "\"" + (variant.zlib ? " compressor=\"vtkZLibDataCompressor\"" : "") +
                    ">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"" + std::to_string(m.points.size()) + "\" NumberOfCells=\"" +
                    std::to_string(m.cells.size()) + "\">\n<PointData>\n";
  for (const auto& a : point_data) xml += array_xml(a);
  xml += "</PointData>\n<CellData>\n" + array_xml(cell_field) + "</CellData>\n<Points>\n" + array_xml(points) +
         "</Points>\n<Cells>\n" + array_xml(connectivity) + array_xml(offsets) + array_xml(types) + "</Cells>\n</Piece>\n</UnstructuredGrid>\n";
  if (variant.format == "appended")
    xml += "<AppendedData encoding=\"" + variant.encoding + "\">\n   _" + appended + "\n</AppendedData>\n";
  return xml + "</VTKFile>\n";
}

std::vector<VtuVariant> vtu_variants() {
  return {
      {"ascii", "ascii"},
      {"binary", "binary"},
      {"binary_joint_stream", "binary", "raw", false, false, false, true},
      {"binary_uint64", "binary", "raw", false, true},
      {"binary_zlib", "binary", "raw", true},
      {"appended_raw", "appended", "raw"},
      {"appended_raw_uint64", "appended", "raw", false, true},
      {"appended_base64", "appended", "base64"},
      {"appended_base64_uint64_zlib", "appended", "base64", true, true},
      {"appended_raw_zlib", "appended", "raw", true},
      {"appended_raw_zlib_uint64_big_endian", "appended", "raw", true, true, true},
      {"appended_raw_big_endian", "appended", "raw", false, false, true},
      {"binary_big_endian_uint64", "binary", "raw", false, true, true},
  };
}

CellMesh read_vtu(const fs::path& file, const ConvertOptions& options = {}) {
  ConversionReport report;
  return metacell::detail::read_vtk_xml(file, options, report);
}

// ---------------------------------------------------------------------------------------------

TEST(VtkXml, CanVtuConvertsConformingWithTheCellsVolume) {
  const fs::path file = kData / "can.vtu";
  ConversionReport cells_report;
  const CellMesh cells = metacell::read_cells({file}, {}, cells_report);
  // The header of can.vtu: 6724 points, 4800 cells, all hexahedra (offsets step by 8).
  EXPECT_EQ(cells.points.size(), 6724u);
  ASSERT_EQ(cells.types.size(), 4800u);
  EXPECT_TRUE(std::all_of(cells.types.begin(), cells.types.end(), [](std::uint8_t t) { return t == 12; }));
  EXPECT_NE(find_field(cells, "DISPL_X"), nullptr);
  EXPECT_NE(find_field(cells, "DISPL_Magnitude"), nullptr);
  EXPECT_NE(find_field(cells, "ACCL_Z"), nullptr);
  ASSERT_EQ(cells.cell_fields.size(), 1u);
  EXPECT_EQ(cells.cell_fields[0].name, "EQPS");
  // Vector magnitude is the norm of the components, point by point.
  const auto* x = find_field(cells, "VEL_X");
  const auto* y = find_field(cells, "VEL_Y");
  const auto* z = find_field(cells, "VEL_Z");
  const auto* magnitude = find_field(cells, "VEL_Magnitude");
  ASSERT_TRUE(x && y && z && magnitude);
  for (std::size_t p = 0; p < cells.points.size(); p += 97)
    EXPECT_DOUBLE_EQ(magnitude->values[p], std::sqrt(x->values[p] * x->values[p] + y->values[p] * y->values[p] + z->values[p] * z->values[p]));

  ConversionReport report;
  ConvertOptions options;
  options.fields = {"EQPS"};
  const metacell::TetMesh tets = metacell::convert({file}, options, report);
  EXPECT_GT(metacell::check_conformity(tets), 0);
  const double expected = cells_volume(cells);
  EXPECT_GT(expected, 0);
  // 39 of can.vtu's crushed hexahedra are not convex (the vertex cone inverts a tet: counted
  // independently when this test was written). Those star-shaped about their centroid or some
  // kernel point are coned from it (12 tets instead of 6); the others have a folded boundary
  // triangulation (empty kernel) and keep a signed split. Either way no tet is re-oriented
  // into an overlap, so the signed total is the cells' volume.
  ConversionReport split_report;
  const metacell::TetMesh split = metacell::tetrahedralize(cells, split_report);
  EXPECT_EQ(split_report.nonconvex_cells, 39);
  EXPECT_GT(split_report.nonconvex_cells, split_report.nonstarshaped_cells);
  const std::size_t steiner_points = split.points.size() - 6724u;
  EXPECT_GE(steiner_points, static_cast<std::size_t>(split_report.nonconvex_cells - split_report.nonstarshaped_cells));
  EXPECT_EQ(split.tets.size(), 6u * 4800u + 6u * steiner_points);
  EXPECT_NEAR(tets_volume(split), expected, 1e-12 * std::abs(expected));
  EXPECT_EQ(report.nonconvex_cells, split_report.nonconvex_cells);
  EXPECT_EQ(report.tets_final, static_cast<std::int64_t>(tets.tets.size()));
  // convert() re-orients the inverted tets of the tangled cells: all positive, and the volume grows by
  // exactly twice what those tets took away.
  std::int64_t negative = 0;
  double negative_volume = 0;
  for (const auto& t : split.tets) {
    const double v = metacell::signed_volume6(split.points[static_cast<std::size_t>(t[0])], split.points[static_cast<std::size_t>(t[1])],
                                              split.points[static_cast<std::size_t>(t[2])], split.points[static_cast<std::size_t>(t[3])]) / 6.0;
    if (v < 0) { ++negative; negative_volume += v; }
  }
  EXPECT_GT(split_report.nonstarshaped_cells, 0);
  EXPECT_EQ(report.inverted_tets, negative);
  for (const auto& t : tets.tets)
    EXPECT_GE(metacell::signed_volume6(tets.points[static_cast<std::size_t>(t[0])], tets.points[static_cast<std::size_t>(t[1])],
                                       tets.points[static_cast<std::size_t>(t[2])], tets.points[static_cast<std::size_t>(t[3])]), 0.0);
  EXPECT_NEAR(tets_volume(tets), expected - 2 * negative_volume, 1e-12 * std::abs(expected));
  EXPECT_EQ(tets.fields.size(), 1u);
}

// --- non-convex cells: one cell each, made non-convex so that the cone from its smallest-id
// vertex inverts a tet, but star-shaped about its vertex centroid. ---

struct OneCell {
  std::uint8_t type;
  std::vector<Point> points;
  std::size_t boundary_triangles;
};

// The unit cube with its top face turned 60 degrees about the vertical axis through (0.5, 0.5).
std::vector<Point> twisted_cube(double degrees) {
  std::vector<Point> p = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const double a = degrees * std::acos(-1.0) / 180;
  for (std::size_t v = 4; v < 8; ++v) {
    const double x = p[v][0] - 0.5, y = p[v][1] - 0.5;
    p[v] = {0.5 + x * std::cos(a) - y * std::sin(a), 0.5 + x * std::sin(a) + y * std::cos(a), 1};
  }
  return p;
}

std::vector<OneCell> nonconvex_cells() {
  return {{12, twisted_cube(60), 12},
          {13, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.4, 0.4, 0.6}, {1, 0, 1}, {0, 1, 1}}, 8},
          {14, {{0, 0, 0}, {0.5, 0.4, 0.4}, {1, 1, 0}, {0, 1, 0}, {0.6, 0, 1.4}}, 6}};
}

CellMesh mesh_of(const std::vector<Point>& points, const std::vector<std::uint8_t>& types,
                 const std::vector<std::vector<std::int64_t>>& cells) {
  CellMesh mesh;
  mesh.points = points;
  mesh.offsets = {0};
  for (std::size_t c = 0; c < cells.size(); ++c) {
    mesh.types.push_back(types[c]);
    mesh.connectivity.insert(mesh.connectivity.end(), cells[c].begin(), cells[c].end());
    mesh.offsets.push_back(static_cast<std::int64_t>(mesh.connectivity.size()));
  }
  metacell::PointField field{"lin", "", {}, false};
  for (const Point& q : points) field.values.push_back(1 + 2 * q[0] - 3 * q[1] + 5 * q[2]);
  mesh.point_fields.push_back(field);
  mesh.cell_fields.push_back({"id", std::vector<double>(cells.size(), 7.0)});
  return mesh;
}

TEST(Tetrahedralize, NonConvexCellsAreConedFromTheirCentroid) {
  for (const OneCell& one : nonconvex_cells()) {
    SCOPED_TRACE(static_cast<int>(one.type));
    std::vector<std::int64_t> nodes(one.points.size());
    for (std::size_t v = 0; v < nodes.size(); ++v) nodes[v] = static_cast<std::int64_t>(v);
    const CellMesh cells = mesh_of(one.points, {one.type}, {nodes});
    const double volume = cells_volume(cells);

    ConversionReport report;
    const metacell::TetMesh tets = metacell::tetrahedralize(cells, report);
    EXPECT_EQ(report.nonconvex_cells, 1);
    EXPECT_EQ(report.nonstarshaped_cells, 0);
    EXPECT_EQ(report.notes.size(), 1u);
    ASSERT_EQ(tets.tets.size(), one.boundary_triangles);
    ASSERT_EQ(tets.points.size(), one.points.size() + 1);
    const auto steiner = static_cast<std::int64_t>(one.points.size());
    for (const auto& t : tets.tets) {
      EXPECT_EQ(t[0], steiner);
      EXPECT_GT(metacell::signed_volume6(tets.points[static_cast<std::size_t>(t[0])], tets.points[static_cast<std::size_t>(t[1])],
                                         tets.points[static_cast<std::size_t>(t[2])], tets.points[static_cast<std::size_t>(t[3])]),
                1e-3);
    }
    EXPECT_NEAR(tets_volume(tets), volume, 1e-14);
    // Every boundary triangle is one tet's face, none shared twice.
    EXPECT_EQ(metacell::check_conformity(tets), static_cast<std::int64_t>(one.boundary_triangles));
    // The Steiner point: mean of the corners, and so is its point field (a linear one here).
    Point centroid{0, 0, 0};
    for (const Point& q : one.points)
      for (std::size_t k = 0; k < 3; ++k) centroid[k] += q[k] / static_cast<double>(one.points.size());
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(tets.points.back()[k], centroid[k], 1e-15);
    ASSERT_EQ(tets.fields.size(), 2u);
    EXPECT_NEAR(tets.fields[0].values.back(), 1 + 2 * centroid[0] - 3 * centroid[1] + 5 * centroid[2], 1e-14);
    EXPECT_DOUBLE_EQ(tets.fields[1].values.back(), 7.0);  // the cell field, averaged to points
  }
}

TEST(Tetrahedralize, ConvexCellsKeepTheVertexCone) {
  ConversionReport report;
  const std::vector<Point> cube = twisted_cube(0);
  const metacell::TetMesh tets = metacell::tetrahedralize(mesh_of(cube, {12}, {{0, 1, 2, 3, 4, 5, 6, 7}}), report);
  EXPECT_EQ(report.nonconvex_cells, 0);
  EXPECT_EQ(tets.tets.size(), 6u);
  EXPECT_EQ(tets.points.size(), 8u);
  EXPECT_TRUE(report.notes.empty());
}

TEST(Tetrahedralize, NonConvexCellStaysConformingWithItsNeighbour) {
  // A twisted hexahedron (fallback) under a straight prism on its twisted top face (vertex cone).
  std::vector<Point> points = twisted_cube(60);
  for (std::size_t v = 4; v < 8; ++v) points.push_back({points[v][0], points[v][1], 2});
  const CellMesh cells = mesh_of(points, {12, 12}, {{0, 1, 2, 3, 4, 5, 6, 7}, {4, 5, 6, 7, 8, 9, 10, 11}});
  ConversionReport report;
  const metacell::TetMesh tets = metacell::tetrahedralize(cells, report);
  EXPECT_EQ(report.nonconvex_cells, 1);
  EXPECT_EQ(tets.tets.size(), 12u + 6u);
  // 10 outer quads = 20 triangles; a shared face triangulated differently would leave 4 more.
  EXPECT_EQ(metacell::check_conformity(tets), 20);
  EXPECT_NEAR(tets_volume(tets), cells_volume(cells), 1e-14);
}

TEST(VtkXml, EveryEncodingReadsIdentically) {
  const TestMesh m = test_mesh();
  CellMesh reference;
  for (const VtuVariant& variant : vtu_variants()) {
    SCOPED_TRACE(variant.name);
    const fs::path file = scratch_dir() / ("mesh_" + variant.name + ".vtu");
    write_bytes(file, write_vtu(m, variant));
    const CellMesh mesh = read_vtu(file);
    if (variant.name == "ascii") {
      reference = mesh;
      // The truth, checked once: 4 volume cells (the triangle is skipped), exact points and values.
      ASSERT_EQ(mesh.types.size(), 4u);
      EXPECT_EQ(mesh.types, (std::vector<std::uint8_t>{12, 13, 14, 10}));
      EXPECT_EQ(mesh.points, m.points);
      const auto* value = find_field(mesh, "value");
      ASSERT_NE(value, nullptr);
      for (std::size_t p = 0; p < m.points.size(); ++p) EXPECT_EQ(value->values[p], point_value(m.points[p]));
      for (const char* type : {"Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Float32", "Float64"}) {
        const auto* f = find_field(mesh, std::string("as_") + type);
        ASSERT_NE(f, nullptr) << type;
        for (std::size_t p = 0; p < m.points.size(); ++p) EXPECT_EQ(f->values[p], static_cast<double>((p * 7 + 3) % 100));
      }
      EXPECT_NE(find_field(mesh, "velocity_Y"), nullptr);
      ASSERT_EQ(mesh.cell_fields.size(), 1u);
      EXPECT_EQ(mesh.cell_fields[0].values, (std::vector<double>{10, 11, 12, 13}));
      // hex 1 + wedge 1/2 + pyramid (1.25 high over the unit square) + tet
      const double tet = std::abs(metacell::signed_volume6(m.points[5], m.points[6], m.points[10], m.points[11])) / 6;
      EXPECT_NEAR(cells_volume(mesh), 1 + 0.5 + 1.25 / 3 + tet, 1e-14);
      ConversionReport report;
      EXPECT_NEAR(tets_volume(metacell::tetrahedralize(mesh, report)), 1 + 0.5 + 1.25 / 3 + tet, 1e-14);
    } else {
      expect_same_cells(mesh, reference);
    }
  }
}

TEST(VtkXml, StructuredGridBecomesABlock) {
  std::ostringstream xml;
  xml << "<VTKFile type=\"StructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      << "<StructuredGrid WholeExtent=\"0 2 0 1 0 1\"><Piece Extent=\"0 2 0 1 0 1\">\n"
      << "<PointData><DataArray type=\"Float64\" Name=\"s\" format=\"ascii\">";
  std::vector<Point> points;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i) points.push_back({i * 0.5, j * 2.0, k * 1.0});
  for (const Point& p : points) xml << p[0] + p[1] + p[2] << ' ';
  xml << "</DataArray></PointData>\n<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">";
  for (const Point& p : points) xml << p[0] << ' ' << p[1] << ' ' << p[2] << ' ';
  xml << "</DataArray></Points></Piece></StructuredGrid></VTKFile>\n";
  const fs::path file = scratch_dir() / "grid.vts";
  write_bytes(file, xml.str());
  const CellMesh mesh = read_vtu(file);
  ASSERT_EQ(mesh.blocks.size(), 1u);
  EXPECT_EQ(mesh.blocks[0].dims, (std::array<std::int64_t, 3>{3, 2, 2}));
  EXPECT_EQ(mesh.points, points);  // i fastest
  ConversionReport report;
  const metacell::TetMesh tets = metacell::tetrahedralize(mesh, report);
  EXPECT_NEAR(tets_volume(tets), 1.0 * 2.0 * 1.0, 1e-14);
}

TEST(VtkXml, BadInputNamesFileAndPlace) {
  const TestMesh m = test_mesh();
  const fs::path dir = scratch_dir();
  const std::string raw = write_vtu(m, {"appended_raw", "appended", "raw"});
  const std::string zlib = write_vtu(m, {"binary_zlib", "binary", "raw", true});
  const std::string ascii = write_vtu(m, {"ascii", "ascii"});
  auto check = [&](const std::string& name, const std::string& content, const std::vector<std::string>& fragments,
                   const ConvertOptions& options = {}) {
    const fs::path file = dir / name;
    write_bytes(file, content);
    expect_input_error([&] { read_vtu(file, options); }, file, fragments);
  };
  // Truncated at several offsets: inside the XML, inside the appended data, just before the end.
  const std::size_t appended = raw.find('_', raw.find("<AppendedData"));
  check("truncated_xml.vtu", raw.substr(0, 200), {"byte offset"});
  check("truncated_appended.vtu", raw.substr(0, appended + 40), {"byte offset"});
  check("truncated_late.vtu", raw.substr(0, raw.size() - 60), {"byte offset"});
  check("not_xml.vtu", "hello world", {"byte offset"});
  check("wrong_root.vtu", "<Foo/>", {"VTKFile"});
  // A size header that disagrees with NumberOfPoints.
  std::string wrong_count = ascii;
  wrong_count.replace(wrong_count.find("NumberOfPoints=\"12\""), 19, "NumberOfPoints=\"13\"");
  check("wrong_count.vtu", wrong_count, {"DataArray", "values, expected"});
  std::string huge = raw;
  huge.replace(huge.find("NumberOfPoints=\"12\""), 19, "NumberOfPoints=\"900000000000\"");
  check("huge_count.vtu", huge, {"byte offset", "bytes"});
  // A connectivity entry out of range.
  std::string bad_index = ascii;
  const std::size_t conn = bad_index.find("Name=\"connectivity\"");
  const std::size_t first_value = bad_index.find('\n', conn) + 1;
  bad_index.replace(first_value, 1, "99");
  check("bad_index.vtu", bad_index, {"connectivity", "out of range"});
  // NaN coordinate.
  std::string nan_point = ascii;
  const std::size_t pts = nan_point.find('\n', nan_point.find("Name=\"Points\"")) + 1;
  nan_point.replace(pts, 1, "nan");
  check("nan_point.vtu", nan_point, {"Points", "NaN"});
  // Unsupported cell type (42 = polyhedron).
  std::string polyhedron = ascii;
  const std::size_t types = polyhedron.find('\n', polyhedron.find("Name=\"types\"")) + 1;
  polyhedron.replace(types, 2, "42");
  check("polyhedron.vtu", polyhedron, {"cell 0", "unsupported cell type 42"});
  // Corrupt zlib data: flip bytes inside the first compressed block's base64.
  std::string bad_zlib = zlib;
  const std::size_t block = bad_zlib.find('\n', bad_zlib.find("Name=\"as_Int8\"")) + 1 + 40;
  for (int k = 0; k < 8; ++k) bad_zlib[block + static_cast<std::size_t>(k)] = 'A';
  check("bad_zlib.vtu", bad_zlib, {"as_Int8", "zlib"});
  std::string lz4 = zlib;
  lz4.replace(lz4.find("vtkZLibDataCompressor"), 21, "vtkLZ4DataCompressor");
  check("lz4.vtu", lz4, {"unsupported compressor"});
  ConvertOptions unknown;
  unknown.fields = {"no_such_field"};
  check("unknown_field.vtu", ascii, {"no_such_field", "unknown field"}, unknown);
}

// ---------------------------------------------------------------------------------------------
// Gmsh writer: 2.2 and 4.1, ASCII and binary, with sparse node tags and a $NodeData view.

std::int64_t tag_of(std::size_t p) { return static_cast<std::int64_t>(10 + 3 * p); }  // sparse

int gmsh_type(int vtk) {
  switch (vtk) {
    case 10: return 4;
    case 12: return 5;
    case 13: return 6;
    case 14: return 7;
    default: return 2;  // triangle
  }
}

int gmsh_dimension(int vtk) { return vtk == 5 ? 2 : 3; }

std::string write_gmsh(const TestMesh& m, double version, bool binary) {
  std::ostringstream out;
  out.precision(17);
  auto i32 = [&](std::int32_t v) { out << pack(v, false); };
  auto u64 = [&](std::uint64_t v) { out << pack(v, false); };
  auto f64 = [&](double v) { out << pack(v, false); };
  out << "$MeshFormat\n" << (version > 3 ? "4.1" : "2.2") << ' ' << (binary ? 1 : 0) << " 8\n";
  if (binary) {
    i32(1);
    out << "\n";
  }
  out << "$EndMeshFormat\n";
  if (version > 3) {
    out << "$Entities\n0 0 0 1\n1 0 0 0 2 2 1 0 0\n$EndEntities\n";  // skipped by the reader
    out << "$Nodes\n";
    const std::size_t n = m.points.size();
    if (binary) {
      u64(2); u64(n); u64(static_cast<std::uint64_t>(tag_of(0))); u64(static_cast<std::uint64_t>(tag_of(n - 1)));
      // Two blocks: the first 5 nodes, then the rest.
      for (const auto& [first, last] : {std::pair<std::size_t, std::size_t>{0, 5}, {5, n}}) {
        i32(3); i32(1); i32(0); u64(last - first);
        for (std::size_t p = first; p < last; ++p) u64(static_cast<std::uint64_t>(tag_of(p)));
        for (std::size_t p = first; p < last; ++p) for (double c : m.points[p]) f64(c);
      }
      out << "\n";
    } else {
      out << "2 " << n << ' ' << tag_of(0) << ' ' << tag_of(n - 1) << "\n";
      for (const auto& [first, last] : {std::pair<std::size_t, std::size_t>{0, 5}, {5, n}}) {
        out << "3 1 0 " << last - first << "\n";
        for (std::size_t p = first; p < last; ++p) out << tag_of(p) << "\n";
        for (std::size_t p = first; p < last; ++p) out << m.points[p][0] << ' ' << m.points[p][1] << ' ' << m.points[p][2] << "\n";
      }
    }
    out << "$EndNodes\n$Elements\n";
    if (binary) {
      u64(m.cells.size()); u64(m.cells.size()); u64(1); u64(m.cells.size());
      for (std::size_t c = 0; c < m.cells.size(); ++c) {
        i32(gmsh_dimension(m.types[c])); i32(1); i32(gmsh_type(m.types[c])); u64(1);
        u64(c + 1);
        for (auto p : m.cells[c]) u64(static_cast<std::uint64_t>(tag_of(static_cast<std::size_t>(p))));
      }
      out << "\n";
    } else {
      out << m.cells.size() << ' ' << m.cells.size() << " 1 " << m.cells.size() << "\n";
      for (std::size_t c = 0; c < m.cells.size(); ++c) {
        out << gmsh_dimension(m.types[c]) << " 1 " << gmsh_type(m.types[c]) << " 1\n" << c + 1;
        for (auto p : m.cells[c]) out << ' ' << tag_of(static_cast<std::size_t>(p));
        out << "\n";
      }
    }
    out << "$EndElements\n";
  } else {
    out << "$Nodes\n" << m.points.size() << "\n";
    for (std::size_t p = 0; p < m.points.size(); ++p) {
      if (binary) {
        i32(static_cast<std::int32_t>(tag_of(p)));
        for (double c : m.points[p]) f64(c);
      } else {
        out << tag_of(p) << ' ' << m.points[p][0] << ' ' << m.points[p][1] << ' ' << m.points[p][2] << "\n";
      }
    }
    if (binary) out << "\n";
    out << "$EndNodes\n$Elements\n" << m.cells.size() << "\n";
    for (std::size_t c = 0; c < m.cells.size(); ++c) {
      if (binary) {
        i32(gmsh_type(m.types[c])); i32(1); i32(2);
        i32(static_cast<std::int32_t>(c + 1)); i32(99); i32(1);
        for (auto p : m.cells[c]) i32(static_cast<std::int32_t>(tag_of(static_cast<std::size_t>(p))));
      } else {
        out << c + 1 << ' ' << gmsh_type(m.types[c]) << " 2 99 1";
        for (auto p : m.cells[c]) out << ' ' << tag_of(static_cast<std::size_t>(p));
        out << "\n";
      }
    }
    if (binary) out << "\n";
    out << "$EndElements\n";
  }
  // A scalar view, points listed in reverse order.
  out << "$NodeData\n1\n\"temperature\"\n1\n0.0\n3\n0\n1\n" << m.points.size() << "\n";
  for (std::size_t q = m.points.size(); q-- > 0;) {
    if (binary) {
      i32(static_cast<std::int32_t>(tag_of(q)));
      f64(point_value(m.points[q]));
    } else {
      out << tag_of(q) << ' ' << point_value(m.points[q]) << "\n";
    }
  }
  if (binary) out << "\n";
  out << "$EndNodeData\n";
  return out.str();
}

CellMesh read_msh(const fs::path& file, ConversionReport& report) {
  return metacell::detail::read_gmsh(file, {}, report);
}

TEST(Gmsh, AllFourVariantsReadIdentically) {
  const TestMesh m = test_mesh();
  CellMesh reference;
  bool first = true;
  for (const double version : {2.2, 4.1})
    for (const bool binary : {false, true}) {
      SCOPED_TRACE(std::to_string(version) + (binary ? " binary" : " ascii"));
      const fs::path file = scratch_dir() / ("mesh_" + std::to_string(static_cast<int>(version * 10)) + (binary ? "_bin" : "_ascii") + ".msh");
      write_bytes(file, write_gmsh(m, version, binary));
      ConversionReport report;
      const CellMesh mesh = read_msh(file, report);
      EXPECT_EQ(report.cells_skipped_by_type["triangle"], 1);
      if (first) {
        first = false;
        reference = mesh;
        EXPECT_EQ(mesh.points, m.points);  // tags mapped back to the written order
        EXPECT_EQ(mesh.types, (std::vector<std::uint8_t>{12, 13, 14, 10}));
        std::vector<std::int64_t> expected;
        for (std::size_t c = 0; c < 4; ++c) expected.insert(expected.end(), m.cells[c].begin(), m.cells[c].end());
        EXPECT_EQ(mesh.connectivity, expected);
        const auto* temperature = find_field(mesh, "temperature");
        ASSERT_NE(temperature, nullptr);
        for (std::size_t p = 0; p < m.points.size(); ++p) EXPECT_EQ(temperature->values[p], point_value(m.points[p]));
      } else {
        expect_same_cells(mesh, reference);
      }
      // Through the whole pipeline: conforming, and the cells' volume.
      ConversionReport converted_report;
      const metacell::TetMesh tets = metacell::convert({file}, {}, converted_report);
      EXPECT_GT(metacell::check_conformity(tets), 0);
      EXPECT_NEAR(tets_volume(tets), cells_volume(reference), 1e-12 * cells_volume(reference));
    }
}

TEST(Gmsh, QuadraticTetIsReorderedToVtk) {
  // Gmsh tet10 edge nodes: 4:(0,1) 5:(1,2) 6:(2,0) 7:(0,3) 8:(2,3) 9:(1,3); VTK swaps the last two.
  const std::vector<Point> corners = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const int edges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {2, 3}, {1, 3}};
  std::ostringstream out;
  out << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n10\n";
  for (int p = 0; p < 4; ++p) out << p + 1 << ' ' << corners[p][0] << ' ' << corners[p][1] << ' ' << corners[p][2] << "\n";
  for (int e = 0; e < 6; ++e) {
    const Point& a = corners[edges[e][0]];
    const Point& b = corners[edges[e][1]];
    out << e + 5 << ' ' << (a[0] + b[0]) / 2 << ' ' << (a[1] + b[1]) / 2 << ' ' << (a[2] + b[2]) / 2 << "\n";
  }
  out << "$EndNodes\n$Elements\n1\n1 11 0 1 2 3 4 5 6 7 8 9 10\n$EndElements\n";
  const fs::path file = scratch_dir() / "tet10.msh";
  write_bytes(file, out.str());
  ConversionReport report;
  const CellMesh mesh = read_msh(file, report);
  ASSERT_EQ(mesh.types, (std::vector<std::uint8_t>{24}));
  // VTK order: node 8 is the midpoint of (1,3), node 9 of (2,3).
  EXPECT_EQ(mesh.points[static_cast<std::size_t>(mesh.connectivity[8])], (Point{0.5, 0, 0.5}));
  EXPECT_EQ(mesh.points[static_cast<std::size_t>(mesh.connectivity[9])], (Point{0, 0.5, 0.5}));
}

TEST(Gmsh, BadInputNamesFileAndPlace) {
  const TestMesh m = test_mesh();
  const std::string ascii = write_gmsh(m, 2.2, false);
  const std::string binary = write_gmsh(m, 4.1, true);
  const std::string binary22 = write_gmsh(m, 2.2, true);
  auto check = [&](const std::string& name, const std::string& content, const std::vector<std::string>& fragments) {
    const fs::path file = scratch_dir() / name;
    write_bytes(file, content);
    ConversionReport report;
    expect_input_error([&] { read_msh(file, report); }, file, fragments);
  };
  for (const std::size_t cut : {binary.find("$Nodes") + 30, binary.size() / 2, binary.size() - 30})
    check("truncated_" + std::to_string(cut) + ".msh", binary.substr(0, cut), {"byte offset"});
  for (const std::size_t cut : {std::size_t{70}, binary22.size() / 3})
    check("truncated22_" + std::to_string(cut) + ".msh", binary22.substr(0, cut), {"byte offset"});
  check("truncated_ascii.msh", ascii.substr(0, ascii.size() / 2), {"line"});
  check("no_magic.msh", "$Mesh\n", {"line 1", "$MeshFormat"});
  check("version.msh", "$MeshFormat\n3.0 0 8\n$EndMeshFormat\n", {"line 2", "version"});
  std::string endian = binary;
  endian[endian.find('\n', 12) + 1] = 7;  // the binary integer 1 becomes 7
  check("endian.msh", endian, {"byte offset", "not 1"});
  std::string count = ascii;
  count.replace(count.find("$Nodes\n12"), 9, "$Nodes\n13");
  check("count.msh", count, {"line"});
  std::string huge = binary22;
  huge.replace(huge.find("$Nodes\n12"), 9, "$Nodes\n99999999");
  check("huge.msh", huge, {"node count 99999999"});
  std::string tag = ascii;
  tag.replace(tag.find(" 2 99 1 10 "), 11, " 2 99 1 11 ");
  check("unknown_tag.msh", tag, {"element 0", "unknown node tag 11"});
  std::string type = ascii;
  type.replace(type.find("\n1 5 2 99 1"), 11, "\n1 93 2 99 1");
  check("type.msh", type, {"line", "unsupported element type 93"});
  std::string nan = ascii;
  nan.replace(nan.find("\n10 0 0 0\n"), 10, "\n10 nan 0 0\n");
  check("nan.msh", nan, {"line 6", "not"});
}

// ---------------------------------------------------------------------------------------------
// TetGen .node/.ele

TEST(TetGenFiles, NodeEleReadAsWritten) {
  // A unit cube split into 6 tets around the diagonal 0-6, numbered from 1, with one attribute.
  const std::vector<Point> p = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const std::vector<std::array<std::int64_t, 4>> tets = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
  std::ostringstream node, ele;
  node << "# cube\n8 3 1 1\n";
  for (std::size_t i = 0; i < p.size(); ++i) node << i + 1 << "  " << p[i][0] << ' ' << p[i][1] << ' ' << p[i][2] << "  " << point_value(p[i]) << " 0\n";
  ele << "6 4 1\n";
  for (std::size_t t = 0; t < tets.size(); ++t)
    ele << t + 1 << "  " << tets[t][0] + 1 << ' ' << tets[t][1] + 1 << ' ' << tets[t][2] + 1 << ' ' << tets[t][3] + 1 << "  " << t % 2 << "\n";
  const fs::path dir = scratch_dir();
  write_bytes(dir / "cube.node", node.str());
  write_bytes(dir / "cube.ele", ele.str());
  for (const fs::path& given : {dir / "cube.node", dir / "cube.ele"}) {
    ConversionReport report;
    const CellMesh mesh = metacell::detail::read_tetgen({given}, {}, report);
    EXPECT_EQ(mesh.points, p);
    std::set<std::array<std::int64_t, 4>> read, written(tets.begin(), tets.end());
    for (std::size_t c = 0; c < mesh.types.size(); ++c) {
      ASSERT_EQ(mesh.types[c], 10);
      read.insert({mesh.connectivity[4 * c], mesh.connectivity[4 * c + 1], mesh.connectivity[4 * c + 2], mesh.connectivity[4 * c + 3]});
    }
    EXPECT_EQ(read, written);
    const auto* attribute = find_field(mesh, "attribute0");
    ASSERT_NE(attribute, nullptr);
    for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(attribute->values[i], point_value(p[i]));
    ASSERT_EQ(mesh.cell_fields.size(), 1u);
    EXPECT_EQ(mesh.cell_fields[0].values, (std::vector<double>{0, 1, 0, 1, 0, 1}));
  }
  ConversionReport report;
  const metacell::TetMesh converted = metacell::convert({dir / "cube.node", dir / "cube.ele"}, {}, report);
  EXPECT_NEAR(tets_volume(converted), 1.0, 1e-14);
  EXPECT_EQ(metacell::check_conformity(converted), 12);  // 6 faces x 2 triangles
}

TEST(TetGenFiles, BadInputNamesFileAndPlace) {
  const fs::path dir = scratch_dir();
  const std::string node = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
  auto check = [&](const std::string& stem, const std::string& node_text, const std::string& ele_text, const fs::path& blamed,
                   const std::vector<std::string>& fragments) {
    write_bytes(dir / (stem + ".node"), node_text);
    write_bytes(dir / (stem + ".ele"), ele_text);
    ConversionReport report;
    expect_input_error([&] { metacell::detail::read_tetgen({dir / (stem + ".node")}, {}, report); }, dir / (stem + blamed.string()), fragments);
  };
  check("t_index", node, "1 4 0\n1 1 2 3 5\n", ".ele", {"line 2", "node index 5 out of range"});
  check("t_short", node.substr(0, 30), "1 4 0\n1 1 2 3 4\n", ".node", {"line 1", "point count 4 cannot fit"});
  check("t_count", "999999999 3 0 0\n1 0 0 0\n", "1 4 0\n1 1 2 3 4\n", ".node", {"line 1", "cannot fit"});
  check("t_nan", "4 3 0 0\n1 0 0 0\n2 inf 0 0\n3 0 1 0\n4 0 0 1\n", "1 4 0\n1 1 2 3 4\n", ".node", {"line 3", "not finite"});
  check("t_corners", node, "1 5 0\n1 1 2 3 4 4\n", ".ele", {"line 1", "4 or 10"});
  check("t_short2", "4 3 0 0\n1  0  0  0\n2  1  0  0\n3  0  1  0\n4  0  0\n", "1 4 0\n1 1 2 3 4\n", ".node", {"line", "end of file, expected coordinate"});
  check("t_seq", node, "1 4 0\n7 1 2 3 4\n", ".ele", {"line 2", "out of sequence"});
  fs::remove(dir / "t_alone.ele");
  write_bytes(dir / "t_alone.node", node);
  ConversionReport report;
  expect_input_error([&] { metacell::detail::read_tetgen({dir / "t_alone.node"}, {}, report); }, dir / "t_alone.ele", {"missing"});
}

// ---------------------------------------------------------------------------------------------
// Exodus II

TEST(Exodus, DiskOutRefConvertsConformingWithTheCellsVolume) {
  const fs::path file = kData / "disk_out_ref.ex2";
  ConversionReport cells_report;
  const CellMesh cells = metacell::read_cells({file}, {}, cells_report);
  // ncdump -h: num_nodes = 8499, num_elem = 7472 in one HEX8 block, 9 nodal variables, 1 time step.
  EXPECT_EQ(cells.points.size(), 8499u);
  ASSERT_EQ(cells.types.size(), 7472u);
  EXPECT_TRUE(std::all_of(cells.types.begin(), cells.types.end(), [](std::uint8_t t) { return t == 12; }));
  EXPECT_EQ(cells.point_fields.size(), 9u);
  EXPECT_NE(find_field(cells, "Temp"), nullptr);
  for (const auto& f : cells.point_fields) EXPECT_FALSE(f.name.empty());
  // Values as ncdump prints them (the file stores float): connect1's first element is
  // 143, 706, 3173, 1829, 6566, 6690, 7000, 6966 (1-based); coordx[7] = 0.998477042 (ncdump -p 9); Temp = 303.15 at node 1.
  EXPECT_EQ(std::vector<std::int64_t>(cells.connectivity.begin(), cells.connectivity.begin() + 8),
            (std::vector<std::int64_t>{142, 705, 3172, 1828, 6565, 6689, 6999, 6965}));
  EXPECT_EQ(cells.points[7][0], static_cast<double>(0.998477042f));
  EXPECT_EQ(find_field(cells, "Temp")->values[0], static_cast<double>(303.149994f));

  ConversionReport report;
  ConvertOptions options;
  options.fields = {"Temp"};
  const metacell::TetMesh tets = metacell::convert({file}, options, report);
  EXPECT_GT(metacell::check_conformity(tets), 0);
  const double expected = cells_volume(cells);
  EXPECT_GT(expected, 0);
  EXPECT_NEAR(tets_volume(tets), expected, 1e-12 * std::abs(expected));
}

TEST(Exodus, BadInputNamesFileAndPlace) {
  const fs::path dir = scratch_dir();
  const fs::path not_netcdf = dir / "not_netcdf.ex2";
  write_bytes(not_netcdf, "this is not a netCDF file at all\n");
  ConversionReport report;
  expect_input_error([&] { metacell::detail::read_exodus(not_netcdf, {}, report); }, not_netcdf, {"open"});
  const std::string real = read_bytes(kData / "disk_out_ref.ex2");
  for (const std::size_t cut : {std::size_t{100}, real.size() / 2, real.size() - 1000}) {
    const fs::path truncated = dir / ("truncated_" + std::to_string(cut) + ".ex2");
    write_bytes(truncated, real.substr(0, cut));
    expect_input_error([&] { metacell::detail::read_exodus(truncated, {}, report); }, truncated, {});
  }
  ConvertOptions step;
  step.timestep = 5;
  expect_input_error([&] { metacell::detail::read_exodus(kData / "disk_out_ref.ex2", step, report); }, kData / "disk_out_ref.ex2",
                     {"time_step", "time step 5"});
  ConvertOptions field;
  field.fields = {"Pressure_nonexistent"};
  expect_input_error([&] { metacell::detail::read_exodus(kData / "disk_out_ref.ex2", field, report); }, kData / "disk_out_ref.ex2",
                     {"Pressure_nonexistent", "unknown field"});
}

}  // namespace
