// merge_points.cpp — weld exactly coincident points, then drop points no tet uses.
#include <algorithm>
#include <map>
#include <numeric>
#include <string>

#include "pipeline.hpp"

namespace metacell {
namespace detail {

namespace {

// Point indices sorted by (coordinates, index): each coincident group together, lowest index first.
std::vector<std::int64_t> coordinate_order(const std::vector<std::array<double, 3>>& points) {
  std::vector<std::int64_t> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) {
    const auto& p = points[static_cast<std::size_t>(a)];
    const auto& q = points[static_cast<std::size_t>(b)];
    if (p != q) return p < q;
    return a < b;
  });
  return order;
}

std::vector<std::int64_t> representatives_in_order(const std::vector<std::array<double, 3>>& points,
                                                   const std::vector<std::int64_t>& order) {
  std::vector<std::int64_t> representative(points.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    const auto& p = points[static_cast<std::size_t>(order[i])];
    while (j < order.size() && points[static_cast<std::size_t>(order[j])] == p)
      representative[static_cast<std::size_t>(order[j++])] = order[i];
    i = j;
  }
  return representative;
}

}  // namespace

// For every point, the lowest-index point with the same coordinates (itself when unique).
// Coordinates compare by value, so +0.0 and -0.0 are one point; readers reject NaN.
std::vector<std::int64_t> coincident_representatives(const std::vector<std::array<double, 3>>& points) {
  return representatives_in_order(points, coordinate_order(points));
}

CoincidentPoints::CoincidentPoints(const std::vector<std::array<double, 3>>& points)
    : order_(coordinate_order(points)), representative_(representatives_in_order(points, order_)) {}

void CoincidentPoints::extend(const std::vector<std::array<double, 3>>& points) {
  for (std::size_t p = representative_.size(); p < points.size(); ++p) {
    const auto& point = points[p];
    // The lowest coincident index is an original point if there is one, else an earlier appended one.
    const auto found = std::lower_bound(order_.begin(), order_.end(), point, [&](std::int64_t a, const std::array<double, 3>& q) {
      return points[static_cast<std::size_t>(a)] < q;
    });
    if (found != order_.end() && points[static_cast<std::size_t>(*found)] == point) {
      representative_.push_back(*found);
      continue;
    }
    representative_.push_back(appended_.emplace(point, static_cast<std::int64_t>(p)).first->second);
  }
}

// Merged points with different field values get the mean of the group; the count is reported.
void merge_field_values(TetMesh& mesh, const std::vector<std::int64_t>& representative, ConversionReport& report) {
  for (PointField& field : mesh.fields) {
    std::vector<double> sum(field.values.size(), 0.0);
    std::vector<std::int64_t> count(field.values.size(), 0);
    std::vector<bool> group_disagrees(field.values.size(), false);
    std::int64_t disagreeing = 0;
    for (std::size_t p = 0; p < representative.size(); ++p) {
      const auto r = static_cast<std::size_t>(representative[p]);
      if (field.values[p] != field.values[r] && !group_disagrees[r]) {
        group_disagrees[r] = true;
        ++disagreeing;
      }
      sum[r] += field.values[p];
      ++count[r];
    }
    if (disagreeing == 0) continue;
    for (std::size_t p = 0; p < representative.size(); ++p)
      if (representative[p] == static_cast<std::int64_t>(p) && count[p] > 1)
        field.values[p] = sum[p] / static_cast<double>(count[p]);
    report.notes.push_back("field " + field.name + ": " + std::to_string(disagreeing) +
                           " merged point groups had different values; averaged");
  }
}

}  // namespace detail

namespace {

// Keeps only points some tet uses, in their original relative order.
void drop_unused_points(TetMesh& mesh) {
  std::vector<std::int64_t> new_index(mesh.points.size(), -1);
  for (const auto& tet : mesh.tets)
    for (std::int64_t v : tet) new_index[static_cast<std::size_t>(v)] = 0;
  std::int64_t next = 0;
  for (std::int64_t& slot : new_index)
    if (slot == 0) slot = next++;
  if (next == static_cast<std::int64_t>(mesh.points.size())) return;
  auto compact = [&](auto& values) {
    for (std::size_t p = 0; p < new_index.size(); ++p)
      if (new_index[p] >= 0) values[static_cast<std::size_t>(new_index[p])] = values[p];
    values.resize(static_cast<std::size_t>(next));
  };
  compact(mesh.points);
  for (PointField& field : mesh.fields) compact(field.values);
  for (auto& tet : mesh.tets)
    for (std::int64_t& v : tet) v = new_index[static_cast<std::size_t>(v)];
}

}  // namespace

void merge_coincident_points(TetMesh& mesh, ConversionReport& report) {
  const std::vector<std::int64_t> representative = detail::coincident_representatives(mesh.points);
  std::int64_t merged = 0;
  for (std::size_t p = 0; p < representative.size(); ++p)
    if (representative[p] != static_cast<std::int64_t>(p)) ++merged;
  report.merged_points += merged;
  if (merged > 0) {
    detail::merge_field_values(mesh, representative, report);
    for (auto& tet : mesh.tets)
      for (std::int64_t& v : tet) v = representative[static_cast<std::size_t>(v)];
  }
  drop_unused_points(mesh);
}

}  // namespace metacell
