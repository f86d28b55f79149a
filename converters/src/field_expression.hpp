// field_expression.hpp — point fields from expressions in x, y, z (muparser) and field selection.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "metacell/converters.hpp"

namespace metacell::detail {

// Evaluates expression (variables x, y, z; muparser syntax) at every point. A syntax error, an unknown
// variable or a non-finite value is an InputError naming the file and the expression.
std::vector<double> evaluate_expression(const std::string& expression,
                                        const std::vector<std::array<double, 3>>& points,
                                        const std::filesystem::path& file);

// Keeps only the fields options.fields names (all when it is empty). A requested name that is neither
// a point nor a cell field is evaluated as an expression in x, y, z and added as a point field of that
// name; when that fails too, the InputError lists the fields the file has.
void keep_requested_fields(CellMesh& mesh, const ConvertOptions& options, const std::filesystem::path& file);

}  // namespace metacell::detail
