// tetgen_files.cpp — TetGen .node/.ele reader (either file may be given; the sibling is found by name).
//
// .node attributes become point fields attribute0, attribute1...; .ele attributes (regions) become cell
// fields ele_attribute0...; 4- or 10-node tetrahedra; indices start at 0 or 1 as the first point of
// the .node file says. '#' starts a comment.
#include "field_expression.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;
using io::TextScanner;

struct NodeFile {
  std::vector<std::array<double, 3>> points;
  std::vector<std::vector<double>> attributes;
  std::int64_t first_index = 0;
};

NodeFile read_node_file(const fs::path& file) {
  const std::string content = io::read_whole_file(file);
  TextScanner text(file, content, '#');
  NodeFile nodes;
  const std::int64_t count = text.next_int("number of points");
  const std::int64_t dimension = text.next_int("dimension");
  const std::int64_t attributes = text.next_int("number of attributes");
  const std::int64_t markers = text.next_int("number of boundary markers");
  if (dimension != 3) text.fail("dimension is " + std::to_string(dimension) + ", only 3-D .node files are read");
  if (attributes < 0 || attributes > 1000) text.fail("invalid number of attributes " + std::to_string(attributes));
  if (markers != 0 && markers != 1) text.fail("boundary marker count must be 0 or 1");
  io::check_count(file, text.place(), count, 2 * static_cast<std::size_t>(4 + attributes + markers), text.remaining(), "point");
  nodes.points.reserve(static_cast<std::size_t>(count));
  nodes.attributes.assign(static_cast<std::size_t>(attributes), {});
  for (std::int64_t p = 0; p < count; ++p) {
    const std::int64_t index = text.next_int("point number");
    if (p == 0) {
      if (index != 0 && index != 1) text.fail("the first point number must be 0 or 1, found " + std::to_string(index));
      nodes.first_index = index;
    } else if (index != nodes.first_index + p) {
      text.fail("point number " + std::to_string(index) + " out of sequence (expected " +
                std::to_string(nodes.first_index + p) + ")");
    }
    std::array<double, 3> point{};
    for (double& c : point) c = text.next_double("coordinate");
    nodes.points.push_back(point);
    for (auto& attribute : nodes.attributes) attribute.push_back(text.next_double("point attribute"));
    if (markers == 1) text.next_int("boundary marker");
  }
  if (!text.at_end()) text.fail("unexpected data after the " + std::to_string(count) + " points");
  return nodes;
}

void read_ele_file(const fs::path& file, std::int64_t first_index, CellMesh& mesh) {
  const std::string content = io::read_whole_file(file);
  TextScanner text(file, content, '#');
  const std::int64_t count = text.next_int("number of tetrahedra");
  const std::int64_t corners = text.next_int("nodes per tetrahedron");
  const std::int64_t attributes = text.next_int("number of attributes");
  if (corners != 4 && corners != 10) text.fail("nodes per tetrahedron must be 4 or 10, found " + std::to_string(corners));
  if (attributes < 0 || attributes > 1000) text.fail("invalid number of attributes " + std::to_string(attributes));
  io::check_count(file, text.place(), count, 2 * static_cast<std::size_t>(1 + corners + attributes), text.remaining(), "tetrahedron");
  for (std::int64_t a = 0; a < attributes; ++a) mesh.cell_fields.push_back({"ele_attribute" + std::to_string(a), {}});
  const auto points = static_cast<std::int64_t>(mesh.points.size());
  std::vector<std::int64_t> nodes(static_cast<std::size_t>(corners));
  for (std::int64_t t = 0; t < count; ++t) {
    const std::int64_t number = text.next_int("tetrahedron number");
    if (number != first_index + t)
      text.fail("tetrahedron number " + std::to_string(number) + " out of sequence (expected " + std::to_string(first_index + t) + ")");
    for (std::int64_t& node : nodes) {
      node = text.next_int("node index") - first_index;
      if (node < 0 || node >= points)
        text.fail("node index " + std::to_string(node + first_index) + " out of range (the .node file has " +
                  std::to_string(points) + " points numbered from " + std::to_string(first_index) + ")");
    }
    io::append_cell(mesh, corners == 4 ? kTetra : kQuadraticTetra, nodes);
    for (std::int64_t a = 0; a < attributes; ++a)
      mesh.cell_fields[static_cast<std::size_t>(a)].values.push_back(text.next_double("tetrahedron attribute"));
  }
  if (!text.at_end()) text.fail("unexpected data after the " + std::to_string(count) + " tetrahedra");
}

}  // namespace

CellMesh read_tetgen(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                     ConversionReport& report) {
  if (inputs.empty()) throw InputError("", "arguments", "no TetGen file given");
  fs::path node_file, ele_file;
  for (const fs::path& input : inputs) {
    const std::string ext = io::lower_extension(input);
    if (ext == ".node") node_file = input;
    else if (ext == ".ele") ele_file = input;
    else throw InputError(input, "file name", "a TetGen input must end in .node or .ele");
  }
  if (node_file.empty()) node_file = fs::path(ele_file).replace_extension(".node");
  if (ele_file.empty()) ele_file = fs::path(node_file).replace_extension(".ele");
  if (!fs::exists(node_file)) throw InputError(node_file, "open", "the .node file of this TetGen mesh is missing");
  if (!fs::exists(ele_file)) throw InputError(ele_file, "open", "the .ele file of this TetGen mesh is missing");

  NodeFile nodes = read_node_file(node_file);
  CellMesh mesh;
  mesh.points = std::move(nodes.points);
  mesh.points_were_float64 = true;
  for (std::size_t a = 0; a < nodes.attributes.size(); ++a)
    mesh.point_fields.push_back({"attribute" + std::to_string(a), "", std::move(nodes.attributes[a]), true});
  read_ele_file(ele_file, nodes.first_index, mesh);
  report.reader = "tetgen";
  io::finish_cells(mesh, ele_file, report);
  keep_requested_fields(mesh, options, ele_file);
  return mesh;
}

}  // namespace metacell::detail
