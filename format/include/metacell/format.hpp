// metacell/format.hpp — the HDF5 container (spec/container.md, version 1.0).
//
// A container holds a tetrahedral mesh split into meta-cells. Every meta-cell is one contiguous
// slice of every /VTKHDF dataset, so reading one meta-cell is one hyperslab per dataset. The
// project's own group /MetaCell carries the meta-cell table, the BBIO tree of every point field,
// the per-cell boundary-face flags and provenance.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <mpi.h>

namespace metacell::format {

inline constexpr int kVersionMajor = 1;
inline constexpr int kVersionMinor = 1;

// Any problem with a container: the message names the file and the object or invariant.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Compression { none, deflate, zstd };
enum class Precision { float32, float64 };

struct FieldSchema {
  std::string name;
  std::string units;  // empty when unknown
  Precision precision = Precision::float32;
};

// What is fixed before the first meta-cell is appended.
struct Schema {
  Precision point_precision = Precision::float32;
  std::vector<FieldSchema> fields;
  std::int64_t chunk_points = 4096;  // rows per chunk of point datasets
  std::int64_t chunk_cells = 4096;   // rows per chunk of cell datasets
};

struct WriteOptions {
  Compression compression = Compression::zstd;
  int level = 3;  // zstd 1..22, deflate 1..9
  bool shuffle = true;
  bool overwrite = false;  // replace an existing output
};

struct Provenance {
  std::vector<std::string> sources;  // input file names
  std::string converter;             // which reader produced the mesh
  std::string options;               // command line / options used
  std::string tool_version;
  std::string creation_time;  // ISO 8601 UTC; filled in by the writer when empty
};

// One self-contained meta-cell: local points (with their global ids) and local cells.
struct MetaCell {
  std::vector<std::array<double, 3>> points;
  std::vector<std::int64_t> global_ids;           // one per local point, strictly increasing
  std::vector<std::array<std::int32_t, 4>> cells;  // local point indices, positively oriented
  std::vector<std::uint8_t> boundary_faces;       // per cell: bit f = face opposite vertex f is on the boundary
  std::vector<std::vector<double>> fields;        // [field][local point]
};

struct Bounds {
  std::array<double, 3> min{0, 0, 0};
  std::array<double, 3> max{0, 0, 0};
};

// One row of the meta-cell table.
struct MetaCellRecord {
  std::int64_t point_offset = 0;
  std::int64_t point_count = 0;
  std::int64_t cell_offset = 0;
  std::int64_t cell_count = 0;
  Bounds bounds;
  std::vector<double> field_min;  // [field]
  std::vector<double> field_max;  // [field]
};

// The BBIO tree of one field, in its stored form (spec §5). Nodes are numbered in block order:
// block b holds nodes [b*nodes_per_block, (b+1)*nodes_per_block); node 0 is the root.
struct BBIONode {
  double split = 0;
  std::int64_t left = -1;   // child node holding intervals entirely below split, -1 if none
  std::int64_t right = -1;  // child node holding intervals entirely above split, -1 if none
  std::int64_t entry_offset = 0;
  std::int64_t entry_count = 0;  // 0 marks a padding slot
};
// Row j of a node's entries holds the j-th interval by increasing lo AND the j-th by decreasing hi.
struct BBIOEntry {
  double lo = 0;
  std::int64_t lo_metacell = -1;
  double hi = 0;
  std::int64_t hi_metacell = -1;
};
struct BBIOTree {
  std::int64_t nodes_per_block = 63;
  std::int64_t entries_per_block = 256;
  std::vector<BBIONode> nodes;
  std::vector<BBIOEntry> entries;
};

// Stabbing by walking a tree held in memory (the writer's view; readers use ContainerReader::stab).
std::vector<std::int64_t> stab(const BBIOTree& tree, double value);

// Writes a container to a temporary name next to `path`; finish() renames it into place.
// Destroying an unfinished writer removes the temporary file: no partial output is ever left.
class ContainerWriter {
 public:
  ContainerWriter(std::filesystem::path path, Schema schema, WriteOptions options);
  ~ContainerWriter();
  ContainerWriter(const ContainerWriter&) = delete;
  ContainerWriter& operator=(const ContainerWriter&) = delete;

  // Meta-cells are appended in id order. Returns the id given to this one.
  std::int64_t append(const MetaCell& metacell);
  const std::vector<MetaCellRecord>& table() const;
  // The BBIO tree of field `field` (index into Schema::fields); required for every field.
  void set_index(std::size_t field, BBIOTree tree);
  // Number of distinct global points (stored points count duplicates across meta-cells).
  void finish(const Provenance& provenance, std::int64_t distinct_points);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

enum class IoMode { serial, independent, collective };

struct OpenOptions {
  IoMode io = IoMode::serial;
  MPI_Comm comm = MPI_COMM_SELF;  // used by independent and collective MPI-IO
};

struct FieldInfo {
  std::string name;
  std::string units;
  Precision precision = Precision::float32;
  double min = 0;
  double max = 0;
};

struct ContainerInfo {
  std::array<int, 2> version{0, 0};
  std::int64_t stored_points = 0;    // rows of /VTKHDF/Points
  std::int64_t distinct_points = 0;  // distinct global ids
  std::int64_t cells = 0;
  std::int64_t metacells = 0;
  Precision point_precision = Precision::float32;
  Bounds bounds;
  std::vector<FieldInfo> fields;
  Provenance provenance;
  std::string compression;  // "zstd", "deflate" or "none"
};

struct ReadStats {
  std::int64_t metacells_read = 0;
  std::int64_t bytes_read = 0;          // decompressed bytes of the hyperslabs delivered
  std::int64_t compressed_bytes_read = 0;  // stored bytes of the chunks those hyperslabs touch
  std::int64_t bbio_blocks_read = 0;    // node blocks + entry blocks touched by stab()
  std::int64_t bbio_bytes_read = 0;
};

// Selects which point fields read_metacell() delivers; empty = all.
using FieldSelection = std::vector<std::size_t>;

class ContainerReader {
 public:
  // Opens read-only. Refuses an unknown major version with a FormatError naming both versions.
  ContainerReader(const std::filesystem::path& path, OpenOptions options = {});
  ~ContainerReader();
  ContainerReader(ContainerReader&&) noexcept;
  ContainerReader& operator=(ContainerReader&&) noexcept;

  const ContainerInfo& info() const;
  const std::vector<MetaCellRecord>& table() const;
  std::size_t field_index(const std::string& name) const;  // throws FormatError naming the choices

  // In collective mode every rank of the communicator calls together; a rank with nothing to read
  // passes std::nullopt and receives an empty meta-cell.
  MetaCell read_metacell(std::optional<std::int64_t> id, const FieldSelection& fields = {});

  // Ids of the meta-cells whose [min, max] of `field` contains `value`, ascending, found by
  // reading only the BBIO blocks on the search path.
  std::vector<std::int64_t> stab(std::size_t field, double value);
  BBIOTree read_index(std::size_t field);

  const ReadStats& stats() const;
  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Checks every invariant of spec/container.md. Returns an empty string when the file is good,
// otherwise the first broken invariant, named as in the spec (e.g. "I7 cell index outside its
// meta-cell's points: meta-cell 3, cell 12").
std::string verify(const std::filesystem::path& path);

// What a container's datasets hold uncompressed (raw) and occupy on disk (stored).
struct StorageSummary {
  std::int64_t raw_bytes = 0;
  std::int64_t stored_bytes = 0;
  std::int64_t file_bytes = 0;
  std::int64_t datasets = 0;
};
StorageSummary storage_summary(const std::filesystem::path& path);

// Registers the zstd filter (id 32015) with the HDF5 library of this process. Idempotent.
void register_zstd_filter();

// Tells the C allocator to keep freed memory for reuse (see allocator.cpp): drivers that read
// meta-cell after meta-cell call it once at start.
void reuse_freed_memory();

// Peak resident memory of this process so far (getrusage), in bytes.
std::int64_t peak_rss_bytes();

// First thing in main: restarts the process once with glibc's transparent-huge-page tunable set,
// unless GLIBC_TUNABLES already names it (see allocator.cpp). Returns only when no restart happened.
void use_huge_pages(char** argv);

// Before MPI_Init: Open MPI's ob1 point-to-point layer unless OMPI_MCA_pml is set (see
// mpi_startup.cpp: the drivers send only small control messages).
void prefer_lean_mpi_startup();

// After MPI_Init: undoes Open MPI's default one-core pin of small runs (the drivers are
// multi-threaded) unless the user chose a binding (see mpi_startup.cpp).
void release_default_core_binding();

// MPI_Iprobe / MPI_Test in a loop with sleeps doubling to 0.5 ms instead of Open MPI's busy wait
// (mpi_waits.cpp); return the MPI error code.
int probe_politely(int source, int tag, MPI_Comm comm, MPI_Status& status);
int wait_politely(MPI_Request& request);

}  // namespace metacell::format
