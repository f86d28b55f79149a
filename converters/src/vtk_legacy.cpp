// vtk_legacy.cpp — VTK legacy .vtk files, ASCII and BINARY (big-endian), versions up to 5.1.
//
// Datasets: UNSTRUCTURED_GRID (CELLS as "n id..." lists, or version 5's OFFSETS/CONNECTIVITY),
// STRUCTURED_GRID, RECTILINEAR_GRID and STRUCTURED_POINTS (one structured block, 5-tet split).
// POINT_DATA / CELL_DATA: SCALARS (any numeric type, optional LOOKUP_TABLE line, 1-4 components),
// VECTORS and FIELD arrays become scalar fields; a multi-component array NAME is exposed as
// NAME_X, NAME_Y, NAME_Z (NAME_0.. beyond 3) and NAME_Magnitude. NORMALS, TENSORS,
// TEXTURE_COORDINATES, COLOR_SCALARS, LOOKUP_TABLE data, GLOBAL_IDS/PEDIGREE_IDS and METADATA
// are skipped with a note. Keywords and type names are case-insensitive, as in VTK.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <span>

#include "mapped_file.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Array names may encode blanks and other characters as %XX (VTK 4.2 and later).
std::string decode_name(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() && std::isxdigit(static_cast<unsigned char>(text[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(text[i + 2]))) {
      out += static_cast<char>(std::stoi(std::string(text.substr(i + 1, 2)), nullptr, 16));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

enum class Kind { kSigned, kUnsigned, kReal, kBit };
struct DataType {
  std::size_t size;
  Kind kind;
};

// A place in the file an earlier pass marked, to read a section again from there.
struct StreamMark {
  std::size_t offset = 0;
  std::size_t line = 1;
};

// The whole file (mapped, not copied) with a read position; text reads know their line, binary
// reads their offset. Pages already passed leave the resident set, so one pass over a big file
// keeps memory flat.
class LegacyStream {
 public:
  explicit LegacyStream(std::filesystem::path file)
      : file_(std::move(file)), map_(std::make_unique<MappedFile>(file_)), bytes_(map_->bytes()) {}
  // The file again, at a place mark() returned in an earlier pass.
  LegacyStream(std::filesystem::path file, bool binary, const StreamMark& at) : LegacyStream(std::move(file)) {
    pos_ = token_start_ = counted_pos_ = at.offset;
    counted_line_ = at.line;
    binary_ = binary;
  }

  StreamMark mark() {
    const std::size_t counted_from = counted_pos_;
    const std::size_t line_here = line();
    // Counting the lines touched pages already given back: give them back again.
    map_->release_before(counted_from);
    map_->release_before(pos_);
    return {pos_, line_here};
  }
  // Nothing before `offset` is read again in this pass (binary arrays decoded in place say so).
  void release_before(std::size_t offset) { map_->release_before(offset); }

  const std::filesystem::path& file() const { return file_; }
  bool binary() const { return binary_; }
  void set_binary(bool binary) { binary_ = binary; }

  // Current place for messages: the line in text, the byte offset in binary data.
  std::string place() { return binary_in_data_ ? "byte offset " + std::to_string(pos_) : "line " + std::to_string(line()); }
  [[noreturn]] void fail(const std::string& what) { throw InputError(file_, place(), what); }

  std::optional<std::string_view> try_token() {
    binary_in_data_ = false;
    map_->release_before(token_start_);
    while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_]))) ++pos_;
    if (pos_ >= bytes_.size()) return std::nullopt;
    const std::size_t start = pos_;
    while (pos_ < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[pos_]))) ++pos_;
    token_start_ = start;
    return bytes_.substr(start, pos_ - start);
  }
  std::string_view token(const std::string& what) {
    const auto t = try_token();
    if (!t) fail("unexpected end of file, expected " + what);
    return *t;
  }
  // The next token without consuming it (empty at the end).
  std::string peek() {
    const std::size_t saved = pos_;
    const auto t = try_token();
    pos_ = saved;
    return t ? lower(*t) : std::string();
  }
  std::int64_t integer(const std::string& what) {
    const std::string_view t = token(what);
    std::int64_t value = 0;
    const auto [end, error] = std::from_chars(t.data(), t.data() + t.size(), value);
    if (error != std::errc() || end != t.data() + t.size()) fail("expected an integer " + what + ", got '" + std::string(t) + "'");
    return value;
  }
  double real(const std::string& what) {
    const std::string_view t = token(what);
    double value = 0;
    const auto [end, error] = std::from_chars(t.data(), t.data() + t.size(), value);
    if (error != std::errc() || end != t.data() + t.size()) fail("expected a number " + what + ", got '" + std::string(t) + "'");
    return value;
  }
  // The rest of the current line (for the header's title and keyword lines).
  std::string rest_of_line() {
    const std::size_t start = pos_;
    while (pos_ < bytes_.size() && bytes_[pos_] != '\n') ++pos_;
    std::string text(bytes_.substr(start, pos_ - start));
    if (pos_ < bytes_.size()) ++pos_;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    return text;
  }
  // Binary data start after the newline that ends the keyword line.
  void start_binary_data() {
    rest_of_line();
    binary_in_data_ = true;
  }
  std::size_t remaining() const { return bytes_.size() - pos_; }
  std::size_t offset() const { return pos_; }
  // A header count must leave room for its data: min_bytes per item in the rest of the file.
  void check_count(std::int64_t count, double min_bytes, const std::string& what) {
    if (count < 0) fail("negative " + what + " count " + std::to_string(count));
    if (static_cast<double>(count) * min_bytes > static_cast<double>(remaining()) + 1)
      fail(what + " count " + std::to_string(count) + " exceeds what the rest of the file can hold");
  }
  const char* raw(std::size_t bytes, const std::string& what) {
    binary_in_data_ = true;
    map_->release_before(pos_);
    if (bytes > remaining())
      fail("file ends inside " + what + ": needs " + std::to_string(bytes) + " bytes, " + std::to_string(remaining()) + " left");
    const char* data = bytes_.data() + pos_;
    pos_ += bytes;
    return data;
  }
  // The line and offset of where the last token started (to name a value in a message).
  std::string token_place() {
    if (binary_in_data_) return "byte offset " + std::to_string(pos_);
    return "line " + std::to_string(line_of(token_start_));
  }

 private:
  std::size_t line() { return line_of(pos_); }
  // Positions only move forward, so counting newlines incrementally stays linear.
  std::size_t line_of(std::size_t pos) {
    if (pos < counted_pos_) {
      counted_pos_ = 0;
      counted_line_ = 1;
    }
    counted_line_ += static_cast<std::size_t>(std::count(bytes_.begin() + static_cast<std::ptrdiff_t>(counted_pos_),
                                                         bytes_.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
    counted_pos_ = pos;
    return counted_line_;
  }

  std::filesystem::path file_;
  std::unique_ptr<MappedFile> map_;
  std::string_view bytes_;
  std::size_t pos_ = 0;
  std::size_t token_start_ = 0;
  std::size_t counted_pos_ = 0, counted_line_ = 1;
  bool binary_ = false;
  bool binary_in_data_ = false;
};

DataType parse_type(LegacyStream& in, std::string_view name) {
  const std::string t = lower(name);
  if (t == "bit") return {1, Kind::kBit};
  if (t == "unsigned_char") return {1, Kind::kUnsigned};
  if (t == "char" || t == "signed_char") return {1, Kind::kSigned};
  if (t == "unsigned_short") return {2, Kind::kUnsigned};
  if (t == "short") return {2, Kind::kSigned};
  if (t == "unsigned_int") return {4, Kind::kUnsigned};
  if (t == "int") return {4, Kind::kSigned};
  if (t == "unsigned_long" || t == "vtktypeuint64") return {8, Kind::kUnsigned};
  if (t == "long" || t == "vtktypeint64" || t == "vtkidtype") return {8, Kind::kSigned};
  if (t == "float") return {4, Kind::kReal};
  if (t == "double") return {8, Kind::kReal};
  in.fail("unsupported data type '" + std::string(name) + "'");
}

double decode_big_endian(const char* p, const DataType& type) {
  std::uint64_t raw = 0;
  for (std::size_t b = 0; b < type.size; ++b) raw = (raw << 8) | static_cast<unsigned char>(p[b]);
  switch (type.kind) {
    case Kind::kReal:
      return type.size == 4 ? static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(raw))) : std::bit_cast<double>(raw);
    case Kind::kUnsigned:
      return static_cast<double>(raw);
    case Kind::kSigned: {
      const unsigned shift = 64 - 8 * static_cast<unsigned>(type.size);
      return static_cast<double>(static_cast<std::int64_t>(raw << shift) >> shift);
    }
    case Kind::kBit:
      break;
  }
  return 0;
}

// One array's `count` values of the given type, one at a time, rejecting NaN and infinity (`what`
// names them in messages): binary values are decoded where the file holds them, ASCII ones token by
// token, so an array of any size streams.
class ValueCursor {
 public:
  ValueCursor(LegacyStream& in, std::int64_t count, const DataType& type, std::string what)
      : in_(in), type_(type), count_(count), what_(std::move(what)), in_what_("in " + what_) {
    if (in.binary()) {
      in.start_binary_data();
      const std::size_t bytes = type.kind == Kind::kBit ? static_cast<std::size_t>((count + 7) / 8) : static_cast<std::size_t>(count) * type.size;
      in.check_count(count, type.kind == Kind::kBit ? 0.125 : static_cast<double>(type.size), what_);
      start_ = in.offset();
      data_ = in.raw(bytes, what_);
      return;
    }
    in.check_count(count, 2, what_);  // at least one digit and one separator each
  }

  std::int64_t remaining() const { return count_ - next_; }
  double next() {
    const auto i = static_cast<std::size_t>(next_++);
    if (data_ == nullptr) {
      const double v = in_.real(in_what_);
      if (!std::isfinite(v)) throw InputError(in_.file(), in_.token_place(), what_ + " value " + std::to_string(i) + " is NaN or infinite");
      return v;
    }
    if (i % kReleaseEvery == 0) in_.release_before(start_ + i * type_.size);
    const double v = type_.kind == Kind::kBit ? static_cast<double>((static_cast<unsigned char>(data_[i / 8]) >> (7 - i % 8)) & 1)
                                              : decode_big_endian(data_ + i * type_.size, type_);
    if (!std::isfinite(v))
      throw InputError(in_.file(), "byte offset " + std::to_string(start_ + i * type_.size), what_ + " value " + std::to_string(i) + " is NaN or infinite");
    return v;
  }

 private:
  static constexpr std::size_t kReleaseEvery = 1 << 16;
  LegacyStream& in_;
  DataType type_;
  std::int64_t count_;
  std::int64_t next_ = 0;
  std::string what_, in_what_;
  const char* data_ = nullptr;  // binary: the array in the file
  std::size_t start_ = 0;
};

std::vector<double> read_values(LegacyStream& in, std::int64_t count, const DataType& type, const std::string& what) {
  ValueCursor cursor(in, count, type, what);
  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(count));
  while (cursor.remaining() > 0) values.push_back(cursor.next());
  return values;
}

std::int64_t as_index(LegacyStream& in, double v, const std::string& what) {
  if (v != std::floor(v) || std::abs(v) > 9.0e15) in.fail(what + " " + std::to_string(v) + " is not an integer");
  return static_cast<std::int64_t>(v);
}

// ---------------------------------------------------------------- dataset state

struct Attributes {
  std::int64_t count = -1;
  bool point = true;
};

// Where an unstructured grid's cells are, for reading them again chunk by chunk.
struct CellSection {
  bool arrays = false;       // version 5: OFFSETS and CONNECTIVITY arrays
  std::int64_t first = 0;    // the CELLS counts: cells and list size, or offsets and connectivity
  std::int64_t second = 0;
  StreamMark list;           // the list, or the OFFSETS values
  StreamMark connectivity;   // version 5
  DataType offsets_type{8, Kind::kSigned}, connectivity_type{8, Kind::kSigned};
  StreamMark types;          // the CELL_TYPES values
  std::int64_t type_count = 0;
  int cells_sections = 0, types_sections = 0;  // a file may repeat them; only one of each streams
};

struct Dataset {
  std::string type;  // unstructured_grid, structured_grid, rectilinear_grid, structured_points
  int version = 0;
  bool streaming = false;      // cells are checked and marked, not kept (stream_vtk_legacy)
  CellSection section;         // streaming: where the cells are
  std::int64_t cell_count = 0;  // cells the CELLS section holds
  CellMesh mesh;
  std::array<std::int64_t, 3> dims{0, 0, 0};
  std::array<std::vector<double>, 3> axes;  // rectilinear coordinates
  std::array<double, 3> origin{0, 0, 0}, spacing{1, 1, 1};
  bool have_points = false, have_cells = false, have_types = false;
  Attributes attributes;
  ConversionReport* report = nullptr;
};

void read_points(LegacyStream& in, Dataset& d) {
  const std::int64_t n = in.integer("point count");
  const DataType type = parse_type(in, in.token("point data type"));
  in.check_count(n, 0.5, "point");  // bounds 3n; read_values checks the exact size where the data start
  const std::vector<double> xyz = read_values(in, 3 * n, type, "POINTS");
  d.mesh.points.resize(static_cast<std::size_t>(n));
  for (std::size_t p = 0; p < d.mesh.points.size(); ++p) d.mesh.points[p] = {xyz[3 * p], xyz[3 * p + 1], xyz[3 * p + 2]};
  d.mesh.points_were_float64 = type.kind == Kind::kReal && type.size == 8;
  d.have_points = true;
}

// Version <= 4: CELLS n size, then per cell "k id_1 .. id_k" (int32 big-endian in binary), read
// cell by cell.
class CellListReader {
 public:
  CellListReader(LegacyStream& in, std::int64_t cells, std::int64_t size)
      : in_(in), values_(checked(in, cells, size), size, DataType{4, Kind::kSigned}, "CELLS") {}

  void next(std::int64_t c, std::vector<std::int64_t>& nodes) {
    if (values_.remaining() == 0) in_.fail("CELLS list ends before cell " + std::to_string(c));
    const std::int64_t k = as_index(in_, values_.next(), "cell size");
    if (k < 0 || k > values_.remaining())
      in_.fail("cell " + std::to_string(c) + " claims " + std::to_string(k) + " points, past the end of the CELLS list");
    nodes.resize(static_cast<std::size_t>(k));
    for (std::int64_t& node : nodes) node = as_index(in_, values_.next(), "point index");
  }
  void finish() {
    if (values_.remaining() != 0) in_.fail("CELLS list has " + std::to_string(values_.remaining()) + " values left after the last cell");
  }

 private:
  static LegacyStream& checked(LegacyStream& in, std::int64_t cells, std::int64_t size) {
    in.check_count(size, in.binary() ? 4 : 2, "CELLS list");
    if (cells > size) in.fail("CELLS count " + std::to_string(cells) + " exceeds its list size " + std::to_string(size));
    return in;
  }
  LegacyStream& in_;
  ValueCursor values_;
};

void read_cell_lists(LegacyStream& in, Dataset& d, std::int64_t cells, std::int64_t size) {
  d.section.list = in.mark();
  CellListReader list(in, cells, size);
  if (!d.streaming) d.mesh.offsets.assign(1, 0);
  std::vector<std::int64_t> nodes;
  for (std::int64_t c = 0; c < cells; ++c) {
    list.next(c, nodes);
    if (d.streaming) continue;
    d.mesh.connectivity.insert(d.mesh.connectivity.end(), nodes.begin(), nodes.end());
    d.mesh.offsets.push_back(static_cast<std::int64_t>(d.mesh.connectivity.size()));
  }
  list.finish();
  d.cell_count = cells;
}

// Version 5: CELLS n_offsets n_connectivity, OFFSETS type, CONNECTIVITY type.
void read_cell_arrays(LegacyStream& in, Dataset& d, std::int64_t offsets, std::int64_t connectivity) {
  bool starts_at_zero = offsets > 0;
  std::int64_t bad_entry = -1, previous = 0;
  for (const char* part : {"offsets", "connectivity"}) {
    const std::string keyword = lower(in.token(std::string(part) + " keyword"));
    if (keyword != part) in.fail("expected " + lower(part) + " in CELLS, got '" + keyword + "'");
    const DataType type = parse_type(in, in.token("data type"));
    const bool is_offsets = keyword == "offsets";
    (is_offsets ? d.section.list : d.section.connectivity) = in.mark();
    (is_offsets ? d.section.offsets_type : d.section.connectivity_type) = type;
    ValueCursor values(in, is_offsets ? offsets : connectivity, type, keyword);
    auto& target = is_offsets ? d.mesh.offsets : d.mesh.connectivity;
    target.clear();
    for (std::int64_t i = 0; values.remaining() > 0; ++i) {
      const std::int64_t v = as_index(in, values.next(), keyword + " value");
      if (!d.streaming) target.push_back(v);
      if (!is_offsets) continue;
      if (i == 0) starts_at_zero = v == 0;
      else if (bad_entry < 0 && (v < previous || v > connectivity)) bad_entry = i;
      previous = v;
    }
  }
  if (!starts_at_zero) in.fail("OFFSETS must start with 0");
  if (bad_entry >= 0) in.fail("OFFSETS entry " + std::to_string(bad_entry) + " out of order or past CONNECTIVITY");
  d.cell_count = offsets - 1;
}

void read_cells_section(LegacyStream& in, Dataset& d) {
  const std::int64_t first = in.integer("cell count");
  const std::int64_t second = in.integer("cell list size");
  d.section.first = first;
  d.section.second = second;
  d.section.arrays = in.peek() == "offsets";
  ++d.section.cells_sections;
  if (d.section.arrays) read_cell_arrays(in, d, first, second);
  else read_cell_lists(in, d, first, second);
  d.have_cells = true;
}

std::uint8_t checked_cell_type(LegacyStream& in, double value) {
  const std::int64_t type = as_index(in, value, "cell type");
  if (type < 0 || type > 255) in.fail("cell type " + std::to_string(type) + " out of range");
  return static_cast<std::uint8_t>(type);
}

void read_cell_types(LegacyStream& in, Dataset& d) {
  const std::int64_t n = in.integer("cell type count");
  d.section.types = in.mark();
  d.section.type_count = n;
  ++d.section.types_sections;
  ValueCursor types(in, n, DataType{4, Kind::kSigned}, "CELL_TYPES");
  while (types.remaining() > 0) {
    const std::uint8_t type = checked_cell_type(in, types.next());
    if (!d.streaming) d.mesh.types.push_back(type);
  }
  d.have_types = true;
}

void read_dimensions(LegacyStream& in, Dataset& d) {
  for (auto& n : d.dims) {
    n = in.integer("dimension");
    if (n < 1) in.fail("dimensions must be positive");
  }
  if (static_cast<double>(d.dims[0]) * static_cast<double>(d.dims[1]) * static_cast<double>(d.dims[2]) > 4.0e9)
    in.fail("dimensions too large");
}

void read_triple(LegacyStream& in, std::array<double, 3>& values, const std::string& what) {
  for (double& v : values) {
    v = in.real(what);
    if (!std::isfinite(v)) in.fail(what + " is NaN or infinite");
  }
}

void read_axis(LegacyStream& in, Dataset& d, int axis) {
  const std::int64_t n = in.integer("coordinate count");
  const DataType type = parse_type(in, in.token("coordinate data type"));
  d.axes[static_cast<std::size_t>(axis)] = read_values(in, n, type, "coordinates");
  if (type.kind == Kind::kReal && type.size == 8) d.mesh.points_were_float64 = true;
}

// ---------------------------------------------------------------- attributes

void add_array(Dataset& d, const std::string& name, const std::vector<double>& values, int components) {
  if (d.attributes.point) io::add_component_fields(d.mesh.point_fields, name, values, components);
  else io::add_component_fields(d.mesh.cell_fields, name, values, components);
}

void skip_values(LegacyStream& in, Dataset& d, std::int64_t count, const DataType& type, const std::string& what) {
  read_values(in, count, type, what);
  d.report->notes.push_back("VTK legacy: skipped " + what);
}

void read_scalars(LegacyStream& in, Dataset& d) {
  const std::string name = decode_name(in.token("SCALARS name"));
  const DataType type = parse_type(in, in.token("SCALARS data type"));
  // "SCALARS name type [components]" is one text line; then "LOOKUP_TABLE name", which VTK
  // requires (only tolerated missing in ASCII, where it cannot be confused with data).
  const std::string rest = in.rest_of_line();
  const int components = rest.find_first_not_of(" \t") == std::string::npos ? 1 : std::atoi(rest.c_str());
  if (components < 1 || components > 4) in.fail("SCALARS " + name + " has " + rest + " components (1-4)");
  if (in.peek() == "lookup_table") {
    in.token("LOOKUP_TABLE");
    in.token("lookup table name");
  } else if (in.binary()) {
    in.fail("SCALARS " + name + " must be followed by a LOOKUP_TABLE line");
  }
  add_array(d, name, read_values(in, d.attributes.count * components, type, "SCALARS " + name), components);
}

void read_field(LegacyStream& in, Dataset& d, bool dataset_level) {
  in.token("FIELD name");
  const std::int64_t arrays = in.integer("FIELD array count");
  in.check_count(arrays, 8, "FIELD array");
  for (std::int64_t a = 0; a < arrays; ++a) {
    const std::string name = decode_name(in.token("array name"));
    if (lower(name) == "null_array") continue;
    const std::int64_t components = in.integer("component count");
    const std::int64_t tuples = in.integer("tuple count");
    if (components < 1 || components > 64) in.fail("array " + name + " has " + std::to_string(components) + " components");
    const std::string type_name = lower(in.token("array data type"));
    if (type_name == "string" || type_name == "utf8_string" || type_name == "variant")
      in.fail("FIELD array " + name + " of type " + type_name + " is not supported");
    const DataType type = parse_type(in, type_name);
    in.check_count(tuples, static_cast<double>(components), "tuple");
    const std::vector<double> values = read_values(in, tuples * components, type, "FIELD array " + name);
    if (dataset_level || tuples != d.attributes.count) {
      d.report->notes.push_back("VTK legacy: FIELD array " + name + " skipped (not one value per " +
                                std::string(d.attributes.point ? "point" : "cell") + ")");
      continue;
    }
    add_array(d, name, values, static_cast<int>(components));
  }
}

// Metadata blocks (version 5) are text up to an empty line.
void skip_metadata(LegacyStream& in) {
  in.rest_of_line();
  while (in.remaining() > 0) {
    const std::string line = in.rest_of_line();
    if (line.find_first_not_of(" \t\r") == std::string::npos) return;
  }
}

// One attribute keyword (already read, lower case); false if it is not one.
bool read_attribute(LegacyStream& in, Dataset& d, const std::string& keyword) {
  const std::int64_t n = d.attributes.count;
  if (keyword == "scalars") {
    read_scalars(in, d);
  } else if (keyword == "vectors" || keyword == "normals") {
    const std::string name = decode_name(in.token("array name"));
    const DataType type = parse_type(in, in.token("data type"));
    const std::vector<double> values = read_values(in, 3 * n, type, lower(keyword) + " " + name);
    if (keyword == "vectors") add_array(d, name, values, 3);
    else d.report->notes.push_back("VTK legacy: skipped NORMALS " + name);
  } else if (keyword == "tensors" || keyword == "tensors6") {
    const std::string name = decode_name(in.token("array name"));
    const DataType type = parse_type(in, in.token("data type"));
    skip_values(in, d, (keyword == "tensors" ? 9 : 6) * n, type, "TENSORS " + name);
  } else if (keyword == "texture_coordinates") {
    const std::string name = decode_name(in.token("array name"));
    const std::int64_t dim = in.integer("texture dimension");
    if (dim < 1 || dim > 3) in.fail("texture dimension must be 1-3");
    const DataType type = parse_type(in, in.token("data type"));
    skip_values(in, d, dim * n, type, "TEXTURE_COORDINATES " + name);
  } else if (keyword == "color_scalars") {
    const std::string name = decode_name(in.token("array name"));
    const std::int64_t values = in.integer("color components");
    if (values < 1 || values > 4) in.fail("COLOR_SCALARS must have 1-4 components");
    skip_values(in, d, values * n, in.binary() ? DataType{1, Kind::kUnsigned} : DataType{4, Kind::kReal}, "COLOR_SCALARS " + name);
  } else if (keyword == "lookup_table") {
    const std::string name = decode_name(in.token("table name"));
    const std::int64_t size = in.integer("table size");
    skip_values(in, d, 4 * size, in.binary() ? DataType{1, Kind::kUnsigned} : DataType{4, Kind::kReal}, "LOOKUP_TABLE " + name);
  } else if (keyword == "global_ids" || keyword == "pedigree_ids") {
    const std::string name = decode_name(in.token("array name"));
    const DataType type = parse_type(in, in.token("data type"));
    skip_values(in, d, n, type, lower(keyword) + " " + name);
  } else if (keyword == "field") {
    read_field(in, d, false);
  } else {
    return false;
  }
  return true;
}

void start_attributes(LegacyStream& in, Dataset& d, bool point) {
  d.attributes.point = point;
  d.attributes.count = in.integer(point ? "POINT_DATA count" : "CELL_DATA count");
  in.check_count(d.attributes.count, 0.1, "attribute");  // bounds count * components
}

// ---------------------------------------------------------------- assembling the mesh

void build_structured_points(Dataset& d) {
  const auto [nx, ny, nz] = d.dims;
  d.mesh.points.reserve(static_cast<std::size_t>(nx * ny * nz));
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        std::array<double, 3> p{};
        const std::array<std::int64_t, 3> ijk{i, j, k};
        for (std::size_t a = 0; a < 3; ++a)
          p[a] = d.type == "rectilinear_grid" ? d.axes[a][static_cast<std::size_t>(ijk[a])]
                                              : d.origin[a] + static_cast<double>(ijk[a]) * d.spacing[a];
        d.mesh.points.push_back(p);
      }
}

std::int64_t structured_cell_count(const std::array<std::int64_t, 3>& dims) {
  std::int64_t cells = 1;
  for (std::int64_t n : dims) cells *= std::max<std::int64_t>(n - 1, 1);
  return cells;
}

void finish_structured(LegacyStream& in, Dataset& d) {
  if (d.dims[0] == 0) in.fail("end of file: DATASET " + d.type + " without DIMENSIONS");
  const std::int64_t n = d.dims[0] * d.dims[1] * d.dims[2];
  if (d.type == "structured_grid") {
    if (!d.have_points) in.fail("end of file: STRUCTURED_GRID without POINTS");
    if (static_cast<std::int64_t>(d.mesh.points.size()) != n)
      throw InputError(in.file(), "POINTS", std::to_string(d.mesh.points.size()) + " points for DIMENSIONS of " + std::to_string(n));
  } else {
    if (d.type == "rectilinear_grid")
      for (std::size_t a = 0; a < 3; ++a)
        if (static_cast<std::int64_t>(d.axes[a].size()) != d.dims[a])
          throw InputError(in.file(), std::string(1, static_cast<char>('X' + a)) + "_COORDINATES",
                           std::to_string(d.axes[a].size()) + " coordinates for dimension " + std::to_string(d.dims[a]));
    // These points cost the file nothing (a 60-byte STRUCTURED_POINTS header can claim 4e9), so they
    // are built only for data arrays the file does hold, checked first.
    if (d.mesh.point_fields.empty() && d.mesh.cell_fields.empty())
      in.fail("DATASET " + d.type + " of " + std::to_string(n) + " points has no POINT_DATA or CELL_DATA arrays");
    for (const PointField& f : d.mesh.point_fields)
      if (static_cast<std::int64_t>(f.values.size()) != n)
        throw InputError(in.file(), "POINT_DATA", "array " + f.name + " has " + std::to_string(f.values.size()) +
                                                      " values for DIMENSIONS of " + std::to_string(n) + " points");
    for (const CellField& f : d.mesh.cell_fields)
      if (static_cast<std::int64_t>(f.values.size()) != structured_cell_count(d.dims))
        throw InputError(in.file(), "CELL_DATA", "array " + f.name + " has " + std::to_string(f.values.size()) +
                                                     " values for " + std::to_string(structured_cell_count(d.dims)) + " cells");
    build_structured_points(d);
  }
  StructuredBlock block;
  block.dims = d.dims;
  d.mesh.blocks.push_back(block);
}

// The checks of one cell that need its type and its points together.
void check_unstructured_cell(const std::filesystem::path& file, std::int64_t c, std::uint8_t type,
                             std::span<const std::int64_t> nodes, std::int64_t points) {
  const int expected = io::cell_node_count(type);
  if (expected > 0 && static_cast<std::int64_t>(nodes.size()) != expected)
    throw InputError(file, "CELLS, cell " + std::to_string(c),
                     io::cell_type_name(type) + " with " + std::to_string(nodes.size()) + " points, expected " + std::to_string(expected));
  for (const std::int64_t v : nodes)
    if (v < 0 || v >= points)
      throw InputError(file, "CELLS, cell " + std::to_string(c),
                       "point index " + std::to_string(v) + " out of range [0, " + std::to_string(points) + ")");
}

void finish_unstructured(LegacyStream& in, Dataset& d) {
  if (!d.have_points) in.fail("end of file: UNSTRUCTURED_GRID without POINTS");
  if (!d.have_cells) d.cell_count = 0;
  const auto cells = static_cast<std::size_t>(d.cell_count);
  const std::size_t types = d.streaming ? static_cast<std::size_t>(d.section.type_count) : d.mesh.types.size();
  if (d.have_cells && !d.have_types) in.fail("end of file without CELL_TYPES (CELLS has " + std::to_string(cells) + " cells)");
  if (types != cells) in.fail("CELL_TYPES has " + std::to_string(types) + " types for " + std::to_string(cells) + " cells");
  if (d.streaming) return;  // the cells are checked as they are read again
  if (!d.have_cells) d.mesh.offsets.assign(1, 0);
  const auto points = static_cast<std::int64_t>(d.mesh.points.size());
  for (std::size_t c = 0; c < cells; ++c) {
    const auto begin = static_cast<std::size_t>(d.mesh.offsets[c]), end = static_cast<std::size_t>(d.mesh.offsets[c + 1]);
    check_unstructured_cell(in.file(), static_cast<std::int64_t>(c), d.mesh.types[c],
                            std::span(d.mesh.connectivity).subspan(begin, end - begin), points);
  }
}

void check_attribute_sizes(LegacyStream& in, const Dataset& d) {
  const std::size_t cells = d.mesh.blocks.empty() ? static_cast<std::size_t>(d.cell_count) : static_cast<std::size_t>(structured_cell_count(d.dims));
  for (const PointField& f : d.mesh.point_fields)
    if (f.values.size() != d.mesh.points.size())
      throw InputError(in.file(), "POINT_DATA", "array " + f.name + " has " + std::to_string(f.values.size()) + " values for " +
                                                    std::to_string(d.mesh.points.size()) + " points");
  for (const CellField& f : d.mesh.cell_fields)
    if (f.values.size() != cells)
      throw InputError(in.file(), "CELL_DATA", "array " + f.name + " has " + std::to_string(f.values.size()) + " values for " +
                                                   std::to_string(cells) + " cells");
}

void read_header(LegacyStream& in, Dataset& d) {
  const std::string first = in.rest_of_line();
  constexpr std::string_view kMagic = "# vtk DataFile Version";
  if (!lower(first).starts_with(lower(kMagic)))
    throw InputError(in.file(), "line 1", "not a VTK legacy file: expected '# vtk DataFile Version', got '" + first.substr(0, 40) + "'");
  d.version = std::atoi(first.c_str() + kMagic.size());
  in.rest_of_line();  // title
  const std::string encoding = lower(in.token("ASCII or BINARY"));
  if (encoding != "ascii" && encoding != "binary") in.fail("expected ASCII or BINARY, got '" + encoding + "'");
  in.set_binary(encoding == "binary");
  const std::string keyword = lower(in.token("DATASET"));
  if (keyword != "dataset") in.fail("expected DATASET, got '" + keyword + "'");
  d.type = lower(in.token("dataset type"));
  if (d.type != "unstructured_grid" && d.type != "structured_grid" && d.type != "rectilinear_grid" && d.type != "structured_points")
    in.fail("DATASET " + d.type + " is not a volume mesh (supported: UNSTRUCTURED_GRID, STRUCTURED_GRID, RECTILINEAR_GRID, STRUCTURED_POINTS)");
}

void read_body(LegacyStream& in, Dataset& d) {
  while (const auto token = in.try_token()) {
    const std::string keyword = lower(*token);
    if (keyword == "points") read_points(in, d);
    else if (keyword == "cells") read_cells_section(in, d);
    else if (keyword == "cell_types") read_cell_types(in, d);
    else if (keyword == "dimensions") read_dimensions(in, d);
    else if (keyword == "origin") read_triple(in, d.origin, "ORIGIN");
    else if (keyword == "spacing" || keyword == "aspect_ratio") read_triple(in, d.spacing, "SPACING");
    else if (keyword == "x_coordinates") read_axis(in, d, 0);
    else if (keyword == "y_coordinates") read_axis(in, d, 1);
    else if (keyword == "z_coordinates") read_axis(in, d, 2);
    else if (keyword == "point_data") start_attributes(in, d, true);
    else if (keyword == "cell_data") start_attributes(in, d, false);
    else if (keyword == "metadata") skip_metadata(in);
    else if (keyword == "field" && d.attributes.count < 0) read_field(in, d, true);
    else if (d.attributes.count >= 0 && read_attribute(in, d, keyword)) continue;
    else throw InputError(in.file(), in.token_place(), "unexpected keyword '" + std::string(*token) + "'");
  }
}

// Reads the file; with d.streaming the cells are checked and marked, not kept.
void read_dataset(LegacyStream& in, Dataset& d, ConversionReport& report) {
  d.report = &report;
  report.reader = "vtk-legacy";
  read_header(in, d);
  read_body(in, d);
  if (d.type == "unstructured_grid") finish_unstructured(in, d);
  else finish_structured(in, d);
  check_attribute_sizes(in, d);
  report.notes.push_back("VTK legacy " + std::to_string(d.version) + ", " + (in.binary() ? "BINARY" : "ASCII") + ", " + d.type);
}

// The cells of an unstructured grid read again from the places the first pass marked: the cell
// list (or OFFSETS and CONNECTIVITY) and CELL_TYPES at once, each through its own view of the file.
void replay_cells(const std::filesystem::path& file, bool binary, const CellSection& section, std::int64_t cells,
                  std::int64_t points, const CellChunkSink& sink) {
  LegacyStream list_in(file, binary, section.list), types_in(file, binary, section.types);
  std::optional<LegacyStream> connectivity_in;
  std::optional<CellListReader> list;
  std::optional<ValueCursor> offsets, connectivity;
  if (section.arrays) {
    connectivity_in.emplace(file, binary, section.connectivity);
    offsets.emplace(list_in, section.first, section.offsets_type, "offsets");
    connectivity.emplace(*connectivity_in, section.second, section.connectivity_type, "connectivity");
    offsets->next();  // 0, checked by the first pass
  } else {
    list.emplace(list_in, section.first, section.second);
  }
  ValueCursor types(types_in, section.type_count, DataType{4, Kind::kSigned}, "CELL_TYPES");
  CellMesh chunk;
  std::vector<std::int64_t> nodes;
  std::int64_t first = 0, end = 0;
  for (std::int64_t c = 0; c < cells; ++c) {
    if (section.arrays) {
      const std::int64_t begin = end;
      end = as_index(list_in, offsets->next(), "offsets value");
      nodes.resize(static_cast<std::size_t>(end - begin));
      for (std::int64_t& node : nodes) node = as_index(*connectivity_in, connectivity->next(), "connectivity value");
    } else {
      list->next(c, nodes);
    }
    const std::uint8_t type = checked_cell_type(types_in, types.next());
    check_unstructured_cell(file, c, type, nodes, points);
    io::append_cell(chunk, type, nodes);
    if (static_cast<std::int64_t>(chunk.types.size()) == kCellChunk || c + 1 == cells) {
      sink(chunk, first);
      first = c + 1;
      chunk = CellMesh{};
    }
  }
}

}  // namespace

CellMesh read_vtk_legacy(const std::filesystem::path& file, const ConvertOptions&, ConversionReport& report) {
  LegacyStream in(file);
  Dataset d;
  read_dataset(in, d, report);
  return std::move(d.mesh);
}

std::optional<StreamedCells> stream_vtk_legacy(const std::filesystem::path& file, const ConvertOptions&, ConversionReport& report) {
  LegacyStream in(file);
  Dataset d;
  d.streaming = true;
  read_dataset(in, d, report);
  if (d.section.cells_sections > 1 || d.section.types_sections > 1) return std::nullopt;  // convert() joins them
  StreamedCells streamed;
  if (d.type != "unstructured_grid") {
    streamed.note = "streamed: the structured block was split k-layer by k-layer, never held as cells";
  } else {
    streamed.cells = d.have_cells ? d.cell_count : 0;
    streamed.note = "streamed: the cells were read from the file in chunks, never whole";
    if (streamed.cells > 0)
      streamed.chunks = [file, binary = in.binary(), section = d.section, cells = streamed.cells,
                         points = static_cast<std::int64_t>(d.mesh.points.size())](const CellChunkSink& sink, ConversionReport&) {
        replay_cells(file, binary, section, cells, points, sink);
      };
  }
  streamed.vertices = std::move(d.mesh);
  return streamed;
}

}  // namespace metacell::detail
