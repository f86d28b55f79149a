// reader_support.cpp — shared parsing tools of conv-b's readers.
#include "reader_support.hpp"

#include <charconv>
#include <fstream>
#include <map>
#include <sstream>

namespace metacell::detail::io {

std::string read_whole_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file, "open", "cannot open the file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(file, "read", "cannot read the file");
  return std::move(buffer).str();
}

std::string lower_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// --- TextScanner ---

TextScanner::TextScanner(std::filesystem::path file, std::string_view text, char comment)
    : file_(std::move(file)), text_(text), comment_(comment) {}

void TextScanner::fail(const std::string& what) const { throw InputError(file_, place(), what); }

void TextScanner::skip_blank() {
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == '\n') {
      ++line_;
      ++pos_;
    } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
      ++pos_;
    } else if (comment_ != '\0' && c == comment_) {
      while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    } else {
      return;
    }
  }
}

bool TextScanner::at_end() {
  skip_blank();
  return pos_ >= text_.size();
}

std::string_view TextScanner::peek_token() {
  skip_blank();
  std::size_t end = pos_;
  while (end < text_.size() && !std::isspace(static_cast<unsigned char>(text_[end])) &&
         !(comment_ != '\0' && text_[end] == comment_))
    ++end;
  return text_.substr(pos_, end - pos_);
}

std::string_view TextScanner::next_token(std::string_view what) {
  const std::string_view token = peek_token();
  if (token.empty()) fail("unexpected end of file, expected " + std::string(what));
  pos_ += token.size();
  return token;
}

std::string_view TextScanner::rest_of_line() {
  std::size_t end = pos_;
  while (end < text_.size() && text_[end] != '\n') ++end;
  std::string_view line = text_.substr(pos_, end - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = end;
  if (pos_ < text_.size()) {
    ++pos_;
    ++line_;
  }
  return line;
}

std::int64_t TextScanner::next_int(std::string_view what) {
  const std::string_view token = next_token(what);
  std::int64_t value = 0;
  const char* begin = token.data();
  if (!token.empty() && token.front() == '+') ++begin;
  const auto [end, error] = std::from_chars(begin, token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size())
    fail("expected " + std::string(what) + " (an integer), found '" + std::string(token) + "'");
  return value;
}

double TextScanner::next_double(std::string_view what) {
  const std::string_view token = next_token(what);
  double value = 0;
  const char* begin = token.data();
  if (!token.empty() && token.front() == '+') ++begin;
  const auto [end, error] = std::from_chars(begin, token.data() + token.size(), value);
  if (error == std::errc::result_out_of_range)
    fail(std::string(what) + " '" + std::string(token) + "' is out of the double range");
  if (error != std::errc() || end != token.data() + token.size())
    fail("expected " + std::string(what) + " (a number), found '" + std::string(token) + "'");
  if (!std::isfinite(value)) fail(std::string(what) + " is not finite ('" + std::string(token) + "')");
  return value;
}

void TextScanner::set_position(std::size_t pos) {
  const std::size_t target = std::min(pos, text_.size());
  for (; pos_ < target; ++pos_)
    if (text_[pos_] == '\n') ++line_;
}

// --- ByteReader ---

void ByteReader::fail(const std::string& what) const { throw InputError(file_, place(), what); }

void ByteReader::need_bytes(std::size_t count, std::string_view what) const {
  if (count > bytes_.size() - std::min(pos_, bytes_.size()))
    fail("file truncated: " + std::string(what) + " needs " + std::to_string(count) + " bytes, " +
         std::to_string(bytes_.size() - std::min(pos_, bytes_.size())) + " left");
}

void ByteReader::need_items(std::int64_t count, std::size_t bytes_each, std::string_view what) const {
  check_count(file_, place(), count, bytes_each, bytes_.size() - std::min(pos_, bytes_.size()), what);
}

void check_count(const std::filesystem::path& file, const std::string& place, std::int64_t count,
                 std::size_t min_bytes_each, std::size_t bytes_left, std::string_view what) {
  if (count < 0) throw InputError(file, place, std::string(what) + " count " + std::to_string(count) + " is negative");
  const auto items = static_cast<std::uint64_t>(count);
  // +1: the last text item needs no separator after it.
  if (min_bytes_each > 0 && items > (bytes_left + 1) / min_bytes_each)
    throw InputError(file, place,
                     std::string(what) + " count " + std::to_string(count) + " cannot fit in the " +
                         std::to_string(bytes_left) + " bytes left in the file");
}

bool is_finite_point(const std::array<double, 3>& p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

// --- cells ---

namespace {
struct CellTypeInfo {
  std::uint8_t type;
  int dimension;
  int nodes;
  const char* name;
};
constexpr CellTypeInfo kCellTypes[] = {
    {kVertex, 0, 1, "vertex"},           {kPolyVertex, 0, 0, "poly_vertex"},
    {kLine, 1, 2, "line"},               {kPolyLine, 1, 0, "poly_line"},
    {kTriangle, 2, 3, "triangle"},       {kTriangleStrip, 2, 0, "triangle_strip"},
    {kPolygon, 2, 0, "polygon"},         {kPixel, 2, 4, "pixel"},
    {kQuad, 2, 4, "quad"},               {kTetra, 3, 4, "tetra"},
    {kVoxel, 3, 8, "voxel"},             {kHexahedron, 3, 8, "hexahedron"},
    {kWedge, 3, 6, "wedge"},             {kPyramid, 3, 5, "pyramid"},
    {kQuadraticEdge, 1, 3, "quadratic_edge"}, {kQuadraticTriangle, 2, 6, "quadratic_triangle"},
    {kQuadraticQuad, 2, 8, "quadratic_quad"}, {kQuadraticTetra, 3, 10, "quadratic_tetra"},
    {kQuadraticHexahedron, 3, 20, "quadratic_hexahedron"},
    {kQuadraticWedge, 3, 15, "quadratic_wedge"}, {kQuadraticPyramid, 3, 13, "quadratic_pyramid"},
    {kTriquadraticHexahedron, 3, 27, "triquadratic_hexahedron"},
    {kBiquadraticQuadraticWedge, 3, 18, "biquadratic_quadratic_wedge"},
    {28, 2, 9, "biquadratic_quad"},      {34, 2, 7, "biquadratic_triangle"},
    {35, 1, 4, "cubic_line"},            {30, 2, 9, "quadratic_linear_quad"},
};
const CellTypeInfo* find_type(std::uint8_t type) {
  for (const CellTypeInfo& info : kCellTypes)
    if (info.type == type) return &info;
  return nullptr;
}
}  // namespace

int cell_dimension(std::uint8_t vtk_type) {
  const CellTypeInfo* info = find_type(vtk_type);
  return info ? info->dimension : -1;
}

int cell_node_count(std::uint8_t vtk_type) {
  const CellTypeInfo* info = find_type(vtk_type);
  return info ? info->nodes : 0;
}

std::string no_3d_cells_message(const ConversionReport& report) {
  std::string skipped;
  bool two_dimensional = false;
  for (const auto& [name, count] : report.cells_skipped_by_type) {
    skipped += (skipped.empty() ? "" : ", ") + std::to_string(count) + " " + name;
    for (const CellTypeInfo& info : kCellTypes)
      if (info.dimension == 2 && name == info.name) two_dimensional = true;
  }
  std::string message = "no 3-D cells to convert (" + std::to_string(report.cells_in) + " cells read, all skipped or blanked";
  if (!skipped.empty()) message += "; skipped: " + skipped;
  message += ")";
  if (two_dimensional) message += "; a shell of 2-D cells can be made solid with --shell-thickness FIELD|LENGTH";
  return message;
}

std::string cell_type_name(std::uint8_t vtk_type) {
  const CellTypeInfo* info = find_type(vtk_type);
  return info ? info->name : "vtk_type_" + std::to_string(vtk_type);
}

void append_cell(CellMesh& mesh, std::uint8_t vtk_type, std::span<const std::int64_t> nodes) {
  if (mesh.offsets.empty()) mesh.offsets.push_back(0);
  mesh.types.push_back(vtk_type);
  mesh.connectivity.insert(mesh.connectivity.end(), nodes.begin(), nodes.end());
  mesh.offsets.push_back(static_cast<std::int64_t>(mesh.connectivity.size()));
}

namespace {
// Builds the place text only on failure: this runs once per cell of meshes with millions of them.
[[noreturn]] void cell_error(const std::filesystem::path& file, std::size_t c, const std::string& what) {
  throw InputError(file, "cell " + std::to_string(c), what);
}

void validate_cell_nodes(const std::filesystem::path& file, std::size_t c, std::uint8_t type, const std::int64_t* node,
                         std::int64_t nodes, std::int64_t points) {
  const int expected = cell_node_count(type);
  if (expected > 0 && nodes != expected)
    cell_error(file, c, cell_type_name(type) + " has " + std::to_string(nodes) + " nodes, expected " + std::to_string(expected));
  for (std::int64_t k = 0; k < nodes; ++k)
    if (node[k] < 0 || node[k] >= points)
      cell_error(file, c, "point index " + std::to_string(node[k]) + " out of range [0, " + std::to_string(points) + ")");
}

void validate_cell(const CellMesh& mesh, const std::filesystem::path& file, std::size_t c, std::size_t number,
                   std::int64_t points) {
  const std::uint8_t type = mesh.types[c];
  if (cell_dimension(type) < 0) cell_error(file, number, "unsupported cell type " + std::to_string(type));
  const std::int64_t begin = mesh.offsets[c], end = mesh.offsets[c + 1];
  if (begin < 0 || end < begin || end > static_cast<std::int64_t>(mesh.connectivity.size()))
    cell_error(file, number, "cell offsets out of range");
  validate_cell_nodes(file, number, type, mesh.connectivity.data() + begin, end - begin, points);
}

void count_types(const std::vector<std::uint8_t>& types, std::map<std::string, std::int64_t>& counts) {
  std::array<std::int64_t, 256> per_type{};
  for (const std::uint8_t type : types) ++per_type[type];
  for (std::size_t t = 0; t < per_type.size(); ++t)
    if (per_type[t] > 0) counts[cell_type_name(static_cast<std::uint8_t>(t))] += per_type[t];
}
}  // namespace

void finish_points(const CellMesh& mesh, const std::filesystem::path& file) {
  for (std::size_t p = 0; p < mesh.points.size(); ++p)
    if (!is_finite_point(mesh.points[p]))
      throw InputError(file, "point " + std::to_string(p), "coordinate is NaN or infinite");
  for (const PointField& field : mesh.point_fields) {
    if (field.values.size() != mesh.points.size())
      throw InputError(file, "field " + field.name, "has " + std::to_string(field.values.size()) +
                                                        " values for " + std::to_string(mesh.points.size()) + " points");
    for (std::size_t p = 0; p < field.values.size(); ++p)
      if (!std::isfinite(field.values[p]))
        throw InputError(file, "field " + field.name + ", point " + std::to_string(p), "value is NaN or infinite");
  }
}

void finish_cell_chunk(CellMesh& chunk, std::int64_t first_cell, std::int64_t points, const std::filesystem::path& file,
                       ConversionReport& report) {
  if (chunk.offsets.empty()) chunk.offsets.push_back(0);
  bool all_volume_cells = true;
  for (std::size_t c = 0; c < chunk.types.size(); ++c) {
    validate_cell(chunk, file, c, static_cast<std::size_t>(first_cell) + c, points);
    all_volume_cells = all_volume_cells && cell_dimension(chunk.types[c]) == 3;
  }
  if (all_volume_cells) return;
  CellMesh kept;
  kept.offsets.push_back(0);
  for (std::size_t c = 0; c < chunk.types.size(); ++c) {
    if (cell_dimension(chunk.types[c]) < 3) {
      ++report.cells_skipped_by_type[cell_type_name(chunk.types[c])];
      continue;
    }
    append_cell(kept, chunk.types[c],
                std::span(chunk.connectivity).subspan(static_cast<std::size_t>(chunk.offsets[c]),
                                                      static_cast<std::size_t>(chunk.offsets[c + 1] - chunk.offsets[c])));
  }
  chunk = std::move(kept);
}

void finish_cells(CellMesh& mesh, const std::filesystem::path& file, ConversionReport& report) {
  if (mesh.offsets.empty()) mesh.offsets.push_back(0);
  if (mesh.offsets.size() != mesh.types.size() + 1)
    throw InputError(file, "cells", "offsets and types disagree in length");
  finish_points(mesh, file);
  // Cell fields hold the unstructured cells first, then the structured blocks' cells.
  std::size_t block_cells = 0;
  for (const StructuredBlock& block : mesh.blocks)
    // As VTK counts them: a flat direction counts as one layer.
    block_cells += static_cast<std::size_t>(std::max<std::int64_t>(block.dims[0] - 1, 1) *
                                            std::max<std::int64_t>(block.dims[1] - 1, 1) *
                                            std::max<std::int64_t>(block.dims[2] - 1, 1));
  for (const CellField& field : mesh.cell_fields)
    if (field.values.size() != mesh.types.size() + block_cells)
      throw InputError(file, "cell field " + field.name, "has " + std::to_string(field.values.size()) +
                                                             " values for " + std::to_string(mesh.types.size() + block_cells) + " cells");

  // Usually every cell is 3-D: validate and count without copying the (possibly huge) arrays.
  bool all_volume_cells = true;
  for (std::size_t c = 0; c < mesh.types.size(); ++c) {
    validate_cell(mesh, file, c, c, static_cast<std::int64_t>(mesh.points.size()));
    all_volume_cells = all_volume_cells && cell_dimension(mesh.types[c]) == 3;
  }
  for (const CellField& field : mesh.cell_fields)
    for (std::size_t c = 0; c < field.values.size(); ++c)
      if (!std::isfinite(field.values[c]))
        throw InputError(file, "cell field " + field.name + ", cell " + std::to_string(c), "value is NaN or infinite");
  if (all_volume_cells) {
    count_types(mesh.types, report.cells_in_by_type);
    report.points_in += static_cast<std::int64_t>(mesh.points.size());
    report.cells_in += static_cast<std::int64_t>(mesh.types.size() + block_cells);
    if (block_cells > 0) report.cells_in_by_type["structured_hexahedron"] += static_cast<std::int64_t>(block_cells);
    return;
  }

  // Otherwise compact: keep 3-D cells (and their cell-field values), count the rest.
  std::vector<std::uint8_t> types;
  std::vector<std::int64_t> offsets{0};
  std::vector<std::int64_t> connectivity;
  std::vector<std::vector<double>> kept_values(mesh.cell_fields.size());
  connectivity.reserve(mesh.connectivity.size());
  for (std::size_t c = 0; c < mesh.types.size(); ++c) {
    const std::uint8_t type = mesh.types[c];
    if (cell_dimension(type) < 3) {
      ++report.cells_skipped_by_type[cell_type_name(type)];
      continue;
    }
    types.push_back(type);
    connectivity.insert(connectivity.end(), mesh.connectivity.begin() + mesh.offsets[c],
                        mesh.connectivity.begin() + mesh.offsets[c + 1]);
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
    for (std::size_t f = 0; f < mesh.cell_fields.size(); ++f) kept_values[f].push_back(mesh.cell_fields[f].values[c]);
  }
  count_types(types, report.cells_in_by_type);
  mesh.types = std::move(types);
  mesh.offsets = std::move(offsets);
  mesh.connectivity = std::move(connectivity);
  for (std::size_t f = 0; f < mesh.cell_fields.size(); ++f) {
    const std::vector<double>& all = mesh.cell_fields[f].values;
    kept_values[f].insert(kept_values[f].end(), all.end() - static_cast<std::ptrdiff_t>(block_cells), all.end());
    mesh.cell_fields[f].values = std::move(kept_values[f]);
  }
  report.points_in += static_cast<std::int64_t>(mesh.points.size());
  report.cells_in += static_cast<std::int64_t>(mesh.types.size() + block_cells);
  if (block_cells > 0) report.cells_in_by_type["structured_hexahedron"] += static_cast<std::int64_t>(block_cells);
}

}  // namespace metacell::detail::io
