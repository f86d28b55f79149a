// surface_wrap.cpp — CGAL::alpha_wrap_3 (CGAL >= 5.5) on a polygon surface. CGAL stays in this file
// so its compile time stays away from the others.
#include "surface_wrap.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/alpha_wrap_3.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace metacell::detail {
namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
}  // namespace

double bounding_box_diagonal(const PolygonSurface& surface) {
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (const auto& p : surface.points)
    for (std::size_t c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p[c]);
      hi[c] = std::max(hi[c], p[c]);
    }
  if (surface.points.empty()) return 0;
  return std::hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
}

PolygonSurface alpha_wrap(const PolygonSurface& surface, double relative_alpha, double relative_offset) {
  if (!(relative_alpha > 0) || !(relative_offset > 0))
    throw std::invalid_argument("alpha wrap: alpha and offset must be positive fractions of the bounding-box diagonal");
  const double diagonal = bounding_box_diagonal(surface);
  if (!(diagonal > 0)) throw std::invalid_argument("alpha wrap: the surface has no extent");
  std::vector<Point> points;
  points.reserve(surface.points.size());
  for (const auto& p : surface.points) points.emplace_back(p[0], p[1], p[2]);
  // The wrap's oracle takes triangles: polygons are fanned, as everywhere else in the surface path.
  std::vector<std::array<std::size_t, 3>> triangles;
  for (const auto& t : triangulate_faces(surface))
    triangles.push_back({static_cast<std::size_t>(t[0]), static_cast<std::size_t>(t[1]), static_cast<std::size_t>(t[2])});

  Mesh wrap;
  CGAL::alpha_wrap_3(points, triangles, relative_alpha * diagonal, relative_offset * diagonal, wrap);

  PolygonSurface out;
  out.format = surface.format + "+alpha-wrap";
  std::vector<std::int64_t> index(wrap.number_of_vertices() + wrap.number_of_removed_vertices(), -1);
  for (const Mesh::Vertex_index v : wrap.vertices()) {
    const Point& p = wrap.point(v);
    index[static_cast<std::size_t>(v)] = static_cast<std::int64_t>(out.points.size());
    out.points.push_back({p.x(), p.y(), p.z()});
  }
  for (const Mesh::Face_index f : wrap.faces()) {
    std::vector<std::int64_t> face;
    for (const Mesh::Vertex_index v : CGAL::vertices_around_face(wrap.halfedge(f), wrap))
      face.push_back(index[static_cast<std::size_t>(v)]);
    out.faces.push_back(std::move(face));
  }
  return out;
}

}  // namespace metacell::detail
