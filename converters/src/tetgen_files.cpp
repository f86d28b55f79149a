// tetgen_files.cpp — TetGen .node/.ele reader (either file may be given; the sibling is found by name).
//
// .node attributes become point fields attribute0, attribute1...; .ele attributes (regions) become cell
// fields ele_attribute0...; 4- or 10-node tetrahedra; indices start at 0 or 1 as the first point of
// the .node file says. '#' starts a comment.
#include "field_expression.hpp"
#include "mapped_file.hpp"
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

struct EleHeader {
  std::int64_t count = 0, corners = 4, attributes = 0;
};

EleHeader read_ele_header(TextScanner& text, const fs::path& file) {
  EleHeader ele;
  ele.count = text.next_int("number of tetrahedra");
  ele.corners = text.next_int("nodes per tetrahedron");
  ele.attributes = text.next_int("number of attributes");
  if (ele.corners != 4 && ele.corners != 10) text.fail("nodes per tetrahedron must be 4 or 10, found " + std::to_string(ele.corners));
  if (ele.attributes < 0 || ele.attributes > 1000) text.fail("invalid number of attributes " + std::to_string(ele.attributes));
  io::check_count(file, text.place(), ele.count, 2 * static_cast<std::size_t>(1 + ele.corners + ele.attributes), text.remaining(),
                  "tetrahedron");
  return ele;
}

// The tetrahedra after the header: visit(t, nodes (0-based), attributes) for each.
template <class Visit>
void read_ele_tets(TextScanner& text, const EleHeader& ele, std::int64_t first_index, std::int64_t points, Visit visit) {
  std::vector<std::int64_t> nodes(static_cast<std::size_t>(ele.corners));
  std::vector<double> attributes(static_cast<std::size_t>(ele.attributes));
  for (std::int64_t t = 0; t < ele.count; ++t) {
    const std::int64_t number = text.next_int("tetrahedron number");
    if (number != first_index + t)
      text.fail("tetrahedron number " + std::to_string(number) + " out of sequence (expected " + std::to_string(first_index + t) + ")");
    for (std::int64_t& node : nodes) {
      node = text.next_int("node index") - first_index;
      if (node < 0 || node >= points)
        text.fail("node index " + std::to_string(node + first_index) + " out of range (the .node file has " +
                  std::to_string(points) + " points numbered from " + std::to_string(first_index) + ")");
    }
    for (double& a : attributes) a = text.next_double("tetrahedron attribute");
    visit(t, nodes, attributes);
  }
  if (!text.at_end()) text.fail("unexpected data after the " + std::to_string(ele.count) + " tetrahedra");
}

void read_ele_file(const fs::path& file, std::int64_t first_index, CellMesh& mesh) {
  const MappedFile content(file);
  TextScanner text(file, content.bytes(), '#');
  const EleHeader ele = read_ele_header(text, file);
  for (std::int64_t a = 0; a < ele.attributes; ++a) mesh.cell_fields.push_back({"ele_attribute" + std::to_string(a), {}});
  read_ele_tets(text, ele, first_index, static_cast<std::int64_t>(mesh.points.size()),
                [&](std::int64_t, const std::vector<std::int64_t>& nodes, const std::vector<double>& attributes) {
                  io::append_cell(mesh, ele.corners == 4 ? kTetra : kQuadraticTetra, nodes);
                  for (std::size_t a = 0; a < attributes.size(); ++a) mesh.cell_fields[a].values.push_back(attributes[a]);
                });
}

struct TetGenFiles {
  fs::path node, ele;
};

TetGenFiles tetgen_files(const std::vector<std::filesystem::path>& inputs) {
  if (inputs.empty()) throw InputError("", "arguments", "no TetGen file given");
  TetGenFiles files;
  for (const fs::path& input : inputs) {
    const std::string ext = io::lower_extension(input);
    if (ext == ".node") files.node = input;
    else if (ext == ".ele") files.ele = input;
    else throw InputError(input, "file name", "a TetGen input must end in .node or .ele");
  }
  if (files.node.empty()) files.node = fs::path(files.ele).replace_extension(".node");
  if (files.ele.empty()) files.ele = fs::path(files.node).replace_extension(".ele");
  if (!fs::exists(files.node)) throw InputError(files.node, "open", "the .node file of this TetGen mesh is missing");
  if (!fs::exists(files.ele)) throw InputError(files.ele, "open", "the .ele file of this TetGen mesh is missing");
  return files;
}

CellMesh read_points(const fs::path& node_file, NodeFile& nodes) {
  nodes = read_node_file(node_file);
  CellMesh mesh;
  mesh.points = std::move(nodes.points);
  mesh.points_were_float64 = true;
  for (std::size_t a = 0; a < nodes.attributes.size(); ++a)
    mesh.point_fields.push_back({"attribute" + std::to_string(a), "", std::move(nodes.attributes[a]), true});
  return mesh;
}

// The .ele tetrahedra read again after the header, chunk by chunk.
void replay_tets(const fs::path& file, std::size_t data_offset, std::size_t data_line, const EleHeader& ele,
                 std::int64_t first_index, std::int64_t points, const CellChunkSink& sink, ConversionReport& report) {
  MappedFile content(file);
  TextScanner text(file, content.bytes(), '#');
  text.resume_at(data_offset, data_line);
  CellMesh chunk;
  std::int64_t first = 0;
  auto flush = [&] {
    if (chunk.types.empty()) return;
    content.release_before(text.position());
    io::finish_cell_chunk(chunk, first, points, file, report);
    sink(chunk, first);
    first += static_cast<std::int64_t>(chunk.types.size());
    chunk = CellMesh{};
  };
  read_ele_tets(text, ele, first_index, points, [&](std::int64_t, const std::vector<std::int64_t>& nodes, const std::vector<double>&) {
    io::append_cell(chunk, ele.corners == 4 ? kTetra : kQuadraticTetra, nodes);
    if (static_cast<std::int64_t>(chunk.types.size()) == kCellChunk) flush();
  });
  flush();
}

}  // namespace

CellMesh read_tetgen(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                     ConversionReport& report) {
  const TetGenFiles files = tetgen_files(inputs);
  NodeFile nodes;
  CellMesh mesh = read_points(files.node, nodes);
  read_ele_file(files.ele, nodes.first_index, mesh);
  report.reader = "tetgen";
  io::finish_cells(mesh, files.ele, report);
  keep_requested_fields(mesh, options, files.ele);
  return mesh;
}

std::optional<StreamedCells> stream_tetgen(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                                           ConversionReport& report) {
  const TetGenFiles files = tetgen_files(inputs);
  NodeFile nodes;
  StreamedCells streamed;
  streamed.vertices = read_points(files.node, nodes);
  EleHeader ele;
  std::size_t data_offset = 0, data_line = 1;
  {
    const MappedFile content(files.ele);
    TextScanner text(files.ele, content.bytes(), '#');
    ele = read_ele_header(text, files.ele);
    data_offset = text.position();
    data_line = text.line();
  }
  // The region attributes are cell fields: named here so that asking for one falls back to convert().
  for (std::int64_t a = 0; a < ele.attributes; ++a) streamed.vertices.cell_fields.push_back({"ele_attribute" + std::to_string(a), {}});
  report.reader = "tetgen";
  io::finish_points(streamed.vertices, files.ele);
  keep_requested_fields(streamed.vertices, options, files.ele);
  streamed.cells = ele.count;
  streamed.note = "streamed: the .ele tetrahedra were read in chunks, never whole";
  if (ele.count > 0)
    streamed.chunks = [file = files.ele, data_offset, data_line, ele, first_index = nodes.first_index,
                       points = static_cast<std::int64_t>(streamed.vertices.points.size())](const CellChunkSink& sink, ConversionReport& counts) {
      replay_tets(file, data_offset, data_line, ele, first_index, points, sink, counts);
    };
  return streamed;
}

}  // namespace metacell::detail
