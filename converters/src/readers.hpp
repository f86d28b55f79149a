// readers.hpp — internal: one function per input format, each in its own source file.
//
// Every reader returns a CellMesh exactly as the file describes it (structured blocks and/or
// unstructured VTK cells, point and cell fields); convert() does the rest. Bad input throws
// metacell::InputError naming the file and the place.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "metacell/converters.hpp"

namespace metacell::detail {

// Plot3D: inputs = {grid} or {grid, solution (q)}; whole/multi-block, binary/Fortran/ASCII, IBlank.
CellMesh read_plot3d(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                     ConversionReport& report);
// VTK legacy .vtk (ASCII and BINARY; unstructured, structured, rectilinear, structured points).
CellMesh read_vtk_legacy(const std::filesystem::path& file, const ConvertOptions& options,
                         ConversionReport& report);
// "synthetic:N[:FIELDSET]": an N^3-point grid over [-1,1]^3 with analytic fields (no file).
CellMesh read_synthetic(const std::string& spec, const ConvertOptions& options, ConversionReport& report);

// VTK XML .vtu / .vts.
CellMesh read_vtk_xml(const std::filesystem::path& file, const ConvertOptions& options,
                      ConversionReport& report);
// A one-piece UnstructuredGrid .vtu whose cells are all tetrahedra: points and fields in memory,
// the connectivity streamed from the file on every call of `source` (never held whole).
// std::nullopt for any other .vtu, which read_vtk_xml() reads in memory.
struct StreamedTets {
  CellMesh vertices;  // points and fields; no cells
  std::int64_t tets = 0;
  TetSource source;
  bool from_file = false;  // appended data, read in chunks; inline arrays sit in the XML text whole
};
std::optional<StreamedTets> stream_vtu_tets(const std::filesystem::path& file, const ConvertOptions& options,
                                            ConversionReport& report);
// A reader's unstructured cells in chunks, for convert_streamed(): each chunk is a CellMesh of
// types/offsets/connectivity only (offsets from 0), already validated as convert()'s reader
// validates them (2-D cells dropped and counted where that reader drops them), first_cell its
// first cell's number for messages. The cells it drops are counted in the report it is given. The
// source may be replayed; each call reads the file again.
using CellChunkSink = std::function<void(const CellMesh& chunk, std::int64_t first_cell)>;
using CellChunkSource = std::function<void(const CellChunkSink&, ConversionReport&)>;
struct StreamedCells {
  CellMesh vertices;        // points, point and cell fields, structured blocks; no unstructured cells
  CellChunkSource chunks;   // the unstructured cells (empty: there are none)
  std::int64_t cells = 0;   // unstructured cells the source delivers (before any are dropped)
  std::string note;         // how the cells are read, for the report
};
// The streaming passes of the readers below: points and fields read, cells left in the file.
// std::nullopt where the layout does not stream (then convert() reads the file).
std::optional<StreamedCells> stream_vtk_legacy(const std::filesystem::path& file, const ConvertOptions& options,
                                               ConversionReport& report);
std::optional<StreamedCells> stream_gmsh(const std::filesystem::path& file, const ConvertOptions& options,
                                         ConversionReport& report);
std::optional<StreamedCells> stream_tetgen(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                                           ConversionReport& report);
// Cells per chunk the streaming readers deliver.
constexpr std::int64_t kCellChunk = 1 << 15;

// Gmsh .msh.
CellMesh read_gmsh(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report);
// TetGen .node + .ele.
CellMesh read_tetgen(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                     ConversionReport& report);
// Exodus II .ex2 / .e / .exo.
CellMesh read_exodus(const std::filesystem::path& file, const ConvertOptions& options,
                     ConversionReport& report);
// Closed surfaces (.stl .obj .ply .off .poly) meshed into tets by TetGen.
CellMesh mesh_surface(const std::filesystem::path& file, const ConvertOptions& options,
                      ConversionReport& report);
// Scattered points (.csv, text .xyz) tetrahedralized by CGAL's Delaunay.
CellMesh read_scattered(const std::filesystem::path& file, const ConvertOptions& options,
                        ConversionReport& report);

}  // namespace metacell::detail
