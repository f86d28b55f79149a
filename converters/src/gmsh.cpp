// gmsh.cpp — Gmsh .msh reader: formats 2.2 and 4.1, ASCII and binary.
//
// $Nodes and $Elements give the mesh (node tags may be sparse: they are mapped to indices), $NodeData
// views become point fields named by their first string tag (a later view of the same name — a later
// time step — replaces an earlier one; 3-component views become NAME_X/_Y/_Z/_Magnitude). 0-, 1- and
// 2-D elements are counted and skipped. Higher-order nodes are reordered from Gmsh's to VTK's order.
#include <bit>
#include <functional>
#include <memory>
#include <span>
#include <optional>
#include <unordered_map>

#include "field_expression.hpp"
#include "mapped_file.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;
using io::ByteReader;
using io::TextScanner;

struct GmshElementType {
  int gmsh;
  int nodes;
  std::uint8_t vtk;                     // 0 = no VTK equivalent (skipped, counted by its Gmsh number)
  std::vector<int> gmsh_index_of_vtk;  // empty = same order
};

const GmshElementType* element_type(int gmsh) {
  static const std::vector<GmshElementType> kTypes = {
      {1, 2, kLine, {}}, {2, 3, kTriangle, {}}, {3, 4, kQuad, {}}, {4, 4, kTetra, {}},
      {5, 8, kHexahedron, {}}, {6, 6, kWedge, {}}, {7, 5, kPyramid, {}}, {8, 3, kQuadraticEdge, {}},
      {9, 6, kQuadraticTriangle, {}}, {10, 9, 28, {}},
      {11, 10, kQuadraticTetra, {0, 1, 2, 3, 4, 5, 6, 7, 9, 8}},
      {12, 27, kTriquadraticHexahedron,
       {0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15, 22, 23, 21, 24, 20, 25, 26}},
      {13, 18, kBiquadraticQuadraticWedge, {0, 1, 2, 3, 4, 5, 6, 9, 7, 12, 14, 13, 8, 10, 11, 15, 17, 16}},
      // 14-node pyramid: VTK has no such cell; the quad-face centre (node 13) is dropped.
      {14, 14, kQuadraticPyramid, {0, 1, 2, 3, 4, 5, 8, 10, 6, 7, 9, 11, 12}},
      {15, 1, kVertex, {}}, {16, 8, kQuadraticQuad, {}},
      {17, 20, kQuadraticHexahedron, {0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 13, 9, 16, 18, 19, 17, 10, 12, 14, 15}},
      {18, 15, kQuadraticWedge, {0, 1, 2, 3, 4, 5, 6, 9, 7, 12, 14, 13, 8, 10, 11}},
      {19, 13, kQuadraticPyramid, {0, 1, 2, 3, 4, 5, 8, 10, 6, 7, 9, 11, 12}},
      {20, 9, 0, {}}, {21, 10, 0, {}}, {22, 12, 0, {}}, {23, 15, 0, {}}, {24, 15, 0, {}}, {25, 21, 0, {}},
      {26, 4, 0, {}}, {27, 5, 0, {}}, {28, 6, 0, {}},
  };
  for (const GmshElementType& t : kTypes)
    if (t.gmsh == gmsh) return &t;
  return nullptr;
}

// Reads numbers either as ASCII tokens or as binary values; binary stretches are embedded in the text.
class GmshInput {
 public:
  GmshInput(const fs::path& file, std::string_view text, MappedFile* map = nullptr) : file_(file), text_(file, text), map_(map) {}

  TextScanner& text() { return text_; }
  const fs::path& file() const { return file_; }
  bool binary() const { return binary_; }
  void set_binary(bool binary, bool swap) { binary_ = binary; swap_ = swap; }
  bool swapped() const { return swap_; }

  // Binary data starts right after the newline that ends the last ASCII line.
  void begin_binary() {
    if (binary_) bytes_.emplace(file_, text_.text(), text_.position(), swap_);
  }
  void end_binary() {
    if (binary_) text_.set_position(bytes_->position());
    bytes_.reset();
  }
  std::string place() const { return bytes_ ? bytes_->place() : text_.place(); }
  std::size_t position() const { return bytes_ ? bytes_->position() : text_.position(); }
  // The pages before the read position leave the resident set (a pass over a big file stays flat).
  void release_consumed() {
    if (map_ != nullptr) map_->release_before(position());
  }
  [[noreturn]] void fail(const std::string& what) const { throw InputError(file_, place(), what); }

  std::int64_t read_int(std::string_view what) {
    return bytes_ ? bytes_->read<std::int32_t>(what) : text_.next_int(what);
  }
  std::int64_t read_size(std::string_view what) {  // size_t in 4.1 binary
    if (!bytes_) return text_.next_int(what);
    const std::uint64_t value = bytes_->read<std::uint64_t>(what);
    if (value > (std::uint64_t{1} << 62)) fail(std::string(what) + " " + std::to_string(value) + " is absurdly large");
    return static_cast<std::int64_t>(value);
  }
  double read_double(std::string_view what) {
    if (!bytes_) return text_.next_double(what);
    const double value = bytes_->read<double>(what);
    if (!std::isfinite(value)) fail(std::string(what) + " is NaN or infinite");
    return value;
  }
  // Validates a header count: at least bytes_each (binary) or 2 characters per number (ASCII) remain.
  void check_count(std::int64_t count, std::size_t numbers_each, std::size_t bytes_each, std::string_view what) {
    if (bytes_) bytes_->need_items(count, bytes_each, what);
    else io::check_count(file_, text_.place(), count, 2 * numbers_each, text_.remaining(), what);
  }

 private:
  const fs::path& file_;
  TextScanner text_;
  bool binary_ = false;
  bool swap_ = false;
  std::optional<ByteReader> bytes_;
  MappedFile* map_;
};

struct RawElement {
  const GmshElementType* type;
  std::size_t first_node;  // into GmshMesh::element_nodes (node tags)
};

// An element as read: its type and node tags.
using ElementVisitor = std::function<void(const GmshElementType&, std::span<const std::int64_t>)>;

struct GmshMesh {
  double version = 0;
  ElementVisitor on_element;  // when set, elements go here instead of being kept
  std::vector<std::int64_t> tags;  // the element being read
  std::int64_t elements_read = 0;
  std::unordered_map<std::int64_t, std::int64_t> index_of_tag;
  std::vector<std::array<double, 3>> points;
  std::vector<RawElement> elements;
  std::vector<std::int64_t> element_nodes;
  std::vector<PointField> fields;
};

void expect_section_end(GmshInput& in, const std::string& name) {
  const std::string end = "$End" + name;
  const std::string_view token = in.text().next_token(end);
  if (token != end) in.text().fail("expected " + end + ", found '" + std::string(token.substr(0, 40)) + "'");
}

void add_node(GmshInput& in, GmshMesh& mesh, std::int64_t tag, const std::array<double, 3>& p) {
  if (!mesh.index_of_tag.emplace(tag, static_cast<std::int64_t>(mesh.points.size())).second)
    in.fail("node tag " + std::to_string(tag) + " appears twice");
  mesh.points.push_back(p);
}

void read_mesh_format(GmshInput& in, GmshMesh& mesh) {
  TextScanner& text = in.text();
  mesh.version = text.next_double("format version");
  const std::int64_t file_type = text.next_int("file type");
  const std::int64_t data_size = text.next_int("data size");
  if (mesh.version != 2.2 && mesh.version != 4.1 && mesh.version != 2.0 && mesh.version != 2.1)
    text.fail("unsupported Gmsh format version " + std::to_string(mesh.version) + " (2.2 and 4.1 are read)");
  if (file_type != 0 && file_type != 1) text.fail("file type must be 0 (ASCII) or 1 (binary)");
  if (data_size != 8) text.fail("data size " + std::to_string(data_size) + " is not 8 (double)");
  text.rest_of_line();
  bool swap = false;
  if (file_type == 1) {
    // The integer 1 in binary tells the byte order.
    ByteReader probe(in.file(), text.text(), text.position());
    const std::uint32_t one = probe.read<std::uint32_t>("byte-order check integer");
    if (one == 0x01000000u) swap = true;
    else if (one != 1u) probe.fail("byte-order check integer is " + std::to_string(one) + ", not 1");
    text.set_position(probe.position());
  }
  in.set_binary(file_type == 1, swap);
  expect_section_end(in, "MeshFormat");
}

void read_nodes_v2(GmshInput& in, GmshMesh& mesh) {
  const std::int64_t count = in.text().next_int("number of nodes");
  in.text().rest_of_line();
  in.begin_binary();
  in.check_count(count, 4, 4 + 24, "node");
  mesh.points.reserve(mesh.points.size() + static_cast<std::size_t>(count));
  for (std::int64_t n = 0; n < count; ++n) {
    const std::int64_t tag = in.read_int("node tag");
    std::array<double, 3> p{};
    for (double& c : p) c = in.read_double("node coordinate");
    add_node(in, mesh, tag, p);
  }
  in.end_binary();
}

void read_nodes_v4(GmshInput& in, GmshMesh& mesh) {
  in.text().rest_of_line();
  in.begin_binary();
  const std::int64_t blocks = in.read_size("number of entity blocks");
  const std::int64_t count = in.read_size("number of nodes");
  in.read_size("minimum node tag");
  in.read_size("maximum node tag");
  in.check_count(count, 4, 8 + 24, "node");
  in.check_count(blocks, 4, 12 + 8, "node entity block");
  mesh.points.reserve(mesh.points.size() + static_cast<std::size_t>(count));
  std::vector<std::int64_t> tags;
  for (std::int64_t b = 0; b < blocks; ++b) {
    const std::int64_t dimension = in.read_int("entity dimension");
    in.read_int("entity tag");
    const std::int64_t parametric = in.read_int("parametric flag");
    const std::int64_t in_block = in.read_size("nodes in block");
    const std::int64_t parameters = parametric ? std::clamp<std::int64_t>(dimension, 0, 3) : 0;
    in.check_count(in_block, 4 + static_cast<std::size_t>(parameters), 8 + 24 + 8 * static_cast<std::size_t>(parameters), "node");
    tags.resize(static_cast<std::size_t>(in_block));
    for (std::int64_t& tag : tags) tag = in.read_size("node tag");
    for (const std::int64_t tag : tags) {
      std::array<double, 3> p{};
      for (double& c : p) c = in.read_double("node coordinate");
      for (std::int64_t k = 0; k < parameters; ++k) in.read_double("node parametric coordinate");
      add_node(in, mesh, tag, p);
    }
  }
  if (static_cast<std::int64_t>(mesh.points.size()) != count)
    in.fail("$Nodes announces " + std::to_string(count) + " nodes, its blocks hold " + std::to_string(mesh.points.size()));
  in.end_binary();
}

const GmshElementType& checked_type(GmshInput& in, std::int64_t number) {
  const GmshElementType* type = element_type(static_cast<int>(number));
  if (type == nullptr) in.fail("unsupported element type " + std::to_string(number));
  return *type;
}

void add_element(GmshInput& in, GmshMesh& mesh, const GmshElementType& type, bool size_tags) {
  if (++mesh.elements_read % 4096 == 0) in.release_consumed();
  if (!mesh.on_element) {
    mesh.elements.push_back({&type, mesh.element_nodes.size()});
    for (int k = 0; k < type.nodes; ++k)
      mesh.element_nodes.push_back(size_tags ? in.read_size("element node tag") : in.read_int("element node tag"));
    return;
  }
  mesh.tags.resize(static_cast<std::size_t>(type.nodes));
  for (std::int64_t& tag : mesh.tags) tag = size_tags ? in.read_size("element node tag") : in.read_int("element node tag");
  mesh.on_element(type, mesh.tags);
}

void read_elements_v2(GmshInput& in, GmshMesh& mesh) {
  const std::int64_t count = in.text().next_int("number of elements");
  in.text().rest_of_line();
  in.begin_binary();
  in.check_count(count, 3, 4 * 3, "element");
  if (!in.binary()) {
    for (std::int64_t e = 0; e < count; ++e) {
      in.read_int("element tag");
      const GmshElementType& type = checked_type(in, in.read_int("element type"));
      const std::int64_t tags = in.read_int("number of element tags");
      if (tags < 0 || tags > 100) in.fail("invalid number of element tags " + std::to_string(tags));
      for (std::int64_t t = 0; t < tags; ++t) in.read_int("element tag");
      add_element(in, mesh, type, false);
    }
  } else {
    // Binary 2.2: blocks of (type, count, number of tags), then the elements of that block.
    for (std::int64_t done = 0; done < count;) {
      const GmshElementType& type = checked_type(in, in.read_int("element type"));
      const std::int64_t in_block = in.read_int("elements in block");
      const std::int64_t tags = in.read_int("number of element tags");
      if (tags < 0 || tags > 100) in.fail("invalid number of element tags " + std::to_string(tags));
      if (in_block <= 0 || in_block > count - done) in.fail("element block count " + std::to_string(in_block) + " is inconsistent");
      in.check_count(in_block, 0, 4 * static_cast<std::size_t>(1 + tags + type.nodes), "element");
      for (std::int64_t e = 0; e < in_block; ++e) {
        in.read_int("element tag");
        for (std::int64_t t = 0; t < tags; ++t) in.read_int("element tag");
        add_element(in, mesh, type, false);
      }
      done += in_block;
    }
  }
  in.end_binary();
}

void read_elements_v4(GmshInput& in, GmshMesh& mesh) {
  in.text().rest_of_line();
  in.begin_binary();
  const std::int64_t blocks = in.read_size("number of entity blocks");
  const std::int64_t count = in.read_size("number of elements");
  in.read_size("minimum element tag");
  in.read_size("maximum element tag");
  in.check_count(count, 2, 16, "element");
  in.check_count(blocks, 4, 12 + 8, "element entity block");
  std::int64_t total = 0;
  for (std::int64_t b = 0; b < blocks; ++b) {
    in.read_int("entity dimension");
    in.read_int("entity tag");
    const GmshElementType& type = checked_type(in, in.read_int("element type"));
    const std::int64_t in_block = in.read_size("elements in block");
    in.check_count(in_block, 1 + static_cast<std::size_t>(type.nodes), 8 * static_cast<std::size_t>(1 + type.nodes), "element");
    for (std::int64_t e = 0; e < in_block; ++e) {
      in.read_size("element tag");
      add_element(in, mesh, type, true);
    }
    total += in_block;
  }
  if (total != count) in.fail("$Elements announces " + std::to_string(count) + " elements, its blocks hold " + std::to_string(total));
  in.end_binary();
}

// A quoted string tag: the rest of the line, quotes removed.
std::string string_tag(TextScanner& text) {
  text.peek_token();  // skip to the tag
  std::string line(text.rest_of_line());
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  if (line.size() >= 2 && line.front() == '"' && line.back() == '"') line = line.substr(1, line.size() - 2);
  return line;
}

void read_node_data(GmshInput& in, GmshMesh& mesh) {
  TextScanner& text = in.text();
  const std::int64_t string_tags = text.next_int("number of string tags");
  if (string_tags < 0 || string_tags > 100) text.fail("invalid number of string tags");
  std::string name = "node_data";
  for (std::int64_t t = 0; t < string_tags; ++t) {
    const std::string tag = string_tag(text);
    if (t == 0 && !tag.empty()) name = tag;
  }
  const std::int64_t real_tags = text.next_int("number of real tags");
  if (real_tags < 0 || real_tags > 100) text.fail("invalid number of real tags");
  for (std::int64_t t = 0; t < real_tags; ++t) text.next_double("real tag");
  const std::int64_t int_tags = text.next_int("number of integer tags");
  if (int_tags < 3 || int_tags > 100) text.fail("a $NodeData view needs at least 3 integer tags (step, components, count)");
  std::vector<std::int64_t> ints;
  for (std::int64_t t = 0; t < int_tags; ++t) ints.push_back(text.next_int("integer tag"));
  const std::int64_t components = ints[1], count = ints[2];
  if (components != 1 && components != 3 && components != 9)
    text.fail("$NodeData '" + name + "' has " + std::to_string(components) + " components (1, 3 or 9 are read)");
  text.rest_of_line();
  in.begin_binary();
  in.check_count(count, 1 + static_cast<std::size_t>(components), 4 + 8 * static_cast<std::size_t>(components), "node value");
  std::vector<double> values(mesh.points.size() * static_cast<std::size_t>(components), 0.0);
  std::vector<bool> seen(mesh.points.size(), false);
  for (std::int64_t v = 0; v < count; ++v) {
    const std::int64_t tag = in.read_int("node tag");
    const auto found = mesh.index_of_tag.find(tag);
    if (found == mesh.index_of_tag.end()) in.fail("$NodeData '" + name + "' refers to unknown node tag " + std::to_string(tag));
    const auto index = static_cast<std::size_t>(found->second);
    seen[index] = true;
    for (std::int64_t c = 0; c < components; ++c)
      values[index * static_cast<std::size_t>(components) + static_cast<std::size_t>(c)] = in.read_double("node value");
  }
  in.end_binary();
  const auto missing = std::count(seen.begin(), seen.end(), false);
  if (missing > 0)
    in.fail("$NodeData '" + name + "' has no value for " + std::to_string(missing) + " of " +
            std::to_string(mesh.points.size()) + " nodes");
  std::vector<PointField> view;
  io::add_component_fields(view, name, values, static_cast<int>(components));
  for (PointField& field : view) {
    field.was_float64 = true;
    const auto same = std::find_if(mesh.fields.begin(), mesh.fields.end(), [&](const PointField& f) { return f.name == field.name; });
    if (same != mesh.fields.end()) *same = std::move(field);  // a later time step replaces the earlier one
    else mesh.fields.push_back(std::move(field));
  }
}

// Skips a section this reader does not need; binary content cannot contain "$End<name>" plausibly.
void skip_section(GmshInput& in, const std::string& name) {
  const std::string end = "$End" + name;
  const std::size_t found = in.text().text().find(end, in.text().position());
  if (found == std::string_view::npos) in.text().fail("section $" + name + " has no " + end);
  in.text().set_position(found + end.size());
}

// Element e's nodes as point indices in VTK order (`nodes` is scratch); false for an element type
// VTK has no equivalent of (counted by the caller).
bool element_cell(GmshInput& in, const std::unordered_map<std::int64_t, std::int64_t>& index_of_tag, std::size_t e,
                  const GmshElementType& type, std::span<const std::int64_t> tags, std::vector<std::int64_t>& nodes,
                  std::vector<std::int64_t>& ordered) {
  nodes.clear();
  for (const std::int64_t tag : tags) {
    const auto found = index_of_tag.find(tag);
    if (found == index_of_tag.end())
      throw InputError(in.file(), "$Elements, element " + std::to_string(e), "refers to unknown node tag " + std::to_string(tag));
    nodes.push_back(found->second);
  }
  if (type.vtk == 0) return false;
  ordered.clear();
  if (type.gmsh_index_of_vtk.empty()) ordered = nodes;
  else
    for (const int k : type.gmsh_index_of_vtk) ordered.push_back(nodes[static_cast<std::size_t>(k)]);
  return true;
}

CellMesh build_cell_mesh(GmshInput& in, GmshMesh& mesh) {
  CellMesh cells;
  cells.points = std::move(mesh.points);
  cells.points_were_float64 = true;
  cells.point_fields = std::move(mesh.fields);
  std::vector<std::int64_t> nodes, ordered;
  for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
    const GmshElementType& type = *mesh.elements[e].type;
    const std::span<const std::int64_t> tags(mesh.element_nodes.data() + mesh.elements[e].first_node, static_cast<std::size_t>(type.nodes));
    if (element_cell(in, mesh.index_of_tag, e, type, tags, nodes, ordered)) io::append_cell(cells, type.vtk, ordered);
  }
  return cells;
}

// Where an $Elements section starts (after its name), to read it again.
struct SectionMark {
  std::size_t offset = 0, line = 1;
};

// Reads the whole file; with mesh.on_element set the elements are passed there, not kept, and
// the $Elements sections are marked.
void read_sections(GmshInput& in, GmshMesh& mesh, std::vector<SectionMark>* elements) {
  TextScanner& text = in.text();
  if (text.at_end() || text.peek_token() != "$MeshFormat")
    text.fail("not a Gmsh file: it must start with $MeshFormat");
  bool have_nodes = false, have_elements = false;
  while (!text.at_end()) {
    const std::string section(text.next_token("section name"));
    if (section.empty() || section[0] != '$') text.fail("expected a $Section, found '" + section.substr(0, 40) + "'");
    const std::string name = section.substr(1);
    if (name == "MeshFormat") {
      read_mesh_format(in, mesh);
      continue;
    }
    if (mesh.version == 0) text.fail("$MeshFormat must come first");
    const bool v4 = mesh.version >= 4;
    if (name == "Nodes") {
      v4 ? read_nodes_v4(in, mesh) : read_nodes_v2(in, mesh);
      have_nodes = true;
    } else if (name == "Elements") {
      if (elements != nullptr) elements->push_back({text.position(), text.line()});
      v4 ? read_elements_v4(in, mesh) : read_elements_v2(in, mesh);
      have_elements = true;
    } else if (name == "NodeData") {
      if (!have_nodes) text.fail("$NodeData before $Nodes");
      read_node_data(in, mesh);
    } else {
      skip_section(in, name);
      continue;
    }
    expect_section_end(in, name);
  }
  if (!have_nodes || !have_elements) text.fail("the file has no $Nodes or no $Elements section");
}

// What a replay of the $Elements sections needs from the first pass.
struct GmshElements {
  fs::path file;
  double version = 0;
  bool binary = false, swap = false;
  std::vector<SectionMark> sections;
  std::unordered_map<std::int64_t, std::int64_t> index_of_tag;
  std::int64_t points = 0;
};

// The elements read again from their sections, as cells in chunks (checked as finish_cells()
// checks them; elements VTK has no type for and 2-D cells counted as skipped).
void replay_elements(const GmshElements& source, const CellChunkSink& sink, ConversionReport& report) {
  MappedFile content(source.file);
  GmshInput in(source.file, content.bytes(), &content);
  in.set_binary(source.binary, source.swap);
  GmshMesh mesh;
  mesh.version = source.version;
  CellMesh chunk;
  std::int64_t first = 0, element = 0;
  std::vector<std::int64_t> nodes, ordered;
  auto flush = [&] {
    if (chunk.types.empty()) return;
    const std::int64_t count = static_cast<std::int64_t>(chunk.types.size());
    io::finish_cell_chunk(chunk, first, source.points, source.file, report);
    sink(chunk, first);
    first += count;
    chunk = CellMesh{};
  };
  mesh.on_element = [&](const GmshElementType& type, std::span<const std::int64_t> tags) {
    if (element_cell(in, source.index_of_tag, static_cast<std::size_t>(element++), type, tags, nodes, ordered)) {
      io::append_cell(chunk, type.vtk, ordered);
    } else {
      ++report.cells_skipped_by_type["gmsh_type_" + std::to_string(type.gmsh)];
    }
    if (static_cast<std::int64_t>(chunk.types.size()) == kCellChunk) flush();
  };
  for (const SectionMark& section : source.sections) {
    in.text().resume_at(section.offset, section.line);
    mesh.version >= 4 ? read_elements_v4(in, mesh) : read_elements_v2(in, mesh);
  }
  flush();
}

}  // namespace

CellMesh read_gmsh(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  MappedFile content(file);
  GmshInput in(file, content.bytes(), &content);
  GmshMesh mesh;
  read_sections(in, mesh, nullptr);
  // Elements without a VTK equivalent are counted here; the rest go through finish_cells.
  for (const RawElement& element : mesh.elements)
    if (element.type->vtk == 0) ++report.cells_skipped_by_type["gmsh_type_" + std::to_string(element.type->gmsh)];
  CellMesh cells = build_cell_mesh(in, mesh);
  report.reader = "gmsh";
  io::finish_cells(cells, file, report);
  keep_requested_fields(cells, options, file);
  return cells;
}

std::optional<StreamedCells> stream_gmsh(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  auto elements = std::make_shared<GmshElements>();
  StreamedCells streamed;
  {
    MappedFile content(file);
    GmshInput in(file, content.bytes(), &content);
    GmshMesh mesh;
    mesh.on_element = [&](const GmshElementType&, std::span<const std::int64_t>) { ++streamed.cells; };
    read_sections(in, mesh, &elements->sections);
    elements->file = file;
    elements->version = mesh.version;
    elements->binary = in.binary();
    elements->swap = in.swapped();
    elements->index_of_tag = std::move(mesh.index_of_tag);
    elements->points = static_cast<std::int64_t>(mesh.points.size());
    streamed.vertices.points = std::move(mesh.points);
    streamed.vertices.points_were_float64 = true;
    streamed.vertices.point_fields = std::move(mesh.fields);
  }
  report.reader = "gmsh";
  io::finish_points(streamed.vertices, file);
  keep_requested_fields(streamed.vertices, options, file);
  streamed.note = "streamed: the $Elements were read from the file in chunks, never whole";
  streamed.chunks = [elements](const CellChunkSink& sink, ConversionReport& counts) { replay_elements(*elements, sink, counts); };
  return streamed;
}

}  // namespace metacell::detail
