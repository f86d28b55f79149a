// pipeline.hpp — internal: pieces of convert() shared between its source files (not readers).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "metacell/converters.hpp"

namespace metacell::detail {

// tetrahedralize() that also tells, for every tet, which input cell it came from (index into the
// CellMesh's cell fields: unstructured cells first, then block cells in block order). Cell fields
// are NOT carried: the caller averages them once the points are merged.
TetMesh tetrahedralize_cells(const CellMesh& cells, ConversionReport& report,
                             std::vector<std::int64_t>& tet_source_cell);
// The same, also telling for every tet whether it belongs to a cell not star-shaped about any
// point (ConversionReport::nonstarshaped_cells): its signed split must not be re-oriented.
TetMesh tetrahedralize_cells(const CellMesh& cells, ConversionReport& report,
                             std::vector<std::int64_t>& tet_source_cell, std::vector<bool>& tet_keeps_sign);

// The pieces of tetrahedralize_cells() for cells that arrive in chunks (convert_streamed): run in
// this order they give the same tets in the same order and the same report counts.
// 1. The report's cell counters start from zero; points_in = points.
void reset_split_counters(std::int64_t points, ConversionReport& report);
// 2. Unstructured cells (chunk's types/offsets/connectivity, numbered from first_cell in messages;
//    nodes index vertices.points[0, point_count)): their tets are appended to `tets`; the Steiner
//    points of non-convex cells are appended to `vertices` (points and fields).
void split_cell_chunk(const CellMesh& chunk, std::int64_t point_count, std::int64_t first_cell, TetMesh& vertices,
                      std::vector<std::array<std::int64_t, 4>>& tets, ConversionReport& report);
// 3. After the last unstructured cell: the notes on non-convex cells.
void note_nonconvex_cells(ConversionReport& report);
// 4. Structured blocks over `point_count` points (their cells are implicit), one k-layer of tets at
//    a time (the cell numbers of a streamed mesh are not needed: it carries no cell fields).
void split_blocks_in_layers(const std::vector<StructuredBlock>& blocks, std::int64_t point_count, ConversionReport& report,
                            const std::function<void(std::vector<std::array<std::int64_t, 4>>&)>& layer);

// orient_and_classify() that leaves the tets flagged in keeps_sign (indexed like mesh.tets, may
// be empty) as they are: flipping them would overlap the other tets of their cell.
void orient_and_classify(TetMesh& mesh, ConversionReport& report, const std::vector<bool>& keeps_sign);

// Per tet: removed (collapsed: a repeated vertex), kept as is (zero volume: |6V| <= 1e-14 L^3),
// or re-oriented (inverted); orient_one() applies that to one tet and counts it in the report.
enum class TetClass { positive, inverted, zero_volume, collapsed };
TetClass classify_tet(const std::vector<std::array<double, 3>>& points, const std::array<std::int64_t, 4>& tet);
bool orient_one(const std::vector<std::array<double, 3>>& points, std::array<std::int64_t, 4>& tet, ConversionReport& report);

// For every point, the lowest-index point with the same coordinates; and the fields of merged
// groups averaged (reported when members disagreed).
std::vector<std::int64_t> coincident_representatives(const std::vector<std::array<double, 3>>& points);
void merge_field_values(TetMesh& mesh, const std::vector<std::int64_t>& representative, ConversionReport& report);

// coincident_representatives() for a stream that appends points as it goes (the Steiner points of
// non-convex cells): after extend(points), representatives() equals coincident_representatives(points).
class CoincidentPoints {
 public:
  explicit CoincidentPoints(const std::vector<std::array<double, 3>>& points);
  void extend(const std::vector<std::array<double, 3>>& points);  // points = the originals, then appended ones
  const std::vector<std::int64_t>& representatives() const { return representative_; }

 private:
  std::vector<std::int64_t> order_;  // the original points by (coordinates, index)
  std::vector<std::int64_t> representative_;
  std::map<std::array<double, 3>, std::int64_t> appended_;  // first appended point at each place
};

// A mesh of 2-D cells made solid: triangles become wedges, quads hexahedra, offset by half the
// thickness (a point field's name, or a length) to each side of the sheet (extrude_shells.cpp).
CellMesh extrude_shells(const CellMesh& cells, const std::string& thickness, const std::filesystem::path& file,
                        ConversionReport& report);

// convert()'s front-door helpers, shared with convert_streamed().
std::string lower_extension(const std::filesystem::path& file);
void require_readable(const std::filesystem::path& file);
// Keeps the requested fields only (all point fields when none is requested; cell fields then go).
void select_fields(CellMesh& cells, const std::vector<std::string>& wanted, const std::filesystem::path& file);
// Puts the fields in the order the user asked for them.
void order_fields(TetMesh& mesh, const std::vector<std::string>& wanted);

// Volume-weighted average of per-tet values at the points: each tet gives |volume| * value to its
// four vertices. Points touched only by zero-volume tets get the plain mean of those tets' values.
std::vector<double> average_tet_values_to_points(const TetMesh& mesh, const std::vector<double>& tet_values);

// Whether storing the points as float32 would lose precision (see convert.cpp for the rule).
bool points_need_float64(const TetMesh& mesh);

// Plot3D: whether a (single) file is a Plot3D grid, binary or ASCII; used to tell a Plot3D .xyz
// grid from a scattered-points text .xyz.
bool looks_like_plot3d_grid(const std::filesystem::path& file);

// The Plot3D solution quantities stored as read (Density, MomentumX/Y/Z, StagnationEnergy); the
// other Plot3D point fields are derived from them.
bool is_plot3d_stored_field(const std::string& name);

}  // namespace metacell::detail
