// pipeline.hpp — internal: pieces of convert() shared between its source files (not readers).
#pragma once

#include <cstdint>
#include <filesystem>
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
