// extrude_shells.cpp — 2-D shell meshes (sheet metal, blow-moulded plastic, membranes) become
// solids: each triangle a wedge, each quad a hexahedron, the sheet offset by half its thickness to
// either side along the point normals.
//
// Faces are first oriented consistently across each connected sheet (a shell file need not
// orient them), so the point normals average instead of cancelling. Neighbouring faces share
// their edge's offset points, so the prisms share whole side faces, and the tetrahedralizer's
// smallest-id diagonal rule keeps the split conforming. Point fields are copied to both layers.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <queue>
#include <string>
#include <vector>

#include "pipeline.hpp"
#include "reader_support.hpp"

namespace metacell::detail {
namespace {

using Vec = std::array<double, 3>;

struct Shell {
  std::vector<std::vector<std::int64_t>> faces;  // polygons, as read
  std::vector<std::int64_t> source_cell;         // the input cell each face comes from
};

// The polygons of the 2-D cells; strips become triangles. Lines and vertices are left out.
Shell shell_faces(const CellMesh& cells, const std::filesystem::path& file) {
  Shell shell;
  for (std::size_t c = 0; c + 1 < cells.offsets.size(); ++c) {
    const auto first = cells.connectivity.begin() + cells.offsets[c];
    const std::vector<std::int64_t> ids(first, cells.connectivity.begin() + cells.offsets[c + 1]);
    const auto type = cells.types[c];
    if (type == kTriangle || type == kQuad || type == kPolygon || type == kQuadraticTriangle || type == kQuadraticQuad) {
      const std::size_t corners = type == kQuadraticTriangle ? 3 : type == kQuadraticQuad ? 4 : ids.size();
      if (corners < 3 || corners > ids.size()) throw InputError(file, "cell " + std::to_string(c), "a polygon needs at least 3 points");
      shell.faces.emplace_back(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(corners));
      shell.source_cell.push_back(static_cast<std::int64_t>(c));
    } else if (type == kPixel && ids.size() == 4) {
      shell.faces.push_back({ids[0], ids[1], ids[3], ids[2]});
      shell.source_cell.push_back(static_cast<std::int64_t>(c));
    } else if (type == kTriangleStrip) {
      for (std::size_t k = 0; k + 2 < ids.size(); ++k) {
        shell.faces.push_back(k % 2 == 0 ? std::vector<std::int64_t>{ids[k], ids[k + 1], ids[k + 2]}
                                         : std::vector<std::int64_t>{ids[k + 1], ids[k], ids[k + 2]});
        shell.source_cell.push_back(static_cast<std::int64_t>(c));
      }
    } else if (type >= kTetra && type != kQuadraticEdge) {
      throw InputError(file, "cell " + std::to_string(c), "--shell-thickness needs a mesh of 2-D cells only (this one is 3-D)");
    }
  }
  return shell;
}

// Newell's normal: twice the area, along the right-hand normal, also for non-planar polygons.
Vec newell_normal(const std::vector<std::array<double, 3>>& points, const std::vector<std::int64_t>& face) {
  Vec n{0, 0, 0};
  for (std::size_t i = 0; i < face.size(); ++i) {
    const Vec& a = points[static_cast<std::size_t>(face[i])];
    const Vec& b = points[static_cast<std::size_t>(face[(i + 1) % face.size()])];
    n[0] += (a[1] - b[1]) * (a[2] + b[2]);
    n[1] += (a[2] - b[2]) * (a[0] + b[0]);
    n[2] += (a[0] - b[0]) * (a[1] + b[1]);
  }
  return n;
}

// Flips faces so that two faces sharing an edge run along it in opposite directions, sheet by
// sheet (breadth first from the lowest-numbered face). Returns how many faces were flipped;
// `conflicts` counts edges no orientation can satisfy (non-orientable or non-manifold sheets).
std::int64_t orient_consistently(std::vector<std::vector<std::int64_t>>& faces, std::int64_t& conflicts) {
  std::map<std::pair<std::int64_t, std::int64_t>, std::vector<std::size_t>> faces_of_edge;
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::size_t i = 0; i < faces[f].size(); ++i) {
      const std::int64_t a = faces[f][i], b = faces[f][(i + 1) % faces[f].size()];
      faces_of_edge[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  const auto runs_forward = [&](std::size_t f, std::int64_t a, std::int64_t b) {
    for (std::size_t i = 0; i < faces[f].size(); ++i)
      if (faces[f][i] == a && faces[f][(i + 1) % faces[f].size()] == b) return true;
    return false;
  };
  std::vector<char> done(faces.size(), 0);
  std::int64_t flipped = 0;
  conflicts = 0;
  for (std::size_t start = 0; start < faces.size(); ++start) {
    if (done[start]) continue;
    done[start] = 1;
    std::queue<std::size_t> queue;
    queue.push(start);
    while (!queue.empty()) {
      const std::size_t f = queue.front();
      queue.pop();
      for (std::size_t i = 0; i < faces[f].size(); ++i) {
        const std::int64_t a = faces[f][i], b = faces[f][(i + 1) % faces[f].size()];
        for (std::size_t g : faces_of_edge[{std::min(a, b), std::max(a, b)}]) {
          if (g == f) continue;
          const bool same_direction = runs_forward(g, a, b);
          if (!done[g]) {
            if (same_direction) {
              std::reverse(faces[g].begin(), faces[g].end());
              ++flipped;
            }
            done[g] = 1;
            queue.push(g);
          } else if (same_direction) {
            ++conflicts;
          }
        }
      }
    }
  }
  conflicts /= 2;  // each conflicting pair is met from both faces
  return flipped;
}

std::vector<double> thickness_values(const CellMesh& cells, const std::string& spec, const std::filesystem::path& file) {
  for (const PointField& f : cells.point_fields)
    if (f.name == spec) return f.values;
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(spec, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != spec.size() || !std::isfinite(value) || value <= 0) {
    std::string names;
    for (const PointField& f : cells.point_fields) names += (names.empty() ? "" : ", ") + f.name;
    throw InputError(file, "--shell-thickness", "'" + spec + "' is neither a point field (" + (names.empty() ? "none" : names) +
                                                    ") nor a positive number");
  }
  return std::vector<double>(cells.points.size(), value);
}

}  // namespace

CellMesh extrude_shells(const CellMesh& cells, const std::string& thickness_spec, const std::filesystem::path& file,
                        ConversionReport& report) {
  if (!cells.blocks.empty()) throw InputError(file, "", "--shell-thickness needs an unstructured mesh of 2-D cells");
  Shell shell = shell_faces(cells, file);
  if (shell.faces.empty()) throw InputError(file, "", "--shell-thickness: the mesh has no 2-D cells to extrude");
  const std::vector<double> thickness = thickness_values(cells, thickness_spec, file);
  std::int64_t conflicts = 0;
  const std::int64_t flipped = orient_consistently(shell.faces, conflicts);

  const std::size_t n = cells.points.size();
  std::vector<Vec> normal(n, Vec{0, 0, 0});
  std::vector<char> used(n, 0);
  for (const auto& face : shell.faces) {
    const Vec fn = newell_normal(cells.points, face);
    for (std::int64_t p : face) {
      for (int k = 0; k < 3; ++k) normal[static_cast<std::size_t>(p)][static_cast<std::size_t>(k)] += fn[static_cast<std::size_t>(k)];
      used[static_cast<std::size_t>(p)] = 1;
    }
  }
  CellMesh solid;
  solid.points.resize(2 * n);
  solid.points_were_float64 = cells.points_were_float64;
  for (std::size_t p = 0; p < n; ++p) {
    Vec offset{0, 0, 0};
    if (used[p]) {
      const double t = thickness[p];
      const Vec& v = normal[p];
      const double length = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      if (!std::isfinite(t) || t <= 0)
        throw InputError(file, "point " + std::to_string(p), "shell thickness " + std::to_string(t) + " is not positive");
      if (!(length > 0)) throw InputError(file, "point " + std::to_string(p), "the faces around it have no normal (zero area)");
      for (int k = 0; k < 3; ++k) offset[static_cast<std::size_t>(k)] = 0.5 * t * v[static_cast<std::size_t>(k)] / length;
    }
    for (int k = 0; k < 3; ++k) {
      solid.points[p][static_cast<std::size_t>(k)] = cells.points[p][static_cast<std::size_t>(k)] - offset[static_cast<std::size_t>(k)];
      solid.points[n + p][static_cast<std::size_t>(k)] = cells.points[p][static_cast<std::size_t>(k)] + offset[static_cast<std::size_t>(k)];
    }
  }
  for (const PointField& f : cells.point_fields) {
    PointField doubled = f;
    doubled.values.insert(doubled.values.end(), f.values.begin(), f.values.end());
    solid.point_fields.push_back(std::move(doubled));
  }

  // Polygons beyond quads are fanned into triangles first (the fan's diagonals lie inside the face).
  std::vector<std::int64_t> solid_source;
  solid.offsets.push_back(0);
  const auto add_cell = [&](std::uint8_t type, std::initializer_list<std::int64_t> ids, std::int64_t source) {
    solid.types.push_back(type);
    solid.connectivity.insert(solid.connectivity.end(), ids);
    solid.offsets.push_back(static_cast<std::int64_t>(solid.connectivity.size()));
    solid_source.push_back(source);
  };
  const auto top = [&](std::int64_t p) { return p + static_cast<std::int64_t>(n); };
  std::int64_t wedges = 0, hexahedra = 0;
  for (std::size_t f = 0; f < shell.faces.size(); ++f) {
    const auto& face = shell.faces[f];
    if (face.size() == 4) {
      // VTK hexahedron: (0,1,2,3) turns right-handed toward (4,5,6,7); the face's normal points to the top layer.
      add_cell(kHexahedron, {face[0], face[1], face[2], face[3], top(face[0]), top(face[1]), top(face[2]), top(face[3])},
               shell.source_cell[f]);
      ++hexahedra;
      continue;
    }
    for (std::size_t k = 1; k + 1 < face.size(); ++k) {
      const std::int64_t a = face[0], b = face[k], c = face[k + 1];
      // VTK wedge (as vtkWedge's parametric points are, whatever its class comment says): the base
      // (0,1,2) turns right-handed toward the top triangle (3,4,5).
      add_cell(kWedge, {a, b, c, top(a), top(b), top(c)}, shell.source_cell[f]);
      ++wedges;
    }
  }
  for (const CellField& field : cells.cell_fields) {
    CellField per_solid{field.name, {}};
    for (std::int64_t source : solid_source) per_solid.values.push_back(field.values.at(static_cast<std::size_t>(source)));
    solid.cell_fields.push_back(std::move(per_solid));
  }
  // The reader counted the 2-D cells as skipped; now they are the solid's cells.
  std::int64_t previous = -1;
  for (std::int64_t source : shell.source_cell) {
    if (source == previous) continue;  // a strip or polygon gave several faces
    previous = source;
    const std::string name = io::cell_type_name(cells.types[static_cast<std::size_t>(source)]);
    if (auto it = report.cells_skipped_by_type.find(name); it != report.cells_skipped_by_type.end() && --it->second <= 0)
      report.cells_skipped_by_type.erase(it);
  }
  report.notes.push_back("shells extruded by --shell-thickness " + thickness_spec + ": " + std::to_string(shell.faces.size()) +
                         " faces became " + std::to_string(wedges) + " wedges and " + std::to_string(hexahedra) +
                         " hexahedra (" + std::to_string(flipped) + " faces re-oriented to match their neighbours" +
                         (conflicts > 0 ? ", " + std::to_string(conflicts) + " edges where the sheet cannot be oriented consistently" : "") +
                         ")");
  return solid;
}

}  // namespace metacell::detail
