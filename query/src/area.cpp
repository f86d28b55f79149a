// Surface measures: total area and area-weighted point normals.
#include <array>
#include <cmath>
#include <stdexcept>

#include "metacell/query.hpp"

namespace metacell::query {
namespace {

// Twice the triangle's vector area; its length is twice the area and it points along the normal.
std::array<double, 3> doubled_vector_area(const Surface& s, const std::array<std::int64_t, 3>& t) {
  const auto& a = s.points.at(static_cast<std::size_t>(t[0]));
  const auto& b = s.points.at(static_cast<std::size_t>(t[1]));
  const auto& c = s.points.at(static_cast<std::size_t>(t[2]));
  const std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  const std::array<double, 3> v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  return {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
}

}  // namespace

double surface_area(const Surface& surface) {
  double twice_area = 0;
  for (const auto& t : surface.triangles) {
    const auto n = doubled_vector_area(surface, t);
    twice_area += std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
  return 0.5 * twice_area;
}

void compute_normals(Surface& surface) {
  // Summing the unnormalised cross products weights each triangle by its area.
  std::vector<std::array<double, 3>> sums(surface.points.size(), {0, 0, 0});
  for (const auto& t : surface.triangles) {
    const auto n = doubled_vector_area(surface, t);
    for (std::int64_t v : t)
      for (int k = 0; k < 3; ++k) sums[static_cast<std::size_t>(v)][k] += n[k];
  }
  surface.normals.assign(surface.points.size(), {0.0f, 0.0f, 0.0f});
  for (std::size_t i = 0; i < sums.size(); ++i) {
    const double length = std::sqrt(sums[i][0] * sums[i][0] + sums[i][1] * sums[i][1] + sums[i][2] * sums[i][2]);
    if (length == 0) continue;
    for (int k = 0; k < 3; ++k) surface.normals[i][k] = static_cast<float>(sums[i][k] / length);
  }
}

}  // namespace metacell::query
