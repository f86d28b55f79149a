// surface_mesh.cpp — a closed triangle/polygon surface (STL, OBJ, PLY, OFF, .poly) meshed into
// tetrahedra by TetGen, with a point field from an expression in x, y, z or the unsigned distance to
// the meshed surface ("distance", the default; with --surface-repair wrap the wrap, so it is 0 on the
// mesh boundary either way).
//
// The surface is checked first — every edge used by exactly two faces, no two triangles crossing —
// so bad input gets a message naming the edge or the triangles and the opt-in repair
// (--surface-repair wrap: CGAL's alpha wrap, surface_wrap.cpp, which then replaces the surface). The
// self-intersection test is ours because Debian's TetGen 1.5.0 crashes while unwinding from its own
// self-intersection error; TetGen runs in a child process (isolated_call.hpp), so its other failures
// (an int exit code thrown, or a crash) become InputErrors here.
#include <tetgen.h>

#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "field_expression.hpp"
#include "isolated_call.hpp"
#include "reader_support.hpp"
#include "readers.hpp"
#include "surface_geometry.hpp"
#include "surface_readers.hpp"
#include "surface_wrap.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;

// tetgenio frees its arrays with delete[]: arrays made by make_unique<T[]> are released into it.
template <class T>
T* tetgen_array(std::size_t count) {
  return std::make_unique<T[]>(count).release();
}

void fill_tetgen_input(const PolygonSurface& surface, tetgenio& in) {
  in.firstnumber = 0;
  in.numberofpoints = static_cast<int>(surface.points.size());
  in.pointlist = tetgen_array<REAL>(3 * surface.points.size());
  for (std::size_t p = 0; p < surface.points.size(); ++p)
    for (int c = 0; c < 3; ++c) in.pointlist[3 * p + static_cast<std::size_t>(c)] = surface.points[p][static_cast<std::size_t>(c)];
  in.numberoffacets = static_cast<int>(surface.faces.size());
  in.facetlist = tetgen_array<tetgenio::facet>(surface.faces.size());
  for (std::size_t f = 0; f < surface.faces.size(); ++f) {
    tetgenio::facet& facet = in.facetlist[f];
    tetgenio::init(&facet);
    facet.numberofpolygons = 1;
    facet.polygonlist = tetgen_array<tetgenio::polygon>(1);
    tetgenio::polygon& polygon = facet.polygonlist[0];
    tetgenio::init(&polygon);
    polygon.numberofvertices = static_cast<int>(surface.faces[f].size());
    polygon.vertexlist = tetgen_array<int>(surface.faces[f].size());
    for (std::size_t k = 0; k < surface.faces[f].size(); ++k) polygon.vertexlist[k] = static_cast<int>(surface.faces[f][k]);
  }
  if (!surface.holes.empty()) {
    in.numberofholes = static_cast<int>(surface.holes.size());
    in.holelist = tetgen_array<REAL>(3 * surface.holes.size());
    for (std::size_t h = 0; h < surface.holes.size(); ++h)
      for (int c = 0; c < 3; ++c) in.holelist[3 * h + static_cast<std::size_t>(c)] = surface.holes[h][static_cast<std::size_t>(c)];
  }
}

std::string triangle_text(const PolygonSurface& surface, const std::array<std::int64_t, 3>& t) {
  std::ostringstream text;
  text.precision(9);
  for (int k = 0; k < 3; ++k) {
    const auto& p = surface.points[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])];
    text << (k ? ", " : "") << "(" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  }
  return text.str();
}

// Ends the refusals of a surface the wrap could repair.
const std::string kRepairHint = " (--surface-repair wrap meshes a watertight alpha wrap of it instead)";

void check_no_self_intersection(const PolygonSurface& surface, const fs::path& file, const std::string& hint) {
  const std::vector<std::array<std::int64_t, 3>> triangles = triangulate_faces(surface);
  const auto crossing = find_self_intersection(surface.points, triangles);
  if (crossing)
    throw InputError(file, "surface triangles " + std::to_string(crossing->first) + " and " + std::to_string(crossing->second),
                     "the surface intersects itself: triangle " + triangle_text(surface, triangles[crossing->first]) +
                         " crosses triangle " + triangle_text(surface, triangles[crossing->second]) + hint);
}

std::string tetgen_switches(const ConvertOptions& options) {
  // p180: keep every input facet as given. TetGen's default merges neighbours within 0.1 degree of
  // coplanar and re-triangulates them, which moves the boundary (Vase.stl lost 1e-8 of its volume).
  std::string switches = "p180zQ";
  if (options.tetgen_quality > 0) switches += "q" + std::to_string(options.tetgen_quality);
  if (options.tetgen_max_volume > 0) switches += "a" + std::to_string(options.tetgen_max_volume);
  return switches;
}

std::string tetgen_failure(int code) {
  switch (code) {
    case 1: return "TetGen ran out of memory";
    case 2: return "TetGen hit an internal error";
    case 3: return "the surface intersects itself (TetGen detected a self-intersection)";
    case 4: return "the surface has a feature too small for TetGen's tolerance";
    case 5: return "the surface has two nearly coincident facets";
    case 10: return "TetGen rejected the input surface as invalid";
    default: return "TetGen failed with exit code " + std::to_string(code);
  }
}

// TetGen 1.5.0 asserts (aborts the process) on a point set with zero extent along an axis; a closed
// surface lying in a plane (e.g. a doubly covered polygon) encloses no volume anyway.
void require_extent(const PolygonSurface& surface, const fs::path& file) {
  for (int axis = 0; axis < 3; ++axis) {
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& p : surface.points) {
      lo = std::min(lo, p[static_cast<std::size_t>(axis)]);
      hi = std::max(hi, p[static_cast<std::size_t>(axis)]);
    }
    if (!(hi > lo))
      throw InputError(file, "surface", std::string("the surface is flat (no extent in ") + "xyz"[axis] +
                                            "): it encloses no volume");
  }
}

// TetGen's output as the child process sends it: the point and tet counts, then the arrays.
static_assert(std::is_same_v<REAL, double>, "TetGen's points are sent as doubles");
struct TetgenMesh {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<int, 4>> tets;
};

// In the child: meshes the surface and writes the result; a TetGen error becomes an exception.
void tetrahedralize_and_send(const PolygonSurface& surface, std::string switches, const IsolatedWriter& write) {
  tetgenio in, out;
  fill_tetgen_input(surface, in);
  try {
    tetrahedralize(switches.data(), &in, &out);
  } catch (int code) {
    throw std::runtime_error(tetgen_failure(code));
  }
  if (out.numberoftetrahedra <= 0) throw std::runtime_error("TetGen produced no tetrahedra");
  const std::array<std::int64_t, 2> counts{out.numberofpoints, out.numberoftetrahedra};
  write({reinterpret_cast<const char*>(counts.data()), sizeof counts});
  write({reinterpret_cast<const char*>(out.pointlist), 3 * sizeof(REAL) * static_cast<std::size_t>(out.numberofpoints)});
  std::vector<std::array<int, 4>> tets(static_cast<std::size_t>(out.numberoftetrahedra));
  const auto corners = static_cast<std::size_t>(out.numberofcorners);
  for (std::size_t t = 0; t < tets.size(); ++t)
    for (std::size_t k = 0; k < 4; ++k) tets[t][k] = out.tetrahedronlist[corners * t + k];
  write({reinterpret_cast<const char*>(tets.data()), sizeof(tets[0]) * tets.size()});
}

// In the parent: the child's bytes back into arrays (false if they do not add up).
bool decode_tetgen_mesh(const std::string& bytes, TetgenMesh& mesh) {
  std::array<std::int64_t, 2> counts{};
  if (bytes.size() < sizeof counts) return false;
  std::memcpy(counts.data(), bytes.data(), sizeof counts);
  if (counts[0] < 0 || counts[1] < 0) return false;
  const auto points = static_cast<std::size_t>(counts[0]), tets = static_cast<std::size_t>(counts[1]);
  const std::size_t points_bytes = points * sizeof(mesh.points[0]), tets_bytes = tets * sizeof(mesh.tets[0]);
  if (bytes.size() != sizeof counts + points_bytes + tets_bytes) return false;
  mesh.points.resize(points);
  mesh.tets.resize(tets);
  std::memcpy(mesh.points.data(), bytes.data() + sizeof counts, points_bytes);
  std::memcpy(mesh.tets.data(), bytes.data() + sizeof counts + points_bytes, tets_bytes);
  return true;
}

// TetGen 1.5.0 crashes the process on some surfaces it refuses (it throws, then its destructors
// read uninitialised memory pools), and the cases cannot all be foreseen: it runs in a child
// process, so a crash there is one more way of refusing the surface.
TetgenMesh run_tetgen(const fs::path& file, const ConvertOptions& options, const PolygonSurface& surface) {
  const std::string switches = tetgen_switches(options);
  IsolatedResult result =
      run_isolated([&](const IsolatedWriter& write) { tetrahedralize_and_send(surface, switches, write); });
  TetgenMesh mesh;
  if (result.ok && !decode_tetgen_mesh(result.bytes, mesh)) result = {false, {}, "its process sent a malformed result"};
  if (!result.ok)
    throw InputError(file, "", "TetGen could not mesh the surface: " + result.failure + " (tetgen -" + switches + ")");
  return mesh;
}

// The point field: options.fields[0] as an expression, or "distance" (also the default).
PointField surface_field(const fs::path& file, const ConvertOptions& options, const PolygonSurface& surface,
                         const std::vector<std::array<double, 3>>& points) {
  const std::string name = options.fields.empty() ? "distance" : options.fields[0];
  PointField field;
  field.name = name;
  field.was_float64 = true;
  if (name == "distance") field.values = distance_to_surface(surface.points, triangulate_faces(surface), points);
  else field.values = evaluate_expression(name, points, file);
  return field;
}

std::string number_text(double value) {
  std::ostringstream text;
  text.precision(6);
  text << value;
  return text.str();
}

// The surface TetGen meshes: the input as it is (refused unless closed, manifold and free of
// self-intersections), or with --surface-repair wrap its alpha wrap.
PolygonSurface surface_to_mesh(const fs::path& file, const ConvertOptions& options, ConversionReport& report) {
  PolygonSurface input = read_surface(file);
  if (options.surface_repair == "none") {
    check_watertight(input, file, kRepairHint);
    check_no_self_intersection(input, file, kRepairHint);
    return input;
  }
  if (options.surface_repair != "wrap")
    throw std::invalid_argument("surface repair '" + options.surface_repair + "' is unknown (none | wrap)");
  if (!(options.wrap_alpha > 0) || !(options.wrap_offset > 0))
    throw std::invalid_argument("--wrap-alpha and --wrap-offset must be positive fractions of the bounding-box diagonal");
  const double diagonal = bounding_box_diagonal(input);
  if (!(diagonal > 0)) throw InputError(file, "surface", "the surface has no extent: nothing to wrap");
  PolygonSurface wrap = alpha_wrap(input, options.wrap_alpha, options.wrap_offset);
  report.notes.push_back("alpha wrap (CGAL): alpha " + number_text(options.wrap_alpha * diagonal) + " = " +
                         number_text(options.wrap_alpha) + " x diagonal " + number_text(diagonal) + ", offset " +
                         number_text(options.wrap_offset * diagonal) + ": " + std::to_string(input.points.size()) + " points, " +
                         std::to_string(input.faces.size()) + " faces -> " + std::to_string(wrap.points.size()) + " points, " +
                         std::to_string(wrap.faces.size()) + " triangles");
  // The wrap guarantees both; checked anyway so a CGAL surprise cannot reach TetGen.
  check_watertight(wrap, file);
  check_no_self_intersection(wrap, file, "");
  return wrap;
}

}  // namespace

CellMesh mesh_surface(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  if (options.fields.size() > 1)
    throw InputError(file, "fields", "a surface input takes one field (an expression in x, y, z, or \"distance\")");
  const PolygonSurface surface = surface_to_mesh(file, options, report);

  require_extent(surface, file);
  TetgenMesh meshed = run_tetgen(file, options, surface);

  CellMesh mesh;
  mesh.points = std::move(meshed.points);
  mesh.points_were_float64 = true;
  for (const auto& tet : meshed.tets) io::append_cell(mesh, kTetra, std::array<std::int64_t, 4>{tet[0], tet[1], tet[2], tet[3]});
  mesh.point_fields.push_back(surface_field(file, options, surface, mesh.points));
  report.reader = "surface-" + surface.format + "+tetgen";
  report.notes.push_back("tetgen -" + tetgen_switches(options) + ": " + std::to_string(surface.points.size()) +
                         " surface points, " + std::to_string(surface.faces.size()) + " faces -> " +
                         std::to_string(mesh.points.size()) + " points, " + std::to_string(meshed.tets.size()) + " tets");
  io::finish_cells(mesh, file, report);
  return mesh;
}

}  // namespace metacell::detail
