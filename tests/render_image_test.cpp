// The tile renderer against the reference ray caster on a small synthetic container.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "render_test_support.hpp"

namespace mr = metacell::render;
using metacell::testing::expect_close;
namespace fs = std::filesystem;

namespace {

fs::path container(const std::string& name, std::int64_t metacell_cells, int grid = 12) {
  const fs::path dir = fs::path(METACELL_BINARY_DIR) / "render_image_test";
  fs::create_directories(dir);
  const fs::path out = dir / name;
  metacell::ConvertOptions options;
  options.fields = {"Radius"};
  metacell::ConversionReport report;
  const metacell::TetMesh mesh = metacell::convert({"synthetic:" + std::to_string(grid)}, options, report);
  metacell::preprocess::Options pre;
  pre.metacell_cells = metacell_cells;
  metacell::format::WriteOptions write;
  write.overwrite = true;
  metacell::preprocess::write_container(mesh, out, pre, write, {});
  return out;
}


struct RenderImage : ::testing::Test {
  static void SetUpTestSuite() {
    metacell::format::register_zstd_filter();
    path_ = container("synthetic12.hdf", 300);
  }
  static fs::path path_;
  metacell::format::ContainerReader reader{path_};
  mr::View default_view(int w = 64, int h = 64) const {
    return mr::View(mr::default_camera(reader.info().bounds), w, h);
  }
};
fs::path RenderImage::path_;


void expect_finite(const mr::Image& image) {
  for (float v : image.rgba) ASSERT_TRUE(std::isfinite(v));
}

// Near the centre of the synthetic cube [-1, 1]^3, looking out through a wide angle.
mr::Camera camera_inside_the_cube() {
  mr::Camera inside;
  inside.position = {0.1, -0.2, 0.05};
  inside.focal_point = {1, 0.3, 0.2};
  inside.view_up = {0, 0, 1};
  inside.view_angle = 60;
  return inside;
}

double mean_alpha(const mr::Image& image) {
  double sum = 0;
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) sum += image.rgba[i];
  return sum / static_cast<double>(image.rgba.size() / 4);
}

}  // namespace

TEST_F(RenderImage, ContainerHasSeveralMetaCells) { EXPECT_GE(reader.info().metacells, 10); }

TEST_F(RenderImage, TilesMatchReference) {
  const auto tf = metacell::testing::radius_test_tf();
  const mr::View view = default_view();
  const mr::Image ref = mr::render_reference(reader, 0, tf, view);
  // The image is not trivial: the cube covers part of it, and is semi-transparent.
  const double coverage = mean_alpha(ref);
  EXPECT_GT(coverage, 0.1);
  EXPECT_LT(coverage, 0.9);
  EXPECT_EQ(ref.rgba[3], 0.0f);  // the corner pixel misses the cube
  mr::RenderOptions exact;
  exact.tiles_x = exact.tiles_y = 4;
  exact.opacity_cutoff = 1.0;
  mr::TileStats stats;
  const mr::Image tiles = mr::render_tiles(reader, 0, tf, view, exact, stats);
  expect_close(tiles, ref, "tiles vs reference (no early termination)");
  EXPECT_GT(stats.fragments, 64 * 64);
  EXPECT_GT(stats.compositing_passes, 16);
  mr::RenderOptions fast;
  fast.tiles_x = fast.tiles_y = 4;
  mr::TileStats fast_stats;
  expect_close(mr::render_tiles(reader, 0, tf, view, fast, fast_stats), ref, "tiles vs reference (cutoff 0.999)");
}

TEST_F(RenderImage, SameImageForEveryTiling) {
  const auto tf = metacell::testing::radius_test_tf();
  const mr::View view = default_view(48, 40);
  std::vector<mr::Image> images;
  std::vector<std::int64_t> reads;
  for (auto [tx, ty] : {std::pair{1, 1}, std::pair{3, 2}, std::pair{8, 8}}) {
    mr::RenderOptions o;
    o.tiles_x = tx;
    o.tiles_y = ty;
    mr::TileStats stats;
    images.push_back(mr::render_tiles(reader, 0, tf, view, o, stats));
    reads.push_back(stats.metacells_read);
  }
  EXPECT_EQ(images[0].rgba, images[1].rgba);
  EXPECT_EQ(images[0].rgba, images[2].rgba);
  EXPECT_EQ(reads[0], reader.info().metacells);  // one tile sees every meta-cell once
  EXPECT_GT(reads[2], reads[0]);                 // small tiles re-read neighbours
  // One-pixel tiles: each tile's rays share their origin, for an orthographic view too.
  mr::Camera ortho = mr::default_camera(reader.info().bounds);
  ortho.orthographic = true;
  const mr::View oview(ortho, 24, 20);
  mr::RenderOptions whole, pixels;
  whole.tiles_x = whole.tiles_y = 1;
  pixels.tiles_x = 24;
  pixels.tiles_y = 20;
  mr::TileStats whole_stats, pixel_stats;
  EXPECT_EQ(mr::render_tiles(reader, 0, tf, oview, whole, whole_stats).rgba,
            mr::render_tiles(reader, 0, tf, oview, pixels, pixel_stats).rgba);
}

TEST_F(RenderImage, InvisibleRangeIsNeverRead) {
  // Attenuation only for Radius in (0.8, 1.2): small meta-cells near the centre and the corners
  // lie entirely outside and are skipped unread.
  metacell::format::ContainerReader small(container("synthetic12_small.hdf", 60));
  mr::TransferFunction tf = metacell::testing::radius_test_tf();
  tf.opacity_x = {0.8, 1.0, 1.2};
  tf.opacity = {0, 2.5, 0};
  const mr::View view = default_view();
  mr::RenderOptions o;
  o.tiles_x = o.tiles_y = 1;
  mr::TileStats stats;
  const mr::Image image = mr::render_tiles(small, 0, tf, view, o, stats);
  EXPECT_GT(stats.metacells_invisible, 0);
  EXPECT_EQ(stats.metacells_read + stats.metacells_invisible, small.info().metacells);
  mr::TileStats visible_stats;
  mr::render_tiles(small, 0, metacell::testing::radius_test_tf(), view, o, visible_stats);
  EXPECT_LT(stats.metacells_read, visible_stats.metacells_read);
  EXPECT_LT(stats.bytes_read, visible_stats.bytes_read);
  std::printf("meta-cells read: %lld of %lld (invisible %lld)\n", static_cast<long long>(stats.metacells_read),
              static_cast<long long>(small.info().metacells), static_cast<long long>(stats.metacells_invisible));
  expect_close(image, mr::render_reference(small, 0, tf, view), "invisible range vs reference");
  EXPECT_GT(mean_alpha(image), 0.1);
}

TEST_F(RenderImage, OpaqueTilesTerminateEarly) {
  mr::TransferFunction tf = metacell::testing::radius_test_tf();
  for (double& t : tf.opacity) t = 200;  // opaque within a tet or two
  mr::RenderOptions o;
  o.tiles_x = o.tiles_y = 1;
  mr::Camera camera = mr::orbit(mr::default_camera(reader.info().bounds), 0, 0, 3);  // cube fills the view
  const mr::View close(camera, 32, 32);
  mr::TileStats stats;
  const mr::Image image = mr::render_tiles(reader, 0, tf, close, o, stats);
  EXPECT_TRUE(stats.terminated_early);
  EXPECT_LT(stats.metacells_read, reader.info().metacells);
  expect_close(image, mr::render_reference(reader, 0, tf, close), "opaque vs reference");
}

TEST_F(RenderImage, CameraInsideTheMeshAndOrthographic) {
  const auto tf = metacell::testing::radius_test_tf();
  const mr::Camera inside = camera_inside_the_cube();
  const mr::View view(inside, 40, 40);
  mr::RenderOptions o;
  o.tiles_x = o.tiles_y = 3;
  mr::TileStats stats;
  const mr::Image image = mr::render_tiles(reader, 0, tf, view, o, stats);
  expect_finite(image);
  EXPECT_GT(mean_alpha(image), 0.5);  // every ray starts inside the cube
  expect_close(image, mr::render_reference(reader, 0, tf, view), "inside vs reference");

  mr::Camera ortho = mr::default_camera(reader.info().bounds);
  ortho.orthographic = true;
  const mr::View oview(ortho, 48, 48);
  mr::TileStats ostats;
  const mr::Image oimage = mr::render_tiles(reader, 0, tf, oview, o, ostats);
  expect_finite(oimage);
  EXPECT_GT(mean_alpha(oimage), 0.1);
  expect_close(oimage, mr::render_reference(reader, 0, tf, oview), "orthographic vs reference");
}

// A cache too small for one tile's meta-cells evicts them again and again: those it evicted come
// back from the scratch file, as built, and the images (several views, one from inside the mesh,
// whose tets are read again) are those of a cache holding everything. A scratch limit smaller
// than the meta-cells spills some and builds the others again.
TEST_F(RenderImage, SpilledMetaCellsRenderAsKeptOnes) {
  const auto tf = metacell::testing::radius_test_tf();
  const mr::Camera base = mr::default_camera(reader.info().bounds);
  const std::vector<mr::View> views = {mr::View(base, 48, 40), mr::View(mr::orbit(base, 120, 20, 1.3), 48, 40),
                                       mr::View(camera_inside_the_cube(), 40, 40)};
  const auto render = [&](std::size_t cache_bytes, std::uint64_t spill_bytes, mr::TileStats& stats) {
    mr::RenderOptions o;
    o.tiles_x = o.tiles_y = 4;
    o.cache_bytes = cache_bytes;
    o.spill_bytes = spill_bytes;
    mr::TileRenderer renderer(reader, 0, tf, o);
    std::vector<float> pixels;
    for (const mr::View& view : views) {
      mr::Image image{view.width(), view.height(), {}};
      image.rgba.assign(4 * static_cast<std::size_t>(view.width()) * static_cast<std::size_t>(view.height()), 0.0f);
      renderer.set_view(view);
      for (std::size_t t = 0; t < renderer.tile_count(); ++t) renderer.render(t, image, stats);
      pixels.insert(pixels.end(), image.rgba.begin(), image.rgba.end());
    }
    return pixels;
  };
  mr::TileStats all_kept, spilled, rebuilt, some;
  const std::vector<float> expected = render(std::size_t{1} << 30, 0, all_kept);
  EXPECT_EQ(all_kept.metacells_loaded, reader.info().metacells);
  EXPECT_EQ(render(1, std::uint64_t{1} << 30, spilled), expected);
  EXPECT_EQ(spilled.metacells_loaded, reader.info().metacells);  // each read from the container once
  EXPECT_GT(spilled.metacells_restored, 2 * reader.info().metacells);
  EXPECT_EQ(spilled.metacells_read, all_kept.metacells_read);
  EXPECT_EQ(render(1, 0, rebuilt), expected);
  EXPECT_EQ(rebuilt.metacells_restored, 0);
  EXPECT_EQ(rebuilt.metacells_loaded, spilled.metacells_loaded + spilled.metacells_restored);
  EXPECT_EQ(render(1, 60000, some), expected);
  EXPECT_GT(some.metacells_restored, 0);
  EXPECT_GT(some.metacells_loaded, spilled.metacells_loaded);
  std::printf("meta-cells read %lld: kept %lld loads; spilled %lld loads + %lld restored (%lld bytes); "
              "rebuilt %lld loads; 60000-byte scratch %lld loads + %lld restored\n",
              static_cast<long long>(all_kept.metacells_read), static_cast<long long>(all_kept.metacells_loaded),
              static_cast<long long>(spilled.metacells_loaded), static_cast<long long>(spilled.metacells_restored),
              static_cast<long long>(spilled.bytes_restored), static_cast<long long>(rebuilt.metacells_loaded),
              static_cast<long long>(some.metacells_loaded), static_cast<long long>(some.metacells_restored));
}

// The scratch directory must exist; one where no file can be made only turns spilling off.
TEST_F(RenderImage, UnusableScratchDirectoryOnlyTurnsSpillingOff) {
  const auto tf = metacell::testing::radius_test_tf();
  mr::RenderOptions o;
  o.tiles_x = o.tiles_y = 4;
  o.cache_bytes = 1;
  o.spill_dir = "/proc";  // no regular file can be made there
  mr::TileStats stats, kept_stats;
  const mr::Image image = mr::render_tiles(reader, 0, tf, default_view(40, 40), o, stats);
  EXPECT_EQ(stats.metacells_restored, 0);
  o.cache_bytes = std::size_t{1} << 30;
  EXPECT_EQ(image.rgba, mr::render_tiles(reader, 0, tf, default_view(40, 40), o, kept_stats).rgba);
}

// A meta-cell of more than 65,536 points keeps 32-bit local ids for its faces (the renderer's
// compact 16-bit ones cannot name them): it renders what many small meta-cells of the same mesh
// render, from outside and with the eye inside it (its tets read again for the eye's own tet).
TEST_F(RenderImage, MetaCellWithMoreThan65536PointsRendersAsSmallOnes) {
  metacell::format::ContainerReader one(container("synthetic42_one.hdf", 1 << 20, 42));
  metacell::format::ContainerReader many(container("synthetic42_many.hdf", 20000, 42));
  ASSERT_EQ(one.info().metacells, 1);
  ASSERT_GT(one.table()[0].point_count, 65536);
  ASSERT_GT(many.info().metacells, 10);
  for (const auto& rec : many.table()) ASSERT_LE(rec.point_count, 65536);
  const auto tf = metacell::testing::radius_test_tf();
  const mr::Camera inside = camera_inside_the_cube();
  for (const mr::Camera& camera : {mr::default_camera(one.info().bounds), inside}) {
    const mr::View view(camera, 48, 40);
    mr::RenderOptions o;
    o.tiles_x = o.tiles_y = 3;
    mr::TileStats one_stats, many_stats;
    const mr::Image a = mr::render_tiles(one, 0, tf, view, o, one_stats);
    const mr::Image b = mr::render_tiles(many, 0, tf, view, o, many_stats);
    expect_finite(a);
    EXPECT_GT(mean_alpha(a), 0.1);
    const mr::ImageDifference d = mr::compare_images(a, b);
    std::printf("one meta-cell of %lld points vs %lld small ones: max %.3g /255\n",
                static_cast<long long>(one.table()[0].point_count), static_cast<long long>(many.info().metacells),
                std::max({d.max_abs[0], d.max_abs[1], d.max_abs[2]}) * 255);
    for (int c = 0; c < 3; ++c) EXPECT_LE(d.max_abs[c], 1e-5) << "channel " << c;
  }
}

TEST_F(RenderImage, PngAndPfmRoundTrip) {
  const auto tf = metacell::testing::radius_test_tf();
  mr::RenderOptions o;
  mr::TileStats stats;
  const mr::Image image = mr::render_tiles(reader, 0, tf, default_view(32, 24), o, stats);
  const fs::path dir = fs::path(METACELL_BINARY_DIR) / "render_image_test";
  mr::write_png(image, dir / "a.png", {0, 0, 0});
  mr::write_pfm(image, dir / "a.pfm", {0, 0, 0});
  const mr::Image png = mr::read_image(dir / "a.png"), pfm = mr::read_image(dir / "a.pfm");
  ASSERT_EQ(png.width, 32);
  ASSERT_EQ(png.height, 24);
  const mr::ImageDifference d = mr::compare_images(png, pfm);
  for (int c = 0; c < 3; ++c) EXPECT_LE(d.max_abs[c], 0.5 / 255 + 1e-6);  // 8-bit rounding only
  EXPECT_DOUBLE_EQ(mr::compare_images(mr::read_image(dir / "a.pfm"), pfm).rmse_all, 0.0);
  // PFM keeps the float values: equal to the image over black to float precision.
  for (int c = 0; c < 3; ++c) EXPECT_LE(mr::compare_images(pfm, image).max_abs[c], 1e-6);
  EXPECT_THROW(mr::compare_images(png, mr::Image{2, 2, std::vector<float>(16, 0.0f)}), mr::RenderError);
}

// The other tile algorithm (rays clipped against whole tets) against the reference; the default
// ZSweep face sweep is what the tests above exercise.
TEST_F(RenderImage, TetClippingMatchesReference) {
  const auto tf = metacell::testing::radius_test_tf();
  mr::RenderOptions o;
  o.face_sweep = false;
  o.opacity_cutoff = 1.0;
  o.tiles_x = 3;
  o.tiles_y = 2;
  const mr::View view = default_view();
  mr::TileStats stats;
  const mr::Image image = mr::render_tiles(reader, 0, tf, view, o, stats);
  expect_close(image, mr::render_reference(reader, 0, tf, view), "tet clipping vs reference");
  EXPECT_GT(stats.fragments, 64 * 64);
  // Tilings agree exactly, as for the face sweep.
  mr::RenderOptions one = o;
  one.tiles_x = one.tiles_y = 1;
  mr::TileStats one_stats;
  EXPECT_EQ(mr::render_tiles(reader, 0, tf, view, one, one_stats).rgba, image.rgba);

  const mr::Camera inside = camera_inside_the_cube();
  const mr::View iview(inside, 40, 40);
  mr::TileStats istats;
  const mr::Image iimage = mr::render_tiles(reader, 0, tf, iview, o, istats);
  expect_finite(iimage);
  expect_close(iimage, mr::render_reference(reader, 0, tf, iview), "tet clipping, camera inside, vs reference");

  mr::Camera ortho = mr::default_camera(reader.info().bounds);
  ortho.orthographic = true;
  const mr::View oview(ortho, 48, 48);
  mr::TileStats ostats;
  expect_close(mr::render_tiles(reader, 0, tf, oview, o, ostats), mr::render_reference(reader, 0, tf, oview),
               "tet clipping, orthographic, vs reference");
}

// A cube with a spherical cavity and a slot cut through it: rays leave and re-enter the mesh,
// so the exit-face rule of the face sweep matters (integrating across the gaps would add opacity).
TEST_F(RenderImage, HolesAndGapsContributeNothing) {
  metacell::ConvertOptions options;
  options.fields = {"Radius"};
  metacell::ConversionReport report;
  metacell::TetMesh mesh = metacell::convert({"synthetic:12"}, options, report);
  std::vector<std::array<std::int64_t, 4>> kept;
  for (const auto& t : mesh.tets) {
    mr::Vec3 c{0, 0, 0};
    for (auto v : t)
      for (int i = 0; i < 3; ++i) c[i] += mesh.points[static_cast<std::size_t>(v)][i] / 4;
    const bool cavity = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] < 0.45;
    const bool slot = std::abs(c[0] - 0.6) < 0.12;
    if (!cavity && !slot) kept.push_back(t);
  }
  ASSERT_LT(kept.size(), mesh.tets.size() * 9 / 10);
  mesh.tets = kept;
  const fs::path path = fs::path(METACELL_BINARY_DIR) / "render_image_test" / "holes.hdf";
  metacell::preprocess::Options pre;
  pre.metacell_cells = 300;
  metacell::format::WriteOptions write;
  write.overwrite = true;
  metacell::preprocess::write_container(mesh, path, pre, write, {});
  metacell::format::ContainerReader holes(path);

  const auto tf = mr::builtin_transfer_function("constant", 0, 2);  // the same attenuation everywhere
  const mr::View view(mr::orbit(mr::default_camera(holes.info().bounds), 0, 0, 1.5), 48, 48);
  const mr::Image ref = mr::render_reference(holes, 0, tf, view);
  for (bool faces : {false, true}) {
    mr::RenderOptions o;
    o.face_sweep = faces;
    o.opacity_cutoff = 1.0;
    o.tiles_x = o.tiles_y = 2;
    mr::TileStats stats;
    expect_close(mr::render_tiles(holes, 0, tf, view, o, stats), ref, faces ? "holes, face sweep" : "holes, tet sweep");
  }
  // The gaps matter: the full cube is more opaque than the holed one along the central ray.
  mr::RenderOptions o;
  mr::TileStats stats;
  const mr::Image full = mr::render_tiles(reader, 0, tf, view, o, stats);
  const std::size_t centre = 4 * (24 * 48 + 24) + 3;
  EXPECT_GT(full.rgba[centre], ref.rgba[centre] + 0.05f);
}
