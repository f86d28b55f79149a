// reader_support.hpp — small parsing tools shared by conv-b's readers (text scanning with line numbers,
// bounds-checked binary reads with byte offsets, cell bookkeeping). Internal to metacell_converters.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "metacell/converters.hpp"

namespace metacell::detail::io {

// The whole file as bytes; InputError when it cannot be opened or read.
std::string read_whole_file(const std::filesystem::path& file);

// Lower-case extension with the dot (".vtu").
std::string lower_extension(const std::filesystem::path& file);

// Walks a text buffer token by token, tracking the line number for error messages.
class TextScanner {
 public:
  TextScanner(std::filesystem::path file, std::string_view text, char comment = '\0');

  bool at_end();                                      // skips whitespace and comments first
  std::string_view next_token(std::string_view what);  // InputError at end of file
  std::string_view rest_of_line();                    // up to (not including) the newline, then skips it
  std::int64_t next_int(std::string_view what);
  double next_double(std::string_view what);          // rejects NaN/Inf
  std::string_view peek_token();                      // empty at end of file

  std::size_t position() const { return pos_; }
  void set_position(std::size_t pos);  // forward only: keeps the line count right
  // Jumps to a place an earlier scan reached, with the line it counted there (to read a section again).
  void resume_at(std::size_t pos, std::size_t line) {
    pos_ = std::min(pos, text_.size());
    line_ = line;
  }
  std::size_t line() const { return line_; }
  std::size_t remaining() const { return text_.size() - pos_; }
  std::string_view text() const { return text_; }
  const std::filesystem::path& file() const { return file_; }
  std::string place() const { return "line " + std::to_string(line_); }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  void skip_blank();
  std::filesystem::path file_;
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

// Bounds-checked reads of binary numbers from a buffer; places are absolute byte offsets.
class ByteReader {
 public:
  ByteReader(std::filesystem::path file, std::string_view bytes, std::size_t start = 0,
             bool swap_bytes = false)
      : file_(std::move(file)), bytes_(bytes), pos_(start), swap_(swap_bytes) {}

  template <class T>
  T read(std::string_view what) {
    need_bytes(sizeof(T), what);
    T value;
    char raw[sizeof(T)];
    std::memcpy(raw, bytes_.data() + pos_, sizeof(T));
    if (swap_) std::reverse(raw, raw + sizeof(T));
    std::memcpy(&value, raw, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }
  // Validates a count from a header before anything is allocated for it.
  void need_items(std::int64_t count, std::size_t bytes_each, std::string_view what) const;
  void need_bytes(std::size_t count, std::string_view what) const;
  std::size_t position() const { return pos_; }
  void skip(std::size_t count, std::string_view what) { need_bytes(count, what); pos_ += count; }
  std::string place() const { return "byte offset " + std::to_string(pos_); }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::filesystem::path file_;
  std::string_view bytes_;
  std::size_t pos_;
  bool swap_;
};

// A count from a header must be non-negative and leave room for at least min_bytes_each per item.
void check_count(const std::filesystem::path& file, const std::string& place, std::int64_t count,
                 std::size_t min_bytes_each, std::size_t bytes_left, std::string_view what);

bool is_finite_point(const std::array<double, 3>& p);

// 0..3 for the VTK cell types metacell knows, -1 otherwise.
int cell_dimension(std::uint8_t vtk_type);
// Nodes a cell of this type has; 0 for variable-size types (poly-vertex, polygon, ...).
int cell_node_count(std::uint8_t vtk_type);
std::string cell_type_name(std::uint8_t vtk_type);
// "no 3-D cells to convert (...)" with the skipped types, and the shell option when they are 2-D.
std::string no_3d_cells_message(const ConversionReport& report);

void append_cell(CellMesh& mesh, std::uint8_t vtk_type, std::span<const std::int64_t> nodes);

// Validates every cell (known type, node count, indices in range), drops 0-, 1- and 2-D cells with
// their cell-field values (counted in cells_skipped_by_type), rejects non-finite coordinates, and
// fills the report's input counters.
void finish_cells(CellMesh& mesh, const std::filesystem::path& file, ConversionReport& report);

// The point checks of finish_cells() (finite coordinates, point fields of the right size and
// finite), for readers that stream their cells and check each chunk with finish_cell_chunk().
void finish_points(const CellMesh& mesh, const std::filesystem::path& file);
// finish_cells() for a chunk of cells numbered from first_cell, over `points` points: validates
// every cell, drops the 0-, 1- and 2-D ones (counted in cells_skipped_by_type). No cell fields.
void finish_cell_chunk(CellMesh& chunk, std::int64_t first_cell, std::int64_t points, const std::filesystem::path& file,
                       ConversionReport& report);

// A multi-component array becomes NAME_X, NAME_Y, NAME_Z (NAME_0, NAME_1... beyond 3 components)
// plus NAME_Magnitude; one component stays NAME. values are tuple-major.
template <class Field>
void add_component_fields(std::vector<Field>& fields, const std::string& name,
                          const std::vector<double>& values, int components) {
  if (components <= 1) {
    Field field;
    field.name = name;
    field.values = values;
    fields.push_back(std::move(field));
    return;
  }
  static constexpr const char* kAxes[] = {"_X", "_Y", "_Z"};
  const std::size_t tuples = values.size() / static_cast<std::size_t>(components);
  Field magnitude;
  magnitude.name = name + "_Magnitude";
  magnitude.values.assign(tuples, 0.0);
  for (int c = 0; c < components; ++c) {
    Field field;
    field.name = name + (components <= 3 ? std::string(kAxes[c]) : "_" + std::to_string(c));
    field.values.resize(tuples);
    for (std::size_t t = 0; t < tuples; ++t) {
      const double v = values[t * static_cast<std::size_t>(components) + static_cast<std::size_t>(c)];
      field.values[t] = v;
      magnitude.values[t] += v * v;
    }
    fields.push_back(std::move(field));
  }
  for (double& m : magnitude.values) m = std::sqrt(m);
  fields.push_back(std::move(magnitude));
}

}  // namespace metacell::detail::io
