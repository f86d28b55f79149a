// Thin RAII and helpers over the HDF5 C API, shared by the writer, the reader and verify.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "metacell/format.hpp"

namespace metacell::format::h5 {

// Owns one HDF5 identifier and closes it with the right H5?close.
class Id {
 public:
  Id() = default;
  explicit Id(hid_t id) : id_(id) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  Id(Id&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)) {}
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  ~Id() { reset(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }
  hid_t release() { return std::exchange(id_, H5I_INVALID_HID); }
  void reset();

 private:
  hid_t id_ = H5I_INVALID_HID;
};

// Silences HDF5's own error printing for the life of the process: errors become FormatError.
void quiet_errors();

// Throws FormatError("<context>: <what>") when id < 0; returns the owned id otherwise.
Id check(hid_t id, const std::string& context);
void check(herr_t status, const std::string& context);
// ": <strerror text>" of the system call behind the current HDF5 error (a full disk), or "".
std::string system_error_suffix();

bool exists(hid_t loc, const std::string& path);  // every intermediate group must exist too

// Attributes (scalars and small arrays).
void write_attr_i64(hid_t obj, const char* name, const std::vector<std::int64_t>& values);
void write_attr_f64(hid_t obj, const char* name, const std::vector<double>& values);
void write_attr_str(hid_t obj, const char* name, const std::string& value);  // fixed-length UTF-8, null-padded
void write_attr_strs(hid_t obj, const char* name, const std::vector<std::string>& values);
void write_attr_fixed_str(hid_t obj, const char* name, const std::string& value, std::size_t size);
std::vector<std::int64_t> read_attr_i64(hid_t obj, const char* name, const std::string& context);
std::vector<double> read_attr_f64(hid_t obj, const char* name, const std::string& context);
std::string read_attr_str(hid_t obj, const char* name, const std::string& context);  // any string kind
std::vector<std::string> read_attr_strs(hid_t obj, const char* name, const std::string& context);
bool has_attr(hid_t obj, const char* name);

// Dataset shape (all dimensions).
std::vector<hsize_t> shape(hid_t dataset, const std::string& context);

// HDF5 1.10.8 trusts the stored sizes of compact data and of unfiltered chunks: in a damaged file
// where they hold fewer bytes than the shape (chunk) needs, H5Dread copies past the end of its own
// buffer. Checked here, for the chunks rows [first, first+count) touch, before reading.
void require_stored_sizes(hid_t dataset, hsize_t first, hsize_t count, const std::string& context);

// Containers are written with HDF5's 1.10 file format (superblock 3, object headers 2, extensible
// and fixed array chunk indexes), whose metadata all carry checksums, so HDF5 refuses a damaged
// header before parsing it. Older files have no checksums and HDF5 1.10.8 can crash on their damaged
// metadata, so they are refused before H5Fopen: from the file's first bytes, the HDF5 signature at
// byte 0 and the superblock version at byte 8. Returns what is wrong ("" when the file may be opened).
std::string unchecksummed_metadata_problem(const std::filesystem::path& path);

// Reads rows [first, first+count) of a 1-D or 2-D dataset (all columns) converted to mem_type.
// An empty selection (count = 0) still takes part in a collective transfer.
void read_rows(hid_t dataset, hid_t mem_type, hsize_t first, hsize_t count, void* out, hid_t dxpl,
               const std::string& context);

std::string join(const std::string& a, const std::string& b);

}  // namespace metacell::format::h5
