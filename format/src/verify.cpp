// verify(): checks the invariants of spec/container.md §7, in order, and names the first broken one.
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "hdf5_util.hpp"
#include "layout.hpp"
#include "metacell/format.hpp"

namespace metacell::format {
namespace {

using h5::check;
using h5::Id;

struct Broken {
  std::string what;
};

[[noreturn]] void fail(const std::string& code, const std::string& what) { throw Broken{code + " " + what}; }

void expect(bool ok, const std::string& code, const std::string& what) {
  if (!ok) fail(code, what);
}

std::vector<hsize_t> dataset_shape(hid_t file, const std::string& path) {
  expect(h5::exists(file, path), "I2", "required object missing: " + path);
  Id ds(H5Dopen2(file, path.c_str(), H5P_DEFAULT));
  expect(ds.valid(), "I2", "cannot open " + path);
  return h5::shape(ds, path);
}

template <class T>
std::vector<T> read_all(hid_t file, const std::string& path, hid_t mem_type) {
  Id ds(H5Dopen2(file, path.c_str(), H5P_DEFAULT));
  expect(ds.valid(), "I2", "cannot open " + path);
  const auto dims = h5::shape(ds, path);
  std::size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<T> v(n);
  try {
    h5::require_stored_sizes(ds, 0, dims.empty() ? 1 : dims[0], path);
    if (n) check(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), path);
  } catch (const FormatError&) {
    fail("I13", "data unreadable (corrupt chunk or checksum mismatch): " + path);
  }
  return v;
}

void check_vtkhdf(hid_t file) {
  expect(h5::exists(file, layout::kVtk), "I3", "/VTKHDF group missing");
  Id vtk(H5Gopen2(file, layout::kVtk.c_str(), H5P_DEFAULT));
  expect(h5::has_attr(vtk, "Version") && h5::has_attr(vtk, "Type"), "I3", "/VTKHDF lacks Version or Type");
  const auto version = h5::read_attr_i64(vtk, "Version", "/VTKHDF");
  expect(version.size() == 2 && version[0] == 1 && version[1] == 0, "I3", "/VTKHDF Version is not [1, 0]");
  Id attr(H5Aopen(vtk, "Type", H5P_DEFAULT));
  Id type(H5Aget_type(attr));
  expect(H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) <= 0 && H5Tget_size(type) == 16, "I3",
         "/VTKHDF Type is not a fixed-length 16-byte string");
  expect(h5::read_attr_str(vtk, "Type", "/VTKHDF") == "UnstructuredGrid", "I3", "/VTKHDF Type is not UnstructuredGrid");
}

std::string verify_file(const std::filesystem::path& path) {
  h5::quiet_errors();
  register_zstd_filter();
  if (!std::filesystem::exists(path)) return "I1 no such file";
  if (H5Fis_hdf5(path.c_str()) <= 0) return "I1 not an HDF5 file";
  if (const std::string problem = h5::unchecksummed_metadata_problem(path); !problem.empty()) return "I1 " + problem;
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.valid()) return "I1 cannot be opened as HDF5 (truncated or damaged)";
  try {
    expect(h5::exists(file, layout::kRoot), "I2", "/MetaCell group missing");
    Id root(H5Gopen2(file, layout::kRoot.c_str(), H5P_DEFAULT));
    for (const char* a : {"FormatVersion", "NumberOfMetaCells", "NumberOfStoredPoints", "NumberOfDistinctPoints",
                          "NumberOfCells", "Bounds", "FieldNames", "Compression"})
      expect(h5::has_attr(root, a), "I2", std::string("/MetaCell attribute missing: ") + a);
    const auto version = h5::read_attr_i64(root, "FormatVersion", "/MetaCell");
    expect(version.size() == 2 && version[0] == kVersionMajor, "I0",
           "unknown major format version " + (version.empty() ? std::string("?") : std::to_string(version[0])) +
               " (this tool reads " + std::to_string(kVersionMajor) + ".x)");
    check_vtkhdf(file);

    const auto m = h5::read_attr_i64(root, "NumberOfMetaCells", "/MetaCell").at(0);
    const auto np = h5::read_attr_i64(root, "NumberOfStoredPoints", "/MetaCell").at(0);
    const auto nd = h5::read_attr_i64(root, "NumberOfDistinctPoints", "/MetaCell").at(0);
    const auto nc = h5::read_attr_i64(root, "NumberOfCells", "/MetaCell").at(0);
    const auto names = h5::read_attr_strs(root, "FieldNames", "/MetaCell");
    expect(m > 0 && np > 0 && nc > 0 && nd > 0 && nd <= np, "I4", "counts in /MetaCell are not positive or distinct > stored");

    // I4: shapes.
    auto is1 = [](const std::vector<hsize_t>& s, std::int64_t n) { return s.size() == 1 && s[0] == static_cast<hsize_t>(n); };
    expect(dataset_shape(file, layout::kPoints) == std::vector<hsize_t>{static_cast<hsize_t>(np), 3}, "I4",
           "/VTKHDF/Points is not [NumberOfStoredPoints, 3]");
    expect(is1(dataset_shape(file, layout::kConnectivity), 4 * nc), "I4", "/VTKHDF/Connectivity length is not 4 x NumberOfCells");
    expect(is1(dataset_shape(file, layout::kOffsets), nc + 1), "I4", "/VTKHDF/Offsets length is not NumberOfCells + 1");
    expect(is1(dataset_shape(file, layout::kTypes), nc), "I4", "/VTKHDF/Types length is not NumberOfCells");
    expect(is1(dataset_shape(file, layout::kGlobalPointId), np), "I4", "GlobalPointId length is not NumberOfStoredPoints");
    expect(is1(dataset_shape(file, layout::kBoundaryFaces), nc), "I4", "/MetaCell/BoundaryFaces length is not NumberOfCells");
    for (const auto& n : names)
      expect(is1(dataset_shape(file, layout::point_field(n)), np), "I4", "PointData/" + n + " length is not NumberOfStoredPoints");
    for (const auto& [p, v] : std::vector<std::pair<std::string, std::int64_t>>{
             {layout::kNumberOfPoints, np}, {layout::kNumberOfCells, nc}, {layout::kNumberOfConnectivityIds, 4 * nc}}) {
      expect(is1(dataset_shape(file, p), 1), "I4", p + " is not a one-partition array");
      expect(read_all<std::int64_t>(file, p, H5T_NATIVE_INT64).at(0) == v, "I4", p + " disagrees with /MetaCell");
    }

    // I5: offsets and types describe tetrahedra.
    const auto offsets = read_all<std::int64_t>(file, layout::kOffsets, H5T_NATIVE_INT64);
    for (std::size_t i = 0; i < offsets.size(); ++i)
      if (offsets[i] != 4 * static_cast<std::int64_t>(i)) fail("I5", "Offsets[" + std::to_string(i) + "] is not 4 x " + std::to_string(i));
    const auto types = read_all<std::uint8_t>(file, layout::kTypes, H5T_NATIVE_UINT8);
    for (std::size_t i = 0; i < types.size(); ++i)
      if (types[i] != layout::kVtkTetra) fail("I5", "Types[" + std::to_string(i) + "] is not VTK_TETRA (10)");

    // I6: the table tiles the datasets with contiguous slices.
    const std::string t = layout::kTable;
    for (const char* col : {"/PointOffset", "/PointCount", "/CellOffset", "/CellCount"})
      expect(is1(dataset_shape(file, t + col), m), "I6", std::string("table column ") + col + " length is not NumberOfMetaCells");
    const auto po = read_all<std::int64_t>(file, t + "/PointOffset", H5T_NATIVE_INT64);
    const auto pc = read_all<std::int64_t>(file, t + "/PointCount", H5T_NATIVE_INT64);
    const auto co = read_all<std::int64_t>(file, t + "/CellOffset", H5T_NATIVE_INT64);
    const auto cc = read_all<std::int64_t>(file, t + "/CellCount", H5T_NATIVE_INT64);
    std::int64_t pnext = 0, cnext = 0;
    for (std::int64_t i = 0; i < m; ++i) {
      const auto s = static_cast<std::size_t>(i);
      if (po[s] != pnext || pc[s] <= 0 || co[s] != cnext || cc[s] <= 0)
        fail("I6", "table disagrees with the slices at meta-cell " + std::to_string(i));
      pnext += pc[s];
      cnext += cc[s];
    }
    expect(pnext == np && cnext == nc, "I6", "table slices do not cover the datasets exactly");

    // I7, I8: cells stay inside their meta-cell; global ids strictly increase within it.
    const auto conn = read_all<std::int64_t>(file, layout::kConnectivity, H5T_NATIVE_INT64);
    const auto gid = read_all<std::int64_t>(file, layout::kGlobalPointId, H5T_NATIVE_INT64);
    const auto mcid = read_all<std::int32_t>(file, layout::kMetaCellIdCells, H5T_NATIVE_INT32);
    for (std::int64_t i = 0; i < m; ++i) {
      const auto s = static_cast<std::size_t>(i);
      for (std::int64_t c = co[s]; c < co[s] + cc[s]; ++c) {
        if (mcid.size() == static_cast<std::size_t>(nc) && mcid[static_cast<std::size_t>(c)] != i)
          fail("I7", "CellData/MetaCellId of cell " + std::to_string(c) + " is not its meta-cell " + std::to_string(i));
        for (int k = 0; k < 4; ++k) {
          const auto v = conn[static_cast<std::size_t>(4 * c + k)];
          if (v < po[s] || v >= po[s] + pc[s])
            fail("I7", "cell index outside its meta-cell's points: meta-cell " + std::to_string(i) + ", cell " +
                           std::to_string(c - co[s]));
        }
      }
      for (std::int64_t p = po[s]; p < po[s] + pc[s]; ++p) {
        const auto g = gid[static_cast<std::size_t>(p)];
        if (g < 0 || g >= nd) fail("I8", "global id out of [0, NumberOfDistinctPoints) in meta-cell " + std::to_string(i));
        if (p > po[s] && g <= gid[static_cast<std::size_t>(p - 1)])
          fail("I8", "global ids not strictly increasing in meta-cell " + std::to_string(i));
      }
    }

    // I9: bounding boxes are the exact bounds of the stored points.
    const auto xyz = read_all<double>(file, layout::kPoints, H5T_NATIVE_DOUBLE);
    const auto bmin = read_all<double>(file, t + "/BoundsMin", H5T_NATIVE_DOUBLE);
    const auto bmax = read_all<double>(file, t + "/BoundsMax", H5T_NATIVE_DOUBLE);
    expect(bmin.size() == static_cast<std::size_t>(3 * m) && bmax.size() == bmin.size(), "I9", "bounds columns have the wrong shape");
    for (double v : xyz)
      if (!std::isfinite(v)) fail("I9", "non-finite coordinate in /VTKHDF/Points");
    for (std::int64_t i = 0; i < m; ++i) {
      const auto s = static_cast<std::size_t>(i);
      for (int a = 0; a < 3; ++a) {
        double lo = INFINITY, hi = -INFINITY;
        for (std::int64_t p = po[s]; p < po[s] + pc[s]; ++p) {
          lo = std::min(lo, xyz[static_cast<std::size_t>(3 * p + a)]);
          hi = std::max(hi, xyz[static_cast<std::size_t>(3 * p + a)]);
        }
        if (lo != bmin[3 * s + a] || hi != bmax[3 * s + a])
          fail("I9", "bounding box of meta-cell " + std::to_string(i) + " is not the bounds of its points");
      }
    }

    // I10, I11: field ranges and their BBIO trees.
    for (const auto& name : names) {
      const std::string g = layout::field_group(name);
      const auto vals = read_all<double>(file, layout::point_field(name), H5T_NATIVE_DOUBLE);
      expect(dataset_shape(file, g + "/Range") == std::vector<hsize_t>{static_cast<hsize_t>(m), 2}, "I10",
             g + "/Range is not [NumberOfMetaCells, 2]");
      const auto range = read_all<double>(file, g + "/Range", H5T_NATIVE_DOUBLE);
      for (std::int64_t i = 0; i < m; ++i) {
        const auto s = static_cast<std::size_t>(i);
        double lo = INFINITY, hi = -INFINITY;
        for (std::int64_t p = po[s]; p < po[s] + pc[s]; ++p) {
          const double v = vals[static_cast<std::size_t>(p)];
          if (std::isnan(v)) fail("I10", "NaN in field " + name);
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        if (lo != range[2 * s] || hi != range[2 * s + 1])
          fail("I10", "range of field " + name + " in meta-cell " + std::to_string(i) + " disagrees with its values");
      }
      Id grp(H5Gopen2(file, g.c_str(), H5P_DEFAULT));
      const auto npb = h5::read_attr_i64(grp, "NodesPerBlock", g).at(0);
      const auto epb = h5::read_attr_i64(grp, "EntriesPerBlock", g).at(0);
      BBIOTree tree;
      tree.nodes_per_block = npb;
      tree.entries_per_block = epb;
      // 1-D only: H5S_ALL reads every element the file's shape has into these buffers.
      const auto node_shape = dataset_shape(file, g + "/BBIONodes"), entry_shape = dataset_shape(file, g + "/BBIOEntries");
      expect(node_shape.size() == 1 && entry_shape.size() == 1, "I11", "BBIO datasets of " + name + " are not 1-D");
      tree.nodes.resize(node_shape[0]);
      tree.entries.resize(entry_shape[0]);
      {
        Id nt = layout::bbio_node_type(), et = layout::bbio_entry_type();
        Id nds(H5Dopen2(file, (g + "/BBIONodes").c_str(), H5P_DEFAULT));
        Id eds(H5Dopen2(file, (g + "/BBIOEntries").c_str(), H5P_DEFAULT));
        h5::require_stored_sizes(nds, 0, node_shape[0], g + "/BBIONodes");
        h5::require_stored_sizes(eds, 0, entry_shape[0], g + "/BBIOEntries");
        if ((!tree.nodes.empty() && H5Dread(nds, nt, H5S_ALL, H5S_ALL, H5P_DEFAULT, tree.nodes.data()) < 0) ||
            (!tree.entries.empty() && H5Dread(eds, et, H5S_ALL, H5S_ALL, H5P_DEFAULT, tree.entries.data()) < 0))
          fail("I13", "BBIO datasets of " + name + " unreadable");
      }
      expect(npb > 0 && epb > 0 && tree.nodes.size() % static_cast<std::size_t>(npb) == 0, "I11",
             "BBIO of " + name + ": node count is not a whole number of blocks");
      std::vector<int> seen(static_cast<std::size_t>(m), 0);
      for (std::size_t n = 0; n < tree.nodes.size(); ++n) {
        const auto& node = tree.nodes[n];
        if (node.entry_count == 0) continue;
        expect(node.entry_offset >= 0 && node.entry_offset + node.entry_count <= static_cast<std::int64_t>(tree.entries.size()),
               "I11", "BBIO of " + name + ": node " + std::to_string(n) + " entries out of range");
        for (std::int64_t j = 0; j < node.entry_count; ++j) {
          const auto& e = tree.entries[static_cast<std::size_t>(node.entry_offset + j)];
          expect(e.lo_metacell >= 0 && e.lo_metacell < m && e.hi_metacell >= 0 && e.hi_metacell < m, "I11",
                 "BBIO of " + name + ": entry names a meta-cell that does not exist");
          ++seen[static_cast<std::size_t>(e.lo_metacell)];
          expect(e.lo == range[2 * static_cast<std::size_t>(e.lo_metacell)] &&
                     e.hi == range[2 * static_cast<std::size_t>(e.hi_metacell) + 1] && e.lo <= node.split && e.hi >= node.split,
                 "I11", "BBIO of " + name + ": node " + std::to_string(n) + " holds an interval that does not match the table or miss its split");
          if (j > 0) {
            const auto& prev = tree.entries[static_cast<std::size_t>(node.entry_offset + j - 1)];
            expect(prev.lo <= e.lo && prev.hi >= e.hi, "I11", "BBIO of " + name + ": node " + std::to_string(n) + " lists out of order");
          }
        }
      }
      for (std::int64_t i = 0; i < m; ++i)
        expect(seen[static_cast<std::size_t>(i)] == 1, "I11",
               "BBIO of " + name + ": meta-cell " + std::to_string(i) + " is stored " + std::to_string(seen[static_cast<std::size_t>(i)]) + " times");
      // Every stab answer equals a linear scan, at each endpoint and between neighbours.
      std::vector<double> probes(range.begin(), range.end());
      std::sort(probes.begin(), probes.end());
      const std::size_t base = probes.size();
      for (std::size_t k = 0; k + 1 < base; ++k) probes.push_back(0.5 * (probes[k] + probes[k + 1]));
      for (double q : probes) {
        std::vector<std::int64_t> scan;
        for (std::int64_t i = 0; i < m; ++i)
          if (range[2 * static_cast<std::size_t>(i)] <= q && q <= range[2 * static_cast<std::size_t>(i) + 1]) scan.push_back(i);
        if (stab(tree, q) != scan) {
          std::ostringstream s;
          s.precision(17);
          s << "BBIO of " << name << ": stabbing " << q << " disagrees with the table";
          fail("I11", s.str());
        }
      }
    }

    // I12: boundary-face flags agree with face sharing by global id.
    const auto flags = read_all<std::uint8_t>(file, layout::kBoundaryFaces, H5T_NATIVE_UINT8);
    auto face_key = [&](std::int64_t c, int f) {
      std::array<std::int64_t, 3> key{};
      for (int k = 0, n = 0; k < 4; ++k)
        if (k != f) key[n++] = gid[static_cast<std::size_t>(conn[static_cast<std::size_t>(4 * c + k)])];
      std::sort(key.begin(), key.end());
      return key;
    };
    std::vector<std::array<std::int64_t, 3>> faces;
    faces.reserve(static_cast<std::size_t>(4 * nc));
    for (std::int64_t c = 0; c < nc; ++c)
      for (int f = 0; f < 4; ++f) faces.push_back(face_key(c, f));
    std::sort(faces.begin(), faces.end());
    for (std::int64_t c = 0; c < nc; ++c) {
      const auto fl = flags[static_cast<std::size_t>(c)];
      expect(fl < 16, "I12", "BoundaryFaces of cell " + std::to_string(c) + " has bits above 3");
      for (int f = 0; f < 4; ++f) {
        const auto key = face_key(c, f);
        const auto [first, last] = std::equal_range(faces.begin(), faces.end(), key);
        const auto uses = last - first;
        expect(uses <= 2, "I12", "a face is shared by more than two cells (cell " + std::to_string(c) + ")");
        if (((fl >> f) & 1) != (uses == 1 ? 1 : 0))
          fail("I12", "BoundaryFaces flag of cell " + std::to_string(c) + " face " + std::to_string(f) + " is wrong");
      }
    }
  } catch (const Broken& b) {
    return b.what;
  } catch (const FormatError& e) {
    return std::string("I13 ") + e.what();
  }
  return {};
}

}  // namespace

std::string verify(const std::filesystem::path& path) { return verify_file(path); }

}  // namespace metacell::format
