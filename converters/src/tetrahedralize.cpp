// tetrahedralize.cpp — any CellMesh to tets without cracks.
//
// Structured blocks: the alternating 5-tet split (hexahedron (i,j,k) takes one of the two 5-tet
// decompositions by the parity of i+j+k, so every face diagonal joins two points of even global
// parity and neighbours agree). Unstructured cells: every quad face is split along the diagonal
// through its smallest global point id (Dompierre et al. 1999), so two cells sharing a face always
// agree; the cell is then the cone from its smallest-id vertex over the faces not touching it
// (that vertex lies on all its own faces' diagonals): pyramid 2 tets, wedge 3, hexahedron 6.
// A non-convex cell whose cone would invert a tet is coned from a Steiner point at its vertex
// centroid over the same face triangles instead (ConversionReport::nonconvex_cells).
#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include "pipeline.hpp"
#include "reader_support.hpp"

namespace metacell {
namespace detail {
namespace {

using Tet = std::array<std::int64_t, 4>;

// ---- structured blocks ----

// Hexahedron corners by local bits: corner l = dx + 2*dy + 4*dz. Each table lists the 4 corner
// tets and then the central tet; all are positively oriented for a right-handed hexahedron.
// Even table: central tet on the even corners {0,3,5,6}; odd table: on {1,2,4,7}.
constexpr std::array<std::array<int, 4>, 5> kFiveTetsEven{{{1, 3, 0, 5}, {2, 0, 3, 6}, {4, 5, 0, 6}, {7, 3, 5, 6}, {0, 5, 3, 6}}};
constexpr std::array<std::array<int, 4>, 5> kFiveTetsOdd{{{0, 1, 2, 4}, {3, 2, 1, 7}, {5, 1, 4, 7}, {6, 4, 2, 7}, {1, 2, 4, 7}}};

std::int64_t block_point_count(const StructuredBlock& block) { return block.dims[0] * block.dims[1] * block.dims[2]; }

// Cells of a block as VTK counts them (a flat direction counts as one layer), which is how
// readers index cell fields.
std::int64_t block_cell_count(const StructuredBlock& block) {
  std::int64_t cells = 1;
  for (std::int64_t d : block.dims) cells *= std::max<std::int64_t>(d - 1, 1);
  return cells;
}

int flat_directions(const StructuredBlock& block) {
  return static_cast<int>(std::count_if(block.dims.begin(), block.dims.end(), [](std::int64_t d) { return d < 2; }));
}

void check_block(std::int64_t point_count, const StructuredBlock& block, std::size_t b) {
  for (std::int64_t d : block.dims)
    if (d < 1) throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " has a dimension < 1");
  if (block.point_offset < 0 || block.point_offset + block_point_count(block) > point_count)
    throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " points out of range");
  if (!block.iblank.empty() && static_cast<std::int64_t>(block.iblank.size()) != block_point_count(block))
    throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " iblank size differs from its points");
}

// Calls emit(tet, cell) for the tets of the block's hexahedra in k-layers [k_begin, k_end).
template <class Emit>
void split_block(const StructuredBlock& block, std::int64_t first_cell, std::int64_t k_begin, std::int64_t k_end,
                 ConversionReport& report, Emit emit) {
  const auto [ni, nj, nk] = block.dims;
  for (std::int64_t k = k_begin; k < std::min(k_end, nk - 1); ++k)
    for (std::int64_t j = 0; j + 1 < nj; ++j)
      for (std::int64_t i = 0; i + 1 < ni; ++i) {
        std::array<std::int64_t, 8> corner{};
        bool blanked = false;
        for (int l = 0; l < 8; ++l) {
          const std::int64_t local = (i + (l & 1)) + ni * ((j + ((l >> 1) & 1)) + nj * (k + ((l >> 2) & 1)));
          if (!block.iblank.empty() && block.iblank[static_cast<std::size_t>(local)] == 0) blanked = true;
          corner[static_cast<std::size_t>(l)] = block.point_offset + local;
        }
        if (blanked) {
          ++report.cells_dropped_blanked;
          continue;
        }
        const auto& table = (i + j + k) % 2 == 0 ? kFiveTetsEven : kFiveTetsOdd;
        const std::int64_t cell = first_cell + i + (ni - 1) * (j + (nj - 1) * k);
        for (const auto& t : table)
          emit(Tet{corner[static_cast<std::size_t>(t[0])], corner[static_cast<std::size_t>(t[1])],
                   corner[static_cast<std::size_t>(t[2])], corner[static_cast<std::size_t>(t[3])]},
               cell);
      }
}

// Every block, k-layer by k-layer: emit(tet, cell) per tet, layer_done() after each layer (so a
// streaming caller holds one layer's tets at a time).
template <class Emit, class LayerDone>
void split_blocks(const std::vector<StructuredBlock>& blocks, std::int64_t point_count, std::int64_t first_cell,
                  ConversionReport& report, Emit emit, LayerDone layer_done) {
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const StructuredBlock& block = blocks[b];
    check_block(point_count, block, b);
    const int flat = flat_directions(block);
    const std::int64_t count = block_cell_count(block);
    if (flat == 0) {
      report.cells_in_by_type["structured_hexahedron"] = report.cells_in_by_type["structured_hexahedron"] + count;
      for (std::int64_t k = 0; k + 1 < block.dims[2]; ++k) {
        split_block(block, first_cell, k, k + 1, report, emit);
        layer_done();
      }
    } else {
      // A flat block holds 2-D (or lower) cells: nothing to fill.
      static constexpr const char* kFlatNames[] = {"", "structured_quad", "structured_line", "structured_vertex"};
      report.cells_skipped_by_type[kFlatNames[flat]] += count;
    }
    report.cells_in += count;
    first_cell += count;
  }
}

// ---- unstructured cells ----

// Faces of the linear 3-D cells, each listed counter-clockwise seen from outside a cell with
// positive Jacobian (VTK's parametric coordinates). Quads have 4 entries, triangles 3 (then -1).
using Face = std::array<int, 4>;
constexpr std::array<Face, 6> kHexFaces{{{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};
constexpr std::array<Face, 5> kWedgeFaces{{{0, 2, 1, -1}, {3, 4, 5, -1}, {0, 1, 4, 3}, {0, 3, 5, 2}, {1, 2, 5, 4}}};
constexpr std::array<Face, 5> kPyramidFaces{{{0, 3, 2, 1}, {0, 1, 4, -1}, {1, 2, 4, -1}, {2, 3, 4, -1}, {3, 0, 4, -1}}};

// The corners of one linear 3-D cell (a voxel in hexahedron order) and its faces.
struct CellShape {
  std::array<std::int64_t, 8> corner{};
  std::size_t corners = 0;
  std::span<const Face> faces;  // empty for a tetrahedron: its one tet is the cell
  std::span<const std::int64_t> nodes() const { return std::span(corner).first(corners); }
};

// VTK's voxel numbers its corners like the structured bits (x fastest); the hexahedron goes
// around each face.
constexpr std::array<int, 8> kVoxelToHex{0, 1, 3, 2, 4, 5, 7, 6};

// The shape of a cell metacell can fill, or nothing (2-D, polyhedra, ...). Quadratic cells use
// their corner nodes, which VTK lists first.
std::optional<CellShape> cell_shape(std::uint8_t type, std::span<const std::int64_t> node) {
  auto shape = [&](std::size_t corners, std::span<const Face> faces) {
    if (node.size() < corners) throw std::invalid_argument("tetrahedralize: cell has too few nodes for its type");
    CellShape cell;
    cell.corners = corners;
    cell.faces = faces;
    std::copy_n(node.begin(), corners, cell.corner.begin());
    return cell;
  };
  switch (type) {
    case kTetra:
    case kQuadraticTetra:
      return shape(4, {});
    case kVoxel: {
      CellShape cell = shape(8, kHexFaces);
      for (std::size_t h = 0; h < 8; ++h) cell.corner[h] = node[static_cast<std::size_t>(kVoxelToHex[h])];
      return cell;
    }
    case kHexahedron:
    case kQuadraticHexahedron:
    case kTriquadraticHexahedron:
      return shape(8, kHexFaces);
    case kWedge:
    case kQuadraticWedge:
    case kBiquadraticQuadraticWedge:
      return shape(6, kWedgeFaces);
    case kPyramid:
    case kQuadraticPyramid:
      return shape(5, kPyramidFaces);
    default:
      return std::nullopt;
  }
}

// Calls visit(a, b, c) for every boundary triangle of the cell, counter-clockwise from outside;
// quads are split along the diagonal through their smallest global id, so every split of the
// cell that uses these triangles conforms to its neighbours.
template <class Visit>
void for_each_boundary_triangle(const CellShape& cell, Visit visit) {
  for (const Face& face : cell.faces) {
    const int corners = face[3] < 0 ? 3 : 4;
    auto at = [&](int q) { return cell.corner[static_cast<std::size_t>(face[static_cast<std::size_t>(q % corners)])]; };
    if (corners == 3) {
      visit(at(0), at(1), at(2));
      continue;
    }
    int m = 0;
    for (int q = 1; q < 4; ++q)
      if (at(q) < at(m)) m = q;
    visit(at(m), at(m + 1), at(m + 2));
    visit(at(m), at(m + 2), at(m + 3));
  }
}

// Cone from the cell's smallest-id vertex over the boundary triangles that do not contain it
// (it lies on the diagonals of all its own quads): pyramid 2 tets, wedge 3, hexahedron 6. Each
// tet (apex, a, b, c) with (a, b, c) counter-clockwise from outside is positively oriented.
void cone_from_smallest_vertex(const CellShape& cell, std::vector<Tet>& tets) {
  const std::span<const std::int64_t> node = cell.nodes();
  const std::int64_t apex = *std::min_element(node.begin(), node.end());
  for_each_boundary_triangle(cell, [&](std::int64_t a, std::int64_t b, std::int64_t c) {
    if (a != apex && b != apex && c != apex) tets.push_back({apex, a, b, c});
  });
}

using Point = std::array<double, 3>;

// The zero-volume rule of orient_and_classify(): |6V| <= 1e-14 L^3, L the longest edge.
bool is_zero_volume(double volume6, const std::array<const Point*, 4>& corner) {
  double longest2 = 0;
  for (std::size_t u = 0; u < 4; ++u)
    for (std::size_t v = u + 1; v < 4; ++v) {
      double d2 = 0;
      for (std::size_t k = 0; k < 3; ++k) d2 += ((*corner[u])[k] - (*corner[v])[k]) * ((*corner[u])[k] - (*corner[v])[k]);
      longest2 = std::max(longest2, d2);
    }
  return std::abs(volume6) <= 1e-14 * longest2 * std::sqrt(longest2);
}

// A cell with a repeated or coincident corner (a collapsed hexahedron standing for a wedge, ...)
// legitimately splits into some zero-volume tets.
bool has_coincident_corners(const CellShape& cell, const std::vector<Point>& points) {
  const std::span<const std::int64_t> node = cell.nodes();
  for (std::size_t u = 0; u < node.size(); ++u)
    for (std::size_t v = u + 1; v < node.size(); ++v)
      if (points[static_cast<std::size_t>(node[u])] == points[static_cast<std::size_t>(node[v])]) return true;
  return false;
}

// A cell whose volume is zero by the tet rule, L = its longest corner-to-corner distance.
bool is_flat(double volume6, const CellShape& cell, const std::vector<Point>& points) {
  const std::span<const std::int64_t> node = cell.nodes();
  double longest2 = 0;
  for (std::size_t u = 0; u < node.size(); ++u)
    for (std::size_t v = u + 1; v < node.size(); ++v) {
      const Point& p = points[static_cast<std::size_t>(node[u])];
      const Point& q = points[static_cast<std::size_t>(node[v])];
      longest2 = std::max(longest2, (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
    }
  return std::abs(volume6) <= 1e-14 * longest2 * std::sqrt(longest2);
}

// Signed volumes (times 6) of a split's tets; index `steiner` stands for the point `extra`.
std::vector<double> tet_volumes6(const std::vector<Tet>& tets, const std::vector<Point>& points, std::int64_t steiner,
                                 const Point& extra) {
  std::vector<double> volumes;
  for (const Tet& t : tets) {
    std::array<const Point*, 4> p{};
    for (std::size_t k = 0; k < 4; ++k) p[k] = t[k] == steiner ? &extra : &points[static_cast<std::size_t>(t[k])];
    volumes.push_back(signed_volume6(*p[0], *p[1], *p[2], *p[3]));
  }
  return volumes;
}

// Whether every tet of a split has the orientation of the cell (`sign`), none zero unless the
// cell itself is degenerate. A cell listed mirror-wise splits into all-negative tets: that is
// fine, orient_and_classify() flips them all without overlaps.
bool split_is_consistent(const std::vector<Tet>& tets, const std::vector<double>& volumes6, double sign,
                         bool degenerate_cell, const std::vector<Point>& points, std::int64_t steiner,
                         const Point& extra) {
  for (std::size_t t = 0; t < tets.size(); ++t) {
    if (sign * volumes6[t] < 0) return false;
    if (degenerate_cell) continue;
    std::array<const Point*, 4> p{};
    for (std::size_t k = 0; k < 4; ++k)
      p[k] = tets[t][k] == steiner ? &extra : &points[static_cast<std::size_t>(tets[t][k])];
    if (is_zero_volume(volumes6[t], p)) return false;
  }
  return true;
}

// How much volume (times 6) of a split points against the cell's orientation.
double wrong_way_volume6(const std::vector<double>& volumes6, double sign) {
  double wrong = 0;
  for (double v : volumes6) wrong += std::max(0.0, -sign * v);
  return wrong;
}

Point vertex_centroid(const CellShape& cell, const std::vector<Point>& points) {
  Point centroid{0, 0, 0};
  for (std::int64_t v : cell.nodes())
    for (std::size_t k = 0; k < 3; ++k) centroid[k] += points[static_cast<std::size_t>(v)][k];
  for (double& x : centroid) x /= static_cast<double>(cell.corners);
  return centroid;
}

// A point strictly inside the kernel of the cell's boundary triangulation (where every boundary
// triangle sees it on its inner side), or nothing when the kernel is empty or flat. The kernel is
// convex, an intersection of half-spaces (signed_volume6(x, a, b, c) = N.(a - x), N the triangle's
// normal): the mean of its vertices (feasible intersections of three triangle planes) lies inside.
std::optional<Point> kernel_point(const CellShape& cell, const std::vector<Point>& points, double sign) {
  struct Plane {
    Point normal;
    double offset;  // inside: sign * (offset - normal.x) >= 0
  };
  std::vector<Plane> planes;
  auto dot = [](const Point& u, const Point& v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; };
  auto cross = [](const Point& u, const Point& v) {
    return Point{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  };
  auto minus = [](const Point& u, const Point& v) { return Point{u[0] - v[0], u[1] - v[1], u[2] - v[2]}; };
  for_each_boundary_triangle(cell, [&](std::int64_t a, std::int64_t b, std::int64_t c) {
    const Point& pa = points[static_cast<std::size_t>(a)];
    const Point n = cross(minus(points[static_cast<std::size_t>(b)], pa), minus(points[static_cast<std::size_t>(c)], pa));
    if (dot(n, n) > 0) planes.push_back({n, dot(n, pa)});
  });
  const Point centroid = vertex_centroid(cell, points);
  double scale = 0;  // cell size, for the tolerances
  for (std::int64_t v : cell.nodes()) {
    const Point d = minus(points[static_cast<std::size_t>(v)], centroid);
    scale = std::max(scale, std::sqrt(dot(d, d)));
  }
  Point sum{0, 0, 0};
  int vertices = 0;
  for (std::size_t i = 0; i < planes.size(); ++i)
    for (std::size_t j = i + 1; j < planes.size(); ++j)
      for (std::size_t k = j + 1; k < planes.size(); ++k) {
        const Point &ni = planes[i].normal, &nj = planes[j].normal, &nk = planes[k].normal;
        const Point jk = cross(nj, nk), ki = cross(nk, ni), ij = cross(ni, nj);
        const double det = dot(ni, jk);
        if (std::abs(det) <= 1e-9 * std::sqrt(dot(ni, ni) * dot(nj, nj) * dot(nk, nk))) continue;  // no single point
        Point x{};
        for (std::size_t d = 0; d < 3; ++d)
          x[d] = (planes[i].offset * jk[d] + planes[j].offset * ki[d] + planes[k].offset * ij[d]) / det;
        const bool inside = std::all_of(planes.begin(), planes.end(), [&](const Plane& p) {
          return sign * (p.offset - dot(p.normal, x)) >= -1e-12 * std::sqrt(dot(p.normal, p.normal)) * scale;
        });
        if (!inside) continue;
        for (std::size_t d = 0; d < 3; ++d) sum[d] += x[d];
        ++vertices;
      }
  if (vertices == 0) return std::nullopt;
  for (double& x : sum) x /= vertices;
  return sum;
}

// Adds the Steiner point with every point field's mean over the cell's corners.
void add_steiner_point(const CellShape& cell, const Point& centroid, TetMesh& out) {
  out.points.push_back(centroid);
  for (PointField& field : out.fields) {
    double sum = 0;
    for (std::int64_t v : cell.nodes()) sum += field.values[static_cast<std::size_t>(v)];
    field.values.push_back(sum / static_cast<double>(cell.corners));
  }
}

// A non-convex cell (crushed hexahedron, twisted wedge) can make the vertex cone invert a tet;
// re-orienting it later would overlap the other tets of the cell. Such a cell is coned from a
// Steiner point over the same boundary triangles instead (hexahedron 12 tets, wedge 8, pyramid
// 6), so its neighbours still conform: its vertex centroid, else a point of its kernel. A cell
// with an empty kernel (folded faces) is star-shaped about no point: the split with less
// wrong-way volume is kept, signed (it still sums to the cell's volume), and counted.
// Returns true for such a cell: its negative tets must stay as they are.
bool resplit_if_nonconvex(const CellShape& cell, std::vector<Tet>& tets, TetMesh& out, ConversionReport& report) {
  if (cell.faces.empty()) return false;
  const Point unused{0, 0, 0};
  const std::vector<double> volumes6 = tet_volumes6(tets, out.points, -1, unused);
  double total6 = 0;
  for (double v : volumes6) total6 += v;
  if (is_flat(total6, cell, out.points)) return false;  // nothing to orient against
  const double sign = total6 > 0 ? 1.0 : -1.0;
  const bool degenerate = has_coincident_corners(cell, out.points);
  if (split_is_consistent(tets, volumes6, sign, degenerate, out.points, -1, unused)) return false;

  ++report.nonconvex_cells;
  Point centre = vertex_centroid(cell, out.points);
  const auto steiner = static_cast<std::int64_t>(out.points.size());
  std::vector<Tet> coned;
  for_each_boundary_triangle(cell, [&](std::int64_t a, std::int64_t b, std::int64_t c) { coned.push_back({steiner, a, b, c}); });
  std::vector<double> coned6 = tet_volumes6(coned, out.points, steiner, centre);
  if (!split_is_consistent(coned, coned6, sign, degenerate, out.points, steiner, centre)) {
    // Not star-shaped about its centroid: any point of the kernel will do, if there is one.
    const std::optional<Point> kernel = kernel_point(cell, out.points, sign);
    std::vector<double> kernel6;
    if (kernel) kernel6 = tet_volumes6(coned, out.points, steiner, *kernel);
    if (kernel && split_is_consistent(coned, kernel6, sign, degenerate, out.points, steiner, *kernel)) {
      centre = *kernel;
      ++report.kernel_steiner_cells;
    } else {
      ++report.nonstarshaped_cells;
      if (wrong_way_volume6(volumes6, sign) <= wrong_way_volume6(coned6, sign)) return true;
      add_steiner_point(cell, centre, out);
      tets = std::move(coned);
      return true;
    }
  }
  add_steiner_point(cell, centre, out);
  tets = std::move(coned);
  return false;
}

// Splits cell c into `tets` (cleared first); false when the cell is not a 3-D cell metacell fills
// (counted as skipped). `signed_split` tells a tangled cell whose negative tets must stay.
bool split_cell(std::uint8_t type, std::span<const std::int64_t> node, std::int64_t c, std::int64_t point_count, TetMesh& out,
                std::vector<Tet>& tets, bool& signed_split, ConversionReport& report) {
  for (std::int64_t v : node)
    if (v < 0 || v >= point_count)
      throw std::invalid_argument("tetrahedralize: cell " + std::to_string(c) + " uses point " + std::to_string(v) +
                                  " out of range");
  const std::optional<CellShape> cell = cell_shape(type, node);
  if (!cell) {
    ++report.cells_skipped_by_type[io::cell_type_name(type)];
    return false;
  }
  ++report.cells_in_by_type[io::cell_type_name(type)];
  tets.clear();
  signed_split = false;
  if (cell->faces.empty()) {
    tets.push_back({cell->corner[0], cell->corner[1], cell->corner[2], cell->corner[3]});
  } else {
    cone_from_smallest_vertex(*cell, tets);
    signed_split = resplit_if_nonconvex(*cell, tets, out, report);
  }
  return true;
}

// The cells of `cells` (types/offsets/connectivity), numbered from first_cell in messages:
// visit(cell index in `cells`, its tets, signed_split) for each one filled.
template <class Visit>
void split_cell_list(const CellMesh& cells, std::int64_t point_count, std::int64_t first_cell, TetMesh& out,
                     ConversionReport& report, Visit visit) {
  if (cells.types.empty()) return;
  if (cells.offsets.size() != cells.types.size() + 1)
    throw std::invalid_argument("tetrahedralize: offsets must have one entry more than types");
  std::vector<Tet> tets;
  for (std::size_t c = 0; c < cells.types.size(); ++c) {
    const std::int64_t begin = cells.offsets[c], end = cells.offsets[c + 1];
    const std::int64_t number = first_cell + static_cast<std::int64_t>(c);
    if (begin < 0 || end < begin || end > static_cast<std::int64_t>(cells.connectivity.size()))
      throw std::invalid_argument("tetrahedralize: cell " + std::to_string(number) + " has offsets out of range");
    const std::span<const std::int64_t> node(cells.connectivity.data() + begin, static_cast<std::size_t>(end - begin));
    bool signed_split = false;
    if (split_cell(cells.types[c], node, number, point_count, out, tets, signed_split, report)) visit(c, tets, signed_split);
  }
  report.cells_in += static_cast<std::int64_t>(cells.types.size());
}

void split_unstructured(const CellMesh& cells, TetMesh& out, std::vector<std::int64_t>& source, std::vector<bool>& keeps_sign,
                        ConversionReport& report) {
  split_cell_list(cells, static_cast<std::int64_t>(cells.points.size()), 0, out, report,
                  [&](std::size_t c, const std::vector<Tet>& tets, bool signed_split) {
                    for (const Tet& t : tets) {
                      out.tets.push_back(t);
                      source.push_back(static_cast<std::int64_t>(c));
                      keeps_sign.push_back(signed_split);
                    }
                  });
}

}  // namespace

void note_nonconvex_cells(ConversionReport& report) {
  if (report.nonconvex_cells > 0)
    report.notes.push_back(std::to_string(report.nonconvex_cells) + " non-convex cells (vertex cone inverted a tet); " +
                           std::to_string(report.nonconvex_cells - report.nonstarshaped_cells) +
                           " re-split about a Steiner point (" + std::to_string(report.kernel_steiner_cells) +
                           " of them a kernel point, not the centroid)");
  if (report.nonstarshaped_cells > 0)
    report.notes.push_back("warning: " + std::to_string(report.nonstarshaped_cells) +
                           " non-convex cells are not star-shaped about any point; their split keeps negative tets");
}

void reset_split_counters(std::int64_t points, ConversionReport& report) {
  // Readers may have counted their cells already (conv-b's drop 2-D cells while reading): the
  // counters describe this CellMesh, so they are set here, not added to.
  report.cells_in = 0;
  report.cells_in_by_type.clear();
  report.points_in = points;
  report.nonconvex_cells = 0;
  report.nonstarshaped_cells = 0;
  report.kernel_steiner_cells = 0;
}

void split_cell_chunk(const CellMesh& chunk, std::int64_t point_count, std::int64_t first_cell, TetMesh& vertices,
                      std::vector<std::array<std::int64_t, 4>>& tets, ConversionReport& report) {
  split_cell_list(chunk, point_count, first_cell, vertices, report,
                  [&](std::size_t, const std::vector<Tet>& cell_tets, bool) { tets.insert(tets.end(), cell_tets.begin(), cell_tets.end()); });
}

void split_blocks_in_layers(const std::vector<StructuredBlock>& blocks, std::int64_t point_count, ConversionReport& report,
                            const std::function<void(std::vector<std::array<std::int64_t, 4>>&)>& layer) {
  std::vector<Tet> tets;
  split_blocks(
      blocks, point_count, 0, report, [&](const Tet& tet, std::int64_t) { tets.push_back(tet); },
      [&] {
        layer(tets);
        tets.clear();
      });
}

TetMesh tetrahedralize_cells(const CellMesh& cells, ConversionReport& report, std::vector<std::int64_t>& tet_source_cell) {
  std::vector<bool> keeps_sign;
  return tetrahedralize_cells(cells, report, tet_source_cell, keeps_sign);
}

TetMesh tetrahedralize_cells(const CellMesh& cells, ConversionReport& report, std::vector<std::int64_t>& tet_source_cell,
                             std::vector<bool>& tet_keeps_sign) {
  reset_split_counters(static_cast<std::int64_t>(cells.points.size()), report);
  TetMesh out;
  out.points = cells.points;
  out.fields = cells.point_fields;
  for (const PointField& field : out.fields)
    if (field.values.size() != out.points.size())
      throw std::invalid_argument("tetrahedralize: point field " + field.name + " has the wrong length");
  tet_source_cell.clear();
  tet_keeps_sign.clear();
  split_unstructured(cells, out, tet_source_cell, tet_keeps_sign, report);
  note_nonconvex_cells(report);
  split_blocks(
      cells.blocks, static_cast<std::int64_t>(cells.points.size()), static_cast<std::int64_t>(cells.types.size()), report,
      [&](const Tet& tet, std::int64_t cell) {
        out.tets.push_back(tet);
        tet_source_cell.push_back(cell);
      },
      [] {});
  tet_keeps_sign.resize(out.tets.size(), false);
  report.tets_out = static_cast<std::int64_t>(out.tets.size());
  return out;
}

}  // namespace detail

// The public building block: point fields carried over; cell fields averaged to the points
// (volume-weighted) under their own name, or NAME_cell if a point field already has that name.
TetMesh tetrahedralize(const CellMesh& cells, ConversionReport& report) {
  std::vector<std::int64_t> source;
  TetMesh mesh = detail::tetrahedralize_cells(cells, report, source);
  for (const CellField& field : cells.cell_fields) {
    std::vector<double> per_tet(source.size());
    for (std::size_t t = 0; t < source.size(); ++t) {
      const auto cell = static_cast<std::size_t>(source[t]);
      if (cell >= field.values.size())
        throw std::invalid_argument("tetrahedralize: cell field " + field.name + " has too few values");
      per_tet[t] = field.values[cell];
    }
    PointField averaged;
    averaged.name = field.name;
    for (const PointField& existing : mesh.fields)
      if (existing.name == field.name) averaged.name = field.name + "_cell";
    averaged.values = detail::average_tet_values_to_points(mesh, per_tet);
    mesh.fields.push_back(std::move(averaged));
  }
  return mesh;
}

}  // namespace metacell
