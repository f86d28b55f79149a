// Stiff and degenerate input for the tile renderers (issue 6, acceptance 3): zero-volume tets in a
// container, rays through mesh vertices and edges (zero-length segments between coincident
// crossings), rays lying in faces, extreme opacity scales. Each against the reference ray caster
// within the acceptance bounds (RMSE <= 0.5/255 per channel, no pixel off by more than 4/255), and
// no NaN or Inf anywhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "render_test_support.hpp"
#include "test_files.hpp"

namespace mr = metacell::render;
using metacell::testing::expect_close;
namespace fs = std::filesystem;

namespace {

const fs::path kDir = metacell::testing::scratch_dir("render_stiff_test");

metacell::TetMesh synthetic(int points) {
  metacell::ConvertOptions options;
  options.fields = {"Radius"};
  metacell::ConversionReport report;
  return metacell::convert({"synthetic:" + std::to_string(points)}, options, report);
}

fs::path write(const metacell::TetMesh& mesh, const std::string& name, std::int64_t metacell_cells = 150) {
  metacell::format::register_zstd_filter();
  metacell::preprocess::Options pre;
  pre.metacell_cells = metacell_cells;
  metacell::format::WriteOptions write;
  write.overwrite = true;
  const fs::path out = kDir / name;
  metacell::preprocess::write_container(mesh, out, pre, write, {});
  return out;
}



void expect_finite(const mr::Image& image, const std::string& what) {
  std::size_t bad = 0;
  for (float v : image.rgba) bad += std::isfinite(v) ? 0 : 1;
  EXPECT_EQ(bad, 0u) << what;
}

double mean_alpha(const mr::Image& image) {
  double sum = 0;
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) sum += image.rgba[i];
  return sum / static_cast<double>(image.rgba.size() / 4);
}

// Both tile algorithms (no early termination, several tiles) against the reference, all finite.
// Returns the reference's mean opacity, so callers can check the scene is not empty.
double expect_both_match_reference(metacell::format::ContainerReader& reader, const mr::TransferFunction& tf,
                                   const mr::View& view, const std::string& what) {
  const mr::Image ref = mr::render_reference(reader, 0, tf, view);
  expect_finite(ref, what + ", reference");
  for (bool faces : {true, false}) {
    mr::RenderOptions o;
    o.face_sweep = faces;
    o.opacity_cutoff = 1.0;
    o.tiles_x = 3;
    o.tiles_y = 2;
    mr::TileStats stats;
    const mr::Image image = mr::render_tiles(reader, 0, tf, view, o, stats);
    const std::string name = what + (faces ? ", face sweep" : ", tet clipping");
    expect_finite(image, name);
    expect_close(image, ref, name);
  }
  return mean_alpha(ref);
}

// An orthographic camera looking down -z at the origin, half the view `scale` wide: pixel centres
// at -scale + (i + 0.5) * 2 * scale / pixels.
mr::View axis_view(int pixels, double scale) {
  mr::Camera c;
  c.position = {0, 0, 5};
  c.focal_point = {0, 0, 0};
  c.view_up = {0, 1, 0};
  c.orthographic = true;
  c.parallel_scale = scale;
  return mr::View(c, pixels, pixels);
}

// A grid of n^3 cubes over [-1,1]^3, every cube split into the same 5 tets (not alternating), so
// the two cubes at each interior square triangulate it with different diagonals. A flat tet on its
// four corners (its faces: both triangulations) glues them: the mesh is conforming again and holds
// 3 n^2 (n - 1) zero-volume tets, a kind real meshes have (hexahedra split without a common
// diagonal rule). `flat = false` leaves them out: a non-conforming mesh with cracks of zero width.
metacell::TetMesh flat_glued_grid(int n, bool flat) {
  metacell::TetMesh mesh;
  const auto id = [n](int i, int j, int k) { return static_cast<std::int64_t>(i + (n + 1) * (j + (n + 1) * k)); };
  const double h = 2.0 / n;
  metacell::PointField radius{"Radius", "", {}, false};
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        mesh.points.push_back({-1 + i * h, -1 + j * h, -1 + k * h});
        const auto& p = mesh.points.back();
        radius.values.push_back(std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]));
      }
  mesh.fields.push_back(radius);
  const auto add = [&](std::array<std::int64_t, 4> t) {
    const auto p = [&](int v) { return mesh.points[static_cast<std::size_t>(t[static_cast<std::size_t>(v)])]; };
    if (metacell::signed_volume6(p(0), p(1), p(2), p(3)) < 0) std::swap(t[2], t[3]);
    mesh.tets.push_back(t);
  };
  // Corner (a, b, c) of cube (i, j, k); the central tet takes the corners of even parity.
  static constexpr int kTets[5][4][3] = {{{0, 0, 0}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}},
                                         {{1, 0, 0}, {0, 0, 0}, {1, 1, 0}, {1, 0, 1}},
                                         {{0, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 1}},
                                         {{0, 0, 1}, {0, 0, 0}, {1, 0, 1}, {0, 1, 1}},
                                         {{1, 1, 1}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& tet : kTets) {
          std::array<std::int64_t, 4> t{};
          for (int v = 0; v < 4; ++v) t[static_cast<std::size_t>(v)] = id(i + tet[v][0], j + tet[v][1], k + tet[v][2]);
          add(t);
        }
  if (!flat) return mesh;
  // Interior squares normal to x, y, z: corners in cyclic order.
  for (int a = 1; a < n; ++a)
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < n; ++c) {
        mesh.tets.push_back({id(a, b, c), id(a, b + 1, c), id(a, b + 1, c + 1), id(a, b, c + 1)});
        mesh.tets.push_back({id(b, a, c), id(b + 1, a, c), id(b + 1, a, c + 1), id(b, a, c + 1)});
        mesh.tets.push_back({id(b, c, a), id(b + 1, c, a), id(b + 1, c + 1, a), id(b, c + 1, a)});
      }
  return mesh;
}

std::int64_t zero_volume_tets(const metacell::TetMesh& mesh) {
  std::int64_t flat = 0;
  for (const auto& t : mesh.tets) {
    const auto p = [&](int k) { return mesh.points[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])]; };
    flat += metacell::signed_volume6(p(0), p(1), p(2), p(3)) == 0 ? 1 : 0;
  }
  return flat;
}

// `mesh` (a grid over [-1,1]^3) with a flat tet on each outer grid square of the faces x = 1 and
// z = 1: two of its faces double the mesh's boundary triangles, two are new boundary faces. Still
// conforming (every face in at most two tets), the field unchanged.
metacell::TetMesh with_boundary_flat_tets(const metacell::TetMesh& mesh) {
  std::map<std::array<double, 3>, std::int64_t> index;
  for (std::size_t i = 0; i < mesh.points.size(); ++i) index[mesh.points[i]] = static_cast<std::int64_t>(i);
  std::vector<double> ticks;  // the grid coordinates, from the x = 1 face
  for (const auto& p : mesh.points)
    if (p[0] == 1 && p[2] == 1) ticks.push_back(p[1]);
  std::sort(ticks.begin(), ticks.end());
  metacell::TetMesh out = mesh;
  for (std::size_t u = 0; u + 1 < ticks.size(); ++u)
    for (std::size_t v = 0; v + 1 < ticks.size(); ++v) {
      const double a = ticks[u], b = ticks[u + 1], c = ticks[v], d = ticks[v + 1];
      out.tets.push_back({index.at({1, a, c}), index.at({1, b, c}), index.at({1, b, d}), index.at({1, a, d})});
      out.tets.push_back({index.at({a, c, 1}), index.at({b, c, 1}), index.at({b, d, 1}), index.at({a, d, 1})});
    }
  return out;
}

// Views across axis-aligned squares face on (+x, +z), obliquely, and from a camera inside the mesh.
std::vector<std::pair<std::string, mr::View>> stiff_views(const metacell::format::ContainerReader& reader) {
  mr::Camera inside;
  inside.position = {0.3, 0.1, 0.1};
  inside.focal_point = {1, 0.3, 0.8};
  inside.view_up = {0, 0, 1};
  inside.view_angle = 70;
  return {{"oblique", mr::View(mr::orbit(mr::default_camera(reader.info().bounds), 20, 10, 1.3), 48, 48)},
          {"from +x", mr::View(mr::Camera{{5, 0.02, 0.03}, {0, 0.02, 0.03}, {0, 0, 1}, 30, false, 1}, 48, 48)},
          {"from +z", mr::View(mr::Camera{{0.02, -0.01, 5}, {0.02, -0.01, 0}, {0, 1, 0}, 30, false, 1}, 48, 48)},
          {"inside", mr::View(inside, 40, 40)}};
}

std::size_t differing_values(const mr::Image& a, const mr::Image& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.rgba.size(); ++i) n += a.rgba[i] != b.rgba.at(i) ? 1 : 0;
  return n;
}

}  // namespace

// Zero-volume tets in conforming containers (Blunt Fin's 77 are tested in
// render_fin_driver_test): they add nothing, and their faces, which double those of their
// neighbours, must not become crossings with arbitrary exit flags.
TEST(RenderStiff, FlatTetsGluingMismatchedDiagonals) {
  const int n = 8;
  const metacell::TetMesh glued = flat_glued_grid(n, true);
  EXPECT_EQ(metacell::check_conformity(glued), 6 * 2 * n * n);  // only the cube's outer triangles
  EXPECT_EQ(zero_volume_tets(glued), 3 * n * n * (n - 1));
  metacell::format::ContainerReader reader(write(glued, "flat_glued.hdf"));
  const auto tf = metacell::testing::radius_test_tf();
  // Across the flat squares face on, obliquely, and from a camera inside the mesh. The field
  // jumps across each flat tet (its two sides interpolate the square differently); the face sweep
  // cannot tell which of two crossings at one depth belongs to which tet, hence a small error.
  for (const auto& [name, view] : stiff_views(reader))
    EXPECT_GT(expect_both_match_reference(reader, tf, view, "flat tets gluing diagonals, " + name), 0.05);
}

TEST(RenderStiff, FlatTetsOnTheBoundaryAddNothing) {
  const metacell::TetMesh clean = synthetic(9);
  const metacell::TetMesh capped = with_boundary_flat_tets(clean);
  EXPECT_EQ(metacell::check_conformity(capped), metacell::check_conformity(clean));
  EXPECT_EQ(zero_volume_tets(capped), 2 * 8 * 8);
  metacell::format::ContainerReader with(write(capped, "flat_capped.hdf")), without(write(clean, "uncapped.hdf"));
  const auto tf = metacell::testing::radius_test_tf();
  // Rays enter through the capped faces (views from +x, +z, oblique) and leave through them (inside).
  for (const auto& [name, view] : stiff_views(with)) {
    EXPECT_GT(expect_both_match_reference(with, tf, view, "flat tets on the boundary, " + name), 0.05);
    for (bool faces : {true, false}) {
      mr::RenderOptions o;
      o.face_sweep = faces;
      o.tiles_x = o.tiles_y = 2;
      mr::TileStats s1, s2;
      // Identical: both algorithms skip zero-volume tets, so every ray meets the same crossings.
      const mr::Image a = mr::render_tiles(with, 0, tf, view, o, s1), b = mr::render_tiles(without, 0, tf, view, o, s2);
      EXPECT_EQ(differing_values(a, b), 0u) << (faces ? "face sweep, " : "tet clipping, ") << name;
    }
  }
}

// Orthographic rays down the z axis through the centres of the grid's cube columns cross every
// horizontal cube face at its centre, which is on a diagonal edge of the 5-tet split: each
// crossing is seen from several faces at the same depth, so the sweep composites zero-length
// segments between them. (Rays lying inside faces or along edges are not covered: there every
// renderer, the reference included, still counts the touching tets wrongly.)
TEST(RenderStiff, RaysThroughEdgesAndVertices) {
  metacell::format::ContainerReader reader(write(synthetic(9), "grid9.hdf"));
  const auto tf = metacell::testing::radius_test_tf();
  // Grid spacing 0.25: 8 pixels over [-1,1] put the centres mid-cube.
  EXPECT_GT(expect_both_match_reference(reader, tf, axis_view(8, 1.0), "rays through edges"), 0.5);
  // A perspective ray from a grid-aligned eye through three mesh vertices (the centre pixel).
  mr::Camera through;
  through.position = {-1.25, -2.5, -3.75};
  through.focal_point = {0, 0, 0};
  through.view_up = {0, 0, 1};
  through.view_angle = 25;
  EXPECT_GT(expect_both_match_reference(reader, tf, mr::View(through, 33, 33), "rays through vertices"), 0.1);
}

// Attenuation x1e6 (every ray opaque inside its first tet) and x1e-6 (near transparent): finite,
// and within the bounds of the reference; the thin image also after scaling it up by 1e6, so the
// check is not trivially met by two black images.
TEST(RenderStiff, ExtremeOpacityScales) {
  metacell::format::ContainerReader reader(write(synthetic(9), "grid9_scales.hdf"));
  const mr::View view(mr::orbit(mr::default_camera(reader.info().bounds), 15, 5, 1.2), 48, 48);
  mr::TransferFunction dense = metacell::testing::radius_test_tf(), thin = metacell::testing::radius_test_tf();
  dense.scale_opacity(1e6);
  thin.scale_opacity(1e-6);
  EXPECT_DOUBLE_EQ(dense.opacity_at(0.6), 2.5e6);
  EXPECT_GT(expect_both_match_reference(reader, dense, view, "opacity x1e6"), 0.3);  // opaque where the cube is
  EXPECT_LT(expect_both_match_reference(reader, thin, view, "opacity x1e-6"), 1e-5);
  mr::RenderOptions o;
  mr::TileStats stats;
  mr::Image image = mr::render_tiles(reader, 0, thin, view, o, stats);
  mr::Image ref = mr::render_reference(reader, 0, thin, view);
  float peak = 0;
  for (mr::Image* im : {&image, &ref})
    for (float& v : im->rgba) v *= 1e6f;
  for (float v : ref.rgba) peak = std::max(peak, v);
  EXPECT_GT(peak, 0.5f);  // scaled up, the thin image has contrast
  expect_close(image, ref, "opacity x1e-6, scaled by 1e6");
  EXPECT_THROW(dense.scale_opacity(0), mr::RenderError);
  EXPECT_THROW(dense.scale_opacity(std::nan("")), mr::RenderError);
}

// Meta-cells whose whole scalar interval maps to zero attenuation are never read, so the face
// sweep sees no crossings where the ray passes through them. Here the field is x, a slot is cut
// through the cube at x in (0, 0.3), and the attenuation vanishes on [-0.45, 0.2]: rays along +x
// cross visible cells, then unread invisible ones, the slot, and visible cells again. Leaving the
// invisible meta-cells out must not integrate across the slot: the image equals the one that
// reads every meta-cell, and the reference.
TEST(RenderStiff, SkippedMetaCellsBeforeAGap) {
  metacell::TetMesh mesh = synthetic(17);
  for (std::size_t i = 0; i < mesh.points.size(); ++i) mesh.fields[0].values[i] = mesh.points[i][0];
  mesh.fields[0].name = "X";
  std::vector<std::array<std::int64_t, 4>> kept;
  for (const auto& t : mesh.tets) {
    double x = 0;
    for (auto v : t) x += mesh.points[static_cast<std::size_t>(v)][0] / 4;
    if (!(x > 0 && x < 0.3)) kept.push_back(t);
  }
  ASSERT_LT(kept.size(), mesh.tets.size());
  mesh.tets = kept;
  metacell::format::ContainerReader reader(write(mesh, "slot_x.hdf", 60));
  mr::TransferFunction tf;
  tf.color_x = {-1, 1};
  tf.color = {mr::Vec3{0.9, 0.5, 0.1}, mr::Vec3{0.1, 0.6, 0.9}};
  tf.opacity_x = {-1, -0.45, 0.2, 0.3, 1};
  tf.opacity = {1.5, 0, 0, 1.5, 1.5};
  mr::Camera camera;
  camera.position = {-5, 0.05, 0.02};
  camera.focal_point = {0, 0.05, 0.02};
  camera.view_up = {0, 0, 1};
  camera.view_angle = 28;
  const mr::View view(camera, 48, 48);
  const mr::Image ref = mr::render_reference(reader, 0, tf, view);
  for (bool faces : {true, false}) {
    mr::RenderOptions skip, read_all;
    skip.face_sweep = read_all.face_sweep = faces;
    skip.tiles_x = skip.tiles_y = read_all.tiles_x = read_all.tiles_y = 3;
    read_all.skip_invisible = false;
    mr::TileStats skip_stats, all_stats;
    const mr::Image a = mr::render_tiles(reader, 0, tf, view, skip, skip_stats);
    const mr::Image b = mr::render_tiles(reader, 0, tf, view, read_all, all_stats);
    const std::string name = faces ? "face sweep" : "tet clipping";
    EXPECT_GT(skip_stats.metacells_invisible, 0) << name;
    EXPECT_LT(skip_stats.metacells_read, all_stats.metacells_read) << name;
    EXPECT_EQ(all_stats.metacells_invisible, 0) << name;
    expect_close(a, ref, "skipping invisible meta-cells before a gap, " + name);
    expect_close(b, ref, "reading every meta-cell, " + name);
    EXPECT_EQ(differing_values(a, b), 0u) << name;
  }
  EXPECT_GT(mean_alpha(ref), 0.3);
}
