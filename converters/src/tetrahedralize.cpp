// tetrahedralize.cpp — any CellMesh to tets without cracks.
//
// Structured blocks: the alternating 5-tet split (hexahedron (i,j,k) takes one of the two 5-tet
// decompositions by the parity of i+j+k, so every face diagonal joins two points of even global
// parity and neighbours agree). Unstructured cells: every quad face is split along the diagonal
// through its smallest global point id (Dompierre et al. 1999), so two cells sharing a face always
// agree; the cell is then the cone from its smallest-id vertex over the faces not touching it
// (that vertex lies on all its own faces' diagonals): pyramid 2 tets, wedge 3, hexahedron 6.
#include <algorithm>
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

void check_block(const CellMesh& cells, const StructuredBlock& block, std::size_t b) {
  for (std::int64_t d : block.dims)
    if (d < 1) throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " has a dimension < 1");
  if (block.point_offset < 0 || block.point_offset + block_point_count(block) > static_cast<std::int64_t>(cells.points.size()))
    throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " points out of range");
  if (!block.iblank.empty() && static_cast<std::int64_t>(block.iblank.size()) != block_point_count(block))
    throw std::invalid_argument("tetrahedralize: block " + std::to_string(b) + " iblank size differs from its points");
}

void split_block(const StructuredBlock& block, std::int64_t first_cell, TetMesh& out, std::vector<std::int64_t>& source,
                 ConversionReport& report) {
  const auto [ni, nj, nk] = block.dims;
  for (std::int64_t k = 0; k + 1 < nk; ++k)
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
        for (const auto& t : table) {
          out.tets.push_back({corner[static_cast<std::size_t>(t[0])], corner[static_cast<std::size_t>(t[1])],
                              corner[static_cast<std::size_t>(t[2])], corner[static_cast<std::size_t>(t[3])]});
          source.push_back(cell);
        }
      }
}

void split_blocks(const CellMesh& cells, TetMesh& out, std::vector<std::int64_t>& source, ConversionReport& report) {
  std::int64_t first_cell = static_cast<std::int64_t>(cells.types.size());
  for (std::size_t b = 0; b < cells.blocks.size(); ++b) {
    const StructuredBlock& block = cells.blocks[b];
    check_block(cells, block, b);
    const int flat = flat_directions(block);
    const std::int64_t count = block_cell_count(block);
    if (flat == 0) {
      report.cells_in_by_type["structured_hexahedron"] = report.cells_in_by_type["structured_hexahedron"] + count;
      split_block(block, first_cell, out, source, report);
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

// Cone from the cell's smallest-id vertex over the faces that do not contain it; quads split
// along the diagonal through their smallest-id vertex. Each tet (apex, a, b, c) with (a, b, c)
// counter-clockwise from outside is positively oriented.
void cone_from_smallest_vertex(std::span<const std::int64_t> node, std::span<const Face> faces, std::vector<Tet>& tets) {
  const auto apex_local = static_cast<int>(std::min_element(node.begin(), node.end()) - node.begin());
  const std::int64_t apex = node[static_cast<std::size_t>(apex_local)];
  for (const Face& face : faces) {
    const int corners = face[3] < 0 ? 3 : 4;
    bool touches_apex = false;
    for (int q = 0; q < corners; ++q) touches_apex |= node[static_cast<std::size_t>(face[static_cast<std::size_t>(q)])] == apex;
    if (touches_apex) continue;
    auto at = [&](int q) { return node[static_cast<std::size_t>(face[static_cast<std::size_t>(q % corners)])]; };
    if (corners == 3) {
      tets.push_back({apex, at(0), at(1), at(2)});
      continue;
    }
    int m = 0;
    for (int q = 1; q < 4; ++q)
      if (at(q) < at(m)) m = q;
    tets.push_back({apex, at(m), at(m + 1), at(m + 2)});
    tets.push_back({apex, at(m), at(m + 2), at(m + 3)});
  }
}

// VTK's voxel numbers its corners like the structured bits (x fastest); the hexahedron goes
// around each face.
constexpr std::array<int, 8> kVoxelToHex{0, 1, 3, 2, 4, 5, 7, 6};

// Appends the tets of one cell; false when its type is not a 3-D cell metacell can fill.
// Quadratic cells use their corner nodes, which VTK lists first.
bool split_cell(std::uint8_t type, std::span<const std::int64_t> node, std::vector<Tet>& tets) {
  auto needs = [&](std::size_t count) {
    if (node.size() < count) throw std::invalid_argument("tetrahedralize: cell has too few nodes for its type");
  };
  switch (type) {
    case kTetra:
    case kQuadraticTetra:
      needs(4);
      tets.push_back({node[0], node[1], node[2], node[3]});
      return true;
    case kVoxel: {
      needs(8);
      std::array<std::int64_t, 8> hex{};
      for (std::size_t h = 0; h < 8; ++h) hex[h] = node[static_cast<std::size_t>(kVoxelToHex[h])];
      cone_from_smallest_vertex(hex, kHexFaces, tets);
      return true;
    }
    case kHexahedron:
    case kQuadraticHexahedron:
    case kTriquadraticHexahedron:
      needs(8);
      cone_from_smallest_vertex(node.first(8), kHexFaces, tets);
      return true;
    case kWedge:
    case kQuadraticWedge:
    case kBiquadraticQuadraticWedge:
      needs(6);
      cone_from_smallest_vertex(node.first(6), kWedgeFaces, tets);
      return true;
    case kPyramid:
    case kQuadraticPyramid:
      needs(5);
      cone_from_smallest_vertex(node.first(5), kPyramidFaces, tets);
      return true;
    default:
      return false;
  }
}

void split_unstructured(const CellMesh& cells, TetMesh& out, std::vector<std::int64_t>& source, ConversionReport& report) {
  if (cells.types.empty()) return;
  if (cells.offsets.size() != cells.types.size() + 1)
    throw std::invalid_argument("tetrahedralize: offsets must have one entry more than types");
  const auto point_count = static_cast<std::int64_t>(cells.points.size());
  std::vector<Tet> tets;
  for (std::size_t c = 0; c < cells.types.size(); ++c) {
    const std::int64_t begin = cells.offsets[c], end = cells.offsets[c + 1];
    if (begin < 0 || end < begin || end > static_cast<std::int64_t>(cells.connectivity.size()))
      throw std::invalid_argument("tetrahedralize: cell " + std::to_string(c) + " has offsets out of range");
    const std::span<const std::int64_t> node(cells.connectivity.data() + begin, static_cast<std::size_t>(end - begin));
    for (std::int64_t v : node)
      if (v < 0 || v >= point_count)
        throw std::invalid_argument("tetrahedralize: cell " + std::to_string(c) + " uses point " + std::to_string(v) +
                                    " out of range");
    const std::string name = io::cell_type_name(cells.types[c]);
    tets.clear();
    if (!split_cell(cells.types[c], node, tets)) {
      ++report.cells_skipped_by_type[name];
      continue;
    }
    ++report.cells_in_by_type[name];
    for (const Tet& t : tets) {
      out.tets.push_back(t);
      source.push_back(static_cast<std::int64_t>(c));
    }
  }
  report.cells_in += static_cast<std::int64_t>(cells.types.size());
}

}  // namespace

TetMesh tetrahedralize_cells(const CellMesh& cells, ConversionReport& report, std::vector<std::int64_t>& tet_source_cell) {
  // Readers may have counted their cells already (conv-b's drop 2-D cells while reading): the
  // counters describe this CellMesh, so they are set here, not added to.
  report.cells_in = 0;
  report.cells_in_by_type.clear();
  report.points_in = static_cast<std::int64_t>(cells.points.size());

  TetMesh out;
  out.points = cells.points;
  out.fields = cells.point_fields;
  for (const PointField& field : out.fields)
    if (field.values.size() != out.points.size())
      throw std::invalid_argument("tetrahedralize: point field " + field.name + " has the wrong length");
  tet_source_cell.clear();
  split_unstructured(cells, out, tet_source_cell, report);
  split_blocks(cells, out, tet_source_cell, report);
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
