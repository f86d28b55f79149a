// surface_distance.hpp — unsigned distance from points to a triangle surface (CGAL AABB tree).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace metacell::detail {

std::vector<double> distance_to_surface(const std::vector<std::array<double, 3>>& surface_points,
                                        const std::vector<std::array<std::int64_t, 3>>& triangles,
                                        const std::vector<std::array<double, 3>>& queries);

}  // namespace metacell::detail
