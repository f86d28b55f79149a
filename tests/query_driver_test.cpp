// metacell-query end to end: mpirun with 1..4 ranks, both schedules, both I/O modes, against an
// in-process reference that contours every meta-cell (not only the stabbed ones).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "query_driver_support.hpp"

using namespace query_test;  // NOLINT: test-local helpers

namespace {

// One folder per process: ctest runs each test as its own process, possibly in parallel.
fs::path work_dir() {
  static const fs::path dir = fs::path(METACELL_BINARY_DIR) / "test-scratch" / ("query-driver-" + std::to_string(::getpid()));
  return dir;
}
fs::path container() { return work_dir() / "grid.hdf"; }

class QueryDriver : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { make_container(work_dir(), container()); }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }
  static fs::path out(const std::string& name) { return work_dir() / name; }
};

}  // namespace

TEST_F(QueryDriver, EveryRankCountScheduleAndIoModeWritesTheSameBytes) {
  const double iso = 0.45;
  mq::Surface reference = reference_surface(container(), "f", iso);
  ASSERT_GT(reference.triangles.size(), 500u);
  const fs::path ref_path = out("reference.ply");
  mq::write_ply(ref_path, reference);
  const std::string expected = slurp(ref_path);

  struct Variant { int ranks; std::string options; };
  const std::vector<Variant> variants{
      {1, ""}, {2, ""}, {3, ""}, {4, ""},
      {1, "--schedule static"}, {2, "--schedule static"}, {3, "--schedule static"}, {4, "--schedule static"},
      {1, "--schedule static --io collective"}, {2, "--schedule static --io collective"},
      {3, "--schedule static --io collective"}, {4, "--schedule static --io collective"}};
  for (const Variant& v : variants) {
    const fs::path o = out("s.ply");
    fs::remove(o);
    const RunResult r = run_query(work_dir(), v.ranks, container().string() + " --iso 0.45 --field f -o " + o.string() + " " + v.options);
    ASSERT_EQ(r.code, 0) << "np " << v.ranks << " " << v.options << ": " << r.err;
    EXPECT_TRUE(slurp(o) == expected) << "np " << v.ranks << " " << v.options << ": output differs from the reference";
    EXPECT_TRUE(leftovers(work_dir()).empty()) << "scratch or temporary files left behind";
  }
}

TEST_F(QueryDriver, SeveralIsovaluesStatsAndNormals) {
  const fs::path o = out("multi.ply"), stats = out("multi.json");
  const RunResult r = run_query(work_dir(), 3, container().string() + " --iso 0.2,0.9,-5 -o " + o.string() + " --stats " + stats.string() +
                                 " --normals");
  ASSERT_EQ(r.code, 0) << r.err;
  mf::ContainerReader reader(container());
  const auto& table = reader.table();
  const std::vector<double> isos{0.2, 0.9, -5};
  const nlohmann::json j = nlohmann::json::parse(slurp(stats));
  EXPECT_EQ(j["metacells_total"], static_cast<std::int64_t>(table.size()));
  std::int64_t tets_expected = 0;
  for (std::size_t k = 0; k < isos.size(); ++k) {
    // Active = the meta-cells whose range of f holds the isovalue, counted from the table.
    std::int64_t active = 0, active_tets = 0;
    for (const auto& rec : table)
      if (rec.field_min[0] <= isos[k] && isos[k] <= rec.field_max[0]) {
        ++active;
        active_tets += rec.cell_count;
      }
    tets_expected += active_tets;
    EXPECT_EQ(j["metacells_active"][k], active) << "iso " << isos[k];
    EXPECT_EQ(j["tets_scanned_per_iso"][k], active_tets);
    const fs::path ok = out("multi_" + std::to_string(k) + ".ply");
    ASSERT_TRUE(fs::exists(ok));
    const mq::Surface got = mq::read_ply(ok);
    const mq::Surface want = reference_surface(container(), "f", isos[k]);
    EXPECT_EQ(got.points, want.points);
    EXPECT_EQ(got.triangles, want.triangles);
    EXPECT_EQ(j["triangles"][k], static_cast<std::int64_t>(want.triangles.size()));
    ASSERT_EQ(got.normals.size(), got.points.size());
    for (const auto& nrm : got.normals) EXPECT_NEAR(std::hypot(nrm[0], nrm[1], nrm[2]), 1.0, 1e-5);
  }
  EXPECT_EQ(j["metacells_active"][2], 0);  // -5 is below the field
  EXPECT_EQ(j["tets_scanned"], tets_expected);
  EXPECT_EQ(j["workers"], 2);
  std::int64_t jobs = 0, bytes = 0;
  for (const auto& w : j["per_worker"]) {
    jobs += w["jobs_taken"].get<std::int64_t>();
    bytes += w["bytes_read"].get<std::int64_t>();
    EXPECT_EQ(w["jobs"].size(), w["jobs_taken"].get<std::size_t>());
  }
  EXPECT_EQ(jobs, j["jobs"].get<std::int64_t>());
  EXPECT_EQ(bytes, j["bytes_read"].get<std::int64_t>());
  EXPECT_GT(bytes, 0);
  for (const char* phase : {"open", "stab", "read", "extract", "merge", "write", "total"})
    EXPECT_GE(j["seconds"][phase].get<double>(), 0.0) << phase;
}
