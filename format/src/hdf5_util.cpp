#include "hdf5_util.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <string_view>
#include <fstream>

namespace metacell::format::h5 {

void Id::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = H5I_INVALID_HID;
}

void quiet_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

namespace {

// HDF5's POSIX driver records the failed system call's strerror text ("No space left on device")
// in its error stack as "..., error message = '<text>', ...": that is what a user can act on.
herr_t find_system_error(unsigned, const H5E_error2_t* error, void* found) {
  static constexpr std::string_view kKey = "error message = '";
  const std::string_view desc = error->desc ? error->desc : "";
  const auto start = desc.find(kKey);
  if (start == std::string_view::npos) return 0;
  const auto end = desc.find('\'', start + kKey.size());
  *static_cast<std::string*>(found) = std::string(desc.substr(start + kKey.size(), end - start - kKey.size()));
  return 1;  // stop walking
}

}  // namespace

std::string system_error_suffix() {
  std::string found;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, find_system_error, &found);
  return found.empty() ? "" : ": " + found;
}

Id check(hid_t id, const std::string& context) {
  if (id < 0) throw FormatError(context + system_error_suffix());
  return Id(id);
}

void check(herr_t status, const std::string& context) {
  if (status < 0) throw FormatError(context + system_error_suffix());
}

bool exists(hid_t loc, const std::string& path) {
  std::size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    const std::string prefix = path.substr(0, pos);
    if (!prefix.empty() && prefix != "/" && H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

namespace {

Id attr_space(std::size_t n) {
  const hsize_t dims[1] = {n};
  return Id(H5Screate_simple(1, dims, nullptr));
}

void write_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, hid_t space, const void* data) {
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
  Id attr = check(H5Acreate2(obj, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                  std::string("cannot create attribute ") + name);
  check(H5Awrite(attr, mem_type, data), std::string("cannot write attribute ") + name);
}

Id open_attr(hid_t obj, const char* name, const std::string& context) {
  if (H5Aexists(obj, name) <= 0) throw FormatError(context + ": attribute " + name + " is missing");
  return check(H5Aopen(obj, name, H5P_DEFAULT), context + ": cannot open attribute " + name);
}

template <class T>
std::vector<T> read_attr_numbers(hid_t obj, const char* name, hid_t mem_type, const std::string& context) {
  Id attr = open_attr(obj, name, context);
  Id space = check(H5Aget_space(attr), context + ": attribute " + name);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0 || n > (1 << 20)) throw FormatError(context + ": attribute " + name + " has a bad size");
  std::vector<T> values(static_cast<std::size_t>(n));
  check(H5Aread(attr, mem_type, values.data()), context + ": cannot read attribute " + name);
  return values;
}

}  // namespace

void write_attr_i64(hid_t obj, const char* name, const std::vector<std::int64_t>& values) {
  Id space = attr_space(values.size());
  write_attr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, space, values.data());
}

void write_attr_f64(hid_t obj, const char* name, const std::vector<double>& values) {
  Id space = attr_space(values.size());
  write_attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space, values.data());
}

void write_attr_str(hid_t obj, const char* name, const std::string& value) {
  write_attr_strs(obj, name, {value});
}

// Fixed-length strings (null-padded to the longest value): variable-length ones live in HDF5's global
// heap, the one metadata structure without a checksum (spec §2), which HDF5 1.10.8 parses unchecked.
void write_attr_strs(hid_t obj, const char* name, const std::vector<std::string>& values) {
  std::size_t longest = 1;
  for (const auto& v : values) longest = std::max(longest, v.size());
  Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, longest);
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  H5Tset_cset(type, H5T_CSET_UTF8);
  std::string padded(longest * values.size(), '\0');
  for (std::size_t i = 0; i < values.size(); ++i) values[i].copy(padded.data() + i * longest, values[i].size());
  if (values.empty()) {  // an empty list: a null dataspace, nothing to write
    if (H5Aexists(obj, name) > 0) H5Adelete(obj, name);
    Id space(H5Screate(H5S_NULL));
    check(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), std::string("cannot create attribute ") + name);
    return;
  }
  Id space = values.size() == 1 ? Id(H5Screate(H5S_SCALAR)) : attr_space(values.size());
  write_attr(obj, name, type, type, space, padded.data());
}

void write_attr_fixed_str(hid_t obj, const char* name, const std::string& value, std::size_t size) {
  Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, size);
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  H5Tset_cset(type, H5T_CSET_ASCII);
  std::string padded = value;
  padded.resize(size, '\0');
  Id space(H5Screate(H5S_SCALAR));
  write_attr(obj, name, type, type, space, padded.data());
}

std::vector<std::int64_t> read_attr_i64(hid_t obj, const char* name, const std::string& context) {
  return read_attr_numbers<std::int64_t>(obj, name, H5T_NATIVE_INT64, context);
}

std::vector<double> read_attr_f64(hid_t obj, const char* name, const std::string& context) {
  return read_attr_numbers<double>(obj, name, H5T_NATIVE_DOUBLE, context);
}

std::vector<std::string> read_attr_strs(hid_t obj, const char* name, const std::string& context) {
  Id attr = open_attr(obj, name, context);
  Id type = check(H5Aget_type(attr), context + ": attribute " + name);
  if (H5Tget_class(type) != H5T_STRING) throw FormatError(context + ": attribute " + name + " is not a string");
  Id space = check(H5Aget_space(attr), context + ": attribute " + name);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0 || n > (1 << 20)) throw FormatError(context + ": attribute " + name + " has a bad size");
  std::vector<std::string> out;
  if (n == 0) return out;
  // Reading one would parse the global heap, which has no checksum; the writer never makes them.
  if (H5Tis_variable_str(type) != 0)
    throw FormatError(context + ": attribute " + name +
                      " is a variable-length string (kept in HDF5's global heap, which has no checksum): not written by "
                      "a metacell 1.1 writer");
  const std::size_t size = H5Tget_size(type);
  if (size == 0 || size * static_cast<std::size_t>(n) > (std::size_t{1} << 24))
    throw FormatError(context + ": attribute " + name + " has a bad size");
  std::vector<char> buf(size * static_cast<std::size_t>(n) + 1, '\0');
  check(H5Aread(attr, type, buf.data()), context + ": cannot read attribute " + name);
  for (hssize_t i = 0; i < n; ++i) {
    const char* p = buf.data() + static_cast<std::size_t>(i) * size;
    out.emplace_back(p, strnlen(p, size));
  }
  return out;
}

std::string read_attr_str(hid_t obj, const char* name, const std::string& context) {
  auto v = read_attr_strs(obj, name, context);
  return v.empty() ? std::string() : v.front();
}

bool has_attr(hid_t obj, const char* name) { return H5Aexists(obj, name) > 0; }

std::vector<hsize_t> shape(hid_t dataset, const std::string& context) {
  Id space = check(H5Dget_space(dataset), context + ": cannot get dataspace");
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0 || rank > 8) throw FormatError(context + ": bad rank");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

void require_stored_sizes(hid_t dataset, hsize_t first, hsize_t count, const std::string& context) {
  Id dcpl(H5Dget_create_plist(dataset));
  if (!dcpl.valid()) return;
  const H5D_layout_t layout = H5Pget_layout(dcpl);
  if (layout != H5D_COMPACT && (layout != H5D_CHUNKED || H5Pget_nfilters(dcpl) != 0)) return;
  Id type = check(H5Dget_type(dataset), context + ": cannot get the datatype");
  const hsize_t type_size = H5Tget_size(type);
  const auto dims = shape(dataset, context);
  if (layout == H5D_COMPACT) {
    hsize_t bytes = type_size;
    for (hsize_t d : dims) bytes *= d;
    if (H5Dget_storage_size(dataset) < bytes)
      throw FormatError(context + ": compact dataset stores fewer bytes than its shape needs (damaged file)");
    return;
  }
  if (dims.empty() || dims.size() > 2 || count == 0) return;
  hsize_t chunk[2] = {1, 1};
  if (H5Pget_chunk(dcpl, static_cast<int>(dims.size()), chunk) != static_cast<int>(dims.size()) || chunk[0] == 0 || chunk[1] == 0)
    throw FormatError(context + ": bad chunk shape (damaged file)");
  const hsize_t cols = dims.size() == 2 ? dims[1] : 1;
  const hsize_t chunk_bytes = chunk[0] * (dims.size() == 2 ? chunk[1] : 1) * type_size;
  const hsize_t last = std::min(first + count, dims[0]);
  for (hsize_t row = first - first % chunk[0]; row < last; row += chunk[0])
    for (hsize_t col = 0; col < cols; col += chunk[1]) {
      hsize_t offset[2] = {row, col};
      unsigned mask = 0;
      haddr_t address = HADDR_UNDEF;
      hsize_t size = 0;
      if (H5Dget_chunk_info_by_coord(dataset, offset, &mask, &address, &size) < 0 || address == HADDR_UNDEF) continue;
      if (size != chunk_bytes)
        throw FormatError(context + ": the chunk at row " + std::to_string(row) + " stores " + std::to_string(size) +
                          " bytes, an unfiltered chunk holds " + std::to_string(chunk_bytes) + " (damaged file)");
    }
}

void read_rows(hid_t dataset, hid_t mem_type, hsize_t first, hsize_t count, void* out, hid_t dxpl,
               const std::string& context) {
  require_stored_sizes(dataset, first, count, context);
  const auto dims = shape(dataset, context);
  if (dims.empty() || dims.size() > 2) throw FormatError(context + ": expected a 1-D or 2-D dataset");
  if (first + count > dims[0])
    throw FormatError(context + ": rows " + std::to_string(first) + ".." + std::to_string(first + count) +
                      " lie past the end (" + std::to_string(dims[0]) + " rows)");
  Id file_space = check(H5Dget_space(dataset), context);
  const hsize_t cols = dims.size() == 2 ? dims[1] : 1;
  hsize_t start[2] = {first, 0};
  hsize_t cnt[2] = {count, cols};
  const int rank = static_cast<int>(dims.size());
  hsize_t mem_dims[2] = {count, cols};
  Id mem_space(H5Screate_simple(rank, mem_dims, nullptr));
  if (count == 0) {
    H5Sselect_none(file_space);
    H5Sselect_none(mem_space);
  } else {
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, cnt, nullptr), context);
  }
  check(H5Dread(dataset, mem_type, mem_space, file_space, dxpl, out), context + ": cannot read (corrupt or truncated data?)");
}

std::string unchecksummed_metadata_problem(const std::filesystem::path& path) {
  static constexpr std::array<unsigned char, 8> kSignature{0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  constexpr std::size_t kVersionByte = 8;
  constexpr int kFirstChecksummedVersion = 2;
  std::array<char, kVersionByte + 1> head{};
  std::ifstream in(path, std::ios::binary);
  if (!in.read(head.data(), head.size())) return "too short for an HDF5 superblock";
  if (std::memcmp(head.data(), kSignature.data(), kSignature.size()) != 0)
    return "no HDF5 superblock at byte 0 (a user block?): not a metacell container";
  const int version = static_cast<unsigned char>(head[kVersionByte]);
  if (version < kFirstChecksummedVersion)
    return "superblock version " + std::to_string(version) +
           ": not a metacell container written with metadata checksums (re-ingest it)";
  return "";
}

std::string join(const std::string& a, const std::string& b) { return a + "/" + b; }

}  // namespace metacell::format::h5
