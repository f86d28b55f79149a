// Reading rows of a shuffle + zstd dataset by decoding its chunks here instead of in HDF5.
//
// HDF5 1.10's unshuffle moves one byte at a time with a stride (about 1.5 GB/s: a fifth of a
// query worker's time on B2), copies every chunk once more into the user's buffer, and caches no
// chunk larger than 1 MiB, so the chunk two meta-cells share is decoded twice. Here a chunk is
// read raw (H5Dread_chunk), decompressed, unshuffled by a loop the compiler vectorises, and the
// last one kept for the next call. Only independent or serial reads take this path: collective
// reads must stay inside HDF5 so that every rank joins them.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace metacell::format::detail {

class DirectChunkReader {
 public:
  // Inspects the dataset's layout, type and filters; usable() says whether read() can serve it.
  explicit DirectChunkReader(hid_t dataset);
  ~DirectChunkReader();
  DirectChunkReader(const DirectChunkReader&) = delete;
  DirectChunkReader& operator=(const DirectChunkReader&) = delete;

  bool usable() const { return usable_; }

  // Rows [first, first + count) (count > 0, within the dataset) as double, int64 or uint8.
  // Returns false when this call must go through HDF5 instead (the dataset's stored type does not
  // convert to T here, or a chunk was stored with a filter skipped). Throws FormatError naming
  // `context` and the chunk for damaged chunks.
  template <class T>
  bool read(hid_t dxpl, std::uint64_t first, std::uint64_t count, T* out, const std::string& context);

 private:
  // The decoded bytes of chunk `index` (chunk_rows_ x cols_ values), or nullptr to fall back.
  const std::uint8_t* chunk(hid_t dxpl, std::uint64_t index, const std::string& context);

  hid_t dataset_;
  bool usable_ = false;
  bool shuffled_ = false;
  bool float_type_ = false, signed_type_ = false;
  std::size_t element_ = 0;  // bytes per stored value
  std::uint64_t chunk_rows_ = 0, cols_ = 1, rows_ = 0;
  std::vector<std::uint8_t> raw_, decompressed_, decoded_;
  std::uint64_t cached_ = ~std::uint64_t{0};  // chunk index held in decoded_
  struct Decompressor;
  std::unique_ptr<Decompressor> zstd_;
};

}  // namespace metacell::format::detail
