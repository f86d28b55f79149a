// Binary little-endian PLY writer and reader (http://paulbourke.net/dataformats/ply/).
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "metacell/query.hpp"

namespace metacell::query {
namespace {

// --- little-endian encoding ---

template <typename T>
void append_le(std::string& out, T value) {
  std::array<char, sizeof(T)> bytes;
  std::memcpy(bytes.data(), &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes.begin(), bytes.end());
  out.append(bytes.data(), bytes.size());
}

template <typename T>
T load_le(const char* in) {
  std::array<char, sizeof(T)> bytes;
  std::memcpy(bytes.data(), in, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes.begin(), bytes.end());
  T value;
  std::memcpy(&value, bytes.data(), sizeof(T));
  return value;
}

void check_writable(const std::filesystem::path& path, const Surface& s) {
  if (s.scalars.size() != s.points.size())
    throw std::invalid_argument(path.string() + ": surface has " + std::to_string(s.scalars.size()) + " scalars for " +
                                std::to_string(s.points.size()) + " points");
  if (!s.normals.empty() && s.normals.size() != s.points.size())
    throw std::invalid_argument(path.string() + ": surface has " + std::to_string(s.normals.size()) +
                                " normals for " + std::to_string(s.points.size()) + " points");
  // PLY "int" indices are 32-bit signed.
  if (s.points.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw std::length_error(path.string() + ": more than 2^31-1 points do not fit PLY int indices");
  for (const auto& t : s.triangles)
    for (std::int64_t v : t)
      if (v < 0 || static_cast<std::size_t>(v) >= s.points.size())
        throw std::invalid_argument(path.string() + ": triangle index " + std::to_string(v) + " out of range");
}

std::string ply_header(const Surface& s) {
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment metacell isosurface\n"
    << "element vertex " << s.points.size() << "\n"
    << "property double x\nproperty double y\nproperty double z\nproperty float scalar\n";
  if (!s.normals.empty()) h << "property float nx\nproperty float ny\nproperty float nz\n";
  h << "element face " << s.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  return h.str();
}

constexpr std::size_t kFlushBytes = 1 << 20;

void flush_if_full(AtomicFile& file, std::string& buffer, bool force = false) {
  if (!force && buffer.size() < kFlushBytes) return;
  file.stream().write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  file.check_written();
  buffer.clear();
}

// --- reading ---

struct PlyProperty {
  std::string name;
  std::string type;        // scalar type, or the index type of a list
  std::string count_type;  // non-empty for a list
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

std::size_t type_size(const std::string& type) {
  static const std::map<std::string, std::size_t> sizes{
      {"char", 1},  {"uchar", 1},  {"int8", 1},   {"uint8", 1},  {"short", 2},   {"ushort", 2},
      {"int16", 2}, {"uint16", 2}, {"int", 4},    {"uint", 4},   {"int32", 4},   {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  const auto it = sizes.find(type);
  return it == sizes.end() ? 0 : it->second;
}

double load_as_double(const char* in, const std::string& type) {
  if (type == "char" || type == "int8") return load_le<std::int8_t>(in);
  if (type == "uchar" || type == "uint8") return load_le<std::uint8_t>(in);
  if (type == "short" || type == "int16") return load_le<std::int16_t>(in);
  if (type == "ushort" || type == "uint16") return load_le<std::uint16_t>(in);
  if (type == "int" || type == "int32") return load_le<std::int32_t>(in);
  if (type == "uint" || type == "uint32") return load_le<std::uint32_t>(in);
  if (type == "float" || type == "float32") return load_le<float>(in);
  return load_le<double>(in);
}

class PlyParser {
 public:
  PlyParser(std::filesystem::path path, std::string bytes) : path_(std::move(path)), bytes_(std::move(bytes)) {}

  Surface parse() {
    parse_header();
    Surface s;
    for (const PlyElement& e : elements_) {
      if (e.name == "vertex") read_vertices(e, s);
      else if (e.name == "face") read_faces(e, s);
      else skip_element(e);
    }
    if (offset_ != bytes_.size()) fail("byte " + std::to_string(offset_), "trailing data after the last element");
    return s;
  }

 private:
  [[noreturn]] void fail(const std::string& place, const std::string& what) const {
    throw std::runtime_error(path_.string() + ": " + place + ": " + what);
  }

  void parse_header() {
    const std::size_t end = bytes_.find("end_header\n");
    if (bytes_.rfind("ply\n", 0) != 0 || end == std::string::npos) fail("header", "not a PLY file");
    std::istringstream header(bytes_.substr(0, end));
    offset_ = end + std::string("end_header\n").size();
    std::string line;
    int line_number = 0;
    while (std::getline(header, line)) {
      ++line_number;
      std::istringstream words(line);
      std::string keyword;
      words >> keyword;
      const std::string place = "header line " + std::to_string(line_number);
      if (keyword == "format") {
        std::string format;
        words >> format;
        if (format != "binary_little_endian") fail(place, "only binary_little_endian is supported, not '" + format + "'");
      } else if (keyword == "element") {
        PlyElement e;
        if (!(words >> e.name >> e.count)) fail(place, "bad element line");
        elements_.push_back(e);
      } else if (keyword == "property") {
        if (elements_.empty()) fail(place, "property before any element");
        PlyProperty p;
        std::string first;
        words >> first;
        if (first == "list") words >> p.count_type >> p.type >> p.name;
        else { p.type = first; words >> p.name; }
        if (type_size(p.type) == 0 || (!p.count_type.empty() && type_size(p.count_type) == 0))
          fail(place, "unknown property type");
        elements_.back().properties.push_back(p);
      }
    }
  }

  const char* take(std::size_t n, const std::string& what) {
    if (n > bytes_.size() - offset_) fail("byte " + std::to_string(offset_), "file ends inside " + what);
    const char* at = bytes_.data() + offset_;
    offset_ += n;
    return at;
  }

  // Fixed-size records only: checked against the file size before anything is allocated.
  std::size_t record_size(const PlyElement& e) const {
    std::size_t size = 0;
    for (const PlyProperty& p : e.properties) {
      if (!p.count_type.empty()) return 0;
      size += type_size(p.type);
    }
    return size;
  }

  void read_vertices(const PlyElement& e, Surface& s) {
    const std::size_t size = record_size(e);
    if (size == 0) fail("element vertex", "list properties in vertices are not supported");
    if (e.count > (bytes_.size() - offset_) / size) fail("element vertex", "count larger than the file");
    const auto count = static_cast<std::size_t>(e.count);
    s.points.resize(count);
    s.scalars.assign(count, 0.0);
    const bool has_normals = std::any_of(e.properties.begin(), e.properties.end(),
                                         [](const PlyProperty& p) { return p.name == "nx"; });
    if (has_normals) s.normals.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      for (const PlyProperty& p : e.properties) {
        const double v = load_as_double(take(type_size(p.type), "vertex " + std::to_string(i)), p.type);
        if (p.name == "x") s.points[i][0] = v;
        else if (p.name == "y") s.points[i][1] = v;
        else if (p.name == "z") s.points[i][2] = v;
        else if (p.name == "scalar") s.scalars[i] = v;
        else if (p.name == "nx") s.normals[i][0] = static_cast<float>(v);
        else if (p.name == "ny") s.normals[i][1] = static_cast<float>(v);
        else if (p.name == "nz") s.normals[i][2] = static_cast<float>(v);
      }
    }
  }

  void read_faces(const PlyElement& e, Surface& s) {
    if (e.properties.size() != 1 || e.properties[0].count_type.empty())
      fail("element face", "expected exactly one list property");
    const PlyProperty& p = e.properties[0];
    const std::size_t min_record = type_size(p.count_type) + 3 * type_size(p.type);
    if (e.count > (bytes_.size() - offset_) / min_record) fail("element face", "count larger than the file");
    s.triangles.reserve(static_cast<std::size_t>(e.count));
    for (std::uint64_t f = 0; f < e.count; ++f) {
      const std::string what = "face " + std::to_string(f);
      const double n = load_as_double(take(type_size(p.count_type), what), p.count_type);
      if (n != 3) fail(what, "only triangles are supported, found " + std::to_string(n) + " corners");
      std::array<std::int64_t, 3> t{};
      for (auto& v : t) {
        v = static_cast<std::int64_t>(load_as_double(take(type_size(p.type), what), p.type));
        if (v < 0 || static_cast<std::size_t>(v) >= s.points.size()) fail(what, "index out of range");
      }
      s.triangles.push_back(t);
    }
  }

  void skip_element(const PlyElement& e) {
    const std::size_t size = record_size(e);
    if (size == 0) fail("element " + e.name, "list properties in unknown elements are not supported");
    if (e.count > (bytes_.size() - offset_) / size) fail("element " + e.name, "count larger than the file");
    take(static_cast<std::size_t>(e.count) * size, "element " + e.name);
  }

  std::filesystem::path path_;
  std::string bytes_;
  std::size_t offset_ = 0;
  std::vector<PlyElement> elements_;
};

}  // namespace

void write_ply(const std::filesystem::path& path, const Surface& surface) {
  check_writable(path, surface);
  AtomicFile file(path);
  std::string buffer = ply_header(surface);
  for (std::size_t i = 0; i < surface.points.size(); ++i) {
    for (double c : surface.points[i]) append_le(buffer, c);
    append_le(buffer, static_cast<float>(surface.scalars[i]));
    if (!surface.normals.empty())
      for (float c : surface.normals[i]) append_le(buffer, c);
    flush_if_full(file, buffer);
  }
  for (const auto& t : surface.triangles) {
    append_le(buffer, std::uint8_t{3});
    for (std::int64_t v : t) append_le(buffer, static_cast<std::int32_t>(v));
    flush_if_full(file, buffer);
  }
  flush_if_full(file, buffer, true);
  file.commit();
}

Surface read_ply(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return PlyParser(path, std::move(bytes)).parse();
}

}  // namespace metacell::query
