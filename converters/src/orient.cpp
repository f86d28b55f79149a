// orient.cpp — signed volumes, re-orientation of inverted tets, degenerate-tet bookkeeping.
#include <algorithm>
#include <cmath>

#include "pipeline.hpp"

namespace metacell {

double signed_volume6(const std::array<double, 3>& a, const std::array<double, 3>& b,
                      const std::array<double, 3>& c, const std::array<double, 3>& d) {
  const double bx = b[0] - a[0], by = b[1] - a[1], bz = b[2] - a[2];
  const double cx = c[0] - a[0], cy = c[1] - a[1], cz = c[2] - a[2];
  const double dx = d[0] - a[0], dy = d[1] - a[1], dz = d[2] - a[2];
  return bx * (cy * dz - cz * dy) - by * (cx * dz - cz * dx) + bz * (cx * dy - cy * dx);
}

namespace {

bool has_repeated_vertex(const std::array<std::int64_t, 4>& t) {
  return t[0] == t[1] || t[0] == t[2] || t[0] == t[3] || t[1] == t[2] || t[1] == t[3] || t[2] == t[3];
}

double longest_edge(const std::vector<std::array<double, 3>>& points, const std::array<std::int64_t, 4>& t) {
  double longest2 = 0;
  for (int u = 0; u < 4; ++u)
    for (int v = u + 1; v < 4; ++v) {
      const auto& p = points[static_cast<std::size_t>(t[u])];
      const auto& q = points[static_cast<std::size_t>(t[v])];
      const double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
      longest2 = std::max(longest2, dx * dx + dy * dy + dz * dz);
    }
  return std::sqrt(longest2);
}

}  // namespace

// A tet counts as zero-volume when |6V| <= 1e-14 * L^3 (L = its longest edge): below that the
// sign of the double-precision determinant is round-off, not geometry, so it cannot be oriented
// meaningfully. This depends only on the tet's own coordinates, hence is deterministic. Such tets
// are kept as they are (they contour and render to nothing, and dropping them could open holes in
// a mesh whose neighbours reference their faces). Tets with a repeated vertex (collapsed by point
// merging) are removed; they are zero-volume too and are counted in both counters.
void orient_and_classify(TetMesh& mesh, ConversionReport& report) { detail::orient_and_classify(mesh, report, {}); }

detail::TetClass detail::classify_tet(const std::vector<std::array<double, 3>>& points, const std::array<std::int64_t, 4>& tet) {
  constexpr double kRelativeZeroVolume = 1e-14;
  if (has_repeated_vertex(tet)) return TetClass::collapsed;
  const double volume6 = signed_volume6(points[static_cast<std::size_t>(tet[0])], points[static_cast<std::size_t>(tet[1])],
                                        points[static_cast<std::size_t>(tet[2])], points[static_cast<std::size_t>(tet[3])]);
  const double edge = longest_edge(points, tet);
  if (std::abs(volume6) <= kRelativeZeroVolume * edge * edge * edge) return TetClass::zero_volume;
  return volume6 < 0 ? TetClass::inverted : TetClass::positive;
}

bool detail::orient_one(const std::vector<std::array<double, 3>>& points, std::array<std::int64_t, 4>& tet, ConversionReport& report) {
  switch (classify_tet(points, tet)) {
    case TetClass::collapsed:
      ++report.degenerate_tets;
      ++report.degenerate_tets_removed;
      return false;
    case TetClass::zero_volume: ++report.degenerate_tets; break;
    case TetClass::inverted:
      std::swap(tet[2], tet[3]);
      ++report.inverted_tets;
      break;
    case TetClass::positive: break;
  }
  return true;
}

void detail::orient_and_classify(TetMesh& mesh, ConversionReport& report, const std::vector<bool>& keeps_sign) {
  std::size_t kept = 0;
  std::int64_t kept_negative = 0;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    std::array<std::int64_t, 4> tet = mesh.tets[t];
    if (t < keeps_sign.size() && keeps_sign[t] && classify_tet(mesh.points, tet) == TetClass::inverted) {
      ++kept_negative;
    } else if (!orient_one(mesh.points, tet, report)) {
      continue;
    }
    mesh.tets[kept++] = tet;
  }
  mesh.tets.resize(kept);
  if (kept_negative > 0)
    report.notes.push_back(std::to_string(kept_negative) +
                           " negatively oriented tets kept (cells not star-shaped about any point: their signed "
                           "split sums to the cell's volume, re-orienting it would overlap)");
}

}  // namespace metacell
