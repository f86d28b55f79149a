// surface_readers.hpp — closed-surface inputs for TetGen: STL (ASCII, binary), OBJ, PLY (ASCII,
// binary little/big endian), OFF and TetGen .poly, as points and polygons.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace metacell::detail {

struct PolygonSurface {
  std::vector<std::array<double, 3>> points;
  std::vector<std::vector<std::int64_t>> faces;  // polygons; STL gives triangles
  std::vector<std::array<double, 3>> holes;      // .poly volume holes (points inside holes)
  std::string format;                            // "stl-ascii", "stl-binary", "obj", ...
};

// Reads the surface by extension (.stl .obj .ply .off .poly). Exactly coincident vertices are merged
// (STL stores every triangle's corners separately) and faces made degenerate by that are dropped.
PolygonSurface read_surface(const std::filesystem::path& file);

// Fan triangulation of every polygon (for volumes, distances and self-checks).
std::vector<std::array<std::int64_t, 3>> triangulate_faces(const PolygonSurface& surface);

// InputError unless every edge is used by exactly two faces: names the first open or non-manifold
// edge by its end points' coordinates; hint (if any) ends the message.
void check_watertight(const PolygonSurface& surface, const std::filesystem::path& file, const std::string& hint = "");

}  // namespace metacell::detail
