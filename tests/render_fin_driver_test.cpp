// metacell-render on Blunt Fin (issue 6, acceptance 2-4), with the benchmark transfer function and
// default camera of ../shared/bench: the same image for every rank count and tiling; B1 (refined
// once) as B0; opacity scaled x1e6 and x1e-6, a camera close to and inside the mesh, and the 77
// zero-volume tets against the reference within RMSE 0.5/255 per channel and 4/255 per pixel; an
// invisible scalar range reads fewer meta-cells and changes no pixel. Images are 256x256, or
// 128x128 where many renders or B1 would make the test slow (the bounds hold at 512x512 as well).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "metacell/format.hpp"

#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "render_test_support.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
namespace mr = metacell::render;

namespace {

const fs::path kBin = METACELL_BINARY_DIR;
const fs::path kData = METACELL_SHARED_DATA;
const fs::path kPreset = fs::path(METACELL_SHARED_DATA).parent_path() / "bench" / "bluntfin_density.json";
// One folder per test process: ctest runs the cases of this program in parallel.
const fs::path kDir = metacell::testing::scratch_dir("render_fin_driver_test-" + std::to_string(::getpid()));

struct CommandResult {
  int code = -1;
  std::string err;
};

CommandResult run(const std::string& args, int ranks = 0) {
  const std::string prefix = ranks > 0 ? "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np " +
                                             std::to_string(ranks) + " "
                                       : "";
  const fs::path err = kDir / "stderr.txt";
  const int status = std::system((prefix + args + " >/dev/null 2>" + err.string()).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, metacell::testing::read_file(err)};
}

// `metacell ingest` of Blunt Fin's Density, as README.md and ../shared/bench describe B0 and B1.
fs::path ingest(const std::string& name, const std::string& options) {
  const fs::path out = kDir / name;
  const CommandResult r = run((kBin / "metacell").string() + " ingest " + (kData / "bluntfinxyz.bin").string() + " " +
                              (kData / "bluntfinq.bin").string() + " --field Density --force -o " + out.string() + " " + options);
  EXPECT_EQ(r.code, 0) << r.err;
  return out;
}

// Renders `container` to a PFM (and stats JSON) with the bench preset unless `extra` names another
// --tf; 256x256 unless `extra` gives --size.
fs::path render(const fs::path& container, const std::string& name, const std::string& extra, int ranks = 0) {
  const fs::path pfm = kDir / (name + ".pfm");
  const std::string tf = extra.find("--tf ") == std::string::npos ? " --tf " + kPreset.string() : "";
  const std::string size = extra.find("--size ") == std::string::npos ? " --size 256x256" : "";
  const CommandResult r = run((kBin / "metacell-render").string() + " " + container.string() + " --field Density" + tf +
                                  size + " --force --float " + pfm.string() + " --stats " +
                                  (kDir / (name + ".json")).string() + " " + extra,
                              ranks);
  EXPECT_EQ(r.code, 0) << name << ": " << r.err;
  return pfm;
}

nlohmann::json stats(const std::string& name) {
  return nlohmann::json::parse(metacell::testing::read_file(kDir / (name + ".json")));
}

// RGB over black, as the PFM holds it.
mr::ImageDifference expect_close(const fs::path& a, const fs::path& b, const std::string& what) {
  return metacell::testing::expect_close(mr::read_image(a), mr::read_image(b), what);
}

struct Summary {
  std::size_t non_finite = 0;
  double mean = 0, min = 0, max = 0;  // over the RGB values
};

Summary summarize(const mr::Image& image) {
  Summary s;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -s.min;
  std::size_t n = 0;
  for (std::size_t i = 0; i < image.rgba.size(); ++i) {
    if (i % 4 == 3) continue;
    const double v = image.rgba[i];
    if (!std::isfinite(v)) {
      ++s.non_finite;
      continue;
    }
    s.mean += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
    ++n;
  }
  s.mean /= static_cast<double>(std::max<std::size_t>(n, 1));
  return s;
}

// How many tets of the container contain `p` strictly inside.
int tets_holding(const fs::path& container, const mr::Vec3& p) {
  metacell::format::register_zstd_filter();
  metacell::format::ContainerReader reader(container);
  int found = 0;
  for (std::int64_t id = 0; id < reader.info().metacells; ++id) {
    const metacell::format::MetaCell m = reader.read_metacell(id, {0});
    for (const auto& cell : m.cells) {
      const auto v = [&](int k) { return m.points[static_cast<std::size_t>(cell[static_cast<std::size_t>(k)])]; };
      const double whole = metacell::signed_volume6(v(0), v(1), v(2), v(3));
      bool in = whole != 0;
      for (int k = 0; k < 4 && in; ++k) {
        std::array<std::array<double, 3>, 4> q{v(0), v(1), v(2), v(3)};
        q[static_cast<std::size_t>(k)] = p;
        in = metacell::signed_volume6(q[0], q[1], q[2], q[3]) / whole > 0;
      }
      found += in ? 1 : 0;
    }
  }
  return found;
}

void write_camera(const fs::path& file, const mr::Camera& c) {
  nlohmann::json j;
  j["position"] = c.position;
  j["focal_point"] = c.focal_point;
  j["view_up"] = c.view_up;
  j["view_angle"] = c.view_angle;
  j["orthographic"] = c.orthographic;
  j["parallel_scale"] = c.parallel_scale;
  std::ofstream(file) << j.dump();
}

// The bench preset with no attenuation for Density <= 1.2 (the low half of the range: whole
// meta-cells of the free stream fall inside it).
fs::path low_range_invisible_preset() {
  const fs::path file = kDir / "low_range_invisible.json";
  std::ofstream(file) << R"([{"Name": "Blunt Fin density, low range invisible", "ColorSpace": "RGB",
    "RGBPoints": [0.1926, 0.230, 0.299, 0.754, 1.0, 0.865, 0.865, 0.865, 4.9775, 0.706, 0.016, 0.150],
    "Points": [0.1926, 0.0, 0.5, 0.0, 1.2, 0.0, 0.5, 0.0, 1.6, 0.4, 0.5, 0.0, 4.9775, 1.0, 0.5, 0.0]}])";
  return file;
}

// The containers and images go once the process's tests have passed (kept for a look otherwise).
class RemoveScratchOnSuccess : public ::testing::Environment {
 public:
  void TearDown() override {
    if (::testing::UnitTest::GetInstance()->Passed()) fs::remove_all(kDir);
  }
};
// GoogleTest takes ownership of the environment.
const auto* const kCleanUp = ::testing::AddGlobalTestEnvironment(std::make_unique<RemoveScratchOnSuccess>().release());

}  // namespace

// 92 meta-cells (many seams in every tile); -np 1 is one process, 2..4 a host (rendering too) and
// 1..3 workers.
// 128x128 keeps the eight renders quick.
TEST(RenderBluntFin, SameImageForEveryRankCountAndTiling) {
  const fs::path b0 = ingest("b0_small_metacells.hdf", "--metacell-size 2048");
  const std::string first = metacell::testing::read_file(render(b0, "np1", "--size 128x128 --tiles 4x3", 1));
  ASSERT_GT(first.size(), 128u * 128 * 12);
  for (int np = 2; np <= 4; ++np) {
    const std::string name = "np" + std::to_string(np);
    EXPECT_EQ(metacell::testing::read_file(render(b0, name, "--size 128x128 --tiles 4x3", np)), first) << name;
    EXPECT_EQ(stats(name)["workers"].size(), static_cast<std::size_t>(np)) << name;
  }
  for (const std::string tiles : {"1x1", "7x5", "16x16"}) {
    const std::string name = "tiles" + tiles;
    EXPECT_EQ(metacell::testing::read_file(render(b0, name, "--size 128x128 --tiles " + tiles, 3)), first) << name;
    EXPECT_EQ(stats(name)["per_tile"].size(), static_cast<std::size_t>(tiles == "1x1" ? 1 : tiles == "7x5" ? 35 : 256));
  }
  expect_close(kDir / "np1.pfm", render(b0, "reference", "--size 128x128 --reference"), "B0 (2048-cell meta-cells) vs reference");
  EXPECT_GT(summarize(mr::read_image(kDir / "np1.pfm")).mean, 0.02);
}

// Regular refinement keeps the field (midpoints take the edge average, which is the linear
// interpolant), so B1 must render as B0: seams between 46 meta-cells instead of 6 and eight times
// the tets leave no trace. At 128x128 (the RMSE is ~1e-8 at 128, 256 and 512 alike: float rounding).
TEST(RenderBluntFin, RefinedOnceRendersAsUnrefined) {
  // The same meta-cell size for both, so B1 has 8x the meta-cells (and seams) of B0.
  const fs::path b0 = ingest("b0_32k.hdf", "--metacell-size 32768"), b1 = ingest("b1_32k.hdf", "--refine 1 --metacell-size 32768");
  const fs::path i0 = render(b0, "b0", "--size 128x128 --tiles 2x1", 3), i1 = render(b1, "b1", "--size 128x128 --tiles 2x1", 3);
  EXPECT_GT(stats("b1")["totals"]["metacells_read"].get<long long>(), stats("b0")["totals"]["metacells_read"].get<long long>());
  const mr::ImageDifference d = mr::compare_images(mr::read_image(i1), mr::read_image(i0));
  std::printf("B1 vs B0: rmse %.3g %.3g %.3g, max %.3g %.3g %.3g (0..1 units)\n", d.rmse[0], d.rmse[1], d.rmse[2],
              d.max_abs[0], d.max_abs[1], d.max_abs[2]);
  for (int c = 0; c < 3; ++c) EXPECT_LE(d.rmse[c], 1e-3) << "channel " << c;
  EXPECT_GT(summarize(mr::read_image(i0)).mean, 0.02);
  expect_close(i0, render(b0, "b0_reference", "--size 128x128 --reference"), "B0 vs reference");
}

// Near-opaque (every ray stops in its first tets) and near-transparent. The thin image is also
// compared after scaling it by 1e6, so agreement is not merely two black images.
TEST(RenderBluntFin, OpacityScaledByOneMillionEitherWay) {
  const fs::path b0 = ingest("b0.hdf", "");
  const fs::path dense = render(b0, "dense", "--opacity-scale 1e6 --tiles 2x2", 3);
  const fs::path dense_ref = render(b0, "dense_ref", "--opacity-scale 1e6 --reference");
  EXPECT_EQ(stats("dense")["opacity_scale"].get<double>(), 1e6);
  expect_close(dense, dense_ref, "opacity x1e6 vs reference");
  const fs::path thin = render(b0, "thin", "--opacity-scale 1e-6 --tiles 2x2", 3);
  const fs::path thin_ref = render(b0, "thin_ref", "--opacity-scale 1e-6 --reference");
  expect_close(thin, thin_ref, "opacity x1e-6 vs reference");
  mr::Image a = mr::read_image(thin), b = mr::read_image(thin_ref);
  for (mr::Image* image : {&a, &b})
    for (float& v : image->rgba) v *= 1e6f;
  const Summary dense_summary = summarize(mr::read_image(dense)), thin_summary = summarize(b);
  EXPECT_EQ(dense_summary.non_finite, 0u);
  EXPECT_EQ(summarize(a).non_finite, 0u);
  EXPECT_GT(dense_summary.mean, 0.1);    // the fin and the shock, opaque
  EXPECT_GT(thin_summary.max, 0.05);     // x1e6: contrast to compare
  EXPECT_LT(summarize(mr::read_image(thin)).max, 1e-5);  // unscaled: near transparent
  const mr::ImageDifference d = mr::compare_images(a, b);
  std::printf("opacity x1e-6 scaled by 1e6: rmse %.3g %.3g %.3g /255, max %.3g %.3g %.3g /255\n", d.rmse[0] * 255,
              d.rmse[1] * 255, d.rmse[2] * 255, d.max_abs[0] * 255, d.max_abs[1] * 255, d.max_abs[2] * 255);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(d.rmse[c], 0.5 / 255 * thin_summary.max) << c;
    EXPECT_LE(d.max_abs[c], 4.0 / 255 * thin_summary.max) << c;
  }
  const CommandResult bad = run((kBin / "metacell-render").string() + " " + b0.string() + " --tf " + kPreset.string() +
                                " --opacity-scale 0 -o " + (kDir / "never.png").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--opacity-scale"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(kDir / "never.png"));
}

// Zoomed 4x (the mesh overflows the view, boxes reach close to the eye) and an eye inside the
// flow domain looking at the fin: finite and within the bounds of the reference.
TEST(RenderBluntFin, CameraCloseToAndInsideTheMesh) {
  const fs::path b0 = ingest("b0.hdf", "");
  const std::string close = "--zoom 4 --azimuth 30 --size 128x128";
  expect_close(render(b0, "close", close + " --tiles 3x3", 3), render(b0, "close_ref", close + " --reference"),
               "zoom 4 vs reference");
  mr::Camera inside;
  inside.position = {9, 4, 2.5};
  inside.focal_point = {0, 1, 1};
  inside.view_up = {0, 0, 1};
  inside.view_angle = 60;
  write_camera(kDir / "camera_inside.json", inside);
  // 128x128 here: near the eye every face covers many pixels.
  const std::string camera = "--camera " + (kDir / "camera_inside.json").string() + " --size 128x128";
  const fs::path image = render(b0, "inside", camera + " --tiles 3x3", 3);
  expect_close(image, render(b0, "inside_ref", camera + " --reference"), "camera inside vs reference");
  const Summary s = summarize(mr::read_image(image));
  EXPECT_EQ(s.non_finite, 0u);
  EXPECT_GT(s.mean, 0.02);
  EXPECT_EQ(tets_holding(b0, inside.position), 1);
}

// Acceptance 4: Density <= 1.2 invisible. Its meta-cells are skipped unread (fewer reads and
// bytes), and not a single value of the image changes against reading them all.
TEST(RenderBluntFin, InvisibleRangeReadsFewerMetaCellsAndChangesNothing) {
  const fs::path b0 = ingest("b0_small_metacells.hdf", "--metacell-size 2048");
  const std::string tf = "--tf " + low_range_invisible_preset().string();
  const fs::path skipped = render(b0, "skipped", tf + " --tiles 4x4", 3);
  const fs::path all = render(b0, "all", tf + " --tiles 4x4 --read-invisible", 3);
  const auto s = stats("skipped")["totals"], a = stats("all")["totals"];
  std::printf("meta-cells read: %lld skipping (%lld invisible), %lld reading all; bytes %lld vs %lld\n",
              s["metacells_read"].get<long long>(), s["metacells_invisible"].get<long long>(),
              a["metacells_read"].get<long long>(), s["bytes_read"].get<long long>(), a["bytes_read"].get<long long>());
  EXPECT_GT(s["metacells_invisible"].get<long long>(), 0);
  EXPECT_EQ(a["metacells_invisible"].get<long long>(), 0);
  EXPECT_EQ(s["metacells_read"].get<long long>() + s["metacells_invisible"].get<long long>(), a["metacells_read"].get<long long>());
  EXPECT_LT(s["bytes_read"].get<long long>(), a["bytes_read"].get<long long>());
  EXPECT_EQ(metacell::testing::read_file(skipped), metacell::testing::read_file(all));
  expect_close(skipped, render(b0, "invisible_ref", tf + " --reference"), "low range invisible vs reference");
  EXPECT_GT(summarize(mr::read_image(skipped)).mean, 0.01);
  // The bench preset hides only (0.9, 1.2): exactly the meta-cells whose range lies inside it.
  render(b0, "bench", "--tiles 4x4", 3);
  metacell::format::ContainerReader reader(b0);
  const std::size_t density = reader.field_index("Density");
  long long inside = 0;
  for (const auto& rec : reader.table()) inside += rec.field_min[density] > 0.9 && rec.field_max[density] < 1.2 ? 1 : 0;
  // Totals count per tile, and a meta-cell may overlap several tiles.
  const long long invisible = stats("bench")["totals"]["metacells_invisible"].get<long long>();
  EXPECT_EQ(invisible > 0, inside > 0);
  EXPECT_GE(invisible, inside);
}

// Blunt Fin's grid collapses at 39 coincident point pairs. Without merging them (the converter
// merges and drops what collapses) the tets there have zero volume; rendered from a container,
// they give no NaN and agree with the reference, and with B0.
TEST(RenderBluntFin, ZeroVolumeTetsOfTheCollapsedGrid) {
  metacell::ConvertOptions options;
  options.fields = {"Density"};
  metacell::ConversionReport report;
  const metacell::CellMesh cells = metacell::read_cells({kData / "bluntfinxyz.bin", kData / "bluntfinq.bin"}, options, report);
  metacell::TetMesh mesh = metacell::tetrahedralize(cells, report);
  metacell::orient_and_classify(mesh, report);
  std::int64_t flat = 0;
  for (const auto& t : mesh.tets) {
    const auto p = [&](int k) { return mesh.points[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])]; };
    const double v = metacell::signed_volume6(p(0), p(1), p(2), p(3));
    flat += v == 0 ? 1 : 0;
  }
  std::printf("zero-volume tets kept: %lld of %zu\n", static_cast<long long>(flat), mesh.tets.size());
  EXPECT_GE(flat, 77);
  EXPECT_EQ(report.degenerate_tets_removed, 0);
  metacell::format::register_zstd_filter();
  metacell::preprocess::Options pre;
  metacell::format::WriteOptions write;
  write.overwrite = true;
  const fs::path unmerged = kDir / "b0_unmerged.hdf";
  metacell::preprocess::write_container(mesh, unmerged, pre, write, {});
  const fs::path image = render(unmerged, "unmerged", "--tiles 2x2", 3);
  EXPECT_EQ(summarize(mr::read_image(image)).non_finite, 0u);
  expect_close(image, render(unmerged, "unmerged_ref", "--reference"), "zero-volume tets vs reference");
  expect_close(image, render(ingest("b0.hdf", ""), "merged", "--tiles 2x2", 3), "unmerged vs B0");
}
