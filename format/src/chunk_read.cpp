// Direct chunk decoding for shuffle + zstd datasets (see chunk_read.hpp for why).
#include "chunk_read.hpp"

#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "hdf5_util.hpp"
#include "metacell/format.hpp"
#include "zstd_filter.h"

namespace metacell::format::detail {

using h5::check;
using h5::Id;

struct DirectChunkReader::Decompressor {
  ZSTD_DCtx* context = ZSTD_createDCtx();
  ~Decompressor() { ZSTD_freeDCtx(context); }
};

namespace {

// Byte j of value i sits at in[j * n + i] (HDF5's shuffle); S fixed so the loops vectorise.
template <std::size_t S>
void unshuffle_fixed(const std::uint8_t* __restrict in, std::uint8_t* __restrict out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < S; ++j) out[i * S + j] = in[j * n + i];
}

void unshuffle(const std::uint8_t* in, std::uint8_t* out, std::size_t bytes, std::size_t element) {
  const std::size_t n = bytes / element;
  switch (element) {
    case 2: unshuffle_fixed<2>(in, out, n); break;
    case 4: unshuffle_fixed<4>(in, out, n); break;
    case 8: unshuffle_fixed<8>(in, out, n); break;
    default:
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < element; ++j) out[i * element + j] = in[j * n + i];
  }
  // Bytes past the last whole value are stored as they are.
  std::memcpy(out + n * element, in + n * element, bytes - n * element);
}

template <class Stored, class T>
void convert(const std::uint8_t* from, std::size_t values, T* out) {
  for (std::size_t i = 0; i < values; ++i) {
    Stored v;
    std::memcpy(&v, from + i * sizeof(Stored), sizeof(Stored));
    out[i] = static_cast<T>(v);
  }
}

}  // namespace

DirectChunkReader::DirectChunkReader(hid_t dataset) : dataset_(dataset), zstd_(std::make_unique<Decompressor>()) {
  Id dcpl(H5Dget_create_plist(dataset));
  Id type(H5Dget_type(dataset));
  Id space(H5Dget_space(dataset));
  if (dcpl.get() < 0 || type.get() < 0 || space.get() < 0 || !zstd_->context) return;
  if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return;
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1 || rank > 2) return;
  hsize_t dims[2] = {0, 1}, chunk[2] = {0, 1};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  if (H5Pget_chunk(dcpl.get(), rank, chunk) != rank || (rank == 2 && chunk[1] != dims[1])) return;
  const H5T_class_t type_class = H5Tget_class(type.get());
  if ((type_class != H5T_FLOAT && type_class != H5T_INTEGER) || H5Tget_order(type.get()) != H5T_ORDER_LE) return;
  // Exactly [shuffle,] zstd: anything else is left to HDF5.
  const int filters = H5Pget_nfilters(dcpl.get());
  bool zstd_last = false;
  for (int f = 0; f < filters; ++f) {
    unsigned flags = 0, config = 0;
    std::size_t elements = 0;
    const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), static_cast<unsigned>(f), &flags, &elements, nullptr, 0,
                                           nullptr, &config);
    if (id == H5Z_FILTER_SHUFFLE && f == 0 && filters == 2) shuffled_ = true;
    else if (id == METACELL_ZSTD_FILTER_ID && f == filters - 1) zstd_last = true;
    else return;
  }
  if (!zstd_last) return;
  element_ = H5Tget_size(type.get());
  float_type_ = type_class == H5T_FLOAT;
  signed_type_ = type_class == H5T_INTEGER && H5Tget_sign(type.get()) == H5T_SGN_2;
  rows_ = dims[0];
  chunk_rows_ = chunk[0];
  cols_ = rank == 2 ? dims[1] : 1;
  usable_ = element_ > 0 && chunk_rows_ > 0;
}

DirectChunkReader::~DirectChunkReader() = default;

const std::uint8_t* DirectChunkReader::chunk(hid_t dxpl, std::uint64_t index, const std::string& context) {
  if (index == cached_) return decoded_.data();
  const std::string where = context + ": chunk at row " + std::to_string(index * chunk_rows_);
  hsize_t offset[2] = {index * chunk_rows_, 0};
  hsize_t stored = 0;
  check(H5Dget_chunk_storage_size(dataset_, offset, &stored), where);
  raw_.resize(static_cast<std::size_t>(stored));
  std::uint32_t mask = 0;
  check(H5Dread_chunk(dataset_, dxpl, offset, &mask, raw_.data()), where);
  if (mask != 0) return nullptr;  // stored with a filter skipped: HDF5 knows what to do
  const std::size_t bytes = static_cast<std::size_t>(chunk_rows_ * cols_) * element_;
  std::vector<std::uint8_t>& target = shuffled_ ? decompressed_ : decoded_;
  target.resize(bytes);
  cached_ = ~std::uint64_t{0};
  const std::size_t got = ZSTD_decompressDCtx(zstd_->context, target.data(), bytes, raw_.data(), raw_.size());
  if (ZSTD_isError(got) || got != bytes)
    throw FormatError(where + ": the zstd frame is damaged (" +
                      (ZSTD_isError(got) ? std::string(ZSTD_getErrorName(got)) : std::to_string(got) + " bytes") + ")");
  if (shuffled_) {
    decoded_.resize(bytes);
    unshuffle(decompressed_.data(), decoded_.data(), bytes, element_);
  }
  cached_ = index;
  return decoded_.data();
}

template <class T>
bool DirectChunkReader::read(hid_t dxpl, std::uint64_t first, std::uint64_t count, T* out, const std::string& context) {
  const auto copy = [&](const std::uint8_t* from, std::size_t values, T* to) {
    if constexpr (std::is_same_v<T, double>) {
      if (float_type_ && element_ == 4) return convert<float>(from, values, to), true;
      if (float_type_ && element_ == 8) return convert<double>(from, values, to), true;
    } else if constexpr (std::is_same_v<T, std::int64_t>) {
      if (!float_type_ && signed_type_ && element_ == 8) return convert<std::int64_t>(from, values, to), true;
    } else if constexpr (std::is_same_v<T, std::uint8_t>) {
      if (!float_type_ && !signed_type_ && element_ == 1) return convert<std::uint8_t>(from, values, to), true;
    }
    return false;
  };
  if (!usable_ || count == 0 || first + count > rows_) return false;
  std::uint64_t row = first;
  T* to = out;
  while (row < first + count) {
    const std::uint64_t index = row / chunk_rows_;
    const std::uint64_t begin = row - index * chunk_rows_;
    const std::uint64_t take = std::min(chunk_rows_ - begin, first + count - row);
    const std::uint8_t* decoded = chunk(dxpl, index, context);
    if (!decoded) return false;
    if (!copy(decoded + begin * cols_ * element_, static_cast<std::size_t>(take * cols_), to)) return false;
    to += take * cols_;
    row += take;
  }
  return true;
}

template bool DirectChunkReader::read<double>(hid_t, std::uint64_t, std::uint64_t, double*, const std::string&);
template bool DirectChunkReader::read<std::int64_t>(hid_t, std::uint64_t, std::uint64_t, std::int64_t*,
                                                    const std::string&);
template bool DirectChunkReader::read<std::uint8_t>(hid_t, std::uint64_t, std::uint64_t, std::uint8_t*,
                                                    const std::string&);

}  // namespace metacell::format::detail
