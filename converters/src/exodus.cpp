// exodus.cpp — Exodus II reader (.ex2, .e, .exo) on the netCDF C API.
//
// Layout read: coordx/coordy/coordz or coord(num_dim, num_nodes); every element block connect<i> with
// its elem_type attribute; nodal variables vals_nod_var<j> or vals_nod_var(time, var, node) named by
// name_nod_var; element variables vals_elem_var<j>eb<i> named by name_elem_var (cell fields, when every
// 3-D block has them); time_whole picks options.timestep (0-based, -1 = last). 2-D and 1-D blocks are
// counted and skipped. Quadratic elements are reordered to VTK's node order.
#include <netcdf.h>

#include <bit>
#include <fstream>
#include <optional>

#include "field_expression.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

namespace fs = std::filesystem;

class NetcdfFile {
 public:
  explicit NetcdfFile(const fs::path& file) : file_(file) {
    const int status = nc_open(file.c_str(), NC_NOWRITE, &id_);
    if (status != NC_NOERR) throw InputError(file, "open", std::string("not a readable Exodus/netCDF file: ") + nc_strerror(status));
    std::error_code ec;
    file_size_ = fs::file_size(file, ec);
    int format = 0;
    nc_inq_format(id_, &format);
    // Classic files store data uncompressed, so every variable must fit in the file; netCDF-4 may compress.
    size_limit_ = (format == NC_FORMAT_NETCDF4 || format == NC_FORMAT_NETCDF4_CLASSIC) ? file_size_ * 1000 + (1 << 20)
                                                                                        : file_size_;
  }
  ~NetcdfFile() { nc_close(id_); }
  NetcdfFile(const NetcdfFile&) = delete;
  NetcdfFile& operator=(const NetcdfFile&) = delete;

  [[noreturn]] void fail(const std::string& place, const std::string& what) const { throw InputError(file_, place, what); }
  void check(int status, const std::string& place) const {
    if (status != NC_NOERR) fail(place, nc_strerror(status));
  }

  std::optional<std::size_t> dimension(const std::string& name) const {
    int dim = 0;
    if (nc_inq_dimid(id_, name.c_str(), &dim) != NC_NOERR) return std::nullopt;
    std::size_t length = 0;
    check(nc_inq_dimlen(id_, dim, &length), "dimension " + name);
    return length;
  }
  std::optional<int> variable(const std::string& name) const {
    int var = 0;
    if (nc_inq_varid(id_, name.c_str(), &var) != NC_NOERR) return std::nullopt;
    return var;
  }
  int required_variable(const std::string& name) const {
    const std::optional<int> var = variable(name);
    if (!var) fail("variable " + name, "missing");
    return *var;
  }
  std::vector<std::size_t> shape(int var, const std::string& name) const {
    int rank = 0;
    check(nc_inq_varndims(id_, var, &rank), "variable " + name);
    std::vector<int> dims(static_cast<std::size_t>(rank));
    check(nc_inq_vardimid(id_, var, dims.data()), "variable " + name);
    std::vector<std::size_t> lengths;
    for (const int dim : dims) {
      std::size_t length = 0;
      check(nc_inq_dimlen(id_, dim, &length), "variable " + name);
      lengths.push_back(length);
    }
    return lengths;
  }
  // Refuses sizes the file cannot hold before allocating for them.
  void check_size(std::size_t count, std::size_t bytes_each, const std::string& name) const {
    if (bytes_each > 0 && count > size_limit_ / bytes_each)
      fail("variable " + name, std::to_string(count) + " values cannot fit in a " + std::to_string(file_size_) + "-byte file");
  }
  template <class T>
  std::vector<T> read_slab(int var, const std::string& name, const std::vector<std::size_t>& start,
                           const std::vector<std::size_t>& count) const {
    std::size_t total = 1;
    for (const std::size_t c : count) total *= c;
    check_size(total, sizeof(T) / 2, name);
    std::vector<T> values(total);
    if (total == 0) return values;
    int status;
    if constexpr (std::is_same_v<T, double>) status = nc_get_vara_double(id_, var, start.data(), count.data(), values.data());
    else status = nc_get_vara_longlong(id_, var, start.data(), count.data(), values.data());
    check(status, "variable " + name);
    return values;
  }
  template <class T>
  std::vector<T> read_all(int var, const std::string& name) const {
    const std::vector<std::size_t> lengths = shape(var, name);
    return read_slab<T>(var, name, std::vector<std::size_t>(lengths.size(), 0), lengths);
  }
  std::string text_attribute(int var, const char* attribute) const {
    std::size_t length = 0;
    if (nc_inq_attlen(id_, var, attribute, &length) != NC_NOERR || length > 4096) return {};
    std::string text(length, '\0');
    if (nc_get_att_text(id_, var, attribute, text.data()) != NC_NOERR) return {};
    return text.substr(0, text.find('\0'));
  }
  // A char(n, len_string) variable as n trimmed strings.
  std::vector<std::string> names(const std::string& name) const {
    const std::optional<int> var = variable(name);
    if (!var) return {};
    const std::vector<std::size_t> lengths = shape(*var, name);
    if (lengths.size() != 2) fail("variable " + name, "is not a 2-D character array");
    check_size(lengths[0] * lengths[1], 1, name);
    std::string chars(lengths[0] * lengths[1], '\0');
    if (!chars.empty()) check(nc_get_var_text(id_, *var, chars.data()), "variable " + name);
    std::vector<std::string> result;
    for (std::size_t i = 0; i < lengths[0]; ++i) {
      std::string entry = chars.substr(i * lengths[1], lengths[1]);
      entry = entry.substr(0, entry.find('\0'));
      while (!entry.empty() && std::isspace(static_cast<unsigned char>(entry.back()))) entry.pop_back();
      result.push_back(entry);
    }
    return result;
  }
  int id() const { return id_; }

 private:
  fs::path file_;
  int id_ = -1;
  std::uintmax_t file_size_ = 0;
  std::uintmax_t size_limit_ = 0;
};

// netCDF does not notice a classic file cut short inside its data (it reads zeros), so the header's
// variable offsets are checked against the file size here (CDF-1 and CDF-2; other formats skip it).
class ClassicHeader {
 public:
  ClassicHeader(const fs::path& file, std::string_view bytes, bool offsets64)
      : file_(file), in_(file, bytes, 4, std::endian::native == std::endian::little), offsets64_(offsets64) {}

  void check_sizes(std::uint64_t file_size) {
    const std::uint64_t records = in_.read<std::uint32_t>("numrecs");
    std::vector<std::uint64_t> dims;
    std::optional<std::size_t> record_dim;
    for (std::uint64_t d = 0, n = list_length(0x0A, "dimension list"); d < n; ++d) {
      skip_name();
      dims.push_back(in_.read<std::uint32_t>("dimension length"));
      if (dims.back() == 0 && !record_dim) record_dim = dims.size() - 1;
    }
    skip_attributes();
    struct Var { std::uint64_t begin, bytes; bool record; };
    std::vector<Var> vars;
    for (std::uint64_t v = 0, n = list_length(0x0B, "variable list"); v < n; ++v) {
      skip_name();
      const std::uint64_t rank = in_.read<std::uint32_t>("variable rank");
      in_.need_items(static_cast<std::int64_t>(rank), 4, "dimension id");
      std::uint64_t count = 1;
      bool record = false;
      for (std::uint64_t r = 0; r < rank; ++r) {
        const std::uint32_t id = in_.read<std::uint32_t>("dimension id");
        if (id >= dims.size()) in_.fail("variable uses undefined dimension " + std::to_string(id));
        if (r == 0 && record_dim && id == *record_dim) record = true;
        else count *= dims[id];
      }
      skip_attributes();
      const std::uint64_t bytes = count * type_size(in_.read<std::uint32_t>("variable type"));
      in_.read<std::uint32_t>("vsize");
      const std::uint64_t begin = offsets64_ ? in_.read<std::uint64_t>("begin") : in_.read<std::uint32_t>("begin");
      vars.push_back({begin, bytes, record});
    }
    const auto record_vars = std::count_if(vars.begin(), vars.end(), [](const Var& v) { return v.record; });
    std::uint64_t record_size = 0;
    for (const Var& v : vars)
      if (v.record) record_size += record_vars == 1 ? v.bytes : (v.bytes + 3) / 4 * 4;
    for (const Var& v : vars) {
      const std::uint64_t end = v.begin + (v.record ? (records > 0 ? (records - 1) * record_size + v.bytes : 0) : v.bytes);
      if (end > file_size)
        throw InputError(file_, "byte offset " + std::to_string(file_size),
                         "file truncated: its variables need " + std::to_string(end) + " bytes");
    }
  }

 private:
  std::uint64_t list_length(std::uint32_t tag, std::string_view what) {
    const std::uint32_t found = in_.read<std::uint32_t>(what);
    const std::uint32_t count = in_.read<std::uint32_t>(what);
    if (found == 0 && count == 0) return 0;
    if (found != tag) in_.fail("malformed netCDF header (" + std::string(what) + ")");
    return count;
  }
  void skip_name() {
    const std::uint32_t length = in_.read<std::uint32_t>("name length");
    in_.skip((std::uint64_t{length} + 3) / 4 * 4, "name");
  }
  static std::uint64_t type_size(std::uint32_t type) {
    switch (type) {
      case 1: case 2: return 1;
      case 3: return 2;
      case 6: return 8;
      default: return 4;
    }
  }
  void skip_attributes() {
    for (std::uint64_t a = 0, n = list_length(0x0C, "attribute list"); a < n; ++a) {
      skip_name();
      const std::uint64_t size = type_size(in_.read<std::uint32_t>("attribute type"));
      const std::uint64_t count = in_.read<std::uint32_t>("attribute length");
      in_.skip((count * size + 3) / 4 * 4, "attribute values");
    }
  }
  const fs::path& file_;
  io::ByteReader in_;
  bool offsets64_;
};

void check_classic_size(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::error_code ec;
  const std::uint64_t size = fs::file_size(file, ec);
  std::string head(static_cast<std::size_t>(std::min<std::uint64_t>(size, 16 << 20)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  if (head.size() < 4 || head.compare(0, 3, "CDF") != 0 || (head[3] != 1 && head[3] != 2)) return;
  ClassicHeader(file, head, head[3] == 2).check_sizes(size);
}

struct ExodusCell {
  std::uint8_t vtk = 0;        // 0 = skipped (2-D/1-D block)
  int corners = 0;             // nodes taken from each element
  std::vector<int> order;      // exodus index of each VTK node; empty = identity
};

std::string upper(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return text;
}

// Maps elem_type and nodes per element to a VTK cell; higher-order variants VTK lacks keep their corners.
ExodusCell exodus_cell(const NetcdfFile& nc, const std::string& block, const std::string& elem_type, std::size_t nodes) {
  const std::string type = upper(elem_type);
  auto starts = [&](const char* prefix) { return type.rfind(prefix, 0) == 0; };
  auto pick = [&](std::uint8_t linear, int corner_count, std::size_t quadratic_nodes, std::uint8_t quadratic,
                  std::vector<int> order) -> ExodusCell {
    if (nodes == quadratic_nodes) return {quadratic, static_cast<int>(nodes), std::move(order)};
    if (nodes < static_cast<std::size_t>(corner_count))
      nc.fail(block, elem_type + " with only " + std::to_string(nodes) + " nodes per element");
    return {linear, corner_count, {}};
  };
  if (starts("TET")) return pick(kTetra, 4, 10, kQuadraticTetra, {});
  if (starts("HEX"))
    return pick(kHexahedron, 8, 20, kQuadraticHexahedron, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 17, 18, 19, 12, 13, 14, 15});
  if (starts("WEDGE")) return pick(kWedge, 6, 15, kQuadraticWedge, {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 13, 14, 9, 10, 11});
  if (starts("PYRAMID")) return pick(kPyramid, 5, 13, kQuadraticPyramid, {});
  for (const char* flat : {"QUAD", "TRI", "SHELL", "BEAM", "BAR", "TRUSS", "SPHERE", "CIRCLE", "EDGE", "POINT", "NSIDED"})
    if (starts(flat)) return {};
  nc.fail(block, "unsupported element type '" + elem_type + "'");
}

std::vector<std::array<double, 3>> read_coordinates(const NetcdfFile& nc, std::size_t nodes, std::size_t dims) {
  std::vector<std::array<double, 3>> points(nodes, {0.0, 0.0, 0.0});
  if (nc.variable("coordx")) {
    const char* names[] = {"coordx", "coordy", "coordz"};
    for (std::size_t d = 0; d < std::min<std::size_t>(dims, 3); ++d) {
      const int var = nc.required_variable(names[d]);
      const std::vector<double> values = nc.read_all<double>(var, names[d]);
      if (values.size() != nodes) nc.fail(std::string("variable ") + names[d], "does not have num_nodes values");
      for (std::size_t n = 0; n < nodes; ++n) points[n][d] = values[n];
    }
    return points;
  }
  const int var = nc.required_variable("coord");
  const std::vector<double> values = nc.read_all<double>(var, "coord");
  if (values.size() != nodes * dims) nc.fail("variable coord", "is not num_dim x num_nodes");
  for (std::size_t d = 0; d < std::min<std::size_t>(dims, 3); ++d)
    for (std::size_t n = 0; n < nodes; ++n) points[n][d] = values[d * nodes + n];
  return points;
}

std::size_t pick_time_step(const NetcdfFile& nc, const ConvertOptions& options, ConversionReport& report) {
  const std::size_t steps = nc.dimension("time_step").value_or(0);
  if (steps == 0) return 0;
  if (options.timestep >= static_cast<int>(steps) || options.timestep < -1)
    nc.fail("time_step", "time step " + std::to_string(options.timestep) + " requested, the file has " + std::to_string(steps) +
                             " (0.." + std::to_string(steps - 1) + ", or -1 for the last)");
  const std::size_t step = options.timestep < 0 ? steps - 1 : static_cast<std::size_t>(options.timestep);
  if (const std::optional<int> var = nc.variable("time_whole")) {
    const std::vector<double> time = nc.read_slab<double>(*var, "time_whole", {step}, {1});
    report.notes.push_back("exodus: time step " + std::to_string(step) + " of " + std::to_string(steps) + ", time " + std::to_string(time[0]));
  }
  return step;
}

void read_nodal_variables(const NetcdfFile& nc, std::size_t step, std::size_t nodes, CellMesh& mesh) {
  const std::size_t count = nc.dimension("num_nod_var").value_or(0);
  if (count == 0 || nc.dimension("time_step").value_or(0) == 0) return;
  std::vector<std::string> names = nc.names("name_nod_var");
  names.resize(count);
  const std::optional<int> combined = nc.variable("vals_nod_var");
  for (std::size_t v = 0; v < count; ++v) {
    const std::string var_name = "vals_nod_var" + std::to_string(v + 1);
    std::vector<double> values;
    if (combined) values = nc.read_slab<double>(*combined, "vals_nod_var", {step, v, 0}, {1, 1, nodes});
    else values = nc.read_slab<double>(nc.required_variable(var_name), var_name, {step, 0}, {1, nodes});
    mesh.point_fields.push_back({names[v].empty() ? "nodal_variable" + std::to_string(v + 1) : names[v], "", std::move(values), true});
  }
}

struct Block {
  std::size_t index;  // 1-based Exodus block number
  std::size_t elements;
};

// Element variables become cell fields when every kept block has them.
void read_element_variables(const NetcdfFile& nc, std::size_t step, const std::vector<Block>& blocks, CellMesh& mesh,
                            ConversionReport& report) {
  const std::size_t count = nc.dimension("num_elem_var").value_or(0);
  if (count == 0 || nc.dimension("time_step").value_or(0) == 0) return;
  std::vector<std::string> names = nc.names("name_elem_var");
  names.resize(count);
  for (std::size_t v = 0; v < count; ++v) {
    CellField field{names[v].empty() ? "element_variable" + std::to_string(v + 1) : names[v], {}};
    bool complete = true;
    for (const Block& block : blocks) {
      const std::string var_name = "vals_elem_var" + std::to_string(v + 1) + "eb" + std::to_string(block.index);
      const std::optional<int> var = nc.variable(var_name);
      if (!var) {
        complete = false;
        break;
      }
      const std::vector<double> values = nc.read_slab<double>(*var, var_name, {step, 0}, {1, block.elements});
      field.values.insert(field.values.end(), values.begin(), values.end());
    }
    if (complete) mesh.cell_fields.push_back(std::move(field));
    else report.notes.push_back("exodus: element variable " + field.name + " skipped (not defined on every block)");
  }
}

}  // namespace

CellMesh read_exodus(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  const NetcdfFile nc(file);
  check_classic_size(file);
  const std::optional<std::size_t> nodes = nc.dimension("num_nodes");
  const std::optional<std::size_t> dims = nc.dimension("num_dim");
  if (!nodes || !dims) nc.fail("dimensions", "not an Exodus II file (num_nodes or num_dim missing)");
  if (*dims < 1 || *dims > 3) nc.fail("dimension num_dim", "is " + std::to_string(*dims));
  nc.check_size(*nodes * *dims, 4, "coordinates");
  CellMesh mesh;
  mesh.points = read_coordinates(nc, *nodes, *dims);
  mesh.points_were_float64 = true;

  const std::size_t block_count = nc.dimension("num_el_blk").value_or(0);
  std::vector<Block> kept_blocks;
  std::vector<std::int64_t> nodes_of_cell;
  for (std::size_t b = 1; b <= block_count; ++b) {
    const std::string block_name = "element block " + std::to_string(b);
    const std::string connect = "connect" + std::to_string(b);
    const std::optional<int> var = nc.variable(connect);
    if (!var) continue;  // a null (empty) block has no connectivity variable
    const std::vector<std::size_t> lengths = nc.shape(*var, connect);
    if (lengths.size() != 2) nc.fail(block_name, connect + " is not elements x nodes");
    const ExodusCell cell = exodus_cell(nc, block_name, nc.text_attribute(*var, "elem_type"), lengths[1]);
    if (cell.vtk == 0) {
      report.cells_skipped_by_type["exodus_" + upper(nc.text_attribute(*var, "elem_type"))] += static_cast<std::int64_t>(lengths[0]);
      continue;
    }
    const std::vector<long long> connectivity = nc.read_all<long long>(*var, connect);
    for (std::size_t e = 0; e < lengths[0]; ++e) {
      nodes_of_cell.clear();
      for (int k = 0; k < cell.corners; ++k) {
        const std::size_t source = cell.order.empty() ? static_cast<std::size_t>(k) : static_cast<std::size_t>(cell.order[static_cast<std::size_t>(k)]);
        const long long node = connectivity[e * lengths[1] + source];
        if (node < 1 || node > static_cast<long long>(*nodes))
          nc.fail(block_name + ", element " + std::to_string(e + 1),
                  "node " + std::to_string(node) + " out of range 1.." + std::to_string(*nodes));
        nodes_of_cell.push_back(node - 1);
      }
      io::append_cell(mesh, cell.vtk, nodes_of_cell);
    }
    kept_blocks.push_back({b, lengths[0]});
  }
  const std::size_t step = pick_time_step(nc, options, report);
  read_nodal_variables(nc, step, *nodes, mesh);
  read_element_variables(nc, step, kept_blocks, mesh, report);
  report.reader = "exodus";
  io::finish_cells(mesh, file, report);
  keep_requested_fields(mesh, options, file);
  return mesh;
}

}  // namespace metacell::detail
