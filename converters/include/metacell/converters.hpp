// metacell/converters.hpp — real meshes in, conforming tetrahedra out.
//
// Every reader produces a CellMesh (points, cells of VTK types, point and cell fields); one
// tetrahedralizer turns any CellMesh into a conforming TetMesh, so cracks cannot depend on the
// reader. Structured grids (Plot3D, VTK structured) use the alternating 5-tet split.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace metacell {

// Bad input: the message reads "FILE: PLACE: WHAT" (place = line, byte offset, block, ...).
class InputError : public std::runtime_error {
 public:
  InputError(const std::filesystem::path& file, const std::string& place, const std::string& what);
};

struct PointField {
  std::string name;
  std::string units;           // empty when unknown
  std::vector<double> values;  // one per point
  bool was_float64 = false;    // the source stored it in double precision
};

struct CellField {
  std::string name;
  std::vector<double> values;  // one per cell
};

// VTK cell type numbers (vtkCellType.h); readers translate their own element types to these.
enum VtkCellType : std::uint8_t {
  kVertex = 1, kPolyVertex = 2, kLine = 3, kPolyLine = 4, kTriangle = 5, kTriangleStrip = 6,
  kPolygon = 7, kPixel = 8, kQuad = 9, kTetra = 10, kVoxel = 11, kHexahedron = 12, kWedge = 13,
  kPyramid = 14, kQuadraticEdge = 21, kQuadraticTriangle = 22, kQuadraticQuad = 23,
  kQuadraticTetra = 24, kQuadraticHexahedron = 25, kQuadraticWedge = 26, kQuadraticPyramid = 27,
  kTriquadraticHexahedron = 29, kBiquadraticQuadraticWedge = 32,
};

// A structured block (Plot3D, VTK structured/rectilinear/points): its points are
// CellMesh::points[point_offset + i + ni*(j + nj*k)]; tetrahedralized by the alternating 5-tet split.
struct StructuredBlock {
  std::array<std::int64_t, 3> dims{0, 0, 0};  // points per direction
  std::int64_t point_offset = 0;
  std::vector<std::int32_t> iblank;           // empty = all 1; 0 blanks a point (and its cells)
};

// A mesh of any cell types, as a reader found it: structured blocks and/or unstructured cells.
struct CellMesh {
  std::vector<StructuredBlock> blocks;
  std::vector<std::array<double, 3>> points;
  std::vector<std::uint8_t> types;        // VtkCellType per cell
  std::vector<std::int64_t> offsets;      // cell c uses connectivity[offsets[c] .. offsets[c+1])
  std::vector<std::int64_t> connectivity;
  std::vector<PointField> point_fields;
  std::vector<CellField> cell_fields;  // unstructured cells first, then block cells in block order
  bool points_were_float64 = false;
};

// A conforming, positively oriented tetrahedral mesh with point fields. Cells tangled in the input
// (not star-shaped about any point, ConversionReport::nonstarshaped_cells) have their inverted tets
// re-oriented, so there the tets overlap; the report says so.
struct TetMesh {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<std::int64_t, 4>> tets;
  std::vector<PointField> fields;
  bool points_need_float64 = false;  // float32 would lose precision (far from origin, tiny cells)
};

// What an ingest did, for the text and JSON reports.
struct ConversionReport {
  std::string reader;                       // e.g. "plot3d", "vtk-legacy", "vtu"
  std::int64_t points_in = 0;
  std::int64_t cells_in = 0;
  std::map<std::string, std::int64_t> cells_in_by_type;
  std::map<std::string, std::int64_t> cells_skipped_by_type;  // 2-D and unsupported cells
  std::int64_t cells_dropped_blanked = 0;    // Plot3D IBlank = 0
  std::int64_t merged_points = 0;            // coincident points merged
  std::int64_t tets_out = 0;                 // before degenerate handling
  std::int64_t degenerate_tets = 0;          // zero volume
  std::int64_t degenerate_tets_removed = 0;
  std::int64_t inverted_tets = 0;            // re-oriented
  std::int64_t points_out = 0;
  // Unstructured hexahedra, wedges and pyramids whose cone split had a non-positive tet: they are
  // coned from a Steiner point at their vertex centroid instead (same face triangulation).
  std::int64_t nonconvex_cells = 0;
  // Of those, cells not star-shaped about any point (folded faces): convert() keeps their signed
  // split, negative tets included, since re-orienting them would overlap tets; notes say so.
  std::int64_t nonstarshaped_cells = 0;
  // Of the non-convex cells, those not star-shaped about their centroid but about some other
  // point (found in the kernel of their boundary triangles), which is used as the Steiner point.
  std::int64_t kernel_steiner_cells = 0;
  std::int64_t tets_final = 0;               // in the returned mesh (after degenerates, refinement)
  std::int64_t points_final = 0;             // in the returned mesh (after merging, refinement)
  std::string precision = "float32";
  std::string field;                         // chosen point field
  double field_min = 0, field_max = 0;
  std::vector<std::string> notes;
};

struct FieldDescription {
  std::string name;
  std::string association;  // "point", "cell", "derived" (Plot3D Q functions), "expression"
  int components = 1;
};

struct ConvertOptions {
  std::vector<std::string> fields;  // point fields to keep (cell fields are averaged to points); empty = all scalar point fields
  int refine = 0;                   // regular 1->8 refinement passes
  // Plot3D
  std::string plot3d_format = "auto";  // auto | binary | fortran | ascii
  std::string plot3d_precision = "auto";  // auto | single | double
  std::string plot3d_byte_order = "auto";  // auto | little | big
  bool plot3d_multiblock_auto = true;
  int timestep = -1;  // Exodus: -1 = last
  // TetGen surfaces
  double tetgen_quality = 0;     // radius-edge ratio bound; 0 = no quality meshing
  double tetgen_max_volume = 0;  // 0 = unbounded
  // Surface repair, opt-in: "none" refuses an open, non-manifold or self-intersecting surface;
  // "wrap" meshes its CGAL 3D alpha wrap instead (watertight, 2-manifold, intersection-free, enclosing
  // the input at about wrap_offset). Both lengths are fractions of the input's bounding-box diagonal:
  // wrap_alpha bounds the gaps and cavities the wrap does not enter (smaller = closer, more triangles).
  std::string surface_repair = "none";
  double wrap_alpha = 0.01;
  double wrap_offset = 0.001;
  // Shells: a mesh of 2-D cells (triangles, quads, polygons) is made solid by offsetting the sheet
  // half this thickness to each side along the point normals: a point field's name (e.g. a
  // thickness the simulation computed) or a length. Empty = 2-D cells are skipped as usual.
  std::string shell_thickness;
  std::function<void(double)> progress;  // fraction done, for progress bars; may be empty
};

// The fields a file offers.
std::vector<FieldDescription> list_fields(const std::vector<std::filesystem::path>& inputs,
                                          const ConvertOptions& options = {});

// Reads one dataset (some formats take two files: Plot3D xyz + q, TetGen .node + .ele) and returns
// a conforming tetrahedral mesh with the chosen point fields.
TetMesh convert(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                ConversionReport& report);

// Building blocks, exposed for tests and other front ends.
CellMesh read_cells(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                    ConversionReport& report);
TetMesh tetrahedralize(const CellMesh& cells, ConversionReport& report);
void merge_coincident_points(TetMesh& mesh, ConversionReport& report);
void orient_and_classify(TetMesh& mesh, ConversionReport& report);
TetMesh refine(const TetMesh& mesh, int passes);

// Streams of tets, for meshes whose tets do not fit in memory (the points and fields always do:
// they are a fraction of the tets' size). A source calls the sink with consecutive batches and may
// be replayed: each call delivers the same tets in the same order.
using TetBatch = std::span<const std::array<std::int64_t, 4>>;
using TetSink = std::function<void(TetBatch)>;
using TetSource = std::function<void(const TetSink&)>;
TetSource tets_of(const std::vector<std::array<std::int64_t, 4>>& tets);  // in-memory tets, by reference

// One 1->8 refinement pass over streamed tets (the pass refine() applies): `vertices` (its points
// and fields; its tets are not used) gains the edge midpoints, the children go to `sink` in
// parent order. Memory beyond the points: 8 bytes per distinct edge. Reads `source` twice.
void refine_once_streamed(TetMesh& vertices, const TetSource& source, const TetSink& sink);

// Whether float32 coordinates would lose precision for this mesh (the rule behind
// TetMesh::points_need_float64; see convert.cpp).
bool points_need_float64(const std::vector<std::array<double, 3>>& points, const TetSource& tets);

// convert() for inputs a streaming reader handles — Plot3D, VTK legacy, Gmsh, TetGen and a one-piece
// .vtu whose cells are all tetrahedra — with no cell field requested: the points and fields are read
// into memory, the cells from the file in chunks (structured blocks k-layer by k-layer), and their
// tets go to `sink` in batches, converted like convert() does (same split, coincident points merged,
// collapsed tets removed, inverted ones re-oriented): once the points no tet uses are dropped, the
// same tets in the same order and the same report counts as convert(). Returns the points and
// fields (no tets; points no tet uses may remain). std::nullopt when the input needs convert()
// (other formats, a cell field to average, a layout that does not stream). Bad input throws
// convert()'s InputError, possibly after some batches went to the sink. The report's precision
// is left to the caller (points_final counts the points the tets use).
std::optional<TetMesh> convert_streamed(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                                        ConversionReport& report, const TetSink& sink);

// Signed volume of tet (a, b, c, d) times 6.
double signed_volume6(const std::array<double, 3>& a, const std::array<double, 3>& b,
                      const std::array<double, 3>& c, const std::array<double, 3>& d);

// Conformity: every face shared by at most two tets. Returns the number of boundary faces, or
// throws std::runtime_error naming a face shared by three or more tets.
std::int64_t check_conformity(const TetMesh& mesh);

}  // namespace metacell
