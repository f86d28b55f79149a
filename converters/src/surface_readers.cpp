// surface_readers.cpp — STL, OBJ, PLY, OFF and TetGen .poly parsing into points and polygons.
#include "surface_readers.hpp"

#include <bit>
#include <map>
#include <charconv>
#include <optional>
#include <sstream>

#include "reader_support.hpp"
#include "metacell/converters.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;
using io::ByteReader;
using io::TextScanner;

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Every polygon needs at least three corners, all of them existing points.
void add_face(TextScanner* text, const fs::path& file, PolygonSurface& surface, std::vector<std::int64_t> face,
              const std::string& place) {
  if (face.size() < 3) {
    if (text) text->fail("a face needs at least 3 vertices, found " + std::to_string(face.size()));
    throw InputError(file, place, "a face needs at least 3 vertices");
  }
  for (const std::int64_t v : face)
    if (v < 0 || v >= static_cast<std::int64_t>(surface.points.size())) {
      const std::string what = "vertex index " + std::to_string(v) + " out of range (" + std::to_string(surface.points.size()) + " vertices)";
      if (text) text->fail(what);
      throw InputError(file, place, what);
    }
  surface.faces.push_back(std::move(face));
}

// --- STL ---

void expect_word(TextScanner& text, std::string_view word) {
  const std::string token = lower(text.next_token(word));
  if (token != word) text.fail("expected '" + std::string(word) + "', found '" + token.substr(0, 40) + "'");
}

PolygonSurface read_stl_ascii(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  surface.format = "stl-ascii";
  TextScanner text(file, content);
  expect_word(text, "solid");
  text.rest_of_line();  // the solid's name
  while (true) {
    const std::string keyword = lower(text.next_token("'facet' or 'endsolid'"));
    if (keyword == "endsolid") break;
    if (keyword != "facet") text.fail("expected 'facet' or 'endsolid', found '" + keyword.substr(0, 40) + "'");
    expect_word(text, "normal");
    for (int k = 0; k < 3; ++k) text.next_double("normal component");
    expect_word(text, "outer");
    expect_word(text, "loop");
    std::vector<std::int64_t> face;
    for (int corner = 0; corner < 3; ++corner) {
      expect_word(text, "vertex");
      std::array<double, 3> p{};
      for (double& c : p) c = text.next_double("vertex coordinate");
      face.push_back(static_cast<std::int64_t>(surface.points.size()));
      surface.points.push_back(p);
    }
    expect_word(text, "endloop");
    expect_word(text, "endfacet");
    surface.faces.push_back(std::move(face));
  }
  return surface;
}

PolygonSurface read_stl_binary(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  surface.format = "stl-binary";
  ByteReader bytes(file, content, 80, std::endian::native == std::endian::big);
  if (content.size() < 84) bytes.fail("binary STL shorter than its 84-byte header");
  const std::uint32_t count = bytes.read<std::uint32_t>("triangle count");
  if (content.size() != 84 + 50 * std::uint64_t{count})
    bytes.fail("binary STL header says " + std::to_string(count) + " triangles (" + std::to_string(84 + 50 * std::uint64_t{count}) +
               " bytes), the file has " + std::to_string(content.size()) + " bytes");
  surface.points.reserve(3 * std::size_t{count});
  for (std::uint32_t t = 0; t < count; ++t) {
    bytes.skip(12, "normal");
    std::vector<std::int64_t> face;
    for (int corner = 0; corner < 3; ++corner) {
      std::array<double, 3> p{};
      for (double& c : p) c = bytes.read<float>("vertex coordinate");
      if (!io::is_finite_point(p)) bytes.fail("triangle " + std::to_string(t) + " has a NaN or infinite coordinate");
      face.push_back(static_cast<std::int64_t>(surface.points.size()));
      surface.points.push_back(p);
    }
    bytes.skip(2, "attribute byte count");
    surface.faces.push_back(std::move(face));
  }
  return surface;
}

PolygonSurface read_stl(const fs::path& file, std::string_view content) {
  // "solid" also starts some binary headers: ASCII only when the size does not match a binary file.
  // A text STL's first bytes hold "facet" or "endsolid" and no NUL; binary headers may say "solid" too.
  const std::string head = lower(content.substr(0, 512));
  const bool looks_ascii = head.rfind("solid", 0) == 0 && head.find('\0') == std::string::npos &&
                           (head.find("facet") != std::string::npos || head.find("endsolid") != std::string::npos);
  if (looks_ascii && content.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, content.data() + 80, 4);
    if (content.size() == 84 + 50 * std::uint64_t{count}) return read_stl_binary(file, content);
  }
  return looks_ascii ? read_stl_ascii(file, content) : read_stl_binary(file, content);
}

// Line-oriented formats (OBJ, OFF, .poly, PLY header): the non-blank lines as tokens.
class LineReader {
 public:
  LineReader(const fs::path& file, std::string_view text, char comment) : file_(file), text_(text), comment_(comment) {}
  // False at end of file; otherwise fills tokens (never empty).
  bool next(std::vector<std::string_view>& tokens) {
    while (pos_ < text_.size()) {
      const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
      std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      if (comment_ != '\0') line = line.substr(0, line.find(comment_));
      tokens.clear();
      std::size_t at = 0;
      while (at < line.size()) {
        while (at < line.size() && std::isspace(static_cast<unsigned char>(line[at]))) ++at;
        std::size_t stop = at;
        while (stop < line.size() && !std::isspace(static_cast<unsigned char>(line[stop]))) ++stop;
        if (stop > at) tokens.push_back(line.substr(at, stop - at));
        at = stop;
      }
      if (!tokens.empty()) return true;
    }
    return false;
  }
  void next_required(std::vector<std::string_view>& tokens, std::string_view what) {
    if (!next(tokens)) fail("unexpected end of file, expected " + std::string(what));
  }
  std::size_t offset() const { return std::min(pos_, text_.size()); }  // where the next line starts
  std::string place() const { return "line " + std::to_string(line_); }
  [[noreturn]] void fail(const std::string& what) const { throw InputError(file_, place(), what); }
  std::int64_t integer(std::string_view token, std::string_view what) const {
    std::int64_t value = 0;
    const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (error != std::errc() || end != token.data() + token.size())
      fail("expected " + std::string(what) + " (an integer), found '" + std::string(token) + "'");
    return value;
  }
  double number(std::string_view token, std::string_view what) const {
    double value = 0;
    const char* begin = token.data() + (!token.empty() && token[0] == '+');
    const auto [end, error] = std::from_chars(begin, token.data() + token.size(), value);
    if (error != std::errc() || end != token.data() + token.size())
      fail("expected " + std::string(what) + " (a number), found '" + std::string(token) + "'");
    if (!std::isfinite(value)) fail(std::string(what) + " is NaN or infinite");
    return value;
  }
  void need(const std::vector<std::string_view>& tokens, std::size_t count, std::string_view what) const {
    if (tokens.size() < count)
      fail(std::string(what) + " needs " + std::to_string(count) + " values, the line has " + std::to_string(tokens.size()));
  }
  const fs::path& file() const { return file_; }

 private:
  const fs::path& file_;
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

std::array<double, 3> point_from(const LineReader& lines, const std::vector<std::string_view>& t, std::size_t first) {
  lines.need(t, first + 3, "a vertex");
  return {lines.number(t[first], "x"), lines.number(t[first + 1], "y"), lines.number(t[first + 2], "z")};
}

void check_face(const LineReader& lines, const PolygonSurface& surface, const std::vector<std::int64_t>& face) {
  if (face.size() < 3) lines.fail("a face needs at least 3 vertices, found " + std::to_string(face.size()));
  for (const std::int64_t v : face)
    if (v < 0 || v >= static_cast<std::int64_t>(surface.points.size()))
      lines.fail("vertex index out of range (" + std::to_string(surface.points.size()) + " vertices so far)");
}

// --- OBJ ---

PolygonSurface read_obj(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  surface.format = "obj";
  LineReader lines(file, content, '#');
  std::vector<std::string_view> t;
  while (lines.next(t)) {
    if (t[0] == "v") {
      surface.points.push_back(point_from(lines, t, 1));
    } else if (t[0] == "f") {
      std::vector<std::int64_t> face;
      for (std::size_t k = 1; k < t.size(); ++k) {
        const std::int64_t index = lines.integer(t[k].substr(0, t[k].find('/')), "face vertex index");
        if (index == 0) lines.fail("face vertex index 0 (OBJ counts from 1)");
        face.push_back(index > 0 ? index - 1 : static_cast<std::int64_t>(surface.points.size()) + index);
      }
      check_face(lines, surface, face);
      surface.faces.push_back(std::move(face));
    }
    // vt, vn, g, o, s, usemtl, mtllib, l: not part of the closed surface
  }
  return surface;
}

// --- OFF ---

PolygonSurface read_off(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  surface.format = "off";
  LineReader lines(file, content, '#');
  std::vector<std::string_view> t;
  lines.next_required(t, "the OFF header");
  if (t[0] != "OFF") lines.fail("not an OFF file: it must start with 'OFF', found '" + std::string(t[0].substr(0, 20)) + "'");
  if (t.size() == 1) lines.next_required(t, "vertex and face counts");
  else t.erase(t.begin());
  lines.need(t, 2, "the counts line");
  const std::int64_t vertices = lines.integer(t[0], "vertex count");
  const std::int64_t faces = lines.integer(t[1], "face count");
  io::check_count(file, lines.place(), vertices, 6, content.size() - lines.offset(), "vertex");
  io::check_count(file, lines.place(), faces, 8, content.size() - lines.offset(), "face");
  surface.points.reserve(static_cast<std::size_t>(vertices));
  for (std::int64_t v = 0; v < vertices; ++v) {
    lines.next_required(t, "a vertex");
    surface.points.push_back(point_from(lines, t, 0));
  }
  for (std::int64_t f = 0; f < faces; ++f) {
    lines.next_required(t, "a face");
    const std::int64_t corners = lines.integer(t[0], "corner count");
    if (corners < 3 || static_cast<std::size_t>(corners) + 1 > t.size())
      lines.fail("face with " + std::to_string(corners) + " corners but " + std::to_string(t.size() - 1) + " indices");
    std::vector<std::int64_t> face;
    for (std::int64_t k = 1; k <= corners; ++k) face.push_back(lines.integer(t[static_cast<std::size_t>(k)], "vertex index"));
    check_face(lines, surface, face);
    surface.faces.push_back(std::move(face));
  }
  return surface;
}

// --- TetGen .poly ---

std::vector<std::array<double, 3>> read_poly_points(LineReader& lines, std::int64_t count, std::int64_t attributes,
                                                    std::int64_t markers, std::int64_t& first_index, std::size_t bytes_left) {
  io::check_count(lines.file(), lines.place(), count, 8, bytes_left, "point");
  std::vector<std::array<double, 3>> points;
  std::vector<std::string_view> t;
  for (std::int64_t p = 0; p < count; ++p) {
    lines.next_required(t, "a point");
    lines.need(t, static_cast<std::size_t>(4 + attributes + markers), "a point");
    const std::int64_t number = lines.integer(t[0], "point number");
    if (p == 0) first_index = number;
    if (number != first_index + p || (p == 0 && number != 0 && number != 1))
      lines.fail("point number " + std::to_string(number) + " out of sequence");
    points.push_back(point_from(lines, t, 1));
  }
  return points;
}

PolygonSurface read_poly(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  surface.format = "poly";
  LineReader lines(file, content, '#');
  std::vector<std::string_view> t;
  lines.next_required(t, "the point header");
  lines.need(t, 1, "the point header");
  const std::int64_t count = lines.integer(t[0], "point count");
  const std::int64_t dimension = t.size() > 1 ? lines.integer(t[1], "dimension") : 3;
  const std::int64_t attributes = t.size() > 2 ? lines.integer(t[2], "attribute count") : 0;
  const std::int64_t markers = t.size() > 3 ? lines.integer(t[3], "marker flag") : 0;
  if (dimension != 3) lines.fail("only 3-D .poly files are read");
  if (attributes < 0 || attributes > 1000 || markers < 0 || markers > 1) lines.fail("invalid attribute or marker count");
  std::int64_t first_index = 0;
  if (count > 0) {
    surface.points = read_poly_points(lines, count, attributes, markers, first_index, content.size() - lines.offset());
  } else {
    // Points live in the sibling .node file.
    const fs::path node_file = fs::path(file).replace_extension(".node");
    const std::string node_content = io::read_whole_file(node_file);
    LineReader node_lines(node_file, node_content, '#');
    node_lines.next_required(t, "the point header");
    node_lines.need(t, 4, "the point header");
    surface.points = read_poly_points(node_lines, node_lines.integer(t[0], "point count"), node_lines.integer(t[2], "attribute count"),
                                      node_lines.integer(t[3], "marker flag"), first_index, node_content.size());
  }
  lines.next_required(t, "the facet header");
  const std::int64_t facets = lines.integer(t[0], "facet count");
  const std::int64_t facet_markers = t.size() > 1 ? lines.integer(t[1], "marker flag") : 0;
  io::check_count(file, lines.place(), facets, 4, content.size() - lines.offset(), "facet");
  for (std::int64_t f = 0; f < facets; ++f) {
    lines.next_required(t, "a facet header");
    const std::int64_t polygons = lines.integer(t[0], "polygon count");
    const std::int64_t facet_holes = t.size() > 1 ? lines.integer(t[1], "hole count") : 0;
    (void)facet_markers;
    if (polygons < 1 || polygons > 1000000) lines.fail("facet with " + std::to_string(polygons) + " polygons");
    if (facet_holes != 0) lines.fail("facets with holes are not supported");
    for (std::int64_t p = 0; p < polygons; ++p) {
      lines.next_required(t, "a polygon");
      const std::int64_t corners = lines.integer(t[0], "corner count");
      if (corners < 3 || static_cast<std::size_t>(corners) + 1 > t.size())
        lines.fail("polygon with " + std::to_string(corners) + " corners but " + std::to_string(t.size() - 1) + " indices");
      std::vector<std::int64_t> face;
      for (std::int64_t k = 1; k <= corners; ++k)
        face.push_back(lines.integer(t[static_cast<std::size_t>(k)], "vertex index") - first_index);
      check_face(lines, surface, face);
      surface.faces.push_back(std::move(face));
    }
  }
  if (lines.next(t)) {
    const std::int64_t holes = lines.integer(t[0], "hole count");
    io::check_count(file, lines.place(), holes, 8, content.size() - lines.offset(), "hole");
    for (std::int64_t h = 0; h < holes; ++h) {
      lines.next_required(t, "a hole point");
      surface.holes.push_back(point_from(lines, t, 1));
    }
  }
  return surface;  // regions, if any, do not change the mesh
}

// --- PLY ---

struct PlyType {
  std::size_t size = 0;
  bool is_float = false;
  bool is_signed = false;
};

std::optional<PlyType> ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType{1, false, true};
  if (name == "uchar" || name == "uint8") return PlyType{1, false, false};
  if (name == "short" || name == "int16") return PlyType{2, false, true};
  if (name == "ushort" || name == "uint16") return PlyType{2, false, false};
  if (name == "int" || name == "int32") return PlyType{4, false, true};
  if (name == "uint" || name == "uint32") return PlyType{4, false, false};
  if (name == "float" || name == "float32") return PlyType{4, true, true};
  if (name == "double" || name == "float64") return PlyType{8, true, true};
  return std::nullopt;
}

struct PlyProperty {
  std::string name;
  PlyType type;
  bool is_list = false;
  PlyType count_type;
};

struct PlyElement {
  std::string name;
  std::int64_t count = 0;
  std::vector<PlyProperty> properties;
};

// Reads one PLY number, ASCII or binary.
class PlyValues {
 public:
  PlyValues(const fs::path& file, std::string_view content, std::size_t start, bool ascii, bool swap)
      : ascii_(ascii), text_(file, content), bytes_(file, content, start, swap) {
    text_.set_position(start);
  }
  double read(const PlyType& type, std::string_view what) {
    if (ascii_) return text_.next_double(what);
    double value = 0;
    if (type.is_float) value = type.size == 4 ? bytes_.read<float>(what) : bytes_.read<double>(what);
    else if (type.size == 1) value = type.is_signed ? bytes_.read<std::int8_t>(what) : bytes_.read<std::uint8_t>(what);
    else if (type.size == 2) value = type.is_signed ? bytes_.read<std::int16_t>(what) : bytes_.read<std::uint16_t>(what);
    else value = type.is_signed ? bytes_.read<std::int32_t>(what) : bytes_.read<std::uint32_t>(what);
    if (!std::isfinite(value)) bytes_.fail(std::string(what) + " is NaN or infinite");
    return value;
  }
  std::size_t bytes_left() const { return ascii_ ? text_.remaining() : text_.text().size() - bytes_.position(); }
  std::string place() const { return ascii_ ? text_.place() : bytes_.place(); }

 private:
  bool ascii_;
  TextScanner text_;
  ByteReader bytes_;
};

std::vector<PlyElement> read_ply_header(LineReader& lines, bool& ascii, bool& swap) {
  std::vector<std::string_view> t;
  lines.next_required(t, "'ply'");
  if (t[0] != "ply") lines.fail("not a PLY file: it must start with 'ply'");
  std::vector<PlyElement> elements;
  bool have_format = false;
  while (true) {
    lines.next_required(t, "end_header");
    if (t[0] == "end_header") break;
    if (t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      lines.need(t, 2, "format");
      ascii = t[1] == "ascii";
      const bool little = t[1] == "binary_little_endian", big = t[1] == "binary_big_endian";
      if (!ascii && !little && !big) lines.fail("unknown PLY format '" + std::string(t[1]) + "'");
      swap = (little && std::endian::native == std::endian::big) || (big && std::endian::native == std::endian::little);
      have_format = true;
    } else if (t[0] == "element") {
      lines.need(t, 3, "element");
      elements.push_back({std::string(t[1]), lines.integer(t[2], "element count"), {}});
      if (elements.back().count < 0) lines.fail("negative element count");
    } else if (t[0] == "property") {
      if (elements.empty()) lines.fail("property before any element");
      PlyProperty property;
      if (t.size() >= 5 && t[1] == "list") {
        const auto count_type = ply_type(t[2]), item_type = ply_type(t[3]);
        if (!count_type || !item_type || count_type->is_float) lines.fail("invalid list property types");
        property = {std::string(t[4]), *item_type, true, *count_type};
      } else {
        lines.need(t, 3, "property");
        const auto type = ply_type(t[1]);
        if (!type) lines.fail("unknown property type '" + std::string(t[1]) + "'");
        property = {std::string(t[2]), *type, false, {}};
      }
      elements.back().properties.push_back(property);
    } else {
      lines.fail("unknown PLY header line '" + std::string(t[0]) + "'");
    }
  }
  if (!have_format) lines.fail("PLY header has no format line");
  return elements;
}

PolygonSurface read_ply(const fs::path& file, std::string_view content) {
  PolygonSurface surface;
  LineReader lines(file, content, '\0');
  bool ascii = true, swap = false;
  const std::vector<PlyElement> elements = read_ply_header(lines, ascii, swap);
  surface.format = ascii ? "ply-ascii" : "ply-binary";
  PlyValues values(file, content, lines.offset(), ascii, swap);
  for (const PlyElement& element : elements) {
    if (element.name != "vertex") continue;
    for (const char* axis : {"x", "y", "z"})
      if (std::none_of(element.properties.begin(), element.properties.end(),
                       [&](const PlyProperty& p) { return !p.is_list && p.name == axis; }))
        throw InputError(file, "PLY header", std::string("element vertex has no property ") + axis);
  }
  for (const PlyElement& element : elements) {
    std::size_t min_size = 0;
    for (const PlyProperty& p : element.properties) min_size += ascii ? 2 : (p.is_list ? p.count_type.size : p.type.size);
    io::check_count(file, values.place(), element.count, min_size, values.bytes_left(), "element " + element.name);
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    for (std::int64_t e = 0; e < element.count; ++e) {
      std::array<double, 3> p{};
      std::vector<std::int64_t> face;
      for (const PlyProperty& property : element.properties) {
        if (!property.is_list) {
          const double v = values.read(property.type, property.name);
          if (is_vertex && (property.name == "x" || property.name == "y" || property.name == "z")) p[property.name[0] - 'x'] = v;
          continue;
        }
        const double n = values.read(property.count_type, property.name + " count");
        if (n < 0 || n > 1000000) throw InputError(file, values.place(), "invalid list length " + std::to_string(n));
        const bool is_indices = is_face && (property.name == "vertex_indices" || property.name == "vertex_index");
        for (int k = 0; k < static_cast<int>(n); ++k) {
          const double index = values.read(property.type, property.name);
          if (!is_indices) continue;
          // Float index types: a value beyond int64 must not reach the cast (undefined behaviour).
          if (!(std::abs(index) < 9e18) || index != std::floor(index))
            throw InputError(file, values.place(), "vertex index " + std::to_string(index) + " is out of range or not whole");
          face.push_back(static_cast<std::int64_t>(index));
        }
      }
      if (is_vertex) surface.points.push_back(p);
      if (is_face) add_face(nullptr, file, surface, std::move(face), values.place() + " (face " + std::to_string(e) + ")");
    }
  }
  return surface;
}

// Merges exactly coincident points, keeping the first; drops faces that collapse.
void merge_coincident(PolygonSurface& surface) {
  std::map<std::array<double, 3>, std::int64_t> first_of;
  std::vector<std::int64_t> remap(surface.points.size());
  std::vector<std::array<double, 3>> merged;
  for (std::size_t p = 0; p < surface.points.size(); ++p) {
    const auto [it, inserted] = first_of.emplace(surface.points[p], static_cast<std::int64_t>(merged.size()));
    if (inserted) merged.push_back(surface.points[p]);
    remap[p] = it->second;
  }
  surface.points = std::move(merged);
  std::vector<std::vector<std::int64_t>> faces;
  for (std::vector<std::int64_t>& face : surface.faces) {
    std::vector<std::int64_t> clean;
    for (const std::int64_t v : face)
      if (clean.empty() || clean.back() != remap[static_cast<std::size_t>(v)]) clean.push_back(remap[static_cast<std::size_t>(v)]);
    if (clean.size() > 1 && clean.front() == clean.back()) clean.pop_back();
    if (clean.size() >= 3) faces.push_back(std::move(clean));
  }
  surface.faces = std::move(faces);
}

std::string point_text(const std::array<double, 3>& p) {
  std::ostringstream text;
  text.precision(9);
  text << "(" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  return text.str();
}

// A polygon that passes through one point twice (after merging, e.g. A B A C) is not simple: TetGen
// 1.5.0 crashes on it, and every edge of A B A C counts two faces, so the closed-surface check passes.
void refuse_repeated_vertices(const PolygonSurface& surface, const fs::path& file) {
  for (const std::vector<std::int64_t>& face : surface.faces) {
    std::vector<std::int64_t> sorted = face;
    std::sort(sorted.begin(), sorted.end());
    const auto repeated = std::adjacent_find(sorted.begin(), sorted.end());
    if (repeated != sorted.end())
      throw InputError(file, "faces", "a face passes through the point " + point_text(surface.points[static_cast<std::size_t>(*repeated)]) +
                                          " twice (after merging coincident points); faces must be simple polygons");
  }
}

}  // namespace

PolygonSurface read_surface(const std::filesystem::path& file) {
  const std::string content = io::read_whole_file(file);
  const std::string ext = io::lower_extension(file);
  PolygonSurface surface;
  if (ext == ".stl") surface = read_stl(file, content);
  else if (ext == ".obj") surface = read_obj(file, content);
  else if (ext == ".off") surface = read_off(file, content);
  else if (ext == ".ply") surface = read_ply(file, content);
  else if (ext == ".poly") surface = read_poly(file, content);
  else throw InputError(file, "file name", "unknown surface format '" + ext + "' (.stl .obj .ply .off .poly)");
  merge_coincident(surface);
  refuse_repeated_vertices(surface, file);
  if (surface.faces.empty()) throw InputError(file, "faces", "the surface has no (non-degenerate) faces");
  return surface;
}

std::vector<std::array<std::int64_t, 3>> triangulate_faces(const PolygonSurface& surface) {
  std::vector<std::array<std::int64_t, 3>> triangles;
  for (const std::vector<std::int64_t>& face : surface.faces)
    for (std::size_t k = 1; k + 1 < face.size(); ++k) triangles.push_back({face[0], face[k], face[k + 1]});
  return triangles;
}

void check_watertight(const PolygonSurface& surface, const std::filesystem::path& file, const std::string& hint) {
  std::map<std::pair<std::int64_t, std::int64_t>, int> uses;
  for (const std::vector<std::int64_t>& face : surface.faces)
    for (std::size_t k = 0; k < face.size(); ++k) {
      const std::int64_t a = face[k], b = face[(k + 1) % face.size()];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  std::int64_t open = 0, non_manifold = 0;
  std::string first_open, first_non_manifold;
  for (const auto& [edge, count] : uses) {
    const std::string text = point_text(surface.points[static_cast<std::size_t>(edge.first)]) + " - " +
                             point_text(surface.points[static_cast<std::size_t>(edge.second)]);
    if (count == 1 && open++ == 0) first_open = text;
    if (count > 2 && non_manifold++ == 0) first_non_manifold = text + " (used by " + std::to_string(count) + " faces)";
  }
  if (open > 0)
    throw InputError(file, "surface edges", "the surface is not closed: " + std::to_string(open) +
                                                 " edges belong to one face only, the first is " + first_open + hint);
  if (non_manifold > 0)
    throw InputError(file, "surface edges", "the surface is not manifold: " + std::to_string(non_manifold) +
                                                 " edges belong to more than two faces, the first is " + first_non_manifold + hint);
}

}  // namespace metacell::detail
