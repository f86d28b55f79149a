// readers.hpp — internal: one function per input format, each in its own source file.
//
// Every reader returns a CellMesh exactly as the file describes it (structured blocks and/or
// unstructured VTK cells, point and cell fields); convert() does the rest. Bad input throws
// metacell::InputError naming the file and the place.
#pragma once

#include <filesystem>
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
