// synthetic.cpp — "synthetic:N[:FIELDSET]": the embedded dataset that needs no file.
//
// An N x N x N point structured grid over [-1,1]^3 with analytic point fields: Radius (its level
// sets are spheres, area 4 pi r^2) and Wave = sin(3x) cos(3y) + z. The field-set suffix is
// accepted and ignored (there is one set).
#include <charconv>
#include <cmath>

#include "readers.hpp"

namespace metacell::detail {
namespace {

constexpr std::int64_t kMaxSide = 1024;  // 1e9 points: beyond that a file is the better choice

std::int64_t parse_side(const std::string& spec) {
  const std::string_view text(spec);
  const std::size_t start = text.find(':') + 1;
  const std::size_t stop = std::min(text.find(':', start), text.size());
  const std::string_view digits = text.substr(start, stop - start);
  std::int64_t n = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
  if (digits.empty() || error != std::errc() || end != digits.data() + digits.size())
    throw InputError(spec, "", "expected synthetic:N[:FIELDSET] with an integer N, got '" + std::string(digits) + "'");
  if (n < 2 || n > kMaxSide)
    throw InputError(spec, "", "N must be in 2.." + std::to_string(kMaxSide) + ", got " + std::to_string(n));
  return n;
}

// Grid coordinate i of n on [-1, 1], symmetric so that the grid is mirror-exact about 0.
double coordinate(std::int64_t i, std::int64_t n) {
  return static_cast<double>(2 * i - (n - 1)) / static_cast<double>(n - 1);
}

}  // namespace

CellMesh read_synthetic(const std::string& spec, const ConvertOptions&, ConversionReport& report) {
  const std::int64_t n = parse_side(spec);
  CellMesh mesh;
  StructuredBlock block;
  block.dims = {n, n, n};
  mesh.blocks.push_back(block);
  const auto count = static_cast<std::size_t>(n * n * n);
  mesh.points.reserve(count);
  PointField radius{"Radius", "", {}, true};
  PointField wave{"Wave", "", {}, true};
  radius.values.reserve(count);
  wave.values.reserve(count);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        const double x = coordinate(i, n), y = coordinate(j, n), z = coordinate(k, n);
        mesh.points.push_back({x, y, z});
        radius.values.push_back(std::sqrt(x * x + y * y + z * z));
        wave.values.push_back(std::sin(3 * x) * std::cos(3 * y) + z);
      }
  mesh.point_fields.push_back(std::move(radius));
  mesh.point_fields.push_back(std::move(wave));
  mesh.points_were_float64 = true;
  report.reader = "synthetic";
  report.notes.push_back("synthetic " + std::to_string(n) + "^3-point grid over [-1,1]^3");
  return mesh;
}

}  // namespace metacell::detail
