// converters_surface_test.cpp — closed surfaces (STL, OBJ, PLY, OFF, .poly) meshed by TetGen, field
// expressions and distances on them, and scattered points tetrahedralized by CGAL's Delaunay.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../converters/src/readers.hpp"
#include "../converters/src/surface_geometry.hpp"
#include "../converters/src/surface_readers.hpp"
#include "../converters/src/surface_wrap.hpp"
#include "metacell/converters.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using metacell::CellMesh;
using metacell::ConversionReport;
using metacell::ConvertOptions;
using metacell::InputError;
using Point = std::array<double, 3>;
using Triangle = std::array<int, 3>;

const fs::path kData = METACELL_SHARED_DATA;

fs::path scratch_dir() { return metacell::testing::scratch_dir("converters_surface"); }

auto& write_bytes = metacell::testing::write_file;

struct Surface {
  std::vector<Point> points;
  std::vector<Triangle> triangles;  // outward, counter-clockwise seen from outside
};

// Unit cube [0,1]^3.
Surface cube() {
  Surface s;
  s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : quads) {
    s.triangles.push_back({q[0], q[1], q[2]});
    s.triangles.push_back({q[0], q[2], q[3]});
  }
  return s;
}

// Rounds to float. volatile: GCC 12's SLP vectorizer drops a plain static_cast<float> round trip
// inside this loop at -O2 (checked with g++ 12.2).
double to_float(double v) {
  volatile float f = static_cast<float>(v);
  return f;
}

// An icosphere (radius ~1.5 about (0.25, -0.5, 2)), coordinates rounded to float so every format
// (binary STL stores float32) holds exactly the same surface.
Surface sphere(int subdivisions) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  Surface s;
  s.points = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  s.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  auto normalize = [](Point p) {
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    return Point{p[0] / n, p[1] / n, p[2] / n};
  };
  for (Point& p : s.points) p = normalize(p);
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto found = midpoint.find(key);
      if (found != midpoint.end()) return found->second;
      const Point& p = s.points[static_cast<std::size_t>(a)];
      const Point& q = s.points[static_cast<std::size_t>(b)];
      s.points.push_back(normalize({(p[0] + q[0]) / 2, (p[1] + q[1]) / 2, (p[2] + q[2]) / 2}));
      return midpoint[key] = static_cast<int>(s.points.size() - 1);
    };
    std::vector<Triangle> finer;
    for (const Triangle& tri : s.triangles) {
      const int a = middle(tri[0], tri[1]), b = middle(tri[1], tri[2]), c = middle(tri[2], tri[0]);
      finer.insert(finer.end(), {{tri[0], a, c}, {tri[1], b, a}, {tri[2], c, b}, {a, b, c}});
    }
    s.triangles = finer;
  }
  for (Point& p : s.points)
    for (int c = 0; c < 3; ++c)
      p[static_cast<std::size_t>(c)] = to_float(1.5 * p[static_cast<std::size_t>(c)] + (c == 0 ? 0.25 : c == 1 ? -0.5 : 2.0));
  return s;
}

// Divergence theorem over the input triangles.
double enclosed_volume(const Surface& s) {
  double v = 0;
  for (const Triangle& t : s.triangles) {
    const Point& a = s.points[static_cast<std::size_t>(t[0])];
    const Point& b = s.points[static_cast<std::size_t>(t[1])];
    const Point& c = s.points[static_cast<std::size_t>(t[2])];
    v += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  return v;
}

double tets_volume(const CellMesh& mesh) {
  double v = 0;
  for (std::size_t c = 0; c < mesh.types.size(); ++c) {
    EXPECT_EQ(mesh.types[c], 10);
    const std::int64_t* n = mesh.connectivity.data() + mesh.offsets[c];
    v += std::abs(metacell::signed_volume6(mesh.points[static_cast<std::size_t>(n[0])], mesh.points[static_cast<std::size_t>(n[1])],
                                           mesh.points[static_cast<std::size_t>(n[2])], mesh.points[static_cast<std::size_t>(n[3])])) / 6;
  }
  return v;
}

std::string number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::string stl_ascii(const Surface& s) {
  std::string out = "solid test\n";
  for (const Triangle& t : s.triangles) {
    out += "  facet normal 0 0 0\n    outer loop\n";
    for (int k : t) {
      const Point& p = s.points[static_cast<std::size_t>(k)];
      out += "      vertex " + number(p[0]) + " " + number(p[1]) + " " + number(p[2]) + "\n";
    }
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid test\n";
}

template <class T>
void put(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  out.append(raw, sizeof(T));
}

std::string stl_binary(const Surface& s) {
  std::string out = "solid but binary: the size decides";
  out.resize(80, ' ');
  put<std::uint32_t>(out, static_cast<std::uint32_t>(s.triangles.size()));
  for (const Triangle& t : s.triangles) {
    for (int k = 0; k < 3; ++k) put<float>(out, 0.0f);
    for (int k : t)
      for (double c : s.points[static_cast<std::size_t>(k)]) put<float>(out, static_cast<float>(c));
    put<std::uint16_t>(out, 0);
  }
  return out;
}

std::string obj(const Surface& s) {
  std::string out = "# test surface\no thing\n";
  for (const Point& p : s.points) out += "v " + number(p[0]) + " " + number(p[1]) + " " + number(p[2]) + "\n";
  out += "vn 0 0 1\n";
  for (const Triangle& t : s.triangles)  // mixed index styles, one of them relative
    out += "f " + std::to_string(t[0] + 1) + "//1 " + std::to_string(t[1] + 1) + "/1/1 " +
           std::to_string(t[2] - static_cast<int>(s.points.size())) + "\n";
  return out;
}

std::string off(const Surface& s) {
  std::string out = "OFF\n# comment\n" + std::to_string(s.points.size()) + " " + std::to_string(s.triangles.size()) + " 0\n";
  for (const Point& p : s.points) out += number(p[0]) + " " + number(p[1]) + " " + number(p[2]) + "\n";
  for (const Triangle& t : s.triangles) out += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n";
  return out;
}

std::string ply(const Surface& s, bool binary) {
  std::string out = std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") + " 1.0\ncomment test\n" +
                    "element vertex " + std::to_string(s.points.size()) + "\nproperty double x\nproperty double y\nproperty double z\n" +
                    "property uchar red\nelement face " + std::to_string(s.triangles.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Point& p : s.points) {
    if (binary) {
      for (double c : p) put<double>(out, c);
      put<std::uint8_t>(out, 200);
    } else {
      out += number(p[0]) + " " + number(p[1]) + " " + number(p[2]) + " 200\n";
    }
  }
  for (const Triangle& t : s.triangles) {
    if (binary) {
      put<std::uint8_t>(out, 3);
      for (int k : t) put<std::int32_t>(out, k);
    } else {
      out += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + "\n";
    }
  }
  return out;
}

// .poly with the cube's six quads as facets, numbered from 1.
std::string poly_cube() {
  const Surface c = cube();
  std::string out = "8 3 0 0\n";
  for (std::size_t p = 0; p < c.points.size(); ++p)
    out += std::to_string(p + 1) + " " + number(c.points[p][0]) + " " + number(c.points[p][1]) + " " + number(c.points[p][2]) + "\n";
  out += "6 0\n";
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : quads)
    out += "1\n4 " + std::to_string(q[0] + 1) + " " + std::to_string(q[1] + 1) + " " + std::to_string(q[2] + 1) + " " + std::to_string(q[3] + 1) + "\n";
  return out + "0\n";
}

std::vector<std::pair<std::string, std::string>> all_formats(const Surface& s) {
  return {{"stl", stl_ascii(s)}, {"stl", stl_binary(s)}, {"obj", obj(s)}, {"off", off(s)}, {"ply", ply(s, false)}, {"ply", ply(s, true)}};
}

CellMesh mesh_file(const fs::path& file, const ConvertOptions& options = {}) {
  ConversionReport report;
  return metacell::detail::mesh_surface(file, options, report);
}

using metacell::testing::expect_input_error;

const metacell::PointField& only_field(const CellMesh& mesh) {
  EXPECT_EQ(mesh.point_fields.size(), 1u);
  return mesh.point_fields.at(0);
}

// ---------------------------------------------------------------------------------------------

TEST(SurfaceMesh, CubeAndSphereInEveryFormatFillTheirVolume) {
  const std::vector<std::pair<std::string, Surface>> shapes = {{"cube", cube()}, {"sphere", sphere(2)}};
  for (const auto& [shape, surface] : shapes) {
    const double expected = enclosed_volume(surface);
    EXPECT_GT(expected, 0);
    int variant = 0;
    for (const auto& [ext, content] : all_formats(surface)) {
      const fs::path file = scratch_dir() / (shape + "_" + std::to_string(variant++) + "." + ext);
      SCOPED_TRACE(file.filename().string());
      write_bytes(file, content);
      const CellMesh mesh = mesh_file(file);
      EXPECT_GT(mesh.types.size(), 4u);
      EXPECT_NEAR(tets_volume(mesh), expected, 1e-9 * expected);
      // Every input vertex is a mesh point (STL's repeated corners merged: no more than the input).
      EXPECT_GE(mesh.points.size(), surface.points.size());
    }
  }
  const fs::path poly = scratch_dir() / "cube.poly";
  write_bytes(poly, poly_cube());
  EXPECT_NEAR(tets_volume(mesh_file(poly)), 1.0, 1e-12);
}

TEST(SurfaceMesh, ConvertGivesAConformingMeshOfTheVolume) {
  const Surface s = sphere(1);
  const fs::path file = scratch_dir() / "sphere_convert.stl";
  write_bytes(file, stl_binary(s));
  ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({file}, {}, report);
  double volume = 0;
  for (const auto& t : mesh.tets)
    volume += metacell::signed_volume6(mesh.points[static_cast<std::size_t>(t[0])], mesh.points[static_cast<std::size_t>(t[1])],
                                       mesh.points[static_cast<std::size_t>(t[2])], mesh.points[static_cast<std::size_t>(t[3])]) / 6;
  EXPECT_NEAR(volume, enclosed_volume(s), 1e-9 * enclosed_volume(s));
  // The boundary of the tet mesh is exactly the input triangulation (no Steiner points on it).
  EXPECT_EQ(metacell::check_conformity(mesh), static_cast<std::int64_t>(s.triangles.size()));
  ASSERT_EQ(mesh.fields.size(), 1u);
  EXPECT_EQ(mesh.fields[0].name, "distance");
}

TEST(SurfaceMesh, ExpressionFieldIsExactAndQualitySwitchesRefine) {
  const fs::path file = scratch_dir() / "cube_expression.off";
  write_bytes(file, off(cube()));
  ConvertOptions options;
  options.fields = {"x+2*y"};
  const CellMesh coarse = mesh_file(file, options);
  options.tetgen_quality = 1.5;
  options.tetgen_max_volume = 0.002;
  const CellMesh fine = mesh_file(file, options);
  EXPECT_GE(fine.types.size(), 500u);  // a0.002 in a unit cube: at least 500 tets
  EXPECT_GT(fine.types.size(), coarse.types.size());
  EXPECT_NEAR(tets_volume(fine), 1.0, 1e-12);
  const auto& field = only_field(fine);
  EXPECT_EQ(field.name, "x+2*y");
  for (std::size_t p = 0; p < fine.points.size(); ++p) EXPECT_EQ(field.values[p], fine.points[p][0] + 2 * fine.points[p][1]);
}

TEST(SurfaceMesh, DistanceFieldIsTheDistanceToTheCubeFaces) {
  const fs::path file = scratch_dir() / "cube_distance.ply";
  write_bytes(file, ply(cube(), true));
  ConvertOptions options;
  options.tetgen_max_volume = 0.005;
  const CellMesh mesh = mesh_file(file, options);
  const auto& field = only_field(mesh);
  EXPECT_EQ(field.name, "distance");
  int interior = 0;
  for (std::size_t p = 0; p < mesh.points.size(); ++p) {
    const Point& q = mesh.points[p];
    const double expected = std::min({q[0], 1 - q[0], q[1], 1 - q[1], q[2], 1 - q[2]});
    EXPECT_NEAR(field.values[p], expected, 1e-12);
    interior += expected > 1e-9;
  }
  EXPECT_GT(interior, 0);
}

TEST(SurfaceMesh, OpenNonManifoldAndSelfIntersectingSurfacesAreClearErrors) {
  const fs::path dir = scratch_dir();
  Surface open = cube();
  open.triangles.pop_back();
  write_bytes(dir / "open.stl", stl_ascii(open));
  expect_input_error([&] { mesh_file(dir / "open.stl"); }, dir / "open.stl",
                     {"not closed", "belong to one face", "(0, ", "--surface-repair wrap"});

  // Two cubes sharing one edge: that edge has four faces.
  Surface pair = cube();
  const Surface other = cube();
  for (const Point& p : other.points) pair.points.push_back({p[0] + 1, p[1] + 1, p[2]});
  for (const Triangle& t : other.triangles) pair.triangles.push_back({t[0] + 8, t[1] + 8, t[2] + 8});
  write_bytes(dir / "edge_pair.obj", obj(pair));
  expect_input_error([&] { mesh_file(dir / "edge_pair.obj"); }, dir / "edge_pair.obj", {"not manifold", "more than two faces"});

  // Two overlapping cubes: closed and manifold, but the surface intersects itself.
  Surface overlap = cube();
  for (const Point& p : other.points) overlap.points.push_back({p[0] + 0.5, p[1] + 0.25, p[2] + 0.375});
  for (const Triangle& t : other.triangles) overlap.triangles.push_back({t[0] + 8, t[1] + 8, t[2] + 8});
  write_bytes(dir / "overlap.off", off(overlap));
  expect_input_error([&] { mesh_file(dir / "overlap.off"); }, dir / "overlap.off", {"intersects itself"});
}

// Vase.stl is closed, manifold and free of self-intersections: it meshes. cow.obj is closed and
// manifold but intersects itself (e.g. its triangles 260 and 4706 cross; checked independently): it
// is refused with the clear error.
TEST(SurfaceMesh, SharedVaseMeshesAndCowIsRefusedAsTheyAre) {
  const fs::path vase = kData / "Vase.stl";
  const metacell::detail::PolygonSurface surface = metacell::detail::read_surface(vase);
  EXPECT_EQ(surface.faces.size(), 10910u);  // binary STL header: 10910 triangles
  Surface triangles;
  triangles.points = surface.points;
  for (const auto& t : metacell::detail::triangulate_faces(surface))
    triangles.triangles.push_back({static_cast<int>(t[0]), static_cast<int>(t[1]), static_cast<int>(t[2])});
  const double expected = std::abs(enclosed_volume(triangles));
  const CellMesh mesh = mesh_file(vase);
  EXPECT_NEAR(tets_volume(mesh), expected, 1e-9 * expected);

  const fs::path cow = kData / "cow.obj";
  expect_input_error([&] { mesh_file(cow); }, cow, {"surface triangles", "intersects itself", "crosses triangle", "--surface-repair wrap"});
}

// ---------------------------------------------------------------------------------------------
// Opt-in repair: CGAL's alpha wrap

Surface as_triangles(const metacell::detail::PolygonSurface& surface) {
  Surface out;
  out.points = surface.points;
  for (const auto& t : metacell::detail::triangulate_faces(surface))
    out.triangles.push_back({static_cast<int>(t[0]), static_cast<int>(t[1]), static_cast<int>(t[2])});
  return out;
}

// Generalized winding number of a closed surface about q (1 inside an outward surface, 0 outside):
// the triangles' solid angles (Van Oosterom & Strackee) over 4 pi.
double winding_number(const Surface& s, const Point& q) {
  auto sub = [](const Point& a, const Point& b) { return Point{a[0] - b[0], a[1] - b[1], a[2] - b[2]}; };
  auto dot = [](const Point& a, const Point& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  auto norm = [&](const Point& a) { return std::sqrt(dot(a, a)); };
  double total = 0;
  for (const Triangle& t : s.triangles) {
    const Point a = sub(s.points[static_cast<std::size_t>(t[0])], q), b = sub(s.points[static_cast<std::size_t>(t[1])], q);
    const Point c = sub(s.points[static_cast<std::size_t>(t[2])], q);
    const Point bxc{b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]};
    const double la = norm(a), lb = norm(b), lc = norm(c);
    total += 2 * std::atan2(dot(a, bxc), la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la);
  }
  return total / (4 * M_PI);
}

// What the wrap promises (CGAL manual, 3D Alpha Wrapping): a closed, manifold, intersection-free
// triangle surface, outward, whose vertices lie on the offset surface of the input and which
// strictly encloses the input (every input vertex has winding number 1).
void expect_valid_wrap(const metacell::detail::PolygonSurface& input, const metacell::detail::PolygonSurface& wrap,
                       double offset, const fs::path& file) {
  EXPECT_NO_THROW(metacell::detail::check_watertight(wrap, file));
  for (const auto& face : wrap.faces) ASSERT_EQ(face.size(), 3u);
  const Surface wrapped = as_triangles(wrap);
  EXPECT_FALSE(metacell::detail::find_self_intersection(wrap.points, metacell::detail::triangulate_faces(wrap)));
  EXPECT_GT(enclosed_volume(wrapped), 0);  // outward
  const std::vector<double> distance =
      metacell::detail::distance_to_surface(input.points, metacell::detail::triangulate_faces(input), wrap.points);
  for (const double d : distance) ASSERT_NEAR(d, offset, 0.02 * offset);
  for (const Point& p : input.points) ASSERT_NEAR(winding_number(wrapped, p), 1.0, 1e-6);
}

// cow.obj intersects itself: with --surface-repair wrap its alpha wrap is meshed, and the tets fill
// exactly the wrap (volume by the divergence theorem, its triangles are the mesh boundary).
TEST(SurfaceWrap, SelfIntersectingCowBecomesAWatertightWrapThatTetGenFills) {
  const fs::path cow = kData / "cow.obj";
  const metacell::detail::PolygonSurface input = metacell::detail::read_surface(cow);
  ConvertOptions options;
  options.surface_repair = "wrap";
  const double diagonal = metacell::detail::bounding_box_diagonal(input);
  const metacell::detail::PolygonSurface wrap = metacell::detail::alpha_wrap(input, options.wrap_alpha, options.wrap_offset);
  EXPECT_GT(wrap.faces.size(), 100u);
  expect_valid_wrap(input, wrap, options.wrap_offset * diagonal, cow);

  ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({cow}, options, report);
  EXPECT_EQ(report.reader, "surface-obj+alpha-wrap+tetgen");
  EXPECT_TRUE(std::any_of(report.notes.begin(), report.notes.end(), [&](const std::string& note) {
    return note.find("alpha wrap") != std::string::npos && note.find(std::to_string(wrap.faces.size()) + " triangles") != std::string::npos;
  }));
  // The wrap is deterministic: the same triangles bound the tet mesh.
  EXPECT_EQ(metacell::check_conformity(mesh), static_cast<std::int64_t>(wrap.faces.size()));
  double volume = 0;
  for (const auto& t : mesh.tets)
    volume += metacell::signed_volume6(mesh.points[static_cast<std::size_t>(t[0])], mesh.points[static_cast<std::size_t>(t[1])],
                                       mesh.points[static_cast<std::size_t>(t[2])], mesh.points[static_cast<std::size_t>(t[3])]) / 6;
  const double expected = enclosed_volume(as_triangles(wrap));
  EXPECT_NEAR(volume, expected, 1e-9 * expected);
  // Without quality switches TetGen adds no point: every point is a wrap vertex, and "distance" is
  // measured to the meshed surface (the wrap), so it is 0 on all of them.
  EXPECT_EQ(mesh.points.size(), wrap.points.size());
  ASSERT_EQ(mesh.fields.size(), 1u);
  EXPECT_EQ(mesh.fields[0].name, "distance");
  for (const double d : mesh.fields[0].values) ASSERT_LT(d, 1e-12 * diagonal);
}

// An open cube (one triangle missing) wrapped with an alpha larger than its hole: the wrap stays
// outside, so it holds the unit cube and lies inside the cube's offset solid.
TEST(SurfaceWrap, OpenCubeIsClosedByAWrapBetweenTheCubeAndItsOffset) {
  Surface open = cube();
  open.triangles.pop_back();
  const fs::path file = scratch_dir() / "open_wrap.obj";
  write_bytes(file, obj(open));
  ConvertOptions options;
  options.surface_repair = "wrap";
  options.wrap_alpha = 0.5;
  options.wrap_offset = 0.01;
  const metacell::detail::PolygonSurface input = metacell::detail::read_surface(file);
  const double d = options.wrap_offset * metacell::detail::bounding_box_diagonal(input);
  expect_valid_wrap(input, metacell::detail::alpha_wrap(input, options.wrap_alpha, options.wrap_offset), d, file);
  const double volume = tets_volume(mesh_file(file, options));
  EXPECT_GT(volume, 1.0);
  EXPECT_LT(volume, 1 + 6 * d + 3 * M_PI * d * d + 4 * M_PI / 3 * d * d * d);  // the offset solid's volume
}

TEST(SurfaceWrap, BadRepairOptionsAreRefused) {
  const fs::path file = scratch_dir() / "wrap_options.off";
  write_bytes(file, off(cube()));
  ConvertOptions options;
  options.surface_repair = "fill";
  EXPECT_THROW(mesh_file(file, options), std::invalid_argument);
  options.surface_repair = "wrap";
  options.wrap_alpha = 0;
  EXPECT_THROW(mesh_file(file, options), std::invalid_argument);
  options.wrap_alpha = 0.1;
  options.wrap_offset = -1;
  EXPECT_THROW(mesh_file(file, options), std::invalid_argument);
}

TEST(SurfaceMesh, BadSurfaceFilesNameFileAndPlace) {
  const fs::path dir = scratch_dir();
  auto check = [&](const std::string& name, const std::string& content, const std::vector<std::string>& fragments) {
    write_bytes(dir / name, content);
    expect_input_error([&] { mesh_file(dir / name); }, dir / name, fragments);
  };
  const std::string binary = stl_binary(cube());
  check("short.stl", binary.substr(0, 50), {"byte offset"});
  check("truncated.stl", binary.substr(0, binary.size() - 10), {"byte offset", "12 triangles"});
  const std::string ascii = stl_ascii(cube());
  check("truncated_ascii.stl", ascii.substr(0, ascii.size() / 2), {"line"});
  std::string nan = ascii;
  nan.replace(nan.find("vertex 0 0 0"), 12, "vertex 0 nan 0");
  check("nan.stl", nan, {"line 4", "not finite"});
  check("magic.off", "FOO\n1 1 0\n", {"line 1", "OFF"});
  check("count.off", "OFF\n99999999 1 0\n0 0 0\n", {"line 2", "vertex count 99999999"});
  check("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", {"line 4", "out of range"});
  const std::string ply_binary = ply(cube(), true);
  check("truncated.ply", ply_binary.substr(0, ply_binary.size() - 7), {"byte offset"});
  check("magic.ply", "plx\n", {"line 1", "PLY"});
  check("unknown.xyz3", "hello", {"unknown surface format"});
  ConvertOptions bad_expression;
  bad_expression.fields = {"x+*y"};
  write_bytes(dir / "expr.off", off(cube()));
  expect_input_error([&] { mesh_file(dir / "expr.off", bad_expression); }, dir / "expr.off", {"field expression 'x+*y'"});
  ConvertOptions unknown_variable;
  unknown_variable.fields = {"pressure"};
  expect_input_error([&] { mesh_file(dir / "expr.off", unknown_variable); }, dir / "expr.off", {"pressure"});
}

// ---------------------------------------------------------------------------------------------
// Scattered points

struct Cloud {
  std::vector<Point> points;
  std::vector<double> values;
};

Cloud random_cube_cloud(int count) {
  Cloud cloud;
  for (int corner = 0; corner < 8; ++corner) cloud.points.push_back({double(corner & 1), double((corner >> 1) & 1), double((corner >> 2) & 1)});
  std::mt19937 random(12345);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int p = 0; p < count; ++p) cloud.points.push_back({unit(random), unit(random), unit(random)});
  cloud.points.push_back(cloud.points[20]);  // a duplicate, merged
  for (const Point& p : cloud.points) cloud.values.push_back(std::sin(3 * p[0]) + p[1] * p[2]);
  return cloud;
}

TEST(Scattered, CsvAndXyzGiveADelaunayMeshOfTheHull) {
  const Cloud cloud = random_cube_cloud(400);
  std::string csv = "temp,X,y,z\n", xyz = "# x y z value\n";
  for (std::size_t p = 0; p < cloud.points.size(); ++p) {
    const Point& q = cloud.points[p];
    csv += number(cloud.values[p]) + "," + number(q[0]) + "," + number(q[1]) + "," + number(q[2]) + "\n";
    xyz += number(q[0]) + " " + number(q[1]) + "\t" + number(q[2]) + "  " + number(cloud.values[p]) + "\n";
  }
  const fs::path dir = scratch_dir();
  write_bytes(dir / "cloud.csv", csv);
  write_bytes(dir / "cloud.xyz", xyz);
  for (const auto& [file, field_name] : {std::pair<fs::path, std::string>{dir / "cloud.csv", "temp"}, {dir / "cloud.xyz", "value0"}}) {
    SCOPED_TRACE(file.filename().string());
    ConversionReport report;
    const CellMesh mesh = metacell::detail::read_scattered(file, {}, report);
    EXPECT_EQ(mesh.points.size(), cloud.points.size() - 1);
    EXPECT_EQ(report.merged_points, 1);
    EXPECT_NEAR(tets_volume(mesh), 1.0, 1e-12);
    for (std::size_t c = 0; c < mesh.types.size(); ++c) {  // CGAL's cells are positively oriented
      const std::int64_t* n = mesh.connectivity.data() + mesh.offsets[c];
      EXPECT_GT(metacell::signed_volume6(mesh.points[static_cast<std::size_t>(n[0])], mesh.points[static_cast<std::size_t>(n[1])],
                                         mesh.points[static_cast<std::size_t>(n[2])], mesh.points[static_cast<std::size_t>(n[3])]), 0);
    }
    ASSERT_EQ(mesh.point_fields.size(), 1u);
    EXPECT_EQ(mesh.point_fields[0].name, field_name);
    for (std::size_t p = 0; p < mesh.points.size(); ++p) EXPECT_EQ(mesh.point_fields[0].values[p], cloud.values[p]);
  }
  ConversionReport report;
  const metacell::TetMesh converted = metacell::convert({dir / "cloud.csv"}, {}, report);
  // Random points are strictly inside: the hull is the cube, each face two triangles.
  EXPECT_EQ(metacell::check_conformity(converted), 12);
}

TEST(Scattered, BadPointFilesNameFileAndPlace) {
  const fs::path dir = scratch_dir();
  auto check = [&](const std::string& name, const std::string& content, const std::vector<std::string>& fragments) {
    write_bytes(dir / name, content);
    ConversionReport report;
    expect_input_error([&] { metacell::detail::read_scattered(dir / name, {}, report); }, dir / name, fragments);
  };
  const std::string tet = "0 0 0 1\n1 0 0 2\n0 1 0 3\n0 0 1 4\n";
  check("noheader.csv", "a,b,c\n0,0,0\n", {"line 1", "no 'x' column"});
  check("word.csv", "x,y,z\n0,0,0\n1,0,0\n0,1,oops\n0,0,1\n", {"line 4", "'oops' is not a number"});
  check("columns.xyz", tet + "1 1 1\n", {"line 5", "columns"});
  check("nan.xyz", tet + "1 1 nan 5\n", {"line 5", "NaN"});
  check("flat.xyz", "0 0 0 1\n1 0 0 2\n0 1 0 3\n1 1 0 4\n", {"coplanar"});
  check("few.xyz", "0 0 0 1\n", {"fewer than 4 points"});
  ConvertOptions unknown;
  unknown.fields = {"temperature"};
  write_bytes(dir / "fields.xyz", tet);
  ConversionReport report;
  expect_input_error([&] { metacell::detail::read_scattered(dir / "fields.xyz", unknown, report); }, dir / "fields.xyz", {"temperature", "value0"});
}

}  // namespace
