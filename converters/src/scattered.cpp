// scattered.cpp — scattered points (CSV with a header, or whitespace XYZ "x y z v...") tetrahedralized
// by CGAL's 3-D Delaunay triangulation (the tets fill the convex hull). Exactly duplicated points are
// merged keeping the first (a note says how many). CSV value columns keep their header names; XYZ
// value columns are value0, value1, ... CGAL stays in this file to keep its compile time here.
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <charconv>
#include <map>

#include "field_expression.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_3<std::int64_t, Kernel>;
using DataStructure = CGAL::Triangulation_data_structure_3<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_3<Kernel, DataStructure>;

struct PointTable {
  std::vector<std::string> value_names;
  std::vector<std::array<double, 3>> points;
  std::vector<std::vector<double>> values;  // per column, per point
};

std::vector<std::string_view> split_line(std::string_view line, bool comma) {
  std::vector<std::string_view> fields;
  if (comma) {
    std::size_t start = 0;
    while (true) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      std::string_view field = line.substr(start, end - start);
      while (!field.empty() && std::isspace(static_cast<unsigned char>(field.front()))) field.remove_prefix(1);
      while (!field.empty() && std::isspace(static_cast<unsigned char>(field.back()))) field.remove_suffix(1);
      if (field.size() >= 2 && field.front() == '"' && field.back() == '"') field = field.substr(1, field.size() - 2);
      fields.push_back(field);
      if (end == line.size()) break;
      start = end + 1;
    }
    return fields;
  }
  std::size_t at = 0;
  while (at < line.size()) {
    while (at < line.size() && std::isspace(static_cast<unsigned char>(line[at]))) ++at;
    std::size_t stop = at;
    while (stop < line.size() && !std::isspace(static_cast<unsigned char>(line[stop]))) ++stop;
    if (stop > at) fields.push_back(line.substr(at, stop - at));
    at = stop;
  }
  return fields;
}

double parse_number(const fs::path& file, std::size_t line, std::string_view token, std::string_view column) {
  double value = 0;
  const char* begin = token.data() + (!token.empty() && token[0] == '+');
  const auto [end, error] = std::from_chars(begin, token.data() + token.size(), value);
  const std::string place = "line " + std::to_string(line);
  if (token.empty() || error != std::errc() || end != token.data() + token.size())
    throw InputError(file, place, "column '" + std::string(column) + "': '" + std::string(token) + "' is not a number");
  if (!std::isfinite(value)) throw InputError(file, place, "column '" + std::string(column) + "' is NaN or infinite");
  return value;
}

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

PointTable read_table(const fs::path& file, const std::string& content, bool csv) {
  PointTable table;
  std::array<std::size_t, 3> xyz_column{0, 1, 2};
  std::vector<std::size_t> value_columns;
  std::size_t columns = 0;
  bool have_header = false;
  std::size_t pos = 0, line_number = 0;
  while (pos < content.size()) {
    const std::size_t end = std::min(content.find('\n', pos), content.size());
    std::string_view line(content.data() + pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string_view::npos || line[first] == '#') continue;
    const std::vector<std::string_view> fields = split_line(line, csv);
    const std::string place = "line " + std::to_string(line_number);
    if (!have_header) {
      have_header = true;
      columns = fields.size();
      if (csv) {
        // The header names the columns: x, y, z (any case, any position), the rest are values.
        std::array<bool, 3> found{false, false, false};
        for (std::size_t c = 0; c < fields.size(); ++c) {
          const std::string name = lower(fields[c]);
          if (name.size() == 1 && name[0] >= 'x' && name[0] <= 'z' && !found[static_cast<std::size_t>(name[0] - 'x')]) {
            found[static_cast<std::size_t>(name[0] - 'x')] = true;
            xyz_column[static_cast<std::size_t>(name[0] - 'x')] = c;
          } else {
            if (fields[c].empty()) throw InputError(file, place, "header column " + std::to_string(c + 1) + " has no name");
            value_columns.push_back(c);
            table.value_names.emplace_back(fields[c]);
          }
        }
        for (int axis = 0; axis < 3; ++axis)
          if (!found[static_cast<std::size_t>(axis)])
            throw InputError(file, place, std::string("the CSV header has no '") + static_cast<char>('x' + axis) +
                                              "' column (expected a header line such as x,y,z,value)");
        table.values.resize(value_columns.size());
        continue;
      }
      if (columns < 3) throw InputError(file, place, "an XYZ line needs at least x y z, found " + std::to_string(columns) + " values");
      for (std::size_t c = 3; c < columns; ++c) {
        value_columns.push_back(c);
        table.value_names.push_back("value" + std::to_string(c - 3));
      }
      table.values.resize(value_columns.size());
    }
    if (fields.size() != columns)
      throw InputError(file, place, "has " + std::to_string(fields.size()) + " columns, expected " + std::to_string(columns));
    std::array<double, 3> p{};
    for (int axis = 0; axis < 3; ++axis)
      p[static_cast<std::size_t>(axis)] =
          parse_number(file, line_number, fields[xyz_column[static_cast<std::size_t>(axis)]], std::string(1, static_cast<char>('x' + axis)));
    table.points.push_back(p);
    for (std::size_t v = 0; v < value_columns.size(); ++v)
      table.values[v].push_back(parse_number(file, line_number, fields[value_columns[v]], table.value_names[v]));
  }
  if (table.points.size() < 4) throw InputError(file, "line " + std::to_string(line_number), "fewer than 4 points: no tetrahedron possible");
  return table;
}

// Keeps the first of exactly coincident points; returns the indices kept.
std::vector<std::size_t> unique_points(const PointTable& table, ConversionReport& report) {
  std::map<std::array<double, 3>, std::size_t> seen;
  std::vector<std::size_t> kept;
  for (std::size_t p = 0; p < table.points.size(); ++p)
    if (seen.emplace(table.points[p], p).second) kept.push_back(p);
  const auto merged = static_cast<std::int64_t>(table.points.size() - kept.size());
  if (merged > 0) {
    report.merged_points += merged;
    report.notes.push_back("scattered points: " + std::to_string(merged) + " duplicated points merged (first kept)");
  }
  return kept;
}

}  // namespace

CellMesh read_scattered(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  const std::string ext = io::lower_extension(file);
  const PointTable table = read_table(file, io::read_whole_file(file), ext == ".csv");
  const std::vector<std::size_t> kept = unique_points(table, report);

  CellMesh mesh;
  mesh.points_were_float64 = true;
  std::vector<std::pair<Delaunay::Point, std::int64_t>> sites;
  sites.reserve(kept.size());
  for (const std::size_t p : kept) {
    const std::array<double, 3>& xyz = table.points[p];
    sites.emplace_back(Delaunay::Point(xyz[0], xyz[1], xyz[2]), static_cast<std::int64_t>(mesh.points.size()));
    mesh.points.push_back(xyz);
  }
  for (std::size_t v = 0; v < table.values.size(); ++v) {
    PointField field{table.value_names[v], "", {}, true};
    for (const std::size_t p : kept) field.values.push_back(table.values[v][p]);
    mesh.point_fields.push_back(std::move(field));
  }

  const Delaunay delaunay(sites.begin(), sites.end());
  if (delaunay.dimension() < 3)
    throw InputError(file, "points", "all points are coplanar (Delaunay dimension " + std::to_string(delaunay.dimension()) + "): no tetrahedra");
  for (auto cell = delaunay.finite_cells_begin(); cell != delaunay.finite_cells_end(); ++cell) {
    const std::array<std::int64_t, 4> tet{cell->vertex(0)->info(), cell->vertex(1)->info(), cell->vertex(2)->info(),
                                          cell->vertex(3)->info()};
    io::append_cell(mesh, kTetra, tet);
  }
  report.reader = ext == ".csv" ? "csv+delaunay" : "xyz+delaunay";
  io::finish_cells(mesh, file, report);
  keep_requested_fields(mesh, options, file);
  return mesh;
}

}  // namespace metacell::detail
