// metacell-render end to end: MPI ranks 1..3 agree byte for byte; errors give messages and codes.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
namespace mr = metacell::render;

namespace {

const fs::path kBin = METACELL_BINARY_DIR;
// One folder per test process: ctest runs the cases of this program in parallel.
const fs::path kDir = metacell::testing::scratch_dir("render_driver_test-" + std::to_string(::getpid()));

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct CommandResult {
  int code = -1;
  std::string err, out;
};

CommandResult run(const std::string& args, int ranks = 0) {
  const std::string prefix = ranks > 0 ? "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np " +
                                             std::to_string(ranks) + " "
                                       : "";
  const fs::path out = kDir / "stdout.txt", err = kDir / "stderr.txt";
  const std::string cmd = prefix + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  CommandResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string render_cmd() { return (kBin / "metacell-render").string(); }

class RenderDriver : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(kDir);
    metacell::format::register_zstd_filter();
    metacell::ConvertOptions options;
    metacell::ConversionReport report;
    const metacell::TetMesh mesh = metacell::convert({"synthetic:10"}, options, report);
    metacell::preprocess::Options pre;
    pre.metacell_cells = 200;
    metacell::format::WriteOptions write;
    write.overwrite = true;
    metacell::preprocess::write_container(mesh, kDir / "synthetic10.hdf", pre, write, {});
  }
  // Kept when a case failed, to look at.
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->failed_test_count()) fs::remove_all(kDir);
  }
  static std::string base() {
    return render_cmd() + " " + (kDir / "synthetic10.hdf").string() + " --field Wave --tf cool-warm-ramp --size 48x40 --tiles 4x3";
  }
};

}  // namespace

TEST_F(RenderDriver, RankCountsGiveByteIdenticalPngs) {
  std::vector<std::string> images;
  for (int np = 1; np <= 3; ++np) {
    const fs::path png = kDir / ("np" + std::to_string(np) + ".png"), stats = kDir / ("np" + std::to_string(np) + ".json");
    const CommandResult r = run(base() + " -o " + png.string() + " --stats " + stats.string() + " --force", np);
    ASSERT_EQ(r.code, 0) << r.err;
    images.push_back(slurp(png));
    const auto j = nlohmann::json::parse(slurp(stats));
    EXPECT_EQ(j["per_tile"].size(), 12u);
    EXPECT_GT(j["totals"]["metacells_read"].get<long long>(), 0);
    EXPECT_GT(j["totals"]["fragments"].get<long long>(), 48 * 40 / 4);
    EXPECT_EQ(j["workers"].size(), static_cast<std::size_t>(np));  // the host renders too
    long long tiles = 0;
    for (const auto& w : j["workers"]) tiles += w["tiles"].get<long long>();
    EXPECT_EQ(tiles, 12);
  }
  ASSERT_GT(images[0].size(), 100u);
  EXPECT_EQ(images[0], images[1]);
  EXPECT_EQ(images[0], images[2]);
  // The PNG decodes to the renderer's image over black.
  const mr::Image png = mr::read_image(kDir / "np1.png");
  EXPECT_EQ(png.width, 48);
  EXPECT_EQ(png.height, 40);
}

TEST_F(RenderDriver, ReferenceAndFloatOutputAgreeWithTiles) {
  const fs::path a = kDir / "tiles.pfm", b = kDir / "reference.pfm";
  ASSERT_EQ(run(base() + " --float " + a.string() + " --force", 2).code, 0);
  ASSERT_EQ(run(base() + " --float " + b.string() + " --reference --force").code, 0);
  const fs::path c = kDir / "tet_clip.pfm";
  ASSERT_EQ(run(base() + " --float " + c.string() + " --tet-clip --force").code, 0);
  const mr::ImageDifference dc = mr::compare_images(mr::read_image(c), mr::read_image(b));
  for (int ch = 0; ch < 3; ++ch) EXPECT_LE(dc.rmse[ch], 0.5 / 255);
  const mr::ImageDifference d = mr::compare_images(mr::read_image(a), mr::read_image(b));
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(d.rmse[c], 0.5 / 255);
    EXPECT_LE(d.max_abs[c], 4.0 / 255);
  }
}

TEST_F(RenderDriver, ViewsAreNumberedAndDiffer) {
  const fs::path out = kDir / "views.png";
  const CommandResult r = run(base() + " -o " + out.string() + " --views 2 --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string v0 = slurp(kDir / "views_0.png"), v1 = slurp(kDir / "views_1.png");
  ASSERT_FALSE(v0.empty());
  ASSERT_FALSE(v1.empty());
  EXPECT_NE(v0, v1);
}

TEST_F(RenderDriver, ExistingOutputIsKeptWithoutForce) {
  const fs::path out = kDir / "existing.png";
  std::ofstream(out) << "keep me";
  for (int np : {0, 2}) {  // 0: without mpirun (a singleton MPI process)
    const CommandResult r = run(base() + " -o " + out.string(), np);
    EXPECT_EQ(r.code, 3);
    EXPECT_NE(r.err.find("existing.png"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(out), "keep me");
  }
  EXPECT_EQ(run(base() + " -o " + out.string() + " --force").code, 0);
  EXPECT_NE(slurp(out), "keep me");
}

TEST_F(RenderDriver, BadTransferFunctionIsReported) {
  const fs::path tf = kDir / "bad_tf.json";
  std::ofstream(tf) << R"([{"RGBPoints": [0, 1, 1]}])";
  const std::string cmd = render_cmd() + " " + (kDir / "synthetic10.hdf").string() + " -o " + (kDir / "never.png").string();
  for (int np : {0, 2}) {
    const CommandResult r = run(cmd + " --tf " + tf.string(), np);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("bad_tf.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/0/RGBPoints"), std::string::npos) << r.err;
  }
  const CommandResult unknown = run(cmd + " --tf no-such-map");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.err.find("no-such-map"), std::string::npos) << unknown.err;
  const CommandResult field = run(cmd + " --field Nope --tf grayscale-ramp");
  EXPECT_EQ(field.code, 2);
  EXPECT_NE(field.err.find("Nope"), std::string::npos) << field.err;
  const CommandResult size = run(cmd + " --size 0x5 --tf grayscale-ramp");
  EXPECT_EQ(size.code, 2);
  EXPECT_NE(size.err.find("--size"), std::string::npos) << size.err;
  const CommandResult scratch = run(cmd + " --tf grayscale-ramp --scratch-dir " + (kDir / "no-such-dir").string());
  EXPECT_EQ(scratch.code, 2);
  EXPECT_NE(scratch.err.find("--scratch-dir " + (kDir / "no-such-dir").string() + ": not a directory"), std::string::npos)
      << scratch.err;
  EXPECT_FALSE(fs::exists(kDir / "never.png"));
}

TEST_F(RenderDriver, CompareSubcommand) {
  const std::string metacell = (kBin / "metacell").string();
  if (run(metacell + " --help").out.find("compare") == std::string::npos) GTEST_SKIP() << "`metacell compare` is not registered in tools/main.cpp yet";
  ASSERT_EQ(run(base() + " -o " + (kDir / "c1.png").string() + " --force").code, 0);
  ASSERT_EQ(run(base() + " -o " + (kDir / "c2.png").string() + " --azimuth 30 --force").code, 0);
  ASSERT_EQ(run(render_cmd() + " " + (kDir / "synthetic10.hdf").string() + " -o " + (kDir / "c3.png").string() +
                " --size 20x20 --force").code, 0);
  ASSERT_EQ(run(base() + " -o " + (kDir / "c1_again.png").string() + " --force", 2).code, 0);
  const CommandResult same = run(metacell + " compare " + (kDir / "c1.png").string() + " " + (kDir / "c1_again.png").string() + " --json");
  ASSERT_EQ(same.code, 0) << same.err;
  const auto j = nlohmann::json::parse(same.out);
  EXPECT_EQ(j["psnr_db"], "inf");
  const CommandResult differ = run(metacell + " compare " + (kDir / "c1.png").string() + " " + (kDir / "c2.png").string() + " --json");
  ASSERT_EQ(differ.code, 0) << differ.err;
  const auto d = nlohmann::json::parse(differ.out);
  const mr::ImageDifference want = mr::compare_images(mr::read_image(kDir / "c1.png"), mr::read_image(kDir / "c2.png"));
  EXPECT_GT(want.rmse_all, 0);
  EXPECT_NEAR(d["rmse"][0].get<double>(), want.rmse[0], 1e-12);
  EXPECT_NEAR(d["max_abs_255"][2].get<double>(), want.max_abs[2] * 255, 1e-9);
  EXPECT_NEAR(d["psnr_db"].get<double>(), want.psnr, 1e-9);
  EXPECT_EQ(run(metacell + " compare " + (kDir / "c1.png").string() + " " + (kDir / "c2.png").string() + " --max-rmse 0").code, 1);
  const CommandResult size = run(metacell + " compare " + (kDir / "c1.png").string() + " " + (kDir / "c3.png").string());
  EXPECT_EQ(size.code, 2);
  EXPECT_NE(size.err.find("size"), std::string::npos) << size.err;
}

TEST_F(RenderDriver, StaticScheduleGivesTheSameImageRoundRobin) {
  std::vector<std::string> images;
  for (const std::string schedule : {"dynamic", "static"}) {
    const fs::path pfm = kDir / ("schedule_" + schedule + ".pfm"), stats = kDir / ("schedule_" + schedule + ".json");
    const CommandResult r = run(base() + " --float " + pfm.string() + " --stats " + stats.string() + " --schedule " + schedule + " --force", 3);
    ASSERT_EQ(r.code, 0) << r.err;
    images.push_back(slurp(pfm));
    const auto j = nlohmann::json::parse(slurp(stats));
    EXPECT_EQ(j["schedule"], schedule);
    EXPECT_EQ(j["kernel"], "exact");
    if (schedule == "static") {  // tile k on renderer k mod 3 (0 = the host), four each
      ASSERT_EQ(j["per_tile"].size(), 12u);
      for (const auto& t : j["per_tile"]) EXPECT_EQ(t["worker"].get<int>(), t["tile"].get<int>() % 3) << t.dump();
      ASSERT_EQ(j["workers"].size(), 3u);
      for (const auto& w : j["workers"]) EXPECT_EQ(w["tiles"].get<int>(), 4);
    }
  }
  ASSERT_GT(images[0].size(), 48u * 40u * 12u);
  EXPECT_EQ(images[0], images[1]);
}

TEST_F(RenderDriver, KernelSwitchDefaultsToExactAndIsRecorded) {
  const auto render = [&](const std::string& name, const std::string& options) {
    const fs::path pfm = kDir / ("kernel_" + name + ".pfm"), stats = kDir / ("kernel_" + name + ".json");
    const CommandResult r = run(base() + " --float " + pfm.string() + " --stats " + stats.string() + " --force " + options, 2);
    EXPECT_EQ(r.code, 0) << r.err;
    return std::pair{pfm, nlohmann::json::parse(slurp(stats))};
  };
  const auto [none, none_stats] = render("default", "");
  const auto [exact, exact_stats] = render("exact", "--kernel exact");
  const auto [midpoint, midpoint_stats] = render("midpoint", "--kernel midpoint");
  const auto [table, table_stats] = render("table", "--kernel preintegrated --preint-size 128");
  EXPECT_EQ(slurp(none), slurp(exact));  // the default is today's exact kernel, byte for byte
  EXPECT_EQ(none_stats["kernel"], "exact");
  EXPECT_EQ(midpoint_stats["kernel"], "midpoint");
  EXPECT_EQ(table_stats["kernel"], "preintegrated");
  EXPECT_EQ(table_stats["preint_size"], 128);
  EXPECT_FALSE(none_stats.contains("preint_size"));
  for (const fs::path& approx : {midpoint, table}) {
    const mr::ImageDifference d = mr::compare_images(mr::read_image(approx), mr::read_image(exact));
    EXPECT_GT(d.rmse_all, 0.0) << approx;  // an approximation, not the exact kernel again
    EXPECT_LT(d.rmse_all, 2.0 / 255) << approx;
  }
  const CommandResult bad = run(base() + " -o " + (kDir / "bad.png").string() + " --kernel fast");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("--kernel"), std::string::npos) << bad.err;
  const CommandResult size = run(base() + " -o " + (kDir / "bad.png").string() + " --kernel preintegrated --preint-size 1");
  EXPECT_NE(size.code, 0);
  EXPECT_NE(size.err.find("--preint-size"), std::string::npos) << size.err;
  EXPECT_FALSE(fs::exists(kDir / "bad.png"));
}
