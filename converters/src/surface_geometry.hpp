// surface_geometry.hpp — CGAL-backed geometry on triangle surfaces: unsigned distance (AABB tree)
// and self-intersection detection (box intersection + exact predicates).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace metacell::detail {

std::vector<double> distance_to_surface(const std::vector<std::array<double, 3>>& surface_points,
                                        const std::vector<std::array<std::int64_t, 3>>& triangles,
                                        const std::vector<std::array<double, 3>>& queries);

// The first pair of triangles (indices) that intersect other than along a shared edge or vertex, or
// that are the same triangle twice. Edge-adjacent triangles folded onto each other (coplanar overlap)
// are not detected.
std::optional<std::pair<std::size_t, std::size_t>> find_self_intersection(
    const std::vector<std::array<double, 3>>& points, const std::vector<std::array<std::int64_t, 3>>& triangles);

}  // namespace metacell::detail
