// ContainerReader: opens read-only, reads the table once, one meta-cell = one hyperslab per dataset.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "bbio_walk.hpp"
#include "chunk_read.hpp"
#include "hdf5_util.hpp"
#include "layout.hpp"
#include "metacell/format.hpp"

namespace metacell::format {
namespace {

using h5::check;
using h5::Id;

Precision precision_of(hid_t dataset) {
  Id type(H5Dget_type(dataset));
  return H5Tget_size(type) == 4 ? Precision::float32 : Precision::float64;
}

Provenance read_provenance(hid_t file, const std::string& where) {
  Provenance p;
  if (!h5::exists(file, layout::kProvenance)) return p;
  Id g = check(H5Gopen2(file, layout::kProvenance.c_str(), H5P_DEFAULT), where);
  if (h5::has_attr(g, "Sources")) p.sources = h5::read_attr_strs(g, "Sources", where);
  if (h5::has_attr(g, "Converter")) p.converter = h5::read_attr_str(g, "Converter", where);
  if (h5::has_attr(g, "Options")) p.options = h5::read_attr_str(g, "Options", where);
  if (h5::has_attr(g, "ToolVersion")) p.tool_version = h5::read_attr_str(g, "ToolVersion", where);
  if (h5::has_attr(g, "CreationTime")) p.creation_time = h5::read_attr_str(g, "CreationTime", where);
  return p;
}

template <class T>
std::vector<T> read_column(hid_t file, const std::string& path, hid_t mem_type, std::size_t rows, std::size_t cols,
                           const std::string& where) {
  const std::string ctx = where + ": " + path;
  if (!h5::exists(file, path)) throw FormatError(ctx + " is missing");
  Id ds = check(H5Dopen2(file, path.c_str(), H5P_DEFAULT), ctx + ": cannot open");
  const auto dims = h5::shape(ds, ctx);
  const bool ok = cols == 1 ? dims.size() == 1 && dims[0] == rows
                            : dims.size() == 2 && dims[0] == rows && dims[1] == cols;
  if (!ok) throw FormatError(ctx + ": shape does not match NumberOfMetaCells");
  std::vector<T> v(rows * cols);
  h5::read_rows(ds, mem_type, 0, rows, v.data(), H5P_DEFAULT, ctx);
  return v;
}

// Rows [first, first + count) of a dataset with `cols` columns (1 = a 1-D dataset), checked before
// anything is allocated for them: h5::read_rows sizes its memory space from the file's own shape, so
// a damaged shape (an extra column, a row count past the end) must never meet a smaller buffer.
void require_rows(hid_t dataset, hsize_t first, hsize_t count, hsize_t cols, const std::string& ctx) {
  const auto dims = h5::shape(dataset, ctx);
  const hsize_t file_cols = dims.size() == 2 ? dims[1] : 1;
  if (dims.empty() || dims.size() > 2 || file_cols != cols)
    throw FormatError(ctx + ": expected " + (cols == 1 ? std::string("a 1-D dataset") : std::to_string(cols) + " columns") +
                      ", the file's shape differs");
  if (first > dims[0] || count > dims[0] - first)
    throw FormatError(ctx + ": rows " + std::to_string(first) + " + " + std::to_string(count) + " lie past the end (" +
                      std::to_string(dims[0]) + " rows)");
}

}  // namespace

struct ContainerReader::Impl {
  std::filesystem::path path;
  std::string where;
  OpenOptions options;
  Id file;
  Id dxpl;
  ContainerInfo info;
  std::vector<MetaCellRecord> table;
  ReadStats stats;

  // Datasets kept open for the reader's life.
  Id points, global_ids, connectivity, boundary;
  std::vector<Id> fields;
  std::vector<Id> bbio_nodes, bbio_entries;
  std::vector<std::int64_t> nodes_per_block, entries_per_block, node_count, entry_count;
  std::map<hid_t, std::vector<std::int64_t>> chunk_bytes;  // stored bytes per chunk, lazily
  std::map<hid_t, std::unique_ptr<detail::DirectChunkReader>> direct;  // per dataset, lazily

  // Independent and serial reads of shuffle + zstd data decode chunks themselves (chunk_read.hpp).
  template <class T>
  bool read_direct(hid_t dataset, hsize_t first, hsize_t count, std::vector<T>& out, const std::string& context) {
    if (options.io == IoMode::collective || count == 0) return false;
    auto& reader = direct[dataset];
    if (!reader) reader = std::make_unique<detail::DirectChunkReader>(dataset);
    return reader->usable() && reader->read(dxpl, first, count, out.data(), context);
  }

  template <class T>
  T first_value(const std::vector<T>& values, const std::string& what) const {
    if (values.empty()) throw FormatError(where + ": " + what + " holds no value");
    return values.front();
  }

  // Every table row must name slices inside the datasets, so that reading a meta-cell never
  // allocates for rows the file does not have (a damaged count of 10^12 is refused here).
  void check_table() const {
    const auto rows = [&](hid_t ds, const std::string& name) { return first_value(h5::shape(ds, where + ": " + name), name + " shape"); };
    const hsize_t points_rows = rows(points, layout::kPoints);
    const hsize_t cell_rows = std::min(rows(boundary, layout::kBoundaryFaces), rows(connectivity, layout::kConnectivity) / 4);
    for (std::size_t i = 0; i < table.size(); ++i) {
      const MetaCellRecord& r = table[i];
      const bool ok = r.point_offset >= 0 && r.point_count >= 0 && r.cell_offset >= 0 && r.cell_count >= 0 &&
                      static_cast<hsize_t>(r.point_count) <= points_rows &&
                      static_cast<hsize_t>(r.point_offset) <= points_rows - static_cast<hsize_t>(r.point_count) &&
                      static_cast<hsize_t>(r.cell_count) <= cell_rows &&
                      static_cast<hsize_t>(r.cell_offset) <= cell_rows - static_cast<hsize_t>(r.cell_count);
      if (!ok)
        throw FormatError(where + ": " + layout::kTable + ": meta-cell " + std::to_string(i) + " (points " +
                          std::to_string(r.point_offset) + " + " + std::to_string(r.point_count) + ", cells " +
                          std::to_string(r.cell_offset) + " + " + std::to_string(r.cell_count) +
                          ") lies outside the datasets (" + std::to_string(points_rows) + " points, " +
                          std::to_string(cell_rows) + " cells)");
    }
  }

  Id open_dataset(const std::string& p) {
    if (!h5::exists(file, p)) throw FormatError(where + ": " + p + " is missing");
    return check(H5Dopen2(file, p.c_str(), H5P_DEFAULT), where + ": cannot open " + p);
  }

  void open() {
    h5::quiet_errors();
    register_zstd_filter();
    where = path.string();
    if (!std::filesystem::exists(path)) throw FormatError(where + ": no such file");
    if (H5Fis_hdf5(path.c_str()) <= 0) throw FormatError(where + ": not an HDF5 file");
    if (const std::string problem = h5::unchecksummed_metadata_problem(path); !problem.empty())
      throw FormatError(where + ": " + problem);
    Id fapl(H5Pcreate(H5P_FILE_ACCESS));
    dxpl = Id(H5Pcreate(H5P_DATASET_XFER));
    if (options.io != IoMode::serial) {
      check(H5Pset_fapl_mpio(fapl, options.comm, MPI_INFO_NULL), where + ": cannot set up MPI-IO");
      check(H5Pset_dxpl_mpio(dxpl, options.io == IoMode::collective ? H5FD_MPIO_COLLECTIVE : H5FD_MPIO_INDEPENDENT),
            where + ": cannot set the MPI-IO transfer mode");
    }
    file = check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl), where + ": cannot open (damaged HDF5 file?)");
    if (!h5::exists(file, layout::kRoot)) throw FormatError(where + ": not a metacell container (no /MetaCell group)");
    Id root = check(H5Gopen2(file, layout::kRoot.c_str(), H5P_DEFAULT), where + ": /MetaCell");
    const auto version = h5::read_attr_i64(root, "FormatVersion", where + ": /MetaCell");
    if (version.size() != 2) throw FormatError(where + ": /MetaCell FormatVersion must hold two integers");
    info.version = {static_cast<int>(version[0]), static_cast<int>(version[1])};
    if (version[0] != kVersionMajor)
      throw FormatError(where + ": container format version " + std::to_string(version[0]) + "." +
                        std::to_string(version[1]) + " is not supported (this reader reads " +
                        std::to_string(kVersionMajor) + ".x)");
    auto scalar = [&](const char* name) {
      auto v = h5::read_attr_i64(root, name, where + ": /MetaCell");
      if (v.size() != 1 || v[0] < 0) throw FormatError(where + ": /MetaCell attribute " + name + " is invalid");
      return v[0];
    };
    info.metacells = scalar("NumberOfMetaCells");
    info.stored_points = scalar("NumberOfStoredPoints");
    info.distinct_points = scalar("NumberOfDistinctPoints");
    info.cells = scalar("NumberOfCells");
    const auto b = h5::read_attr_f64(root, "Bounds", where + ": /MetaCell");
    if (b.size() != 6) throw FormatError(where + ": /MetaCell Bounds must hold six numbers");
    info.bounds = {{b[0], b[2], b[4]}, {b[1], b[3], b[5]}};
    info.compression = h5::read_attr_str(root, "Compression", where + ": /MetaCell");
    const auto names = h5::read_attr_strs(root, "FieldNames", where + ": /MetaCell");
    info.provenance = read_provenance(file, where);

    points = open_dataset(layout::kPoints);
    info.point_precision = precision_of(points);
    global_ids = open_dataset(layout::kGlobalPointId);
    connectivity = open_dataset(layout::kConnectivity);
    boundary = open_dataset(layout::kBoundaryFaces);
    for (const auto& name : names) {
      FieldInfo fi;
      fi.name = name;
      fields.push_back(open_dataset(layout::point_field(name)));
      fi.precision = precision_of(fields.back());
      const std::string g = layout::field_group(name);
      Id grp = check(H5Gopen2(file, g.c_str(), H5P_DEFAULT), where + ": " + g + " is missing");
      fi.units = h5::read_attr_str(grp, "Units", where + ": " + g);
      fi.min = first_value(h5::read_attr_f64(grp, "Min", where + ": " + g), g + " Min");
      fi.max = first_value(h5::read_attr_f64(grp, "Max", where + ": " + g), g + " Max");
      nodes_per_block.push_back(first_value(h5::read_attr_i64(grp, "NodesPerBlock", where + ": " + g), g + " NodesPerBlock"));
      entries_per_block.push_back(first_value(h5::read_attr_i64(grp, "EntriesPerBlock", where + ": " + g), g + " EntriesPerBlock"));
      if (nodes_per_block.back() < 1 || entries_per_block.back() < 1)
        throw FormatError(where + ": " + g + " block sizes must be positive");
      bbio_nodes.push_back(open_dataset(g + "/BBIONodes"));
      bbio_entries.push_back(open_dataset(g + "/BBIOEntries"));
      node_count.push_back(static_cast<std::int64_t>(first_value(h5::shape(bbio_nodes.back(), g), g + "/BBIONodes shape")));
      entry_count.push_back(static_cast<std::int64_t>(first_value(h5::shape(bbio_entries.back(), g), g + "/BBIOEntries shape")));
      info.fields.push_back(std::move(fi));
    }
    read_table();
    check_table();
  }

  void read_table() {
    const auto m = static_cast<std::size_t>(info.metacells);
    const std::string t = layout::kTable;
    auto po = read_column<std::int64_t>(file, t + "/PointOffset", H5T_NATIVE_INT64, m, 1, where);
    auto pc = read_column<std::int64_t>(file, t + "/PointCount", H5T_NATIVE_INT64, m, 1, where);
    auto co = read_column<std::int64_t>(file, t + "/CellOffset", H5T_NATIVE_INT64, m, 1, where);
    auto cc = read_column<std::int64_t>(file, t + "/CellCount", H5T_NATIVE_INT64, m, 1, where);
    auto bmin = read_column<double>(file, t + "/BoundsMin", H5T_NATIVE_DOUBLE, m, 3, where);
    auto bmax = read_column<double>(file, t + "/BoundsMax", H5T_NATIVE_DOUBLE, m, 3, where);
    std::vector<std::vector<double>> ranges;
    for (const auto& f : info.fields)
      ranges.push_back(read_column<double>(file, layout::field_group(f.name) + "/Range", H5T_NATIVE_DOUBLE, m, 2, where));
    table.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
      auto& r = table[i];
      r.point_offset = po[i]; r.point_count = pc[i]; r.cell_offset = co[i]; r.cell_count = cc[i];
      for (int a = 0; a < 3; ++a) {
        r.bounds.min[a] = bmin[3 * i + a];
        r.bounds.max[a] = bmax[3 * i + a];
      }
      for (const auto& range : ranges) {
        r.field_min.push_back(range[2 * i]);
        r.field_max.push_back(range[2 * i + 1]);
      }
    }
  }

  // Stored (compressed) bytes of the chunks that rows [first, first+count) of a dataset touch.
  std::int64_t stored_bytes(hid_t dataset, hsize_t first, hsize_t count) {
    if (count == 0) return 0;
    auto& sizes = chunk_bytes[dataset];
    Id dcpl(H5Dget_create_plist(dataset));
    hsize_t chunk[2] = {1, 1};
    if (H5Pget_layout(dcpl) != H5D_CHUNKED) return 0;
    H5Pget_chunk(dcpl, 2, chunk);
    const auto dims = h5::shape(dataset, where);
    const hsize_t nchunks = (dims[0] + chunk[0] - 1) / chunk[0];
    if (sizes.empty()) sizes.assign(nchunks, -1);
    std::int64_t total = 0;
    for (hsize_t c = first / chunk[0]; c <= (first + count - 1) / chunk[0] && c < nchunks; ++c) {
      if (sizes[c] < 0) {
        hsize_t offset[2] = {c * chunk[0], 0};
        unsigned mask = 0;
        haddr_t addr = 0;
        hsize_t size = 0;
        sizes[c] = H5Dget_chunk_info_by_coord(dataset, offset, &mask, &addr, &size) < 0 ? 0
                                                                                          : static_cast<std::int64_t>(size);
      }
      total += sizes[c];
    }
    return total;
  }

  template <class T>
  void read_slice(hid_t dataset, hid_t mem_type, hsize_t first, hsize_t count, hsize_t cols, std::vector<T>& out,
                  const std::string& name, bool selected) {
    require_rows(dataset, first, selected ? count : 0, cols, where + ": " + name);
    out.resize(static_cast<std::size_t>(selected ? count * cols : 0));
    if (!(selected && read_direct(dataset, first, count, out, where + ": " + name)))
      h5::read_rows(dataset, mem_type, first, selected ? count : 0, out.data(), dxpl, where + ": " + name);
    if (!selected) return;
    Id type(H5Dget_type(dataset));
    stats.bytes_read += static_cast<std::int64_t>(count * cols * H5Tget_size(type));
    stats.compressed_bytes_read += stored_bytes(dataset, first, count);
  }
};

ContainerReader::ContainerReader(const std::filesystem::path& path, OpenOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->options = options;
  impl_->open();
}

ContainerReader::~ContainerReader() = default;
ContainerReader::ContainerReader(ContainerReader&&) noexcept = default;
ContainerReader& ContainerReader::operator=(ContainerReader&&) noexcept = default;

const ContainerInfo& ContainerReader::info() const { return impl_->info; }
const std::vector<MetaCellRecord>& ContainerReader::table() const { return impl_->table; }
const ReadStats& ContainerReader::stats() const { return impl_->stats; }
const std::filesystem::path& ContainerReader::path() const { return impl_->path; }

std::size_t ContainerReader::field_index(const std::string& name) const {
  const auto& fs = impl_->info.fields;
  for (std::size_t i = 0; i < fs.size(); ++i)
    if (fs[i].name == name) return i;
  std::string choices;
  for (const auto& f : fs) choices += (choices.empty() ? "" : ", ") + f.name;
  throw FormatError(impl_->where + ": no point field '" + name + "' (fields: " + (choices.empty() ? "none" : choices) + ")");
}

MetaCell ContainerReader::read_metacell(std::optional<std::int64_t> id, const FieldSelection& selection) {
  Impl& r = *impl_;
  const bool selected = id.has_value();
  MetaCellRecord rec;
  if (selected) {
    if (*id < 0 || *id >= r.info.metacells)
      throw FormatError(r.where + ": meta-cell " + std::to_string(*id) + " does not exist (" +
                        std::to_string(r.info.metacells) + " meta-cells)");
    rec = r.table[static_cast<std::size_t>(*id)];
  }
  const auto po = static_cast<hsize_t>(rec.point_offset), pc = static_cast<hsize_t>(rec.point_count);
  const auto co = static_cast<hsize_t>(rec.cell_offset), cc = static_cast<hsize_t>(rec.cell_count);
  const std::string tag = selected ? " (meta-cell " + std::to_string(*id) + ")" : "";

  MetaCell m;
  std::vector<double> xyz;
  r.read_slice(r.points, H5T_NATIVE_DOUBLE, po, pc, 3, xyz, layout::kPoints + tag, selected);
  m.points.resize(pc * (selected ? 1 : 0));
  for (std::size_t i = 0; i < m.points.size(); ++i) m.points[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  r.read_slice(r.global_ids, H5T_NATIVE_INT64, po, pc, 1, m.global_ids, layout::kGlobalPointId + tag, selected);

  FieldSelection fields = selection;
  if (fields.empty())
    for (std::size_t f = 0; f < r.fields.size(); ++f) fields.push_back(f);
  for (std::size_t f : fields) {
    if (f >= r.fields.size()) throw FormatError(r.where + ": field index " + std::to_string(f) + " out of range");
    m.fields.emplace_back();
    r.read_slice(r.fields[f], H5T_NATIVE_DOUBLE, po, pc, 1, m.fields.back(),
                 layout::point_field(r.info.fields[f].name) + tag, selected);
  }

  std::vector<std::int64_t> conn;
  r.read_slice(r.connectivity, H5T_NATIVE_INT64, 4 * co, 4 * cc, 1, conn, layout::kConnectivity + tag, selected);
  m.cells.resize(selected ? cc : 0);
  for (std::size_t c = 0; c < m.cells.size(); ++c)
    for (int k = 0; k < 4; ++k) {
      const std::int64_t local = conn[4 * c + k] - rec.point_offset;
      if (local < 0 || local >= rec.point_count)
        throw FormatError(r.where + ": /VTKHDF/Connectivity" + tag + ": cell " + std::to_string(c) +
                          " uses a point outside its meta-cell (corrupt file)");
      m.cells[c][k] = static_cast<std::int32_t>(local);
    }
  r.read_slice(r.boundary, H5T_NATIVE_UINT8, co, cc, 1, m.boundary_faces, layout::kBoundaryFaces + tag, selected);
  if (selected) ++r.stats.metacells_read;
  return m;
}

BBIOTree ContainerReader::read_index(std::size_t field) {
  Impl& r = *impl_;
  if (field >= r.fields.size()) throw FormatError(r.where + ": field index out of range");
  BBIOTree t;
  t.nodes_per_block = r.nodes_per_block[field];
  t.entries_per_block = r.entries_per_block[field];
  require_rows(r.bbio_nodes[field], 0, static_cast<hsize_t>(r.node_count[field]), 1, r.where + ": BBIONodes");
  require_rows(r.bbio_entries[field], 0, static_cast<hsize_t>(r.entry_count[field]), 1, r.where + ": BBIOEntries");
  t.nodes.resize(static_cast<std::size_t>(r.node_count[field]));
  t.entries.resize(static_cast<std::size_t>(r.entry_count[field]));
  Id nt = layout::bbio_node_type(), et = layout::bbio_entry_type();
  h5::read_rows(r.bbio_nodes[field], nt, 0, t.nodes.size(), t.nodes.data(), H5P_DEFAULT, r.where + ": BBIONodes");
  h5::read_rows(r.bbio_entries[field], et, 0, t.entries.size(), t.entries.data(), H5P_DEFAULT, r.where + ": BBIOEntries");
  return t;
}

// Walks one root-to-leaf path; a node block or an entry block is read only when the walk needs it.
std::vector<std::int64_t> ContainerReader::stab(std::size_t field, double value) {
  Impl& r = *impl_;
  if (field >= r.fields.size()) throw FormatError(r.where + ": field index out of range");
  const std::int64_t npb = r.nodes_per_block[field], epb = r.entries_per_block[field];
  const std::int64_t nn = r.node_count[field], ne = r.entry_count[field];
  Id nt = layout::bbio_node_type(), et = layout::bbio_entry_type();
  std::map<std::int64_t, std::vector<BBIONode>> node_blocks;
  std::map<std::int64_t, std::vector<BBIOEntry>> entry_blocks;
  const std::string ctx = r.where + ": BBIO tree of " + r.info.fields[field].name;

  auto node = [&](std::int64_t i) -> const BBIONode& {
    if (i < 0 || i >= nn) throw FormatError(ctx + ": node " + std::to_string(i) + " out of range");
    const std::int64_t b = i / npb;
    auto it = node_blocks.find(b);
    if (it == node_blocks.end()) {
      const std::int64_t first = b * npb, count = std::min(npb, nn - first);
      require_rows(r.bbio_nodes[field], static_cast<hsize_t>(first), static_cast<hsize_t>(count), 1, ctx);
      std::vector<BBIONode> blk(static_cast<std::size_t>(count));
      h5::read_rows(r.bbio_nodes[field], nt, first, count, blk.data(), H5P_DEFAULT, ctx);
      ++r.stats.bbio_blocks_read;
      r.stats.bbio_bytes_read += count * static_cast<std::int64_t>(sizeof(BBIONode));
      it = node_blocks.emplace(b, std::move(blk)).first;
    }
    return it->second[static_cast<std::size_t>(i - b * npb)];
  };
  auto entry = [&](std::int64_t j) -> const BBIOEntry& {
    if (j < 0 || j >= ne) throw FormatError(ctx + ": entry " + std::to_string(j) + " out of range");
    const std::int64_t b = j / epb;
    auto it = entry_blocks.find(b);
    if (it == entry_blocks.end()) {
      const std::int64_t first = b * epb, count = std::min(epb, ne - first);
      require_rows(r.bbio_entries[field], static_cast<hsize_t>(first), static_cast<hsize_t>(count), 1, ctx);
      std::vector<BBIOEntry> blk(static_cast<std::size_t>(count));
      h5::read_rows(r.bbio_entries[field], et, first, count, blk.data(), H5P_DEFAULT, ctx);
      ++r.stats.bbio_blocks_read;
      r.stats.bbio_bytes_read += count * static_cast<std::int64_t>(sizeof(BBIOEntry));
      it = entry_blocks.emplace(b, std::move(blk)).first;
    }
    return it->second[static_cast<std::size_t>(j - b * epb)];
  };

  return walk_bbio(nn, value, node, entry, [&] { throw FormatError(ctx + ": cycle in the tree"); });
}

}  // namespace metacell::format
