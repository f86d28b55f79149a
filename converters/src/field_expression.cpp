// field_expression.cpp — muparser expressions in x, y, z as point fields; field selection.
#include "field_expression.hpp"

#include <muParser.h>

#include <algorithm>
#include <cmath>

namespace metacell::detail {

std::vector<double> evaluate_expression(const std::string& expression,
                                        const std::vector<std::array<double, 3>>& points,
                                        const std::filesystem::path& file) {
  const std::string place = "field expression '" + expression + "'";
  double x = 0, y = 0, z = 0;
  std::vector<double> values;
  try {
    mu::Parser parser;
    parser.DefineVar("x", &x);
    parser.DefineVar("y", &y);
    parser.DefineVar("z", &z);
    parser.SetExpr(expression);
    parser.Eval();  // parses now, so a syntax error is reported even for an empty mesh
    values.reserve(points.size());
    for (std::size_t p = 0; p < points.size(); ++p) {
      x = points[p][0];
      y = points[p][1];
      z = points[p][2];
      const double v = parser.Eval();
      if (!std::isfinite(v))
        throw InputError(file, place, "is not finite at point " + std::to_string(p) + " (" +
                                          std::to_string(x) + ", " + std::to_string(y) + ", " +
                                          std::to_string(z) + ")");
      values.push_back(v);
    }
  } catch (const mu::Parser::exception_type& error) {
    throw InputError(file, place, "cannot be evaluated: " + error.GetMsg());
  }
  return values;
}

namespace {
std::string available_fields(const CellMesh& mesh) {
  std::string list;
  for (const PointField& f : mesh.point_fields) list += (list.empty() ? "" : ", ") + f.name;
  for (const CellField& f : mesh.cell_fields) list += (list.empty() ? "" : ", ") + f.name + " (cell)";
  return list.empty() ? "none" : list;
}
}  // namespace

void keep_requested_fields(CellMesh& mesh, const ConvertOptions& options, const std::filesystem::path& file) {
  if (options.fields.empty()) return;
  std::vector<PointField> point_fields;
  std::vector<CellField> cell_fields;
  for (const std::string& name : options.fields) {
    const auto point = std::find_if(mesh.point_fields.begin(), mesh.point_fields.end(),
                                    [&](const PointField& f) { return f.name == name; });
    if (point != mesh.point_fields.end()) {
      point_fields.push_back(*point);
      continue;
    }
    const auto cell = std::find_if(mesh.cell_fields.begin(), mesh.cell_fields.end(),
                                   [&](const CellField& f) { return f.name == name; });
    if (cell != mesh.cell_fields.end()) {
      cell_fields.push_back(*cell);
      continue;
    }
    PointField derived;
    derived.name = name;
    try {
      derived.values = evaluate_expression(name, mesh.points, file);
    } catch (const InputError& error) {
      throw InputError(file, "field '" + name + "'",
                       "unknown field (available: " + available_fields(mesh) +
                           "), and not an expression in x, y, z: " + error.what());
    }
    derived.was_float64 = true;
    point_fields.push_back(std::move(derived));
  }
  mesh.point_fields = std::move(point_fields);
  mesh.cell_fields = std::move(cell_fields);
}

}  // namespace metacell::detail
