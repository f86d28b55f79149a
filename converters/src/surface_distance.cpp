// surface_distance.cpp — unsigned distance to a triangle surface with CGAL's AABB tree. CGAL stays in
// this file to keep its compile time away from the others.
#include "surface_distance.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <cmath>

namespace metacell::detail {
namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Point to_point(const std::array<double, 3>& p) { return {p[0], p[1], p[2]}; }
}  // namespace

std::vector<double> distance_to_surface(const std::vector<std::array<double, 3>>& surface_points,
                                        const std::vector<std::array<std::int64_t, 3>>& triangles,
                                        const std::vector<std::array<double, 3>>& queries) {
  std::vector<Triangle> soup;
  soup.reserve(triangles.size());
  for (const auto& t : triangles)
    soup.emplace_back(to_point(surface_points[static_cast<std::size_t>(t[0])]),
                      to_point(surface_points[static_cast<std::size_t>(t[1])]),
                      to_point(surface_points[static_cast<std::size_t>(t[2])]));
  Tree tree(soup.begin(), soup.end());
  tree.accelerate_distance_queries();
  std::vector<double> distances;
  distances.reserve(queries.size());
  for (const auto& q : queries) distances.push_back(std::sqrt(tree.squared_distance(to_point(q))));
  return distances;
}

}  // namespace metacell::detail
