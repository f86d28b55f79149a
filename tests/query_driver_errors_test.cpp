// metacell-query's refusals and failures: existing output, missing file, bad field, bad options,
// a worker that throws and a worker that is killed. (Split from query_driver_test to keep each
// program well under 30 s: every case is an mpirun.)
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
  static const fs::path dir = fs::path(METACELL_BINARY_DIR) / "test-scratch" / ("query-driver-errors-" + std::to_string(::getpid()));
  return dir;
}
fs::path container() { return work_dir() / "grid.hdf"; }

class QueryDriverErrors : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { make_container(work_dir(), container()); }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }
  static fs::path out(const std::string& name) { return work_dir() / name; }
};

}  // namespace

TEST_F(QueryDriverErrors, ExistingOutputIsKeptWithoutForce) {
  const fs::path o = out("exists.ply");
  { std::ofstream(o) << "precious"; }
  const RunResult r = run_query(work_dir(), 2, container().string() + " --iso 0.45 -o " + o.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(o), "precious");
  const RunResult forced = run_query(work_dir(), 2, container().string() + " --iso 0.45 -o " + o.string() + " --force");
  EXPECT_EQ(forced.code, 0) << forced.err;
  EXPECT_EQ(mq::read_ply(o).triangles.size(), reference_surface(container(), "f", 0.45).triangles.size());
}

TEST_F(QueryDriverErrors, MissingFileAndBadFieldAreErrors) {
  const fs::path o = out("never.ply");
  const RunResult missing = run_query(work_dir(), 2, (work_dir() / "nope.hdf").string() + " --iso 1 -o " + o.string());
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("nope.hdf"), std::string::npos) << missing.err;
  const RunResult field = run_query(work_dir(), 2, container().string() + " --iso 1 --field pressure -o " + o.string());
  EXPECT_EQ(field.code, 1);
  EXPECT_NE(field.err.find("pressure"), std::string::npos) << field.err;
  EXPECT_NE(field.err.find("f, g"), std::string::npos) << "the message should list the fields: " << field.err;
  const RunResult usage = run_query(work_dir(), 1, container().string() + " --iso 1 -o " + o.string() + " --io collective");
  EXPECT_EQ(usage.code, 2) << "collective I/O with the dynamic schedule must be refused";
  EXPECT_FALSE(fs::exists(o));
}

TEST_F(QueryDriverErrors, AFailingOrDeadWorkerLeavesNoOutput) {
  const fs::path o = out("fault.ply");
  const RunResult thrown = run_query(work_dir(), 3, container().string() + " --iso 0.45 -o " + o.string() + " --test-worker-fault throw");
  EXPECT_EQ(thrown.code, 1);
  EXPECT_NE(thrown.err.find("injected fault"), std::string::npos) << thrown.err;
  EXPECT_FALSE(fs::exists(o));
  EXPECT_TRUE(leftovers(work_dir()).empty());
  const RunResult killed = run_query(work_dir(), 3, container().string() + " --iso 0.45 -o " + o.string() + " --test-worker-fault kill");
  EXPECT_NE(killed.code, 0);
  EXPECT_FALSE(killed.err.empty());
  EXPECT_FALSE(fs::exists(o));
  EXPECT_TRUE(leftovers(work_dir()).empty()) << "scratch files must go even when a rank is killed";
}
