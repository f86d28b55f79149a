// surface_geometry.cpp — distances and self-intersections of triangle surfaces with CGAL. CGAL stays
// in this file to keep its compile time away from the others.
#include "surface_geometry.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/intersections.h>

#include <cmath>

namespace metacell::detail {
namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Segment = Kernel::Segment_3;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, std::vector<Triangle>::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
using Box = CGAL::Box_intersection_d::Box_with_handle_d<double, 3, std::size_t, CGAL::Box_intersection_d::ID_EXPLICIT>;

Point to_point(const std::array<double, 3>& p) { return {p[0], p[1], p[2]}; }

std::vector<Triangle> triangle_soup(const std::vector<std::array<double, 3>>& points,
                                    const std::vector<std::array<std::int64_t, 3>>& triangles) {
  std::vector<Triangle> soup;
  soup.reserve(triangles.size());
  for (const auto& t : triangles)
    soup.emplace_back(to_point(points[static_cast<std::size_t>(t[0])]), to_point(points[static_cast<std::size_t>(t[1])]),
                      to_point(points[static_cast<std::size_t>(t[2])]));
  return soup;
}

// Two triangles sharing exactly one vertex intersect elsewhere when the edge of one opposite the
// shared vertex meets the other.
bool meet_beyond_shared_vertex(const Triangle& a, int a_shared, const Triangle& b, int b_shared) {
  const Segment a_opposite(a.vertex(a_shared + 1), a.vertex(a_shared + 2));
  const Segment b_opposite(b.vertex(b_shared + 1), b.vertex(b_shared + 2));
  return CGAL::do_intersect(a_opposite, b) || CGAL::do_intersect(b_opposite, a);
}

bool triangles_intersect(const std::vector<Triangle>& soup, const std::vector<std::array<std::int64_t, 3>>& triangles,
                         std::size_t i, std::size_t j) {
  int shared = 0, i_shared = -1, j_shared = -1;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      if (triangles[i][static_cast<std::size_t>(a)] == triangles[j][static_cast<std::size_t>(b)]) {
        ++shared;
        i_shared = a;
        j_shared = b;
      }
  if (shared == 0) return CGAL::do_intersect(soup[i], soup[j]);
  if (shared == 1) return meet_beyond_shared_vertex(soup[i], i_shared, soup[j], j_shared);
  // The same triangle twice (each of its edges then counts two faces, so the manifold check passes):
  // TetGen 1.5.0 fails on it and crashes while unwinding.
  return shared == 3;  // edge neighbours are fine (folded ones are not detected)
}
}  // namespace

std::vector<double> distance_to_surface(const std::vector<std::array<double, 3>>& surface_points,
                                        const std::vector<std::array<std::int64_t, 3>>& triangles,
                                        const std::vector<std::array<double, 3>>& queries) {
  const std::vector<Triangle> soup = triangle_soup(surface_points, triangles);
  Tree tree(soup.begin(), soup.end());
  tree.accelerate_distance_queries();
  std::vector<double> distances;
  distances.reserve(queries.size());
  for (const auto& q : queries) distances.push_back(std::sqrt(tree.squared_distance(to_point(q))));
  return distances;
}

std::optional<std::pair<std::size_t, std::size_t>> find_self_intersection(
    const std::vector<std::array<double, 3>>& points, const std::vector<std::array<std::int64_t, 3>>& triangles) {
  const std::vector<Triangle> soup = triangle_soup(points, triangles);
  std::vector<Box> boxes;
  boxes.reserve(soup.size());
  for (std::size_t t = 0; t < soup.size(); ++t) boxes.emplace_back(soup[t].bbox(), t);
  std::optional<std::pair<std::size_t, std::size_t>> first;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& a, const Box& b) {
    const std::size_t i = std::min(a.handle(), b.handle()), j = std::max(a.handle(), b.handle());
    if (first && std::make_pair(i, j) >= *first) return;
    if (triangles_intersect(soup, triangles, i, j)) first = std::make_pair(i, j);
  });
  return first;
}

}  // namespace metacell::detail
