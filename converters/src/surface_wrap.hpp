// surface_wrap.hpp — opt-in surface repair: CGAL's 3D Alpha Wrapping turns an open, non-manifold or
// self-intersecting surface into a watertight, 2-manifold, intersection-free one that encloses it.
#pragma once

#include "surface_readers.hpp"

namespace metacell::detail {

// alpha and offset are fractions of the input's bounding-box diagonal (CGAL takes absolute lengths):
// alpha bounds the size of the gaps and cavities the wrap does not enter, offset is the distance of
// the wrap from the input. Returns triangles; format becomes "<input format>+alpha-wrap".
PolygonSurface alpha_wrap(const PolygonSurface& surface, double relative_alpha, double relative_offset);

// The input's bounding-box diagonal length (the unit of the wrap's parameters).
double bounding_box_diagonal(const PolygonSurface& surface);

}  // namespace metacell::detail
