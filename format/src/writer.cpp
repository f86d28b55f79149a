// ContainerWriter: appends meta-cells as contiguous slices of chunked, compressed datasets.
//
// Only whole chunks are ever written (a tail buffer per dataset holds the rest), so no chunk is
// compressed twice and the file is the same bytes whatever the order of flushes.
#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <limits>

#include "hdf5_util.hpp"
#include "layout.hpp"
#include "metacell/format.hpp"
#include "zstd_filter.h"

namespace metacell::format {
namespace {

using h5::check;
using h5::Id;

template <class T> hid_t mem_type_of();
template <> hid_t mem_type_of<float>() { return H5T_NATIVE_FLOAT; }
template <> hid_t mem_type_of<double>() { return H5T_NATIVE_DOUBLE; }
template <> hid_t mem_type_of<std::int64_t>() { return H5T_NATIVE_INT64; }
template <> hid_t mem_type_of<std::int32_t>() { return H5T_NATIVE_INT32; }
template <> hid_t mem_type_of<std::uint8_t>() { return H5T_NATIVE_UINT8; }

template <class T> hid_t file_type_of();
template <> hid_t file_type_of<float>() { return H5T_IEEE_F32LE; }
template <> hid_t file_type_of<double>() { return H5T_IEEE_F64LE; }
template <> hid_t file_type_of<std::int64_t>() { return H5T_STD_I64LE; }
template <> hid_t file_type_of<std::int32_t>() { return H5T_STD_I32LE; }
template <> hid_t file_type_of<std::uint8_t>() { return H5T_STD_U8LE; }

// Dataset creation properties: chunked, no timestamps (byte-identical reruns), filters per options.
Id chunked_dcpl(hsize_t chunk_rows, hsize_t cols, bool numeric_filters, const WriteOptions& options) {
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  const hsize_t chunk[2] = {std::max<hsize_t>(chunk_rows, 1), cols};
  check(H5Pset_chunk(dcpl, cols > 1 ? 2 : 1, chunk), "cannot set chunking");
  H5Pset_obj_track_times(dcpl, false);
  H5Pset_fill_time(dcpl, H5D_FILL_TIME_NEVER);
  if (!numeric_filters) return dcpl;
  if (options.shuffle && options.compression != Compression::none) H5Pset_shuffle(dcpl);
  switch (options.compression) {
    case Compression::zstd: {
      const unsigned level = static_cast<unsigned>(options.level);
      check(H5Pset_filter(dcpl, METACELL_ZSTD_FILTER_ID, H5Z_FLAG_MANDATORY, 1, &level),
            "cannot add the zstd filter");
      break;  // zstd frames carry their own checksum
    }
    case Compression::deflate:
      H5Pset_deflate(dcpl, static_cast<unsigned>(std::clamp(options.level, 1, 9)));
      H5Pset_fletcher32(dcpl);
      break;
    case Compression::none:
      H5Pset_fletcher32(dcpl);
      break;
  }
  return dcpl;
}

Id group_cpl() {
  Id gcpl(H5Pcreate(H5P_GROUP_CREATE));
  H5Pset_obj_track_times(gcpl, false);
  return gcpl;
}

Id make_group(hid_t file, const std::string& path) {
  Id gcpl = group_cpl();
  return check(H5Gcreate2(file, path.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), "cannot create group " + path);
}

// One extendable dataset that receives rows in order and writes them a whole chunk at a time.
template <class T>
class Appender {
 public:
  Appender() = default;
  Appender(hid_t file, const std::string& path, hsize_t cols, hsize_t chunk_rows, const WriteOptions& options,
           bool compress = true)
      : cols_(cols), chunk_rows_(std::max<hsize_t>(chunk_rows, 1)), path_(path) {
    const hsize_t dims[2] = {0, cols};
    const hsize_t maxdims[2] = {H5S_UNLIMITED, cols};
    const int rank = cols > 1 ? 2 : 1;
    Id space(H5Screate_simple(rank, dims, maxdims));
    Id dcpl = chunked_dcpl(chunk_rows_, cols, compress, options);
    dataset_ = check(H5Dcreate2(file, path.c_str(), file_type_of<T>(), space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                     "cannot create dataset " + path);
  }

  void append(const T* rows, std::size_t n) {
    buffer_.insert(buffer_.end(), rows, rows + n * cols_);
    const std::size_t chunk_values = chunk_rows_ * cols_;
    std::size_t full = buffer_.size() / chunk_values;
    if (full == 0) return;
    write(buffer_.data(), full * chunk_rows_);
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(full * chunk_values));
  }
  void append(const std::vector<T>& values) { append(values.data(), values.size() / cols_); }

  void finish() {
    if (!buffer_.empty()) write(buffer_.data(), buffer_.size() / cols_);
    buffer_.clear();
  }
  hsize_t rows() const { return written_ + buffer_.size() / cols_; }

 private:
  void write(const T* data, hsize_t n) {
    const hsize_t new_dims[2] = {written_ + n, cols_};
    check(H5Dset_extent(dataset_, new_dims), "cannot extend " + path_);
    Id file_space(H5Dget_space(dataset_));
    const hsize_t start[2] = {written_, 0};
    const hsize_t count[2] = {n, cols_};
    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    Id mem_space(H5Screate_simple(cols_ > 1 ? 2 : 1, count, nullptr));
    check(H5Dwrite(dataset_, mem_type_of<T>(), mem_space, file_space, H5P_DEFAULT, data),
          "cannot write " + path_ + " (disk full?)");
    written_ += n;
  }

  Id dataset_;
  hsize_t cols_ = 1;
  hsize_t chunk_rows_ = 1;
  hsize_t written_ = 0;
  std::string path_;
  std::vector<T> buffer_;
};

// A small, fixed-size dataset written in one go (table columns, counts, BBIO blocks).
template <class T>
void write_whole(hid_t file, const std::string& path, const std::vector<T>& values, hsize_t cols,
                 hsize_t chunk_rows, const WriteOptions& options, bool compress) {
  const hsize_t rows = values.size() / cols;
  const hsize_t dims[2] = {rows, cols};
  Id space(H5Screate_simple(cols > 1 ? 2 : 1, dims, nullptr));
  Id dcpl = chunked_dcpl(std::min(std::max<hsize_t>(rows, 1), chunk_rows), cols, compress, options);
  Id ds = check(H5Dcreate2(file, path.c_str(), file_type_of<T>(), space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                "cannot create dataset " + path);
  if (rows) check(H5Dwrite(ds, mem_type_of<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "cannot write " + path);
}

template <class Record>
void write_records(hid_t file, const std::string& path, hid_t type, const std::vector<Record>& records,
                   hsize_t chunk_rows) {
  const hsize_t dims[1] = {records.size()};
  const hsize_t maxdims[1] = {H5S_UNLIMITED};  // lets a block-sized chunk exceed a small tree
  Id space(H5Screate_simple(1, dims, maxdims));
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  const hsize_t chunk[1] = {std::max<hsize_t>(chunk_rows, 1)};
  H5Pset_chunk(dcpl, 1, chunk);
  H5Pset_obj_track_times(dcpl, false);
  H5Pset_fletcher32(dcpl);  // index blocks stay uncompressed: one block = one chunk = known bytes
  Id ds = check(H5Dcreate2(file, path.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                "cannot create dataset " + path);
  if (!records.empty()) check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, records.data()), "cannot write " + path);
}

std::string utc_text(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// SOURCE_DATE_EPOCH (reproducible-builds.org) fixes the time, so identical inputs give identical bytes.
std::string creation_time() {
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
  if (!epoch || !*epoch) return utc_text(std::time(nullptr));
  char* end = nullptr;
  const long long seconds = std::strtoll(epoch, &end, 10);
  if (*end != '\0' || seconds < 0) return utc_text(std::time(nullptr));
  return utc_text(static_cast<std::time_t>(seconds));
}

std::filesystem::path temporary_name(const std::filesystem::path& path) {
  static std::atomic<int> counter{0};
  // Host and pid in the name let a later run remove what a killed one left (spec §7).
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "host");
  auto name = "." + path.filename().string() + ".tmp." + host + "." + std::to_string(getpid()) + "." + std::to_string(counter++);
  return path.parent_path() / name;
}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::zstd: return "zstd";
    case Compression::deflate: return "deflate";
    case Compression::none: return "none";
  }
  return "none";
}

// Rounds to the stored precision, so table ranges and bounds describe exactly what is on disk.
double stored(double v, Precision p) { return p == Precision::float32 ? static_cast<double>(static_cast<float>(v)) : v; }

// A failure deep inside a dataset write knows the dataset, not the file: the message names it.
[[noreturn]] void rethrow_naming(const std::filesystem::path& file, const FormatError& error) {
  const std::string what = error.what();
  if (what.rfind(file.string(), 0) == 0) throw error;
  throw FormatError(file.string() + ": " + what);
}

}  // namespace

struct ContainerWriter::Impl {
  std::filesystem::path path;
  std::filesystem::path temp;
  Schema schema;
  WriteOptions options;
  Id file;
  bool finished = false;

  Appender<float> points32;
  Appender<double> points64;
  Appender<std::int64_t> global_ids;
  std::vector<Appender<float>> fields32;
  std::vector<Appender<double>> fields64;
  Appender<std::int64_t> connectivity;
  Appender<std::int64_t> offsets;
  Appender<std::uint8_t> types;
  Appender<std::int32_t> metacell_ids;
  Appender<std::uint8_t> boundary;

  std::vector<MetaCellRecord> table;
  std::vector<std::optional<BBIOTree>> indexes;
  std::int64_t points = 0;
  std::int64_t cells = 0;

  void create() {
    h5::quiet_errors();
    register_zstd_filter();
    Id fcpl(H5Pcreate(H5P_FILE_CREATE));
    // The root group's version-2 object header would otherwise store its creation times.
    H5Pset_obj_track_times(fcpl, false);
    Id fapl(H5Pcreate(H5P_FILE_ACCESS));
    // The 1.10 file format exactly: superblock 3, object headers 2 and the new chunk indexes, all
    // with metadata checksums, so damaged metadata is refused before HDF5 parses it (spec §2).
    check(H5Pset_libver_bounds(fapl, H5F_LIBVER_V110, H5F_LIBVER_V110), path.string() + ": cannot select the HDF5 1.10 file format");
    file = check(H5Fcreate(temp.c_str(), H5F_ACC_EXCL, fcpl, fapl), path.string() + ": cannot create " + temp.string());
    make_group(file, layout::kVtk);
    make_group(file, layout::kPointData);
    make_group(file, layout::kCellData);
    make_group(file, layout::kRoot);
    make_group(file, layout::kTable);
    make_group(file, layout::kFields);
    make_group(file, layout::kProvenance);

    const hsize_t cp = static_cast<hsize_t>(schema.chunk_points);
    const hsize_t cc = static_cast<hsize_t>(schema.chunk_cells);
    if (schema.point_precision == Precision::float32)
      points32 = Appender<float>(file, layout::kPoints, 3, cp, options);
    else
      points64 = Appender<double>(file, layout::kPoints, 3, cp, options);
    global_ids = Appender<std::int64_t>(file, layout::kGlobalPointId, 1, cp, options);
    fields32.resize(schema.fields.size());
    fields64.resize(schema.fields.size());
    for (std::size_t f = 0; f < schema.fields.size(); ++f) {
      const auto& fs = schema.fields[f];
      if (fs.name.empty() || fs.name.find('/') != std::string::npos || fs.name == "GlobalPointId")
        throw FormatError(path.string() + ": field name '" + fs.name + "' is not allowed");
      make_group(file, layout::field_group(fs.name));
      if (fs.precision == Precision::float32)
        fields32[f] = Appender<float>(file, layout::point_field(fs.name), 1, cp, options);
      else
        fields64[f] = Appender<double>(file, layout::point_field(fs.name), 1, cp, options);
    }
    connectivity = Appender<std::int64_t>(file, layout::kConnectivity, 1, 4 * cc, options);
    offsets = Appender<std::int64_t>(file, layout::kOffsets, 1, cc, options);
    types = Appender<std::uint8_t>(file, layout::kTypes, 1, cc, options);
    metacell_ids = Appender<std::int32_t>(file, layout::kMetaCellIdCells, 1, cc, options);
    boundary = Appender<std::uint8_t>(file, layout::kBoundaryFaces, 1, cc, options);
    indexes.resize(schema.fields.size());
  }

  void validate(const MetaCell& m) const {
    const std::string where = path.string() + ": meta-cell " + std::to_string(table.size());
    const std::size_t np = m.points.size();
    if (np == 0 || m.cells.empty()) throw FormatError(where + " is empty");
    if (m.global_ids.size() != np) throw FormatError(where + ": global_ids size differs from points");
    if (m.boundary_faces.size() != m.cells.size()) throw FormatError(where + ": boundary_faces size differs from cells");
    if (m.fields.size() != schema.fields.size()) throw FormatError(where + ": wrong number of fields");
    for (const auto& f : m.fields)
      if (f.size() != np) throw FormatError(where + ": a field has the wrong length");
    for (std::size_t i = 1; i < np; ++i)
      if (m.global_ids[i] <= m.global_ids[i - 1]) throw FormatError(where + ": global ids not strictly increasing");
    for (const auto& c : m.cells)
      for (auto v : c)
        if (v < 0 || static_cast<std::size_t>(v) >= np) throw FormatError(where + ": cell index out of range");
    for (const auto& p : m.points)
      for (double x : p)
        if (!std::isfinite(x)) throw FormatError(where + ": non-finite coordinate");
  }
};

ContainerWriter::ContainerWriter(std::filesystem::path path, Schema schema, WriteOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = std::move(path);
  impl_->schema = std::move(schema);
  impl_->options = options;
  if (!impl_->options.overwrite && std::filesystem::exists(impl_->path))
    throw FormatError(impl_->path.string() + ": exists already (use --force to replace it)");
  impl_->temp = temporary_name(impl_->path);
  try {
    impl_->create();
  } catch (...) {
    impl_->file = Id();
    std::error_code ec;
    std::filesystem::remove(impl_->temp, ec);
    throw;
  }
}

ContainerWriter::~ContainerWriter() {
  if (!impl_ || impl_->finished) return;
  impl_->file = Id();  // closes every dataset's file reference
  std::error_code ec;
  std::filesystem::remove(impl_->temp, ec);
}

const std::vector<MetaCellRecord>& ContainerWriter::table() const { return impl_->table; }

std::int64_t ContainerWriter::append(const MetaCell& m) try {
  Impl& w = *impl_;
  w.validate(m);
  const auto id = static_cast<std::int64_t>(w.table.size());
  if (id >= std::numeric_limits<std::int32_t>::max()) throw FormatError(w.path.string() + ": too many meta-cells");
  MetaCellRecord rec;
  rec.point_offset = w.points;
  rec.point_count = static_cast<std::int64_t>(m.points.size());
  rec.cell_offset = w.cells;
  rec.cell_count = static_cast<std::int64_t>(m.cells.size());

  const Precision pp = w.schema.point_precision;
  rec.bounds.min = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity()};
  rec.bounds.max = {-rec.bounds.min[0], -rec.bounds.min[1], -rec.bounds.min[2]};
  for (const auto& p : m.points)
    for (int a = 0; a < 3; ++a) {
      const double v = stored(p[a], pp);
      rec.bounds.min[a] = std::min(rec.bounds.min[a], v);
      rec.bounds.max[a] = std::max(rec.bounds.max[a], v);
    }
  if (pp == Precision::float32) {
    std::vector<float> flat;
    flat.reserve(m.points.size() * 3);
    for (const auto& p : m.points)
      for (double x : p) flat.push_back(static_cast<float>(x));
    w.points32.append(flat);
  } else {
    std::vector<double> flat;
    flat.reserve(m.points.size() * 3);
    for (const auto& p : m.points) flat.insert(flat.end(), p.begin(), p.end());
    w.points64.append(flat);
  }
  w.global_ids.append(m.global_ids);

  for (std::size_t f = 0; f < w.schema.fields.size(); ++f) {
    const Precision fp = w.schema.fields[f].precision;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (double v : m.fields[f]) {
      const double s = stored(v, fp);
      if (std::isnan(s)) throw FormatError(w.path.string() + ": NaN in field " + w.schema.fields[f].name);
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    rec.field_min.push_back(lo);
    rec.field_max.push_back(hi);
    if (fp == Precision::float32) {
      std::vector<float> vals(m.fields[f].begin(), m.fields[f].end());
      w.fields32[f].append(vals);
    } else {
      w.fields64[f].append(m.fields[f]);
    }
  }

  std::vector<std::int64_t> conn;
  conn.reserve(m.cells.size() * 4);
  for (const auto& c : m.cells)
    for (auto v : c) conn.push_back(rec.point_offset + v);
  w.connectivity.append(conn);
  std::vector<std::int64_t> offs(m.cells.size());
  for (std::size_t i = 0; i < offs.size(); ++i) offs[i] = 4 * (rec.cell_offset + static_cast<std::int64_t>(i));
  w.offsets.append(offs);
  w.types.append(std::vector<std::uint8_t>(m.cells.size(), layout::kVtkTetra));
  w.metacell_ids.append(std::vector<std::int32_t>(m.cells.size(), static_cast<std::int32_t>(id)));
  w.boundary.append(m.boundary_faces);

  w.points += rec.point_count;
  w.cells += rec.cell_count;
  w.table.push_back(std::move(rec));
  return id;
} catch (const FormatError& e) {
  rethrow_naming(impl_->path, e);
}

void ContainerWriter::set_index(std::size_t field, BBIOTree tree) {
  if (field >= impl_->indexes.size()) throw FormatError("set_index: no field " + std::to_string(field));
  impl_->indexes[field] = std::move(tree);
}

void ContainerWriter::finish(const Provenance& provenance, std::int64_t distinct_points) try {
  Impl& w = *impl_;
  const std::string where = w.path.string();
  if (w.table.empty()) throw FormatError(where + ": no meta-cells to write (empty mesh)");
  for (std::size_t f = 0; f < w.indexes.size(); ++f)
    if (!w.indexes[f]) throw FormatError(where + ": no BBIO tree given for field " + w.schema.fields[f].name);

  const std::int64_t end_offset = 4 * w.cells;
  w.offsets.append(&end_offset, 1);
  if (w.schema.point_precision == Precision::float32) w.points32.finish(); else w.points64.finish();
  w.global_ids.finish();
  for (std::size_t f = 0; f < w.schema.fields.size(); ++f) {
    if (w.schema.fields[f].precision == Precision::float32) w.fields32[f].finish(); else w.fields64[f].finish();
  }
  w.connectivity.finish();
  w.offsets.finish();
  w.types.finish();
  w.metacell_ids.finish();
  w.boundary.finish();

  const WriteOptions& opt = w.options;
  const hid_t file = w.file;
  // VTKHDF 1.0 header: one partition.
  write_whole<std::int64_t>(file, layout::kNumberOfPoints, {w.points}, 1, 1, opt, false);
  write_whole<std::int64_t>(file, layout::kNumberOfCells, {w.cells}, 1, 1, opt, false);
  write_whole<std::int64_t>(file, layout::kNumberOfConnectivityIds, {4 * w.cells}, 1, 1, opt, false);
  {
    Id vtk = check(H5Gopen2(file, layout::kVtk.c_str(), H5P_DEFAULT), where);
    h5::write_attr_i64(vtk, "Version", {1, 0});
    h5::write_attr_fixed_str(vtk, "Type", "UnstructuredGrid", 16);
  }

  // Meta-cell table.
  const std::size_t m = w.table.size();
  const hsize_t table_chunk = 4096;
  std::vector<std::int64_t> po(m), pc(m), co(m), cc(m);
  std::vector<double> bmin(3 * m), bmax(3 * m);
  Bounds all{{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
              std::numeric_limits<double>::infinity()},
             {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
              -std::numeric_limits<double>::infinity()}};
  for (std::size_t i = 0; i < m; ++i) {
    const auto& r = w.table[i];
    po[i] = r.point_offset; pc[i] = r.point_count; co[i] = r.cell_offset; cc[i] = r.cell_count;
    for (int a = 0; a < 3; ++a) {
      bmin[3 * i + a] = r.bounds.min[a];
      bmax[3 * i + a] = r.bounds.max[a];
      all.min[a] = std::min(all.min[a], r.bounds.min[a]);
      all.max[a] = std::max(all.max[a], r.bounds.max[a]);
    }
  }
  write_whole(file, layout::kTable + "/PointOffset", po, 1, table_chunk, opt, true);
  write_whole(file, layout::kTable + "/PointCount", pc, 1, table_chunk, opt, true);
  write_whole(file, layout::kTable + "/CellOffset", co, 1, table_chunk, opt, true);
  write_whole(file, layout::kTable + "/CellCount", cc, 1, table_chunk, opt, true);
  write_whole(file, layout::kTable + "/BoundsMin", bmin, 3, table_chunk, opt, true);
  write_whole(file, layout::kTable + "/BoundsMax", bmax, 3, table_chunk, opt, true);

  // Per field: range column, BBIO tree, attributes.
  std::vector<std::string> names;
  for (std::size_t f = 0; f < w.schema.fields.size(); ++f) {
    const auto& fs = w.schema.fields[f];
    names.push_back(fs.name);
    std::vector<double> range(2 * m);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < m; ++i) {
      range[2 * i] = w.table[i].field_min[f];
      range[2 * i + 1] = w.table[i].field_max[f];
      lo = std::min(lo, range[2 * i]);
      hi = std::max(hi, range[2 * i + 1]);
    }
    const std::string g = layout::field_group(fs.name);
    write_whole(file, g + "/Range", range, 2, table_chunk, opt, true);
    const BBIOTree& tree = *w.indexes[f];
    Id nt = layout::bbio_node_type();
    Id et = layout::bbio_entry_type();
    write_records(file, g + "/BBIONodes", nt, tree.nodes, static_cast<hsize_t>(tree.nodes_per_block));
    write_records(file, g + "/BBIOEntries", et, tree.entries, static_cast<hsize_t>(tree.entries_per_block));
    Id grp = check(H5Gopen2(file, g.c_str(), H5P_DEFAULT), where);
    h5::write_attr_str(grp, "Units", fs.units);
    h5::write_attr_str(grp, "Precision", fs.precision == Precision::float32 ? "float32" : "float64");
    h5::write_attr_f64(grp, "Min", {lo});
    h5::write_attr_f64(grp, "Max", {hi});
    h5::write_attr_i64(grp, "NodesPerBlock", {tree.nodes_per_block});
    h5::write_attr_i64(grp, "EntriesPerBlock", {tree.entries_per_block});
  }

  {
    Id root = check(H5Gopen2(file, layout::kRoot.c_str(), H5P_DEFAULT), where);
    h5::write_attr_i64(root, "FormatVersion", {kVersionMajor, kVersionMinor});
    h5::write_attr_i64(root, "NumberOfMetaCells", {static_cast<std::int64_t>(m)});
    h5::write_attr_i64(root, "NumberOfStoredPoints", {w.points});
    h5::write_attr_i64(root, "NumberOfDistinctPoints", {distinct_points});
    h5::write_attr_i64(root, "NumberOfCells", {w.cells});
    h5::write_attr_f64(root, "Bounds", {all.min[0], all.max[0], all.min[1], all.max[1], all.min[2], all.max[2]});
    h5::write_attr_strs(root, "FieldNames", names.empty() ? std::vector<std::string>{} : names);
    h5::write_attr_str(root, "PointPrecision", w.schema.point_precision == Precision::float32 ? "float32" : "float64");
    h5::write_attr_str(root, "Compression", compression_name(opt.compression));
    h5::write_attr_i64(root, "CompressionLevel", {opt.compression == Compression::none ? 0 : opt.level});
  }
  {
    Id prov = check(H5Gopen2(file, layout::kProvenance.c_str(), H5P_DEFAULT), where);
    h5::write_attr_strs(prov, "Sources", provenance.sources);
    h5::write_attr_str(prov, "Converter", provenance.converter);
    h5::write_attr_str(prov, "Options", provenance.options);
    h5::write_attr_str(prov, "ToolVersion", provenance.tool_version);
    h5::write_attr_fixed_str(prov, "CreationTime",
                             provenance.creation_time.empty() ? creation_time() : provenance.creation_time, 32);
  }

  check(H5Fflush(file, H5F_SCOPE_GLOBAL), where + ": cannot flush (disk full?)");
  w.fields32.clear();
  w.fields64.clear();
  w.points32 = {}; w.points64 = {}; w.global_ids = {}; w.connectivity = {}; w.offsets = {};
  w.types = {}; w.metacell_ids = {}; w.boundary = {};
  if (H5Fclose(w.file.release()) < 0)
    throw FormatError(where + ": cannot close the temporary file (disk full?)" + h5::system_error_suffix());
  // Publish atomically; without overwrite, never replace a file that appeared meanwhile.
  int rc = 0;
  if (opt.overwrite) {
    rc = ::rename(w.temp.c_str(), w.path.c_str());
  } else {
    rc = ::renameat2(AT_FDCWD, w.temp.c_str(), AT_FDCWD, w.path.c_str(), RENAME_NOREPLACE);
  }
  if (rc != 0) throw FormatError(where + ": cannot move the finished file into place: " + std::strerror(errno));
  w.finished = true;
} catch (const FormatError& e) {
  rethrow_naming(impl_->path, e);
}

}  // namespace metacell::format
