// vtk_xml.cpp — VTK XML UnstructuredGrid (.vtu) and StructuredGrid (.vts) reader.
//
// The XML part is parsed with pugixml; appended data is NOT loaded with it: only the text before
// <AppendedData> is read, and each array is then read from the file at its offset, so a 500 MB raw
// VTU costs one array at a time. Supported: ascii, inline binary (base64) and appended (raw or
// base64) arrays, UInt32/UInt64 headers, vtkZLibDataCompressor blocks, either byte order, every
// numeric type. Multi-component arrays become NAME_X, NAME_Y, NAME_Z (NAME_0.. beyond three) plus
// NAME_Magnitude; 3-D cells are kept, lower-dimensional ones are counted and skipped.
#include <pugixml.hpp>
#include <zlib.h>

#include <bit>
#include <charconv>
#include <functional>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <type_traits>

#include "field_expression.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;

struct NumberType {
  std::string name;
  std::size_t size;
  bool is_float;
  bool is_signed;
};

std::optional<NumberType> number_type(const std::string& name) {
  static const NumberType kTypes[] = {
      {"Int8", 1, false, true},    {"UInt8", 1, false, false},  {"Int16", 2, false, true},
      {"UInt16", 2, false, false}, {"Int32", 4, false, true},   {"UInt32", 4, false, false},
      {"Int64", 8, false, true},   {"UInt64", 8, false, false}, {"Float32", 4, true, true},
      {"Float64", 8, true, true},  {"Char", 1, false, true},    {"UChar", 1, false, false},
      {"Int", 4, false, true},     {"Float", 4, true, true},    {"Double", 8, true, true},
  };
  for (const NumberType& t : kTypes)
    if (t.name == name) return t;
  return std::nullopt;
}

// Converts one stored number (already in host byte order) to T.
template <class T>
T stored_number(const unsigned char* p, const NumberType& type) {
  auto load = [p]<class S>(S) {
    S value;
    std::memcpy(&value, p, sizeof(S));
    return static_cast<T>(value);
  };
  if (type.is_float) return type.size == 4 ? load(float{}) : load(double{});
  switch (type.size) {
    case 1: return type.is_signed ? load(std::int8_t{}) : load(std::uint8_t{});
    case 2: return type.is_signed ? load(std::int16_t{}) : load(std::uint16_t{});
    case 4: return type.is_signed ? load(std::int32_t{}) : load(std::uint32_t{});
    default: return type.is_signed ? load(std::int64_t{}) : load(std::uint64_t{});
  }
}

// A stream of decoded bytes: raw from the file, or base64 from memory or the file.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual void read(unsigned char* out, std::size_t count, const std::string& what) = 0;
  virtual std::uint64_t bytes_left() const = 0;  // an upper bound, to validate header counts
  virtual std::string place() const = 0;
};

class RawFileSource : public ByteSource {
 public:
  RawFileSource(const fs::path& file, std::ifstream& in, std::uint64_t start, std::uint64_t end)
      : file_(file), in_(in), pos_(start), end_(end) {}
  void read(unsigned char* out, std::size_t count, const std::string& what) override {
    if (count > end_ - std::min(pos_, end_))
      throw InputError(file_, place(), "file truncated: " + what + " needs " + std::to_string(count) + " bytes");
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(pos_));
    in_.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(count));
    if (static_cast<std::size_t>(in_.gcount()) != count)
      throw InputError(file_, place(), "file truncated while reading " + what);
    pos_ += count;
  }
  std::uint64_t bytes_left() const override { return end_ - std::min(pos_, end_); }
  std::string place() const override { return "byte offset " + std::to_string(pos_); }

 private:
  const fs::path& file_;
  std::ifstream& in_;
  std::uint64_t pos_, end_;
};

// Characters of base64 text, from memory or from the file in chunks.
class CharSource {
 public:
  explicit CharSource(std::string_view text) : text_(text) {}
  CharSource(std::ifstream& in, std::uint64_t start, std::uint64_t end)
      : in_(&in), file_pos_(start), end_(end) {}
  int next() {
    if (!in_) return consumed_ < text_.size() ? static_cast<unsigned char>(text_[consumed_++]) : -1;
    if (buffer_pos_ == buffer_.size() && !refill()) return -1;
    ++consumed_;
    return static_cast<unsigned char>(buffer_[buffer_pos_++]);
  }
  std::uint64_t consumed() const { return consumed_; }
  std::uint64_t left() const {
    return in_ ? (end_ - std::min(file_pos_, end_)) + (buffer_.size() - buffer_pos_) : text_.size() - consumed_;
  }

 private:
  bool refill() {
    const std::uint64_t n = std::min<std::uint64_t>(1 << 16, end_ - std::min(file_pos_, end_));
    if (n == 0) return false;
    buffer_.resize(n);
    in_->clear();
    in_->seekg(static_cast<std::streamoff>(file_pos_));
    in_->read(buffer_.data(), static_cast<std::streamsize>(n));
    buffer_.resize(static_cast<std::size_t>(in_->gcount()));
    file_pos_ += buffer_.size();
    buffer_pos_ = 0;
    return !buffer_.empty();
  }
  std::string_view text_;
  std::ifstream* in_ = nullptr;
  std::uint64_t file_pos_ = 0, end_ = 0;
  std::string buffer_;
  std::size_t buffer_pos_ = 0;
  std::uint64_t consumed_ = 0;
};

// Decodes 4-character groups one at a time; a padded group yields fewer bytes, so separately encoded
// header and data streams (what VTK writes) and one joint stream both decode to the right bytes.
class Base64Source : public ByteSource {
 public:
  Base64Source(const fs::path& file, std::string where, CharSource chars)
      : file_(file), where_(std::move(where)), chars_(std::move(chars)) {}
  void read(unsigned char* out, std::size_t count, const std::string& what) override {
    for (std::size_t i = 0; i < count; ++i) {
      if (pending_begin_ == pending_end_ && !decode_group())
        throw InputError(file_, place(), "base64 data ends early while reading " + what);
      out[i] = pending_[pending_begin_++];
    }
  }
  std::uint64_t bytes_left() const override { return chars_.left() / 4 * 3 + 3; }
  std::string place() const override {
    return where_ + ", base64 character " + std::to_string(chars_.consumed());
  }

 private:
  static int sextet(int c) {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  }
  bool decode_group() {
    int group[4];
    int have = 0, padding = 0;
    while (have < 4) {
      const int c = chars_.next();
      if (c < 0 || c == '<') {
        if (have == 0) return false;
        throw InputError(file_, place(), "base64 data ends inside a 4-character group");
      }
      if (std::isspace(c)) continue;
      if (c == '=') {
        ++padding;
        group[have++] = 0;
        continue;
      }
      const int value = sextet(c);
      if (value < 0 || padding > 0)
        throw InputError(file_, place(), "invalid base64 character '" + std::string(1, static_cast<char>(c)) + "'");
      group[have++] = value;
    }
    if (padding > 2) throw InputError(file_, place(), "invalid base64 padding");
    const std::uint32_t bits = (group[0] << 18) | (group[1] << 12) | (group[2] << 6) | group[3];
    pending_[0] = static_cast<unsigned char>(bits >> 16);
    pending_[1] = static_cast<unsigned char>(bits >> 8);
    pending_[2] = static_cast<unsigned char>(bits);
    pending_begin_ = 0;
    pending_end_ = 3 - padding;
    return true;
  }
  const fs::path& file_;
  std::string where_;
  CharSource chars_;
  unsigned char pending_[3] = {0, 0, 0};
  int pending_begin_ = 0, pending_end_ = 0;
};

// One DataArray as the caller expects it: values as T, tuple-major.
struct ArrayRequest {
  pugi::xml_node node;
  std::int64_t tuples;
  int components;
};

class VtkXmlFile {
 public:
  explicit VtkXmlFile(const fs::path& file) : file_(file) { load_xml(); }

  const pugi::xml_node root() const { return root_; }
  const fs::path& file() const { return file_; }
  [[noreturn]] void fail(const pugi::xml_node& node, const std::string& what) const {
    throw InputError(file_, element_place(node), what);
  }
  std::string element_place(const pugi::xml_node& node) const {
    const std::string name = node.attribute("Name").as_string();
    return "<" + std::string(node.name()) + (name.empty() ? "" : " Name=\"" + name + "\"") + "> at byte offset " +
           std::to_string(node.offset_debug());
  }

  template <class T>
  std::vector<T> read_array(const ArrayRequest& request) {
    const pugi::xml_node node = request.node;
    const std::string type_name = node.attribute("type").as_string();
    const std::optional<NumberType> type = number_type(type_name);
    if (!type) fail(node, "unsupported data type '" + type_name + "'");
    const int components = node.attribute("NumberOfComponents").as_int(1);
    if (components != request.components)
      fail(node, "has " + std::to_string(components) + " components, expected " + std::to_string(request.components));
    if (request.tuples < 0) fail(node, "negative tuple count");
    const auto count = static_cast<std::uint64_t>(request.tuples) * static_cast<std::uint64_t>(components);
    const std::string format = node.attribute("format").as_string("ascii");
    if (format == "ascii") return read_ascii<T>(node, count);
    if (format == "binary") {
      Base64Source source(file_, element_place(node), CharSource(node.child_value()));
      return read_binary<T>(node, *type, count, source);
    }
    if (format == "appended") return read_appended<T>(node, *type, count);
    fail(node, "unknown format '" + format + "'");
  }

  // The same values delivered in consecutive chunks of at most `chunk` values, so an appended array
  // never sits in memory whole (inline arrays are in the XML text already and come in one piece).
  template <class T>
  void read_array_chunked(const ArrayRequest& request, std::size_t chunk, const std::function<void(std::span<const T>)>& fn) {
    const pugi::xml_node node = request.node;
    if (std::string(node.attribute("format").as_string("ascii")) != "appended" || appended_encoding_ != "raw") {
      const std::vector<T> values = read_array<T>(request);
      for (std::size_t first = 0; first < values.size(); first += chunk)
        fn(std::span<const T>(values.data() + first, std::min(chunk, values.size() - first)));
      return;
    }
    const std::optional<NumberType> type = number_type(node.attribute("type").as_string());
    if (!type) fail(node, "unsupported data type '" + std::string(node.attribute("type").as_string()) + "'");
    if (node.attribute("NumberOfComponents").as_int(1) != request.components)
      fail(node, "has " + std::to_string(node.attribute("NumberOfComponents").as_int(1)) + " components, expected " +
                     std::to_string(request.components));
    const auto count = static_cast<std::uint64_t>(request.tuples) * static_cast<std::uint64_t>(request.components);
    RawFileSource source(file_, stream_, appended_position(node), file_size_);
    const Payload payload = read_payload_header(node, count * type->size, source);
    std::vector<unsigned char> pending, block;
    auto emit = [&](bool last) {
      const std::size_t whole = pending.size() / type->size;
      if (whole == 0 || (!last && whole < chunk)) return;
      std::vector<unsigned char> bytes(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(whole * type->size));
      pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(whole * type->size));
      const std::vector<T> values = convert<T>(node, *type, bytes);
      fn(values);
    };
    if (payload.compressed_sizes.empty() && compressor_.empty()) {
      for (std::uint64_t done = 0; done < payload.bytes;) {
        const std::uint64_t n = std::min<std::uint64_t>(chunk * type->size, payload.bytes - done);
        pending.resize(static_cast<std::size_t>(n));
        source.read(pending.data(), pending.size(), payload.name);
        done += n;
        emit(true);
      }
      return;
    }
    const std::size_t blocks = payload.compressed_sizes.size();
    std::vector<unsigned char> compressed;
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::string place = source.place();
      compressed.resize(payload.compressed_sizes[b]);
      source.read(compressed.data(), compressed.size(), payload.name + " block " + std::to_string(b));
      const std::uint64_t want = b + 1 == blocks ? payload.last_block : payload.block_size;
      block.resize(static_cast<std::size_t>(want));
      uLongf produced = static_cast<uLongf>(want);
      const int status = uncompress(block.data(), &produced, compressed.data(), static_cast<uLong>(compressed.size()));
      if (status != Z_OK || produced != want)
        throw InputError(file_, place, payload.name + " block " + std::to_string(b) + ": zlib cannot decompress it (" +
                                           (status == Z_OK ? "wrong size" : zError(status)) + ")");
      pending.insert(pending.end(), block.begin(), block.end());
      emit(b + 1 == blocks);
    }
  }

 private:
  void load_xml();
  void parse_header();

  template <class T>
  std::vector<T> read_ascii(const pugi::xml_node& node, std::uint64_t count) {
    const std::string_view text = node.child_value();
    // Each value needs at least two characters (digit + separator), so count is checked before reserving.
    if (count > text.size() / 2 + 1)
      fail(node, "expects " + std::to_string(count) + " values but holds only " + std::to_string(text.size()) + " characters");
    std::vector<T> values;
    values.reserve(count);
    std::size_t pos = 0;
    while (true) {
      while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
      if (pos >= text.size()) break;
      std::size_t end = pos;
      while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end]))) ++end;
      const std::string_view token = text.substr(pos, end - pos);
      double value = 0;
      const auto [stop, error] = std::from_chars(token.data(), token.data() + token.size(), value);
      if (error != std::errc() || stop != token.data() + token.size())
        fail(node, "ascii value " + std::to_string(values.size()) + " '" + std::string(token) + "' is not a number");
      if (values.size() == count) fail(node, "holds more than the " + std::to_string(count) + " values expected");
      if (!std::isfinite(value)) fail(node, "ascii value " + std::to_string(values.size()) + " is NaN or infinite");
      if constexpr (std::is_integral_v<T>) {
        // Integer arrays (connectivity, offsets, types): the cast of 2e25 to int64 is undefined.
        const double limit = std::ldexp(1.0, std::numeric_limits<T>::digits);
        if (!(value >= (std::is_signed_v<T> ? -limit : 0.0) && value < limit) || value != std::floor(value))
          fail(node, "ascii value " + std::to_string(values.size()) + " '" + std::string(token) +
                         "' is not an integer in the array's range");
      }
      values.push_back(static_cast<T>(value));
      pos = end;
    }
    if (values.size() != count)
      fail(node, "holds " + std::to_string(values.size()) + " values, expected " + std::to_string(count));
    return values;
  }

  std::uint64_t read_header_word(ByteSource& source, const std::string& what) {
    unsigned char raw[8] = {};
    source.read(raw, header_size_, what);
    if (swap_) std::reverse(raw, raw + header_size_);
    if (header_size_ == 4) {
      std::uint32_t v;
      std::memcpy(&v, raw, 4);
      return v;
    }
    std::uint64_t v;
    std::memcpy(&v, raw, 8);
    return v;
  }

  // What an array's binary header announced, validated against the piece and the file.
  struct Payload {
    std::string name;
    std::uint64_t bytes = 0;                    // decoded size
    std::uint64_t block_size = 0, last_block = 0;
    std::vector<std::uint64_t> compressed_sizes;  // empty when not compressed
  };

  // Reads and checks the header before anything is allocated for the data.
  Payload read_payload_header(const pugi::xml_node& node, std::uint64_t expected_bytes, ByteSource& source) {
    Payload payload;
    payload.name = "array '" + std::string(node.attribute("Name").as_string()) + "'";
    const std::string& name = payload.name;
    payload.bytes = expected_bytes;
    if (compressor_.empty()) {
      const std::uint64_t stored = read_header_word(source, name + " size header");
      if (stored != expected_bytes)
        throw InputError(file_, source.place(), name + " header says " + std::to_string(stored) +
                                                    " bytes, the piece needs " + std::to_string(expected_bytes));
      if (stored > source.bytes_left())
        throw InputError(file_, source.place(), name + " needs " + std::to_string(stored) + " bytes, the file has " +
                                                    std::to_string(source.bytes_left()) + " left");
      return payload;
    }
    const std::uint64_t blocks = read_header_word(source, name + " block count");
    payload.block_size = read_header_word(source, name + " block size");
    const std::uint64_t last_size = read_header_word(source, name + " last block size");
    if (blocks > source.bytes_left() / header_size_)
      throw InputError(file_, source.place(), name + " block count " + std::to_string(blocks) + " does not fit in the file");
    payload.last_block = last_size == 0 ? payload.block_size : last_size;
    const std::uint64_t total = blocks == 0 ? 0 : (blocks - 1) * payload.block_size + payload.last_block;
    if (total != expected_bytes || (blocks > 0 && (payload.block_size == 0 || payload.last_block > payload.block_size)))
      throw InputError(file_, source.place(), name + " compression header describes " + std::to_string(total) +
                                                  " bytes, the piece needs " + std::to_string(expected_bytes));
    payload.compressed_sizes.resize(blocks);
    std::uint64_t compressed_total = 0;
    for (std::uint64_t& size : payload.compressed_sizes) {
      size = read_header_word(source, name + " compressed block size");
      compressed_total += size;
    }
    // zlib cannot expand more than ~1032:1, so the decoded size is bounded by the file too.
    if (compressed_total > source.bytes_left() || total / 1032 > compressed_total + blocks)
      throw InputError(file_, source.place(), name + " compressed blocks (" + std::to_string(compressed_total) +
                                                  " bytes) do not fit the file or cannot hold " + std::to_string(total) + " bytes");
    return payload;
  }

  void read_payload_data(const Payload& payload, ByteSource& source, unsigned char* out) {
    if (payload.compressed_sizes.empty() && compressor_.empty()) return source.read(out, payload.bytes, payload.name);
    std::vector<unsigned char> compressed;
    const std::size_t blocks = payload.compressed_sizes.size();
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::string place = source.place();
      compressed.resize(payload.compressed_sizes[b]);
      source.read(compressed.data(), compressed.size(), payload.name + " block " + std::to_string(b));
      const std::uint64_t want = b + 1 == blocks ? payload.last_block : payload.block_size;
      uLongf produced = static_cast<uLongf>(want);
      const int status = uncompress(out + b * payload.block_size, &produced, compressed.data(), static_cast<uLong>(compressed.size()));
      if (status != Z_OK || produced != want)
        throw InputError(file_, place, payload.name + " block " + std::to_string(b) + ": zlib cannot decompress it (" +
                                           (status == Z_OK ? "wrong size" : zError(status)) + ")");
    }
  }

  template <class T>
  std::vector<T> convert(const pugi::xml_node& node, const NumberType& type, std::vector<unsigned char>& bytes) {
    const std::size_t count = bytes.size() / type.size;
    std::vector<T> values(count);
    for (std::size_t i = 0; i < count; ++i) {
      unsigned char* p = bytes.data() + i * type.size;
      if (swap_) std::reverse(p, p + type.size);
      values[i] = stored_number<T>(p, type);
    }
    if constexpr (std::is_floating_point_v<T>) {
      for (std::size_t i = 0; i < count; ++i)
        if (!std::isfinite(values[i]))
          fail(node, "value " + std::to_string(i) + " is NaN or infinite");
    }
    return values;
  }

  template <class T>
  static bool stored_as(const NumberType& type) {
    return type.size == sizeof(T) && type.is_float == std::is_floating_point_v<T> && type.is_signed == std::is_signed_v<T>;
  }

  template <class T>
  std::vector<T> read_binary(const pugi::xml_node& node, const NumberType& type, std::uint64_t count, ByteSource& source) {
    const Payload payload = read_payload_header(node, count * type.size, source);
    if (stored_as<T>(type) && !swap_) {
      // Same type and byte order: straight into the result (the big arrays: Int64 ids, Float64).
      std::vector<T> values(count);
      read_payload_data(payload, source, reinterpret_cast<unsigned char*>(values.data()));
      if constexpr (std::is_floating_point_v<T>)
        for (std::size_t i = 0; i < values.size(); ++i)
          if (!std::isfinite(values[i])) fail(node, "value " + std::to_string(i) + " is NaN or infinite");
      return values;
    }
    std::vector<unsigned char> bytes(payload.bytes);
    read_payload_data(payload, source, bytes.data());
    return convert<T>(node, type, bytes);
  }

  // Where an appended array's bytes start in the file.
  std::uint64_t appended_position(const pugi::xml_node& node) {
    if (!appended_start_) fail(node, "format=\"appended\" but the file has no <AppendedData>");
    const std::string offset_text = node.attribute("offset").as_string();
    std::uint64_t offset = 0;
    const auto [end, error] = std::from_chars(offset_text.data(), offset_text.data() + offset_text.size(), offset);
    if (offset_text.empty() || error != std::errc() || end != offset_text.data() + offset_text.size())
      fail(node, "appended array without a valid offset attribute");
    const std::uint64_t start = *appended_start_ + offset;
    if (offset >= file_size_ || start >= file_size_)
      fail(node, "appended offset " + offset_text + " lies beyond the end of the file");
    return start;
  }

  template <class T>
  std::vector<T> read_appended(const pugi::xml_node& node, const NumberType& type, std::uint64_t count) {
    const std::uint64_t start = appended_position(node);
    if (appended_encoding_ == "raw") {
      RawFileSource source(file_, stream_, start, file_size_);
      return read_binary<T>(node, type, count, source);
    }
    Base64Source source(file_, element_place(node), CharSource(stream_, start, file_size_));
    return read_binary<T>(node, type, count, source);
  }

  fs::path file_;
  std::string xml_text_;
  pugi::xml_document document_;
  pugi::xml_node root_;
  std::ifstream stream_;
  std::uint64_t file_size_ = 0;
  std::optional<std::uint64_t> appended_start_;
  std::string appended_encoding_;
  std::size_t header_size_ = 4;
  bool swap_ = false;
  std::string compressor_;
};

// Reads the XML text up to <AppendedData ...> (or the whole file) and parses it.
void VtkXmlFile::load_xml() {
  stream_.open(file_, std::ios::binary);
  if (!stream_) throw InputError(file_, "open", "cannot open the file");
  std::error_code ec;
  file_size_ = fs::file_size(file_, ec);
  if (ec) throw InputError(file_, "open", "cannot get the file size");
  // Up to 1 MiB at a time, no more than the file holds (small files are read without a big buffer).
  const std::size_t kChunk = static_cast<std::size_t>(std::clamp<std::uintmax_t>(file_size_, 4096, 1 << 20));
  std::string chunk(kChunk, '\0');
  std::size_t found = std::string::npos;
  while (found == std::string::npos) {
    stream_.read(chunk.data(), static_cast<std::streamsize>(kChunk));
    const auto got = static_cast<std::size_t>(stream_.gcount());
    if (got == 0) break;
    const std::size_t search_from = xml_text_.size() > 16 ? xml_text_.size() - 16 : 0;
    xml_text_.append(chunk.data(), got);
    found = xml_text_.find("<AppendedData", search_from);
  }
  if (found != std::string::npos) {
    // The tag may be split across chunks: make sure its '>' and the '_' marker are in memory.
    std::size_t close = xml_text_.find('>', found);
    while (close == std::string::npos || xml_text_.find('_', close) == std::string::npos) {
      stream_.read(chunk.data(), 4096);
      const auto got = static_cast<std::size_t>(stream_.gcount());
      if (got == 0) throw InputError(file_, "byte offset " + std::to_string(found), "<AppendedData> without its '_' marker");
      xml_text_.append(chunk.data(), got);
      close = xml_text_.find('>', found);
    }
    const std::size_t marker = xml_text_.find('_', close);
    for (std::size_t i = close + 1; i < marker; ++i)
      if (!std::isspace(static_cast<unsigned char>(xml_text_[i])))
        throw InputError(file_, "byte offset " + std::to_string(i), "<AppendedData> must start with '_'");
    appended_start_ = marker + 1;
    xml_text_.resize(close + 1);
    xml_text_ += "</AppendedData></VTKFile>";
  }
  stream_.clear();
  const pugi::xml_parse_result parsed = document_.load_buffer(xml_text_.data(), xml_text_.size());
  if (!parsed)
    throw InputError(file_, "byte offset " + std::to_string(parsed.offset), std::string("XML error: ") + parsed.description());
  parse_header();
}

void VtkXmlFile::parse_header() {
  root_ = document_.child("VTKFile");
  if (!root_) throw InputError(file_, "byte offset 0", "not a VTK XML file (no <VTKFile> root element)");
  const std::string byte_order = root_.attribute("byte_order").as_string("LittleEndian");
  if (byte_order != "LittleEndian" && byte_order != "BigEndian")
    fail(root_, "unknown byte_order '" + byte_order + "'");
  swap_ = (byte_order == "BigEndian") != (std::endian::native == std::endian::big);
  const std::string header_type = root_.attribute("header_type").as_string("UInt32");
  if (header_type == "UInt32") header_size_ = 4;
  else if (header_type == "UInt64") header_size_ = 8;
  else fail(root_, "unsupported header_type '" + header_type + "'");
  compressor_ = root_.attribute("compressor").as_string();
  if (!compressor_.empty() && compressor_ != "vtkZLibDataCompressor")
    fail(root_, "unsupported compressor '" + compressor_ + "' (only vtkZLibDataCompressor)");
  if (appended_start_) {
    const pugi::xml_node appended = root_.child("AppendedData");
    appended_encoding_ = appended.attribute("encoding").as_string("raw");
    if (appended_encoding_ != "raw" && appended_encoding_ != "base64")
      fail(appended, "unknown encoding '" + appended_encoding_ + "'");
  }
}

// --- pieces ---

std::int64_t count_attribute(const VtkXmlFile& vtk, const pugi::xml_node& piece, const char* name) {
  const std::string text = piece.attribute(name).as_string();
  std::int64_t value = -1;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() || value < 0)
    vtk.fail(piece, std::string("missing or invalid ") + name + " '" + text + "'");
  return value;
}

pugi::xml_node data_array(const VtkXmlFile& vtk, const pugi::xml_node& parent, const char* name) {
  for (pugi::xml_node array : parent.children("DataArray"))
    if (std::string(array.attribute("Name").as_string()) == name) return array;
  vtk.fail(parent, std::string("has no DataArray named '") + name + "'");
}

void append_points(VtkXmlFile& vtk, const pugi::xml_node& piece, std::int64_t count, CellMesh& mesh) {
  const pugi::xml_node points = piece.child("Points");
  if (!points) vtk.fail(piece, "has no <Points>");
  const pugi::xml_node array = points.child("DataArray");
  if (!array) vtk.fail(points, "has no DataArray");
  if (std::string(array.attribute("type").as_string()) == "Float64") mesh.points_were_float64 = true;
  const std::vector<double> xyz = vtk.read_array<double>({array, count, 3});
  for (std::size_t p = 0; p < xyz.size(); p += 3) mesh.points.push_back({xyz[p], xyz[p + 1], xyz[p + 2]});
}

// Point or cell data arrays of one piece, appended to the mesh fields by name.
template <class Field>
void append_fields(VtkXmlFile& vtk, const pugi::xml_node& data, std::int64_t tuples, bool first_piece,
                   std::vector<Field>& fields) {
  std::vector<Field> piece_fields;
  for (pugi::xml_node array : data.children("DataArray")) {
    const std::string name = array.attribute("Name").as_string();
    if (!number_type(array.attribute("type").as_string())) continue;  // strings and the like carry no field
    const int components = array.attribute("NumberOfComponents").as_int(1);
    if (components < 1 || components > 64) vtk.fail(array, "unsupported NumberOfComponents " + std::to_string(components));
    const std::vector<double> values = vtk.read_array<double>({array, tuples, components});
    const std::size_t first_new = piece_fields.size();
    io::add_component_fields(piece_fields, name.empty() ? "unnamed" : name, values, components);
    if constexpr (std::is_same_v<Field, PointField>) {
      const bool is_double = std::string(array.attribute("type").as_string()) == "Float64";
      for (std::size_t f = first_new; f < piece_fields.size(); ++f) piece_fields[f].was_float64 = is_double;
    }
  }
  if (first_piece) {
    fields = std::move(piece_fields);
    return;
  }
  if (piece_fields.size() != fields.size()) vtk.fail(data, "pieces carry different data arrays");
  for (std::size_t f = 0; f < fields.size(); ++f) {
    if (piece_fields[f].name != fields[f].name) vtk.fail(data, "pieces carry different data arrays");
    fields[f].values.insert(fields[f].values.end(), piece_fields[f].values.begin(), piece_fields[f].values.end());
  }
}

void read_unstructured_piece(VtkXmlFile& vtk, const pugi::xml_node& piece, bool first_piece, CellMesh& mesh) {
  const std::int64_t point_count = count_attribute(vtk, piece, "NumberOfPoints");
  const std::int64_t cell_count = count_attribute(vtk, piece, "NumberOfCells");
  const auto point_offset = static_cast<std::int64_t>(mesh.points.size());
  append_points(vtk, piece, point_count, mesh);

  const pugi::xml_node cells = piece.child("Cells");
  if (!cells && cell_count > 0) vtk.fail(piece, "has no <Cells>");
  if (cells) {
    const pugi::xml_node offsets_node = data_array(vtk, cells, "offsets");
    const std::vector<std::int64_t> offsets = vtk.read_array<std::int64_t>({offsets_node, cell_count, 1});
    const std::vector<std::int64_t> types = vtk.read_array<std::int64_t>({data_array(vtk, cells, "types"), cell_count, 1});
    std::int64_t previous = 0;
    for (std::size_t c = 0; c < offsets.size(); ++c) {
      if (offsets[c] < previous)
        vtk.fail(offsets_node, "offsets decrease at cell " + std::to_string(c));
      previous = offsets[c];
    }
    const pugi::xml_node connectivity_node = data_array(vtk, cells, "connectivity");
    std::vector<std::int64_t> connectivity = vtk.read_array<std::int64_t>({connectivity_node, previous, 1});
    if (mesh.offsets.empty()) mesh.offsets.push_back(0);
    const auto base = static_cast<std::int64_t>(mesh.connectivity.size());
    for (std::size_t c = 0; c < offsets.size(); ++c) {
      if (types[c] < 0 || types[c] > 255) vtk.fail(cells, "cell " + std::to_string(c) + " has invalid type " + std::to_string(types[c]));
      mesh.types.push_back(static_cast<std::uint8_t>(types[c]));
      mesh.offsets.push_back(base + offsets[c]);
    }
    for (std::size_t k = 0; k < connectivity.size(); ++k) {
      if (connectivity[k] < 0 || connectivity[k] >= point_count)
        vtk.fail(connectivity_node, "connectivity entry " + std::to_string(k) + " = " + std::to_string(connectivity[k]) +
                                        " is out of range [0, " + std::to_string(point_count) + ")");
      connectivity[k] += point_offset;
    }
    // One piece (the usual, and the big case): take the array instead of copying it.
    if (mesh.connectivity.empty()) mesh.connectivity = std::move(connectivity);
    else mesh.connectivity.insert(mesh.connectivity.end(), connectivity.begin(), connectivity.end());
  }
  append_fields(vtk, piece.child("PointData"), point_count, first_piece, mesh.point_fields);
  append_fields(vtk, piece.child("CellData"), cell_count, first_piece, mesh.cell_fields);
}

void read_structured_piece(VtkXmlFile& vtk, const pugi::xml_node& piece, bool first_piece, CellMesh& mesh) {
  const std::string extent_text = piece.attribute("Extent").as_string();
  std::array<std::int64_t, 6> extent{};
  {
    std::size_t pos = 0;
    for (std::int64_t& e : extent) {
      while (pos < extent_text.size() && std::isspace(static_cast<unsigned char>(extent_text[pos]))) ++pos;
      const auto [end, error] = std::from_chars(extent_text.data() + pos, extent_text.data() + extent_text.size(), e);
      if (error != std::errc()) vtk.fail(piece, "invalid Extent '" + extent_text + "'");
      pos = static_cast<std::size_t>(end - extent_text.data());
    }
  }
  StructuredBlock block;
  std::int64_t point_count = 1, cell_count = 1;
  for (int d = 0; d < 3; ++d) {
    block.dims[d] = extent[2 * d + 1] - extent[2 * d] + 1;
    if (block.dims[d] < 1 || block.dims[d] > (std::int64_t{1} << 31)) vtk.fail(piece, "invalid Extent '" + extent_text + "'");
    point_count *= block.dims[d];
    cell_count *= std::max<std::int64_t>(block.dims[d] - 1, 1);  // VTK: a flat direction is one layer
    if (point_count > (std::int64_t{1} << 40)) vtk.fail(piece, "Extent '" + extent_text + "' is too large");
  }
  block.point_offset = static_cast<std::int64_t>(mesh.points.size());
  append_points(vtk, piece, point_count, mesh);
  mesh.blocks.push_back(block);
  append_fields(vtk, piece.child("PointData"), point_count, first_piece, mesh.point_fields);
  append_fields(vtk, piece.child("CellData"), cell_count, first_piece, mesh.cell_fields);
}

}  // namespace

CellMesh read_vtk_xml(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  VtkXmlFile vtk(file);
  const std::string type = vtk.root().attribute("type").as_string();
  const bool structured = type == "StructuredGrid";
  if (type != "UnstructuredGrid" && !structured)
    vtk.fail(vtk.root(), "unsupported dataset type '" + type + "' (UnstructuredGrid or StructuredGrid)");
  const pugi::xml_node grid = vtk.root().child(type.c_str());
  if (!grid) vtk.fail(vtk.root(), "has no <" + type + "> element");
  CellMesh mesh;
  bool first_piece = true;
  for (pugi::xml_node piece : grid.children("Piece")) {
    if (structured) read_structured_piece(vtk, piece, first_piece, mesh);
    else read_unstructured_piece(vtk, piece, first_piece, mesh);
    first_piece = false;
  }
  if (first_piece) vtk.fail(grid, "has no <Piece>");
  report.reader = structured ? "vts" : "vtu";
  io::finish_cells(mesh, file, report);
  keep_requested_fields(mesh, options, file);
  return mesh;
}


std::optional<StreamedTets> stream_vtu_tets(const std::filesystem::path& file, const ConvertOptions& options,
                                            ConversionReport& report) {
  auto vtk = std::make_shared<VtkXmlFile>(file);
  if (std::string(vtk->root().attribute("type").as_string()) != "UnstructuredGrid") return std::nullopt;
  const pugi::xml_node grid = vtk->root().child("UnstructuredGrid");
  const pugi::xml_node piece = grid.child("Piece");
  if (!piece || piece.next_sibling("Piece")) return std::nullopt;  // several pieces: read in memory
  const pugi::xml_node cells = piece.child("Cells");
  if (!cells) return std::nullopt;
  const std::int64_t point_count = count_attribute(*vtk, piece, "NumberOfPoints");
  const std::int64_t cell_count = count_attribute(*vtk, piece, "NumberOfCells");
  constexpr std::size_t kChunk = 1 << 16;
  bool all_tets = true;
  vtk->read_array_chunked<std::int64_t>({data_array(*vtk, cells, "types"), cell_count, 1}, kChunk, [&](std::span<const std::int64_t> types) {
    for (auto t : types) all_tets = all_tets && t == kTetra;
  });
  std::int64_t expected = 4;
  const pugi::xml_node offsets_node = data_array(*vtk, cells, "offsets");
  vtk->read_array_chunked<std::int64_t>({offsets_node, cell_count, 1}, kChunk, [&](std::span<const std::int64_t> offsets) {
    for (auto o : offsets) {
      all_tets = all_tets && o == expected;
      expected += 4;
    }
  });
  if (!all_tets) return std::nullopt;

  StreamedTets streamed;
  append_points(*vtk, piece, point_count, streamed.vertices);
  append_fields(*vtk, piece.child("PointData"), point_count, true, streamed.vertices.point_fields);
  append_fields(*vtk, piece.child("CellData"), cell_count, true, streamed.vertices.cell_fields);
  report.reader = "vtu";
  report.points_in = point_count;
  report.cells_in = cell_count;
  report.cells_in_by_type["tetra"] = cell_count;
  keep_requested_fields(streamed.vertices, options, file);
  streamed.tets = cell_count;
  const pugi::xml_node connectivity = data_array(*vtk, cells, "connectivity");
  streamed.from_file = std::string(connectivity.attribute("format").as_string()) == "appended";
  streamed.source = [vtk, connectivity, cell_count, point_count](const TetSink& sink) {
    std::vector<std::array<std::int64_t, 4>> tets;
    std::int64_t seen = 0;
    vtk->read_array_chunked<std::int64_t>({connectivity, 4 * cell_count, 1}, 4 * kChunk, [&](std::span<const std::int64_t> ids) {
      tets.resize(ids.size() / 4);
      for (std::size_t k = 0; k < ids.size(); ++k) {
        if (ids[k] < 0 || ids[k] >= point_count)
          vtk->fail(connectivity, "connectivity entry " + std::to_string(seen + static_cast<std::int64_t>(k)) + " = " +
                                      std::to_string(ids[k]) + " is out of range [0, " + std::to_string(point_count) + ")");
        tets[k / 4][k % 4] = ids[k];
      }
      seen += static_cast<std::int64_t>(ids.size());
      sink(tets);
    });
  };
  return streamed;
}

}  // namespace metacell::detail
