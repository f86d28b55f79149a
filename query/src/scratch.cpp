#include "scratch.hpp"

#include <array>
#include <bit>
#include <cerrno>
#include <cstring>
#include <iterator>
#include <stdexcept>
#include <string>
#include <system_error>

#include "cleanup.hpp"

namespace metacell::query {
namespace {

static_assert(std::endian::native == std::endian::little, "scratch files are written in native little-endian order");

constexpr std::array<char, 4> kMagic{'M', 'C', 'Q', 'P'};

template <typename T>
void put_raw(std::ofstream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
void put_array(std::ofstream& out, const std::vector<T>& values) {
  out.write(reinterpret_cast<const char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(T)));
}

class ScratchParser {
 public:
  ScratchParser(std::filesystem::path path, std::string bytes) : path_(std::move(path)), bytes_(std::move(bytes)) {}

  std::vector<StoredPiece> parse() {
    std::vector<StoredPiece> pieces;
    while (offset_ < bytes_.size()) pieces.push_back(record());
    return pieces;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(path_.string() + ": byte " + std::to_string(offset_) + ": " + what);
  }

  template <typename T>
  T get() {
    if (sizeof(T) > bytes_.size() - offset_) fail("file ends inside a record");
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }

  // Counts are checked against the bytes left before anything is allocated.
  template <typename T>
  std::vector<T> get_array(std::uint64_t count) {
    if (count > (bytes_.size() - offset_) / sizeof(T)) fail("array of " + std::to_string(count) + " longer than the file");
    std::vector<T> values(static_cast<std::size_t>(count));
    std::memcpy(values.data(), bytes_.data() + offset_, values.size() * sizeof(T));
    offset_ += values.size() * sizeof(T);
    return values;
  }

  StoredPiece record() {
    if (get<std::array<char, 4>>() != kMagic) fail("not a piece record (bad magic)");
    StoredPiece s;
    s.iso = get<std::uint32_t>();
    s.metacell = get<std::int64_t>();
    s.piece.tets_scanned = get<std::int64_t>();
    const auto points = get<std::uint64_t>();
    const auto triangles = get<std::uint64_t>();
    s.piece.keys = get_array<PointKey>(points);
    s.piece.points = get_array<std::array<double, 3>>(points);
    s.piece.scalars = get_array<double>(points);
    s.piece.triangles = get_array<std::array<std::int32_t, 3>>(triangles);
    for (const auto& t : s.piece.triangles)
      for (std::int32_t v : t)
        if (v < 0 || static_cast<std::uint64_t>(v) >= points) fail("triangle index out of range");
    return s;
  }

  std::filesystem::path path_;
  std::string bytes_;
  std::size_t offset_ = 0;
};

static_assert(sizeof(PointKey) == 16, "PointKey is written as two int64");

}  // namespace

ScratchWriter::ScratchWriter(std::filesystem::path path) : path_(std::move(path)) {
  cleanup_slot_ = cleanup::add(path_);
  out_.open(path_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    cleanup::forget(cleanup_slot_);
    throw std::runtime_error(path_.string() + ": cannot create the scratch file");
  }
}

ScratchWriter::~ScratchWriter() {
  out_.close();
  std::error_code ignored;
  std::filesystem::remove(path_, ignored);
  cleanup::forget(cleanup_slot_);
}

void ScratchWriter::put(std::uint32_t iso, std::int64_t metacell, const SurfacePiece& piece) {
  if (piece.points.size() != piece.keys.size() || piece.scalars.size() != piece.keys.size())
    throw std::invalid_argument(path_.string() + ": piece arrays of different lengths");
  put_raw(out_, kMagic);
  put_raw(out_, iso);
  put_raw(out_, metacell);
  put_raw(out_, piece.tets_scanned);
  put_raw(out_, static_cast<std::uint64_t>(piece.keys.size()));
  put_raw(out_, static_cast<std::uint64_t>(piece.triangles.size()));
  put_array(out_, piece.keys);
  put_array(out_, piece.points);
  put_array(out_, piece.scalars);
  put_array(out_, piece.triangles);
  check_written();
}

void ScratchWriter::check_written() const {
  if (out_) return;
  throw std::runtime_error(path_.string() + ": cannot write the scratch file: " + std::strerror(errno != 0 ? errno : EIO));
}

void ScratchWriter::close() {
  out_.flush();
  check_written();
  errno = 0;
  out_.close();
  check_written();
}

std::vector<StoredPiece> read_scratch(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(path.string() + ": cannot open the scratch file");
  // One read of the whole file: a stream iterator would copy it byte by byte.
  const std::streamsize size = in.tellg();
  if (size < 0) throw std::runtime_error(path.string() + ": cannot read the scratch file");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size)) throw std::runtime_error(path.string() + ": cannot read the scratch file");
  return ScratchParser(path, std::move(bytes)).parse();
}

}  // namespace metacell::query
