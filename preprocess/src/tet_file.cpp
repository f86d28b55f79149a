// Tets spilled to scratch as 4 x uint32: half the int64 in-memory form, and the id range a
// container of < 2^32 points needs.
#include <limits>

#include "metacell/preprocess.hpp"
#include "record_file.hpp"

namespace metacell::preprocess {

using PackedTet = std::array<std::uint32_t, 4>;

struct TetFile::Writer {
  RecordWriter<PackedTet> records;
};

TetFile::TetFile(std::filesystem::path path) : path_(std::move(path)), writer_(std::make_unique<Writer>(Writer{RecordWriter<PackedTet>(path_)})) {}

TetFile::~TetFile() {
  writer_.reset();
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

void TetFile::append(TetBatch tets) {
  for (const auto& tet : tets) {
    PackedTet packed{};
    for (std::size_t k = 0; k < 4; ++k) {
      if (tet[k] < 0 || tet[k] > std::numeric_limits<std::uint32_t>::max())
        throw std::invalid_argument("tet vertex id " + std::to_string(tet[k]) + " is outside 0..2^32-1");
      packed[k] = static_cast<std::uint32_t>(tet[k]);
    }
    writer_->records.push(packed);
  }
}

void TetFile::close() {
  writer_->records.close();
  count_ = writer_->records.count();
  writer_.reset();
}

TetSource TetFile::source() const {
  if (writer_) throw std::logic_error(path_.string() + ": read before close()");
  return [path = path_](const TetSink& sink) {
    std::vector<std::array<std::int64_t, 4>> batch;
    for_each_batch<PackedTet>(path, 1 << 16, [&](std::span<const PackedTet> packed) {
      batch.resize(packed.size());
      for (std::size_t i = 0; i < packed.size(); ++i)
        for (std::size_t k = 0; k < 4; ++k) batch[i][k] = packed[i][k];
      sink(batch);
    });
  };
}

}  // namespace metacell::preprocess
