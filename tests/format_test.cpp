// Container round trip, BBIO stabbing and verify() on files corrupted on purpose.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <unistd.h>
#include <fstream>
#include <random>

#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"

namespace fs = std::filesystem;
using namespace metacell;

namespace {

// An n^3-cell grid over [0,1]^3 split into 6 tets per cube (Kuhn), with two analytic fields.
TetMesh grid_mesh(int n, double offset = 0) {
  TetMesh mesh;
  auto id = [n](int i, int j, int k) { return static_cast<std::int64_t>(i + (n + 1) * (j + (n + 1) * k)); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) mesh.points.push_back({offset + double(i) / n, double(j) / n, double(k) / n});
  static const int kuhn[6][4][3] = {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}}, {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {1, 1, 1}},
                                    {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 1, 1}}, {{0, 0, 0}, {0, 1, 0}, {0, 1, 1}, {1, 1, 1}},
                                    {{0, 0, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}}, {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& t : kuhn) {
          std::array<std::int64_t, 4> tet{};
          for (int v = 0; v < 4; ++v) tet[v] = id(i + t[v][0], j + t[v][1], k + t[v][2]);
          const auto& a = mesh.points[tet[0]]; const auto& b = mesh.points[tet[1]];
          const auto& c = mesh.points[tet[2]]; const auto& d = mesh.points[tet[3]];
          const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
          const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
          const double wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
          const double det = ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx);
          if (det < 0) std::swap(tet[2], tet[3]);
          mesh.tets.push_back(tet);
        }
  PointField radius{"Radius", "m", {}, true};
  PointField wave{"Wave", "", {}, false};
  for (const auto& p : mesh.points) {
    const double x = p[0] - offset - 0.5, y = p[1] - 0.5, z = p[2] - 0.5;
    radius.values.push_back(std::sqrt(x * x + y * y + z * z));
    wave.values.push_back(std::sin(3 * x) * std::cos(3 * y) + z);
  }
  mesh.fields = {radius, wave};
  return mesh;
}

fs::path temp_dir() {
  auto d = fs::temp_directory_path() / ("metacell-format-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

fs::path write_grid(const fs::path& path, int n = 12, std::int64_t cells_per_metacell = 600,
                    format::Compression c = format::Compression::zstd) {
  fs::remove(path);
  format::WriteOptions wo;
  wo.compression = c;
  preprocess::Options po;
  po.metacell_cells = cells_per_metacell;
  po.bbio_nodes_per_block = 3;  // small blocks, so a stab crosses several
  po.bbio_entries_per_block = 4;
  format::Provenance prov{{"synthetic"}, "test", "", "test", "2026-01-01T00:00:00Z"};
  preprocess::write_container(grid_mesh(n), path, po, wo, prov);
  return path;
}

void run(const std::string& cmd) { ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd; }

}  // namespace

TEST(Format, RoundTripIsBitIdentical) {
  const auto dir = temp_dir();
  const TetMesh mesh = grid_mesh(12);
  for (auto c : {format::Compression::zstd, format::Compression::deflate, format::Compression::none}) {
    const auto path = dir / "roundtrip.hdf";
    fs::remove(path);
    format::WriteOptions wo;
    wo.compression = c;
    format::Schema schema;
    schema.fields = {{"Radius", "m", format::Precision::float64}, {"Wave", "", format::Precision::float32}};
    schema.chunk_points = 100;
    schema.chunk_cells = 300;
    // Hand-made meta-cells: slabs of tets, global ids = mesh point ids.
    std::vector<format::MetaCell> written;
    const auto faces = preprocess::boundary_faces(mesh.tets);
    {
      format::ContainerWriter w(path, schema, wo);
      const std::size_t per = 1000;
      for (std::size_t first = 0; first < mesh.tets.size(); first += per) {
        format::MetaCell m;
        std::vector<std::int64_t> g;
        for (std::size_t t = first; t < std::min(first + per, mesh.tets.size()); ++t)
          for (auto v : mesh.tets[t]) g.push_back(v);
        std::sort(g.begin(), g.end());
        g.erase(std::unique(g.begin(), g.end()), g.end());
        m.global_ids = g;
        for (auto v : g) m.points.push_back(mesh.points[v]);
        // Points are float32 in this schema: give exactly representable values.
        for (auto& p : m.points)
          for (auto& x : p) x = static_cast<float>(x);
        m.fields.resize(2);
        for (auto v : g) {
          m.fields[0].push_back(mesh.fields[0].values[v]);
          m.fields[1].push_back(static_cast<float>(mesh.fields[1].values[v]));
        }
        for (std::size_t t = first; t < std::min(first + per, mesh.tets.size()); ++t) {
          std::array<std::int32_t, 4> c4{};
          for (int k = 0; k < 4; ++k)
            c4[k] = static_cast<std::int32_t>(std::lower_bound(g.begin(), g.end(), mesh.tets[t][k]) - g.begin());
          m.cells.push_back(c4);
          m.boundary_faces.push_back(faces[t]);
        }
        w.append(m);
        written.push_back(std::move(m));
      }
      for (std::size_t f = 0; f < 2; ++f) {
        std::vector<std::pair<double, double>> iv;
        for (const auto& r : w.table()) iv.emplace_back(r.field_min[f], r.field_max[f]);
        w.set_index(f, preprocess::build_bbio(iv, 63, 256));
      }
      w.finish({{"grid"}, "test", "", "0", ""}, static_cast<std::int64_t>(mesh.points.size()));
    }
    format::ContainerReader r(path);
    ASSERT_EQ(r.info().metacells, static_cast<std::int64_t>(written.size()));
    for (std::size_t i = 0; i < written.size(); ++i) {
      const auto m = r.read_metacell(static_cast<std::int64_t>(i));
      const auto& e = written[i];
      ASSERT_EQ(m.points.size(), e.points.size());
      EXPECT_EQ(0, std::memcmp(m.points.data(), e.points.data(), e.points.size() * sizeof(e.points[0])));
      EXPECT_EQ(m.global_ids, e.global_ids);
      EXPECT_EQ(m.cells, e.cells);
      EXPECT_EQ(m.boundary_faces, e.boundary_faces);
      ASSERT_EQ(m.fields.size(), 2u);
      for (int f = 0; f < 2; ++f)
        EXPECT_EQ(0, std::memcmp(m.fields[f].data(), e.fields[f].data(), e.fields[f].size() * sizeof(double)));
    }
    EXPECT_EQ(r.stats().metacells_read, static_cast<std::int64_t>(written.size()));
    EXPECT_EQ(format::verify(path), "");
  }
}

TEST(Format, StabMatchesLinearScanAndReadsFewBlocks) {
  const auto path = write_grid(temp_dir() / "stab.hdf", 16, 200);
  format::ContainerReader r(path);
  const auto& table = r.table();
  ASSERT_GT(table.size(), 60u);
  for (std::size_t f = 0; f < r.info().fields.size(); ++f) {
    const auto& fi = r.info().fields[f];
    for (int k = -1; k <= 101; ++k) {
      const double q = fi.min + (fi.max - fi.min) * k / 100.0;
      std::vector<std::int64_t> scan;
      for (std::size_t i = 0; i < table.size(); ++i)
        if (table[i].field_min[f] <= q && q <= table[i].field_max[f]) scan.push_back(static_cast<std::int64_t>(i));
      const auto before = r.stats().bbio_blocks_read;
      EXPECT_EQ(r.stab(f, q), scan) << fi.name << " at " << q;
      // Path blocks: height / log2(4) node blocks plus the entry blocks that hold the answer.
      const auto blocks = r.stats().bbio_blocks_read - before;
      const double height = std::ceil(std::log2(2.0 * table.size() + 1));
      EXPECT_LE(blocks, static_cast<std::int64_t>(std::ceil(height)) + 2 + static_cast<std::int64_t>(scan.size()));
    }
    // Exactly at the stored endpoints too.
    for (const auto& rec : table)
      for (double q : {rec.field_min[f], rec.field_max[f]}) {
        std::vector<std::int64_t> scan;
        for (std::size_t i = 0; i < table.size(); ++i)
          if (table[i].field_min[f] <= q && q <= table[i].field_max[f]) scan.push_back(static_cast<std::int64_t>(i));
        EXPECT_EQ(r.stab(f, q), scan);
      }
  }
}

TEST(Format, ReaderRefusesUnknownMajorVersion) {
  const auto path = write_grid(temp_dir() / "version.hdf");
  {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t g = H5Gopen2(f, "/MetaCell", H5P_DEFAULT);
    hid_t a = H5Aopen(g, "FormatVersion", H5P_DEFAULT);
    const std::int64_t v[2] = {2, 0};
    H5Awrite(a, H5T_NATIVE_INT64, v);
    H5Aclose(a); H5Gclose(g); H5Fclose(f);
  }
  try {
    format::ContainerReader r(path);
    FAIL() << "opened a version 2 file";
  } catch (const format::FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("version 2.0 is not supported"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
  }
  EXPECT_EQ(format::verify(path).substr(0, 2), "I0");
}

TEST(Format, WriterLeavesNothingBehindOnFailureAndNeverOverwrites) {
  const auto dir = temp_dir() / "nothing";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto path = dir / "out.hdf";
  {
    format::Schema schema;
    format::ContainerWriter w(path, schema, {});
    format::MetaCell bad;
    bad.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    bad.global_ids = {0, 1, 2, 3};
    bad.cells = {{0, 1, 2, 7}};
    bad.boundary_faces = {15};
    EXPECT_THROW(w.append(bad), format::FormatError);
  }  // destroyed unfinished
  EXPECT_TRUE(fs::is_empty(dir)) << "temporary file left behind";
  std::ofstream(path) << "precious";
  format::Schema schema;
  EXPECT_THROW(format::ContainerWriter(path, schema, {}), format::FormatError);
  std::ifstream in(path);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "precious");
}

TEST(Format, DeterministicBytesApartFromCreationTime) {
  const auto dir = temp_dir();
  const auto a = write_grid(dir / "a.hdf"), b = write_grid(dir / "b.hdf");
  std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
  std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_EQ(sa.size(), sb.size());
  EXPECT_TRUE(sa == sb) << "same input and creation time must give the same bytes";
}

// Corruptions on purpose: verify names the invariant.
class Corrupt : public ::testing::Test {
 protected:
  fs::path path;
  void SetUp() override { path = write_grid(temp_dir() / "corrupt.hdf", 10, 500, format::Compression::none); }
  template <class T>
  void poke(const char* dataset, hsize_t index, T value, hid_t type) {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
    hid_t s = H5Dget_space(d);
    H5Sselect_elements(s, H5S_SELECT_SET, 1, &index);
    hsize_t one = 1;
    hid_t m = H5Screate_simple(1, &one, nullptr);
    const herr_t st = H5Dwrite(d, type, m, s, H5P_DEFAULT, &value);
    if (st < 0) H5Eprint2(H5E_DEFAULT, stderr);
    ASSERT_GE(st, 0);
    H5Sclose(m); H5Sclose(s); H5Dclose(d); H5Fclose(f);
  }
};

TEST_F(Corrupt, GoodFilePasses) { EXPECT_EQ(format::verify(path), ""); }

TEST_F(Corrupt, CellIndexOutsideItsMetaCell) {
  std::int64_t last_point = 0;
  {
    format::ContainerReader r(path);
    last_point = r.table()[1].point_offset + r.table()[1].point_count;  // a point of meta-cell 1
  }
  poke<std::int64_t>("/VTKHDF/Connectivity", 0, last_point - 1, H5T_NATIVE_INT64);
  EXPECT_EQ(format::verify(path).substr(0, 45), "I7 cell index outside its meta-cell's points:");
  format::ContainerReader again(path);
  EXPECT_THROW(again.read_metacell(0), format::FormatError);
}

TEST_F(Corrupt, TableDisagreesWithSlices) {
  poke<std::int64_t>("/MetaCell/Table/PointCount", 0, 3, H5T_NATIVE_INT64);
  EXPECT_EQ(format::verify(path).substr(0, 39), "I6 table disagrees with the slices at m");
}

TEST_F(Corrupt, TruncatedDataset) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, "/VTKHDF/Points", H5P_DEFAULT);
  hsize_t dims[2] = {10, 3};
  ASSERT_GE(H5Dset_extent(d, dims), 0);
  H5Dclose(d);
  H5Fclose(f);
  EXPECT_EQ(format::verify(path), "I4 /VTKHDF/Points is not [NumberOfStoredPoints, 3]");
}

TEST_F(Corrupt, TruncatedFile) {
  fs::resize_file(path, fs::file_size(path) / 2);
  EXPECT_EQ(format::verify(path).substr(0, 2), "I1");
  EXPECT_THROW(format::ContainerReader r(path), format::FormatError);
}

TEST_F(Corrupt, FlippedBitInACompressedChunkIsDetected) {
  const auto zpath = write_grid(temp_dir() / "bitflip.hdf", 10, 500, format::Compression::zstd);
  // Flip one bit in the middle of the largest chunk of /VTKHDF/Points.
  hid_t f = H5Fopen(zpath.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, "/VTKHDF/Points", H5P_DEFAULT);
  hsize_t nchunks = 0;
  hid_t s = H5Dget_space(d);
  H5Dget_num_chunks(d, s, &nchunks);
  haddr_t best_addr = 0;
  hsize_t best_size = 0;
  for (hsize_t c = 0; c < nchunks; ++c) {
    hsize_t off[2];
    unsigned mask;
    haddr_t addr;
    hsize_t size;
    H5Dget_chunk_info(d, s, c, off, &mask, &addr, &size);
    if (size > best_size) { best_size = size; best_addr = addr; }
  }
  H5Sclose(s); H5Dclose(d); H5Fclose(f);
  ASSERT_GT(best_size, 16u);
  {
    std::fstream io(zpath, std::ios::in | std::ios::out | std::ios::binary);
    io.seekg(static_cast<std::streamoff>(best_addr + best_size / 2));
    char byte = 0;
    io.read(&byte, 1);
    byte ^= 0x10;
    io.seekp(static_cast<std::streamoff>(best_addr + best_size / 2));
    io.write(&byte, 1);
  }
  EXPECT_EQ(format::verify(zpath).substr(0, 3), "I13");
  format::ContainerReader r(zpath);
  bool failed = false;
  for (std::int64_t i = 0; i < r.info().metacells; ++i) {
    try {
      r.read_metacell(i);
    } catch (const format::FormatError&) {
      failed = true;
    }
  }
  EXPECT_TRUE(failed) << "a flipped bit went unnoticed";
}

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The address of an object's header, and its version (H5O_INFO_HDR).
std::pair<haddr_t, unsigned> object_header(const fs::path& path, const char* name) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  H5O_info_t info{};
  EXPECT_GE(H5Oget_info_by_name2(f, name, &info, H5O_INFO_BASIC | H5O_INFO_HDR, H5P_DEFAULT), 0) << name;
  H5Fclose(f);
  return {info.addr, info.hdr.version};
}

// The bytes of the first chunk of a version-2 object header, checksum included (HDF5 file format
// specification, "Version 2 Object Header"): "OHDR", version, flags, optional times and attribute
// phase change values, the chunk's size in 1, 2, 4 or 8 bytes, the messages, the checksum.
std::size_t object_header_chunk_bytes(const std::string& bytes, haddr_t address) {
  EXPECT_EQ(bytes.substr(address, 4), "OHDR");
  const auto flags = static_cast<unsigned char>(bytes[address + 5]);
  std::size_t position = address + 6 + ((flags & 0x20) ? 16 : 0) + ((flags & 0x10) ? 4 : 0);
  const std::size_t size_bytes = std::size_t{1} << (flags & 3);
  std::uint64_t chunk = 0;
  std::memcpy(&chunk, bytes.data() + position, size_bytes);  // little-endian, like the host
  position += size_bytes;
  return position + chunk + 4 - address;
}

TEST(Format, WrittenWithMetadataChecksums) {
  const auto path = write_grid(temp_dir() / "checksums.hdf", 6, 200);
  EXPECT_EQ(file_bytes(path)[8], 3) << "superblock version";
  for (const char* name : {"/", "/MetaCell", "/VTKHDF", "/VTKHDF/Points", "/MetaCell/Table/PointCount"})
    EXPECT_EQ(object_header(path, name).second, 2u) << name;
  // The chunk checksums (zstd frames here) still hold: verify decompresses every chunk.
  EXPECT_EQ(format::verify(path), "");
}

// Every bit flip in the superblock or in an object header the reader and verify parse is refused by
// HDF5's metadata checksums, before the damaged bytes are interpreted.
TEST(Format, FlippedBitInMetadataIsRefused) {
  const auto path = write_grid(temp_dir() / "metadata.hdf", 6, 200, format::Compression::none);
  const std::string good = file_bytes(path);
  std::vector<std::pair<std::size_t, std::size_t>> ranges{{0, 48}};  // superblock version 3 with 8-byte addresses
  for (const char* name : {"/MetaCell", "/VTKHDF/Connectivity"}) {  // both parsed by the reader and verify
    const haddr_t address = object_header(path, name).first;
    ranges.emplace_back(address, object_header_chunk_bytes(good, address));
  }
  const auto flipped = temp_dir() / "flipped.hdf";
  int refused = 0;
  for (const auto& [first, count] : ranges) {
    ASSERT_GT(count, 20u);
    for (std::size_t at = first; at < first + count; ++at) {
      std::string bytes = good;
      bytes[at] = static_cast<char>(bytes[at] ^ (1 << (at % 8)));
      write_bytes(flipped, bytes);
      EXPECT_THROW(format::ContainerReader r(flipped), format::FormatError) << "byte " << at;
      EXPECT_NE(format::verify(flipped), "") << "byte " << at;
      ++refused;
    }
  }
  EXPECT_GT(refused, 100);
}

// A container in the file format HDF5 writes by default (superblock 0, no metadata checksums), as
// 1.0 writers made them: refused before HDF5 parses it.
TEST(Format, SuperblockWithoutChecksumsIsRefused) {
  const auto path = write_grid(temp_dir() / "v11.hdf", 6, 200);
  const auto old = temp_dir() / "superblock0.hdf";
  fs::remove(old);
  {
    hid_t src = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t dst = H5Fcreate(old.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    for (const char* group : {"/VTKHDF", "/MetaCell"}) EXPECT_GE(H5Ocopy(src, group, dst, group, H5P_DEFAULT, H5P_DEFAULT), 0);
    H5Fclose(dst);
    H5Fclose(src);
  }
  ASSERT_EQ(file_bytes(old)[8], 0);
  const std::string expected = "superblock version 0: not a metacell container written with metadata checksums (re-ingest it)";
  try {
    format::ContainerReader r(old);
    FAIL() << "opened a file without metadata checksums";
  } catch (const format::FormatError& e) {
    EXPECT_EQ(std::string(e.what()), old.string() + ": " + expected);
  }
  EXPECT_EQ(format::verify(old), "I1 " + expected);
}

TEST(Format, ZstdPluginServesH5dump) {
  const auto path = write_grid(temp_dir() / "dump.hdf", 6, 200);
  const std::string plugin = std::string(METACELL_BINARY_DIR) + "/hdf5-plugins";
  const auto out = temp_dir() / "dump.txt";
  run("HDF5_PLUGIN_PATH=" + plugin + " h5dump -d /VTKHDF/Points -s 0,0 -c 2,3 " + path.string() + " > " + out.string());
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(text.find("DATASET \"/VTKHDF/Points\""), std::string::npos) << text;
  EXPECT_EQ(text.find("unable"), std::string::npos) << text;
  format::ContainerReader r(path);
  const auto m = r.read_metacell(0);
  std::ostringstream first;
  first << m.points[0][0];
  EXPECT_NE(text.find("(0,0): " + first.str()), std::string::npos) << text;
  // Without the plugin path, h5dump cannot decode the chunks.
  EXPECT_NE(std::system(("HDF5_PLUGIN_PATH=/nonexistent h5dump -d /VTKHDF/Points " + path.string() + " > /dev/null 2>&1").c_str()), 0);
}

// Spec §6: reading one meta-cell's slice decompresses at most about twice its own rows.
TEST(Format, MetaCellSliceDecompressesAtMostTwiceItsBytes) {
  ConversionReport report;
  const TetMesh mesh = convert({"synthetic:30"}, {}, report);
  const auto path = temp_dir() / "chunks.hdf";
  fs::remove(path);
  preprocess::Options po;
  po.metacell_cells = 3000;
  preprocess::write_container(mesh, path, po, {}, {{"synthetic:30"}, "synthetic", "", "test", ""});
  format::ContainerReader r(path);
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  auto chunk_rows = [&](const char* name) {
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    hid_t p = H5Dget_create_plist(d);
    hsize_t c[2] = {0, 0};
    H5Pget_chunk(p, 2, c);
    H5Pclose(p);
    H5Dclose(d);
    return c[0];
  };
  const hsize_t cp = chunk_rows("/VTKHDF/Points"), cc = chunk_rows("/VTKHDF/Connectivity") / 4;
  H5Fclose(f);
  ASSERT_GT(r.info().metacells, 5);
  for (const auto& rec : r.table()) {
    auto touched = [](hsize_t first, hsize_t n, hsize_t chunk) { return ((first + n - 1) / chunk - first / chunk + 1) * chunk; };
    EXPECT_LE(touched(rec.point_offset, rec.point_count, cp), 2 * static_cast<hsize_t>(rec.point_count));
    EXPECT_LE(touched(rec.cell_offset, rec.cell_count, cc), 2 * static_cast<hsize_t>(rec.cell_count));
  }
  // And the reader's own count: decompressed bytes delivered vs stored bytes of the chunks touched.
  const auto m = r.read_metacell(0);
  EXPECT_GT(r.stats().bytes_read, 0);
  EXPECT_GT(r.stats().compressed_bytes_read, 0);
  EXPECT_LT(r.stats().compressed_bytes_read, r.stats().bytes_read);
}

TEST(Format, EmptyProvenanceListsRoundTrip) {
  ConversionReport report;
  const TetMesh mesh = convert({"synthetic:5"}, {}, report);
  const auto path = temp_dir() / "empty_prov.hdf";
  fs::remove(path);
  preprocess::write_container(mesh, path, {}, {}, {});
  format::ContainerReader r(path);
  EXPECT_TRUE(r.info().provenance.sources.empty());
  EXPECT_FALSE(r.info().provenance.creation_time.empty());
  EXPECT_EQ(format::verify(path), "");
}
