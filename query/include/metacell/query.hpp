// metacell/query.hpp — isosurfaces from meta-cells by marching tetrahedra.
//
// Each meta-cell is contoured on its own; every output point carries a global key (the global ids
// of the edge's ends, or of the vertex when the surface passes through it), so pieces from
// different meta-cells and different workers weld into one watertight surface.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "metacell/format.hpp"

namespace metacell::query {

// lo == hi: the point is the vertex with that global id; otherwise on edge (lo, hi), lo < hi.
struct PointKey {
  std::int64_t lo = 0;
  std::int64_t hi = 0;
  friend auto operator<=>(const PointKey&, const PointKey&) = default;
};

// Triangles of one meta-cell, not yet welded.
struct SurfacePiece {
  std::vector<PointKey> keys;                    // one per piece point
  std::vector<std::array<double, 3>> points;
  std::vector<double> scalars;                   // interpolated field value (== iso)
  std::vector<std::array<std::int32_t, 3>> triangles;  // piece point indices
  std::int64_t tets_scanned = 0;
};

struct Surface {
  std::vector<std::array<double, 3>> points;
  std::vector<double> scalars;
  std::vector<std::array<float, 3>> normals;     // empty unless requested
  std::vector<std::array<std::int64_t, 3>> triangles;
};

// Marching tetrahedra on one meta-cell: a vertex is inside when its value >= iso.
SurfacePiece march(const format::MetaCell& metacell, std::size_t field_slot, double iso);
// The same for several isovalues in one pass over the cells: result k is march(..., isos[k]).
std::vector<SurfacePiece> march(const format::MetaCell& metacell, std::size_t field_slot, const std::vector<double>& isos);

// Welds pieces by point key: no duplicate points, no duplicate or zero-area triangles. The result
// does not depend on the order of the pieces.
// `precision` is that of the container's coordinates: points that coincide once rounded to it are
// merged too (the smallest key stands for the group) and triangles that collapse are dropped.
Surface weld(const std::vector<SurfacePiece>& pieces, format::Precision precision = format::Precision::float64);

// Binary little-endian PLY: x y z double, scalar float, nx ny nz float when surface.normals is
// filled; faces as "list uchar int". Written to a temporary name and renamed: never partial.
void write_ply(const std::filesystem::path& path, const Surface& surface);  // binary little-endian
double surface_area(const Surface& surface);

// --- additions (query helper) ---

// Reads a binary little-endian triangle PLY (x y z [scalar] [nx ny nz], any numeric property
// types). Throws std::runtime_error naming the file and the place on anything else or on damage.
Surface read_ply(const std::filesystem::path& path);

// Fills surface.normals: per point, the area-weighted mean of the normals of its triangles
// (they point toward increasing field value), unit length; (0, 0, 0) for an isolated point.
void compute_normals(Surface& surface);

// VTK XML PolyData (.vtp), ascii or raw appended binary; atomic like write_ply.
enum class VtpEncoding { ascii, appended };
void write_vtp(const std::filesystem::path& path, const Surface& surface, VtpEncoding encoding = VtpEncoding::appended);

}  // namespace metacell::query
