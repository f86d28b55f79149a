// Out-of-core preprocessing pieces: the stable external sort, budget-independent containers,
// boundary faces found per meta-cell, streamed refinement, and scratch clean-up.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <map>

#include <random>

#include "external_sort.hpp"
#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace metacell;

namespace {

const fs::path kDir = metacell::testing::scratch_dir("preprocess_test");

TetMesh synthetic(int n, int refine = 0) {
  ConvertOptions options;
  options.refine = refine;
  ConversionReport report;
  return convert({"synthetic:" + std::to_string(n)}, options, report);
}

struct Record {
  std::uint32_t key;
  std::uint32_t order;
};
struct ByKey {
  bool operator()(const Record& a, const Record& b) const { return a.key < b.key; }
};

std::vector<std::string> dot_entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().starts_with(".")) names.push_back(e.path().filename().string());
  return names;
}

// One folder per test: ctest runs the tests of this program as concurrent processes.
fs::path test_dir(const std::string& name) {
  const fs::path dir = kDir / name;
  fs::create_directories(dir);
  return dir;
}

fs::path write(const TetMesh& mesh, const std::string& name, std::int64_t memory_bytes, std::int64_t cells = 700) {
  const fs::path out = test_dir(name + ".d") / name;
  fs::remove(out);
  preprocess::Options options;
  options.metacell_cells = cells;
  options.memory_bytes = memory_bytes;
  preprocess::write_container(mesh, out, options, {}, {{"synthetic"}, "test", "", "test", "2026-01-01T00:00:00Z"});
  return out;
}

}  // namespace

TEST(ExternalSort, StableAndEqualToInMemorySortWhateverTheBudget) {
  std::mt19937 rng(7);
  std::vector<Record> records(200000);
  for (std::uint32_t i = 0; i < records.size(); ++i) records[i] = {static_cast<std::uint32_t>(rng() % 500), i};
  auto expected = records;
  std::stable_sort(expected.begin(), expected.end(), ByKey{});
  for (std::size_t memory : {std::size_t{1} << 14, std::size_t{1} << 16, std::size_t{64} << 20}) {
    preprocess::ScratchDir scratch(test_dir("sort"));
    preprocess::ExternalSorter<Record, ByKey> sorter(scratch, "test", memory);
    for (const auto& r : records) sorter.push(r);
    for (int replay = 0; replay < 2; ++replay) {
      std::vector<Record> got;
      sorter.for_each([&](const Record& r) { got.push_back(r); });
      ASSERT_EQ(got.size(), expected.size());
      for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].order, expected[i].order) << "memory " << memory << " at " << i;
    }
    if (memory < (std::size_t{1} << 20)) EXPECT_GT(sorter.runs(), 10u);
    else EXPECT_EQ(sorter.runs(), 0u);
  }
  EXPECT_TRUE(dot_entries(test_dir("sort")).empty());
}

TEST(OutOfCore, ContainerBytesDoNotDependOnTheBudget) {
  const TetMesh mesh = synthetic(20);
  const auto small = write(mesh, "budget_small.hdf", 1 << 16);  // many sort runs
  const auto large = write(mesh, "budget_large.hdf", std::int64_t{1} << 30);
  EXPECT_EQ(metacell::testing::read_file(small), metacell::testing::read_file(large));
  EXPECT_EQ(format::verify(small), "");
  EXPECT_TRUE(dot_entries(small.parent_path()).empty()) << "scratch left behind";
  EXPECT_TRUE(dot_entries(large.parent_path()).empty()) << "scratch left behind";
}

TEST(OutOfCore, BoundaryFlagsEqualTheGlobalFaceCount) {
  const TetMesh mesh = synthetic(14);
  const auto path = write(mesh, "faces.hdf", 1 << 16, 300);
  const auto global = preprocess::boundary_faces(mesh.tets);
  // Map each stored cell back to its input tet by its sorted global vertex ids.
  std::map<std::array<std::int64_t, 4>, std::array<std::int64_t, 4>> input;  // sorted ids -> original order
  for (const auto& t : mesh.tets) {
    auto s = t;
    std::sort(s.begin(), s.end());
    input[s] = t;
  }
  std::map<std::array<std::int64_t, 4>, std::uint8_t> global_flags;
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    auto s = mesh.tets[t];
    std::sort(s.begin(), s.end());
    global_flags[s] = global[t];
  }
  format::ContainerReader reader(path);
  std::int64_t cells = 0, boundary = 0;
  for (std::int64_t id = 0; id < reader.info().metacells; ++id) {
    const auto m = reader.read_metacell(id);
    for (std::size_t c = 0; c < m.cells.size(); ++c) {
      std::array<std::int64_t, 4> g{};
      for (std::size_t k = 0; k < 4; ++k) g[k] = m.global_ids[static_cast<std::size_t>(m.cells[c][k])];
      auto s = g;
      std::sort(s.begin(), s.end());
      ASSERT_EQ(input.at(s), g) << "cell stored with another vertex order";
      EXPECT_EQ(m.boundary_faces[c], global_flags.at(s));
      boundary += std::popcount(m.boundary_faces[c]);
      ++cells;
    }
  }
  EXPECT_EQ(cells, static_cast<std::int64_t>(mesh.tets.size()));
  EXPECT_EQ(boundary, 6 * 2 * 13 * 13);  // the cube's surface: 13x13 squares of 2 triangles per side
}

TEST(OutOfCore, StreamedRefinementEqualsInMemoryRefinement) {
  const TetMesh coarse = synthetic(6);
  const TetMesh expected = refine(coarse, 2);
  TetMesh vertices = coarse;
  preprocess::ScratchDir scratch(test_dir("refine"));
  const auto file = preprocess::refine_out_of_core(vertices, tets_of(coarse.tets), 2, scratch);
  std::vector<std::array<std::int64_t, 4>> tets;
  file->source()([&](TetBatch batch) { tets.insert(tets.end(), batch.begin(), batch.end()); });
  EXPECT_EQ(tets, expected.tets);
  EXPECT_EQ(vertices.points, expected.points);
  ASSERT_EQ(vertices.fields.size(), expected.fields.size());
  for (std::size_t f = 0; f < expected.fields.size(); ++f) EXPECT_EQ(vertices.fields[f].values, expected.fields[f].values);
}

TEST(OutOfCore, FailedWriteLeavesNoScratchAndNoOutput) {
  const TetMesh mesh = synthetic(8);
  const fs::path dir = kDir / "fail";
  fs::create_directories(dir);
  preprocess::Options options;
  options.metacell_cells = 100;
  options.scratch_dir = dir;
  // The output's folder does not exist: the writer fails after the partition and sort ran.
  EXPECT_ANY_THROW(preprocess::write_container(mesh, dir / "missing" / "out.hdf", options, {}, {}));
  EXPECT_TRUE(dot_entries(dir).empty());
  EXPECT_FALSE(fs::exists(dir / "missing"));
}

TEST(Scratch, StaleLeftoversOfDeadProcessesAreRemovedLiveOnesKept) {
  const fs::path dir = kDir / "stale";
  fs::remove_all(dir);
  fs::create_directories(dir);
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  // A pid that is not running: fork a child that exits at once and reap it.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  const std::string dead = std::string(host) + "." + std::to_string(child), live = std::string(host) + "." + std::to_string(getpid());
  fs::create_directories(dir / (".metacell-scratch." + dead + ".0"));
  metacell::testing::write_file(dir / (".metacell-scratch." + dead + ".0") / "run.1", "x");
  metacell::testing::write_file(dir / (".out.hdf.tmp." + dead + ".0"), "partial");
  fs::create_directories(dir / (".metacell-scratch." + live + ".7"));
  metacell::testing::write_file(dir / (".other.hdf.tmp.elsewhere." + std::to_string(child) + ".0"), "another host's");
  EXPECT_EQ(preprocess::remove_stale_scratch(dir), 2);
  auto left = dot_entries(dir);
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{".metacell-scratch." + live + ".7", ".other.hdf.tmp.elsewhere." + std::to_string(child) + ".0"}));
}
